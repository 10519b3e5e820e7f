//! The linear response: the range within which the linear force k dD
//! holds, and the force linearized in the scene's inputs ([`Perturbation`],
//! [`LinearResponse`]).

use std::cell::OnceCell;

use nalgebra::Vector3;

use super::march::{distance, Path};
use super::zero::zero_geometry;
use super::{ModelScene, SolveOptions, Solver, State};
use crate::model::error::ModelError;
use crate::model::shape::Meridian;
use crate::model::shooting::{ContactLaw, ShapeProblem, Shot, Target};

impl Solver {
    /// Largest |dD| within which k * dD stays within `rel` of the exact force,
    /// on every side the scene allows.
    pub(super) fn linear_range(&self, k: f64, rel: f64) -> f64 {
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
