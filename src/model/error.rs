//! What the model says when a question has no answer.

/// Every case without a solution, naming the quantity, its value and the
/// limit it broke (SI units).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("{quantity} = {value:e}: {limit}")]
    InvalidInput {
        quantity: &'static str,
        value: f64,
        limit: String,
    },
    #[error("force {force:e} N is beyond the force maximum f_max = {force_maximum:e} N of this scene (psi_c passes 90 deg near there); larger deflections continue past the fold")]
    BeyondForceMaximum { force: f64, force_maximum: f64 },
    #[error("force {force:e} N is beyond the unbinding bound f* = {unbinding_force:e} N (Eq. 20): the contact cannot hold it")]
    BeyondUnbinding { force: f64, unbinding_force: f64 },
    #[error("{quantity} {value:e} is past the push limit where the contact radius reaches the pipette radius Rp = {pipette_radius:e} m (limit {limit:e})")]
    PushLimit {
        quantity: &'static str,
        value: f64,
        limit: f64,
        pipette_radius: f64,
    },
    #[error("{quantity} {value:e} is past the indentation limit of a flat-tipped rod ({limit:e}): there the membrane leaves the rod edge along the rod's side (psi_c = -90 deg) and deeper it would wrap onto the rod")]
    IndentationLimit {
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("a free contact without adhesion cannot pull: {quantity} = {value:e} must be <= 0")]
    FreeContactCannotPull { quantity: &'static str, value: f64 },
    #[error("{quantity} {value:e} m is beyond the largest one with a solution ({limit:e} m)")]
    BeyondDomain {
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("the shape solve did not converge ({what}) after {iterations} iterations, residual {residual:e}")]
    NoConvergence {
        what: String,
        iterations: usize,
        residual: f64,
    },
}
