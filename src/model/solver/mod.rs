//! One scene at one suction pressure: the f = 0 state, forward (force) and
//! inverse (deflection, displacement) solves, and the scene's limits.
//!
//! Layout: this file holds the public face ([`Solver`], [`ModelScene`],
//! [`SolveOptions`], [`State`], [`Limit`]); `march` the continuation along
//! the family of solutions, `limits` the limits and domain checks, `zero`
//! the f = 0 sphere, `linear` the linear range and the linear response.

use std::sync::{Arc, OnceLock};

use serde::Serialize;

use super::dopri5::Tolerance;
use super::error::ModelError;
use super::geometry::Cell;
use super::shape::tension;
use super::shooting::{AreaLaw, ContactLaw, ShapeProblem, ShootError, Solution, Target};
use super::stiffness::{StiffnessReport, ZeroForceGeometry};
use super::Contact;

mod limits;
mod linear;
mod march;
mod zero;

pub use linear::{LinearResponse, Perturbation};

use limits::Limits;
use march::{distance, rate, Path};
use zero::{sphere_guess, zero_geometry};

/// The physics of an experiment, independent of the current pressure (SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ModelScene {
    pub cell: Cell,
    pub contact: Contact,
    /// dp of the reference state (Pa): fixes A_ref when K_A > 0.
    pub reference_pressure: f64,
    /// K_A (N/m), 0 = constant area.
    pub area_modulus: f64,
    /// gamma (J/m^2), 0 = none; free contact only.
    pub adhesion_energy: f64,
    /// k of a transducer in series (N/m), 0 = none.
    pub series_stiffness: f64,
}

impl ModelScene {
    /// What a scene's curve depends on, written once: only with constant
    /// area and no adhesion does the shape depend on f/dp alone (in units of
    /// R0 and dp nothing else is left), so one solution in those units
    /// serves every pressure. With K_A the tension moves the area, with
    /// gamma the ratio gamma/dp sets the contact angle (Eq. 18): a pressure
    /// change moves the whole curve.
    pub fn shape_scales_with_pressure(&self) -> bool {
        self.area_modulus == 0.0 && self.adhesion_energy == 0.0
    }
}

/// Accuracy of the exact solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Relative and absolute tolerance of the integrator (lengths in R0).
    pub tolerance: f64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions { tolerance: 1e-10 }
    }
}

/// A solved shape (SI), with the keys of `bfp solve --json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct State {
    pub force: f64,
    /// dD = D - D0.
    pub deflection: f64,
    /// X = dD + f / k with a series transducer; equal to dD without.
    pub displacement: f64,
    pub extension: f64,
    pub extension_at_zero_force: f64,
    pub curvature_radius: f64,
    /// Arc length from the axis to the pipette mouth, contact disk included.
    pub contour_length: f64,
    pub projection_length: f64,
    pub tension: f64,
    pub contact_radius: f64,
    pub contact_angle: f64,
    pub area: f64,
    pub volume: f64,
    /// Local df/dD of the cell.
    pub stiffness: f64,
    /// On the pulling side past the force maximum (df/dD < 0).
    pub past_force_maximum: bool,
    /// Where the solve ended, to warm-start the next one.
    #[serde(skip)]
    pub solution: Solution,
}

/// A state's shape found by other means (the quadrature's), in the terms
/// the shooting's unknowns (R, l, p) are made of: where its Newton starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeGuess {
    /// R of Eq. 12 (m).
    pub curvature_radius: f64,
    /// Arc length of the free meridian, contact edge to pipette mouth (m).
    pub free_arc_length: f64,
    /// Rc (m).
    pub contact_radius: f64,
    /// psi_c at the contact edge (rad).
    pub contact_angle: f64,
}

/// A limit of the scene's force range and the state there.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    pub kind: LimitKind,
    pub state: State,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitKind {
    /// Fixed contact: the fold where df/dD = 0 (psi_c near 90 deg).
    ForceMaximum,
    /// Adhesion: f* of Eq. 20, where Rc reaches R_c* of Eq. 21.
    Unbinding,
    /// The membrane meets the pipette's front face: psi_p reaches 180 deg,
    /// sin(psi_p) = Rp/R + c/Rp = 0 by Eq. 11 (for a free contact, psi_c =
    /// 0, exactly where the contact radius reaches the pipette radius).
    PushLimit,
    /// Fixed contact pushed (a flat-tipped rod): psi_c reaches -90 deg, the
    /// membrane runs along the rod's side.
    IndentationLimit,
    /// The projection inside the pipette runs out (Lp = Rp) before any of
    /// the above: the cell leaves the pipette.
    ProjectionEnd,
    /// The pushing branch ends (the deflection or the force turns) before
    /// any of the above.
    BranchEnd,
    /// Pulled, the cell's equator reaches the pipette mouth (psi_p = 90
    /// deg) before any other limit: beyond it the membrane would peel off
    /// the pipette wall.
    EquatorAtMouth,
    /// A glued pull with a transducer of stiffness k in series: past the
    /// force maximum the cell softens until 1 + (df/dD)/k = 0, where the
    /// measured X = dD + f/k itself turns; a larger X snaps through to a
    /// state far away (unbinding, in practice).
    SnapThrough,
}

/// A scene at one pressure, ready to solve.
#[derive(Clone, Debug)]
pub struct Solver {
    scene: ModelScene,
    pressure: f64,
    /// The unit of length: R0 of the reference state.
    length: f64,
    problem: ShapeProblem,
    tol: Tolerance,
    zero: Solution,
    /// Walked once, on first use; shared by the rescaled copies of
    /// [`Solver::at_pressure`].
    limits: Arc<OnceLock<Limits>>,
    /// [`Solver::snap_through`]: its own, since the series compliance in
    /// model units (dp R0 / k) moves with the pressure.
    snap: OnceLock<Option<Solution>>,
    /// [`Solver::displacement_end_state`] with a transducer in series (its
    /// own for the same reason).
    x_end: OnceLock<Option<Solution>>,
    /// The 1 % linear range in units of R0 (with k_eq29 in units of dp R0
    /// it is the same at every pressure of a scene that rescales): shared
    /// like the limits.
    linear_range: Arc<OnceLock<f64>>,
}

fn finite_positive(quantity: &'static str, value: f64) -> Result<(), ModelError> {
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

impl Solver {
    /// Sets up the scene at suction `pressure` (Pa) and solves its f = 0 state.
    pub fn new(
        scene: &ModelScene,
        pressure: f64,
        options: SolveOptions,
    ) -> Result<Solver, ModelError> {
        let (problem, tol) = Solver::problem_at(scene, pressure, options)?;
        let Some(guess) = sphere_guess(&problem) else {
            // A glued cell at its reference pressure always has one (R0
            // itself): this is a free or adhesive contact, or another
            // pressure, where the cell's area and volume fit no sphere.
            return Err(ModelError::InvalidInput {
                quantity: "pressure",
                value: pressure,
                limit: "no f = 0 state: no sphere with this contact (and, with K_A, this tension) has the reference cell's area and volume".into(),
            });
        };
        let zero = problem
            .solve(Solver::zero_target(&problem), guess, tol, None)
            .map_err(|e| no_convergence("the f = 0 state", e))?;
        Solver::with_zero(scene, pressure, problem, tol, zero)
    }

    /// A free contact's f = 0 is the point contact p = Rc^2 = 0 itself
    /// (f = -2 pi sigma p / R): pinned there, Newton cannot step to p < 0,
    /// where no meridian starts.
    fn zero_target(problem: &ShapeProblem) -> Target {
        match problem.contact {
            ContactLaw::Free => Target::ContactParameter(0.0),
            _ => Target::Force(0.0),
        }
    }

    /// The scene's shape problem at `pressure`, every input checked.
    fn problem_at(
        scene: &ModelScene,
        pressure: f64,
        options: SolveOptions,
    ) -> Result<(ShapeProblem, Tolerance), ModelError> {
        finite_positive("pressure", pressure)?;
        let cell = scene.cell;
        finite_positive("cell_radius", cell.cell_radius)?;
        finite_positive("pipette_radius", cell.pipette_radius)?;
        finite_positive("projection_length", cell.projection_length)?;
        finite_positive("tolerance", options.tolerance)?;
        let a = cell.cell_radius;
        let geometry_limit = |quantity, value: f64, limit: String| {
            Err(ModelError::InvalidInput {
                quantity,
                value,
                limit,
            })
        };
        if cell.pipette_radius >= a {
            return geometry_limit(
                "pipette_radius",
                cell.pipette_radius,
                format!("must be < cell_radius = {a:e} m"),
            );
        }
        if !(cell.contact_radius >= 0.0 && cell.contact_radius < a) {
            return geometry_limit(
                "contact_radius",
                cell.contact_radius,
                format!("must be in [0, cell_radius = {a:e} m)"),
            );
        }
        if cell.projection_length < cell.pipette_radius {
            return geometry_limit(
                "projection_length",
                cell.projection_length,
                format!("must be >= pipette_radius = {:e} m", cell.pipette_radius),
            );
        }
        for (quantity, value) in [
            ("area_modulus", scene.area_modulus),
            ("adhesion_energy", scene.adhesion_energy),
            ("series_stiffness", scene.series_stiffness),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return geometry_limit(quantity, value, "must be finite and >= 0 (0 = off)".into());
            }
        }
        let contact = match scene.contact {
            Contact::Fixed => {
                if cell.contact_radius <= 0.0 {
                    return geometry_limit(
                        "contact_radius",
                        cell.contact_radius,
                        "must be > 0 with fixed contact".into(),
                    );
                }
                if scene.adhesion_energy > 0.0 {
                    return geometry_limit(
                        "adhesion_energy",
                        scene.adhesion_energy,
                        "needs free contact".into(),
                    );
                }
                ContactLaw::Fixed {
                    contact_radius: cell.contact_radius / a,
                }
            }
            Contact::Free if scene.adhesion_energy > 0.0 => ContactLaw::Adhesion {
                adhesion_energy: scene.adhesion_energy / (pressure * a),
            },
            Contact::Free => ContactLaw::Free,
        };
        let area = cell.area() / (a * a);
        let area_law = if scene.area_modulus > 0.0 {
            finite_positive("reference_pressure", scene.reference_pressure)?;
            // A_ref = A0 / (1 + sigma0 / K_A), sigma0 of the reference sphere.
            let sigma0 = 0.5 * scene.reference_pressure * a * cell.pipette_radius
                / (a - cell.pipette_radius);
            let sigma = 0.5 * pressure * a * cell.pipette_radius / (a - cell.pipette_radius);
            if sigma0.max(sigma) > scene.area_modulus {
                // Eq. 16 would stretch the membrane by more than 100 %: no
                // membrane survives that (lysis comes at a few per cent).
                return geometry_limit(
                    "area_modulus",
                    scene.area_modulus,
                    format!(
                        "is below the tension {:e} N/m of this scene's sphere: the area would stretch by more than 100 % (Eq. 16)",
                        sigma0.max(sigma)
                    ),
                );
            }
            AreaLaw::Stretch {
                reference_area: area / (1.0 + sigma0 / scene.area_modulus),
                compliance: pressure * a / scene.area_modulus,
            }
        } else {
            AreaLaw::Constant
        };
        let problem = ShapeProblem {
            pipette_radius: cell.pipette_radius / a,
            area,
            volume: cell.volume() / a.powi(3),
            contact,
            area_law,
        };
        let tol = Tolerance {
            rtol: options.tolerance,
            atol: options.tolerance,
            ..Tolerance::default()
        };
        if let ContactLaw::Adhesion { adhesion_energy } = contact {
            // Young-Dupre needs gamma <= 2 sigma; sigma is near sigma0 at f = 0.
            let sigma = tension(1.0, problem.pipette_radius);
            if adhesion_energy >= 2.0 * sigma {
                return geometry_limit(
                    "adhesion_energy",
                    scene.adhesion_energy,
                    format!(
                        "must be < 2 sigma0 = {:e} J/m^2 (Young-Dupre, Eq. 18)",
                        2.0 * sigma * pressure * a
                    ),
                );
            }
        }
        Ok((problem, tol))
    }

    /// The solver of a scene whose f = 0 state `zero` is solved, after the
    /// domain check of that state.
    fn with_zero(
        scene: &ModelScene,
        pressure: f64,
        problem: ShapeProblem,
        tol: Tolerance,
        zero: Solution,
    ) -> Result<Solver, ModelError> {
        let cell = scene.cell;
        let a = cell.cell_radius;
        let rp = cell.pipette_radius;
        if zero.shot.projection_length * a < rp {
            return Err(ModelError::InvalidInput {
                quantity: "projection_length",
                value: cell.projection_length,
                limit: format!(
                    "the f = 0 state at this pressure leaves no projection in the pipette (Lp = {:e} m < Rp)",
                    zero.shot.projection_length * a
                ),
            });
        }
        // A wide adhesive contact (Rc > Rp, even psi_c > 90 deg) is a valid
        // truncated sphere: at f = 0, sin(psi_p) = Rp/R > 0, the membrane
        // clears the pipette face whatever the contact.
        Ok(Solver {
            scene: *scene,
            pressure,
            length: a,
            problem,
            tol,
            zero,
            limits: Arc::new(OnceLock::new()),
            snap: OnceLock::new(),
            x_end: OnceLock::new(),
            linear_range: Arc::new(OnceLock::new()),
        })
    }

    /// The same scene at another suction pressure. Where the shape depends
    /// on f/dp alone ([`ModelScene::shape_scales_with_pressure`]) this is a
    /// rescaling: the f = 0 state, the limits and every solution in model
    /// units are the same, and nothing is solved. Otherwise the scene is set
    /// up anew (one f = 0 solve; the limits are walked again when asked for).
    pub fn at_pressure(&self, pressure: f64) -> Result<Solver, ModelError> {
        if !self.scene.shape_scales_with_pressure() {
            // The f = 0 state moves a little with the pressure: solved from
            // the one in hand (a warm Newton, a few integrations), from
            // the sphere if that fails.
            let options = SolveOptions {
                tolerance: self.tol.rtol,
            };
            let (problem, tol) = Solver::problem_at(&self.scene, pressure, options)?;
            let warm = problem
                .solve(
                    Solver::zero_target(&problem),
                    self.zero.shot.x,
                    tol,
                    Some(&self.zero),
                )
                .ok()
                .filter(|z| distance(&z.shot.x, &self.zero.shot.x) < 0.05);
            return match warm {
                Some(zero) => Solver::with_zero(&self.scene, pressure, problem, tol, zero),
                None => Solver::new(&self.scene, pressure, options),
            };
        }
        finite_positive("pressure", pressure)?;
        Ok(Solver {
            scene: self.scene,
            pressure,
            length: self.length,
            problem: self.problem,
            tol: self.tol,
            zero: self.zero.clone(),
            limits: Arc::clone(&self.limits),
            snap: OnceLock::new(),
            x_end: OnceLock::new(),
            linear_range: Arc::clone(&self.linear_range),
        })
    }

    pub fn scene(&self) -> &ModelScene {
        &self.scene
    }

    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// The integrator tolerance the solves use.
    pub fn tolerance(&self) -> f64 {
        self.tol.rtol
    }

    fn force_unit(&self) -> f64 {
        self.pressure * self.length * self.length
    }

    /// Compliance of the series transducer in model units (dp R0 / k), 0 without one.
    fn series_compliance(&self) -> f64 {
        if self.scene.series_stiffness > 0.0 {
            self.pressure * self.length / self.scene.series_stiffness
        } else {
            0.0
        }
    }

    /// The f = 0 state of this scene at this pressure.
    pub fn zero_force(&self) -> State {
        self.state(&self.zero)
    }

    fn state(&self, sol: &Solution) -> State {
        let a = self.length;
        let s = &sol.shot;
        let zero = self.zero.shot.extension;
        let deflection = (s.extension - zero) * a;
        let force = s.force * self.force_unit();
        let stiffness = sol.stiffness * self.pressure * a;
        State {
            force,
            deflection,
            displacement: deflection + s.force * self.series_compliance() * a,
            extension: s.extension * a,
            extension_at_zero_force: zero * a,
            curvature_radius: s.x[0] * a,
            contour_length: (s.contact_radius + s.x[1]) * a,
            projection_length: s.projection_length * a,
            tension: s.tension * self.pressure * a,
            contact_radius: s.contact_radius * a,
            contact_angle: s.contact_angle,
            area: s.area * a * a,
            volume: s.volume * a.powi(3),
            stiffness,
            past_force_maximum: force > 0.0 && stiffness < 0.0,
            solution: sol.clone(),
        }
    }

    /// The linear spring constants at f = 0 and the scene's limits.
    pub fn stiffness_report(&self) -> Result<StiffnessReport, ModelError> {
        let zero = self.zero_force();
        let geometry = self.zero_force_geometry();
        let k29 = geometry.k_eq29();
        Ok(StiffnessReport {
            pressure: self.pressure,
            k_eq29: k29,
            k_eq30: geometry.k_eq30(),
            k_evans: geometry.k_evans(),
            tension: zero.tension,
            cell_radius: zero.curvature_radius,
            projection_length: zero.projection_length,
            extension: zero.extension,
            area: zero.area,
            volume: zero.volume,
            linear_range: *self
                .linear_range
                .get_or_init(|| self.linear_range(k29, 0.01) / self.length)
                * self.length,
            force_maximum: self.force_maximum().map(|s| s.force),
            adhesion_force_eq20: self
                .force_limit()
                .filter(|l| l.kind == LimitKind::Unbinding)
                .map(|l| l.state.force),
            force_minimum: self.push_limit().map(|l| l.state.force),
            k_eq29_uncertainty: None,
            k_eq29_uncertainty_budget: Default::default(),
        })
    }

    /// The f = 0 geometry Eqs. 29-30 and Evans use: the f = 0 sphere's radius,
    /// and the contact radius of the reference state (a free contact is a
    /// point at f = 0, where every formula gives k = 0; the reference
    /// contact radius is the one the experimenter measured).
    pub fn zero_force_geometry(&self) -> ZeroForceGeometry {
        zero_geometry(&self.scene, &self.zero, self.pressure)
    }

    /// Force for a given force: the state on the branch that starts at f = 0.
    pub fn solve_force(&self, force: f64) -> Result<State, ModelError> {
        if !force.is_finite() {
            return Err(ModelError::InvalidInput {
                quantity: "force",
                value: force,
                limit: "must be finite".into(),
            });
        }
        let f_hat = force / self.force_unit();
        if force > 0.0 {
            match self.scene.contact {
                Contact::Free if self.scene.adhesion_energy == 0.0 => {
                    return Err(ModelError::FreeContactCannotPull {
                        quantity: "force",
                        value: force,
                    })
                }
                _ => {}
            }
        }
        // The limits cost a walk along the branch: consult them only when
        // the direct way fails or ends past the fold.
        // A direct continuation can also land on a state of the same force
        // beyond a limit (a free contact's push past the face, where the
        // force turns back): then the march along the branch decides.
        // (The states past a fold or a turn of D, df/dD of the other sign,
        // are off the force-controlled branch: see `on_branch`.)
        let direct = self
            .continue_to(&self.zero, Path::Force, f_hat)
            .ok()
            .filter(|s| self.check_domain(s, "force", force).is_ok());
        if direct.is_none() {
            self.check_force_limits(force)?;
        }
        let sol = match direct {
            Some(s) => s,
            None => self
                .force_by_march(f_hat)
                .map_err(|e| no_convergence(format!("force {force:e} N"), e))?,
        };
        if (sol.shot.force - f_hat).abs() > 1e-7 * f_hat.abs() + 1e-11 {
            return Err(ModelError::NoConvergence {
                what: format!(
                    "force {force:e} N: the nearest state found has {:e} N",
                    sol.shot.force * self.force_unit()
                ),
                iterations: sol.iterations,
                residual: (sol.shot.force - f_hat).abs(),
            });
        }
        self.check_domain(&sol, "force", force)?;
        Ok(self.state(&sol))
    }

    /// Force for a measured displacement X (the deflection dD itself without a
    /// series transducer), warm-started from `near` when given.
    pub fn solve_displacement(
        &self,
        displacement: f64,
        near: Option<&State>,
    ) -> Result<State, ModelError> {
        if !displacement.is_finite() {
            return Err(ModelError::InvalidInput {
                quantity: "deflection",
                value: displacement,
                limit: "must be finite".into(),
            });
        }
        let free = self.scene.contact == Contact::Free;
        if free && self.scene.adhesion_energy == 0.0 && displacement > 0.0 {
            return Err(ModelError::FreeContactCannotPull {
                quantity: "deflection",
                value: displacement,
            });
        }
        let x_hat = displacement / self.length;
        // X = 0 is the f = 0 state itself (the only state of the branch
        // there); continuing to it from a push would end on a point contact,
        // where every path but the force is singular.
        if x_hat == 0.0 {
            return Ok(self.zero_force());
        }
        let direct = match self.warm_start(near, displacement, |s| s.displacement) {
            Some(s) => self
                .continue_to(s, Path::Displacement, x_hat)
                .or_else(|_| self.continue_to(&self.zero, Path::Displacement, x_hat)),
            None => self.continue_to(&self.zero, Path::Displacement, x_hat),
        };
        let solved = match direct {
            // Landed on a state of the same X off the branch's domain (past
            // the face, say) although X is within displacement control:
            // the march along the branch decides.
            Ok(sol)
                if self.check_domain(&sol, "deflection", displacement).is_err()
                    && self.within_displacement_control(displacement) =>
            {
                self.displacement_by_march(x_hat).or(Ok(sol))
            }
            Ok(sol) => Ok(sol),
            Err(_) => self.displacement_by_march(x_hat),
        };
        match solved {
            Ok(sol) => {
                self.check_domain(&sol, "deflection", displacement)?;
                // Past the snap, X falls as dD grows: no state of the
                // branch that a growing X reaches.
                let compliance = self.series_compliance();
                let past_fold = sol.shot.force > 0.0 && sol.stiffness < 0.0;
                if past_fold
                    && 1.0 + sol.stiffness * compliance <= 0.0
                    && self
                        .snap_through()
                        .is_some_and(|snap| displacement > snap.state.displacement)
                {
                    return Err(self.snap_error(displacement));
                }
                Ok(self.state(&sol))
            }
            Err(e) => {
                if !free && displacement > 0.0 && self.series_compliance() > 0.0 {
                    if let Some(snap) = self.snap_through() {
                        if displacement > snap.state.displacement {
                            return Err(self.snap_error(displacement));
                        }
                    }
                }
                if displacement < 0.0 {
                    // Where D turns before the push limit, deflection
                    // control ends there.
                    let end = self.displacement_end_state();
                    let at_limit = self.push_limit();
                    let turned = match (&end, &at_limit) {
                        (Some(e), Some(l)) => e.displacement != l.state.displacement,
                        _ => false,
                    };
                    if let (Some(end), true) = (end, turned) {
                        if displacement < end.displacement {
                            return Err(ModelError::BeyondDomain {
                                quantity: "deflection",
                                value: displacement,
                                limit: end.displacement,
                            });
                        }
                    }
                    if let Some(limit) = self.push_limit() {
                        if displacement < limit.state.displacement {
                            return Err(self.push_limit_error("deflection", displacement, &limit));
                        }
                    }
                }
                if free && displacement > 0.0 {
                    if let Some(limit) = self.force_limit() {
                        if displacement > limit.state.displacement {
                            return Err(ModelError::BeyondUnbinding {
                                force: f64::NAN,
                                unbinding_force: limit.state.force,
                            });
                        }
                    }
                }
                if !free && displacement > 0.0 {
                    if let Some(end) = self.pull_end() {
                        if displacement > end {
                            return Err(ModelError::BeyondDomain {
                                quantity: "deflection",
                                value: displacement,
                                limit: end,
                            });
                        }
                    }
                }
                Err(no_convergence(format!("deflection {displacement:e} m"), e))
            }
        }
    }

    /// Force for the cell's own deflection dD (no series transducer term),
    /// warm-started from `near` when given.
    pub fn solve_deflection(
        &self,
        deflection: f64,
        near: Option<&State>,
    ) -> Result<State, ModelError> {
        if self.scene.series_stiffness == 0.0 {
            return self.solve_displacement(deflection, near);
        }
        if !deflection.is_finite() {
            return Err(ModelError::InvalidInput {
                quantity: "deflection",
                value: deflection,
                limit: "must be finite".into(),
            });
        }
        let goal = self.zero.shot.extension + deflection / self.length;
        let start = self
            .warm_start(near, deflection, |s| s.deflection)
            .unwrap_or(&self.zero);
        let sol = self
            .continue_to(start, Path::Extension, goal)
            .map_err(|e| no_convergence(format!("deflection {deflection:e} m"), e))?;
        self.check_domain(&sol, "deflection", deflection)?;
        Ok(self.state(&sol))
    }

    /// The shooting's own state at deflection dD (m), its Newton started
    /// at `shape`, the same state found by other means (the quadrature's),
    /// on the mesh of `near`: a check of that state that costs a shot or
    /// two where a continuation from `near` costs several. Newton converges
    /// to the shooting's solution whatever the guess's own error; a guess
    /// that leads off the branch (or nowhere) fails, and the caller falls
    /// back on [`Solver::solve_deflection`].
    pub fn solve_deflection_from_shape(
        &self,
        deflection: f64,
        shape: &ShapeGuess,
        near: Option<&State>,
    ) -> Result<State, ModelError> {
        let guess = self.shape_unknowns(shape);
        let goal = self.zero.shot.extension + deflection / self.length;
        let fail = |e| no_convergence(format!("deflection {deflection:e} m from a shape"), e);
        let warm = near.map(|s| &s.solution);
        let sol = self
            .problem
            .solve(Target::Extension(goal), guess, self.tol, warm)
            .map_err(fail)?;
        if !self.on_branch(&sol, Path::Extension) {
            return Err(fail(ShootError::BadGuess));
        }
        self.check_domain(&sol, "deflection", deflection)?;
        Ok(self.state(&sol))
    }

    /// The shooting's force (N) at deflection dD (m) for the state of
    /// shape `shape` (found by other means), by chord steps with the
    /// Jacobian of `near` (a nearby solved state): a check of another
    /// method's state at a few shots' cost and no linearization, with the
    /// last contraction (how stale `near`'s Jacobian has become). Fails
    /// where the steps do not converge or the meridian leaves the branch
    /// (it turns past the face or its force and dD part signs); a caller
    /// falls back on a full solve.
    pub fn check_deflection_from_shape(
        &self,
        deflection: f64,
        shape: &ShapeGuess,
        near: &State,
    ) -> Result<(f64, f64), ModelError> {
        let a = self.length;
        let goal = self.zero.shot.extension + deflection / a;
        let (shot, contraction) = self
            .problem
            .solve_chord(
                Target::Extension(goal),
                self.shape_unknowns(shape),
                self.tol,
                &near.solution,
            )
            .map_err(|e| no_convergence(format!("deflection {deflection:e} m from a shape"), e))?;
        let dd = shot.extension - self.zero.shot.extension;
        let f = shot.force * self.lengthens_when_pulled();
        let same_sign = !((f < 0.0 && dd > 1e-12) || (f > 0.0 && dd < -1e-12));
        if !(shot.pipette_angle() < 1.5 * std::f64::consts::PI && same_sign) {
            return Err(no_convergence(
                format!("deflection {deflection:e} m from a shape: off the branch"),
                ShootError::BadGuess,
            ));
        }
        Ok((shot.force * self.force_unit(), contraction))
    }

    /// The shooting's unknowns (R, l, p) of a shape, in units of R0.
    fn shape_unknowns(&self, shape: &ShapeGuess) -> [f64; 3] {
        let a = self.length;
        let p = match self.problem.contact {
            ContactLaw::Fixed { .. } => shape.contact_angle,
            ContactLaw::Free => (shape.contact_radius / a).powi(2),
            ContactLaw::Adhesion { .. } => shape.contact_radius / a,
        };
        [shape.curvature_radius / a, shape.free_arc_length / a, p]
    }

    /// A nearby state to continue from, unless it is a free point contact
    /// (a singular start: see [`Solver::continue_to`]), or a free contact's
    /// target lies much nearer the point contact than it: there the seeded
    /// start from f = 0 (Eq. 15) is the short way, a continuation towards
    /// the singularity the long one.
    fn warm_start<'a>(
        &self,
        near: Option<&'a State>,
        target: f64,
        of: fn(&State) -> f64,
    ) -> Option<&'a Solution> {
        let state = near?;
        let s = &state.solution;
        let free = self.problem.contact == ContactLaw::Free;
        let point_contact = free && s.shot.x[2] <= 0.0;
        let towards_point = free && target.abs() < 0.1 * of(state).abs();
        (!point_contact && !towards_point).then_some(s)
    }

    /// f_max (fixed contact) or f* (adhesion), with the state there.
    pub fn force_limit(&self) -> Option<Limit> {
        self.limits().pull.as_ref().map(|(kind, s)| Limit {
            kind: *kind,
            state: self.state(s),
        })
    }

    /// The largest pulling force on the branch: f_max at the fold (glued),
    /// the force where it turns before the unbinding bound or else f* of
    /// Eq. 20 (adhesion), or the force at the limit that ends the pull.
    pub fn force_maximum(&self) -> Option<State> {
        let limits = self.limits();
        let limit = limits.pull.as_ref().map(|l| &l.1);
        match (&limits.pull_maximum, limit) {
            (Some(top), Some(end)) if top.shot.force > end.shot.force => Some(self.state(top)),
            (_, Some(end)) => Some(self.state(end)),
            (top, None) => top.as_ref().map(|s| self.state(s)),
        }
    }

    /// The most negative force with a solution: the first of the pipette
    /// face, the rod wrap (glued), the projection's end and the branch's end.
    pub fn push_limit(&self) -> Option<Limit> {
        self.limits().push.as_ref().map(|(kind, s)| Limit {
            kind: *kind,
            state: self.state(s),
        })
    }

    /// The largest displacement with a solution on the pulling side
    /// (fixed contact, past the fold), if the scene has one.
    pub fn pull_end(&self) -> Option<f64> {
        self.pull_end_state().map(|s| s.displacement)
    }

    /// The state at [`Solver::pull_end`].
    pub fn pull_end_state(&self) -> Option<State> {
        self.limits().pull_end.as_ref().map(|s| self.state(s))
    }

    /// What ends the glued pull at [`Solver::pull_end`]: D turning
    /// (`BranchEnd`, or psi_c past 180 deg), the projection's end or the
    /// equator at the mouth.
    pub fn pull_end_kind(&self) -> Option<LimitKind> {
        self.limits().pull_end_kind
    }

    /// The most negative measured displacement a displacement-controlled
    /// push reaches: where X = dD + f/k turns before the push limit (with a
    /// transducer in series), or D does (without), else the push limit's.
    pub fn displacement_end_state(&self) -> Option<State> {
        let compliance = self.series_compliance();
        if compliance == 0.0 {
            return self.push_end_state();
        }
        let end = self.x_end.get_or_init(|| {
            let sd = self.lengthens_when_pulled();
            let turns = move |s: &Solution, d: &[f64; 3]| {
                -sd * rate(
                    &(s.linearization.extension + s.linearization.force * compliance),
                    d,
                )
            };
            self.march_push(&turns).1
        });
        end.as_ref()
            .or(self.limits().push.as_ref().map(|l| &l.1))
            .map(|s| self.state(s))
    }

    /// The most negative deflection a deflection-controlled push reaches:
    /// where D turns before the push limit, else the push limit's.
    pub fn push_end_state(&self) -> Option<State> {
        let limits = self.limits();
        limits
            .push_end
            .as_ref()
            .or(limits.push.as_ref().map(|l| &l.1))
            .map(|s| self.state(s))
    }

    /// A glued pull with a transducer in series: where X = dD + f/k turns,
    /// past the force maximum (1 + (df/dD)/k = 0); the largest measured
    /// displacement with a state reached continuously from f = 0.
    pub fn snap_through(&self) -> Option<Limit> {
        self.snap
            .get_or_init(|| self.find_snap())
            .as_ref()
            .map(|s| Limit {
                kind: LimitKind::SnapThrough,
                state: self.state(s),
            })
    }
}

/// Pushes end where the curvature radius comes within this fraction of the
/// pipette radius (the tension, Eq. 12, then 1e6 times the aspiration's).
pub const RIGID: f64 = 1e-6;

fn no_convergence(what: impl Into<String>, e: ShootError) -> ModelError {
    let (iterations, residual) = match e {
        ShootError::BadGuess => {
            return ModelError::NoConvergence {
                what: format!(
                    "{}: no meridian reaches the pipette from the starting guess",
                    what.into()
                ),
                iterations: 0,
                residual: f64::INFINITY,
            }
        }
        ShootError::WrongBranch => (0, f64::NAN),
        ShootError::NoConvergence {
            iterations,
            residual,
        }
        | ShootError::Singular {
            iterations,
            residual,
        } => (iterations, residual),
    };
    ModelError::NoConvergence {
        what: what.into(),
        iterations,
        residual,
    }
}
