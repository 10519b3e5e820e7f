//! What the model says when a question has no answer.

/// Every case without a solution, naming the quantity, its value and the
/// limit it broke (SI units).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("{quantity} = {value:e} {u}: {limit}", u = unit(quantity))]
    InvalidInput {
        quantity: &'static str,
        value: f64,
        limit: String,
    },
    #[error("force {force:e} N is beyond the force maximum f_max = {force_maximum:e} N of this scene (psi_c passes 90 deg near there); larger deflections continue past the fold")]
    BeyondForceMaximum { force: f64, force_maximum: f64 },
    #[error("{} is beyond the unbinding bound f* = {unbinding_force:e} N (Eq. 20): the contact cannot hold it", if force.is_nan() { "the deflection".to_string() } else { format!("force {force:e} N") })]
    BeyondUnbinding { force: f64, unbinding_force: f64 },
    #[error("{quantity} {value:e} {u} is past the push limit {limit:e} {u}, where the membrane meets the pipette's front face (psi_p = 180 deg; for a free contact, where the contact radius reaches the pipette radius Rp = {pipette_radius:e} m)", u = unit(quantity))]
    PushLimit {
        quantity: &'static str,
        value: f64,
        limit: f64,
        pipette_radius: f64,
    },
    #[error("{quantity} {value:e} {u} is past the indentation limit {limit:e} {u} of a flat-tipped rod: there the membrane leaves the rod edge along the rod's side (psi_c = -90 deg); deeper it would wrap onto the rod", u = unit(quantity))]
    IndentationLimit {
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("{quantity} {value:e} {u} is past {limit:e} {u}, where the cell's equator reaches the pipette mouth (psi_p = 90 deg): pulled further, the membrane would peel off the pipette wall, which the model (a projection held by the wall) does not describe", u = unit(quantity))]
    EquatorAtMouth {
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("{quantity} {value:e} {u}: the projection length Lp = {projection_length:e} m falls below the pipette radius Rp = {pipette_radius:e} m, the cell leaves the pipette (the model's projection is a cylinder plus a hemispherical cap)", u = unit(quantity))]
    ProjectionExhausted {
        quantity: &'static str,
        value: f64,
        projection_length: f64,
        pipette_radius: f64,
    },
    #[error("a free contact without adhesion cannot pull: {quantity} = {value:e} {u} must be <= 0", u = unit(quantity))]
    FreeContactCannotPull { quantity: &'static str, value: f64 },
    #[error("{quantity} {value:e} {u} is beyond the largest one with a solution ({limit:e} {u}): the branch ends there", u = unit(quantity))]
    BeyondDomain {
        quantity: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("displacement {displacement:e} m is past {limit:e} m, where the cell and the transducer in series (k = {series_stiffness:e} N/m) snap through: past the force maximum 1 + (df/dD)/k reaches 0 and X = dD + f/k turns, so no state nearby holds a larger X")]
    SnapThrough {
        displacement: f64,
        limit: f64,
        series_stiffness: f64,
    },
    #[error("the table's cross-check failed at dD = {deflection:e} m: the two exact methods (the quadrature that built it, the shooting that checks it) disagree by {disagreement:e} of the force, more than the table's target {target:e} and their own error bounds allow; the table is not served")]
    CrossCheck {
        deflection: f64,
        disagreement: f64,
        target: f64,
    },
    #[error("the shape solve did not converge ({what}) after {iterations} iterations, residual {residual:e}")]
    NoConvergence {
        what: String,
        iterations: usize,
        residual: f64,
    },
}

/// The SI unit of a quantity named in an error.
fn unit(quantity: &str) -> &'static str {
    match quantity {
        "force" => "N",
        "pressure" | "reference_pressure" => "Pa",
        "area_modulus" | "series_stiffness" => "N/m",
        "adhesion_energy" => "J/m^2",
        "tolerance" | "table range" => "",
        _ => "m",
    }
}
