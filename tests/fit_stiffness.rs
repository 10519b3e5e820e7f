//! `bfp fit-stiffness` (issue 18): synthetic push curves from the exact model
//! with known truth (k from 1 to 20 pN/nm, three suctions, 0.3 nm of
//! deflection noise, unknown contact points). The data come from the exact
//! solver with the cantilever in series (`Solver` with series_stiffness = k,
//! `solve_displacement`), a route independent of the fit's own table and
//! scalar root.

use std::path::PathBuf;
use std::process::Output;
use std::sync::OnceLock;

use bfp_force::fit::{self, CellCurve, Curve, FitOptions, Problem};
use bfp_force::model::{SolveOptions, Solver};
use bfp_force::noise::Noise;
use bfp_force::scene::Params;
use serde_json::Value;

mod common;
use common::{fig4_scene as scene, golden_max, run_bfp as run, truth_curve};

const PRESSURES: [f64; 3] = [150.0, 245.16625, 400.0];
const NOISE: f64 = 0.3e-9;
const TARGET: f64 = 1e-9;

/// The cell's curve at each suction, built once for every test here.
fn cells() -> &'static [CellCurve] {
    static CELLS: OnceLock<Vec<CellCurve>> = OnceLock::new();
    CELLS.get_or_init(|| {
        fit::cell_curves(&scene().model_scene(), &PRESSURES, TARGET).expect("cell curves")
    })
}

/// Nine curves like the paper's (three suctions x three approaches), each
/// with its own contact point and sample grid.
fn truth(k: f64) -> (Vec<Curve>, Vec<f64>) {
    let mut curves = Vec::new();
    let mut contacts = Vec::new();
    for (i, &p) in PRESSURES.iter().enumerate() {
        for j in 0..3 {
            let n = 3 * i + j;
            let contact = 1.3e-6 + 41.3e-9 * n as f64 - 0.27e-6 * j as f64;
            curves.push(truth_curve(
                &format!("{}", n + 1),
                p,
                k,
                contact,
                2.5e-9 + 0.1e-9 * j as f64,
                250e-12,
            ));
            contacts.push(contact);
        }
    }
    (curves, contacts)
}

/// The curves with this file's deflection noise.
fn noisy(curves: &[Curve], seed: u64) -> Vec<Curve> {
    common::noisy(curves, seed, NOISE)
}

#[test]
fn the_cell_curve_and_its_root_agree_with_the_exact_series_solve() {
    let cells = cells();
    for (cell, &p) in cells.iter().zip(&PRESSURES) {
        for &k in &[1e-3, 7.1e-3, 20e-3] {
            let params = Params {
                series_stiffness: k,
                pressure: p,
                ..scene()
            };
            let exact = Solver::new(&params.model_scene(), p, SolveOptions::default()).unwrap();
            for &u in &[0.05e-9, 0.5e-9, 3e-9, 40e-9, 250e-9, 700e-9] {
                let want = -exact.solve_displacement(-u, None).unwrap().force / k;
                let got = cell.series(u, k).unwrap().deflection;
                assert!(
                    (got - want).abs() <= 1e-7 * want.abs() + 1e-14,
                    "p {p} k {k} u {u:e}: {got:e} vs exact {want:e}"
                );
            }
        }
    }
}

#[test]
fn k_within_1_percent_and_contact_points_within_a_few_nm_for_k_from_1_to_20_pn_per_nm() {
    for (seed, &k) in [1e-3, 4e-3, 7.1e-3, 20e-3].iter().enumerate() {
        let (clean, contacts) = truth(k);
        let curves = noisy(&clean, 100 + seed as u64);
        let problem = Problem::new(&curves, fit::cells_for(&curves, cells())).unwrap();
        let f = problem.fit(FitOptions::default()).unwrap();
        let off = f.series_stiffness / k - 1.0;
        assert!(
            off.abs() < 0.01,
            "k {k}: fitted {} ({off:+.2e})",
            f.series_stiffness
        );
        for (c, &p) in f.curves.iter().zip(&contacts) {
            assert!(
                (c.piezo_contact - p).abs() < 3e-9,
                "k {k} curve {}: contact {:e} vs {p:e}",
                c.curve,
                c.piezo_contact
            );
        }
        assert!(
            (f.rms / NOISE - 1.0).abs() < 0.1,
            "k {k}: rms {:e} for noise {NOISE:e}",
            f.rms
        );
        // Two intervals, two methods: the profile and the curvature agree
        // on this nearly linear problem.
        let w_profile = f.series_stiffness_ci95[1] - f.series_stiffness_ci95[0];
        let w_curv = f.series_stiffness_ci95_curvature[1] - f.series_stiffness_ci95_curvature[0];
        assert!(
            (w_profile / w_curv - 1.0).abs() < 0.1,
            "k {k}: profile width {w_profile:e} vs curvature {w_curv:e}"
        );
        assert!(f.series_stiffness_ci95[0] < f.series_stiffness);
        assert!(f.series_stiffness_ci95[1] > f.series_stiffness);
    }
}

/// The joint Levenberg-Marquardt optimum against a derivative-free search:
/// golden-section minimisation of the profile sum of squares in k alone.
#[test]
fn the_fit_is_the_minimum_a_golden_section_search_finds() {
    let k = 7.1e-3;
    let (clean, _) = truth(k);
    let curves = noisy(&clean, 7);
    let problem = Problem::new(&curves, fit::cells_for(&curves, cells())).unwrap();
    let f = problem.fit(FitOptions::default()).unwrap();
    let starts: Vec<f64> = f.curves.iter().map(|c| c.piezo_contact).collect();
    let ss = |kt: f64| problem.profile_sum_of_squares(kt, &starts).unwrap();
    // The minimum of ss is the maximum of -ss.
    let golden = golden_max(&|kt| -ss(kt), 0.9 * k, 1.1 * k, 1e-7 * k);
    assert!(
        (golden / f.series_stiffness - 1.0).abs() < 1e-5,
        "LM {} vs golden section {golden}",
        f.series_stiffness
    );
    // And the interval's ends are where the profile rises by 3.841 s^2.
    let s2 = f.residual_variance;
    let ss_min = ss(f.series_stiffness);
    for end in f.series_stiffness_ci95 {
        let rise = (ss(end) - ss_min) / s2;
        assert!((rise - 3.841).abs() < 0.01, "rise {rise} at {end}");
    }
}

/// Coverage by simulation: 100 noise draws on the same truth, each fitted
/// from scratch (the cell's curves reused), the profile interval holding the
/// true k in at least 90 of them; the spread of the estimates against the
/// reported standard error.
#[test]
fn the_profile_interval_covers_the_truth_in_at_least_90_of_100_repeats() {
    let k = 7.1e-3;
    let (clean, _) = truth(k);
    let cells = fit::cells_for(&clean, cells());
    let mut covered = 0;
    let mut covered_curvature = 0;
    let mut estimates = Vec::new();
    let mut ses = Vec::new();
    for seed in 0..100 {
        let curves = noisy(&clean, 1000 + seed);
        let problem = Problem::new(&curves, cells.clone()).unwrap();
        let f = problem.fit(FitOptions::default()).unwrap();
        let [lo, hi] = f.series_stiffness_ci95;
        if lo <= k && k <= hi {
            covered += 1;
        }
        let [lo, hi] = f.series_stiffness_ci95_curvature;
        if lo <= k && k <= hi {
            covered_curvature += 1;
        }
        estimates.push(f.series_stiffness);
        ses.push(f.series_stiffness_se);
    }
    let n = estimates.len() as f64;
    let mean = estimates.iter().sum::<f64>() / n;
    let sd = (estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = ses.iter().sum::<f64>() / n;
    eprintln!(
        "coverage: profile {covered}/100, curvature {covered_curvature}/100; k mean {mean:e} (truth {k:e}), sd {sd:e}, mean se {se:e}"
    );
    assert!(
        covered >= 90,
        "profile interval covered the truth {covered}/100"
    );
    assert!(
        (mean / k - 1.0).abs() < 3.0 * sd / n.sqrt() + 1e-4,
        "bias: mean {mean:e}"
    );
    assert!((sd / se - 1.0).abs() < 0.25, "sd {sd:e} against se {se:e}");
}

// ------------------------------------------------------------------ the CLI

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bfp-fit-stiffness-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scene_file() -> String {
    format!(
        "{}/launch_config/push_cantilever.yaml",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// Writes curves as CSV: columns in an unusual order, rows of the curves
/// interleaved, each curve's piezo shifted to an origin of its own.
fn write_csv(name: &str, curves: &[Curve], shifts: &[f64]) -> PathBuf {
    let mut out = String::from("deflection,pressure,curve,piezo\n");
    let longest = curves.iter().map(|c| c.piezo.len()).max().unwrap();
    for i in 0..longest {
        for (c, s) in curves.iter().zip(shifts) {
            if let (Some(x), Some(d)) = (c.piezo.get(i), c.deflection.get(i)) {
                out.push_str(&format!("{d:e},{},{},{:e}\n", c.pressure, c.name, x + s));
            }
        }
    }
    let path = temp(name);
    std::fs::write(&path, out).unwrap();
    path
}

/// Three curves, one per suction, k = 5 pN/nm (the scene's 7.1 only a start).
fn cli_curves() -> &'static (Vec<Curve>, Vec<f64>) {
    static C: OnceLock<(Vec<Curve>, Vec<f64>)> = OnceLock::new();
    C.get_or_init(|| {
        let k = 5e-3;
        let mut curves = Vec::new();
        let mut contacts = Vec::new();
        for (i, &p) in PRESSURES.iter().enumerate() {
            let contact = 0.8e-6 + 0.1e-6 * i as f64;
            curves.push(truth_curve(&format!("c{i}"), p, k, contact, 3e-9, 200e-12));
            contacts.push(contact);
        }
        (noisy(&curves, 42), contacts)
    })
}

fn fit_json(args: &[&str]) -> Value {
    let o = run(args);
    assert!(o.status.success(), "bfp {args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn csv_round_trip_finds_k_and_the_contact_points_in_each_curves_origin() {
    let (curves, contacts) = cli_curves();
    let shifts = [0.0, -5e-6, 12.5e-6];
    let csv = write_csv("round-trip.csv", curves, &shifts);
    let svg = temp("fit.svg");
    let v = fit_json(&[
        "fit-stiffness",
        csv.to_str().unwrap(),
        "--params",
        &scene_file(),
        "--json",
        "--plot",
        svg.to_str().unwrap(),
        "--beam-length",
        "200e-6",
        "--contact-distance",
        "150e-6",
    ]);
    let k = v["series_stiffness"].as_f64().unwrap();
    assert!((k / 5e-3 - 1.0).abs() < 0.01, "k {k}");
    let ci = v["series_stiffness_ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() < k && ci[1].as_f64().unwrap() > k);
    assert_eq!(v["series_stiffness_ci95_method"], "profile likelihood");
    let tip = v["k_tip"].as_f64().unwrap();
    assert!((tip - k * 0.75f64.powi(3)).abs() < 1e-12 * k);
    let fitted = v["curves"].as_array().unwrap();
    assert_eq!(fitted.len(), 3);
    for ((c, want), shift) in fitted.iter().zip(contacts).zip(shifts) {
        let got = c["piezo_contact"].as_f64().unwrap();
        assert!(
            (got - (want + shift)).abs() < 3e-9,
            "{c}: {got:e} vs {:e}",
            want + shift
        );
        assert!(c["rms"].as_f64().unwrap() < 0.4e-9);
        assert!(c["points"].as_u64().unwrap() > 100);
    }
    let points: u64 = fitted.iter().map(|c| c["points"].as_u64().unwrap()).sum();
    assert_eq!(v["points"].as_u64().unwrap(), points);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("<svg") && text.contains("Fig. 4B"),
        "no figure"
    );
}

#[test]
fn the_calibration_interval_widens_the_statistical_one() {
    let (curves, _) = cli_curves();
    let csv = write_csv("sigma.csv", curves, &[0.0; 3]);
    let v = fit_json(&[
        "fit-stiffness",
        csv.to_str().unwrap(),
        "--params",
        &scene_file(),
        "--json",
        "--sigma",
        "pipette_radius=0.05e-6",
        "--sigma",
        "pressure=2",
        "--sigma",
        "length_scale=0.01",
    ]);
    let ci: Vec<f64> = v["series_stiffness_ci95"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let cal: Vec<f64> = v["series_stiffness_calibration_ci95"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let inputs: Vec<&str> = v["calibration"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["input"].as_str().unwrap())
        .collect();
    assert_eq!(inputs, ["pipette_radius", "pressure", "length_scale"]);
    let mut sum = 0.0;
    for s in v["calibration"].as_array().unwrap() {
        let sigma_k = s["series_stiffness_sigma"].as_f64().unwrap();
        assert!(sigma_k > 0.0, "{s}");
        sum += sigma_k * sigma_k;
    }
    assert!(cal[0] < ci[0] && cal[1] > ci[1], "{cal:?} vs {ci:?}");
    // The widening is the quadrature sum it says it is.
    let k = v["series_stiffness"].as_f64().unwrap();
    let hw = ci[1] - k;
    let want = (hw * hw + 1.959964f64.powi(2) * sum).sqrt();
    assert!(((cal[1] - k) / want - 1.0).abs() < 1e-6);
    // A larger suction at the same deflections means a stiffer cell and a
    // stiffer cantilever: k grows with the pressure offset.
    let p = &v["calibration"][1];
    assert!(
        p["series_stiffness_plus"].as_f64() > p["series_stiffness_minus"].as_f64(),
        "{p}"
    );
}

#[test]
fn bad_input_is_a_one_line_error_or_a_named_curve_left_out() {
    let (curves, _) = cli_curves();
    let scene = scene_file();
    let one_line_error = |path: &PathBuf, needle: &str| {
        let o = run(&["fit-stiffness", path.to_str().unwrap(), "--params", &scene]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        // Warnings name curves left out ("bfp fit-stiffness: ..."); the
        // error is one line of its own.
        let errors: Vec<&str> = e.lines().filter(|l| l.starts_with("bfp: ")).collect();
        assert_eq!(errors.len(), 1, "{e}");
        assert!(errors[0].contains(needle), "{e} lacks {needle:?}");
    };
    let good = write_csv("good.csv", curves, &[0.0; 3]);
    let text = std::fs::read_to_string(&good).unwrap();

    let nan = temp("nan.csv");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[10] = "NaN,150,c0,1e-6".into();
    std::fs::write(&nan, lines.join("\n")).unwrap();
    one_line_error(&nan, "line 11: deflection is NaN");

    let missing = temp("missing.csv");
    std::fs::write(&missing, text.replacen("pressure", "suction", 1)).unwrap();
    one_line_error(&missing, "no column \"pressure\"");

    // A curve that never touches: named, left out, the others fitted.
    let mut idle = curves.clone();
    let mut flat = curves[0].clone();
    flat.name = "idle".into();
    let mut n = Noise::new(5);
    flat.deflection = flat
        .deflection
        .iter()
        .map(|_| NOISE * n.gaussian())
        .collect();
    idle.push(flat);
    let with_idle = write_csv("idle.csv", &idle, &[0.0; 4]);
    let o = run(&[
        "fit-stiffness",
        with_idle.to_str().unwrap(),
        "--params",
        &scene,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("curve idle never touches"),
        "{}",
        stderr(&o)
    );
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["curves"].as_array().unwrap().len(), 3);
    assert_eq!(v["left_out"][0]["curve"], "idle");

    // Fewer than two curves with contact: no fit.
    let mut lonely = vec![curves[0].clone(), idle[3].clone()];
    lonely[1].pressure = 245.16625;
    let path = write_csv("lonely.csv", &lonely, &[0.0; 2]);
    one_line_error(&path, "need at least two");
    // The same with --json: the error as JSON on stdout too.
    let o = run(&[
        "fit-stiffness",
        path.to_str().unwrap(),
        "--params",
        &scene,
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["error"].as_str().unwrap().contains("at least two"));

    // No scene for a CSV.
    let o = run(&["fit-stiffness", good.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--params"), "{}", stderr(&o));
}

/// A recording as the node makes it of a Fig. 4 run: nine approach/retract
/// cycles, the deflection a second joint of piezo/position, a suction
/// message before each cycle, the scene in the metadata; the first 40
/// piezo messages logged late (a reliable reader's repair), so only the
/// header stamps give the order.
#[cfg(feature = "ros")]
#[test]
fn a_recording_splits_into_its_approaches_and_fits_as_the_csv_does() {
    use bfp_force::record::{
        OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY,
    };
    use bfp_force::ros::msgs::{FluidPressure, Header, JointState, Time};

    let k = 7.1e-3;
    let (clean, contacts) = truth(k);
    let curves = noisy(&clean, 77);
    let path = temp("fig4.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::default()).unwrap();
    let q = OfferedQos::Reliable { depth: 1000 };
    let pc = rec
        .add_topic::<FluidPressure>("/fig4/pipette/pressure", q)
        .unwrap();
    let jc = rec
        .add_topic::<JointState>("/fig4/piezo/position", q)
        .unwrap();
    // The scene of push_cantilever.yaml: piezo_sign -1, so the position is
    // the piezo's travel towards the cantilever itself.
    let params = Params {
        piezo_sign: -1.0,
        series_stiffness: 7.1e-3,
        ..scene()
    };
    rec.metadata(
        SCENE_METADATA,
        [(
            SCENE_PARAMS_KEY.to_string(),
            params.to_yaml("bfp_force_node"),
        )]
        .into(),
    )
    .unwrap();
    let stamp = |i: u64| Time {
        sec: 100 + (i / 1000) as i32,
        nanosec: (i % 1000) as u32 * 1_000_000,
    };
    let mut i = 0u64;
    for c in &curves {
        let p = FluidPressure {
            header: Header::new(stamp(i), "pipette"),
            fluid_pressure: c.pressure,
            variance: 0.0,
        };
        rec.record(pc, 1000 + i, 0, &p).unwrap();
        let there = c.piezo.iter().zip(&c.deflection);
        let back = c.piezo.iter().zip(&c.deflection).rev().skip(1);
        for (&x, &d) in there.chain(back) {
            let j = JointState {
                header: Header::new(stamp(i), "piezo"),
                name: vec!["piezo".into(), "deflection".into()],
                position: vec![x, d],
                velocity: vec![],
                effort: vec![],
            };
            let log = if (1..=40).contains(&i) {
                1_000_000 + i
            } else {
                1000 + i
            };
            rec.record(jc, log, 0, &j).unwrap();
            i += 1;
        }
    }
    rec.finish().unwrap();

    // The scene from the recording itself (no --params).
    let v = fit_json(&["fit-stiffness", path.to_str().unwrap(), "--json"]);
    let got = v["series_stiffness"].as_f64().unwrap();
    assert!((got / k - 1.0).abs() < 0.01, "k {got}");
    let fitted = v["curves"].as_array().unwrap();
    assert_eq!(fitted.len(), 9, "{v}");
    for ((f, want), c) in fitted.iter().zip(&contacts).zip(&curves) {
        assert!(
            (f["piezo_contact"].as_f64().unwrap() - want).abs() < 3e-9,
            "{f}"
        );
        assert_eq!(f["pressure"].as_f64().unwrap(), c.pressure);
        // The approach, not the retraction (less the first sample where the
        // piezo jumped down to this curve's start: a retraction until it
        // advances by more than 2 nm).
        let n = f["points"].as_u64().unwrap() as usize;
        assert!(
            n + 1 >= c.piezo.len() && n <= c.piezo.len(),
            "{f}: {}",
            c.piezo.len()
        );
    }

    // A deflection joint that is not there: one line, naming it.
    let o = run(&[
        "fit-stiffness",
        path.to_str().unwrap(),
        "--deflection-joint",
        "tip",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("\"tip\"") && e.trim_end().lines().count() == 1,
        "{e}"
    );
}
