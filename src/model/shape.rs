//! The meridian of the free membrane: the paper's ODE system in arc length.
//!
//! Units: lengths in the cell radius R0 of the reference state, pressures in
//! the current suction dp, so tension is sigma / (dp R0) and force
//! f / (dp R0^2). In these units a constant-area scene has no parameter left
//! but its geometry: the shape depends on f / dp only.

use std::f64::consts::PI;

use nalgebra::SVector;

/// State along the meridian: [rho, cos psi, sin psi, A1, V1, z, psi]: the
/// paper's ODE table with psi carried as its unit tangent, which spares a
/// sine and a cosine per evaluation, and psi itself, unwrapped, so that a
/// meridian that turns past the pipette face (psi_p > 180 deg) or loops
/// (psi_p past 360 deg, where sin psi_p looks harmless again) is seen.
pub type Meridian = SVector<f64, 7>;

/// The state at the contact edge.
pub fn start(contact_radius: f64, contact_angle: f64) -> Meridian {
    let (s, c) = contact_angle.sin_cos();
    Meridian::from([contact_radius, c, s, 0.0, 0.0, 0.0, contact_angle])
}

/// sigma from Eq. 12: sigma = (dp / 2) R Rp / (R - Rp), in units of dp R0.
pub fn tension(curvature_radius: f64, pipette_radius: f64) -> f64 {
    0.5 * curvature_radius * pipette_radius / (curvature_radius - pipette_radius)
}

/// d(sigma)/dR of Eq. 12: -(dp / 2) Rp^2 / (R - Rp)^2.
pub fn tension_slope(curvature_radius: f64, pipette_radius: f64) -> f64 {
    let gap = curvature_radius - pipette_radius;
    -0.5 * pipette_radius * pipette_radius / (gap * gap)
}

/// The right-hand side of the ODE table for one (R, c).
///
/// psi' is Eq. 13 with sin(psi)/rho replaced by its first integral Eq. 11,
/// sin(psi)/rho = 1/R + c/rho^2, where c = f / (2 pi sigma): psi' = 1/R - c/rho^2.
/// Both forms are exact on solutions; this one has no 0/0 where a free
/// contact shrinks to a point (rho = 0 with c = 0) and stays bounded near a
/// small contact disk (c / rho^2 >= -1/R there).
#[derive(Clone, Copy, Debug)]
pub struct ShapeEquation {
    pub inv_curvature_radius: f64,
    pub c: f64,
}

impl ShapeEquation {
    #[inline]
    pub fn rhs(&self, y: &Meridian) -> Option<Meridian> {
        let rho = y[0];
        let (cos_psi, sin_psi) = (y[1], y[2]);
        let bend = if self.c == 0.0 {
            0.0
        } else if rho > 0.0 {
            self.c / (rho * rho)
        } else {
            // A neck pinched to the axis: the meridian does not exist here.
            return None;
        };
        let dpsi = self.inv_curvature_radius - bend;
        Some(Meridian::from([
            cos_psi,
            -sin_psi * dpsi,
            cos_psi * dpsi,
            2.0 * PI * rho,
            PI * rho * rho * sin_psi,
            -sin_psi,
            dpsi,
        ]))
    }
}
