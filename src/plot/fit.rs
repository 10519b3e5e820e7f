//! The paper's Fig. 4B redrawn from a fit (`bfp fit-stiffness --plot`): the
//! curves' force k delta against the cell's compression u - delta as points,
//! one colour per suction (curves whose suctions agree within 1 % are one
//! suction), the exact model at each suction as a line over them, and
//! beneath, the deflection residuals as points with the zero line and the
//! band of +-1 residual standard deviation. Points are thinned for drawing
//! (at most 700 per suction and panel); the fit used them all.

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use super::{thin, Axis, Figure, Layer, Mark, Panel, GREY, PALETTE};
use crate::fit::{CellCurve, Curve, Fit};

const DRAWN_PER_SUCTION: usize = 700;

/// The suctions of `curves`: groups of curve indices whose pressures agree
/// within 1 %, in order of pressure.
fn suctions(curves: &[Curve]) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..curves.len()).collect();
    order.sort_by(|&a, &b| curves[a].pressure.total_cmp(&curves[b].pressure));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in order {
        match groups.last_mut() {
            Some(g) if curves[i].pressure <= curves[g[0]].pressure * 1.01 => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    groups
}

/// Draws the figure of `fit` over `curves` (`cells[i]` the cell's curve of
/// `curves[i]`) into `path` (.svg or .png).
pub fn draw(path: &Path, fit: &Fit, curves: &[Curve], cells: &[&CellCurve]) -> Result<()> {
    let k = fit.series_stiffness;
    let sigma = fit.residual_variance.sqrt() * 1e9;
    let mut data = Vec::new();
    let mut models = Vec::new();
    let mut residuals = Vec::new();
    let (mut c_lo, mut c_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (g, members) in suctions(curves).iter().enumerate() {
        let color = PALETTE[g % PALETTE.len()];
        let mean = members.iter().map(|&i| curves[i].pressure).sum::<f64>() / members.len() as f64;
        let label = format!(
            "{mean:.1} Pa ({} curve{})",
            members.len(),
            if members.len() == 1 { "" } else { "s" }
        );
        let (mut pts, mut res) = (Vec::new(), Vec::new());
        let mut reach = 0.0f64;
        for &i in members {
            let (curve, cell, cf) = (&curves[i], cells[i], &fit.curves[i]);
            for (&x, &d) in curve.piezo.iter().zip(&curve.deflection) {
                let u = x - cf.piezo_contact;
                if u <= 0.0 {
                    continue;
                }
                let compression = u - d;
                pts.push((compression * 1e9, k * d * 1e12));
                reach = reach.max(compression);
                if let Ok(model) = cell.series(u, k) {
                    res.push((compression * 1e9, (d - model.deflection) * 1e9));
                }
            }
        }
        for p in &res {
            c_lo = c_lo.min(p.0);
            c_hi = c_hi.max(p.0);
        }
        data.push(Layer::new(
            label.clone(),
            color,
            Mark::Points {
                points: thin(&pts, DRAWN_PER_SUCTION),
                radius: 2,
                opacity: 0.55,
            },
        ));
        residuals.push(Layer::new(
            label,
            color,
            Mark::Points {
                points: thin(&res, DRAWN_PER_SUCTION),
                radius: 2,
                opacity: 0.55,
            },
        ));
        // The model at this suction (its first curve's cell).
        let cell = cells[members[0]];
        let to = reach.min(-cell.range().0);
        let line: Vec<(f64, f64)> = (0..=200)
            .filter_map(|i| {
                let c = to * f64::from(i) / 200.0;
                cell.force(-c).map(|(f, _)| (c * 1e9, -f * 1e12))
            })
            .collect();
        models.push(Layer::line(
            if g == 0 { "exact model, fitted k" } else { "" },
            RGBColor(0, 0, 0),
            line,
        ));
    }
    let mut residual_layers = Vec::new();
    if c_lo < c_hi && sigma.is_finite() {
        residual_layers.push(Layer::new(
            format!("+-1 sigma ({sigma:.2} nm)"),
            GREY,
            Mark::Band(vec![[c_lo, -sigma, sigma], [c_hi, -sigma, sigma]]),
        ));
        residual_layers.push(Layer::line(
            "zero",
            RGBColor(0, 0, 0),
            vec![(c_lo, 0.0), (c_hi, 0.0)],
        ));
    }
    residual_layers.extend(residuals);
    data.extend(models);
    let title = format!(
        "Fig. 4B as a fit: k = {:.3} pN/nm, 95 % [{:.3}, {:.3}], {} curves, {} points",
        k * 1e3,
        fit.series_stiffness_ci95[0] * 1e3,
        fit.series_stiffness_ci95[1] * 1e3,
        curves.len(),
        fit.points
    );
    super::draw(
        path,
        &Figure {
            title,
            columns: 1,
            panels: vec![
                Panel {
                    title: String::new(),
                    x: Axis::linear("cell compression u - delta [nm]"),
                    y: Axis::linear("force k delta [pN]"),
                    layers: data,
                },
                Panel {
                    title: String::new(),
                    x: Axis::linear("cell compression u - delta [nm]"),
                    y: Axis::linear("deflection residual [nm]"),
                    layers: residual_layers,
                },
            ],
        },
    )
}
