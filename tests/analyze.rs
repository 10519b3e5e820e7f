//! `bfp analyze` re-computes a recording's forces as `bfp solve` would, and
//! refuses bad files with a clear error and exit code 2.
#![cfg(feature = "ros")]

use std::path::{Path, PathBuf};

use bfp_force::model::{SolveOptions, Solver};
use bfp_force::record::{OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY};
use bfp_force::ros::msgs::{FluidPressure, Header, JointState, Time};
use bfp_force::scene::Params;

mod common;
use common::run_bfp as bfp;

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("analyze", name)
}

fn piezo(i: u32, x: f64) -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 100,
                nanosec: i * 1_000_000,
            },
            "piezo",
        ),
        name: vec!["piezo".into()],
        position: vec![x],
        velocity: vec![],
        effort: vec![],
    }
}

/// A bag as the node records it: scene metadata, a pressure, a piezo ramp.
fn write_session(path: &Path, params: &Params, positions: &[f64], with_scene: bool) {
    let mut rec = Recorder::create(path, RecorderOptions::default()).unwrap();
    let p = rec
        .add_topic::<FluidPressure>("/pipette/pressure", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    let j = rec
        .add_topic::<JointState>("/piezo/position", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    if with_scene {
        rec.metadata(
            SCENE_METADATA,
            [(
                SCENE_PARAMS_KEY.to_string(),
                params.to_yaml("bfp_force_node"),
            )]
            .into(),
        )
        .unwrap();
    }
    let pressure = FluidPressure {
        header: Header::new(
            Time {
                sec: 100,
                nanosec: 0,
            },
            "",
        ),
        fluid_pressure: params.pressure,
        variance: 0.0,
    };
    rec.record(p, 1, 0, &pressure).unwrap();
    for (i, &x) in positions.iter().enumerate() {
        rec.record(j, 10 + i as u64, 0, &piezo(i as u32, x))
            .unwrap();
    }
    rec.finish().unwrap();
}

/// `bfp args`, which must succeed; its stdout.
fn bfp_ok(args: &[&str]) -> Vec<u8> {
    let out = bfp(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// `bfp args` (with `--json`), which must succeed; its JSON.
fn bfp_json(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&bfp_ok(args)).unwrap()
}

#[test]
fn exact_reanalysis_reproduces_solve() {
    let d = dir("exact");
    let params = Params {
        pressure: 300.0,
        reference_pressure: 300.0,
        ..Params::default()
    };
    let positions: Vec<f64> = (0..200).map(|i| -3e-7 + 6e-9 * i as f64).collect();
    let bag = d.join("session.mcap");
    write_session(&bag, &params, &positions, true);
    let csv = d.join("out.csv");
    let summary = bfp_json(&[
        "analyze",
        bag.to_str().unwrap(),
        "--tier",
        "exact",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(summary["samples"], 200);
    assert_eq!(summary["valid"], 200);
    assert_eq!(summary["pressure_messages"], 1);

    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions::default(),
    )
    .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (fc, dc, vc) = (col("force"), col("deflection"), col("valid"));
    let mut n = 0;
    for (line, &x) in lines.zip(&positions) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[vc], "true");
        let force: f64 = cells[fc].parse().unwrap();
        let deflection: f64 = cells[dc].parse().unwrap();
        let want = solver.solve_displacement(x, None).unwrap();
        assert!((deflection - x).abs() < 1e-18);
        assert!(
            (force - want.force).abs() <= 1e-8 * want.force.abs() + 1e-19,
            "at {x:e}: {force:e} vs solve {:e}",
            want.force
        );
        n += 1;
    }
    assert_eq!(n, 200);

    // -o writes a bag of the same layout that analyses again to the same forces.
    let again = d.join("again.mcap");
    bfp_ok(&[
        "analyze",
        bag.to_str().unwrap(),
        "--tier",
        "table",
        "-o",
        again.to_str().unwrap(),
        "--json",
    ]);
    let s = bfp_json(&[
        "analyze",
        again.to_str().unwrap(),
        "--tier",
        "exact",
        "--json",
    ]);
    assert_eq!(s["samples"], 200);
    assert_eq!(
        s["compared"], 200,
        "the table estimates recorded in -o are compared with exact"
    );
    assert!(s["max_force_difference"].as_f64().unwrap() < 1e-6 * 3e-10);
    std::fs::remove_dir_all(&d).ok();
}

/// With a sigma in the recorded scene, the CSV's `force_uncertainty` is the
/// calibration uncertainty at each displacement, here found without the
/// library's propagation: the pipette radius alone, |df/dRp| sigma by
/// central differences of fresh solvers at fixed X; the JSON summary gives
/// the largest. Without sigmas the column is empty and the summary null.
#[test]
fn the_csv_and_json_carry_the_calibration_uncertainty() {
    let d = dir("uncertainty");
    let mut params = Params::default();
    params.sigmas.pipette_radius = 1.0e-7;
    let positions: Vec<f64> = (0..40).map(|i| -3e-7 + 5e-8 * i as f64).collect();
    let bag = d.join("session.mcap");
    write_session(&bag, &params, &positions, true);
    let csv = d.join("out.csv");
    let summary = bfp_json(&[
        "analyze",
        bag.to_str().unwrap(),
        "--tier",
        "exact",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (uc, ec) = (col("force_uncertainty"), col("force_error"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let u: Vec<f64> = rows.iter().map(|r| r[uc].parse().unwrap()).collect();
    let force_of = |rp: f64, x: f64| {
        let p = Params {
            pipette_radius: rp,
            ..params.clone()
        };
        Solver::new(&p.model_scene(), p.pressure, SolveOptions::default())
            .and_then(|s| s.solve_displacement(x, None))
            .unwrap()
            .force
    };
    let h = 1e-4 * params.pipette_radius;
    for i in [0, 5, 13, 27, 39] {
        let x = positions[i];
        let dfdrp = (force_of(params.pipette_radius + h, x)
            - force_of(params.pipette_radius - h, x))
            / (2.0 * h);
        let want = (dfdrp * params.sigmas.pipette_radius).abs();
        assert!(
            (u[i] - want).abs() <= 1e-4 * want,
            "X {x:e}: {:e} vs central differences {want:e}",
            u[i]
        );
        // The tier's bound beside it, and far below it.
        let e: f64 = rows[i][ec].parse().unwrap();
        assert!(e < 1e-3 * u[i]);
    }
    let max = u.iter().copied().fold(0.0, f64::max);
    // (serde_json's default parser may miss the last bit.)
    let got = summary["max_force_uncertainty"].as_f64().unwrap();
    assert!((got - max).abs() <= 1e-15 * max, "{got:e} vs {max:e}");

    let plain = d.join("plain.mcap");
    write_session(&plain, &Params::default(), &positions[..5], true);
    let summary = bfp_json(&[
        "analyze",
        plain.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert!(summary["max_force_uncertainty"].is_null(), "{summary}");
    let text = std::fs::read_to_string(&csv).unwrap();
    for line in text.lines().skip(1) {
        assert_eq!(line.split(',').nth(uc), Some(""), "{line}");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_files_fail_cleanly() {
    let d = dir("bad");
    let expect_error = |args: &[&str], needle: &str| {
        let out = bfp(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    };
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"definitely not an mcap file").unwrap();
    expect_error(&["analyze", junk.to_str().unwrap()], "not a readable MCAP");
    expect_error(
        &["analyze", d.join("missing.mcap").to_str().unwrap()],
        "missing.mcap",
    );

    let params = Params::default();
    let good = d.join("good.mcap");
    write_session(&good, &params, &[1e-8, 2e-8], true);
    let bytes = std::fs::read(&good).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    expect_error(&["analyze", cut.to_str().unwrap()], "truncated");

    let no_scene = d.join("noscene.mcap");
    write_session(&no_scene, &params, &[1e-8], false);
    expect_error(&["analyze", no_scene.to_str().unwrap()], "--params");

    expect_error(
        &[
            "analyze",
            good.to_str().unwrap(),
            "--piezo-topic",
            "stage/position",
        ],
        "no messages on a topic ending in",
    );

    // Wrong schema: the piezo topic carries FluidPressure.
    let wrong = d.join("wrong.mcap");
    let mut rec = Recorder::create(&wrong, RecorderOptions::default()).unwrap();
    let ch = rec
        .add_topic::<FluidPressure>("/piezo/position", OfferedQos::Reliable { depth: 1 })
        .unwrap();
    rec.record(ch, 1, 0, &FluidPressure::default()).unwrap();
    rec.metadata(
        SCENE_METADATA,
        [(SCENE_PARAMS_KEY.to_string(), params.to_yaml("n"))].into(),
    )
    .unwrap();
    rec.finish().unwrap();
    expect_error(
        &["analyze", wrong.to_str().unwrap()],
        "expected sensor_msgs/msg/JointState",
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A recorded parameter change (a `tare` mid-session) takes effect in the
/// re-analysis where it did live: the samples after it count from the new
/// zero; `tier` changes stay the analysis's own.
#[test]
fn recorded_parameter_changes_apply_where_they_happened() {
    use bfp_force::record::SCENE_FQN_KEY;
    use bfp_force::ros::msgs::{Parameter, ParameterEvent, ParameterValue};
    use bfp_force::scene::ParamValue;

    let d = dir("params");
    let params = Params::default();
    let bag = d.join("tare.mcap");
    let mut rec = Recorder::create(&bag, RecorderOptions::default()).unwrap();
    let q = OfferedQos::Reliable { depth: 10 };
    let p = rec
        .add_topic::<FluidPressure>("/rig/pipette/pressure", q)
        .unwrap();
    let j = rec
        .add_topic::<JointState>("/rig/piezo/position", q)
        .unwrap();
    let e = rec
        .add_topic::<ParameterEvent>("/parameter_events", q)
        .unwrap();
    rec.metadata(
        SCENE_METADATA,
        [
            (
                SCENE_PARAMS_KEY.to_string(),
                params.to_yaml("bfp_force_node"),
            ),
            (SCENE_FQN_KEY.to_string(), "/rig/bfp_force_node".to_string()),
        ]
        .into(),
    )
    .unwrap();
    let pressure = FluidPressure {
        fluid_pressure: params.pressure,
        ..Default::default()
    };
    rec.record(p, 1, 0, &pressure).unwrap();
    let event = |node: &str, name: &str, v: ParamValue| ParameterEvent {
        node: node.into(),
        changed_parameters: vec![Parameter {
            name: name.into(),
            value: ParameterValue::from_scene(&v),
        }],
        ..Default::default()
    };
    let x0 = 1.0e-6;
    rec.record(j, 10, 0, &piezo(0, x0)).unwrap();
    // The tare at x0, another node's change and a tier change (both ignored).
    let tare = event("/rig/bfp_force_node", "piezo_zero", ParamValue::Double(x0));
    rec.record(e, 11, 0, &tare).unwrap();
    let other = event("/other/node", "piezo_zero", ParamValue::Double(5.0));
    rec.record(e, 12, 0, &other).unwrap();
    let tier = event(
        "/rig/bfp_force_node",
        "tier",
        ParamValue::String("linear".into()),
    );
    rec.record(e, 13, 0, &tier).unwrap();
    rec.record(j, 20, 0, &piezo(1, x0)).unwrap();
    rec.record(j, 21, 0, &piezo(2, x0 + 4.3658e-7)).unwrap();
    rec.finish().unwrap();

    let csv = d.join("tare.csv");
    let summary = bfp_json(&[
        "analyze",
        bag.to_str().unwrap(),
        "--tier",
        "exact",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(summary["parameter_changes"], 1, "{summary}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let force = |i: usize| -> f64 { rows[i][col("force")].parse().unwrap() };
    assert!(force(0) > 4e-10, "before the tare: 1 um from the zero");
    assert!(
        force(1).abs() < 1e-20,
        "after it, the same position gives no force: {}",
        force(1)
    );
    assert!(
        (force(2) - 2.5e-10).abs() < 1e-14,
        "Fig. 3 from the new zero: {}",
        force(2)
    );
    assert!(rows.iter().all(|r| r[col("tier")] == "exact"));

    // -o keeps the parameter changes (and the node they belong to), so the
    // new bag analyses again with the tare where it happened.
    let again = d.join("again.mcap");
    bfp_ok(&[
        "analyze",
        bag.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    let summary = bfp_json(&[
        "analyze",
        again.to_str().unwrap(),
        "--tier",
        "exact",
        "--json",
    ]);
    assert_eq!(summary["parameter_changes"], 1, "{summary}");
    assert_eq!(summary["samples"], 3, "{summary}");
    assert!(
        summary["max_force_difference"].as_f64().unwrap() < 1e-16,
        "the forces of the second analysis are the first's: {summary}"
    );
    std::fs::remove_dir_all(&d).ok();
}
