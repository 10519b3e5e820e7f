//! The tiers' figure: maximum relative force error against cost per sample,
//! one colour per scene (`bfp bench --plot`).

use std::path::Path;

use anyhow::Result;

use super::Scatter;
use crate::bench::BenchRow;

/// Error against cost of every row, log-log, one group per scene.
pub fn draw(path: &Path, rows: &[BenchRow]) -> Result<()> {
    let colors = [
        plotters::style::RGBColor(200, 30, 30),
        plotters::style::RGBColor(30, 90, 200),
        plotters::style::RGBColor(0, 130, 60),
        plotters::style::RGBColor(150, 60, 160),
    ];
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    let groups: Vec<Scatter> = scenes
        .iter()
        .enumerate()
        .map(|(i, s)| Scatter {
            label: s.to_string(),
            color: colors[i % colors.len()],
            points: rows
                .iter()
                .filter(|r| r.scene == *s)
                .map(|r| {
                    (
                        r.ns_per_sample,
                        r.max_rel_error.max(1e-16),
                        format!("{} {}", r.tier, r.setting),
                    )
                })
                .collect(),
        })
        .collect();
    super::draw_loglog(
        path,
        "bfp tiers: cost against accuracy",
        "time per sample [ns]",
        "max relative force error",
        &groups,
    )
}
