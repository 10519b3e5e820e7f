//! `bfp kinetics` end to end: event files (JSON and CSV as `bfp analyze
//! --events` writes them), folders, `--jobs` and bad input (recordings:
//! tests/analyze_batch.rs).

use std::path::{Path, PathBuf};

use bfp_force::noise::Noise;

mod common;
use common::{bfp, event_json, parse_json as parse, write_events_json as write_json};

const KT: f64 = 1.380_649e-23 * 298.15;
const PN: f64 = 1e-12;

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("kinetics", name)
}

/// Rows in the columns of `bfp analyze --events` (NaN where not
/// applicable), contact radius 0.75 um, the detector's window 0.02 s.
fn synthetic(seed: u64) -> Vec<serde_json::Value> {
    let mut rng = Noise::new(seed);
    let (x, k0) = (0.5e-9, 0.1);
    let mut rows = Vec::new();
    let row = |cycle: usize, bond: bool, f: f64, r: f64, fc: f64, life: f64, t: f64| {
        let mut row = event_json(cycle, bond, f, r, fc, life, t);
        row["contact_radius"] = serde_json::json!(0.75e-6);
        row["min_lifetime"] = serde_json::json!(0.02);
        row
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

// ---- Lab files: the reader and the window ----------------------------------

/// Slip-bond lifetimes (k_off, x_beta) by inverse transform, `per_force` at
/// each clamp force (pN): (force in pN, lifetime in s), no window.
fn slip_lifetimes(seed: u64, forces_pn: &[f64], per_force: usize) -> Vec<(f64, f64)> {
    let mut rng = Noise::new(seed);
    let (k_off, x) = (0.5, 0.4e-9);
    let mut out = Vec::new();
    for &f in forces_pn {
        let k = k_off * (f * PN * x / KT).exp();
        for _ in 0..per_force {
            out.push((f, -rng.uniform().ln() / k));
        }
    }
    out
}

/// A lab's file as a spreadsheet writes it: a byte-order mark, CRLF, the
/// header "F,t", forces in pN.
fn write_lab(path: &Path, rows: &[(f64, f64)]) {
    let mut s = String::from("\u{feff}F,t\r\n");
    for (f, t) in rows {
        s.push_str(&format!("{f},{t}\r\n"));
    }
    std::fs::write(path, s).unwrap();
}

/// The same lifetimes in bfp's own JSON (SI, every detector column).
fn bfp_rows(rows: &[(f64, f64)]) -> Vec<serde_json::Value> {
    rows.iter()
        .enumerate()
        .map(|(i, (f, t))| {
            serde_json::json!({
                "stamp": i as f64, "cycle": i + 1, "contact_start": i as f64 - 0.5,
                "contact_end": i as f64, "contact_duration": null, "contact_radius": null,
                "bond": true, "rupture_stamp": null, "rupture_force": f * PN,
                "loading_rate": null, "clamp_force": f * PN, "lifetime": t,
                "samples": 100, "invalid_samples": 0,
            })
        })
        .collect()
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn a_lab_file_of_a_slip_bond_gives_the_fit_of_the_same_events_in_bfps_own_format() {
    let d = dir("lab");
    let clamped = slip_lifetimes(31, &[5.0, 10.0, 15.0, 20.0], 40);
    let zero = slip_lifetimes(32, &[0.0], 60);
    let (lab, lab0) = (d.join("slip.csv"), d.join("zero.csv"));
    write_lab(&lab, &clamped);
    write_lab(&lab0, &zero);
    let all: Vec<(f64, f64)> = clamped.iter().chain(&zero).copied().collect();
    let own = d.join("own.json");
    write_json(&own, &bfp_rows(&all));
    let (rc, a, err) = bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        lab0.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let a = parse(&a);
    // bfp's own file is given the window a lab's file gets (none): only the
    // format differs.
    let (rc, b, err) = bfp(&[
        "kinetics",
        own.to_str().unwrap(),
        "--min-lifetime",
        "0",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let b = parse(&b);
    assert_eq!(a["clamp"]["n"], 220);
    assert_eq!(a["clamp"]["min_lifetime"], 0.0);
    // The same numbers to the last digit: a force in pN read back and scaled
    // is the same double as the force written in N.
    for key in ["k_off", "x_beta", "log_likelihood"] {
        assert_eq!(
            a["clamp"]["slip"][key], b["clamp"]["slip"][key],
            "{key}: {} vs {}",
            a["clamp"]["slip"], b["clamp"]["slip"]
        );
    }
    assert_eq!(
        a["clamp"]["slip"]["k_off_ci95"],
        b["clamp"]["slip"]["k_off_ci95"]
    );
    assert_eq!(
        a["clamp"]["slip"]["x_beta_ci95"],
        b["clamp"]["slip"]["x_beta_ci95"]
    );
    // And the truth (k_off 0.5 /s, x_beta 0.4 nm) inside the intervals.
    let inside = |m: &serde_json::Value, k: &str, truth: f64| {
        let ci = m[format!("{k}_ci95")].as_array().unwrap().clone();
        number(&ci[0]) < truth && truth < number(&ci[1])
    };
    assert!(inside(&a["clamp"]["slip"], "k_off", 0.5), "{}", a["clamp"]);
    assert!(
        inside(&a["clamp"]["slip"], "x_beta", 0.4e-9),
        "{}",
        a["clamp"]
    );
    // The zero-force file alone: without a window the slip MLE of k_off at
    // one force is n / sum(t) in closed form.
    let (rc, z, err) = bfp(&[
        "kinetics",
        lab0.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let z = parse(&z);
    let closed = zero.len() as f64 / zero.iter().map(|(_, t)| t).sum::<f64>();
    let k = number(&z["clamp"]["slip"]["k_off"]);
    assert!(
        (k / closed - 1.0).abs() < 1e-6,
        "{k} vs n/sum(t) = {closed}"
    );
}

/// Mixed events (ramps, clamps, cycles without a bond), SI:
/// (bond, rupture force, loading rate, clamp force, lifetime, contact
/// duration, contact radius).
type Row = (bool, f64, f64, f64, f64, f64, f64);

fn mixed(seed: u64) -> Vec<Row> {
    let mut rng = Noise::new(seed);
    let nan = f64::NAN;
    let mut rows = Vec::new();
    for i in 0..240 {
        let t_c: f64 = [0.2, 0.5, 1.0, 2.0][i % 4];
        let radius = 0.5e-6 * (1.0 + 0.1 * rng.gaussian());
        let p = 1.0 - (-std::f64::consts::PI * radius * radius * 2e12 * (1.0 - (-t_c).exp())).exp();
        if rng.uniform() >= p {
            rows.push((false, nan, nan, nan, nan, t_c, radius));
        } else if i % 3 == 0 {
            let fc = (5.0 + 30.0 * rng.uniform()) * PN;
            let k = 0.3 * (fc * 0.3e-9 / KT).exp();
            rows.push((true, fc, nan, fc, -rng.uniform().ln() / k, t_c, radius));
        } else {
            let (x, k0) = (0.5e-9, 0.1);
            let r = 300.0 * PN * (0.5 * rng.gaussian()).exp();
            let f = (1.0 + (-rng.uniform().ln()) * x * r / (k0 * KT)).ln() * KT / x;
            rows.push((true, f, r, nan, nan, t_c, radius));
        }
    }
    rows
}

/// How a file is written: `headers` for bond, rupture_force,
/// loading_rate, clamp_force, lifetime, contact_duration, contact_radius,
/// each value divided by its `scales` entry; `yes_no` the words for a bond
/// and none.
struct Dialect<'a> {
    headers: [&'a str; 7],
    scales: [f64; 7],
    sep: &'a str,
    eol: &'a str,
    bom: bool,
    yes_no: (&'a str, &'a str),
}

fn write_dialect(path: &Path, rows: &[Row], w: Dialect) {
    let Dialect {
        headers,
        scales,
        sep,
        eol,
        bom,
        yes_no,
    } = w;
    let mut s = String::new();
    if bom {
        s.push('\u{feff}');
    }
    s.push_str(&headers.join(sep));
    s.push_str(eol);
    for r in rows {
        let v = [r.1, r.2, r.3, r.4, r.5, r.6];
        let mut fields = vec![if r.0 { yes_no.0 } else { yes_no.1 }.to_string()];
        for (x, scale) in v.iter().zip(&scales[1..]) {
            fields.push(if x.is_finite() {
                format!("{}", x / scale)
            } else {
                String::new()
            });
        }
        s.push_str(&fields.join(sep));
        s.push_str(eol);
    }
    std::fs::write(path, s).unwrap();
}

/// The numbers a fit is judged by: every model's parameters and counts.
fn fitted(j: &serde_json::Value) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (part, model, keys) in [
        ("dfs", "bell", &["x_beta", "k_off", "n"][..]),
        ("clamp", "slip", &["k_off", "x_beta", "n"][..]),
        ("adhesion", "fit", &["m_k", "k_off", "n"][..]),
    ] {
        for k in keys {
            out.push((format!("{part}.{model}.{k}"), number(&j[part][model][*k])));
        }
    }
    out
}

#[test]
fn the_reader_takes_every_dialect_a_lab_writes_and_gives_the_same_events() {
    let d = dir("dialects");
    let rows = mixed(41);
    let si = [1.0; 7];
    let names = [
        "bond",
        "rupture_force",
        "loading_rate",
        "clamp_force",
        "lifetime",
        "contact_duration",
        "contact_radius",
    ];
    let reference = d.join("reference.csv");
    write_dialect(
        &reference,
        &rows,
        Dialect {
            headers: names,
            scales: si,
            sep: ",",
            eol: "\n",
            bom: false,
            yes_no: ("true", "false"),
        },
    );
    let run = |path: &Path, extra: &[&str]| {
        let mut args = vec!["kinetics", path.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        let (rc, out, err) = bfp(&args);
        assert_eq!(rc, 0, "{}: {err}", path.display());
        parse(&out)
    };
    let want = fitted(&run(&reference, &[]));
    let same = |j: &serde_json::Value, what: &str| {
        for ((k, a), (_, b)) in want.iter().zip(fitted(j)) {
            assert!(
                (a - b).abs() <= 1e-6 * a.abs(),
                "{what}: {k} {b} vs {a} in bfp's names and SI"
            );
        }
    };
    // A spreadsheet's export: byte-order mark, CRLF, `;`, headers in capitals,
    // TRUE/FALSE.
    let upper = names.map(|n| n.to_uppercase());
    let upper: [&str; 7] = std::array::from_fn(|i| upper[i].as_str());
    let p = d.join("excel.csv");
    write_dialect(
        &p,
        &rows,
        Dialect {
            headers: upper,
            scales: si,
            sep: ";",
            eol: "\r\n",
            bom: true,
            yes_no: ("TRUE", "FALSE"),
        },
    );
    same(&run(&p, &[]), "BOM, CRLF, ;, TRUE/FALSE");
    // Tab separated, units in the headers in every form understood, yes/no.
    let headers = [
        "Bond",
        "Rupture Force [pN]",
        "loading_rate (pN/s)",
        "clamp-force_pN",
        "lifetime_ms",
        "Contact duration (ms)",
        "contact_radius [um]",
    ];
    let scales = [1.0, PN, PN, PN, 1e-3, 1e-3, 1e-6];
    let p = d.join("units.csv");
    write_dialect(
        &p,
        &rows,
        Dialect {
            headers,
            scales,
            sep: "\t",
            eol: "\n",
            bom: false,
            yes_no: ("yes", "No"),
        },
    );
    same(&run(&p, &[]), "tab, header units, yes/no");
    // A lab's own names, mapped with --column, units with --unit, 1/0.
    let headers = ["B", "F", "r", "Fc", "tau", "tc", "R"];
    let p = d.join("mapped.csv");
    let scales = [1.0, PN, PN, PN, 1e-3, 1e-3, 1e-9];
    write_dialect(
        &p,
        &rows,
        Dialect {
            headers,
            scales,
            sep: ",",
            eol: "\r\n",
            bom: false,
            yes_no: ("1", "0"),
        },
    );
    let args_ms: Vec<String> = [
        "bond=B",
        "rupture_force=F",
        "loading_rate=r",
        "clamp_force=Fc",
        "lifetime=tau",
        "contact_duration=tc",
        "contact_radius=R",
    ]
    .iter()
    .flat_map(|c| ["--column".to_string(), c.to_string()])
    .chain(
        ["force=pN", "rate=pN/s", "time=ms", "length=nm"]
            .iter()
            .flat_map(|u| ["--unit".to_string(), u.to_string()]),
    )
    .collect();
    let args_ms: Vec<&str> = args_ms.iter().map(String::as_str).collect();
    same(&run(&p, &args_ms), "--column, --unit, 1/0");
    // A header's own unit wins over --unit (which is for headers without).
    let p = d.join("units.csv");
    same(
        &run(&p, &["--unit", "force=N", "--unit", "time=s"]),
        "header units over --unit",
    );
}

#[test]
fn only_the_columns_an_analysis_needs_and_a_file_without_them_is_one_line() {
    let d = dir("needs");
    let life = d.join("life.csv");
    // A lifetime-only file in bfp's names with the units in the header:
    // no --column needed; bond is implied by the lifetime.
    let rows = slip_lifetimes(51, &[5.0, 15.0], 30);
    let mut s = String::from("clamp_force [pN],lifetime [s]\n");
    for (f, t) in &rows {
        s.push_str(&format!("{f},{t}\n"));
    }
    std::fs::write(&life, s).unwrap();
    let (rc, out, err) = bfp(&["kinetics", life.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    assert_eq!(j["clamp"]["n"], 60);
    assert_eq!(j["dfs"]["n"], 0);
    // An "F,t" file without --column: exit 2, one line naming every column
    // missing and the --column to give.
    let lab = d.join("lab.csv");
    write_lab(&lab, &rows);
    let (rc, out, err) = bfp(&["kinetics", lab.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 2);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    for name in [
        "clamp_force",
        "lifetime",
        "rupture_force",
        "loading_rate",
        "contact_duration",
        "bond",
        "contact_radius",
        "--column clamp_force=F --column lifetime=t",
    ] {
        assert!(err.contains(name), "{name} not in {err}");
    }
    assert!(parse(&out)["error"].as_str().unwrap().contains("--column"));
    // A header's unit of the wrong kind, and a unit bfp does not know.
    let (rc, _, err) = bfp(&[
        "kinetics",
        life.to_str().unwrap(),
        "--column",
        "clamp_force=lifetime [s]",
        "--column",
        "lifetime=clamp_force [pN]",
    ]);
    assert_eq!(rc, 2);
    assert!(err.contains("not a force unit"), "{err}");
    let (rc, _, err) = bfp(&["kinetics", life.to_str().unwrap(), "--unit", "force=kg"]);
    assert_eq!(rc, 2);
    assert!(err.contains("--unit") && err.contains("pN"), "{err}");
    let (rc, _, err) = bfp(&["kinetics", life.to_str().unwrap(), "--column", "force=F"]);
    assert_eq!(rc, 2);
    assert!(err.contains("not one of"), "{err}");
}

#[test]
fn a_stray_file_in_a_folder_is_skipped_with_a_note_and_named_alone_is_an_error() {
    let d = dir("stray");
    let rows = slip_lifetimes(61, &[5.0, 15.0], 30);
    let mut s = String::from("Clamp Force [pN];Lifetime (s)\r\n");
    for (f, t) in &rows {
        s.push_str(&format!("{f};{t}\r\n"));
    }
    std::fs::write(d.join("a-lifetimes.csv"), s).unwrap();
    std::fs::write(d.join("b-summary.csv"), "sample,comment\n1,fine\n").unwrap();
    std::fs::write(d.join("c-settings.json"), r#"{"gain": 2}"#).unwrap();
    let (rc, out, err) = bfp(&["kinetics", d.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    assert_eq!(j["clamp"]["n"], 60);
    assert_eq!(j["inputs"].as_array().unwrap().len(), 1);
    let skipped = j["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 2, "{skipped:?}");
    for (x, name) in skipped.iter().zip(["b-summary.csv", "c-settings.json"]) {
        assert!(x["file"].as_str().unwrap().ends_with(name), "{x}");
        assert!(
            err.contains(&format!("skipped {}", d.join(name).display())),
            "{err}"
        );
    }
    let (rc, _, err) = bfp(&["kinetics", d.join("b-summary.csv").to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(err.contains("no analysis has the columns"), "{err}");
}

#[test]
fn each_input_gets_its_window_and_says_why() {
    let d = dir("window");
    let rows = slip_lifetimes(71, &[5.0, 10.0, 15.0, 20.0], 30);
    let lab = d.join("lab.csv");
    write_lab(&lab, &rows);
    // bfp's own file holds only what its detector could see (>= 0.02 s).
    let seen: Vec<(f64, f64)> = rows.iter().copied().filter(|r| r.1 >= 0.02).collect();
    let own = d.join("own.json");
    write_json(&own, &bfp_rows(&seen));
    let map = [
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
    ];
    let run = |files: &[&Path], extra: &[&str]| {
        let mut args: Vec<&str> = vec!["kinetics", "--json"];
        args.extend(files.iter().map(|f| f.to_str().unwrap()));
        args.extend_from_slice(&map);
        args.extend_from_slice(extra);
        let (rc, out, err) = bfp(&args);
        assert_eq!(rc, 0, "{err}");
        parse(&out)
    };
    let j = run(&[&lab], &[]);
    assert_eq!(j["clamp"]["min_lifetime"], 0.0);
    assert_eq!(j["clamp"]["n"], 120);
    assert_eq!(j["inputs"][0]["min_lifetime"], 0.0);
    assert!(
        j["inputs"][0]["window"]
            .as_str()
            .unwrap()
            .contains("no window"),
        "{}",
        j["inputs"]
    );
    let j = run(&[&own], &[]);
    assert_eq!(j["clamp"]["min_lifetime"], 0.02);
    assert_eq!(j["clamp"]["n"], seen.len());
    assert!(j["inputs"][0]["window"]
        .as_str()
        .unwrap()
        .contains("bfp analyze --events"));
    // bfp analyze --events now writes the window it found the events with
    // as a last column: that is the file's window.
    let stated = d.join("stated.json");
    let mut with_window = bfp_rows(&seen);
    for r in &mut with_window {
        r["min_lifetime"] = serde_json::json!(0.03);
    }
    write_json(&stated, &with_window);
    let j = run(&[&stated], &[]);
    assert_eq!(j["clamp"]["min_lifetime"], 0.03);
    assert_eq!(j["clamp"]["n"], seen.iter().filter(|r| r.1 >= 0.03).count());
    assert!(j["inputs"][0]["window"]
        .as_str()
        .unwrap()
        .contains("min_lifetime column"));
    // Pooled, each keeps its own; the clamp part lists both.
    let j = run(&[&lab, &own], &[]);
    assert_eq!(j["clamp"]["min_lifetime"], serde_json::json!([0.0, 0.02]));
    assert_eq!(j["inputs"][0]["min_lifetime"], 0.0);
    assert_eq!(j["inputs"][1]["min_lifetime"], 0.02);
    // --min-lifetime overrides both.
    let j = run(&[&lab, &own], &["--min-lifetime", "0.05"]);
    assert_eq!(j["clamp"]["min_lifetime"], 0.05);
    let above = rows.iter().chain(&seen).filter(|r| r.1 >= 0.05).count();
    assert_eq!(j["clamp"]["n"], above);
    for i in 0..2 {
        assert_eq!(j["inputs"][i]["window"], "--min-lifetime");
    }
    // A file with its own min_lifetime column: each event its own window.
    let p = d.join("windows.csv");
    let mut s = String::from("F [pN],t [s],min_lifetime [ms]\n");
    for (i, (f, t)) in rows.iter().enumerate() {
        let w = if i % 2 == 0 { "10" } else { "" };
        s.push_str(&format!("{f},{t},{w}\n"));
    }
    std::fs::write(&p, s).unwrap();
    let j = run(&[&p], &[]);
    assert_eq!(j["clamp"]["min_lifetime"], serde_json::json!([0.0, 0.01]));
    assert!(j["inputs"][0]["window"]
        .as_str()
        .unwrap()
        .contains("min_lifetime column"));
    // The table says it too.
    let (rc, table, err) = bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        own.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(
        table.contains("window t_min 0 s for 1 input(s): not a bfp analyze --events file"),
        "{table}"
    );
    assert!(
        table.contains("window t_min 0.02000 s for 1 input(s): a bfp analyze --events file"),
        "{table}"
    );
}

#[test]
fn the_window_scan_refits_every_model_from_no_window_to_the_median_lifetime() {
    let d = dir("scan");
    let rows = slip_lifetimes(81, &[0.0, 5.0, 10.0, 15.0, 20.0], 30);
    let lab = d.join("lab.csv");
    write_lab(&lab, &rows);
    let svg = d.join("scan.svg");
    let (rc, out, err) = bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
        "--window-scan",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    let scan = j["clamp"]["window_scan"].as_array().unwrap();
    let mut t: Vec<f64> = rows.iter().map(|r| r.1).collect();
    t.sort_by(f64::total_cmp);
    let median = 0.5 * (t[t.len() / 2 - 1] + t[t.len() / 2]);
    assert_eq!(scan.len(), 11);
    assert_eq!(number(&scan[0]["min_lifetime"]), 0.0);
    assert!((number(&scan[10]["min_lifetime"]) / median - 1.0).abs() < 1e-12);
    let mut last = usize::MAX;
    for row in scan {
        let t_min = number(&row["min_lifetime"]);
        let n = row["n"].as_u64().unwrap() as usize;
        assert_eq!(n, t.iter().filter(|&&x| x >= t_min).count(), "{row}");
        assert!(n <= last);
        last = n;
        let aic = |m: &str| number(&row[m]["aic"]);
        let best = ["slip", "catch_slip", "two_state"]
            .into_iter()
            .min_by(|a, b| aic(a).total_cmp(&aic(b)))
            .unwrap();
        assert_eq!(row["best"], best, "{row}");
        for k in ["k_catch", "x_catch", "k_slip", "x_slip"] {
            assert!(row["catch_slip"][k].is_number(), "{row}");
        }
        for k in ["k10", "x10", "k20", "x20", "k12", "x12", "k21", "x21"] {
            assert!(row["two_state"][k].is_number(), "{row}");
        }
        // The two-state chain holds the slip bond (no transitions, one
        // state): its maximum is at least slip's, or the search failed.
        let lnl = |m: &str| number(&row[m]["log_likelihood"]);
        assert!(lnl("two_state") >= lnl("slip") - 0.05, "{row}");
    }
    // The full two-state fit is a start of the scan's first row, whose
    // data it is: the row is at least as high.
    assert!(
        number(&scan[0]["two_state"]["log_likelihood"])
            >= number(&j["clamp"]["two_state"]["log_likelihood"]) - 1e-9
    );
    assert!(last < rows.len());
    // At t_min = 0 the scan is the plain fit.
    for model in ["slip", "catch_slip"] {
        for (k, v) in scan[0][model].as_object().unwrap() {
            assert_eq!(*v, j["clamp"][model][k], "{model}.{k}");
        }
    }
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("t_min [s]") && text.contains("distance [nm]"));
    assert!(!text.contains("NaN"));
    // Without --window-scan there is no scan.
    let (_, out, _) = bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--json",
    ]);
    assert!(parse(&out)["clamp"].get("window_scan").is_none());
}

#[test]
fn the_window_scan_at_one_force_is_the_closed_form_of_each_window() {
    // At one force the slip MLE in a window [t_min, inf) is
    // k = n / sum(t - t_min) over the lifetimes >= t_min (memorylessness).
    let d = dir("scan-closed");
    let rows = slip_lifetimes(91, &[0.0], 80);
    let lab = d.join("zero.csv");
    write_lab(&lab, &rows);
    let (rc, out, err) = bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--window-scan",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    for row in j["clamp"]["window_scan"].as_array().unwrap() {
        let t_min = number(&row["min_lifetime"]);
        let seen: Vec<f64> = rows.iter().map(|r| r.1).filter(|&t| t >= t_min).collect();
        let closed = seen.len() as f64 / seen.iter().map(|t| t - t_min).sum::<f64>();
        let k = number(&row["slip"]["k_off"]);
        assert!(
            (k / closed - 1.0).abs() < 1e-6,
            "t_min {t_min}: {k} vs {closed}"
        );
    }
}

#[test]
fn a_contact_area_for_every_cycle_stands_for_a_radius_column() {
    let d = dir("area");
    let mut rng = Noise::new(101);
    let area_um2: f64 = 0.8;
    let radius_um = (area_um2 / std::f64::consts::PI).sqrt();
    let (mut with_radius, mut without) = (
        String::from("contact_duration,bond,contact_radius [um]\n"),
        String::from("Contact Duration [s];Bond\n"),
    );
    for i in 0..200 {
        let t_c: f64 = [0.1, 0.3, 1.0, 3.0][i % 4];
        let p = 1.0 - (-area_um2 * 1.5 * (1.0 - (-0.8 * t_c).exp())).exp();
        let bond = rng.uniform() < p;
        with_radius.push_str(&format!("{t_c},{bond},{radius_um}\n"));
        without.push_str(&format!("{t_c};{}\n", if bond { "Yes" } else { "No" }));
    }
    let (a, b) = (d.join("radius.csv"), d.join("area.csv"));
    std::fs::write(&a, with_radius).unwrap();
    std::fs::write(&b, without).unwrap();
    let (rc, x, err) = bfp(&["kinetics", a.to_str().unwrap(), "--json"]);
    assert_eq!(rc, 0, "{err}");
    let (rc, y, err) = bfp(&[
        "kinetics",
        b.to_str().unwrap(),
        "--contact-area",
        "0.8",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let (x, y) = (parse(&x), parse(&y));
    assert_eq!(x["adhesion"]["n"], 200);
    for k in ["m_k", "k_off"] {
        let (p, q) = (
            number(&x["adhesion"]["fit"][k]),
            number(&y["adhesion"]["fit"][k]),
        );
        assert!((p / q - 1.0).abs() < 1e-9, "{k}: {p} vs {q}");
    }
    let (rc, _, err) = bfp(&["kinetics", b.to_str().unwrap()]);
    assert_eq!(rc, 2);
    assert!(err.contains("contact_radius (or --contact-area)"), "{err}");
}

#[test]
fn the_table_reads_as_a_person_expects() {
    let d = dir("table");
    let map = [
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
    ];
    // Lifetimes that grow with force, 1e10 s at 5 pN: the slip fit's
    // x_beta sits at its bound 0, k_off is about 1e-10 1/s.
    let mut rng = Noise::new(3);
    let rows: Vec<(f64, f64)> = (0..60)
        .map(|i| {
            let f = [5.0, 10.0, 15.0][i % 3];
            (f, -rng.uniform().ln() * 1e10 * f / 5.0)
        })
        .collect();
    let p = d.join("slow.csv");
    write_lab(&p, &rows);
    let mut args = vec!["kinetics", p.to_str().unwrap()];
    args.extend_from_slice(&map);
    let (rc, table, err) = bfp(&args);
    assert_eq!(rc, 0, "{err}");
    // Parts without data are one line each; no empty window list.
    assert!(
        table.contains("rupture-force spectrum: no ramp ruptures"),
        "{table}"
    );
    assert!(table.contains("adhesion frequency: no contact cycles with a duration"));
    assert!(
        !table.contains("[]") && !table.contains("0.0000 "),
        "{table}"
    );
    let slip = table
        .lines()
        .find(|l| l.trim_start().starts_with("slip "))
        .unwrap();
    // k_off in engineering notation, not 0.0000; x_beta at its bound said.
    assert!(slip.contains("k_off ") && slip.contains("e-12 ["), "{slip}");
    assert!(slip.contains("(density in 1/s)"), "{slip}");
    assert!(
        table.contains("at the search range's bound: x_beta"),
        "{table}"
    );
    args.push("--json");
    let (_, out, _) = bfp(&args);
    let j = parse(&out);
    assert_eq!(
        j["clamp"]["slip"]["at_bound"],
        serde_json::json!(["x_beta"])
    );
    let k = number(&j["clamp"]["slip"]["k_off"]);
    assert!(k > 1e-11 && k < 1e-9, "{k}");
    assert_eq!(j["dfs"]["n"], 0);
    // Lifetimes below a window are counted by reason, in one line.
    let short = slip_lifetimes(5, &[10.0, 20.0], 40);
    let p = d.join("short.csv");
    write_lab(&p, &short);
    let below = short.iter().filter(|r| r.1 < 0.2).count();
    assert!(below > 3);
    let mut args = vec!["kinetics", p.to_str().unwrap(), "--min-lifetime", "0.2"];
    args.extend_from_slice(&map);
    let (rc, table, err) = bfp(&args);
    assert_eq!(rc, 0, "{err}");
    let line = table.lines().find(|l| l.starts_with("excluded:")).unwrap();
    assert_eq!(
        line,
        format!(
            "excluded: clamp {below} (lifetime below the window's lower end) (--json lists each)"
        )
    );
    // A ramp-only file: no clamp events, its window 0 (not an empty list).
    let p = d.join("ramps.csv");
    let mut s = String::from("F [pN],rate [pN/s]\n");
    for i in 0..30 {
        s.push_str(&format!("{},{}\n", 20.0 + i as f64 * 0.5, 300.0));
    }
    std::fs::write(&p, s).unwrap();
    let (rc, out, err) = bfp(&[
        "kinetics",
        p.to_str().unwrap(),
        "--column",
        "rupture_force=F",
        "--column",
        "loading_rate=rate",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let j = parse(&out);
    assert_eq!(j["clamp"]["min_lifetime"], 0.0);
    assert_eq!(j["clamp"]["n"], 0);
    assert_eq!(j["dfs"]["n"], 30);
}
