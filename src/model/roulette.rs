//! A second exact solver, independent of the ODE shooting: the meridian from
//! its first integral.
//!
//! Eq. 11 is a first integral of the shape equation Eq. 13,
//! `rho sin(psi) = rho^2 / R + c` with `c = f / (2 pi sigma)`, so once the
//! curvature radius R (and with it sigma, Eq. 12) is known the whole free
//! meridian is a Delaunay roulette (unduloid for c > 0, sphere for c = 0,
//! nodoid for c < 0) and its arc length, axial extension (Eq. 3), area
//! (Eq. 1) and volume (Eq. 2) are one-dimensional quadratures. What is left
//! is one equation in R (the area condition, or Eq. 16 with K_A) for every
//! value of a contact parameter p: the states are the curve F(R, p) = 0 in
//! the plane, and the branch of it through the f = 0 sphere.
//!
//! # The quadrature
//!
//! `sin(psi) <= 1` confines the meridian to `a <= rho <= b`, with
//! `b = (R + sqrt(R^2 - 4 c R)) / 2` the equator (psi = 90 deg) and
//! `a = |c| R / b` the neck (psi = 90 deg, c > 0) or the nodoid's inner
//! turning point (psi = -90 deg, c < 0); for c = 0 (a sphere) a = 0. Both
//! cases give `(R rho cos psi)^2 = (rho^2 - a^2)(b^2 - rho^2)`. With
//! `rho = a + (b - a) sin^2(phi / 2)` the factor `(rho - a)(b - rho)`
//! cancels against `drho`, and with `w = 1 / sqrt((rho + a)(rho + b))`
//!
//! ```text
//! ds = R rho w dphi,  dD = (rho^2 + c R) w dphi,
//! dA = 2 pi R rho^2 w dphi,  dV = pi rho^2 (rho^2 + c R) w dphi,
//! ```
//!
//! smooth through the equator, the neck and (unlike the signed-neck form
//! `rho_- = c R / rho_+`, which agrees with this one for c >= 0) through
//! psi = -90 deg, the rod wrap of a glued push. phi runs in the direction of
//! the arc length: (0, pi) where rho grows (cos psi > 0), (pi, 2 pi) or
//! (-pi, 0) where it shrinks. The pipette is reached with rho shrinking,
//! phi_p in (pi, 2 pi]; the contact edge lies where rho = Rc with the sign
//! of cos(psi_c) carried explicitly (`sin phi_c ~ cos psi_c`), so a glued
//! contact passes psi_c = 90 deg (at the neck, phi_c = 0) without losing
//! the branch. The interval is split at phi = 0 and pi and integrated by
//! adaptive Gauss-Kronrod (7/15 points, bisection where the two orders
//! disagree).
//!
//! # Derivatives
//!
//! Every evaluation carries exact first derivatives with respect to R and p
//! (forward-mode dual numbers through the quadrature, the integration limits
//! included), so the branch's tangent (-F_p, F_R) and every derivative along
//! it (the stiffness `df/dD = (df/ds) / (dD/ds)`) come without finite
//! differences.
//!
//! # Following the branch
//!
//! The branch is walked from f = 0 by pseudo-arclength continuation in the
//! plane (R, p / ps) (ps the scale of p): tangent predictor, Newton on
//! [F; t . (x - x0) - ds] as corrector, steps refused where the tangent
//! turns too far. So it passes folds in p (where dp/ds = 0, F_R = 0, and
//! continuation in p would stop) as easily as folds in f or D. Each side
//! (push; pull under force, deflection or displacement control) is walked
//! once, to its first limit, a margin's crossing pinned down by regula falsi
//! along the arc, and stored; a solve that the fast path (Newton on
//! (R, p) from the f = 0 tangent, accepted only before any fold in p) does
//! not settle is found in the stored piece where its target is reached. The
//! direction of each side in p is read off the force along the f = 0
//! tangent.
//!
//! Model units: lengths in R0 (the reference `cell_radius`), pressures in
//! the current suction pressure dp, so tension is in dp R0 and force in
//! dp R0^2. Everything public is SI.

use std::f64::consts::PI;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::{Arc, OnceLock};

use serde::Serialize;

use super::error::ModelError;
use super::solver::ModelScene;
use super::stiffness::ZeroForceGeometry;
use super::Contact;

const TAU: f64 = 2.0 * PI;

/// Default relative tolerance of the quadrature: a panel is accepted when
/// its 7- and 15-point results differ by less than `tol` times the natural
/// scale (R, R, R^2, R^3) per unit of phi / (2 pi). The 15-point result is
/// then far more accurate than that difference (about 1e-16 relative).
pub const DEFAULT_TOLERANCE: f64 = 1e-10;

/// Newton on R stops when the step falls below this (in R0); the last step
/// is applied to every quantity to first order, leaving O(step^2).
const NEWTON_STEP: f64 = 1e-9;
const NEWTON_ITERATIONS: usize = 30;
/// Newton iterations of the pseudo-arclength corrector before the step is
/// refused (and halved).
const ARC_ITERATIONS: usize = 16;
/// Largest turn of the branch's tangent over one continuation step (rad).
const MAX_TURN: f64 = 0.2;
/// Longest continuation step (in the (R, p / ps) plane, R in R0).
const MARCH_STEP: f64 = 0.05;
/// Shortest: no state this close beyond a point ends the branch there.
const MIN_STEP: f64 = 1e-14;
/// The first piece of a free contact's branch, continued in p from the
/// singular f = 0 point (p = Rc^2 in units of Rp^2).
const SINGULAR_STEP: f64 = 1e-3;
/// The quadrature's force error per tol^1.5 (relative), and the rounding
/// floors of the force (relative) and of the deflection (in R0).
const QUADRATURE_ERROR: f64 = 100.0;
const ROUNDING_FORCE: f64 = 1e-13;
const ROUNDING_DEFLECTION: f64 = 1e-15;
/// What a Newton step of length s leaves, per s^2 (relative, and in R0).
const NEWTON_CURVATURE: f64 = 100.0;
/// A warm solve stops at a Newton step this short (in R0): from the tangent
/// predictor of the previous sample the first step is usually shorter, so
/// one quadrature settles a sample; the O(step^2) it leaves is in
/// [`Roulette::error_bound`].
const WARM_NEWTON_STEP: f64 = 1e-6;
/// Longest tangent step (in the (R, p / ps) plane) a warm start takes
/// from the previous solution; farther targets are solved cold.
const WARM_REACH: f64 = 2.0 * MARCH_STEP;
/// Most continuation steps on one side of the branch.
const MAX_STEPS: usize = 5000;
/// Deepest bisection of a quadrature panel (the integrands are never
/// singular on the path, so this is a safety net only).
const MAX_DEPTH: u32 = 48;
/// Gauss-Kronrod panels one evaluation may spend (a smooth state at
/// tolerance 1e-14 takes tens): past it the point is refused, so that a
/// Newton iterate thrown far from the branch (an absurd target) costs
/// about a millisecond, not 2^MAX_DEPTH panels.
const MAX_PANELS: u32 = 4096;

// ---------------------------------------------------------------------------
// Numbers with exact first derivatives.

/// What the evaluation needs of a number: plain `f64`, or [`Dual`] carrying
/// d/dR and d/dp.
trait Num:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    fn cst(x: f64) -> Self;
    fn v(self) -> f64;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn recip(self) -> Self;
    /// 1 / sqrt(self).
    fn rsqrt(self) -> Self;
}

impl Num for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn v(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn recip(self) -> Self {
        1.0 / self
    }
    fn rsqrt(self) -> Self {
        1.0 / f64::sqrt(self)
    }
}

/// A value with its derivatives with respect to R (`r`) and the contact
/// parameter (`p`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dual {
    v: f64,
    r: f64,
    p: f64,
}

impl Dual {
    fn new(v: f64, r: f64, p: f64) -> Dual {
        Dual { v, r, p }
    }
    fn chain(self, v: f64, d: f64) -> Dual {
        Dual::new(v, self.r * d, self.p * d)
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.r + o.r, self.p + o.p)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.r - o.r, self.p - o.p)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(
            self.v * o.v,
            self.r * o.v + self.v * o.r,
            self.p * o.v + self.v * o.p,
        )
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual::new(q, (self.r - q * o.r) / o.v, (self.p - q * o.p) / o.v)
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.r, -self.p)
    }
}
impl Add<f64> for Dual {
    type Output = Dual;
    fn add(self, o: f64) -> Dual {
        Dual::new(self.v + o, self.r, self.p)
    }
}
impl Sub<f64> for Dual {
    type Output = Dual;
    fn sub(self, o: f64) -> Dual {
        Dual::new(self.v - o, self.r, self.p)
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, o: f64) -> Dual {
        Dual::new(self.v * o, self.r * o, self.p * o)
    }
}
impl Div<f64> for Dual {
    type Output = Dual;
    fn div(self, o: f64) -> Dual {
        Dual::new(self.v / o, self.r / o, self.p / o)
    }
}

impl Num for Dual {
    fn cst(x: f64) -> Self {
        Dual::new(x, 0.0, 0.0)
    }
    fn v(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c)
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s)
    }
    fn atan2(self, x: Self) -> Self {
        let n = x.v * x.v + self.v * self.v;
        Dual::new(
            self.v.atan2(x.v),
            (x.v * self.r - self.v * x.r) / n,
            (x.v * self.p - self.v * x.p) / n,
        )
    }
    fn recip(self) -> Self {
        let q = 1.0 / self.v;
        self.chain(q, -q * q)
    }
    fn rsqrt(self) -> Self {
        let q = 1.0 / self.v.sqrt();
        self.chain(q, -0.5 * q * q * q)
    }
}

// ---------------------------------------------------------------------------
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

/// One 15-point Kronrod panel on [x0, x1] of `f(x) dx` (before scaling by
/// the half-width) and the magnitude of its difference to the 7-point Gauss
/// result.
fn gk15<N: Num, F: Fn(N) -> [N; 4]>(f: &F, x0: N, x1: N) -> ([N; 4], [f64; 4]) {
    let half = (x1 - x0) * 0.5;
    let mid = (x0 + x1) * 0.5;
    let mut k = [N::cst(0.0); 4];
    let mut g = [0.0; 4];
    for (j, (&x, &wk)) in GK_NODES.iter().zip(GK_KRONROD.iter()).enumerate() {
        let pts: &[N] = if j == 7 {
            &[mid]
        } else {
            &[mid - half * x, mid + half * x]
        };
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

/// Adaptive Gauss-Kronrod of `f` over [x0, x1], added to `acc`. A panel is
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

// ---------------------------------------------------------------------------
// The scene in model units.

/// Contact law with the model's contact parameter p.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Law {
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
struct Model {
    rp: f64,
    v0: f64,
    a0: f64,
    /// K_A in dp R0, 0 = constant area.
    ka: f64,
    /// A_ref of Eq. 16 (A0 / (1 + sigma0 / K_A)).
    a_ref: f64,
    /// k of a series transducer in dp R0, 0 = none.
    k_series: f64,
    law: Law,
    /// Scale of the contact parameter p (1 for psi_c, Rp^2 for a free
    /// contact's Rc^2, Rp for an adhesive contact's Rc): arc lengths are
    /// taken in the (R, p / ps) plane.
    ps: f64,
    tol: f64,
    /// The sign of dF/dR at the f = 0 root (0 until known). A root where
    /// the area residual F crosses zero the other way is another branch
    /// (with K_A the one near R = Rp, where the tension diverges).
    fr_sign: f64,
}

/// Why an evaluation has no meridian or a solve failed (internal; callers
/// turn it into a [`ModelError`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fail {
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
struct Eval<N> {
    r: N,
    sigma: N,
    c: N,
    rc: N,
    sin_c: N,
    cos_c: N,
    s_free: N,
    d: N,
    a_free: N,
    v_free: N,
    lp: N,
    area: N,
    residual: N,
    force: N,
    face: N,
}

impl Eval<Dual> {
    fn map(self, g: impl Fn(Dual) -> Dual) -> Eval<Dual> {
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

impl Model {
    /// Eq. 12: sigma = (dp / 2) R Rp / (R - Rp), in units of dp R0.
    fn tension<N: Num>(&self, r: N) -> N {
        r * self.rp / ((r - self.rp) * 2.0)
    }

    /// The area the cell must have at tension sigma: A0, or with K_A Eq. 16
    /// solved for A: A_ref (1 + sigma / K_A).
    fn required_area<N: Num>(&self, sigma: N) -> N {
        if self.ka > 0.0 {
            (sigma / self.ka + 1.0) * self.a_ref
        } else {
            N::cst(self.a0)
        }
    }

    /// Eq. 2 solved for Lp: V0 = V_free + pi Rp^2 Lp - pi Rp^3 / 3.
    fn projection<N: Num>(&self, v_free: N) -> N {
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
    fn eval<N: Num>(&self, p: N, r: N) -> Result<Eval<N>, Fail> {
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
        // The pipette, reached with rho shrinking: phi_p in (pi, 2 pi).
        let phi_p = -(N::cst(rp) - a).sqrt().atan2((b - rp).sqrt()) * 2.0 + TAU;
        // The contact edge: cos phi = (a + b - 2 rho) / (b - a),
        // sin phi = 2 R rho cos psi / ((b - a) sqrt((rho + a)(rho + b))).
        let phi_c = if rc.v() == 0.0 {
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
        if !(phi_c.v() < phi_p.v()) {
            return Err(Fail::Unreachable);
        }
        let cr = c * r;
        let width = b - a;
        let integrand = |phi: N| -> [N; 4] {
            let s = (phi * 0.5).sin();
            let rho = a + width * (s * s);
            let w = ((rho + a) * (rho + b)).rsqrt();
            let rho2 = rho * rho;
            // R rho sin(psi) = rho^2 + c R (Eq. 11).
            let lift = rho2 + cr;
            [r * rho * w, lift * w, rho2 * w, rho2 * lift * w]
        };
        let rv = r.v();
        let scale = [rv, rv, rv * rv, rv * rv * rv];
        let mut acc = [N::cst(0.0); 4];
        let mut from = phi_c;
        let mut budget = MAX_PANELS;
        for knot in [0.0, PI] {
            if from.v() < knot && knot < phi_p.v() {
                let piece = (from, N::cst(knot));
                integrate(&integrand, piece, self.tol, scale, &mut acc, &mut budget)?;
                from = N::cst(knot);
            }
        }
        let piece = (from, phi_p);
        integrate(&integrand, piece, self.tol, scale, &mut acc, &mut budget)?;
        let [s_free, d, a_sum, v_sum] = acc;
        let a_free = r * a_sum * TAU; // Eq. 1, free part
        let v_free = v_sum * PI; // Eq. 2, free part
        let lp = self.projection(v_free);
        // Eq. 1: A = pi Rc^2 + A_free + 2 pi Rp Lp.
        let area = rc * rc * PI + a_free + lp * (TAU * rp);
        let residual = area - self.required_area(sigma);
        Ok(Eval {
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
        })
    }
}

// ---------------------------------------------------------------------------
// The f = 0 state in closed form.

/// The f = 0 free part: a spherical zone of radius R (c = 0 in Eq. 11).
#[derive(Clone, Copy, Debug)]
struct Sphere {
    r: f64,
    sigma: f64,
    rc: f64,
    psi_c: f64,
    d: f64,
    s_free: f64,
    v_free: f64,
    lp: f64,
    area: f64,
    residual: f64,
}

impl Model {
    /// The zone from the contact edge to the pipette on a sphere of radius
    /// R. Fixed: psi_c = asin(Rc / R); free: a point (Rc = 0); adhesion:
    /// psi_c = acos(1 - gamma / sigma) (Eq. 18), Rc = R sin psi_c (Eq. 19 at
    /// f = 0), past the equator when psi_c > 90 deg.
    fn sphere(&self, r: f64) -> Result<Sphere, Fail> {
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
    fn zero_radius(&self) -> Result<f64, Fail> {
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

// ---------------------------------------------------------------------------
// Points on the branch.
//
// The branch is the curve F(R, p) = 0 (F the area residual) through the
// f = 0 state. It is followed by pseudo-arclength in the plane (R, p / ps),
// ps the scale of the contact parameter, so that it passes folds in p
// (where F_R = 0 and dR/dp diverges) as easily as folds in f or D. Every
// point carries the branch's unit tangent in that plane, oriented in the
// direction of travel away from f = 0, so derivatives along the branch
// (dq/ds) have the sign of q's change along it.

/// A solved state: the area condition holds, all quantities carry their
/// derivatives, and (`tr`, `tp`) = (dR/ds, dp/ds) is the oriented unit
/// tangent of the branch (s the arc length in the (R, p / ps) plane).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    p: f64,
    tr: f64,
    tp: f64,
    e: Eval<Dual>,
    /// The f = 0 point of a free contact, where d/dp diverges (Rc = sqrt(p)).
    singular: bool,
}

impl Point {
    /// The derivative of q along the branch: dq/ds = q_R dR/ds + q_p dp/ds.
    fn total(&self, q: Dual) -> f64 {
        q.r * self.tr + q.p * self.tp
    }

    /// dR/dp along the branch (infinite at a fold in p).
    fn dr_dp(&self) -> f64 {
        self.tr / self.tp
    }

    /// Which way along the branch the oriented tangent runs: +1 along the
    /// curve's own normal-rotated gradient (-F_p, F_R), -1 against it.
    /// That field is continuous along a regular piece of F = 0, through
    /// folds in p, f and D, so a step keeps the sign; two pieces that come
    /// close without meeting (an imperfect crossing, at fixed p two roots
    /// where F crosses zero opposite ways) have opposite signs there, so a
    /// step that jumps between them flips it.
    fn handedness(&self, ps: f64) -> f64 {
        let f = self.e.residual;
        (self.tr * -f.p + self.tp * f.r / (ps * ps)).signum()
    }

    /// The same point with its tangent pointing towards increasing p when
    /// `sign` > 0 (decreasing when < 0).
    fn towards(mut self, sign: f64) -> Point {
        if self.tp * sign < 0.0 {
            self.tr = -self.tr;
            self.tp = -self.tp;
        }
        self
    }
}

impl Model {
    /// The unit tangent (dR/ds, dp/ds) of F = 0 from F's derivatives,
    /// oriented to have a positive scalar product with `orient` (both in
    /// (dR, dp) components; the product taken in the (R, p / ps) plane).
    fn tangent(&self, f: Dual, orient: (f64, f64)) -> (f64, f64) {
        let ps = self.ps;
        // (dR, dp / ps) is proportional to (-F_p ps, F_R).
        let (a, b) = (-f.p * ps, f.r);
        let n = a.hypot(b);
        let (tr, tp) = (a / n, b / n * ps);
        if self.dot((tr, tp), orient) < 0.0 {
            (-tr, -tp)
        } else {
            (tr, tp)
        }
    }

    /// The scalar product of two (dR, dp) vectors in the (R, p / ps) plane.
    fn dot(&self, u: (f64, f64), v: (f64, f64)) -> f64 {
        u.0 * v.0 + u.1 * v.1 / (self.ps * self.ps)
    }

    /// A converged evaluation at (p, R) whose last Newton step (dr, dp) is
    /// applied to every quantity to first order, with its tangent.
    fn point(&self, e: Eval<Dual>, p: f64, step: (f64, f64), orient: (f64, f64)) -> Point {
        let (dr, dp) = step;
        let (tr, tp) = self.tangent(e.residual, orient);
        Point {
            p: p + dp,
            tr,
            tp,
            e: e.map(|q| Dual::new(q.v + q.r * dr + q.p * dp, q.r, q.p)),
            singular: false,
        }
    }

    /// Newton on the area residual in R at fixed p, from `r`; the tangent
    /// towards increasing p for `sign` > 0. Only roots where F rises with R
    /// as at f = 0 are accepted: continuation in p cannot pass a fold in p.
    fn correct(&self, p: f64, mut r: f64, sign: f64) -> Result<Point, Fail> {
        let mut last_good: Option<f64> = None;
        for _ in 0..NEWTON_ITERATIONS {
            let e = match self.eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0)) {
                Ok(e) => e,
                Err(err) => match last_good {
                    Some(g) => {
                        r = 0.5 * (r + g);
                        continue;
                    }
                    None => return Err(err),
                },
            };
            let f = e.residual;
            let dr = -f.v / f.r;
            if !dr.is_finite() {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= NEWTON_STEP {
                if f.r * self.fr_sign < 0.0 {
                    return Err(Fail::OtherBranch);
                }
                return Ok(self.point(e, p, (dr, 0.0), (0.0, sign)));
            }
            last_good = Some(r);
            // Stay above R = Rp, where the tension diverges.
            let room = r - self.rp;
            r += dr.clamp(-0.5 * room, room);
        }
        Err(Fail::NoConvergence)
    }

    /// Continuation in p from a branch point to parameter `p` (tangent
    /// predictor, Newton corrector, the step halved where the corrector
    /// fails or lands far from the prediction); the tangents towards
    /// increasing p for `sign` > 0. Fails at a fold in p.
    fn track(&self, from: &Point, p: f64, sign: f64) -> Result<Point, Fail> {
        let mut cur = *from;
        let mut h = p - from.p;
        let mut err = Fail::NoConvergence;
        for _ in 0..200 {
            if cur.p == p {
                return Ok(cur);
            }
            let next = if (p - cur.p).abs() <= h.abs() {
                p
            } else {
                cur.p + h
            };
            let guess = cur.e.r.v + cur.dr_dp() * (next - cur.p);
            match self.correct(next, guess, sign) {
                Ok(pt) if cur.singular || (pt.e.r.v - guess).abs() <= 0.05 * (guess - self.rp) => {
                    cur = pt;
                    h *= 2.0;
                    continue;
                }
                Ok(_) => {}
                Err(e) => err = e,
            }
            h *= 0.5;
            if h.abs() <= 1e-13 * (1.0 + p.abs()) {
                return Err(err);
            }
        }
        Err(err)
    }

    /// The pseudo-arclength corrector: the point of F = 0 on the line
    /// a . (x - x_from) = u (a in (dR, dp) components, the product in the
    /// (R, p / ps) plane), by Newton on [F; a . (x - x_from) - u] from
    /// `start`; its tangent oriented along `from`'s. Regular at folds in p
    /// (and in anything else) as long as a is not normal to the branch.
    fn arc(&self, from: &Point, a: (f64, f64), u: f64, start: (f64, f64)) -> Result<Point, Fail> {
        let (r0, p0) = (from.e.r.v, from.p);
        let (ar, ap) = (a.0, a.1 / (self.ps * self.ps));
        let (mut r, mut p) = start;
        for _ in 0..ARC_ITERATIONS {
            let e = self.eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0))?;
            let f = e.residual;
            let h = ar * (r - r0) + ap * (p - p0) - u;
            let det = f.r * ap - f.p * ar;
            let mut dr = (h * f.p - f.v * ap) / det;
            let mut dp = (f.v * ar - h * f.r) / det;
            if !(dr.is_finite() && dp.is_finite()) {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= NEWTON_STEP && dp.abs() <= NEWTON_STEP * self.ps {
                return Ok(self.point(e, p, (dr, dp), (from.tr, from.tp)));
            }
            // Stay above R = Rp and (free contact) at p >= 0.
            let room = r - self.rp;
            let mut scale: f64 = 1.0;
            if dr < -0.5 * room {
                scale = scale.min(-0.5 * room / dr);
            }
            if self.law == Law::Free && p + dp < 0.0 {
                scale = scale.min(-0.75 * p / dp);
            }
            dr *= scale;
            dp *= scale;
            r += dr;
            p += dp;
        }
        Err(Fail::NoConvergence)
    }

    /// One step of length ds along the branch from `from` (tangent
    /// predictor, `arc` corrector), accepted only where the tangent turns
    /// by less than MAX_TURN, the corrector lands near the prediction and
    /// the handedness holds: a step that jumps to another part of the curve
    /// is refused.
    fn step(&self, from: &Point, ds: f64) -> Result<Point, Fail> {
        let start = (from.e.r.v + ds * from.tr, from.p + ds * from.tp);
        let pt = self.arc(from, (from.tr, from.tp), ds, start)?;
        let turn = self.dot((from.tr, from.tp), (pt.tr, pt.tp));
        let off = (pt.e.r.v - start.0).hypot((pt.p - start.1) / self.ps);
        let same_piece = from.singular || pt.handedness(self.ps) == from.handedness(self.ps);
        if turn >= MAX_TURN.cos() && off <= MAX_TURN * ds && same_piece {
            Ok(pt)
        } else {
            Err(Fail::NoConvergence)
        }
    }
}

// ---------------------------------------------------------------------------
// The public solver.

/// What ends a branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RouletteLimit {
    /// sin(psi_p) = Rp/R + c/Rp reaches 0 (Eq. 11 at the pipette): the
    /// membrane lies on the pipette's front face. For a free contact without
    /// adhesion (psi_c = 0) this is exactly Rc = Rp.
    PipetteFace,
    /// Glued contact pushed (a flat-tipped rod): psi_c = -90 deg.
    RodWrap,
    /// Lp = Rp: the projection inside the pipette runs out.
    ProjectionExhausted,
    /// Glued pull: the fold df/dpsi_c = 0 (f_max), or the end of the
    /// meridians where sin(psi_p) reaches 1 (the pipette at the equator, or
    /// for a contact wider than the pipette at the neck) and the force
    /// turns with them.
    ForceMaximum,
    /// Adhesion: Rc = R sin(psi_c) / 2 (Eq. 21), the force there is f* (Eq. 20).
    Unbinding,
    /// Pulled, sin(psi_p) reaches 1: the cell's equator at the pipette
    /// mouth (for a contact wider than the pipette, the neck); beyond it the
    /// meridian would meet Rp with rho growing and the membrane peel off the
    /// pipette wall (or no meridian reaches Rp). Under force control of a
    /// glued pull the force turns there: ForceMaximum.
    EquatorAtMouth,
    /// The controlled quantity turns (on a push: the force's most negative
    /// value), the contact angle passes 180 deg, R comes within RIGID of Rp
    /// (the tension diverging), or the meridians cease to exist (no state
    /// however close beyond). Folds in the contact parameter are no end.
    BranchEnd,
}

/// The quantity a solve controls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    Force,
    Deflection,
    Displacement,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Push,
    Pull(Target),
}

#[derive(Clone, Copy, Debug)]
struct Limit {
    kind: RouletteLimit,
    point: Point,
}

/// How a piece of the branch between two stored points is parametrised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Seg {
    /// By p itself (continuation in p): the first piece from a free
    /// contact's f = 0 point, where d/dp diverges.
    P,
    /// By u = t_a . (x - x_a), the arc length along the tangent t_a of the
    /// piece's first point a (pseudo-arclength).
    Arc,
}

/// One side of the branch from f = 0, as walked to its first limit:
/// `pts[0]` is the f = 0 point, `pts[i + 1]` lies on piece `segs[i]` from
/// `pts[i]`, and the last point is the limit's where there is one.
#[derive(Clone, Debug, Default)]
struct Branch {
    pts: Vec<Point>,
    segs: Vec<Seg>,
    limit: Option<Limit>,
}

type Cached = Arc<OnceLock<Result<Branch, ModelError>>>;

/// A solved state (SI; angles in rad), with the keys of `bfp solve --json`
/// plus the pipette-face sine, the local stiffness and the contact parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RouletteState {
    /// f (N), > 0 pulls.
    pub force: f64,
    /// dD = D - D0 (m).
    pub deflection: f64,
    /// X = dD + f / k with a series transducer of stiffness k, else dD (m).
    pub displacement: f64,
    /// D, Eq. 3: the axial extension of the free part (m).
    pub extension: f64,
    /// D0: D at f = 0 in the same scene and pressure (m).
    pub extension_at_zero_force: f64,
    /// R of Eq. 12 (m).
    pub curvature_radius: f64,
    /// Arc length from the axis to the pipette mouth, contact disk included:
    /// Rc + the free arc length (m).
    pub contour_length: f64,
    /// Lp from the volume condition, Eq. 2 (m).
    pub projection_length: f64,
    /// sigma, Eq. 12 (N/m).
    pub tension: f64,
    /// Rc (m).
    pub contact_radius: f64,
    /// psi_c at the contact edge (rad).
    pub contact_angle: f64,
    /// A, Eq. 1 (m^2).
    pub area: f64,
    /// V, Eq. 2 (m^3).
    pub volume: f64,
    /// sin(psi_p) = Rp/R + c/Rp (Eq. 11 at the pipette); >= 0 in the domain.
    #[serde(skip)]
    pub face_sine: f64,
    /// df/dD along the branch (N/m), from the exact derivatives of the
    /// quadrature (0 at f = 0 for a free point contact, where dD/df diverges
    /// logarithmically).
    pub stiffness: f64,
    /// On the pulling side past the force maximum (df/dD < 0).
    pub past_force_maximum: bool,
    /// The contact parameter: psi_c (rad) for a fixed contact, Rc (m) for a
    /// free one.
    #[serde(skip)]
    pub contact_parameter: f64,
    /// The last Newton step of the solve (in R0 and p / ps), applied to
    /// first order: the state is off by O(step^2) ([`Roulette::error_bound`]).
    #[serde(skip)]
    pub newton_step: f64,
    /// Where the solve ended on the branch, to warm-start the next one
    /// ([`Roulette::solve_displacement_from`]).
    #[serde(skip)]
    pub warm: Warm,
}

/// Where a solve ended on the branch from f = 0: the point (R, p) with its
/// oriented tangent, and the side it lies on. Opaque: only a solve of the
/// same [`Roulette`] reads it (a warm start from another scene or pressure
/// is harmless but useless: the checks refuse it and the solve goes cold).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Warm(Option<WarmPoint>);

#[derive(Clone, Copy, Debug, PartialEq)]
struct WarmPoint {
    pt: Point,
    pull: bool,
}

/// One scene at one suction pressure, solved by quadrature of the Delaunay
/// meridian (see the module documentation). Its f = 0 state is solved in
/// [`Roulette::new`]; the limits are found on first use and cached.
#[derive(Clone, Debug)]
pub struct Roulette {
    scene: ModelScene,
    m: Model,
    /// The unit of length, R0 of the reference state (m).
    length: f64,
    /// dp (Pa), the unit of pressure.
    pressure: f64,
    zero: Sphere,
    zero_point: Point,
    /// [`Roulette::dir`] of pulls.
    pull_dir: f64,
    /// The branch walked to its first limit, per side:
    /// [push, pull(force), pull(deflection), pull(displacement)]; shared
    /// by the rescaled copies of [`Roulette::at_pressure`] where they hold.
    branches: [Cached; 4],
}

fn positive(quantity: &'static str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidInput {
            quantity,
            value,
            limit: "must be finite and > 0".into(),
        })
    }
}

fn non_negative(quantity: &'static str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidInput {
            quantity,
            value,
            limit: "must be finite and >= 0 (0 = off)".into(),
        })
    }
}

fn no_convergence(what: &str, fail: Fail) -> ModelError {
    ModelError::NoConvergence {
        what: format!("quadrature solver: {what} ({fail:?})"),
        iterations: NEWTON_ITERATIONS,
        residual: f64::NAN,
    }
}

impl Roulette {
    /// The scene at suction `pressure` (Pa), with the default quadrature
    /// tolerance; solves the f = 0 sphere.
    pub fn new(scene: &ModelScene, pressure: f64) -> Result<Roulette, ModelError> {
        Roulette::with_tolerance(scene, pressure, DEFAULT_TOLERANCE)
    }

    /// As [`Roulette::new`] with a quadrature tolerance of your choice
    /// (see [`DEFAULT_TOLERANCE`]).
    pub fn with_tolerance(
        scene: &ModelScene,
        pressure: f64,
        tolerance: f64,
    ) -> Result<Roulette, ModelError> {
        let cell = scene.cell;
        positive("pressure", pressure)?;
        positive("reference_pressure", scene.reference_pressure)?;
        positive("cell_radius", cell.cell_radius)?;
        positive("pipette_radius", cell.pipette_radius)?;
        positive("projection_length", cell.projection_length)?;
        non_negative("contact_radius", cell.contact_radius)?;
        non_negative("area_modulus", scene.area_modulus)?;
        non_negative("adhesion_energy", scene.adhesion_energy)?;
        non_negative("series_stiffness", scene.series_stiffness)?;
        if !(tolerance > 0.0 && tolerance <= 1e-4) {
            return Err(ModelError::InvalidInput {
                quantity: "tolerance",
                value: tolerance,
                limit: "must be in (0, 1e-4]".into(),
            });
        }
        let r0 = cell.cell_radius;
        let invalid = |quantity, value, limit: String| {
            Err(ModelError::InvalidInput {
                quantity,
                value,
                limit,
            })
        };
        if cell.pipette_radius >= r0 {
            return invalid(
                "pipette_radius",
                cell.pipette_radius,
                format!("must be < cell_radius = {r0:e} m"),
            );
        }
        if cell.contact_radius >= r0 {
            return invalid(
                "contact_radius",
                cell.contact_radius,
                format!("must be < cell_radius = {r0:e} m"),
            );
        }
        if cell.projection_length < cell.pipette_radius {
            return invalid(
                "projection_length",
                cell.projection_length,
                format!(
                    "must be >= pipette_radius = {:e} m (a cylinder plus a hemispherical cap)",
                    cell.pipette_radius
                ),
            );
        }
        let law = match scene.contact {
            Contact::Fixed => {
                if cell.contact_radius <= 0.0 {
                    return invalid(
                        "contact_radius",
                        cell.contact_radius,
                        "must be > 0 for a fixed contact (a glued point carries no force)".into(),
                    );
                }
                if scene.adhesion_energy > 0.0 {
                    return invalid(
                        "adhesion_energy",
                        scene.adhesion_energy,
                        "must be 0 for a fixed contact (Young-Dupre applies to a free contact only)"
                            .into(),
                    );
                }
                Law::Fixed {
                    rc: cell.contact_radius / r0,
                }
            }
            Contact::Free if scene.adhesion_energy > 0.0 => Law::Adhesion {
                gamma: scene.adhesion_energy / (pressure * r0),
            },
            Contact::Free => Law::Free,
        };
        let rp = cell.pipette_radius / r0;
        let a0 = cell.area() / (r0 * r0);
        let ka = scene.area_modulus / (pressure * r0);
        // Eq. 16 at the reference state: sigma0 from Eq. 12 with R = R0 and
        // dp = reference_pressure, A_ref = A0 / (1 + sigma0 / K_A).
        let sigma0 =
            0.5 * scene.reference_pressure * r0 * cell.pipette_radius / (r0 - cell.pipette_radius);
        let a_ref = if scene.area_modulus > 0.0 {
            a0 / (1.0 + sigma0 / scene.area_modulus)
        } else {
            a0
        };
        let m = Model {
            rp,
            v0: cell.volume() / r0.powi(3),
            a0,
            ka,
            a_ref,
            k_series: scene.series_stiffness / (pressure * r0),
            law,
            ps: match law {
                Law::Fixed { .. } => 1.0,
                Law::Free => rp * rp,
                Law::Adhesion { .. } => rp,
            },
            tol: tolerance,
            fr_sign: 0.0,
        };
        let r_zero = m.zero_radius().map_err(|_| match law {
            Law::Adhesion { .. } => ModelError::InvalidInput {
                quantity: "adhesion_energy",
                value: scene.adhesion_energy,
                limit: "no f = 0 state: no sphere with the Young-Dupre contact angle (Eq. 18) \
                        has the reference cell's area and volume (gamma >= 2 sigma is complete \
                        wetting)"
                    .into(),
            },
            _ if scene.area_modulus > 0.0 => ModelError::InvalidInput {
                quantity: "area_modulus",
                value: scene.area_modulus,
                limit: "no f = 0 sphere near R0 meets Eq. 16 at this pressure".into(),
            },
            _ => ModelError::InvalidInput {
                quantity: "pressure",
                value: pressure,
                limit: "no f = 0 sphere near R0 has the reference cell's area and volume".into(),
            },
        })?;
        let zero = m
            .sphere(r_zero)
            .map_err(|f| no_convergence("f = 0 sphere", f))?;
        if zero.lp < rp {
            return Err(ModelError::ProjectionExhausted {
                quantity: "force",
                value: 0.0,
                projection_length: zero.lp * r0,
                pipette_radius: cell.pipette_radius,
            });
        }
        let p0 = match law {
            Law::Fixed { .. } => zero.psi_c,
            Law::Free => 0.0,
            Law::Adhesion { .. } => zero.rc,
        };
        let mut zero_point = m
            .correct(p0, r_zero, 1.0)
            .map_err(|f| no_convergence("f = 0 state", f))?;
        let mut m = m;
        m.fr_sign = zero_point.e.residual.r.signum();
        if law == Law::Free {
            // dR/dp is taken as 0 there (R - R0 ~ p ln p).
            zero_point.singular = true;
            zero_point.tr = 0.0;
            zero_point.tp = m.ps;
        }
        // zero_point's tangent points towards growing p.
        let pull_dir = if zero_point.singular || zero_point.total(zero_point.e.force) < 0.0 {
            -1.0
        } else {
            1.0
        };
        Ok(Roulette {
            scene: *scene,
            m,
            length: r0,
            pressure,
            zero,
            zero_point,
            pull_dir,
            branches: Default::default(),
        })
    }

    fn force_unit(&self) -> f64 {
        self.pressure * self.length * self.length
    }

    /// The scene it solves.
    pub fn scene(&self) -> &ModelScene {
        &self.scene
    }

    /// The suction pressure dp (Pa).
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// The quadrature tolerance.
    pub fn tolerance(&self) -> f64 {
        self.m.tol
    }

    /// The same scene at suction `pressure` (Pa). Where the shape depends on
    /// f/dp alone (constant area, no adhesion) this is a rescaling: the
    /// f = 0 state and the branches in model units are the same and shared,
    /// nothing is solved (only the series compliance dp R0 / k moves, and
    /// with it the displacement-controlled branch). Otherwise the f = 0
    /// sphere is solved anew (closed form, then one Newton on the area
    /// condition): a few microseconds.
    pub fn at_pressure(&self, pressure: f64) -> Result<Roulette, ModelError> {
        if !self.scene.shape_scales_with_pressure() {
            return Roulette::with_tolerance(&self.scene, pressure, self.m.tol);
        }
        positive("pressure", pressure)?;
        let mut out = self.clone();
        out.pressure = pressure;
        if self.scene.series_stiffness > 0.0 {
            out.m.k_series = self.scene.series_stiffness / (pressure * self.length);
            out.branches[3] = Cached::default();
        }
        Ok(out)
    }

    /// The exact tier's bound on |force - exact force| (N) at a state of
    /// this solver: the quadrature's error (measured to go as tol^1.5,
    /// QUADPACK's law for Gauss-Kronrod: 22-33 tol^1.5 relative at 1e-6 and
    /// 1e-8, below 1e-12 from 1e-10 on), rounding (D - D0 is a difference
    /// of two extensions of order R0, resolved to about 1e-15 R0), both
    /// through the local stiffness as well as relative to the force, and
    /// the O(step^2) of the last Newton step applied to first order.
    /// `k_floor` (N/m) is the least stiffness the deflection's error is
    /// weighed with (Eq. 29's slope: a free contact's stiffness is 0 at
    /// its f = 0 point).
    pub fn error_bound(&self, s: &RouletteState, k_floor: f64) -> f64 {
        let (relative, deflection) = self.error_floors();
        let k = k_floor.max(s.stiffness.abs());
        let newton = NEWTON_CURVATURE * s.newton_step * s.newton_step;
        s.force.abs() * (relative + newton) + k * (deflection + newton * self.length)
    }

    /// The parts of [`Roulette::error_bound`] every state of this solver
    /// shares: relative to the force, and the deflection's resolution (m).
    pub fn error_floors(&self) -> (f64, f64) {
        let quadrature = QUADRATURE_ERROR * self.m.tol.powf(1.5);
        (
            quadrature + ROUNDING_FORCE,
            (quadrature + ROUNDING_DEFLECTION) * self.length,
        )
    }

    /// The end of the pull under deflection control (fixed contact: past
    /// the fold, to Lp = Rp, the equator at the mouth or D turning;
    /// adhesion: the unbinding bound), with its kind.
    pub fn deflection_pull_limit(&self) -> Option<(RouletteLimit, RouletteState)> {
        match self.limit(Side::Pull(Target::Deflection)) {
            Ok(Some(l)) => Some((l.kind, self.state(&l.point))),
            _ => None,
        }
    }

    /// The end of the pull under displacement control (X = dD + f / k): with
    /// a transducer in series past the fold, the snap-through where X turns
    /// ([`RouletteLimit::BranchEnd`]).
    pub fn displacement_pull_limit(&self) -> Option<(RouletteLimit, RouletteState)> {
        match self.limit(Side::Pull(Target::Displacement)) {
            Ok(Some(l)) => Some((l.kind, self.state(&l.point))),
            _ => None,
        }
    }

    /// The f = 0 geometry Eqs. 29-30 and Evans use (see
    /// [`super::Solver::zero_force_geometry`]): the sphere's radius, and the
    /// contact radius measured in the reference state (a free contact is a
    /// point at f = 0).
    pub fn zero_force_geometry(&self) -> ZeroForceGeometry {
        let rc = self.zero.rc * self.length;
        ZeroForceGeometry {
            cell_radius: self.zero.r * self.length,
            pipette_radius: self.scene.cell.pipette_radius,
            contact_radius: match self.scene.contact {
                Contact::Fixed => self.scene.cell.contact_radius,
                Contact::Free => self.scene.cell.contact_radius.max(rc),
            },
            pressure: self.pressure,
        }
    }

    /// The sign of the change of p when the cell is pulled (+1: p grows),
    /// or pushed. Read off the f = 0 tangent: psi_c usually grows on a glued
    /// pull and an adhesive contact shrinks, but an f = 0 state just past a
    /// fold in p (K_A far from the reference pressure) reverses that; a free
    /// contact's Rc^2 only grows, on pushes.
    fn dir(&self, pull: bool) -> f64 {
        if pull {
            self.pull_dir
        } else {
            -self.pull_dir
        }
    }

    /// The f = 0 point with its tangent towards pulls (f rising) or pushes.
    fn start(&self, pull: bool) -> Point {
        let z = self.zero_point;
        if z.singular {
            return z.towards(self.dir(pull));
        }
        let rising = z.total(z.e.force) > 0.0;
        if rising == pull {
            z
        } else {
            z.towards(-z.tp)
        }
    }

    /// Scale of the contact parameter (for steps and tolerances).
    /// The quantity as a message names it: the measured X is "the
    /// deflection" of DESIGN (dD, or dD + f/k with a transducer in series),
    /// as the shooting names it; the cell's own dD is "cell deflection"
    /// where the two differ.
    fn quantity(&self, t: Target) -> &'static str {
        match t {
            Target::Force => "force",
            Target::Deflection if self.m.k_series > 0.0 => "cell deflection",
            _ => "deflection",
        }
    }

    fn p_scale(&self) -> f64 {
        self.m.ps
    }

    /// The controlled quantity at a point and its derivative along the branch.
    fn g(&self, t: Target, pt: &Point) -> (f64, f64) {
        let e = &pt.e;
        let (mut v, mut d) = match t {
            Target::Force => (e.force.v, pt.total(e.force)),
            _ => (e.d.v - self.zero.d, pt.total(e.d)),
        };
        if t == Target::Displacement && self.m.k_series > 0.0 {
            v += e.force.v / self.m.k_series;
            d += pt.total(e.force) / self.m.k_series;
        }
        (v, d)
    }

    /// +1 where `t` rises as the cell is pulled from f = 0, -1 where it
    /// falls (D and X of an f = 0 state with negative stiffness).
    fn lengthens(&self, t: Target) -> f64 {
        if t == Target::Force || self.zero_point.singular {
            return 1.0;
        }
        let (_, d) = self.g(t, &self.start(true));
        if d < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// The controlled quantity of an evaluation, with its partial derivatives.
    fn g_dual(&self, t: Target, e: &Eval<Dual>) -> Dual {
        match t {
            Target::Force => e.force,
            Target::Deflection => e.d - self.zero.d,
            Target::Displacement if self.m.k_series > 0.0 => {
                e.d - self.zero.d + e.force / self.m.k_series
            }
            Target::Displacement => e.d - self.zero.d,
        }
    }

    /// Newton on (R, p) together: the area residual and G - goal with
    /// their exact Jacobian (regular at folds in p), from `start`; the
    /// tangent oriented along `orient`. With `same_sheet` only roots where F
    /// rises with R as at f = 0 are taken (the fast path's guard: past a
    /// fold in p, F_R has the other sign).
    fn newton2(
        &self,
        t: Target,
        goal: f64,
        start: (f64, f64),
        orient: (f64, f64),
        same_sheet: bool,
    ) -> Result<Point, Fail> {
        self.newton2_to(t, goal, start, orient, same_sheet, NEWTON_STEP)
            .map(|(pt, _)| pt)
    }

    /// [`Roulette::newton2`], stopping where the Newton step (in R0, and
    /// in p / ps) is at most `step`; also the last step's length in the
    /// (R, p / ps) plane (applied to first order, it leaves O(step^2)).
    fn newton2_to(
        &self,
        t: Target,
        goal: f64,
        start: (f64, f64),
        orient: (f64, f64),
        same_sheet: bool,
        step: f64,
    ) -> Result<(Point, f64), Fail> {
        let (mut r, mut p) = start;
        let tol = step * 0.1 * self.p_scale();
        for _ in 0..20 {
            let e = self
                .m
                .eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0))?;
            let (f, g) = (e.residual, self.g_dual(t, &e) - goal);
            let det = f.r * g.p - f.p * g.r;
            let dr = (f.p * g.v - g.p * f.v) / det;
            let dp = (g.r * f.v - f.r * g.v) / det;
            if !(dr.is_finite() && dp.is_finite()) {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= step && dp.abs() <= tol {
                if same_sheet && f.r * self.m.fr_sign < 0.0 {
                    return Err(Fail::OtherBranch);
                }
                let length = dr.hypot(dp / self.p_scale());
                return Ok((self.m.point(e, p, (dr, dp), orient), length));
            }
            let room = r - self.m.rp;
            r += dr.clamp(-0.5 * room, room);
            p += dp.clamp(-0.2 * self.p_scale(), 0.2 * self.p_scale());
            if self.m.law == Law::Free {
                p = p.max(0.25 * (p - dp));
            }
        }
        Err(Fail::NoConvergence)
    }

    /// Rc - R sin(psi_c) / 2: >= 0 on the larger root of Eq. 19.
    fn unbinding_margin(e: &Eval<Dual>) -> f64 {
        e.rc.v - 0.5 * e.r.v * e.sin_c.v
    }

    /// The quantities that must stay positive on `side`, each with the limit
    /// it marks (derivatives along the branch taken in the direction of
    /// travel away from f = 0: `pt`'s tangent must point that way).
    fn margins(&self, side: Side, pt: &Point) -> [(RouletteLimit, f64); 4] {
        let e = &pt.e;
        let none = (RouletteLimit::BranchEnd, f64::INFINITY);
        let projection = (RouletteLimit::ProjectionExhausted, e.lp.v - self.m.rp);
        // sin(psi_p) reaching 1: the equator at the pipette mouth, beyond which
        // the meridian no longer reaches Rp with rho shrinking.
        let equator = (RouletteLimit::EquatorAtMouth, 1.0 - e.face.v);
        match (side, self.m.law) {
            (Side::Push, law) => [
                (RouletteLimit::PipetteFace, e.face.v),
                projection,
                match law {
                    Law::Fixed { .. } => (RouletteLimit::RodWrap, pt.p + 0.5 * PI),
                    _ => none,
                },
                // The pushing force turning: the most negative force reached
                // (a thin rod's force has its minimum just before it wraps),
                // D turning (beyond it, with f still falling, the states are
                // unstable under force control too), or R within RIGID of
                // Rp, where the tension diverges.
                {
                    let turns = -pt.total(e.force);
                    let shortens = -self.lengthens(Target::Deflection) * pt.total(e.d);
                    let rigid = e.r.v / self.m.rp - 1.0 - crate::model::solver::RIGID;
                    (RouletteLimit::BranchEnd, turns.min(shortens).min(rigid))
                },
            ],
            (Side::Pull(t), Law::Fixed { .. }) => [
                projection,
                // psi_c past 180 deg; under force control also D turning
                // before the fold (a soft cell), the end of stable states.
                (
                    RouletteLimit::BranchEnd,
                    if t == Target::Force {
                        (PI - pt.p).min(self.lengthens(Target::Deflection) * pt.total(e.d))
                    } else {
                        PI - pt.p
                    },
                ),
                if t == Target::Force {
                    (RouletteLimit::ForceMaximum, pt.total(e.force))
                } else {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(t) * self.g(t, pt).1,
                    )
                },
                equator,
            ],
            // Adhesion. The force itself peaks a hair before Rc = R sin(psi_c) / 2
            // (R moves along the branch); force-controlled pulls still end at
            // f* of Eq. 20, so only the unbinding margin bounds them.
            (Side::Pull(t), _) => [
                projection,
                (RouletteLimit::Unbinding, Roulette::unbinding_margin(e)),
                if t == Target::Force {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(Target::Deflection) * pt.total(e.d),
                    )
                } else {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(t) * self.g(t, pt).1,
                    )
                },
                equator,
            ],
        }
    }

    /// The first limit of `side` along the branch from f = 0 (cached).
    fn limit(&self, side: Side) -> Result<Option<Limit>, ModelError> {
        Ok(self.branch(side)?.limit)
    }

    /// The branch of `side` walked from f = 0 to its first limit (cached).
    fn branch(&self, side: Side) -> Result<&Branch, ModelError> {
        let slot = match side {
            Side::Push => 0,
            Side::Pull(Target::Force) => 1,
            Side::Pull(Target::Deflection) => 2,
            Side::Pull(Target::Displacement) => 3,
        };
        self.branches[slot]
            .get_or_init(|| self.march(side))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Walks the branch from f = 0 in the direction of `side` by
    /// pseudo-arclength continuation in (R, p / ps) until a margin changes
    /// sign, then pins the crossing down. Folds in p, f or D are passed
    /// like any other point; only a margin (or the end of the meridians,
    /// where no step however short finds a state) ends the walk.
    fn march(&self, side: Side) -> Result<Branch, ModelError> {
        let pull = side != Side::Push;
        let mut br = Branch::default();
        if pull && self.m.law == Law::Free {
            return Ok(br);
        }
        let dir = self.dir(pull);
        let ds_max = MARCH_STEP / if self.m.law == Law::Free { 0.4 } else { 1.0 };
        let mut cur = self.start(pull);
        let mut m_cur = self.margins(side, &cur);
        br.pts.push(cur);
        let mut ds = ds_max;
        let mut grow = true;
        for _ in 0..MAX_STEPS {
            let (seg, next) = if cur.singular {
                // A free contact's f = 0 point: a short first piece in p
                // (folds in p come much later), then arc length from its
                // end, the steps growing from the same length.
                ds = SINGULAR_STEP;
                let p_next = cur.p + dir * ds * self.m.ps;
                match self.m.track(&cur, p_next, dir) {
                    Ok(pt) => (Seg::P, pt),
                    // p itself can fold within the first piece (a contact
                    // a few hundredths of R0 wide whose p turns back): from
                    // the last point trackable in p the arc length goes on,
                    // and only where it cannot either does the branch end.
                    Err(_) => {
                        let end = self.branch_end(cur, p_next, dir);
                        if end.singular || end.p == cur.p {
                            br.segs.push(Seg::P);
                            br.pts.push(end);
                            br.limit = Some(Limit {
                                kind: RouletteLimit::BranchEnd,
                                point: end,
                            });
                            return Ok(br);
                        }
                        (Seg::P, end)
                    }
                }
            } else {
                match self.m.step(&cur, ds) {
                    Ok(pt) => (Seg::Arc, pt),
                    Err(_) => {
                        ds *= 0.5;
                        grow = false;
                        if ds < MIN_STEP {
                            // No state however close beyond `cur`: the
                            // meridians end there. Pulls end so where
                            // sin(psi_p) reaches 1 (it cannot pass 1: the
                            // pipette lies in [rho_-, rho_+]), the pipette
                            // at the equator (rho_+ = Rp) or, for a contact
                            // wider than the pipette, at the neck (rho_- =
                            // Rp); f, D and psi_c all turn there, so a
                            // glued pull under force control has its f_max.
                            let mouth = pull && 1.0 - cur.e.face.v <= 1e-9;
                            let kind = match (side, self.m.law) {
                                (Side::Pull(Target::Force), Law::Fixed { .. }) if mouth => {
                                    RouletteLimit::ForceMaximum
                                }
                                _ if mouth => RouletteLimit::EquatorAtMouth,
                                _ => RouletteLimit::BranchEnd,
                            };
                            br.limit = Some(Limit { kind, point: cur });
                            return Ok(br);
                        }
                        continue;
                    }
                }
            };
            let m_next = self.margins(side, &next);
            let mut best: Option<(f64, Limit)> = None;
            for i in 0..4 {
                if m_cur[i].1 > 0.0 && m_next[i].1 <= 0.0 {
                    let point =
                        self.refine(seg, &cur, &next, dir, |pt| self.margins(side, pt)[i].1);
                    let u = self.seg_u(seg, &cur, &point).abs();
                    if best.as_ref().is_none_or(|(b, _)| u < *b) {
                        best = Some((
                            u,
                            Limit {
                                kind: m_cur[i].0,
                                point,
                            },
                        ));
                    }
                }
            }
            br.segs.push(seg);
            if let Some((_, l)) = best {
                br.pts.push(l.point);
                br.limit = Some(l);
                return Ok(br);
            }
            br.pts.push(next);
            cur = next;
            m_cur = m_next;
            if grow {
                ds = (2.0 * ds).min(ds_max);
            }
            grow = true;
        }
        Ok(br)
    }

    /// The last point trackable in p between `good` and `bad` (bisection).
    fn branch_end(&self, mut good: Point, mut bad: f64, dir: f64) -> Point {
        for _ in 0..60 {
            let mid = 0.5 * (good.p + bad);
            if mid == good.p || mid == bad {
                break;
            }
            match self.m.track(&good, mid, dir) {
                Ok(pt) => good = pt,
                Err(_) => bad = mid,
            }
        }
        good
    }

    /// The parameter of `pt` on piece `seg` from `a`: p - p_a, or the arc
    /// length t_a . (x - x_a).
    fn seg_u(&self, seg: Seg, a: &Point, pt: &Point) -> f64 {
        match seg {
            Seg::P => pt.p - a.p,
            Seg::Arc => self.m.dot((a.tr, a.tp), (pt.e.r.v - a.e.r.v, pt.p - a.p)),
        }
    }

    /// The branch point at parameter u of piece `seg` from `a`, started
    /// from the bracket points `lo` and `hi` (with their parameters) nearest
    /// to it.
    fn seg_at(
        &self,
        seg: Seg,
        a: &Point,
        u: f64,
        lo: (&Point, f64),
        hi: Option<(&Point, f64)>,
        dir: f64,
    ) -> Result<Point, Fail> {
        match seg {
            Seg::P => {
                let from = match hi {
                    Some((h, uh)) if (u - uh).abs() < (u - lo.1).abs() => h,
                    _ => lo.0,
                };
                self.m.track(from, a.p + u, dir)
            }
            Seg::Arc => {
                // The chord between the bracket points meets the constraint
                // exactly (both lie on it).
                let (l, ul) = lo;
                let start = match hi {
                    Some((h, uh)) => {
                        let th = (u - ul) / (uh - ul);
                        (l.e.r.v + th * (h.e.r.v - l.e.r.v), l.p + th * (h.p - l.p))
                    }
                    None => (l.e.r.v + (u - ul) * a.tr, l.p + (u - ul) * a.tp),
                };
                self.m.arc(a, (a.tr, a.tp), u, start)
            }
        }
    }

    /// The zero of `m` on piece `seg` between its first point `a0` (m > 0)
    /// and `b` (m <= 0), by Illinois regula falsi in the piece's parameter;
    /// where no state is found the interval is bisected, counting such
    /// points as beyond the zero.
    fn refine(
        &self,
        seg: Seg,
        a0: &Point,
        b: &Point,
        dir: f64,
        m: impl Fn(&Point) -> f64,
    ) -> Point {
        let (mut a, mut ua, mut ma) = (*a0, 0.0, m(a0));
        let (mut ub, mut mb, mut bpt) = (self.seg_u(seg, a0, b), m(b), Some(*b));
        let scale = match seg {
            Seg::P => self.p_scale().max(a0.p.abs()),
            Seg::Arc => 1.0,
        };
        let mut side = 0;
        for _ in 0..200 {
            if (ub - ua).abs() <= 1e-15 * scale {
                break;
            }
            let mut u = if mb.is_finite() {
                (ua * mb - ub * ma) / (mb - ma)
            } else {
                0.5 * (ua + ub)
            };
            if !((u - ua) * (u - ub) < 0.0) {
                u = 0.5 * (ua + ub);
            }
            let hi = bpt.as_ref().map(|p| (p, ub));
            match self.seg_at(seg, a0, u, (&a, ua), hi, dir) {
                Ok(c) => {
                    let mc = m(&c);
                    if mc == 0.0 {
                        return c;
                    }
                    if mc > 0.0 {
                        (a, ua, ma) = (c, u, mc);
                        if side == 1 {
                            mb *= 0.5;
                        }
                        side = 1;
                    } else {
                        (ub, mb, bpt) = (u, mc, Some(c));
                        if side == -1 {
                            ma *= 0.5;
                        }
                        side = -1;
                    }
                }
                Err(_) => {
                    (ub, mb, bpt) = (u, f64::NAN, None);
                    side = 0;
                }
            }
        }
        match bpt {
            Some(b) if m(&b).abs() < m(&a).abs() => b,
            _ => a,
        }
    }

    /// G = `goal` on the stored branch of `side` (through folds in p): in
    /// the first piece where G reaches the goal; an error where G turns
    /// back first or the branch ends first.
    fn solve_on_branch(
        &self,
        t: Target,
        goal: f64,
        value: f64,
        side: Side,
    ) -> Result<Point, ModelError> {
        let br = self.branch(side)?;
        let dir = self.dir(side != Side::Push);
        let n = br.pts.len();
        let s = goal.signum();
        for i in 0..n.saturating_sub(1) {
            let (a, b, seg) = (&br.pts[i], &br.pts[i + 1], br.segs[i]);
            let (ga, da) = self.g(t, a);
            let (gb, db) = self.g(t, b);
            if (ga - goal) * (gb - goal) <= 0.0 {
                return Ok(self.solve_piece(t, goal, seg, a, b, dir));
            }
            // G turning inside a piece: only a quantity the march does not
            // stop at (D or X on a push) can; it ends that control there.
            if !a.singular && da * s > 0.0 && db * s < 0.0 && i + 2 < n {
                let turn = self.refine(seg, a, b, dir, |pt| self.g(t, pt).1 * s);
                let (gt, _) = self.g(t, &turn);
                if (gt - goal) * s >= 0.0 {
                    return Ok(self.solve_piece(t, goal, seg, a, &turn, dir));
                }
                let unit = if t == Target::Force {
                    self.force_unit()
                } else {
                    self.length
                };
                return Err(ModelError::BeyondDomain {
                    quantity: self.quantity(t),
                    value,
                    limit: gt * unit,
                });
            }
        }
        Err(match &br.limit {
            Some(l) => self.limit_error(l, t, value),
            None => ModelError::BeyondDomain {
                quantity: self.quantity(t),
                value,
                limit: f64::NAN,
            },
        })
    }

    /// G = `goal` on piece `seg` between `a` and `b`, where G - goal
    /// changes sign: Newton on (R, p) from the chord, kept if it lands on
    /// the piece, else regula falsi along it.
    fn solve_piece(&self, t: Target, goal: f64, seg: Seg, a: &Point, b: &Point, dir: f64) -> Point {
        let (ga, _) = self.g(t, a);
        let (gb, _) = self.g(t, b);
        if gb == goal {
            return *b;
        }
        let th = ((goal - ga) / (gb - ga)).clamp(0.0, 1.0);
        let start = (a.e.r.v + th * (b.e.r.v - a.e.r.v), a.p + th * (b.p - a.p));
        let ub = self.seg_u(seg, a, b);
        if let Ok(pt) = self.newton2(t, goal, start, (a.tr, a.tp), seg == Seg::P) {
            let u = self.seg_u(seg, a, &pt);
            let slack = 1e-9 * ub.abs();
            let inside = u * ub.signum() >= -slack && u * ub.signum() <= ub.abs() + slack;
            let near = match seg {
                Seg::P => true,
                Seg::Arc => {
                    let off =
                        (pt.e.r.v - a.e.r.v - u * a.tr).hypot((pt.p - a.p - u * a.tp) / self.m.ps);
                    off <= MAX_TURN * ub.abs() + 1e-12
                }
            };
            if inside && near {
                return pt;
            }
        }
        let s = goal.signum();
        self.refine(seg, a, b, dir, |pt| (goal - self.g(t, pt).0) * s)
    }

    /// The limit of `side` breached at `pt`, if any.
    fn violation(&self, side: Side, pt: &Point) -> Option<RouletteLimit> {
        const SLACK: f64 = -1e-12;
        self.margins(side, pt)
            .iter()
            .find(|(_, m)| *m < SLACK)
            .map(|(k, _)| *k)
    }

    /// The limits no state may breach whatever is controlled (for
    /// [`Roulette::at_contact_parameter`]).
    fn hard_violation(&self, pt: &Point) -> Option<Side> {
        const SLACK: f64 = -1e-12;
        let e = &pt.e;
        let pull = (pt.p - self.zero_point.p) * self.dir(true) > 0.0;
        let side = if pull {
            Side::Pull(Target::Deflection)
        } else {
            Side::Push
        };
        let breached = match self.m.law {
            Law::Fixed { .. } => pt.p < -0.5 * PI || pt.p > PI,
            Law::Adhesion { .. } => Roulette::unbinding_margin(e) < SLACK,
            Law::Free => false,
        } || e.face.v < SLACK
            || e.lp.v - self.m.rp < SLACK;
        breached.then_some(side)
    }

    /// The error for a target beyond `limit` (`value` in SI).
    fn limit_error(&self, limit: &Limit, t: Target, value: f64) -> ModelError {
        let quantity = self.quantity(t);
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let at = self.g(t, &limit.point).0 * unit;
        let force_at = limit.point.e.force.v * self.force_unit();
        let rp = self.m.rp * self.length;
        match limit.kind {
            RouletteLimit::PipetteFace if self.m.law == Law::Free => ModelError::PushLimit {
                quantity,
                value,
                limit: at,
                pipette_radius: rp,
            },
            RouletteLimit::PipetteFace => ModelError::InvalidInput {
                quantity,
                value,
                limit: format!(
                    "past the pipette-face limit {quantity} = {at:e}: there sin(psi_p) = Rp/R + c/Rp \
                     (Eq. 11 at the pipette) reaches 0 and the membrane lies on the pipette's front \
                     face (contact radius {:e} m, Rp = {rp:e} m)",
                    limit.point.e.rc.v * self.length
                ),
            },
            RouletteLimit::RodWrap => ModelError::IndentationLimit {
                quantity,
                value,
                limit: at,
            },
            RouletteLimit::ProjectionExhausted => ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: limit.point.e.lp.v * self.length,
                pipette_radius: rp,
            },
            RouletteLimit::ForceMaximum => ModelError::BeyondForceMaximum {
                force: value,
                force_maximum: force_at,
            },
            RouletteLimit::Unbinding => ModelError::BeyondUnbinding {
                force: if t == Target::Force { value } else { f64::NAN },
                unbinding_force: force_at,
            },
            // X = dD + f/k turning past the force maximum: the cell and
            // the transducer snap through (the shooting's error, too).
            RouletteLimit::BranchEnd
                if t == Target::Displacement
                    && self.m.k_series > 0.0
                    && force_at > 0.0
                    && self.state(&limit.point).stiffness < 0.0 =>
            {
                ModelError::SnapThrough {
                    displacement: value,
                    limit: at,
                    series_stiffness: self.scene.series_stiffness,
                }
            }
            RouletteLimit::BranchEnd | RouletteLimit::EquatorAtMouth => ModelError::BeyondDomain {
                quantity,
                value,
                limit: at,
            },
        }
    }

    /// The first guess of p for G = `goal`: the tangent at f = 0, or for a
    /// free point contact (where dD/dp diverges) f = -2 pi sigma Rc^2 / R
    /// and dD ~ -(Rc^2 / R) ln(...), the logarithm taken as 2.5.
    fn first_guess(&self, t: Target, goal: f64, dir: f64) -> f64 {
        let zero = self.zero_point;
        if zero.singular {
            let e = &zero.e;
            let f_per_t = -TAU * e.sigma.v / e.r.v;
            match t {
                Target::Force => goal / f_per_t,
                _ => {
                    let k = if self.m.k_series > 0.0 {
                        f_per_t / self.m.k_series
                    } else {
                        0.0
                    };
                    goal / (-2.5 / e.r.v + k)
                }
            }
        } else {
            // dG/dp = (dG/ds) / (dp/ds).
            let (_, d) = self.g(t, &zero);
            let guess = zero.p + goal / (d / zero.tp);
            if (guess - zero.p) * dir > 0.0 && guess.is_finite() {
                guess
            } else {
                zero.p + dir * 0.05 * self.p_scale()
            }
        }
    }

    /// Solves for a target `value` (SI) of `t` on the branch from f = 0.
    fn solve(&self, t: Target, value: f64) -> Result<Option<Point>, ModelError> {
        let quantity = self.quantity(t);
        if !value.is_finite() {
            return Err(ModelError::InvalidInput {
                quantity,
                value,
                limit: "must be finite".into(),
            });
        }
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let goal = value / unit;
        // A length below the resolution of G (D - D0 is a difference of two
        // lengths of order R0): the f = 0 state is the answer, within the
        // bound.
        if goal == 0.0 || (t != Target::Force && goal.abs() <= ROUNDING_DEFLECTION) {
            return Ok(None);
        }
        // A pull raises f; D and X rise with it unless the f = 0 state has
        // a negative stiffness (some scenes with K_A), where they fall.
        let pull = goal * self.lengthens(t) > 0.0;
        if pull && self.m.law == Law::Free {
            return Err(ModelError::FreeContactCannotPull { quantity, value });
        }
        let side = if pull { Side::Pull(t) } else { Side::Push };
        let dir = self.dir(pull);
        if let (Law::Adhesion { gamma }, Side::Pull(Target::Force)) = (self.m.law, side) {
            // Eq. 20 at the f = 0 state: f* within a fraction of a percent.
            let z = &self.zero;
            let estimate = PI * z.r * gamma * (1.0 - 0.5 * gamma / z.sigma);
            if goal > 0.9 * estimate {
                if let Some(l) = self.limit(side)? {
                    if l.kind == RouletteLimit::Unbinding && goal > l.point.e.force.v {
                        return Err(self.limit_error(&l, t, value));
                    }
                }
            }
        }
        // Fast: Newton on (R, p) from the tangent at f = 0; accepted only
        // on this side of f = 0, before any fold in p (F_R with its f = 0
        // sign, G still moving towards the goal) and with no limit breached
        // (otherwise it may have found another branch).
        let on_branch = |pt: &Point| {
            let (_, gd) = self.g(t, pt);
            (pt.p - self.zero_point.p) * dir > 0.0
                && gd * goal > 0.0
                && self.violation(side, pt).is_none()
        };
        let zero = &self.zero_point;
        let p = self.first_guess(t, goal, dir);
        let start = (zero.e.r.v + zero.dr_dp() * (p - zero.p), p);
        if let Ok(pt) = self.newton2(t, goal, start, (0.0, dir), true) {
            if on_branch(&pt) {
                return Ok(Some(pt));
            }
        }
        // Else on the branch walked to its first limit (once, cached):
        // the piece where G reaches the goal, Newton on (R, p) there.
        self.solve_on_branch(t, goal, value, side).map(Some)
    }

    /// The state of a branch point in SI.
    fn state(&self, pt: &Point) -> RouletteState {
        let e = &pt.e;
        let (l, fu) = (self.length, self.force_unit());
        let rp = self.m.rp;
        let (dd, _) = self.g(Target::Deflection, pt);
        let (dx, _) = self.g(Target::Displacement, pt);
        let stiffness = if pt.singular {
            0.0
        } else {
            pt.total(e.force) / pt.total(e.d) * self.pressure * l
        };
        let contact_angle = match self.m.law {
            Law::Fixed { .. } => pt.p,
            Law::Free => 0.0,
            Law::Adhesion { .. } => e.cos_c.v.clamp(-1.0, 1.0).acos(),
        };
        RouletteState {
            force: e.force.v * fu,
            deflection: dd * l,
            displacement: dx * l,
            extension: e.d.v * l,
            extension_at_zero_force: self.zero.d * l,
            curvature_radius: e.r.v * l,
            contour_length: (e.rc.v + e.s_free.v) * l,
            projection_length: e.lp.v * l,
            tension: e.sigma.v * self.pressure * l,
            contact_radius: e.rc.v * l,
            contact_angle,
            area: e.area.v * l * l,
            volume: (e.v_free.v + PI * rp * rp * e.lp.v - PI * rp.powi(3) / 3.0) * l.powi(3),
            face_sine: e.face.v,
            stiffness,
            past_force_maximum: e.force.v > 0.0 && stiffness < 0.0,
            contact_parameter: match self.m.law {
                Law::Fixed { .. } => pt.p,
                _ => e.rc.v * l,
            },
            newton_step: 0.0,
            warm: Warm::default(),
        }
    }

    /// The f = 0 state, from the sphere in closed form (R from the area
    /// condition, D0 = R cos psi_c + sqrt(R^2 - Rp^2), Lp from Eq. 2).
    pub fn zero_force(&self) -> RouletteState {
        let z = &self.zero;
        let (l, rp) = (self.length, self.m.rp);
        let mut s = self.state(&self.zero_point);
        s.force = 0.0;
        s.past_force_maximum = false;
        s.deflection = 0.0;
        s.displacement = 0.0;
        s.extension = z.d * l;
        s.curvature_radius = z.r * l;
        s.contour_length = (z.rc + z.s_free) * l;
        s.projection_length = z.lp * l;
        s.tension = z.sigma * self.pressure * l;
        s.contact_radius = z.rc * l;
        s.contact_angle = z.psi_c;
        s.area = z.area * l * l;
        s.volume = (z.v_free + PI * rp * rp * z.lp - PI * rp.powi(3) / 3.0) * l.powi(3);
        s.face_sine = rp / z.r;
        s.contact_parameter = match self.m.law {
            Law::Fixed { .. } => z.psi_c,
            _ => z.rc * l,
        };
        s
    }

    /// The state at contact parameter `p`, continued along the branch from
    /// f = 0: p = psi_c (rad) for a fixed contact, p = Rc (m) for a free one
    /// (with or without adhesion). Past-fold states of a glued pull are
    /// states (reachable under deflection control); states beyond the
    /// pipette face, the rod wrap, Lp = Rp or (adhesion) Rc = R sin psi_c / 2
    /// are errors. Where p itself folds along the branch, p names more than
    /// one state: this is the one reached first from f = 0 (continuation in
    /// p), and values beyond the fold are errors; the states past it are
    /// reached by force, deflection or displacement.
    pub fn at_contact_parameter(&self, p: f64) -> Result<RouletteState, ModelError> {
        let (quantity, pi) = match self.m.law {
            Law::Fixed { .. } => ("contact_angle", p),
            Law::Free => ("contact_radius", (p / self.length).powi(2)),
            Law::Adhesion { .. } => ("contact_radius", p / self.length),
        };
        let ok = match self.m.law {
            Law::Fixed { .. } => p.is_finite(),
            Law::Free => p.is_finite() && p >= 0.0,
            Law::Adhesion { .. } => p.is_finite() && p > 0.0,
        };
        if !ok {
            return Err(ModelError::InvalidInput {
                quantity,
                value: p,
                limit: "must be finite (and >= 0 for a contact radius)".into(),
            });
        }
        if pi == self.zero_point.p {
            return Ok(self.zero_force());
        }
        let sign = (pi - self.zero_point.p).signum();
        let pt = match self.m.track(&self.zero_point, pi, sign) {
            Ok(pt) => pt,
            Err(_) => {
                // No state there: the branch ended before p.
                let side = if (pi - self.zero_point.p) * self.dir(true) > 0.0 {
                    Side::Pull(Target::Deflection)
                } else {
                    Side::Push
                };
                let limit = match self.limit(side) {
                    Ok(Some(l)) => self.state(&l.point).contact_parameter,
                    _ => f64::NAN,
                };
                return Err(ModelError::BeyondDomain {
                    quantity,
                    value: p,
                    limit,
                });
            }
        };
        if let Some(side) = self.hard_violation(&pt) {
            // Report the first limit on that side of the branch.
            let value = pt.e.force.v * self.force_unit();
            return Err(match self.limit(side)? {
                Some(l) => self.limit_error(&l, Target::Force, value),
                None => ModelError::BeyondDomain {
                    quantity: "force",
                    value,
                    limit: f64::NAN,
                },
            });
        }
        Ok(self.state(&pt))
    }

    /// The state at force `force` (N) on the branch from f = 0: for a glued
    /// pull below f_max the pre-fold state.
    pub fn solve_force(&self, force: f64) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Force, force, None)
    }

    /// The state at deflection dD = D - D0 (m); glued pulls continue past the fold.
    pub fn solve_deflection(&self, deflection: f64) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Deflection, deflection, None)
    }

    /// The state at displacement X = dD + f / k (m), k the series stiffness
    /// (X = dD without one).
    pub fn solve_displacement(&self, displacement: f64) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Displacement, displacement, None)
    }

    /// [`Roulette::solve_force`] warm-started from a state of this solver.
    pub fn solve_force_from(
        &self,
        force: f64,
        from: Option<&RouletteState>,
    ) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Force, force, from)
    }

    /// [`Roulette::solve_deflection`] warm-started from a state of this solver.
    pub fn solve_deflection_from(
        &self,
        deflection: f64,
        from: Option<&RouletteState>,
    ) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Deflection, deflection, from)
    }

    /// [`Roulette::solve_displacement`] warm-started from `from` (the
    /// previous sample's state): Newton on (R, p) from the tangent predictor
    /// at `from`, kept only where it stays on `from`'s piece of the branch
    /// (the same handedness, the target still monotone, no limit breached);
    /// otherwise the cold solve (the f = 0 tangent, then the stored branch).
    /// Either way the state is the one the cold solve gives.
    pub fn solve_displacement_from(
        &self,
        displacement: f64,
        from: Option<&RouletteState>,
    ) -> Result<RouletteState, ModelError> {
        self.solve_from(Target::Displacement, displacement, from)
    }

    fn solve_from(
        &self,
        t: Target,
        value: f64,
        from: Option<&RouletteState>,
    ) -> Result<RouletteState, ModelError> {
        let warm = from.and_then(|s| s.warm.0).filter(|_| value.is_finite());
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let goal = value / unit;
        let solved = match warm.and_then(|w| self.warm_step(t, goal, &w)) {
            Some(warm) => Some(warm),
            None => self.solve(t, value)?.map(|pt| (pt, NEWTON_STEP)),
        };
        Ok(match solved {
            Some((pt, step)) => {
                let mut s = self.state(&pt);
                s.newton_step = step;
                s.warm = Warm(Some(WarmPoint {
                    pt,
                    pull: goal * self.lengthens(t) > 0.0,
                }));
                s
            }
            None => self.zero_force(),
        })
    }

    /// G = `goal` by Newton on (R, p) from the tangent predictor at a
    /// previous solution `w`; None where the step leaves `w`'s side or
    /// piece of the branch, or is too long to trust (the cold solve decides
    /// there).
    fn warm_step(&self, t: Target, goal: f64, w: &WarmPoint) -> Option<(Point, f64)> {
        if goal == 0.0 || (goal * self.lengthens(t) > 0.0) != w.pull {
            return None;
        }
        let side = if w.pull { Side::Pull(t) } else { Side::Push };
        let from = &w.pt;
        let (gv, gd) = self.g(t, from);
        let ds = (goal - gv) / gd;
        if !(ds.is_finite() && ds.abs() <= WARM_REACH) {
            return None;
        }
        let start = (from.e.r.v + ds * from.tr, from.p + ds * from.tp);
        let (pt, step) = self
            .newton2_to(t, goal, start, (from.tr, from.tp), false, WARM_NEWTON_STEP)
            .ok()?;
        let (_, gd_new) = self.g(t, &pt);
        let off = (pt.e.r.v - start.0).hypot((pt.p - start.1) / self.m.ps);
        let on_piece = gd_new * gd > 0.0
            && pt.handedness(self.m.ps) == from.handedness(self.m.ps)
            && off <= MAX_TURN * ds.abs() + 1e-9
            && self.violation(side, &pt).is_none();
        on_piece.then_some((pt, step))
    }

    /// Glued contact: the fold df/dpsi_c = 0 (f_max); adhesion: the f* state
    /// where Rc = R sin(psi_c) / 2 (Eqs. 20-21). None for a free contact
    /// without adhesion, or where Lp = Rp or the branch's end comes first.
    pub fn force_maximum(&self) -> Option<RouletteState> {
        match self.limit(Side::Pull(Target::Force)) {
            Ok(Some(l))
                if matches!(
                    l.kind,
                    RouletteLimit::ForceMaximum | RouletteLimit::Unbinding
                ) =>
            {
                Some(self.state(&l.point))
            }
            _ => None,
        }
    }

    /// The first end of the pushing branch: the pipette face (sin psi_p = 0),
    /// the rod wrap (glued, psi_c = -90 deg) or Lp = Rp.
    pub fn push_limit(&self) -> Option<RouletteState> {
        match self.limit(Side::Push) {
            Ok(Some(l)) => Some(self.state(&l.point)),
            _ => None,
        }
    }

    /// The end of the force-controlled pull, whatever it is (the fold, f*,
    /// the equator at the mouth, the projection's end), with its kind.
    pub fn pull_limit(&self) -> Option<(RouletteLimit, RouletteState)> {
        match self.limit(Side::Pull(Target::Force)) {
            Ok(Some(l)) => Some((l.kind, self.state(&l.point))),
            _ => None,
        }
    }

    /// Which limit [`Roulette::push_limit`] is.
    pub fn push_limit_kind(&self) -> Option<RouletteLimit> {
        match self.limit(Side::Push) {
            Ok(Some(l)) => Some(l.kind),
            _ => None,
        }
    }
}
