//! Force-deflection curves of a scene, with the linear springs beside the
//! exact force: the rows of `bfp curve` and its plot.

use serde::Serialize;

use crate::model::{ModelError, Solver, State, StiffnessReport};

/// What a curve sweeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sweep {
    /// Forces from..to (N), on the branch from f = 0.
    Force { from: f64, to: f64 },
    /// Measured displacements from 0 to `to` (m), through any fold.
    Displacement { to: f64 },
}

/// One point of a curve (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurvePoint {
    #[serde(flatten)]
    pub state: State,
    /// k_eq29 * dD, k_eq30 * dD and k_evans * dD: the linear springs.
    pub force_eq29: f64,
    pub force_eq30: f64,
    pub force_evans: f64,
}

/// The sweep a scene is best shown with: for a glued contact, pulling up to
/// the largest deflection with a solution (through the force maximum); for a
/// free contact, pushing to the push limit; with adhesion, from the push
/// limit to the unbinding bound.
pub fn default_sweep(solver: &Solver) -> Sweep {
    if let Some(end) = solver.pull_end() {
        return Sweep::Displacement { to: 0.995 * end };
    }
    match (solver.push_limit(), solver.force_limit()) {
        (Some(push), Some(pull)) => Sweep::Force {
            from: push.state.force,
            to: pull.state.force,
        },
        (Some(push), None) => Sweep::Displacement {
            to: 0.999 * push.state.displacement,
        },
        (None, Some(pull)) => Sweep::Displacement {
            to: pull.state.displacement,
        },
        (None, None) => Sweep::Displacement { to: 0.0 },
    }
}

/// Solves `points` states evenly spaced along the sweep, each warm-started
/// from the one before.
pub fn sweep(
    solver: &Solver,
    report: &StiffnessReport,
    sweep: Sweep,
    points: usize,
) -> Result<Vec<CurvePoint>, ModelError> {
    let n = points.max(2);
    let mut out: Vec<CurvePoint> = Vec::with_capacity(n);
    let mut previous: Option<State> = None;
    for i in 0..n {
        let u = i as f64 / (n - 1) as f64;
        let state = match sweep {
            Sweep::Force { from, to } => solver.solve_force(from + u * (to - from))?,
            Sweep::Displacement { to } => solver.solve_displacement(u * to, previous.as_ref())?,
        };
        let dd = state.deflection;
        out.push(CurvePoint {
            force_eq29: report.k_eq29 * dd,
            force_eq30: report.k_eq30 * dd,
            force_evans: report.k_evans * dd,
            state: state.clone(),
        });
        previous = Some(state);
    }
    Ok(out)
}
