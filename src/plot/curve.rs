//! The curve figure (`bfp curve --plot`): force against deflection with the
//! linear springs overlaid (the paper's Fig. 3C and Fig. 6), and beneath it
//! the contact radius (or, for a glued contact, the contact angle).

use std::path::Path;

use anyhow::Result;

use super::{Panel, Series};
use crate::curve::CurvePoint;
use crate::model::Solver;
use crate::scene::{Params, CMH2O};

/// The curve `rows` of the scene `params` solved by `solver`.
pub fn draw(path: &Path, params: &Params, solver: &Solver, rows: &[CurvePoint]) -> Result<()> {
    let dd: Vec<f64> = rows.iter().map(|r| r.state.deflection * 1e9).collect();
    let line = |label: &str, color, dashed, ys: Vec<f64>| Series {
        label: label.to_string(),
        color,
        dashed,
        points: dd.iter().copied().zip(ys).collect(),
    };
    let force = Panel {
        x_label: "deflection dD [nm]".into(),
        y_label: "force f [pN]".into(),
        series: vec![
            line(
                "exact (shooting solve)",
                plotters::style::RGBColor(0, 0, 0),
                false,
                rows.iter().map(|r| r.state.force * 1e12).collect(),
            ),
            line(
                "linear, Eq. 29",
                plotters::style::RGBColor(200, 30, 30),
                true,
                rows.iter().map(|r| r.force_eq29 * 1e12).collect(),
            ),
            line(
                "linear, Eq. 30",
                plotters::style::RGBColor(230, 140, 0),
                true,
                rows.iter().map(|r| r.force_eq30 * 1e12).collect(),
            ),
            line(
                "linear, Evans et al. 1995",
                plotters::style::RGBColor(30, 90, 200),
                true,
                rows.iter().map(|r| r.force_evans * 1e12).collect(),
            ),
        ],
    };
    // A glued contact keeps its radius: show how its angle turns instead.
    let contact = if params.contact == crate::model::Contact::Fixed {
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "contact angle psi_c [deg]".into(),
            series: vec![line(
                "contact angle (f_max near 90 deg)",
                plotters::style::RGBColor(0, 120, 60),
                false,
                rows.iter()
                    .map(|r| r.state.contact_angle.to_degrees())
                    .collect(),
            )],
        }
    } else {
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "contact radius Rc [um]".into(),
            series: vec![line(
                "contact radius",
                plotters::style::RGBColor(0, 120, 60),
                false,
                rows.iter().map(|r| r.state.contact_radius * 1e6).collect(),
            )],
        }
    };
    let title = format!(
        "{} contact, R0 {} um, Rp {} um, Rc {} um, dp {:.3} cmH2O",
        params.contact.as_str(),
        params.cell_radius * 1e6,
        params.pipette_radius * 1e6,
        params.contact_radius * 1e6,
        solver.pressure() / CMH2O
    );
    super::draw(path, &title, &[force, contact])
}
