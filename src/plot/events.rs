//! The contact-events figure (`bfp analyze --events --plot`): the force trace
//! with contacts, clamps and ruptures marked, above the rupture-force
//! histogram (feature `ros`: it draws the ROS event messages).

use std::path::Path;

use anyhow::Result;

use super::{Marks, Series, Span};

/// The force trace with the contacts, ruptures and clamps marked, above the
/// rupture-force histogram. The trace is drawn as the minimum and maximum
/// of each of 3000 time columns (every excursion stays visible).
pub fn draw(
    path: &Path,
    trace: &[(f64, f64)],
    report: &crate::tools::analyze_events::EventsReport,
) -> Result<()> {
    use plotters::style::RGBColor;
    let t0 = trace.first().map(|p| p.0).unwrap_or(0.0);
    let t1 = trace.last().map(|p| p.0).unwrap_or(1.0);
    let columns = 3000usize;
    let width = ((t1 - t0) / columns as f64).max(1e-9);
    let mut points: Vec<(f64, f64)> = Vec::with_capacity(2 * columns);
    // (column, its lowest point, its highest point)
    type Column = (usize, (f64, f64), (f64, f64));
    let mut column: Option<Column> = None;
    let flush = |c: Column, points: &mut Vec<(f64, f64)>| {
        let (_, lo, hi) = c;
        if lo.0 <= hi.0 {
            points.push(lo);
            points.push(hi);
        } else {
            points.push(hi);
            points.push(lo);
        }
    };
    for &(t, f) in trace {
        let x = t - t0;
        let y = f * 1e12;
        let k = (x / width) as usize;
        column = match column {
            Some((ck, lo, hi)) if ck == k => Some((
                ck,
                if y < lo.1 { (x, y) } else { lo },
                if y > hi.1 { (x, y) } else { hi },
            )),
            other => {
                if let Some(c) = other {
                    flush(c, &mut points);
                }
                Some((k, (x, y), (x, y)))
            }
        };
    }
    if let Some(c) = column {
        flush(c, &mut points);
    }
    let rel = |t: crate::ros::msgs::Time| t.to_secs_f64() - t0;
    let ev = &report.events;
    let marks = vec![
        Marks {
            label: "contact (impingement force)".into(),
            color: RGBColor(30, 90, 200),
            spans: ev
                .iter()
                .map(|e| Span {
                    x0: rel(e.contact_start),
                    x1: rel(e.contact_end),
                    y: e.compressive_force * 1e12,
                })
                .collect(),
            points: vec![],
            filled: true,
        },
        Marks {
            label: "clamp (force, lifetime)".into(),
            color: RGBColor(0, 150, 70),
            spans: ev
                .iter()
                .filter(|e| e.clamp_force.is_finite())
                .map(|e| Span {
                    x0: rel(e.rupture_stamp) - e.lifetime,
                    x1: rel(e.rupture_stamp),
                    y: e.clamp_force * 1e12,
                })
                .collect(),
            points: vec![],
            filled: true,
        },
        Marks {
            label: "rupture".into(),
            color: RGBColor(200, 30, 30),
            spans: vec![],
            points: ev
                .iter()
                .filter(|e| e.rupture_force.is_finite())
                .map(|e| (rel(e.rupture_stamp), e.rupture_force * 1e12))
                .collect(),
            filled: true,
        },
        Marks {
            label: "no bond".into(),
            color: RGBColor(120, 120, 120),
            spans: vec![],
            points: ev
                .iter()
                .filter(|e| !e.bond)
                .map(|e| (rel(e.contact_end), 0.0))
                .collect(),
            filled: false,
        },
    ];
    let s = &report.summary;
    let (lo, hi) = s.adhesion_frequency_interval();
    let title = format!(
        "contact events: {} cycles, adhesion frequency {:.2} (95 % Wilson {:.2}..{:.2}), median rupture {:.1} pN",
        s.cycles,
        s.adhesion_frequency(),
        lo,
        hi,
        s.median_rupture_force() * 1e12
    );
    let ruptures: Vec<f64> = ev
        .iter()
        .filter(|e| e.rupture_force.is_finite())
        .map(|e| e.rupture_force * 1e12)
        .collect();
    let bins = (2 * (ruptures.len() as f64).sqrt().ceil() as usize).clamp(8, 40);
    super::draw_trace_and_histogram(
        path,
        &title,
        &Series {
            label: "force".into(),
            color: RGBColor(0, 0, 0),
            dashed: false,
            points,
        },
        &marks,
        ("time [s]", "force [pN]"),
        &ruptures,
        bins,
        ("rupture force [pN]", "cycles"),
    )
}
