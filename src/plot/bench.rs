//! The tiers' figure (`bfp bench --plot`): maximum relative force error
//! against cost per sample, log-log, a panel per scene, a colour per tier,
//! each point labelled with its setting where the label has room (the
//! table of `bfp bench` has every row).

use std::path::Path;

use anyhow::Result;

use super::{Axis, Figure, Layer, Mark, Panel, PALETTE};
use crate::bench::BenchRow;

/// Error against cost of every row, log-log, one panel per scene.
pub fn draw(path: &Path, rows: &[BenchRow]) -> Result<()> {
    let mut scenes: Vec<&str> = Vec::new();
    let mut tiers: Vec<&str> = Vec::new();
    for r in rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
        if !tiers.contains(&r.tier.as_str()) {
            tiers.push(&r.tier);
        }
    }
    let panels = scenes
        .iter()
        .map(|scene| Panel {
            title: scene.to_string(),
            x: Axis::log("time per sample [ns]"),
            y: Axis::log("max relative force error [1]"),
            layers: tiers
                .iter()
                .enumerate()
                .map(|(k, tier)| {
                    Layer::new(
                        *tier,
                        PALETTE[k % PALETTE.len()],
                        Mark::Labelled(
                            rows.iter()
                                .filter(|r| r.scene == *scene && r.tier == *tier)
                                .map(|r| {
                                    (
                                        r.ns_per_sample,
                                        r.max_rel_error.max(1e-16),
                                        r.setting.clone(),
                                    )
                                })
                                .collect(),
                        ),
                    )
                })
                .filter(|l| matches!(&l.mark, Mark::Labelled(p) if !p.is_empty()))
                .collect(),
        })
        .collect();
    super::draw(
        path,
        &Figure {
            title: "bfp tiers: cost against accuracy (errors below 1e-16 drawn at 1e-16)".into(),
            columns: 2,
            panels,
        },
    )
}
