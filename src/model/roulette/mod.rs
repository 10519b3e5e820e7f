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
//! differences. The same Jacobian of (F, D) in (R, p) gives the force's
//! derivatives in the scene's inputs at fixed dD by the implicit function
//! theorem (`linear`, the calibration uncertainty).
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
//!
//! Layout: this file holds the public face ([`Roulette`], [`RouletteState`],
//! [`RouletteLimit`], [`Warm`]); `dual` the numbers with derivatives,
//! `quadrature` the Gauss-Kronrod rule and the evaluation of a state,
//! `model` the scene in model units and the f = 0 sphere, `branch` the
//! continuation and the limits, `solve` the solve paths, `linear` the
//! force linearized in the scene's inputs (the implicit function theorem
//! on F = 0 and the deflection, for the calibration uncertainty).

use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

use serde::Serialize;

use super::error::ModelError;
use super::solver::ModelScene;
use super::stiffness::ZeroForceGeometry;
use super::Contact;

mod branch;
mod dual;
mod linear;
mod model;
mod quadrature;
mod solve;

pub use linear::{RoulettePerturbation, RouletteResponse};

use branch::Point;
use dual::Dual;
use model::{Eval, Fail, Law, Model, Sphere};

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
    /// Where a warm solve stops its Newton iteration (in R0):
    /// WARM_NEWTON_STEP for the exact tier, NEWTON_STEP for a table's
    /// nodes ([`Roulette::for_tables`]).
    warm_step: f64,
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
        match scene.contact {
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
            }
            Contact::Free => {}
        }
        let m = Model::new(scene, pressure, r0, tolerance);
        let (law, rp) = (m.law, m.rp);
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
            warm_step: WARM_NEWTON_STEP,
        })
    }

    /// This solver with warm solves as converged as cold ones (a Newton
    /// step of at most 1e-9 R0, one more quadrature a sample): a table's
    /// node slopes are its stiffness, which a step of 1e-6 leaves good to
    /// only about 1e-7, and slope errors of one sign at both ends of an
    /// interval vanish at its midpoint, where the build measures the
    /// interpolation's error, but not a sixth of the way in.
    pub fn for_tables(&self) -> Roulette {
        Roulette {
            warm_step: NEWTON_STEP,
            ..self.clone()
        }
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
