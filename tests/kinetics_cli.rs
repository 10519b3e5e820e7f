//! `bfp kinetics` end to end: event files (JSON and CSV as `bfp analyze
//! --events` writes them), folders, `--jobs` and bad input (recordings:
//! tests/analyze_batch.rs).

use std::path::{Path, PathBuf};
use std::process::Command;

use bfp_force::noise::Noise;

const KT: f64 = 1.380_649e-23 * 298.15;
const PN: f64 = 1e-12;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bfp-kinetics-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bfp(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bfp"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Rows in the columns of `bfp analyze --events` (NaN where not applicable).
fn synthetic(seed: u64) -> Vec<serde_json::Value> {
    let mut rng = Noise::new(seed);
    let (x, k0) = (0.5e-9, 0.1);
    let mut rows = Vec::new();
    let row = |cycle: usize, bond: bool, f: f64, r: f64, fc: f64, life: f64, t: f64| {
        let n = |v: f64| {
            if v.is_finite() {
                serde_json::json!(v)
            } else {
                serde_json::Value::Null
            }
        };
        serde_json::json!({
            "stamp": cycle as f64, "cycle": cycle, "contact_start": cycle as f64 - 0.5,
            "contact_end": cycle as f64 - 0.5 + t, "contact_duration": t,
            "compressive_force": -20e-12, "compressive_force_error": 1e-15,
            "contact_radius": 0.75e-6, "bond": bond, "rupture_stamp": n(f64::NAN),
            "rupture_force": n(f), "rupture_force_error": n(if f.is_finite() { 1e-15 } else { f64::NAN }),
            "loading_rate": n(r), "loading_rate_error": n(f64::NAN), "clamp_force": n(fc),
            "clamp_force_error": n(f64::NAN), "lifetime": n(life), "noise": 1e-12,
            "baseline": 0.0, "samples": 100, "invalid_samples": 0,
        })
    };
    for i in 0..150 {
        let r = 300.0 * PN * (0.6 * rng.gaussian()).exp();
        let u = rng.uniform();
        let f = (1.0 + (-u.ln()) * x * r / (k0 * KT)).ln() * KT / x;
        let t = [0.2, 0.5, 1.0, 2.0][i % 4];
        rows.push(row(rows.len() + 1, true, f, r, f64::NAN, f64::NAN, t));
        if i % 2 == 0 {
            rows.push(row(
                rows.len() + 1,
                false,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                f64::NAN,
                t / 2.0,
            ));
        }
    }
    while rows.len() < 330 {
        let fc = (5.0 + 30.0 * rng.uniform()) * PN;
        let k = (fc * 0.3e-9 / KT).exp();
        let life = -rng.uniform().ln() / k;
        if life >= 0.02 {
            rows.push(row(rows.len() + 1, true, fc, 1e-9, fc, life, 0.5));
        }
    }
    rows
}

fn write_json(path: &Path, rows: &[serde_json::Value]) {
    std::fs::write(path, serde_json::to_string_pretty(rows).unwrap()).unwrap();
}

fn write_csv(path: &Path, rows: &[serde_json::Value]) {
    let cols = bfp_force::ros::events::EVENT_COLUMNS;
    let mut s = cols.join(",");
    s.push('\n');
    for r in rows {
        let fields: Vec<String> = cols
            .iter()
            .map(|c| match &r[*c] {
                serde_json::Value::Null => String::new(),
                serde_json::Value::Number(n) => format!("{:e}", n.as_f64().unwrap()),
                v => v.to_string(),
            })
            .collect();
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn parse(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

#[test]
fn json_and_csv_event_files_give_the_same_fits_whatever_the_thread_count() {
    let d = dir("files");
    let rows = synthetic(21);
    let (json, csv) = (d.join("events.json"), d.join("events.csv"));
    write_json(&json, &rows);
    write_csv(&csv, &rows);
    let (rc, a, err) = bfp(&["kinetics", json.to_str().unwrap(), "--json", "--jobs", "1"]);
    assert_eq!(rc, 0, "{err}");
    let a = parse(&a);
    let (rc, b, err) = bfp(&["kinetics", csv.to_str().unwrap(), "--json", "--jobs", "2"]);
    assert_eq!(rc, 0, "{err}");
    let b = parse(&b);
    for part in ["dfs", "clamp", "adhesion", "temperature"] {
        assert_eq!(a[part], b[part], "{part}");
    }
    assert_eq!(a["dfs"]["n"], 150);
    assert_eq!(a["clamp"]["n"], 105);
    assert_eq!(a["clamp"]["min_lifetime"], 0.02);
    assert_eq!(a["temperature"], 298.15);
    // `best` is the lowest AIC (on Bell data the DHS models, which hold
    // Bell as their barrier -> infinity limit, may fit as well or slightly
    // better: here dhs_linear_cubic by 0.4).
    let aic = |m: &str| a["dfs"][m]["aic"].as_f64().unwrap();
    let lowest = ["bell", "dhs_cusp", "dhs_linear_cubic"]
        .into_iter()
        .min_by(|p, q| aic(p).total_cmp(&aic(q)))
        .unwrap();
    assert_eq!(a["dfs"]["best"], lowest);
    assert!(aic("bell") - aic(lowest) < 2.0, "{}", a["dfs"]);
    assert!(a["dfs"]["dhs_linear_cubic"]["barrier_ci95"][1].is_null());
    assert_eq!(a["clamp"]["best"], "slip");
    let x = a["dfs"]["bell"]["x_beta"].as_f64().unwrap();
    let ci = a["dfs"]["bell"]["x_beta_ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() < x && x < ci[1].as_f64().unwrap());
    assert!((x / 0.5e-9 - 1.0).abs() < 0.3, "{x}");
    // --jobs 1 and 2 on the same file: the same bytes.
    let (_, one, _) = bfp(&["kinetics", json.to_str().unwrap(), "--json", "--jobs", "1"]);
    let (_, two, _) = bfp(&["kinetics", json.to_str().unwrap(), "--json", "--jobs", "2"]);
    assert_eq!(one, two);
    // The table and the figure.
    let svg = d.join("kinetics.svg");
    let (rc, table, err) = bfp(&[
        "kinetics",
        json.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(
        table.contains("bell") && table.contains("profile likelihood"),
        "{table}"
    );
    assert!(std::fs::metadata(&svg).unwrap().len() > 20_000);
    // A wider window given for an event file is said and used.
    let (rc, w, _) = bfp(&[
        "kinetics",
        json.to_str().unwrap(),
        "--json",
        "--min-lifetime",
        "0.05",
    ]);
    assert_eq!(rc, 0);
    let w = parse(&w);
    assert_eq!(w["clamp"]["min_lifetime"], 0.05);
    assert!(w["clamp"]["n"].as_u64().unwrap() < 105);
    assert!(w["excluded"].as_array().unwrap().iter().any(|x| x["reason"]
        .as_str()
        .unwrap()
        .contains("below the observable window")));
}

#[test]
fn a_folder_pools_its_files_and_every_excluded_event_names_its_recording() {
    let d = dir("folder");
    let mut rows = synthetic(22);
    rows[0]["loading_rate"] = serde_json::json!(-3e-10);
    write_json(&d.join("a.json"), &rows);
    write_csv(&d.join("b.csv"), &synthetic(23));
    std::fs::write(d.join("notes.txt"), "not an input").unwrap();
    let (rc, out, err) = bfp(&["kinetics", d.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    assert_eq!(j["inputs"].as_array().unwrap().len(), 2);
    assert_eq!(j["events"], 660);
    assert_eq!(j["dfs"]["n"], 299);
    let x = &j["excluded"][0];
    assert_eq!(x["cycle"], 1);
    assert!(x["recording"].as_str().unwrap().ends_with("a.json"), "{x}");
    assert!(
        x["reason"].as_str().unwrap().contains("loading rate"),
        "{x}"
    );
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let d = dir("bad");
    let empty = d.join("empty.json");
    std::fs::write(&empty, "[]").unwrap();
    let (rc, out, err) = bfp(&["kinetics", empty.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 2);
    assert!(err.contains("no events"), "{err}");
    assert_eq!(err.trim().lines().count(), 1);
    assert!(parse(&out)["error"].as_str().unwrap().contains("no events"));
    let missing = d.join("missing.json");
    let (rc, _, err) = bfp(&["kinetics", missing.to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(err.contains("no such file"), "{err}");
    let broken = d.join("broken.json");
    std::fs::write(&broken, r#"[{"bond": true}]"#).unwrap();
    let (rc, _, err) = bfp(&["kinetics", broken.to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(
        err.contains("no analysis has the columns") && err.contains("rupture_force"),
        "{err}"
    );
    let (rc, _, err) = bfp(&["kinetics", empty.to_str().unwrap(), "--temperature", "-3"]);
    assert_eq!(rc, 2, "{err}");
}
