//! The cell in its reference state: area and volume from Eqs. 1-2 with a
//! spherical free part.

use std::f64::consts::PI;

use serde::Serialize;

/// Geometry measured at f = 0 and the reference pressure (SI, m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// Rp, inner radius of the pipette.
    pub pipette_radius: f64,
    /// R0, radius of the free spherical part.
    pub cell_radius: f64,
    /// Rc, radius of the contact disk.
    pub contact_radius: f64,
    /// Lp0, projection length inside the pipette (cylinder Lp - Rp plus a
    /// hemispherical cap of radius Rp).
    pub projection_length: f64,
}

impl Cell {
    /// Half-heights of the spherical zone below and above its equator:
    /// sqrt(R0^2 - Rc^2) towards the contact, sqrt(R0^2 - Rp^2) towards the pipette.
    fn zone_heights(&self) -> (f64, f64) {
        let r0 = self.cell_radius;
        (
            (r0 * r0 - self.contact_radius.powi(2)).sqrt(),
            (r0 * r0 - self.pipette_radius.powi(2)).sqrt(),
        )
    }

    /// D of the spherical free part, Eq. 3 on a sphere: the zone's height.
    pub fn extension(&self) -> f64 {
        let (a, b) = self.zone_heights();
        a + b
    }

    /// A1: area of the free part (a spherical zone, 2 pi R0 h).
    pub fn free_area(&self) -> f64 {
        2.0 * PI * self.cell_radius * self.extension()
    }

    /// V1: volume of the free part (the sphere sliced at the contact and the pipette).
    pub fn free_volume(&self) -> f64 {
        let (a, b) = self.zone_heights();
        let r0 = self.cell_radius;
        PI * (r0 * r0 * (a + b) - (a.powi(3) + b.powi(3)) / 3.0)
    }

    /// A0, Eq. 1: contact disk + free part + projection (2 pi Rp Lp).
    pub fn area(&self) -> f64 {
        PI * self.contact_radius.powi(2)
            + self.free_area()
            + 2.0 * PI * self.pipette_radius * self.projection_length
    }

    /// V0, Eq. 2: free part + projection (pi Rp^2 Lp - pi Rp^3 / 3).
    pub fn volume(&self) -> f64 {
        let rp = self.pipette_radius;
        self.free_volume() + PI * rp * rp * self.projection_length - PI * rp.powi(3) / 3.0
    }
}
