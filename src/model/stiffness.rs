//! Linear spring constants of the pipette-aspirated cell at f = 0.

use std::f64::consts::PI;

use serde::Serialize;

/// The f = 0 geometry the linear formulas need (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZeroForceGeometry {
    /// R0 of the f = 0 sphere (the curvature radius there).
    pub cell_radius: f64,
    pub pipette_radius: f64,
    pub contact_radius: f64,
    /// Suction pressure dp (Pa).
    pub pressure: f64,
}

impl ZeroForceGeometry {
    /// sigma0 from Eq. 12 at f = 0: (dp / 2) (1/Rp - 1/R0)^-1.
    pub fn tension(&self) -> f64 {
        0.5 * self.pressure / (1.0 / self.pipette_radius - 1.0 / self.cell_radius)
    }

    /// Eq. 29, the exact slope df/dD at f = 0, with
    /// theta_c0 = arcsin(Rc/R0) and theta_p0 = pi - arcsin(Rp/R0).
    pub fn k_eq29(&self) -> f64 {
        let r0 = self.cell_radius;
        let theta_c = (self.contact_radius / r0).asin();
        let theta_p = PI - (self.pipette_radius / r0).asin();
        let (cc, cp) = (theta_c.cos(), theta_p.cos());
        let bracket =
            (cp - cc) / (1.0 - cc * cp) + ((theta_p / 2.0).tan() / (theta_c / 2.0).tan()).ln();
        2.0 * PI * self.tension() / bracket
    }

    /// Eq. 30, the second-order expansion of Eq. 29 in Rp/R0 and Rc/R0.
    pub fn k_eq30(&self) -> f64 {
        let (r0, rp, rc) = (self.cell_radius, self.pipette_radius, self.contact_radius);
        2.0 * PI * self.tension()
            / ((4.0 * r0 * r0 / (rp * rc)).ln() - 1.0 - (rp * rp + rc * rc) / (4.0 * r0 * r0))
    }

    /// Evans et al. 1995: pi Rp dp / ((1 - Rp/R0) ln(4 R0^2 / (Rp Rc))).
    pub fn k_evans(&self) -> f64 {
        let (r0, rp, rc) = (self.cell_radius, self.pipette_radius, self.contact_radius);
        PI * rp * self.pressure / ((1.0 - rp / r0) * (4.0 * r0 * r0 / (rp * rc)).ln())
    }
}

/// Everything `bfp stiffness` reports (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StiffnessReport {
    pub pressure: f64,
    pub k_eq29: f64,
    pub k_eq30: f64,
    pub k_evans: f64,
    pub tension: f64,
    pub cell_radius: f64,
    pub projection_length: f64,
    pub extension: f64,
    pub area: f64,
    pub volume: f64,
    /// Largest |deflection| within which k_eq29 * dD stays within 1 % of the
    /// exact force (on every side the scene allows).
    pub linear_range: f64,
    /// f_max (fixed contact) or f* (adhesion); absent for a free contact
    /// without adhesion.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_maximum: Option<f64>,
    /// The most negative force with a solution: the push limit (the pipette
    /// face, the rod wrap or the projection's end, whichever comes first).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_minimum: Option<f64>,
    /// Calibration uncertainty of k_eq29 (N/m, 1 sigma) from the scene's
    /// `*_sigma` (src/uncertainty.rs); None (null) without sigmas.
    pub k_eq29_uncertainty: Option<f64>,
    /// Its budget: input name -> signed contribution dk/dtheta sigma_theta
    /// (N/m), one entry per input with a sigma; empty without sigmas.
    pub k_eq29_uncertainty_budget: std::collections::BTreeMap<String, f64>,
}
