//! The scene in model units (the contact law, [`Model`], what an
//! evaluation yields and how it fails), and the f = 0 state in closed form
//! (a sphere, its radius a 1-D root).

use std::f64::consts::PI;

use super::dual::Dual;
use super::TAU;

/// Contact law with the model's contact parameter p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Law {
    /// Glued contact of constant radius rc: p = psi_c.
    Fixed { rc: f64 },
    /// Flat surface, no adhesion: psi_c = 0; p = Rc^2 (so that f is
    /// linear in p near f = 0; the public parameter is Rc).
    Free,
    /// Flat surface with adhesion energy gamma (in dp R0): Young-Dupre
    /// psi_c (Eq. 18); p = Rc.
    Adhesion { gamma: f64 },
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Model {
    pub(super) rp: f64,
    pub(super) v0: f64,
    pub(super) a0: f64,
    /// K_A in dp R0, 0 = constant area.
    pub(super) ka: f64,
    /// A_ref of Eq. 16 (A0 / (1 + sigma0 / K_A)).
    pub(super) a_ref: f64,
    /// k of a series transducer in dp R0, 0 = none.
    pub(super) k_series: f64,
    pub(super) law: Law,
    /// Scale of the contact parameter p (1 for psi_c, Rp^2 for a free
    /// contact's Rc^2, Rp for an adhesive contact's Rc): arc lengths are
    /// taken in the (R, p / ps) plane.
    pub(super) ps: f64,
    pub(super) tol: f64,
    /// The sign of dF/dR at the f = 0 root (0 until known). A root where
    /// the area residual F crosses zero the other way is another branch
    /// (with K_A the one near R = Rp, where the tension diverges).
    pub(super) fr_sign: f64,
}

impl Model {
    /// `scene` at suction `pressure` (Pa) in units of `length` (m) and of
    /// `pressure` (unchecked: [`super::Roulette::with_tolerance`] checks
    /// the scene). The solver's own unit is the reference `cell_radius`;
    /// a perturbed scene seen from another is taken in the other's
    /// (`roulette/linear.rs`), where its meridian at the same (R, p) may be
    /// the other's own.
    pub(super) fn new(
        scene: &crate::model::solver::ModelScene,
        pressure: f64,
        length: f64,
        tolerance: f64,
    ) -> Model {
        let cell = scene.cell;
        let law = match scene.contact {
            crate::model::Contact::Fixed => Law::Fixed {
                rc: cell.contact_radius / length,
            },
            crate::model::Contact::Free if scene.adhesion_energy > 0.0 => Law::Adhesion {
                gamma: scene.adhesion_energy / (pressure * length),
            },
            crate::model::Contact::Free => Law::Free,
        };
        let rp = cell.pipette_radius / length;
        let a0 = cell.area() / (length * length);
        // Eq. 16 at the reference state: sigma0 from Eq. 12 with R = R0 and
        // dp = reference_pressure, A_ref = A0 / (1 + sigma0 / K_A) (SI:
        // R0 is the reference cell's radius whatever the unit).
        let r0 = cell.cell_radius;
        let sigma0 =
            0.5 * scene.reference_pressure * r0 * cell.pipette_radius / (r0 - cell.pipette_radius);
        let a_ref = if scene.area_modulus > 0.0 {
            a0 / (1.0 + sigma0 / scene.area_modulus)
        } else {
            a0
        };
        Model {
            rp,
            v0: cell.volume() / length.powi(3),
            a0,
            ka: scene.area_modulus / (pressure * length),
            a_ref,
            k_series: scene.series_stiffness / (pressure * length),
            law,
            ps: match law {
                Law::Fixed { .. } => 1.0,
                Law::Free => rp * rp,
                Law::Adhesion { .. } => rp,
            },
            tol: tolerance,
            fr_sign: 0.0,
        }
    }
}

/// Why an evaluation has no meridian or a solve failed (internal; callers
/// turn it into a [`ModelError`](crate::model::ModelError)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Fail {
    /// R <= Rp: no positive tension (Eq. 12).
    Radius,
    /// c >= R/4: no real meridian.
    NoMeridian,
    /// The meridian does not reach rho = Rp (or Rc).
    Unreachable,
    /// gamma > 2 sigma: Young-Dupre has no angle (complete wetting).
    Wetting,
    /// Free contact with p < 0 or adhesion with p <= 0.
    Parameter,
    /// Newton on R did not converge.
    NoConvergence,
    /// Newton converged to a root of the area condition on another branch.
    OtherBranch,
}

/// One evaluation at (p, R): every quantity of the free part and the area
/// residual (model units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Eval<N> {
    pub(super) r: N,
    pub(super) sigma: N,
    pub(super) c: N,
    pub(super) rc: N,
    pub(super) sin_c: N,
    pub(super) cos_c: N,
    pub(super) s_free: N,
    pub(super) d: N,
    pub(super) a_free: N,
    pub(super) v_free: N,
    pub(super) lp: N,
    pub(super) area: N,
    pub(super) residual: N,
    pub(super) force: N,
    pub(super) face: N,
}

impl Eval<Dual> {
    /// The values without their derivatives.
    pub(super) fn map_value(&self) -> Eval<f64> {
        Eval {
            r: self.r.v,
            sigma: self.sigma.v,
            c: self.c.v,
            rc: self.rc.v,
            sin_c: self.sin_c.v,
            cos_c: self.cos_c.v,
            s_free: self.s_free.v,
            d: self.d.v,
            a_free: self.a_free.v,
            v_free: self.v_free.v,
            lp: self.lp.v,
            area: self.area.v,
            residual: self.residual.v,
            force: self.force.v,
            face: self.face.v,
        }
    }

    pub(super) fn map(self, g: impl Fn(Dual) -> Dual) -> Eval<Dual> {
        Eval {
            r: g(self.r),
            sigma: g(self.sigma),
            c: g(self.c),
            rc: g(self.rc),
            sin_c: g(self.sin_c),
            cos_c: g(self.cos_c),
            s_free: g(self.s_free),
            d: g(self.d),
            a_free: g(self.a_free),
            v_free: g(self.v_free),
            lp: g(self.lp),
            area: g(self.area),
            residual: g(self.residual),
            force: g(self.force),
            face: g(self.face),
        }
    }
}

// ---------------------------------------------------------------------------
// The f = 0 state in closed form.

/// The f = 0 free part: a spherical zone of radius R (c = 0 in Eq. 11).
#[derive(Clone, Copy, Debug)]
pub(super) struct Sphere {
    pub(super) r: f64,
    pub(super) sigma: f64,
    pub(super) rc: f64,
    pub(super) psi_c: f64,
    pub(super) d: f64,
    pub(super) s_free: f64,
    pub(super) v_free: f64,
    pub(super) lp: f64,
    pub(super) area: f64,
    residual: f64,
}

impl Model {
    /// The zone from the contact edge to the pipette on a sphere of radius
    /// R. Fixed: psi_c = asin(Rc / R); free: a point (Rc = 0); adhesion:
    /// psi_c = acos(1 - gamma / sigma) (Eq. 18), Rc = R sin psi_c (Eq. 19 at
    /// f = 0), past the equator when psi_c > 90 deg.
    pub(super) fn sphere(&self, r: f64) -> Result<Sphere, Fail> {
        let rp = self.rp;
        if !(r > rp) {
            return Err(Fail::Radius);
        }
        let sigma = self.tension(r);
        // hc: signed height of the contact edge below the equator (R cos psi_c).
        let (rc, psi_c, hc) = match self.law {
            Law::Fixed { rc } => {
                if !(rc < r) {
                    return Err(Fail::Unreachable);
                }
                (rc, (rc / r).asin(), ((r - rc) * (r + rc)).sqrt())
            }
            Law::Free => (0.0, 0.0, r),
            Law::Adhesion { gamma } => {
                let cos = 1.0 - gamma / sigma;
                if !(cos >= -1.0) {
                    return Err(Fail::Wetting);
                }
                let psi = cos.acos();
                let rc = r * psi.sin();
                if cos < 0.0 && !(rc > rp) {
                    return Err(Fail::Unreachable);
                }
                (rc, psi, r * cos)
            }
        };
        let hp = ((r - rp) * (r + rp)).sqrt();
        let d = hc + hp;
        // Arc length R (psi_p - psi_c), psi_p = pi - asin(Rp / R).
        let s_free = r * (PI - (rp / r).asin() - psi_c);
        let a_free = TAU * r * d;
        let v_free = PI * (r * r * d - (hc.powi(3) + hp.powi(3)) / 3.0);
        let lp = self.projection(v_free);
        let area = PI * rc * rc + a_free + TAU * rp * lp;
        Ok(Sphere {
            r,
            sigma,
            rc,
            psi_c,
            d,
            s_free,
            v_free,
            lp,
            area,
            residual: area - self.required_area(sigma),
        })
    }

    /// The root in R of the f = 0 area condition nearest R0 = 1, |R - R0|
    /// least (with K_A a second root sits near R = Rp, where the tension
    /// diverges, or on the other side of R0 at pressures far from the
    /// reference one).
    pub(super) fn zero_radius(&self) -> Result<f64, Fail> {
        let f = |r: f64| self.sphere(r).map(|s| s.residual);
        let start = f(1.0).ok().map(|v| (1.0, v));
        if let Some((_, 0.0)) = start {
            return Ok(1.0);
        }
        // Per side (above R0, below R0): the last sample, the one before
        // it, whether the scan goes on, the direction.
        type Sample = Option<(f64, f64)>;
        let mut sides: [(Sample, Sample, bool, f64); 2] =
            [(start, None, true, 1.0), (start, None, true, -1.0)];
        // The last probe below R0 lies just above Rp (the shooting's scan
        // starts at Rp (1 + 1e-6) too).
        let bottom = self.rp * (1.0 + 1e-6);
        for k in 0..400 {
            // Steps equal in R on both sides, so that the first bracket
            // holds the root nearest R0 (as the shooting picks it).
            let delta = 1e-6 * 1.1f64.powi(k);
            let mut found: Option<f64> = None;
            for (last, before, alive, sign) in sides.iter_mut() {
                if !*alive {
                    continue;
                }
                let mut r = 1.0 + *sign * delta;
                if r > 1e6 {
                    *alive = false;
                    continue;
                }
                if r <= bottom {
                    *alive = false;
                    match *last {
                        Some((r1, _)) if r1 > bottom => r = bottom,
                        _ => continue,
                    }
                }
                let v = match f(r) {
                    Ok(v) => v,
                    Err(_) => {
                        if last.is_some() {
                            *alive = false;
                        }
                        continue;
                    }
                };
                let root = match (*before, *last) {
                    (_, Some((r1, v1))) if v1 * v <= 0.0 => Some(brent(&f, r1, v1, r, v)?),
                    // |F| at a minimum between samples of one sign: two
                    // roots close together (near a fold of the f = 0
                    // condition in pressure) may hide between them.
                    (Some((r0, v0)), Some((_, v1)))
                        if v0 * v1 > 0.0 && v1.abs() < v0.abs() && v1.abs() < v.abs() =>
                    {
                        close_pair(&f, (r0, v0), r)?
                    }
                    _ => None,
                };
                if let Some(root) = root {
                    if found.is_none_or(|g| (root - 1.0).abs() < (g - 1.0).abs()) {
                        found = Some(root);
                    }
                }
                *before = *last;
                *last = Some((r, v));
            }
            if let Some(root) = found {
                return Ok(root);
            }
            if sides.iter().all(|side| !side.2) {
                break;
            }
        }
        Err(Fail::NoConvergence)
    }
}

/// Between `a` (the sample nearer R0, residual of sign s) and `b`, where
/// |F| has a minimum without a change of sign at the samples: golden-section
/// search of s F for a point where F changes sign, and then the root
/// between `a` and that point (the nearer of the pair).
fn close_pair(
    f: &impl Fn(f64) -> Result<f64, Fail>,
    a: (f64, f64),
    b: f64,
) -> Result<Option<f64>, Fail> {
    let (ra, fa) = a;
    let s = fa.signum();
    let g = |r: f64| f(r).map(|v| s * v);
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut lo, mut hi) = (ra, b);
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (Ok(mut g1), Ok(mut g2)) = (g(x1), g(x2)) else {
        return Ok(None);
    };
    for _ in 0..100 {
        for (x, gx) in [(x1, g1), (x2, g2)] {
            if gx <= 0.0 {
                return brent(f, ra, fa, x, s * gx).map(Some);
            }
        }
        if (hi - lo).abs() <= 1e-15 * hi.abs().max(1.0) {
            break;
        }
        if g1 < g2 {
            hi = x2;
            (x2, g2) = (x1, g1);
            x1 = hi - INV_PHI * (hi - lo);
            let Ok(v) = g(x1) else { return Ok(None) };
            g1 = v;
        } else {
            lo = x1;
            (x1, g1) = (x2, g2);
            x2 = lo + INV_PHI * (hi - lo);
            let Ok(v) = g(x2) else { return Ok(None) };
            g2 = v;
        }
    }
    Ok(None)
}

/// Brent's root finder on a sign-changing bracket, to full precision.
fn brent(
    f: &impl Fn(f64) -> Result<f64, Fail>,
    a0: f64,
    fa0: f64,
    b0: f64,
    fb0: f64,
) -> Result<f64, Fail> {
    let (mut a, mut fa, mut b, mut fb) = (a0, fa0, b0, fb0);
    if fa == 0.0 {
        return Ok(a);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb == 0.0 {
            return Ok(b);
        }
        if fb * fc > 0.0 {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs();
        let m = 0.5 * (c - b);
        if m.abs() <= tol {
            return Ok(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol * m.signum() };
        fb = f(b)?;
    }
    Err(Fail::NoConvergence)
}
