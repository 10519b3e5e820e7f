//! Contact events offline equal the live ones: a synthetic BFP session (the
//! model's own deflections for a force schedule, tracking noise, 1 kHz) runs
//! through the node's pipeline as the node would and is recorded as the
//! node records it; `bfp analyze --events` on that bag gives the same
//! events, field for field, from the recorded estimates and from a
//! re-analysis with the node's tier, and writes the CSV and the figure.
#![cfg(feature = "ros")]

use std::path::PathBuf;

use bfp_force::model::{SolveOptions, Solver};
use bfp_force::ros::events::EventRecord;
use bfp_force::scene::Params;
use bfp_force::uncertainty::Propagation;

mod common;
use common::bfp;
use common::session::{record_session, Spec};

const PN: f64 = 1e-12;

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("events", name)
}

fn specs() -> Vec<Spec> {
    vec![
        (true, 300.0, 25.0, None),
        (false, 300.0, 0.0, None),
        (true, 1000.0, 35.0, None),
        (true, 300.0, 100.0, Some((10.0, 0.25))),
        (false, 1000.0, 0.0, None),
        (true, 100.0, 18.0, None),
    ]
}

#[test]
fn analyze_events_equals_the_live_events_from_the_recording_and_a_reanalysis() {
    let d = dir("live");
    let bag = d.join("session.mcap");
    let params = Params::default();
    let live = record_session(&bag, &params, &specs());
    assert_eq!(live.len(), 6, "{live:?}");
    let bonds: Vec<bool> = live.iter().map(|e| e.bond).collect();
    assert_eq!(bonds, [true, false, true, true, false, true]);
    assert!(live[3].clamp_force.is_finite() && (live[3].lifetime / 0.25 - 1.0).abs() < 0.1);
    // No sigma in the scene: no calibration uncertainty, NaN (JSON null).
    assert!(live.iter().all(|e| e.compressive_force_uncertainty.is_nan()
        && e.rupture_force_uncertainty.is_nan()
        && e.clamp_force_uncertainty.is_nan()));
    // The JSON text itself (serde_json's default parser does not round
    // every float exactly; its writer does).
    // Each row ends with the window the recording's detector used.
    let window = params.events.clamp_min_duration;
    let records: Vec<EventRecord> = live.iter().map(|e| EventRecord::of(e, window)).collect();
    let want = serde_json::to_string_pretty(&records).unwrap();
    // From the recorded estimates (the default).
    let b = bag.to_str().unwrap();
    let (rc, out, err) = bfp(&["analyze", b, "--events", "--json"]);
    assert_eq!(rc, 0, "{err}");
    assert_eq!(out.trim_end(), want);
    assert!(
        err.contains("6 of 6 recorded live events identical"),
        "{err}"
    );
    // From a re-analysis with the node's tier: the same events.
    let (rc, out, err) = bfp(&["analyze", b, "--events", "--tier", "auto", "--json"]);
    assert_eq!(rc, 0, "{err}");
    assert_eq!(out.trim_end(), want);
    // CSV, the table, the figure.
    let csv = d.join("events.csv");
    let svg = d.join("events.svg");
    let (rc, out, err) = bfp(&[
        "analyze",
        b,
        "--events",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 7);
    assert!(lines[0].starts_with("stamp,cycle,contact_start,contact_end"));
    assert!(
        out.contains("adhesion frequency") && out.contains("Wilson"),
        "{out}"
    );
    assert!(out.contains("6 identical"), "{out}");
    assert!(std::fs::metadata(&svg).unwrap().len() > 10_000);
}

#[test]
fn detector_parameters_come_from_the_bag_or_params_and_are_checked() {
    let d = dir("params");
    let bag = d.join("session.mcap");
    let params = Params::default();
    record_session(&bag, &params, &specs()[..2]);
    let b = bag.to_str().unwrap();
    // A bond threshold above every excursion: no bonds.
    let yaml = d.join("strict.yaml");
    let mut strict = params.clone();
    strict.events.bond_threshold = 1000.0;
    std::fs::write(&yaml, strict.to_yaml("bfp_force_node")).unwrap();
    let (rc, out, err) = bfp(&[
        "analyze",
        b,
        "--events",
        "--json",
        "--params",
        yaml.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    let got: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    assert_eq!(got.len(), 2);
    assert!(got.iter().all(|e| e["bond"] == false));
    // Bad values are refused by name.
    let mut bad = params.to_yaml("bfp_force_node");
    bad.push_str("    event_separation: 0.0\n");
    std::fs::write(&yaml, bad).unwrap();
    let (rc, _, err) = bfp(&["analyze", b, "--events", "--params", yaml.to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(err.contains("event_separation"), "{err}");
}

/// The events carry the calibration uncertainty of their forces: one error
/// of the measured inputs moves every sample alike, so the plateau's mean,
/// the clamp's and the ramp's fitted rupture force have the uncertainty of a
/// single sample at that force (here the exact propagation at the event's
/// force), not that over sqrt(n) (which would be 10-20 times smaller over
/// these plateaus); `bfp analyze --events --json` gives the same numbers.
#[test]
fn events_carry_the_calibration_uncertainty_undivided() {
    let d = dir("uncertainty");
    let bag = d.join("session.mcap");
    let mut params = Params::default();
    params.sigmas.pipette_radius = 1.0e-7;
    params.sigmas.cell_radius = 1.0e-7;
    params.sigmas.pressure = 2.0;
    let live = record_session(&bag, &params, &specs());
    assert_eq!(live.len(), 6, "{live:?}");
    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions::default(),
    )
    .unwrap();
    let propagation = Propagation::new(&solver, &params.sigmas, params.piezo_sign)
        .unwrap()
        .unwrap();
    let u_at = |f: f64| {
        let state = solver.solve_force(f).unwrap();
        propagation
            .budget(&solver, &state)
            .unwrap()
            .force_uncertainty
    };
    let check = |what: &str, f: f64, u: f64| {
        let want = u_at(f);
        // The table tier's uncertainty (within 1 % of the exact one) over
        // samples with 1 nm of tracking noise about the force.
        assert!(
            (u - want).abs() <= 0.02 * want,
            "{what} {:.2} pN: uncertainty {:.4} pN, at that force {:.4} pN",
            f / PN,
            u / PN,
            want / PN
        );
    };
    let mut ruptures = 0;
    for e in &live {
        check(
            "compressive",
            e.compressive_force,
            e.compressive_force_uncertainty,
        );
        if e.rupture_force.is_finite() {
            ruptures += 1;
            check("rupture", e.rupture_force, e.rupture_force_uncertainty);
        } else {
            assert!(e.rupture_force_uncertainty.is_nan());
        }
        if e.clamp_force.is_finite() {
            check("clamp", e.clamp_force, e.clamp_force_uncertainty);
            assert_eq!(e.clamp_force_uncertainty, e.rupture_force_uncertainty);
        } else {
            assert!(e.clamp_force_uncertainty.is_nan());
        }
    }
    assert_eq!(ruptures, 4);
    let b = bag.to_str().unwrap();
    let (rc, out, err) = bfp(&["analyze", b, "--events", "--json"]);
    assert_eq!(rc, 0, "{err}");
    let got: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    for (g, e) in got.iter().zip(&live) {
        let u = g["compressive_force_uncertainty"].as_f64().unwrap();
        assert!((u - e.compressive_force_uncertainty).abs() <= 1e-15 * u);
    }
    let csv = d.join("events.csv");
    let (rc, _, err) = bfp(&["analyze", b, "--events", "--csv", csv.to_str().unwrap()]);
    assert_eq!(rc, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for k in [
        "compressive_force_uncertainty",
        "rupture_force_uncertainty",
        "clamp_force_uncertainty",
    ] {
        assert!(header.contains(&k), "{header:?}");
    }
    std::fs::remove_dir_all(&d).ok();
}
