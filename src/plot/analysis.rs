//! The re-analysis figure (`bfp analyze --plot`): a recording's re-computed
//! force against time (with the live force, if recorded) and against
//! deflection (feature `ros`).

use std::path::Path;

use anyhow::Result;

use super::{Panel, Series};

/// The valid samples of a re-analysis, against time and deflection.
pub fn draw(path: &Path, samples: &[crate::tools::analyze::Sample]) -> Result<()> {
    let valid: Vec<_> = samples.iter().filter(|s| s.estimate.valid).collect();
    let t0 = valid.first().map(|s| s.stamp).unwrap_or(0.0);
    let black = plotters::style::RGBColor(0, 0, 0);
    let red = plotters::style::RGBColor(200, 30, 30);
    let mut time_series = vec![Series {
        label: "re-analysed".into(),
        color: black,
        dashed: false,
        points: valid
            .iter()
            .map(|s| (s.stamp - t0, s.estimate.force * 1e12))
            .collect(),
    }];
    let live: Vec<(f64, f64)> = valid
        .iter()
        .filter_map(|s| s.live_force.map(|f| (s.stamp - t0, f * 1e12)))
        .collect();
    if !live.is_empty() {
        time_series.push(Series {
            label: "live (recorded)".into(),
            color: red,
            dashed: true,
            points: live,
        });
    }
    let panels = [
        Panel {
            x_label: "time [s]".into(),
            y_label: "force [pN]".into(),
            series: time_series,
        },
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "force [pN]".into(),
            series: vec![Series {
                label: "re-analysed".into(),
                color: black,
                dashed: false,
                points: valid
                    .iter()
                    .map(|s| (s.estimate.deflection * 1e9, s.estimate.force * 1e12))
                    .collect(),
            }],
        },
    ];
    super::draw(path, "bfp analyze: force of the recording", &panels)
}
