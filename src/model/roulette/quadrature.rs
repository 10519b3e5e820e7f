//! The quadrature: adaptive Gauss-Kronrod 7/15 on one interval of phi, and
//! the evaluation of a state (R, p) by it: the scene's laws in model units
//! (tension, Eq. 12; the required area; Lp from Eq. 2), the contact edge,
//! and `Model::eval`, the free meridian's arc length, extension, area and
//! volume with their derivatives.

use std::f64::consts::PI;

use super::dual::Num;
use super::model::{Eval, Fail, Law, Model};
use super::{MAX_DEPTH, MAX_PANELS, TAU};

// Gauss-Kronrod 7/15 (nodes on [-1, 1]; odd indices are the Gauss nodes),
// the digits as published with QUADPACK's qk15 (rounded to f64 by the
// compiler).

#[allow(clippy::excessive_precision)]
const GK_NODES: [f64; 8] = [
    0.991_455_371_120_812_639_206_854_697_526_329,
    0.949_107_912_342_758_524_526_189_684_047_851,
    0.864_864_423_359_769_072_789_712_788_640_926,
    0.741_531_185_599_394_439_863_864_773_280_788,
    0.586_087_235_467_691_130_294_144_845_693_013,
    0.405_845_151_377_397_166_906_606_412_076_961,
    0.207_784_955_007_898_467_600_689_403_773_245,
    0.0,
];
#[allow(clippy::excessive_precision)]
const GK_KRONROD: [f64; 8] = [
    0.022_935_322_010_529_224_963_732_008_058_970,
    0.063_092_092_629_978_553_290_700_663_189_204,
    0.104_790_010_322_250_183_839_876_322_541_518,
    0.140_653_259_715_525_918_745_189_590_510_238,
    0.169_004_726_639_267_902_826_583_426_598_550,
    0.190_350_578_064_785_409_913_256_402_421_014,
    0.204_432_940_075_298_892_414_161_999_234_649,
    0.209_482_141_084_727_828_012_999_174_891_714,
];
#[allow(clippy::excessive_precision)]
const GK_GAUSS: [f64; 4] = [
    0.129_484_966_168_869_693_270_611_432_679_082,
    0.279_705_391_489_276_667_901_467_771_423_780,
    0.381_830_050_505_118_944_950_369_775_488_975,
    0.417_959_183_673_469_387_755_102_040_816_327,
];

/// One 15-point Kronrod panel on [x0, x1] of `f(sin(phi / 2)) dphi`
/// (before scaling by the half-width) and the magnitude of its difference
/// to the 7-point Gauss result. The integrand sees phi only through
/// sin(phi / 2): at the nodes mid -+ half x that is sin(mid/2) cos(half x/2)
/// -+ cos(mid/2) sin(half x/2), eight sine-cosine pairs a panel where the
/// fifteen nodes would take fifteen (they were a third of a solve's time).
fn gk15<N: Num, F: Fn(N) -> [N; 4]>(f: &F, x0: N, x1: N) -> ([N; 4], [f64; 4]) {
    let half = (x1 - x0) * 0.5;
    let mid = (x0 + x1) * 0.5;
    let (sm, cm) = (0.5 * mid.v()).sin_cos();
    let mut k = [N::cst(0.0); 4];
    let mut g = [0.0; 4];
    for (j, (&x, &wk)) in GK_NODES.iter().zip(GK_KRONROD.iter()).enumerate() {
        let (sh, ch) = (0.5 * half.v() * x).sin_cos();
        let lower = ((mid - half * x) * 0.5).sin_from(sm * ch - cm * sh, cm * ch + sm * sh);
        let upper = ((mid + half * x) * 0.5).sin_from(sm * ch + cm * sh, cm * ch - sm * sh);
        let pts: &[N] = if j == 7 { &[upper] } else { &[lower, upper] };
        for &u in pts {
            let y = f(u);
            for i in 0..4 {
                k[i] = k[i] + y[i] * wk;
                if j % 2 == 1 {
                    g[i] += y[i].v() * GK_GAUSS[j / 2];
                }
            }
        }
    }
    let mut err = [0.0; 4];
    for i in 0..4 {
        err[i] = ((k[i].v() - g[i]) * half.v()).abs();
        k[i] = k[i] * half;
    }
    (k, err)
}

/// Adaptive Gauss-Kronrod of `f` (of sin(phi / 2)) over phi in [x0, x1], added to `acc`. A panel is
/// accepted when every component's 7/15-point difference is below
/// `tol * scale[i] * width / (2 pi)`, otherwise bisected (depth-first, no
/// allocation). Each panel spends one of `budget`; an empty budget is
/// [`Fail::NoConvergence`].
fn integrate<N: Num, F: Fn(N) -> [N; 4]>(
    f: &F,
    (x0, x1): (N, N),
    tol: f64,
    scale: [f64; 4],
    acc: &mut [N; 4],
    budget: &mut u32,
) -> Result<(), Fail> {
    // Panels are sub-intervals u in [0, 1] of the piece, mapped linearly
    // (so the derivatives of x0 and x1 flow into every node).
    let len = x1 - x0;
    // Start from panels no wider than pi/2 in phi: wider ones never pass
    // at the tolerances in use, and a rejected panel is wasted work.
    let n = ((len.v().abs() / (0.5 * PI)).ceil() as usize).clamp(1, 4);
    let mut stack = [(0.0f64, 1.0f64, 0u32); MAX_DEPTH as usize + 5];
    for (k, slot) in stack.iter_mut().take(n).enumerate() {
        // Pushed right to left, so the leftmost panel is popped first.
        let j = n - 1 - k;
        *slot = (j as f64 / n as f64, (j + 1) as f64 / n as f64, 0);
    }
    let mut top = n;
    while top > 0 {
        top -= 1;
        if *budget == 0 {
            return Err(Fail::NoConvergence);
        }
        *budget -= 1;
        let (u0, u1, depth) = stack[top];
        let (k, err) = gk15(f, x0 + len * u0, x0 + len * u1);
        let width = (u1 - u0) * len.v().abs() / TAU;
        let ok = depth >= MAX_DEPTH || (0..4).all(|i| err[i] <= tol * scale[i] * width);
        if ok {
            for i in 0..4 {
                acc[i] = acc[i] + k[i];
            }
        } else {
            let um = 0.5 * (u0 + u1);
            stack[top] = (um, u1, depth + 1);
            stack[top + 1] = (u0, um, depth + 1);
            top += 2;
        }
    }
    Ok(())
}

impl Model {
    /// Eq. 12: sigma = (dp / 2) R Rp / (R - Rp), in units of dp R0.
    pub(super) fn tension<N: Num>(&self, r: N) -> N {
        r * self.rp / ((r - self.rp) * 2.0)
    }

    /// The area the cell must have at tension sigma: A0, or with K_A Eq. 16
    /// solved for A: A_ref (1 + sigma / K_A).
    pub(super) fn required_area<N: Num>(&self, sigma: N) -> N {
        if self.ka > 0.0 {
            (sigma / self.ka + 1.0) * self.a_ref
        } else {
            N::cst(self.a0)
        }
    }

    /// Eq. 2 solved for Lp: V0 = V_free + pi Rp^2 Lp - pi Rp^3 / 3.
    pub(super) fn projection<N: Num>(&self, v_free: N) -> N {
        let rp = self.rp;
        (-v_free + (self.v0 + PI * rp.powi(3) / 3.0)) / (PI * rp * rp)
    }

    /// The contact edge for parameter p at radius R: (Rc, sin psi_c,
    /// cos psi_c, c), all from Eq. 11 at rho = Rc.
    fn contact<N: Num>(&self, p: N, r: N, sigma: N) -> Result<(N, N, N, N), Fail> {
        Ok(match self.law {
            Law::Fixed { rc } => {
                // c = Rc (sin psi_c - Rc / R).
                let (s, c) = (p.sin(), p.cos());
                (N::cst(rc), s, c, (s - r.recip() * rc) * rc)
            }
            Law::Free => {
                // psi_c = 0 (Eq. 14): c = -Rc^2 / R, the corrected Eq. 15.
                if !(p.v() >= 0.0) {
                    return Err(Fail::Parameter);
                }
                let rc = if p.v() == 0.0 { N::cst(0.0) } else { p.sqrt() };
                (rc, N::cst(0.0), N::cst(1.0), -p / r)
            }
            Law::Adhesion { gamma } => {
                // Eq. 18: cos psi_c = 1 - gamma / sigma; c = Rc sin psi_c - Rc^2 / R.
                if !(p.v() > 0.0) {
                    return Err(Fail::Parameter);
                }
                let g = sigma.recip() * gamma;
                if !(g.v() <= 2.0) {
                    return Err(Fail::Wetting);
                }
                let cos = -g + 1.0;
                let sin = (g * (-g + 2.0)).sqrt();
                (p, sin, cos, p * sin - p * p / r)
            }
        })
    }

    /// The free part at contact parameter p and curvature radius R.
    pub(super) fn eval<N: Num>(&self, p: N, r: N) -> Result<Eval<N>, Fail> {
        let m = self.meridian(p, r)?;
        let integrand = m.integrand();
        let rv = r.v();
        let scale = [rv, rv, rv * rv, rv * rv * rv];
        let mut acc = [N::cst(0.0); 4];
        let mut from = m.phi_c;
        let mut budget = MAX_PANELS;
        for knot in [0.0, PI] {
            if from.v() < knot && knot < m.phi_p.v() {
                let piece = (from, N::cst(knot));
                integrate(&integrand, piece, self.tol, scale, &mut acc, &mut budget)?;
                from = N::cst(knot);
            }
        }
        let piece = (from, m.phi_p);
        integrate(&integrand, piece, self.tol, scale, &mut acc, &mut budget)?;
        let [s_free, d, a_sum, v_sum] = acc;
        let a_free = r * a_sum * TAU; // Eq. 1, free part
        let v_free = v_sum * PI; // Eq. 2, free part
        Ok(self.close(r, m.edge, [s_free, d, a_free, v_free]))
    }

    /// [`Model::eval`] at (p, R) from `base`, the evaluation at the same
    /// (p, R) of a model that differs from this one in Rp alone (`base_rp`)
    /// and not by adhesion (where Rp moves the Young-Dupre angle through
    /// sigma): the meridian (c, a, b, the contact edge) is the same, only
    /// its end phi_p at rho = Rp moves, so the integrals gain the piece
    /// between the two ends (one Gauss-Kronrod panel for a step of 1e-4)
    /// and the closure is evaluated anew.
    pub(super) fn eval_moved_pipette(
        &self,
        base: &Eval<f64>,
        base_rp: f64,
        p: f64,
    ) -> Result<Eval<f64>, Fail> {
        let m = self.meridian(p, base.r)?;
        let base_end = m.end(base_rp);
        let integrand = m.integrand();
        let r = base.r;
        let scale = [r, r, r * r, r * r * r];
        let mut acc = [0.0; 4];
        let mut budget = MAX_PANELS;
        let piece = (base_end, m.phi_p);
        integrate(&integrand, piece, self.tol, scale, &mut acc, &mut budget)?;
        let [s, d, a, v] = acc;
        Ok(self.close(
            r,
            m.edge,
            [
                base.s_free + s,
                base.d + d,
                base.a_free + r * a * TAU,
                base.v_free + v * PI,
            ],
        ))
    }

    /// The meridian through the contact edge of parameter p at curvature
    /// radius R: its turning radii and the phi of its two ends.
    fn meridian<N: Num>(&self, p: N, r: N) -> Result<Meridian<N>, Fail> {
        let rp = self.rp;
        if !(r.v() > rp) {
            return Err(Fail::Radius);
        }
        let sigma = self.tension(r);
        let (rc, sin_c, cos_c, c) = self.contact(p, r, sigma)?;
        // Roots of rho^2 - R rho + c R (sin psi = 1): b = equator, a = |c| R / b.
        let disc = r * (r - c * 4.0);
        if !(disc.v() > 0.0) {
            return Err(Fail::NoMeridian);
        }
        let b = (r + disc.sqrt()) * 0.5;
        let a = if c.v() >= 0.0 {
            c * r / b
        } else {
            -(c * r / b)
        };
        let inside = |x: f64| x >= a.v() && x <= b.v();
        if !(rp > a.v() && rp < b.v() && inside(rc.v())) {
            return Err(Fail::Unreachable);
        }
        let mut m = Meridian {
            r,
            a,
            b,
            cr: c * r,
            edge: (rc, sin_c, cos_c, c),
            phi_c: N::cst(0.0),
            phi_p: N::cst(0.0),
        };
        m.phi_p = m.end(rp);
        // The contact edge: cos phi = (a + b - 2 rho) / (b - a),
        // sin phi = 2 R rho cos psi / ((b - a) sqrt((rho + a)(rho + b))).
        m.phi_c = if rc.v() == 0.0 {
            N::cst(0.0)
        } else {
            let y = rc * cos_c * r * 2.0 / ((rc + a) * (rc + b)).sqrt();
            let x = a + b - rc * 2.0;
            let phi = y.atan2(x);
            // Shrinking rho at the contact: before the neck (-pi, 0) when the
            // contact lies inside the pipette radius (it came through the
            // neck), past the equator (pi, 2 pi) when outside (it came
            // through the equator, e.g. a strongly adhering truncated sphere).
            if y.v() < 0.0 && sin_c.v() > 0.0 && rc.v() > rp {
                phi + TAU
            } else {
                phi
            }
        };
        if !(m.phi_c.v() < m.phi_p.v()) {
            return Err(Fail::Unreachable);
        }
        Ok(m)
    }

    /// The closure of a meridian: from the contact edge (Rc, sin psi_c,
    /// cos psi_c, c) and the free part's arc length, extension, area and
    /// volume at curvature radius R, the rest of the state (Lp from Eq. 2,
    /// the area of Eq. 1 against the required one, the force). Apart from
    /// [`Model::eval`], for a perturbed scene whose meridian at the same
    /// (R, p) is the solved one (`roulette/linear.rs`): only this moves.
    pub(super) fn close<N: Num>(
        &self,
        r: N,
        (rc, sin_c, cos_c, c): (N, N, N, N),
        [s_free, d, a_free, v_free]: [N; 4],
    ) -> Eval<N> {
        let rp = self.rp;
        let sigma = self.tension(r);
        let lp = self.projection(v_free);
        // Eq. 1: A = pi Rc^2 + A_free + 2 pi Rp Lp.
        let area = rc * rc * PI + a_free + lp * (TAU * rp);
        let residual = area - self.required_area(sigma);
        Eval {
            r,
            sigma,
            c,
            rc,
            sin_c,
            cos_c,
            s_free,
            d,
            a_free,
            v_free,
            lp,
            area,
            residual,
            // c = f / (2 pi sigma).
            force: sigma * c * TAU,
            // Eq. 11 at rho = Rp.
            face: r.recip() * rp + c / rp,
        }
    }
}

/// A Delaunay meridian between its contact edge and the pipette: R, the
/// turning radii a <= rho <= b, c R, the edge (Rc, sin psi_c, cos psi_c,
/// c) and the phi of both ends.
struct Meridian<N> {
    r: N,
    a: N,
    b: N,
    cr: N,
    edge: (N, N, N, N),
    phi_c: N,
    phi_p: N,
}

impl<N: Num> Meridian<N> {
    /// The pipette's phi, reached with rho shrinking: phi_p in (pi, 2 pi)
    /// where rho = `rp`.
    fn end(&self, rp: f64) -> N {
        let (a, b) = (self.a, self.b);
        -(N::cst(rp) - a).sqrt().atan2((b - rp).sqrt()) * 2.0 + TAU
    }

    /// ds, dD, dA / (2 pi R) and dV / pi per dphi, as functions of
    /// s = sin(phi / 2).
    fn integrand(&self) -> impl Fn(N) -> [N; 4] + '_ {
        let width = self.b - self.a;
        move |s: N| {
            let rho = self.a + width * (s * s);
            let w = ((rho + self.a) * (rho + self.b)).rsqrt();
            let rho2 = rho * rho;
            // R rho sin(psi) = rho^2 + c R (Eq. 11).
            let lift = rho2 + self.cr;
            [self.r * rho * w, lift * w, rho2 * w, rho2 * lift * w]
        }
    }
}
