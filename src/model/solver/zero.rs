//! The f = 0 state: the sphere that starts its shooting solve, and its
//! geometry in SI.

use std::f64::consts::PI;

use super::ModelScene;
use crate::model::shape::tension;
use crate::model::shooting::{AreaLaw, ContactLaw, ShapeProblem, Solution};
use crate::model::stiffness::ZeroForceGeometry;
use crate::model::Contact;

/// The f = 0 state in closed form: with c = 0 the free part is a sphere
/// (Eqs. 11 and 13), cut by the contact plane and the pipette mouth, whose
/// radius R closes the area law once the volume fixes Lp: a 1-D root,
/// bracketed and bisected. Exact up to round-off, it starts the shooting
/// solve of the f = 0 state on the right branch for any geometry.
pub(super) fn sphere_guess(problem: &ShapeProblem) -> Option<[f64; 3]> {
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

/// The f = 0 geometry of
/// [`Solver::zero_force_geometry`](super::Solver::zero_force_geometry) for
/// `scene`, its f = 0 state `zero` (in units of its R0) and `pressure`.
pub(super) fn zero_geometry(
    scene: &ModelScene,
    zero: &Solution,
    pressure: f64,
) -> ZeroForceGeometry {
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
