//! Calibration uncertainty: how far the exact model's force moves within the
//! errors of the measured inputs (the `*_sigma` scene keys), by linear
//! propagation at the measured displacement,
//!
//!   sigma_f^2 = sum_theta (df/dtheta sigma_theta)^2,
//!
//! with df/dtheta at fixed measured X (with a series transducer, at fixed
//! X = dD + f/k). This is not the tier's numerical bound (`error_bound`): that
//! says how far an answer may be from the exact model, this how far the exact
//! model moves when the geometry was measured a pixel off. It is systematic:
//! the same error of Rp moves every sample of a session the same way, so it
//! does not average away over events.
//!
//! Derivatives (all at fixed cell deflection dD first, then composed with the
//! series spring and the piezo zero by the chain rule, [`Propagation::compose`]):
//! - pipette, cell and contact radius, projection length, K_A, gamma (and the
//!   pressure offset and the length scale where the shape does not scale):
//!   the implicit function theorem on the shooting's closure at the solved
//!   state ([`Solver::linear_response`]): df/dtheta = df/dtheta|_x - grad_x f
//!   J^-1 dR/dtheta|_x, J the converged Jacobian, dR/dtheta|_x the change of
//!   the residuals at the solved unknowns x = (R, l, p) (a central difference
//!   of closed forms and, where the contact edge moves, of the meridian's
//!   variational columns: no extra solve);
//! - pressure offset (fixed area, no adhesion: the shape depends on f/dp
//!   only, f = dp R0^2 phi(dD/R0), so df/d(dp) = f/dp at fixed dD, whatever
//!   the reference pressure) and length scale (same scenes: d f/d ln(lambda)
//!   = 2 f - dD df/dD, lambda moving Rp, R0, Rc, Lp0 together, the measured
//!   dD not);
//! - series stiffness: X = dD + f/k fixed gives df/dk = (f k_c/k^2) / (1 +
//!   k_c/k), k_c = df/dD of the cell;
//! - piezo zero: X = s (z - z0) gives df/dz0 = -s df/dX = -s k_c / (1 + k_c/k).

use serde::Serialize;




/// One measured input with an uncertainty: its scene key is `<name>_sigma`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    PipetteRadius,
    CellRadius,
    ContactRadius,
    ProjectionLength,
    Pressure,
    AreaModulus,
    AdhesionEnergy,
    SeriesStiffness,
    PiezoZero,
    LengthScale,
}

impl Input {
    pub const ALL: [Input; 10] = [
        Input::PipetteRadius,
        Input::CellRadius,
        Input::ContactRadius,
        Input::ProjectionLength,
        Input::Pressure,
        Input::AreaModulus,
        Input::AdhesionEnergy,
        Input::SeriesStiffness,
        Input::PiezoZero,
        Input::LengthScale,
    ];

    /// The input's name (its scene key without `_sigma`, the key of the
    /// budget in `bfp solve --json`).
    pub fn name(self) -> &'static str {
        match self {
            Input::PipetteRadius => "pipette_radius",
            Input::CellRadius => "cell_radius",
            Input::ContactRadius => "contact_radius",
            Input::ProjectionLength => "projection_length",
            Input::Pressure => "pressure",
            Input::AreaModulus => "area_modulus",
            Input::AdhesionEnergy => "adhesion_energy",
            Input::SeriesStiffness => "series_stiffness",
            Input::PiezoZero => "piezo_zero",
            Input::LengthScale => "length_scale",
        }
    }

    /// The input of scene key `<name>_sigma`.
    pub fn from_key(key: &str) -> Option<Input> {
        let name = key.strip_suffix("_sigma")?;
        Input::ALL.into_iter().find(|i| i.name() == name)
    }
}

/// The 1-sigma uncertainties of the measured inputs (scene keys `*_sigma`),
/// SI; 0 = not given. `pressure` is an offset common to every reading (it
/// moves `reference_pressure` and the measured suction together);
/// `length_scale` is relative (the video's micrometres per pixel: one error
/// moving Rp, R0, Rc and Lp0 together, the one correlated input).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sigmas {
    pub pipette_radius: f64,
    pub cell_radius: f64,
    pub contact_radius: f64,
    pub projection_length: f64,
    pub pressure: f64,
    pub area_modulus: f64,
    pub adhesion_energy: f64,
    pub series_stiffness: f64,
    pub piezo_zero: f64,
    pub length_scale: f64,
}

impl Sigmas {
    pub fn get(&self, input: Input) -> f64 {
        *self.slot(input)
    }

    fn slot(&self, input: Input) -> &f64 {
        match input {
            Input::PipetteRadius => &self.pipette_radius,
            Input::CellRadius => &self.cell_radius,
            Input::ContactRadius => &self.contact_radius,
            Input::ProjectionLength => &self.projection_length,
            Input::Pressure => &self.pressure,
            Input::AreaModulus => &self.area_modulus,
            Input::AdhesionEnergy => &self.adhesion_energy,
            Input::SeriesStiffness => &self.series_stiffness,
            Input::PiezoZero => &self.piezo_zero,
            Input::LengthScale => &self.length_scale,
        }
    }

    pub fn slot_mut(&mut self, input: Input) -> &mut f64 {
        match input {
            Input::PipetteRadius => &mut self.pipette_radius,
            Input::CellRadius => &mut self.cell_radius,
            Input::ContactRadius => &mut self.contact_radius,
            Input::ProjectionLength => &mut self.projection_length,
            Input::Pressure => &mut self.pressure,
            Input::AreaModulus => &mut self.area_modulus,
            Input::AdhesionEnergy => &mut self.adhesion_energy,
            Input::SeriesStiffness => &mut self.series_stiffness,
            Input::PiezoZero => &mut self.piezo_zero,
            Input::LengthScale => &mut self.length_scale,
        }
    }

    /// The inputs with a sigma, in [`Input::ALL`] order.
    pub fn given(&self) -> impl Iterator<Item = (Input, f64)> + '_ {
        Input::ALL
            .into_iter()
            .map(|i| (i, self.get(i)))
            .filter(|&(_, s)| s > 0.0)
    }

    /// Whether any sigma is set.
    pub fn any(&self) -> bool {
        self.given().next().is_some()
    }
}
