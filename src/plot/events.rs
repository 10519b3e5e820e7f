//! The contact-events figure (`bfp analyze --events --plot`): the force trace
//! with contacts, clamps and ruptures marked, above the rupture-force
//! histogram when there are ruptures (feature `ros`: it draws the ROS event
//! messages).

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use super::{envelope, histogram, Axis, Figure, Layer, Mark, Panel};

/// The force trace with the contacts, ruptures and clamps marked, above the
/// rupture-force histogram (left out without ruptures). The trace is drawn
/// as the minimum and maximum of each of 3000 time columns (every
/// excursion stays visible).
pub fn draw(
    path: &Path,
    trace: &[(f64, f64)],
    report: &crate::tools::analyze_events::EventsReport,
) -> Result<()> {
    let t0 = trace.first().map(|p| p.0).unwrap_or(0.0);
    let points: Vec<(f64, f64)> = trace.iter().map(|&(t, f)| (t - t0, f * 1e12)).collect();
    let rel = |t: crate::ros::msgs::Time| t.to_secs_f64() - t0;
    let ev = &report.events;
    let mut layers = vec![Layer::new(
        "force",
        RGBColor(0, 0, 0),
        Mark::Line {
            points: envelope(&points, 3000),
            dashed: false,
            width: 1,
        },
    )];
    let contacts: Vec<[f64; 3]> = ev
        .iter()
        .map(|e| {
            [
                rel(e.contact_start),
                rel(e.contact_end),
                e.compressive_force * 1e12,
            ]
        })
        .collect();
    let clamps: Vec<[f64; 3]> = ev
        .iter()
        .filter(|e| e.clamp_force.is_finite())
        .map(|e| {
            [
                rel(e.rupture_stamp) - e.lifetime,
                rel(e.rupture_stamp),
                e.clamp_force * 1e12,
            ]
        })
        .collect();
    let ruptures: Vec<(f64, f64)> = ev
        .iter()
        .filter(|e| e.rupture_force.is_finite())
        .map(|e| (rel(e.rupture_stamp), e.rupture_force * 1e12))
        .collect();
    let unbound: Vec<(f64, f64)> = ev
        .iter()
        .filter(|e| !e.bond)
        .map(|e| (rel(e.contact_end), 0.0))
        .collect();
    if !contacts.is_empty() {
        layers.push(Layer::new(
            "contact (impingement force)",
            RGBColor(30, 90, 200),
            Mark::Spans(contacts),
        ));
    }
    if !clamps.is_empty() {
        layers.push(Layer::new(
            "clamp (force, lifetime)",
            RGBColor(0, 150, 70),
            Mark::Spans(clamps),
        ));
    }
    if !ruptures.is_empty() {
        layers.push(Layer::new(
            "rupture",
            RGBColor(200, 30, 30),
            Mark::Points {
                points: ruptures,
                radius: 5,
                opacity: 1.0,
            },
        ));
    }
    if !unbound.is_empty() {
        layers.push(Layer::new(
            "no bond",
            RGBColor(110, 110, 110),
            Mark::Crosses(unbound),
        ));
    }
    let s = &report.summary;
    let forces: Vec<f64> = ev
        .iter()
        .filter(|e| e.rupture_force.is_finite())
        .map(|e| e.rupture_force * 1e12)
        .collect();
    let cycles = if s.cycles == 0 {
        "no cycles".to_string()
    } else {
        let (lo, hi) = s.adhesion_frequency_interval();
        format!(
            "{} cycles, adhesion frequency {:.2} (95 % Wilson {:.2}..{:.2})",
            s.cycles,
            s.adhesion_frequency(),
            lo,
            hi
        )
    };
    let rupture = if forces.is_empty() {
        "no ruptures".to_string()
    } else {
        format!(
            "{} ruptures, median {:.1} pN",
            forces.len(),
            s.median_rupture_force() * 1e12
        )
    };
    let mut panels = vec![Panel {
        title: String::new(),
        x: Axis::linear("time [s]"),
        y: Axis::linear("force [pN]"),
        layers,
    }];
    if !forces.is_empty() {
        let bins = (2.0 * (forces.len() as f64).sqrt()).ceil() as usize;
        panels.push(Panel {
            title: String::new(),
            x: Axis::linear("rupture force [pN]"),
            y: Axis::linear("ruptures [count]"),
            layers: vec![Layer::new(
                "ruptures",
                RGBColor(200, 30, 30),
                Mark::Bars(histogram(&forces, bins.clamp(5, 40))),
            )],
        });
    }
    super::draw(
        path,
        &Figure {
            title: format!("contact events: {cycles}\n{rupture}"),
            columns: 1,
            panels,
        },
    )
}
