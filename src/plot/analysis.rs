//! The re-analysis figure (`bfp analyze --plot`): a recording's re-computed
//! force against time (with the live force, if recorded) and against
//! deflection (feature `ros`).

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use super::{envelope, thin, Axis, Figure, Layer, Mark, Panel};

/// The valid samples of a re-analysis, against time and deflection.
pub fn draw(path: &Path, samples: &[crate::tools::analyze::Sample]) -> Result<()> {
    let valid: Vec<_> = samples.iter().filter(|s| s.estimate.valid).collect();
    let t0 = valid.first().map(|s| s.stamp).unwrap_or(0.0);
    let black = RGBColor(0, 0, 0);
    let red = RGBColor(200, 30, 30);
    let trace: Vec<(f64, f64)> = valid
        .iter()
        .map(|s| (s.stamp - t0, s.estimate.force * 1e12))
        .collect();
    let mut time_layers = vec![Layer::new(
        "re-analysed",
        black,
        Mark::Line {
            points: envelope(&trace, 3000),
            dashed: false,
            width: 1,
        },
    )];
    let live: Vec<(f64, f64)> = valid
        .iter()
        .filter_map(|s| s.live_force.map(|f| (s.stamp - t0, f * 1e12)))
        .collect();
    if !live.is_empty() {
        time_layers.push(Layer::new(
            "live (recorded)",
            red,
            Mark::Line {
                points: envelope(&live, 3000),
                dashed: true,
                width: 1,
            },
        ));
    }
    let by_deflection: Vec<(f64, f64)> = valid
        .iter()
        .map(|s| (s.estimate.deflection * 1e9, s.estimate.force * 1e12))
        .collect();
    let panels = vec![
        Panel {
            title: String::new(),
            x: Axis::linear("time [s]"),
            y: Axis::linear("force [pN]"),
            layers: time_layers,
        },
        Panel {
            title: String::new(),
            x: Axis::linear("deflection dD [nm]"),
            y: Axis::linear("force [pN]"),
            layers: vec![Layer::new(
                "re-analysed samples",
                black,
                Mark::Points {
                    points: thin(&by_deflection, 4000),
                    radius: 2,
                    opacity: 0.5,
                },
            )],
        },
    ];
    super::draw(
        path,
        &Figure {
            title: format!(
                "bfp analyze: force of the recording ({} valid samples)",
                valid.len()
            ),
            columns: 1,
            panels,
        },
    )
}
