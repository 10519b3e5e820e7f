//! The paper's membrane mechanics, pure math: no ROS, no I/O, no async.
//!
//! A pipette-aspirated fluid membrane bag ("cell") is pulled or pushed along
//! its axis. Its free part is a surface of constant mean curvature 1/R
//! (Eq. 13) whose meridian is found by shooting the arc-length ODE system of
//! the paper from the contact disk to the pipette mouth, adjusting the
//! curvature radius R, the contour length L and one contact parameter until
//! the meridian meets the pipette (rho(L) = Rp), the area condition holds and
//! the target (force, deflection or displacement) is met.
//!
//! Layout: [`geometry`] (reference state, Eqs. 1-2), [`tableau`] and
//! [`dopri5`] (the integrator), [`shape`] (the ODE system),
//! [`shooting`] (Newton on the boundary conditions), [`solver`] (a scene at
//! one pressure: f = 0 state, forward and inverse solves, limits),
//! [`stiffness`] (Eq. 29, Eq. 30, Evans et al.).

pub mod dopri5;
pub mod error;
pub mod geometry;
pub mod roulette;
pub mod shape;
pub mod shooting;
pub mod solver;
pub mod stiffness;
pub mod tableau;

pub use error::ModelError;
pub use geometry::Cell;
pub use solver::{
    Limit, LimitKind, LinearResponse, ModelScene, Perturbation, ShapeGuess, SolveOptions, Solver,
    State,
};
pub use stiffness::StiffnessReport;

use serde::Serialize;

/// How the cell meets the surface opposite the pipette.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Contact {
    /// Contact radius constant: a glued BFP bead, or a flat-tipped rod when f < 0.
    Fixed,
    /// Cell against an extended flat surface: psi_c = 0 (Young-Dupre angle
    /// with adhesion), contact radius from the boundary condition.
    Free,
}

impl Contact {
    pub fn as_str(self) -> &'static str {
        match self {
            Contact::Fixed => "fixed",
            Contact::Free => "free",
        }
    }
}
