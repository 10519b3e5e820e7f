//! The paper's Fig. 4B redrawn from a fit: every curve's force k delta
//! against the cell's compression u - delta, the model's curve at each
//! suction over them, and the deflection residuals beneath.

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use super::{draw as draw_panels, Panel, Series};
use crate::fit::{CellCurve, Curve, Fit};

const COLORS: [RGBColor; 6] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 90, 200),
    RGBColor(0, 130, 60),
    RGBColor(150, 60, 160),
    RGBColor(220, 130, 0),
    RGBColor(0, 150, 160),
];

/// Draws the figure of `fit` over `curves` (`cells[i]` the cell's curve of
/// `curves[i]`) into `path` (.svg or .png).
pub fn draw(path: &Path, fit: &Fit, curves: &[Curve], cells: &[&CellCurve]) -> Result<()> {
    let k = fit.series_stiffness;
    // One colour per suction, in order of appearance.
    let mut pressures: Vec<f64> = Vec::new();
    for c in curves {
        if !pressures.contains(&c.pressure) {
            pressures.push(c.pressure);
        }
    }
    let color_of =
        |p: f64| COLORS[pressures.iter().position(|&q| q == p).unwrap_or(0) % COLORS.len()];
    let mut data = Vec::new();
    let mut residuals = Vec::new();
    let mut reach = vec![0.0f64; pressures.len()];
    for ((curve, cell), cf) in curves.iter().zip(cells).zip(&fit.curves) {
        let mut order: Vec<usize> = (0..curve.piezo.len()).collect();
        order.sort_by(|&a, &b| curve.piezo[a].total_cmp(&curve.piezo[b]));
        let mut pts = Vec::new();
        let mut res = Vec::new();
        for i in order {
            let u = curve.piezo[i] - cf.piezo_contact;
            if u <= 0.0 {
                continue;
            }
            let d = curve.deflection[i];
            let compression = u - d;
            pts.push((compression * 1e9, k * d * 1e12));
            if let Ok(model) = cell.series(u, k) {
                res.push((compression * 1e9, (d - model.deflection) * 1e9));
            }
        }
        let slot = pressures
            .iter()
            .position(|&q| q == curve.pressure)
            .unwrap_or(0);
        reach[slot] = pts.iter().map(|p| p.0).fold(reach[slot], f64::max);
        // One legend entry per suction: its first curve's.
        let first = curves
            .iter()
            .position(|c| c.pressure == curve.pressure)
            .is_some_and(|j| std::ptr::eq(&curves[j], curve));
        let label = if first {
            let n = curves
                .iter()
                .filter(|c| c.pressure == curve.pressure)
                .count();
            format!("{:.1} Pa, {n} curve(s)", curve.pressure)
        } else {
            String::new()
        };
        data.push(Series {
            label,
            color: color_of(curve.pressure),
            dashed: false,
            points: pts,
        });
        residuals.push(Series {
            label: String::new(),
            color: color_of(curve.pressure),
            dashed: false,
            points: res,
        });
    }
    for (slot, &p) in pressures.iter().enumerate() {
        let cell = curves
            .iter()
            .zip(cells)
            .find(|(c, _)| c.pressure == p)
            .map(|(_, m)| *m)
            .expect("every suction has a curve");
        let lo = cell.range().0;
        let to = (reach[slot] * 1e-9).min(-lo);
        let points = (0..=200)
            .filter_map(|i| {
                let c = to * f64::from(i) / 200.0;
                cell.force(-c).map(|(f, _)| (c * 1e9, -f * 1e12))
            })
            .collect();
        data.push(Series {
            label: format!("model at {p:.1} Pa"),
            color: RGBColor(0, 0, 0),
            dashed: true,
            points,
        });
    }
    let title = format!(
        "Fig. 4B as a fit: k = {:.3} pN/nm, 95 % [{:.3}, {:.3}]",
        k * 1e3,
        fit.series_stiffness_ci95[0] * 1e3,
        fit.series_stiffness_ci95[1] * 1e3
    );
    draw_panels(
        path,
        &title,
        &[
            Panel {
                x_label: "cell compression u - delta [nm]".into(),
                y_label: "force k delta [pN]".into(),
                series: data,
            },
            Panel {
                x_label: "cell compression u - delta [nm]".into(),
                y_label: "deflection residual [nm]".into(),
                series: residuals,
            },
        ],
    )
}
