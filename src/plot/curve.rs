//! The curve figure (`bfp curve --plot`): force against deflection with the
//! linear springs overlaid (the paper's Fig. 3C and Fig. 6), and beneath it
//! the contact radius (or, for a glued contact, the contact angle). Every
//! line is a model: the exact one solid, the linear springs dashed.

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use super::{Axis, Figure, Layer, Panel};
use crate::curve::CurvePoint;
use crate::model::Solver;
use crate::scene::{Params, CMH2O};

/// The curve `rows` of the scene `params` solved by `solver`.
pub fn draw(path: &Path, params: &Params, solver: &Solver, rows: &[CurvePoint]) -> Result<()> {
    let dd: Vec<f64> = rows.iter().map(|r| r.state.deflection * 1e9).collect();
    let xy = |ys: Vec<f64>| dd.iter().copied().zip(ys).collect::<Vec<_>>();
    let force = Panel {
        title: String::new(),
        x: Axis::linear("deflection dD [nm]"),
        y: Axis::linear("force f [pN]"),
        layers: vec![
            Layer::line(
                "exact model",
                RGBColor(0, 0, 0),
                xy(rows.iter().map(|r| r.state.force * 1e12).collect()),
            ),
            Layer::dashed(
                "linear, Eq. 29",
                RGBColor(200, 30, 30),
                xy(rows.iter().map(|r| r.force_eq29 * 1e12).collect()),
            ),
            Layer::dashed(
                "linear, Eq. 30",
                RGBColor(230, 140, 0),
                xy(rows.iter().map(|r| r.force_eq30 * 1e12).collect()),
            ),
            Layer::dashed(
                "linear, Evans 1995",
                RGBColor(30, 90, 200),
                xy(rows.iter().map(|r| r.force_evans * 1e12).collect()),
            ),
        ],
    };
    // A glued contact keeps its radius: show how its angle turns instead.
    let contact = if params.contact == crate::model::Contact::Fixed {
        Panel {
            title: String::new(),
            x: Axis::linear("deflection dD [nm]"),
            y: Axis::linear("contact angle psi_c [deg]"),
            layers: vec![Layer::line(
                "contact angle (90 deg at f_max)",
                RGBColor(0, 120, 60),
                xy(rows
                    .iter()
                    .map(|r| r.state.contact_angle.to_degrees())
                    .collect()),
            )],
        }
    } else {
        Panel {
            title: String::new(),
            x: Axis::linear("deflection dD [nm]"),
            y: Axis::linear("contact radius Rc [um]"),
            layers: vec![Layer::line(
                "contact radius",
                RGBColor(0, 120, 60),
                xy(rows.iter().map(|r| r.state.contact_radius * 1e6).collect()),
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
    super::draw(
        path,
        &Figure {
            title,
            columns: 1,
            panels: vec![force, contact],
        },
    )
}
