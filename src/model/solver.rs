//! One scene at one suction pressure: the f = 0 state, forward (force) and
//! inverse (deflection, displacement) solves, and the scene's limits.

use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

use serde::Serialize;

use super::dopri5::Tolerance;
use super::error::ModelError;
use super::geometry::Cell;
use super::shape::tension;
use super::shape::Meridian;
use super::shooting::{AreaLaw, ContactLaw, ShapeProblem, ShootError, Shot, Solution, Target};
use super::stiffness::{StiffnessReport, ZeroForceGeometry};
use super::Contact;
use nalgebra::Vector3;
use std::cell::OnceCell;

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

/// The limits in model units, so that every pressure of a scene whose shape
/// scales with dp shares them.
#[derive(Debug)]
struct Limits {
    pull: Option<(LimitKind, Solution)>,
    push: Option<(LimitKind, Solution)>,
    /// The largest deflection with a solution on the pulling side past
    /// the fold (fixed contact only), and what ends it there.
    pull_end: Option<Solution>,
    pull_end_kind: Option<LimitKind>,
    /// Adhesion: where the force turns before the unbinding bound, the
    /// branch's own maximum (a little above f* of Eq. 20).
    pull_maximum: Option<Solution>,
    /// Where D turns on the pushing side before the push limit (a soft or
    /// wide cell): deflection control ends there, force control goes on to
    /// the limit.
    push_end: Option<Solution>,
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

    /// The scene's force range: errors for a force beyond f_max, f* or the
    /// push limit; the limit state itself for a force exactly at one.
    fn check_force_limits(&self, force: f64) -> Result<(), ModelError> {
        if force > 0.0 {
            if let Some(limit) = self.force_limit() {
                let most = self.force_maximum().map_or(limit.state.force, |s| s.force);
                if force > most {
                    return Err(match limit.kind {
                        LimitKind::Unbinding => ModelError::BeyondUnbinding {
                            force,
                            unbinding_force: limit.state.force,
                        },
                        LimitKind::EquatorAtMouth => ModelError::EquatorAtMouth {
                            quantity: "force",
                            value: force,
                            limit: limit.state.force,
                        },
                        LimitKind::ProjectionEnd => ModelError::ProjectionExhausted {
                            quantity: "force",
                            value: force,
                            projection_length: limit.state.projection_length,
                            pipette_radius: self.scene.cell.pipette_radius,
                        },
                        _ => ModelError::BeyondForceMaximum {
                            force,
                            force_maximum: limit.state.force,
                        },
                    });
                }
            }
        } else if let Some(limit) = self.push_limit() {
            if force < limit.state.force {
                return Err(self.push_limit_error("force", force, &limit));
            }
        }
        Ok(())
    }

    /// Where continuation in X fails (past folds in f or psi_c): march along
    /// the branch from f = 0 until X reaches `x_hat`, unless X turns first
    /// (the end of displacement control), and polish that crossing.
    fn displacement_by_march(&self, x_hat: f64) -> Result<Solution, ShootError> {
        let compliance = self.series_compliance();
        let x_rate = move |s: &Solution, d: &[f64; 3]| {
            rate(
                &(s.linearization.extension + s.linearization.force * compliance),
                d,
            )
        };
        // The side whose X heads for the target at f = 0.
        let pull = self.direction_from_zero(true);
        let towards = (x_rate(&self.zero, &pull) * x_hat) > 0.0;
        let dir = if towards { pull } else { pull.map(|v| -v) };
        let sign = x_hat.signum();
        let zero = self.zero.shot.extension;
        let x_of = move |s: &Solution| s.shot.extension - zero + s.shot.force * compliance;
        let short = move |s: &Solution, _: &[f64; 3]| sign * (x_hat - x_of(s));
        let heading = move |s: &Solution, d: &[f64; 3]| sign * x_rate(s, d);
        let at = self.march_to(dir, &short, &heading)?;
        let target = self.target(Path::Displacement, x_hat);
        let polished = self
            .problem
            .solve(target, at.shot.x, self.tol, Some(&at))
            .ok()
            .filter(|s| distance(&s.shot.x, &at.shot.x) < 1e-6);
        Ok(polished.unwrap_or(at))
    }

    /// March from f = 0 along `dir` to where `short` (>= 0 short of the
    /// target) crosses zero, unless `heading` (>= 0 while the controlled
    /// quantity moves towards the target) turns first. A step can pass a
    /// fold with the target inside it (crossed twice): then the turn stops
    /// the march past the target, which lies between the step's start and
    /// the turn.
    fn march_to(
        &self,
        dir: [f64; 3],
        short: Gauge,
        heading: Gauge,
    ) -> Result<Solution, ShootError> {
        match self
            .march(&self.zero, dir, &[short, heading], &[], false)
            .end
        {
            MarchEnd::Crossed(0, at, _) => Ok(at),
            MarchEnd::Crossed(1, turn, step) if short(&turn, &step.1) < 0.0 => {
                let (from, d) = *step;
                Ok(self.refine_crossing(&from, d, &turn, short))
            }
            _ => Err(ShootError::BadGuess),
        }
    }

    /// Where continuation in f itself fails (near a fold, or where D turns
    /// on the way): march along the branch from f = 0 by pseudo-arclength
    /// until the force reaches `f_hat`, refine that crossing, and polish it
    /// with a Newton solve of the force itself.
    fn force_by_march(&self, f_hat: f64) -> Result<Solution, ShootError> {
        let sign = f_hat.signum();
        let dir = self.direction_from_zero(f_hat > 0.0);
        let short = move |s: &Solution, _: &[f64; 3]| sign * (f_hat - s.shot.force);
        let heading = move |s: &Solution, d: &[f64; 3]| sign * rate(&s.linearization.force, d);
        let at = self.march_to(dir, &short, &heading)?;
        let polished = self
            .problem
            .solve(Target::Force(f_hat), at.shot.x, self.tol, Some(&at))
            .ok()
            .filter(|s| self.on_branch(s, Path::Force) && distance(&s.shot.x, &at.shot.x) < 1e-6);
        Ok(polished.unwrap_or(at))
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

    /// X (m) lies before the end of displacement control on its side (the
    /// push's end, or the glued pull's), so a state must exist there.
    fn within_displacement_control(&self, displacement: f64) -> bool {
        if displacement < 0.0 {
            self.displacement_end_state()
                .is_none_or(|end| displacement > end.displacement)
        } else {
            self.pull_end().is_none_or(|end| displacement < end)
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

    /// A solution the equations allow but the experiment does not: the
    /// projection run out of the pipette, the membrane past the pipette's
    /// front face, a rod wrapped by the membrane, an adhesive contact below
    /// R_c*.
    fn check_domain(
        &self,
        sol: &Solution,
        quantity: &'static str,
        value: f64,
    ) -> Result<(), ModelError> {
        let s = &sol.shot;
        let rp = self.problem.pipette_radius;
        let at = |l: Option<Limit>| {
            l.map(|l| {
                if quantity == "force" {
                    l.state.force
                } else {
                    l.state.displacement
                }
            })
            .unwrap_or(f64::NAN)
        };
        if s.projection_length < rp {
            return Err(ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: s.projection_length * self.length,
                pipette_radius: self.scene.cell.pipette_radius,
            });
        }
        if s.x[0] < rp * (1.0 + RIGID) {
            return Err(ModelError::BeyondDomain {
                quantity,
                value,
                limit: at(self.push_limit()),
            });
        }
        if s.pipette_angle() < 0.5 * PI {
            return Err(ModelError::EquatorAtMouth {
                quantity,
                value,
                limit: if quantity == "force" {
                    at(self.force_limit())
                } else {
                    self.pull_end().unwrap_or(f64::NAN)
                },
            });
        }
        if s.pipette_angle() > PI {
            return Err(ModelError::PushLimit {
                quantity,
                value,
                limit: at(self.push_limit()),
                pipette_radius: self.scene.cell.pipette_radius,
            });
        }
        match self.problem.contact {
            ContactLaw::Fixed { .. } if s.contact_angle < -0.5 * PI => {
                Err(ModelError::IndentationLimit {
                    quantity,
                    value,
                    limit: at(self.push_limit()),
                })
            }
            ContactLaw::Fixed { .. } if s.contact_angle > PI => Err(ModelError::BeyondDomain {
                quantity,
                value,
                limit: if quantity == "force" {
                    at(self.force_limit())
                } else {
                    self.pull_end().unwrap_or(f64::NAN)
                },
            }),
            ContactLaw::Fixed { .. } => Ok(()),
            ContactLaw::Adhesion { .. }
                if s.contact_radius < 0.5 * s.x[0] * s.contact_angle.sin() =>
            {
                Err(ModelError::BeyondUnbinding {
                    force: s.force * self.force_unit(),
                    unbinding_force: self
                        .force_limit()
                        .map(|l| l.state.force)
                        .unwrap_or(f64::NAN),
                })
            }
            _ => Ok(()),
        }
    }

    fn snap_error(&self, displacement: f64) -> ModelError {
        ModelError::SnapThrough {
            displacement,
            limit: self
                .snap_through()
                .map(|l| l.state.displacement)
                .unwrap_or(f64::NAN),
            series_stiffness: self.scene.series_stiffness,
        }
    }

    fn push_limit_error(&self, quantity: &'static str, value: f64, limit: &Limit) -> ModelError {
        let at = if quantity == "force" {
            limit.state.force
        } else {
            limit.state.displacement
        };
        match limit.kind {
            LimitKind::IndentationLimit => ModelError::IndentationLimit {
                quantity,
                value,
                limit: at,
            },
            LimitKind::ProjectionEnd => ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: limit.state.projection_length,
                pipette_radius: self.scene.cell.pipette_radius,
            },
            LimitKind::BranchEnd => ModelError::BeyondDomain {
                quantity,
                value,
                limit: at,
            },
            _ => ModelError::PushLimit {
                quantity,
                value,
                limit: at,
                pipette_radius: self.scene.cell.pipette_radius,
            },
        }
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

    fn find_snap(&self) -> Option<Solution> {
        let compliance = self.series_compliance();
        if compliance == 0.0 || !matches!(self.problem.contact, ContactLaw::Fixed { .. }) {
            return None;
        }
        let (LimitKind::ForceMaximum, fold) = self.limits().pull.as_ref()? else {
            return None;
        };
        // From the fold on, along the way D grows; dX/ds = dD/ds + (df/ds)/k
        // is > 0 at the fold (df/ds = 0) and < 0 where D itself turns.
        let dir = fold.tangent;
        let snap = |s: &Solution, d: &[f64; 3]| {
            rate(
                &(s.linearization.extension + s.linearization.force * compliance),
                d,
            )
        };
        let grows = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.extension, d);
        // The branch's own ends come first where it reaches Lp = Rp or the
        // mouth before X turns (a fold at the mouth itself, say): no snap.
        let rp = self.problem.pipette_radius;
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        let equator = |s: &Solution, _: &[f64; 3]| s.shot.pipette_angle() - 0.5 * PI;
        let stops: [Gauge; 4] = [&snap, &grows, &projection, &equator];
        match self.march(fold, dir, &stops, &[], false).end {
            MarchEnd::Crossed(0 | 1, s, _) => Some(s),
            _ => None,
        }
    }

    fn limits(&self) -> &Limits {
        self.limits.get_or_init(|| self.find_limits())
    }

    /// +1 when pulling lengthens the cell at f = 0 (k0 >= 0), -1 for an
    /// unstable f = 0 state. Read from the stiffness, not from dD/ds there:
    /// at a free point contact the linearization is singular.
    fn lengthens_when_pulled(&self) -> f64 {
        if self.zero.stiffness < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// The direction along the family at f = 0 in which the force grows
    /// (`pull`) or falls: read off a short step, since at f = 0 the force's
    /// gradient can be as small as its finite-difference noise (a tiny
    /// adhesive contact, a point contact).
    fn direction_from_zero(&self, pull: bool) -> [f64; 3] {
        let t = self.zero.tangent;
        let minus = [-t[0], -t[1], -t[2]];
        let mut ds = 1e-3;
        while ds > 1e-9 {
            for d in [t, minus] {
                if let Ok(s) = self.arc_step(&self.zero, d, ds) {
                    if s.shot.force != 0.0 {
                        return if (s.shot.force > 0.0) == pull {
                            d
                        } else {
                            d.map(|v| -v)
                        };
                    }
                }
            }
            ds *= 0.1;
        }
        let up = rate(&self.zero.linearization.force, &t) >= 0.0;
        if up == pull {
            t
        } else {
            minus
        }
    }

    fn find_limits(&self) -> Limits {
        let rp = self.problem.pipette_radius;
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        let equator = |s: &Solution, _: &[f64; 3]| s.shot.pipette_angle() - 0.5 * PI;
        let (push, push_end) = self.walk_push();
        let mut limits = Limits {
            push,
            pull: None,
            pull_end: None,
            pull_end_kind: None,
            pull_maximum: None,
            push_end,
        };
        match self.problem.contact {
            ContactLaw::Fixed { .. } => {
                // The pull: f rises to the fold (f_max, a note), the march
                // goes on to where D turns (the end of deflection control),
                // or the projection runs out, or psi_c passes 180 deg.
                let dir = self.direction_from_zero(true);
                let sd = self.lengthens_when_pulled();
                let fold = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.force, d);
                let end =
                    move |s: &Solution, d: &[f64; 3]| sd * rate(&s.linearization.extension, d);
                let turned = |s: &Solution, _: &[f64; 3]| PI - s.shot.contact_angle;
                // Force control ends at the fold, deflection control where D
                // turns (after the fold, as a rule). Where D turns first (a
                // soft cell) both end there: beyond, the states are unstable
                // under force control too.
                let m = self.march(
                    &self.zero,
                    dir,
                    &[&end, &projection, &equator, &turned],
                    &[&fold],
                    false,
                );
                let fold = m.notes.into_iter().next().flatten();
                let stopped = match m.end {
                    MarchEnd::Crossed(k, s, _) => Some((k, s)),
                    _ => None,
                };
                limits.pull = match (fold, &stopped) {
                    (Some(f), _) => Some((LimitKind::ForceMaximum, f)),
                    (None, Some((0, s))) => Some((LimitKind::BranchEnd, s.clone())),
                    (None, Some((1, s))) => Some((LimitKind::ProjectionEnd, s.clone())),
                    (None, Some((2, s))) => Some((LimitKind::EquatorAtMouth, s.clone())),
                    _ => None,
                };
                limits.pull_end_kind = stopped.as_ref().map(|(k, _)| match k {
                    1 => LimitKind::ProjectionEnd,
                    2 => LimitKind::EquatorAtMouth,
                    _ => LimitKind::BranchEnd,
                });
                limits.pull_end = stopped.map(|(_, s)| s);
            }
            ContactLaw::Free => {}
            ContactLaw::Adhesion { .. } => {
                // The pull ends at R_c* (Eq. 21: Rc = R sin(psi_c) / 2, the
                // two roots of Eq. 19 meet and f = f*), or where the
                // projection runs out first.
                let dir = self.direction_from_zero(true);
                let unbinding = |s: &Solution, _: &[f64; 3]| {
                    s.shot.x[2] - 0.5 * s.shot.x[0] * s.shot.contact_angle.sin()
                };
                // D turning first (a soft cell) ends the branch too.
                let sd = self.lengthens_when_pulled();
                let end =
                    move |s: &Solution, d: &[f64; 3]| sd * rate(&s.linearization.extension, d);
                // The force can turn before R_c* (R and sigma of Eq. 20
                // move along the branch): noted, the branch's maximum.
                let fold = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.force, d);
                let m = self.march(
                    &self.zero,
                    dir,
                    &[&unbinding, &projection, &equator, &end],
                    &[&fold],
                    false,
                );
                limits.pull_maximum = m.notes.into_iter().next().flatten();
                limits.pull = match m.end {
                    MarchEnd::Crossed(0, s, _) => {
                        // Polish onto Eq. 21 itself.
                        let u = self
                            .problem
                            .solve(Target::UnbindingBound, s.shot.x, self.tol, Some(&s))
                            .unwrap_or(s);
                        Some((LimitKind::Unbinding, u))
                    }
                    MarchEnd::Crossed(1, s, _) => Some((LimitKind::ProjectionEnd, s)),
                    MarchEnd::Crossed(2, s, _) => Some((LimitKind::EquatorAtMouth, s)),
                    MarchEnd::Crossed(_, s, _) => Some((LimitKind::BranchEnd, s)),
                    _ => None,
                };
            }
        }
        limits
    }

    /// Walks the pushing branch for the limit of force control, the first
    /// of: the pipette face (psi_p = 180 deg), the rod wrapped (glued, psi_c
    /// = -90 deg), the projection run out (Lp = Rp), R within RIGID of Rp,
    /// or the pushing force turning; and for the end of deflection control,
    /// where D turns (before or after the force does) or the same stops.
    fn walk_push(&self) -> (Option<(LimitKind, Solution)>, Option<Solution>) {
        let sd = self.lengthens_when_pulled();
        let end = move |s: &Solution, d: &[f64; 3]| -sd * rate(&s.linearization.extension, d);
        self.march_push(&end)
    }

    /// The push march (see [`Solver::walk_push`]) with `end` the gauge of
    /// the controlled quantity turning (D, or X with a series spring): the
    /// limit of force control, and the end of that control.
    fn march_push(&self, end: Gauge) -> (Option<(LimitKind, Solution)>, Option<Solution>) {
        let rp = self.problem.pipette_radius;
        let dir = self.direction_from_zero(false);
        let face = |s: &Solution, _: &[f64; 3]| PI - s.shot.pipette_angle();
        let glued = matches!(self.problem.contact, ContactLaw::Fixed { .. });
        let wrap = move |s: &Solution, _: &[f64; 3]| {
            if glued {
                s.shot.contact_angle + 0.5 * PI
            } else {
                f64::INFINITY
            }
        };
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        // A cell nearly as wide as the pipette can stiffen without bound:
        // R falls towards Rp, the tension (Eq. 12) and the force diverge
        // while the shape tends to a fixed one. The branch is cut where R
        // is within RIGID of Rp, far beyond any membrane's lysis tension.
        let rigid = move |s: &Solution, _: &[f64; 3]| s.shot.x[0] - rp * (1.0 + RIGID);
        // Where the pushing force itself turns (a soft, wide cell can do
        // that; a thin rod just before it wraps) the most negative force is
        // reached: force control ends there, deflection control may go on.
        let turns = |s: &Solution, d: &[f64; 3]| -rate(&s.linearization.force, d);
        // D turning ends deflection control; beyond it, with f still
        // falling, the states are unstable under force control too (dD/df
        // = D_q' H^-1 D_q changes sign only where H is indefinite): the push
        // ends at the first of the two turns. With a spring in series `end`
        // is X turning instead, noted on the way (it may come first).
        let sd = self.lengthens_when_pulled();
        let d_turns = move |s: &Solution, d: &[f64; 3]| -sd * rate(&s.linearization.extension, d);
        let kinds = [
            LimitKind::PushLimit,
            LimitKind::IndentationLimit,
            LimitKind::ProjectionEnd,
            LimitKind::BranchEnd,
            LimitKind::BranchEnd,
            LimitKind::BranchEnd,
        ];
        let stops: [Gauge; 6] = [&face, &wrap, &projection, &rigid, &turns, &d_turns];
        let m = self.march(&self.zero, dir, &stops, &[end], false);
        let ended = m.notes.into_iter().next().flatten();
        let limit = match m.end {
            MarchEnd::Crossed(i, s, _) => Some((kinds[i], s)),
            // The march could go no further: the branch ends there.
            MarchEnd::Stuck(s) if s.shot.x != self.zero.shot.x => Some((LimitKind::BranchEnd, s)),
            _ => None,
        };
        let end = ended.or(limit.as_ref().map(|(_, s)| s.clone()));
        (limit, end)
    }

    /// A pseudo-arclength step of length `ds` from `from` along the unit
    /// direction `dir`. Refused when the corrector lands far from its
    /// predictor (another branch) or on a looped meridian.
    fn arc_step(&self, from: &Solution, dir: [f64; 3], ds: f64) -> Result<Solution, ShootError> {
        let sol = self.arc_step_once(from, dir, ds)?;
        // Step doubling: two half steps must land where the whole one did.
        // A step can straddle a sharp S of the family (a fold and its
        // return both inside it) with end tangents alike; the half steps
        // see into it.
        if ds.abs() > 1e-3 {
            let half = self.arc_step_once(from, dir, 0.5 * ds)?;
            let again = self.arc_step_once(&half, oriented(half.tangent, dir), 0.5 * ds)?;
            if distance(&again.shot.x, &sol.shot.x) > 0.05 * ds.abs() {
                return Err(ShootError::WrongBranch);
            }
        }
        Ok(sol)
    }

    fn arc_step_once(
        &self,
        from: &Solution,
        dir: [f64; 3],
        ds: f64,
    ) -> Result<Solution, ShootError> {
        let x0 = from.shot.x;
        let predicted: [f64; 3] = std::array::from_fn(|i| x0[i] + dir[i] * ds);
        let target = Target::Arclength {
            origin: x0,
            direction: dir,
            length: ds,
        };
        let sol = self
            .problem
            .solve(target, predicted, self.tol, Some(from))
            .or_else(|_| self.problem.solve(target, predicted, self.tol, None))?;
        let jump = distance(&sol.shot.x, &predicted);
        // A tangent that turned sharply within one step: another branch
        // crossing near this one, or a fold the step overshot; a shorter
        // step decides.
        let t = oriented(sol.tangent, dir);
        let turn = (t[0] * dir[0] + t[1] * dir[1] + t[2] * dir[2])
            .clamp(-1.0, 1.0)
            .acos();
        // The family's own tangent keeps its sense relative to the march
        // along a family; a step onto a nearby family (an imperfect
        // crossing) reverses it.
        let along = |s: &Solution, d: &[f64; 3]| {
            let f = s.family_tangent();
            (f[0] * d[0] + f[1] * d[1] + f[2] * d[2]).signum()
        };
        let same_family = along(&sol, &t) == along(from, &dir);
        if jump <= 0.25 * ds.abs() + 1e-4
            && turn < 0.3
            && same_family
            && sol.shot.pipette_angle() < 1.5 * PI
        {
            Ok(sol)
        } else {
            Err(ShootError::WrongBranch)
        }
    }

    /// Marches along the family from `from` (its tangent oriented along
    /// `dir`) in pseudo-arclength steps, which pass folds in f, D and p
    /// alike, until the first of `stops` turns negative (each is >= 0
    /// inside), refined along the step where it does. Each of `notes` is
    /// refined and recorded where it first turns negative, and the march
    /// goes on (`until_noted`: until every note is recorded).
    fn march(
        &self,
        from: &Solution,
        dir: [f64; 3],
        stops: &[Gauge],
        notes: &[Gauge],
        until_noted: bool,
    ) -> March {
        const MAX_STEP: f64 = 0.05;
        const MAX_LENGTH: f64 = 40.0;
        let mut prev = from.clone();
        let mut dir = dir;
        let mut ds = 0.5 * MAX_STEP;
        let mut travelled = 0.0;
        let mut recorded: Vec<Option<Solution>> = vec![None; notes.len()];
        while travelled < MAX_LENGTH {
            let next = match self.arc_step(&prev, dir, ds) {
                Ok(n) => n,
                Err(_) => {
                    ds *= 0.5;
                    if ds < 1e-7 {
                        return March {
                            end: MarchEnd::Stuck(prev),
                            notes: recorded,
                        };
                    }
                    continue;
                }
            };
            let next_dir = oriented(next.tangent, dir);
            // Of the stops crossed along the step, the one whose root comes first.
            let first = (0..stops.len())
                .filter(|&k| stops[k](&next, &next_dir) < 0.0)
                .map(|k| (k, self.refine_crossing(&prev, dir, &next, stops[k])))
                .min_by(|a, b| {
                    let da = distance(&a.1.shot.x, &prev.shot.x);
                    let db = distance(&b.1.shot.x, &prev.shot.x);
                    da.total_cmp(&db)
                });
            for (k, g) in notes.iter().enumerate() {
                if recorded[k].is_none() && g(&next, &next_dir) < 0.0 {
                    let at = self.refine_crossing(&prev, dir, &next, *g);
                    // A note past the stop the march ends at is off the
                    // branch. One at the stop itself, within the crossings'
                    // resolution, is on it: the glued fold where the
                    // equator reaches the mouth (f = pi Rp^2 dp there).
                    let before_stop = first.as_ref().is_none_or(|(_, end)| {
                        distance(&at.shot.x, &prev.shot.x)
                            <= distance(&end.shot.x, &prev.shot.x) + 1e-9
                    });
                    if before_stop {
                        recorded[k] = Some(at);
                    }
                }
            }
            if until_noted && !notes.is_empty() && recorded.iter().all(Option::is_some) {
                return March {
                    end: MarchEnd::Noted,
                    notes: recorded,
                };
            }
            if let Some((k, at)) = first {
                return March {
                    end: MarchEnd::Crossed(k, at, Box::new((prev, dir))),
                    notes: recorded,
                };
            }
            travelled += ds;
            prev = next;
            dir = next_dir;
            ds = (2.0 * ds).min(MAX_STEP);
        }
        March {
            end: MarchEnd::Exhausted,
            notes: recorded,
        }
    }

    /// Where `g` turns negative between `a` (g >= 0, tangent oriented along
    /// `dir`) and `b` (g < 0): bisection-secant along the chord, each point
    /// a pseudo-arclength solve from `a`. Returns the last state inside.
    fn refine_crossing(&self, a: &Solution, dir: [f64; 3], b: &Solution, g: Gauge) -> Solution {
        let chord: [f64; 3] = std::array::from_fn(|i| b.shot.x[i] - a.shot.x[i]);
        let length = distance(&b.shot.x, &a.shot.x);
        if !(length > 0.0) {
            return a.clone();
        }
        let u = chord.map(|c| c / length);
        let value = |s: &Solution| g(s, &oriented(s.tangent, dir));
        let (mut lo, mut hi) = ((0.0, a.clone()), (1.0, b.clone()));
        let (mut glo, mut ghi) = (value(a), value(b));
        // Illinois: an end kept twice in a row has its value halved in the
        // secant, so the bracket shrinks from both sides.
        let (mut wlo, mut whi) = (glo, ghi);
        let mut last_side = 0i8;
        for _ in 0..80 {
            if (hi.0 - lo.0) * length < 1e-13 {
                break;
            }
            let secant = lo.0 - wlo * (hi.0 - lo.0) / (whi - wlo);
            let mid = 0.5 * (lo.0 + hi.0);
            let theta = if secant.is_finite() && (secant - mid).abs() < 0.4 * (hi.0 - lo.0) {
                secant
            } else {
                mid
            };
            let at = |theta: f64| {
                let target = Target::Arclength {
                    origin: a.shot.x,
                    direction: u,
                    length: theta * length,
                };
                let guess: [f64; 3] = std::array::from_fn(|i| a.shot.x[i] + chord[i] * theta);
                // Near a fold the corrector can run off to a far state
                // of the plane (another family): only one near the chord
                // counts.
                let near = |s: &Solution| {
                    let sign = s.fixed_parameter_sign();
                    distance(&s.shot.x, &guess) <= 0.5 * length
                        && (sign == a.fixed_parameter_sign() || sign == b.fixed_parameter_sign())
                };
                self.problem
                    .solve(target, guess, self.tol, Some(&lo.1))
                    .ok()
                    .filter(near)
                    .or_else(|| {
                        self.problem
                            .solve(target, guess, self.tol, Some(&hi.1))
                            .ok()
                            .filter(near)
                    })
            };
            // A secant step the corrector cannot reach gets a bisection.
            let Some((theta, s)) = at(theta)
                .map(|s| (theta, s))
                .or_else(|| at(mid).map(|s| (mid, s)))
            else {
                break;
            };
            let gs = value(&s);
            if gs >= 0.0 {
                (lo, glo, wlo) = ((theta, s), gs, gs);
                whi = if last_side == 1 { 0.5 * whi } else { ghi };
                last_side = 1;
            } else {
                (hi, ghi, whi) = ((theta, s), gs, gs);
                wlo = if last_side == -1 { 0.5 * wlo } else { glo };
                last_side = -1;
            }
            if gs.abs() < 1e-14 {
                break;
            }
        }
        // The last state inside, unless the one just outside is on the root.
        if ghi.abs() < 1e-13 && ghi.abs() < glo.abs() {
            hi.1
        } else {
            lo.1
        }
    }

    /// Largest |dD| within which k * dD stays within `rel` of the exact force,
    /// on every side the scene allows.
    fn linear_range(&self, k: f64, rel: f64) -> f64 {
        let k_hat = k / (self.pressure * self.length);
        let mut range = f64::INFINITY;
        let pull = !matches!(self.problem.contact, ContactLaw::Free);
        let sides: &[f64] = if pull { &[1.0, -1.0] } else { &[-1.0] };
        for &side in sides {
            let limit = if side > 0.0 {
                self.force_limit().map(|l| l.state.deflection / self.length)
            } else {
                self.push_limit().map(|l| l.state.deflection / self.length)
            };
            let mut span = limit.map(f64::abs).unwrap_or(0.5).min(0.5);
            let err = |d: f64| -> Option<f64> {
                let s = self
                    .continue_to(&self.zero, Path::Extension, self.zero.shot.extension + d)
                    .ok()?;
                Some((k_hat * d - s.shot.force).abs() / s.shot.force.abs())
            };
            // Expand until the error exceeds rel (or the side ends), then bisect.
            let mut lo = 0.0;
            let mut hi = None;
            let mut d = 1e-3;
            while d <= span {
                match err(side * d) {
                    Some(e) if e <= rel => lo = d,
                    _ => {
                        hi = Some(d);
                        break;
                    }
                }
                d *= 1.5;
            }
            let Some(mut hi) = hi else {
                span = lo;
                range = range.min(span * self.length);
                continue;
            };
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                match err(side * mid) {
                    Some(e) if e <= rel => lo = mid,
                    _ => hi = mid,
                }
                if hi - lo < 1e-7 {
                    break;
                }
            }
            range = range.min(lo * self.length);
        }
        range
    }

    /// A corrector may converge onto another branch of the family (past the
    /// end of a pull, where D turns back, say): a solution far from its
    /// predictor, or off the branch by [`Solver::on_branch`], is refused.
    fn accept(
        &self,
        path: Path,
        from: &Solution,
        predicted: [f64; 3],
        sol: Solution,
    ) -> Result<Solution, ShootError> {
        // Continuation along one path cannot pass a fold in p (the march
        // does): a changed sign is another family, or such a fold.
        if sol.fixed_parameter_sign() != from.fixed_parameter_sign() {
            return Err(ShootError::WrongBranch);
        }
        let x0 = from.shot.x;
        let jump = (0..3)
            .map(|i| (sol.shot.x[i] - predicted[i]).abs())
            .fold(0.0, f64::max);
        let reach = 0.25
            * (0..3)
                .map(|i| (predicted[i] - x0[i]).abs())
                .fold(0.0, f64::max)
            + 0.01;
        if path == Path::ContactParameter || (self.on_branch(&sol, path) && jump <= reach) {
            Ok(sol)
        } else {
            Err(ShootError::WrongBranch)
        }
    }

    /// Predictor-corrector continuation from `from` to `value` of `path`,
    /// subdividing the way when a corrector fails.
    ///
    /// A free contact at f = 0 is a point, where D ~ Rc^2 ln(Rc) makes every
    /// path but the force singular: from there, step off with a force solve
    /// first (force is regular, f ~ Rc^2 by Eq. 15), at the force the linear
    /// spring or Eq. 15 predicts.
    fn continue_to(&self, from: &Solution, path: Path, value: f64) -> Result<Solution, ShootError> {
        let point_contact = self.problem.contact == ContactLaw::Free && from.shot.x[2] <= 0.0;
        if point_contact && path == Path::Force && value < 0.0 {
            // Eq. 15 gives the contact for this force at the f = 0 radius:
            // a guess on the right branch, which the tangent of a point
            // contact (df/dD = 0 there) cannot give.
            let [r, ell, _] = from.shot.x;
            let two_pi_sigma = 2.0 * PI * tension(r, self.problem.pipette_radius);
            let guess = [r, ell, -value * r / two_pi_sigma];
            if let Ok(sol) = self
                .problem
                .solve(Target::Force(value), guess, self.tol, None)
            {
                if self.on_branch(&sol, Path::Force)
                    && sol.fixed_parameter_sign() == from.fixed_parameter_sign()
                {
                    return Ok(sol);
                }
            }
        }
        if point_contact && path != Path::Force {
            let r = from.shot.x[0];
            let two_pi_sigma = 2.0 * PI * tension(r, self.problem.pipette_radius);
            // A point contact's own Eq. 29 slope is 0: take the one of a
            // contact a tenth of the cell wide for the guess.
            let g = self.zero_force_geometry();
            let g = ZeroForceGeometry {
                contact_radius: g.contact_radius.max(0.1 * g.cell_radius),
                ..g
            };
            let k_hat = g.k_eq29() / (self.pressure * self.length);
            let f_hat = match path {
                Path::ContactParameter => -two_pi_sigma * value / r,
                Path::Extension => 0.5 * k_hat * (value - from.shot.extension),
                // X = dD + f/k: the cell and the transducer in series.
                _ => 0.5 * value / (1.0 / k_hat + self.series_compliance()),
            };
            if f_hat < 0.0 {
                let seed = self.continue_to(from, Path::Force, f_hat)?;
                return self.continue_to(&seed, path, value);
            }
        }
        let mut current = from.clone();
        let mut remaining = value - self.path_value(&current, path);
        let mut step = remaining;
        let mut last_err = ShootError::BadGuess;
        let mut failures = 0;
        for _ in 0..64 {
            if remaining == 0.0 {
                return Ok(current);
            }
            let goal = self.path_value(&current, path) + step;
            let goal = if (step - remaining).abs() <= 1e-15 * remaining.abs() {
                value
            } else {
                goal
            };
            let rate = self.path_rate(&current, path);
            let t = current.tangent;
            let ds = if rate.is_finite() && rate.abs() > 1e-12 {
                step / rate
            } else {
                0.0
            };
            let x0 = current.shot.x;
            let predicted = [x0[0] + t[0] * ds, x0[1] + t[1] * ds, x0[2] + t[2] * ds];
            let target = self.target(path, goal);
            let attempt = self
                .problem
                .solve(target, predicted, self.tol, Some(&current))
                .or_else(|_| self.problem.solve(target, x0, self.tol, None));
            // Halved when the corrector lands off the branch (see accept).
            let attempt = attempt.and_then(|sol| self.accept(path, &current, predicted, sol));
            match attempt {
                Ok(sol) => {
                    failures = 0;
                    remaining = value - self.path_value(&sol, path);
                    current = sol;
                    if goal == value {
                        return Ok(current);
                    }
                    step = if step.abs() < remaining.abs() {
                        2.0 * step
                    } else {
                        remaining
                    };
                    if step.abs() > remaining.abs() {
                        step = remaining;
                    }
                }
                Err(e) => {
                    // A way that fails ten times running (a step 1000 times
                    // shorter) has no solution ahead: give up, cheaply.
                    last_err = e;
                    step *= 0.5;
                    failures += 1;
                    if step.abs() < 1e-12 || failures >= 10 {
                        break;
                    }
                }
            }
        }
        Err(last_err)
    }

    /// On the branch that starts at f = 0 and that `path` follows, as far as
    /// one solution can tell: its meridian does not loop, and, for a
    /// deflection-controlled path, pulling lengthens the cell (the other way
    /// round for an unstable f = 0 state) and D moves along the family's own
    /// tangent the way it does at f = 0; for a force-controlled path, df/dD
    /// keeps its f = 0 sign (force control ends where f or D turns).
    fn on_branch(&self, s: &Solution, path: Path) -> bool {
        // The same equations have solutions whose meridian turns a full
        // circle more (psi_p past 360 deg, sin psi_p harmless again), found
        // by a corrector from a poor guess; the branch itself ends at the
        // face (psi_p = 180 deg).
        let simple = s.shot.pipette_angle() < 1.5 * PI;
        if path == Path::Force {
            // Force control holds while df/dD keeps its f = 0 sign: a pull
            // ends at its fold (f_max), a push where f or D turns, and the
            // states beyond, of the same force, belong to no force-controlled
            // branch.
            let stable = if s.shot.force > 0.0 {
                s.stiffness > 0.0
            } else {
                s.stiffness * self.lengthens_when_pulled() >= 0.0
            };
            return simple && stable;
        }
        let dd = s.shot.extension - self.zero.shot.extension;
        let f = s.shot.force * self.lengthens_when_pulled();
        let same_sign = !((f < 0.0 && dd > 1e-12) || (f > 0.0 && dd < -1e-12));
        // The sign of dD along grad(rho_end) x grad(area) flips exactly where
        // D turns, whichever of psi_c, Rc and f turn on the way. A free
        // contact's zero is a point contact, where D ~ Rc^2 ln(Rc) and no
        // linearization holds: there the contact widens as the cell
        // shortens all the way (p = Rc^2 grows, D falls).
        let monotone = if self.problem.contact == ContactLaw::Free {
            !(s.extension_per_parameter() > 0.0)
        } else {
            s.orientation == self.zero.orientation
        };
        simple && same_sign && monotone
    }

    fn target(&self, path: Path, value: f64) -> Target {
        match path {
            Path::Force => Target::Force(value),
            Path::Extension => Target::Extension(value),
            Path::Displacement => {
                let compliance = self.series_compliance();
                if compliance == 0.0 {
                    Target::Extension(self.zero.shot.extension + value)
                } else {
                    Target::Displacement {
                        zero_extension: self.zero.shot.extension,
                        displacement: value,
                        compliance,
                    }
                }
            }
            Path::ContactParameter => Target::ContactParameter(value),
        }
    }

    fn path_value(&self, s: &Solution, path: Path) -> f64 {
        match path {
            Path::Force => s.shot.force,
            Path::Extension => s.shot.extension,
            Path::Displacement => {
                s.shot.extension - self.zero.shot.extension
                    + s.shot.force * self.series_compliance()
            }
            Path::ContactParameter => s.shot.x[2],
        }
    }

    /// d(path value)/d(arc length of the tangent).
    fn path_rate(&self, s: &Solution, path: Path) -> f64 {
        let dd = s.extension_rate;
        match path {
            Path::Force => s.stiffness * dd,
            Path::Extension => dd,
            Path::Displacement => dd * (1.0 + s.stiffness * self.series_compliance()),
            Path::ContactParameter => s.tangent[2],
        }
    }
}

/// Pushes end where the curvature radius comes within this fraction of the
/// pipette radius (the tension, Eq. 12, then 1e6 times the aspiration's).
pub const RIGID: f64 = 1e-6;

/// A quantity along the family, >= 0 inside, for [`Solver::march`]: of a
/// solution and the unit tangent there, oriented along the march.
type Gauge<'a> = &'a dyn Fn(&Solution, &[f64; 3]) -> f64;

/// How a [`Solver::march`] ended.
enum MarchEnd {
    /// Stop `k` turned negative: the last state inside, and the state the
    /// last step started from with the march's direction there.
    Crossed(usize, Solution, Box<(Solution, [f64; 3])>),
    /// No step went further.
    Stuck(Solution),
    /// The march ran its whole length.
    Exhausted,
    /// Every note was recorded (a march asked to go on until then).
    Noted,
}

struct March {
    end: MarchEnd,
    /// Per note, where it first turned negative.
    notes: Vec<Option<Solution>>,
}

/// d/ds of a quantity with gradient `grad` along the unit tangent `t`.
fn rate(grad: &Vector3<f64>, t: &[f64; 3]) -> f64 {
    grad[0] * t[0] + grad[1] * t[1] + grad[2] * t[2]
}

/// `t` or `-t`, whichever points along `along`.
fn oriented(t: [f64; 3], along: [f64; 3]) -> [f64; 3] {
    if t[0] * along[0] + t[1] * along[1] + t[2] * along[2] < 0.0 {
        [-t[0], -t[1], -t[2]]
    } else {
        t
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Path {
    Force,
    Extension,
    Displacement,
    ContactParameter,
}

/// The f = 0 state in closed form: with c = 0 the free part is a sphere
/// (Eqs. 11 and 13), cut by the contact plane and the pipette mouth, whose
/// radius R closes the area law once the volume fixes Lp: a 1-D root,
/// bracketed and bisected. Exact up to round-off, it starts the shooting
/// solve of the f = 0 state on the right branch for any geometry.
fn sphere_guess(problem: &ShapeProblem) -> Option<[f64; 3]> {
    let rp = problem.pipette_radius;
    // The sphere of radius r in this scene: (contact radius, contact angle).
    let contact = |r: f64| -> Option<(f64, f64)> {
        match problem.contact {
            ContactLaw::Fixed { contact_radius } => {
                (contact_radius < r).then(|| (contact_radius, (contact_radius / r).asin()))
            }
            ContactLaw::Free => Some((0.0, 0.0)),
            ContactLaw::Adhesion { adhesion_energy } => {
                let cos_psi = 1.0 - adhesion_energy / tension(r, rp);
                (cos_psi >= -1.0).then(|| {
                    let psi = cos_psi.acos();
                    (r * psi.sin(), psi)
                })
            }
        }
    };
    let residual = |r: f64| -> Option<f64> {
        let (rc, psi_c) = contact(r)?;
        // Heights of the contact plane below and the pipette mouth above
        // the equator; a contact past the equator (strong adhesion, psi_c >
        // 90 deg) lies above it, a < 0.
        let (a, b) = (r * psi_c.cos(), (r * r - rp * rp).sqrt());
        let v1 = PI * (r * r * (a + b) - (a.powi(3) + b.powi(3)) / 3.0);
        let a1 = 2.0 * PI * r * (a + b);
        let lp = (problem.volume - v1 + PI * rp.powi(3) / 3.0) / (PI * rp * rp);
        let area = PI * rc * rc + a1 + 2.0 * PI * rp * lp;
        let required = match problem.area_law {
            AreaLaw::Constant => problem.area,
            AreaLaw::Stretch {
                reference_area,
                compliance,
            } => reference_area * (1.0 + tension(r, rp) * compliance),
        };
        Some(area - required)
    };
    let at = |r: f64| -> [f64; 3] {
        let (rc, psi_c) = contact(r).unwrap_or((0.0, 0.0));
        let ell = r * (PI - (rp / r).asin() - psi_c);
        let p = match problem.contact {
            ContactLaw::Fixed { .. } => psi_c,
            ContactLaw::Free => 0.0,
            ContactLaw::Adhesion { .. } => rc,
        };
        [r, ell, p]
    };
    // Scan outwards from R = R0 (the reference sphere) for a sign change.
    let grid: Vec<f64> = (0..=400)
        .map(|i| rp * (1.0 + 1e-6) + (3.0 - rp) * (i as f64 / 400.0).powi(2))
        .collect();
    let mut best: Option<(f64, f64)> = None;
    for w in grid.windows(2) {
        let (Some(fa), Some(fb)) = (residual(w[0]), residual(w[1])) else {
            continue;
        };
        if fa.signum() != fb.signum() {
            let (mut lo, mut hi, mut flo) = (w[0], w[1], fa);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                let Some(fm) = residual(mid) else { break };
                if fm.signum() == flo.signum() {
                    lo = mid;
                    flo = fm;
                } else {
                    hi = mid;
                }
                if hi - lo < 1e-15 {
                    break;
                }
            }
            let r = 0.5 * (lo + hi);
            // Of several roots, the one nearest the reference radius.
            if best.is_none_or(|(b, _)| (r - 1.0).abs() < (b - 1.0).abs()) {
                best = Some((r, 0.0));
            }
        }
    }
    best.map(|b| at(b.0))
}

/// The f = 0 geometry of [`Solver::zero_force_geometry`] for `scene`, its
/// f = 0 state `zero` (in units of its R0) and `pressure`.
fn zero_geometry(scene: &ModelScene, zero: &Solution, pressure: f64) -> ZeroForceGeometry {
    let a = scene.cell.cell_radius;
    ZeroForceGeometry {
        cell_radius: zero.shot.x[0] * a,
        pipette_radius: scene.cell.pipette_radius,
        contact_radius: match scene.contact {
            Contact::Fixed => scene.cell.contact_radius,
            Contact::Free => scene.cell.contact_radius.max(zero.shot.contact_radius * a),
        },
        pressure,
    }
}

/// Another scene (or pressure) seen from a solver: its shape problem and
/// its f = 0 extension, solved warm from the solver's own f = 0 state. A
/// derivative in a scene input is the difference of two of these
/// ([`LinearResponse::force_derivative`]).
#[derive(Clone, Debug)]
pub struct Perturbation {
    problem: ShapeProblem,
    /// R0 of the perturbed scene (its unit of length).
    length: f64,
    pressure: f64,
    /// D0 in units of `length`.
    zero_extension: f64,
    /// Eq. 29 at its f = 0 state (N/m).
    k_eq29: f64,
}

impl Perturbation {
    /// The suction pressure (Pa) of the perturbed scene.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// k_eq29 of the perturbed scene (N/m).
    pub fn k_eq29(&self) -> f64 {
        self.k_eq29
    }

    /// The same perturbation at another suction pressure, for a scene whose
    /// shape scales with dp ([`ModelScene::shape_scales_with_pressure`]):
    /// in model units nothing moves, only the unit of force.
    pub fn at_pressure(&self, pressure: f64) -> Perturbation {
        Perturbation {
            pressure,
            k_eq29: self.k_eq29 * pressure / self.pressure,
            ..self.clone()
        }
    }
}

/// The force at one solved state, linearized in the scene's inputs at fixed
/// cell deflection dD: the implicit function theorem on the shooting's
/// closure, rho(L) = Rp and the area law, and the target D - D0 = dD.
pub struct LinearResponse<'a> {
    solver: &'a Solver,
    state: &'a State,
    /// w with J^T w = grad_x f (N per model unit): df = df|_x - w . dR|_x.
    weights: Option<Vector3<f64>>,
    /// The meridian's columns in the contact edge (Rc, psi_c), made on
    /// first need.
    columns: OnceCell<Option<[Meridian; 2]>>,
}

impl Solver {
    /// `scene` at `pressure` as a [`Perturbation`] of this solver (a scene
    /// near this one: its f = 0 state is solved from this solver's).
    pub fn perturbation(
        &self,
        scene: &ModelScene,
        pressure: f64,
    ) -> Result<Perturbation, ModelError> {
        let options = SolveOptions {
            tolerance: self.tol.rtol,
        };
        let (problem, tol) = Solver::problem_at(scene, pressure, options)?;
        let zero = problem
            .solve(
                Solver::zero_target(&problem),
                self.zero.shot.x,
                tol,
                Some(&self.zero),
            )
            .ok()
            .filter(|z| distance(&z.shot.x, &self.zero.shot.x) < 0.05)
            .ok_or_else(|| ModelError::NoConvergence {
                what: "the f = 0 state of a perturbed scene (for a derivative)".into(),
                iterations: 0,
                residual: f64::NAN,
            })?;
        Ok(Perturbation {
            problem,
            length: scene.cell.cell_radius,
            pressure,
            zero_extension: zero.shot.extension,
            k_eq29: zero_geometry(scene, &zero, pressure).k_eq29(),
        })
    }

    /// The linearization of the force at `state` (a state of this solver)
    /// in the scene's inputs, at fixed cell deflection.
    pub fn linear_response<'a>(&'a self, state: &'a State) -> LinearResponse<'a> {
        let sol = &state.solution;
        let jac = self
            .problem
            .jacobian(&sol.linearization, &sol.shot, Target::Extension(0.0));
        let grad = sol.linearization.force * self.force_unit();
        LinearResponse {
            solver: self,
            state,
            weights: jac.transpose().try_inverse().map(|m| m * grad),
            columns: OnceCell::new(),
        }
    }
}

impl LinearResponse<'_> {
    /// df/dh (N per unit of h) at fixed dD, h the parameter of a change of
    /// the scene whose values at h = +step and -step are `plus` and `minus`
    /// (a central difference of the residuals at the solved unknowns: the
    /// closure's partials, no solve). None where the closure's Jacobian is
    /// singular (where D turns) or the meridian's edge columns do not exist.
    pub fn force_derivative(
        &self,
        plus: &Perturbation,
        minus: &Perturbation,
        step: f64,
    ) -> Option<f64> {
        // D - D0 = 0 is the f = 0 state of every scene: the force there is
        // 0 whatever the inputs.
        if self.state.deflection == 0.0 {
            return Some(0.0);
        }
        let w = self.weights?;
        let (fp, rp) = self.residual(plus)?;
        let (fm, rm) = self.residual(minus)?;
        Some(((fp - fm) - w.dot(&(rp - rm))) / (2.0 * step))
    }

    /// The force (N) and the residuals of `p`'s problem at this state's
    /// unknowns.
    fn residual(&self, p: &Perturbation) -> Option<(f64, Vector3<f64>)> {
        let shot: &Shot = &self.state.solution.shot;
        let [r, _, q] = shot.x;
        let edge = p.problem.boundary(r, q)?;
        let moved = (edge.0 - shot.contact_radius, edge.1 - shot.contact_angle);
        let mut end = shot.end;
        if moved != (0.0, 0.0) {
            let columns = self
                .columns
                .get_or_init(|| {
                    let s = self.solver;
                    s.problem
                        .edge_columns(shot, s.tol, &self.state.solution.mesh)
                })
                .as_ref()?;
            end += columns[0] * moved.0 + columns[1] * moved.1;
        }
        let s = p.problem.assemble(shot.x, edge, end);
        let [a, b] = p.problem.closure(&s);
        let target = s.extension - p.zero_extension - self.state.deflection / p.length;
        Some((
            s.force * p.pressure * p.length * p.length,
            Vector3::new(a, b, target),
        ))
    }
}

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
