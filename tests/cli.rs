//! The `bfp` command-line contract (issue 2, "The CLI"): the JSON keys of
//! `solve` and `stiffness`, params files, negative numbers, `--pressure`,
//! errors (exit code 2, one line on stderr, `{"error": ...}` with `--json`),
//! `curve` in every output form, and the units of the human output.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

mod common;
use common::run_bfp as run;

/// 2.5 cmH2O in Pa.
const EXAMPLE_DP: f64 = 245.16625;

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 stdout")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("utf-8 stderr")
}

/// Runs a command that must succeed and parses its JSON output.
fn json(args: &[&str]) -> Value {
    let o = run(args);
    assert!(o.status.success(), "bfp {args:?} failed: {}", stderr(&o));
    serde_json::from_str(&stdout(&o))
        .unwrap_or_else(|e| panic!("bfp {args:?}: not JSON ({e}): {}", stdout(&o)))
}

fn num(v: &Value, key: &str) -> f64 {
    v.get(key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number {key:?} in {v}"))
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object()
        .expect("a JSON object")
        .keys()
        .cloned()
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// Two outputs are the same: the same keys, numbers within `rel` (a value
/// typed as 245.16625 is not bit for bit 2.5 cmH2O = 2.5 * 98.0665), the rest equal.
fn assert_same(a: &Value, b: &Value, rel: f64, what: &str) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(keys(a), keys(b), "{what}");
            for (k, v) in x {
                assert_same(v, &y[k], rel, &format!("{what}: {k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{what}");
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                assert_same(u, v, rel, &format!("{what}[{i}]"));
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(close(x, y, rel), "{what}: {x:e} vs {y:e}");
        }
        _ => assert_eq!(a, b, "{what}"),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// A fresh directory for this test's files.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bfp_cli_test_{}_{tag}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Writes a ROS 2 params file: `node:` then `ros__parameters:` then the entries.
fn params_file(dir: &Path, file: &str, node: &str, entries: &[(&str, &str)]) -> PathBuf {
    let mut text = format!("{node}:\n  ros__parameters:\n");
    for (k, v) in entries {
        text.push_str(&format!("    {k}: {v}\n"));
    }
    let path = dir.join(file);
    fs::write(&path, text).expect("write params");
    path
}

/// The paper's example cell, every geometry key spelled out.
const EXAMPLE: &[(&str, &str)] = &[
    ("contact", "fixed"),
    ("pipette_radius", "1.25e-6"),
    ("cell_radius", "3.0e-6"),
    ("contact_radius", "0.75e-6"),
    ("projection_length", "4.0e-6"),
    ("reference_pressure", "245.16625"),
    ("pressure", "245.16625"),
];

fn with(
    base: &[(&'static str, &'static str)],
    over: &[(&'static str, &'static str)],
) -> Vec<(&'static str, &'static str)> {
    let mut out: Vec<_> = base
        .iter()
        .filter(|(k, _)| !over.iter().any(|(o, _)| o == k))
        .copied()
        .collect();
    out.extend_from_slice(over);
    out
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

const SOLVE_KEYS: &[&str] = &[
    "force",
    "deflection",
    "displacement",
    "extension",
    "extension_at_zero_force",
    "curvature_radius",
    "contour_length",
    "projection_length",
    "tension",
    "contact_radius",
    "contact_angle",
    "area",
    "volume",
    "stiffness",
    "past_force_maximum",
];

/// What every `solve --json` adds: the tier that answered and its bound.
/// Every answer for a deflection or a force: the tier's, and the
/// calibration uncertainty's (null and {} without `*_sigma` keys).
const TIER_KEYS: &[&str] = &[
    "pressure",
    "tier",
    "error_bound",
    "force_error",
    "status",
    "force_uncertainty",
    "uncertainty_budget",
];

/// What a table or linear answer has (no meridian behind it).
const ESTIMATE_KEYS: &[&str] = &[
    "force",
    "deflection",
    "displacement",
    "curvature_radius",
    "projection_length",
    "tension",
    "contact_radius",
    "stiffness",
    "past_force_maximum",
];

fn with_tier_keys(base: &[&'static str]) -> BTreeSet<String> {
    set(&base.iter().chain(TIER_KEYS).copied().collect::<Vec<_>>())
}

const STIFFNESS_KEYS: &[&str] = &[
    "k_eq29",
    "k_eq30",
    "k_evans",
    "tension",
    "cell_radius",
    "projection_length",
    "extension",
    "area",
    "volume",
    "linear_range",
];

// ---------------------------------------------------------------- solve --json

#[test]
fn solve_force_json_has_exactly_the_documented_keys() {
    let v = json(&["solve", "--force", "1e-11", "--json"]);
    assert_eq!(keys(&v), with_tier_keys(SOLVE_KEYS));
    assert_eq!(v["tier"], "exact", "a force is solved exactly");
    assert!(v["force_uncertainty"].is_null(), "no sigma given: {v}");
    assert_eq!(v["uncertainty_budget"], serde_json::json!({}));
    assert!(v["past_force_maximum"].is_boolean());
    for k in SOLVE_KEYS.iter().filter(|k| **k != "past_force_maximum") {
        assert!(num(&v, k).is_finite(), "{k}");
    }
    assert!(close(num(&v, "force"), 1e-11, 1e-9));
    // D - D0 = dD; no series spring: X = dD.
    let dd = num(&v, "extension") - num(&v, "extension_at_zero_force");
    assert!((num(&v, "deflection") - dd).abs() < 1e-15, "{v}");
    assert_eq!(num(&v, "displacement"), num(&v, "deflection"));
    assert!(num(&v, "deflection") > 0.0, "pulling lengthens");
    assert_eq!(num(&v, "contact_radius"), 0.75e-6, "fixed contact");
    assert_eq!(v["past_force_maximum"], Value::Bool(false));
}

#[test]
fn solve_deflection_json_has_exactly_the_documented_keys() {
    for x in ["1e-7", "-1e-7"] {
        // The default scene's tier is auto: the table answers here.
        let v = json(&["solve", &format!("--deflection={x}"), "--json"]);
        assert_eq!(keys(&v), with_tier_keys(ESTIMATE_KEYS));
        assert_eq!(v["tier"], "table");
        let exact = json(&[
            "solve",
            &format!("--deflection={x}"),
            "--tier",
            "exact",
            "--json",
        ]);
        assert_eq!(keys(&exact), with_tier_keys(SOLVE_KEYS));
        assert_eq!(exact["tier"], "exact");
        // The table's answer is within its own bound of the exact one.
        let bound = num(&v, "force_error") + num(&exact, "force_error");
        assert!(
            (num(&v, "force") - num(&exact, "force")).abs() <= bound,
            "table {v} against exact {exact}"
        );
        let x: f64 = x.parse().unwrap();
        assert!(close(num(&v, "deflection"), x, 1e-9), "{v}");
        assert_eq!(
            num(&v, "force").signum(),
            x.signum(),
            "force sign follows the deflection"
        );
    }
    // The inverse and the forward solve agree.
    let f = json(&["solve", "--force", "5e-11", "--json"]);
    let d = json(&[
        "solve",
        "--deflection",
        &format!("{:e}", num(&f, "deflection")),
        "--json",
    ]);
    assert!(close(num(&d, "force"), 5e-11, 1e-7), "{d}");
}

/// `--tier` (and the params file's `tier`) choose who answers a measured
/// deflection, and every answer names its tier and carries its bound: the
/// linear spring's is large, the table's small, the exact solve's smallest.
#[test]
fn solve_tier_is_the_one_asked_for() {
    let dir = temp_dir("tier");
    let linear_file = params_file(
        &dir,
        "linear.yaml",
        "n",
        &with(EXAMPLE, &[("tier", "linear")]),
    );
    let exact = json(&[
        "solve",
        "--deflection",
        "4.37e-7",
        "--tier",
        "exact",
        "--json",
    ]);
    let mut bounds = Vec::new();
    for (args, tier) in [
        (vec!["--tier", "linear"], "linear"),
        (vec!["--params", p(&linear_file)], "linear"),
        (vec!["--tier", "table"], "table"),
        (vec!["--tier", "exact"], "exact"),
    ] {
        let mut all = vec!["solve", "--deflection", "4.37e-7", "--json"];
        all.extend(args);
        let v = json(&all);
        assert_eq!(v["tier"], tier, "{all:?}: {v}");
        let err = (num(&v, "force") - num(&exact, "force")).abs();
        assert!(
            err <= num(&v, "force_error") + num(&exact, "force_error"),
            "{v}"
        );
        assert!(
            (num(&v, "error_bound") - num(&v, "force_error") / num(&v, "force").abs()).abs()
                < 1e-12,
            "error_bound is force_error relative to the force: {v}"
        );
        bounds.push(num(&v, "force_error"));
    }
    assert!(bounds[0] > bounds[2] && bounds[2] > bounds[3], "{bounds:?}");
}

#[test]
fn solve_with_series_stiffness_reports_displacement_and_deflection() {
    let dir = temp_dir("series");
    let k = 2e-3;
    let file = params_file(
        &dir,
        "series.yaml",
        "cantilever",
        &with(EXAMPLE, &[("series_stiffness", "2.0e-3")]),
    );
    let v = json(&[
        "solve",
        "--params",
        p(&file),
        "--deflection",
        "1e-7",
        "--json",
    ]);
    assert_eq!(keys(&v), with_tier_keys(ESTIMATE_KEYS));
    assert!(
        close(num(&v, "displacement"), 1e-7, 1e-9),
        "X is what went in: {v}"
    );
    // X = dD + f / k.
    let x = num(&v, "deflection") + num(&v, "force") / k;
    assert!(close(x, 1e-7, 1e-7), "{v}");
    assert!(num(&v, "deflection") < 1e-7 && num(&v, "deflection") > 0.0);
}

// ---------------------------------------------------------------- stiffness --json

#[test]
fn stiffness_json_keys_and_force_maximum_of_a_fixed_contact() {
    let v = json(&["stiffness", "--json"]);
    let got = keys(&v);
    for k in STIFFNESS_KEYS.iter().chain(["force_maximum"].iter()) {
        assert!(got.contains(*k), "stiffness --json lacks {k}: {v}");
        assert!(num(&v, k).is_finite(), "{k}");
    }
    let fmax = num(&v, "force_maximum");
    assert!(fmax > 0.0);
    // It is the largest force `solve` accepts.
    assert!(
        run(&["solve", "--force", &format!("{:e}", 0.99 * fmax), "--json"])
            .status
            .success()
    );
    assert_eq!(
        run(&["solve", "--force", &format!("{:e}", 1.01 * fmax), "--json"])
            .status
            .code(),
        Some(2)
    );
    // The three springs in the order the paper finds them: Eq. 30 within
    // 0.1 % of Eq. 29, Evans 20-40 % below.
    let (k29, k30, kev) = (num(&v, "k_eq29"), num(&v, "k_eq30"), num(&v, "k_evans"));
    assert!(close(k29, k30, 1e-3));
    assert!(kev < 0.8 * k29 && kev > 0.6 * k29);
    // R0 = 3 um of the reference state (f = 0, same pressure).
    assert!(close(num(&v, "cell_radius"), 3e-6, 1e-9));
    assert!(close(num(&v, "projection_length"), 4e-6, 1e-9));
}

#[test]
fn stiffness_json_of_free_contacts() {
    let dir = temp_dir("free_stiffness");
    let free = params_file(
        &dir,
        "free.yaml",
        "n",
        &with(EXAMPLE, &[("contact", "free")]),
    );
    let v = json(&["stiffness", "--params", p(&free), "--json"]);
    for k in STIFFNESS_KEYS {
        assert!(keys(&v).contains(*k), "lacks {k}: {v}");
    }
    assert!(
        v.get("force_maximum").is_none(),
        "a free contact without adhesion has no force maximum: {v}"
    );

    let adhesive = params_file(
        &dir,
        "adh.yaml",
        "n",
        &with(
            EXAMPLE,
            &[("contact", "free"), ("adhesion_energy", "2.0e-6")],
        ),
    );
    let v = json(&["stiffness", "--params", p(&adhesive), "--json"]);
    let fstar = num(&v, "force_maximum");
    assert!(fstar > 0.0, "adhesion has f*: {v}");
    assert!(run(&[
        "solve",
        "--params",
        p(&adhesive),
        "--force",
        &format!("{:e}", 0.99 * fstar)
    ])
    .status
    .success());
    assert_eq!(
        run(&[
            "solve",
            "--params",
            p(&adhesive),
            "--force",
            &format!("{:e}", 1.01 * fstar)
        ])
        .status
        .code(),
        Some(2)
    );
}

// ---------------------------------------------------------------- params files

#[test]
fn built_in_default_is_the_papers_example_cell() {
    let dir = temp_dir("default");
    for node in [
        "bfp_force_node",
        "any_node_name",
        "\"/**\"",
        "/rig1/bfp_force_node",
    ] {
        let file = params_file(&dir, "example.yaml", node, EXAMPLE);
        for args in [
            vec!["solve", "--force", "1e-10", "--json"],
            vec!["solve", "--deflection=-2e-7", "--json"],
            vec!["stiffness", "--json"],
        ] {
            let plain = json(&args);
            let mut with_file = args.clone();
            with_file.extend(["--params", p(&file)]);
            assert_same(
                &plain,
                &json(&with_file),
                1e-6,
                &format!("node key {node}: bfp {args:?}"),
            );
        }
    }
}

#[test]
fn params_file_is_read() {
    let dir = temp_dir("read");
    // A bigger cell is softer: the same force deflects it more.
    let big = params_file(
        &dir,
        "big.yaml",
        "bfp_force_node",
        &with(
            EXAMPLE,
            &[("cell_radius", "4.0e-6"), ("contact_radius", "1.0e-6")],
        ),
    );
    let a = json(&["solve", "--force", "1e-10", "--json"]);
    let b = json(&["solve", "--force", "1e-10", "--json", "--params", p(&big)]);
    assert!(
        num(&b, "deflection") > 1.05 * num(&a, "deflection"),
        "{a}\n{b}"
    );
    assert!(close(num(&b, "contact_radius"), 1e-6, 1e-12));
    // Keys not given keep their defaults: a file with only `pressure` is the
    // default cell at that pressure, the same as `--pressure`.
    let only_dp = params_file(&dir, "dp.yaml", "x", &[("pressure", "490.3325")]);
    let c = json(&[
        "solve",
        "--force",
        "1e-10",
        "--json",
        "--params",
        p(&only_dp),
    ]);
    let d = json(&[
        "solve",
        "--force",
        "1e-10",
        "--json",
        "--pressure",
        "490.3325",
    ]);
    assert_eq!(c, d);
    // The CLI takes the first entry, whatever its key.
    let two = dir.join("two.yaml");
    fs::write(
        &two,
        "first:\n  ros__parameters:\n    pressure: 490.3325\nsecond:\n  ros__parameters:\n    pressure: 100.0\n",
    )
    .unwrap();
    assert_eq!(
        json(&["solve", "--force", "1e-10", "--json", "--params", p(&two)]),
        d
    );
}

// ---------------------------------------------------------------- numbers and pressure

#[test]
fn negative_numbers_with_equals_sign_and_plain_decimals() {
    let eq = json(&["solve", "--force=-1e-10", "--json"]);
    let spaced = json(&["solve", "--force", "-0.0000000001", "--json"]);
    assert_eq!(eq, spaced);
    assert!(close(num(&eq, "force"), -1e-10, 1e-9));
    assert!(num(&eq, "deflection") < 0.0, "pushing shortens");
    let eq = json(&["solve", "--deflection=-1e-7", "--json"]);
    let spaced = json(&["solve", "--deflection", "-0.0000001", "--json"]);
    assert_eq!(eq, spaced);
}

#[test]
fn negative_numbers_in_both_forms() {
    for (opt, x) in [
        ("--force", "-1e-10"),
        ("--deflection", "-1e-7"),
        ("--force", "-1.5E-10"),
    ] {
        let eq = json(&["solve", &format!("{opt}={x}"), "--json"]);
        let spaced = json(&["solve", opt, x, "--json"]);
        assert_eq!(eq, spaced, "{opt} {x}");
    }
    let eq = json(&[
        "curve",
        "--from=-1e-10",
        "--to=1e-10",
        "--points",
        "3",
        "--json",
    ]);
    let spaced = json(&[
        "curve", "--from", "-1e-10", "--to", "1e-10", "--points", "3", "--json",
    ]);
    assert_eq!(eq, spaced);
}

#[test]
fn pressure_override_follows_the_f_over_dp_scaling() {
    // Fixed area: the shape depends on f / dp only, so 3x the force at 3x the
    // pressure gives the same deflection, angle and radius; tension triples.
    let dp3 = format!("{:e}", 3.0 * EXAMPLE_DP);
    let a = json(&["solve", "--force", "1e-10", "--json"]);
    let b = json(&["solve", "--force", "3e-10", "--pressure", &dp3, "--json"]);
    for k in [
        "deflection",
        "contact_angle",
        "curvature_radius",
        "projection_length",
        "area",
        "volume",
    ] {
        assert!(close(num(&a, k), num(&b, k), 1e-7), "{k}: {a}\n{b}");
    }
    assert!(close(3.0 * num(&a, "tension"), num(&b, "tension"), 1e-7));
    assert!(close(
        3.0 * num(&a, "stiffness"),
        num(&b, "stiffness"),
        1e-6
    ));
    // And the override does change the answer: the same force at 3x dp.
    let c = json(&["solve", "--force", "1e-10", "--pressure", &dp3, "--json"]);
    assert!(num(&c, "deflection") < 0.5 * num(&a, "deflection"));
    // Same scaling for the inverse and the spring constants.
    let d = json(&[
        "solve",
        "--deflection",
        &format!("{:e}", num(&a, "deflection")),
        "--pressure",
        &dp3,
        "--json",
    ]);
    assert!(close(num(&d, "force"), 3e-10, 1e-7), "{d}");
    let k1 = json(&["stiffness", "--json"]);
    let k3 = json(&["stiffness", "--json", &format!("--pressure={dp3}")]);
    for k in ["k_eq29", "k_eq30", "k_evans", "tension", "force_maximum"] {
        assert!(close(3.0 * num(&k1, k), num(&k3, k), 1e-6), "{k}");
    }
    // `--pressure` overrides the file's `pressure`.
    let dir = temp_dir("override");
    let file = params_file(
        &dir,
        "p.yaml",
        "n",
        &with(EXAMPLE, &[("pressure", "100.0")]),
    );
    let e = json(&[
        "solve",
        "--force",
        "1e-10",
        "--json",
        "--params",
        p(&file),
        "--pressure",
        "245.16625",
    ]);
    assert_same(&e, &a, 1e-6, "--pressure over the file's");
}

// ---------------------------------------------------------------- errors

/// Runs a failing command with and without `--json` and checks the contract.
fn assert_cli_error(args: &[&str], mentions: &str) {
    let o = run(args);
    assert_eq!(o.status.code(), Some(2), "bfp {args:?}: {}", stdout(&o));
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(
        lines.len(),
        1,
        "bfp {args:?}: stderr is not one line: {err:?}"
    );
    assert!(
        err.contains(mentions),
        "bfp {args:?}: {err:?} does not mention {mentions:?}"
    );
    assert!(
        stdout(&o).trim().is_empty(),
        "bfp {args:?}: stdout without --json: {}",
        stdout(&o)
    );

    let mut with_json = args.to_vec();
    with_json.push("--json");
    let o = run(&with_json);
    assert_eq!(o.status.code(), Some(2), "bfp {with_json:?}");
    let v: Value = serde_json::from_str(&stdout(&o))
        .unwrap_or_else(|e| panic!("bfp {with_json:?}: stdout not JSON ({e}): {:?}", stdout(&o)));
    assert_eq!(keys(&v), set(&["error"]), "{v}");
    let message = v["error"].as_str().expect("error is a string");
    assert!(!message.is_empty() && !message.contains('\n'));
    assert!(
        message.contains(mentions),
        "{message:?} does not mention {mentions:?}"
    );
    assert!(
        stderr(&o).contains(message),
        "stderr and JSON disagree: {:?} vs {message:?}",
        stderr(&o)
    );
    assert_eq!(
        stderr(&o).lines().filter(|l| !l.trim().is_empty()).count(),
        1
    );
}

#[test]
fn errors_exit_2_with_one_line_and_json() {
    let dir = temp_dir("errors");
    let free = params_file(
        &dir,
        "free.yaml",
        "n",
        &with(EXAMPLE, &[("contact", "free"), ("contact_radius", "0.0")]),
    );
    let unknown = params_file(
        &dir,
        "unknown.yaml",
        "n",
        &with(EXAMPLE, &[("cell_radiusss", "3.0e-6")]),
    );
    let rp = params_file(
        &dir,
        "rp.yaml",
        "n",
        &with(EXAMPLE, &[("pipette_radius", "3.0e-6")]),
    );
    let rp_big = params_file(
        &dir,
        "rp_big.yaml",
        "n",
        &with(EXAMPLE, &[("pipette_radius", "5.0e-6")]),
    );
    let glued_adhesion = params_file(
        &dir,
        "glued.yaml",
        "n",
        &with(EXAMPLE, &[("adhesion_energy", "1.0e-6")]),
    );
    let bad_yaml = dir.join("bad.yaml");
    fs::write(&bad_yaml, "n: [\n  ros__parameters:\n    pressure: 1\n").unwrap();
    let not_a_map = dir.join("list.yaml");
    fs::write(&not_a_map, "- a\n- b\n").unwrap();
    let no_ros = dir.join("noros.yaml");
    fs::write(&no_ros, "n:\n  pressure: 100.0\n").unwrap();
    let missing = dir.join("does_not_exist.yaml");

    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["solve", "--force", "1e-9"], "f_max"),
        (vec!["solve", "--force=-5e-9"], "pipette's front face"),
        (vec!["solve", "--deflection", "4e-6"], "largest"),
        (vec!["solve", "--deflection=-3e-6"], "deflection"),
        (
            vec!["solve", "--params", p(&free), "--force", "1e-12"],
            "pull",
        ),
        (
            vec!["solve", "--params", p(&free), "--deflection", "1e-9"],
            "pull",
        ),
        (
            vec!["solve", "--params", p(&free), "--force=-1e-6"],
            "push limit",
        ),
        (
            vec!["solve", "--params", p(&bad_yaml), "--force", "1e-11"],
            "bad.yaml",
        ),
        (
            vec!["solve", "--params", p(&not_a_map), "--force", "1e-11"],
            "mapping",
        ),
        (
            vec!["solve", "--params", p(&no_ros), "--force", "1e-11"],
            "ros__parameters",
        ),
        (
            vec!["solve", "--params", p(&missing), "--force", "1e-11"],
            "does_not_exist.yaml",
        ),
        (
            vec!["solve", "--params", p(&unknown), "--force", "1e-11"],
            "cell_radiusss",
        ),
        (
            vec!["solve", "--params", p(&rp), "--force", "1e-11"],
            "pipette_radius",
        ),
        (vec!["stiffness", "--params", p(&rp_big)], "pipette_radius"),
        (
            vec!["solve", "--params", p(&glued_adhesion), "--force", "1e-11"],
            "adhesion_energy",
        ),
        (
            vec!["solve", "--pressure", "NaN", "--force", "1e-11"],
            "pressure",
        ),
        (
            vec!["solve", "--pressure=-245", "--force", "1e-11"],
            "pressure",
        ),
        (
            vec!["solve", "--pressure", "-5", "--force", "1e-11"],
            "pressure",
        ),
        (
            vec!["solve", "--pressure", "0", "--force", "1e-11"],
            "pressure",
        ),
        (vec!["stiffness", "--pressure", "inf"], "pressure"),
        (
            vec!["curve", "--from", "0", "--to", "1e-9", "--points", "5"],
            "f_max",
        ),
        (
            vec!["curve", "--deflection-to", "4e-6", "--points", "5"],
            "largest",
        ),
    ];
    for (args, mentions) in &cases {
        assert_cli_error(args, mentions);
    }
}

// ---------------------------------------------------------------- curve

#[test]
fn curve_csv_has_the_asked_number_of_rows() {
    let o = run(&["curve", "--csv", "--points", "7"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1 + 7, "{out}");
    let header: Vec<&str> = lines[0].split(',').collect();
    for col in ["force", "deflection", "contact_radius", "stiffness"] {
        assert!(
            header.contains(&col),
            "CSV header lacks {col}: {}",
            lines[0]
        );
    }
    let force = header.iter().position(|c| *c == "force").unwrap();
    let deflection = header.iter().position(|c| *c == "deflection").unwrap();
    let mut last = f64::NEG_INFINITY;
    for row in &lines[1..] {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{row}");
        let f: f64 = cells[force].parse().expect("force is a number");
        let d: f64 = cells[deflection].parse().expect("deflection is a number");
        assert!(f.is_finite() && d.is_finite());
        assert!(
            d > last,
            "the default sweep of a glued contact runs forward in deflection"
        );
        last = d;
    }
}

#[test]
fn curve_json_force_sweep() {
    let v = json(&[
        "curve",
        "--json",
        "--from=-1e-10",
        "--to",
        "2e-10",
        "--points",
        "9",
    ]);
    let rows = v.as_array().expect("curve --json is an array");
    assert_eq!(rows.len(), 9);
    for (i, r) in rows.iter().enumerate() {
        for k in SOLVE_KEYS {
            assert!(r.get(*k).is_some(), "row {i} lacks {k}");
        }
        let want = -1e-10 + 3e-10 * i as f64 / 8.0;
        assert!(
            (num(r, "force") - want).abs() <= 1e-9 * 2e-10,
            "row {i}: {} vs {want}",
            num(r, "force")
        );
        if i > 0 {
            assert!(num(r, "deflection") > num(&rows[i - 1], "deflection"));
        }
    }
    assert_eq!(
        json(&["curve", "--json", "--points", "4"])
            .as_array()
            .map(Vec::len),
        Some(4)
    );
}

#[test]
fn curve_json_deflection_sweep() {
    for to in [5e-7, -5e-7] {
        let v = json(&[
            "curve",
            "--json",
            &format!("--deflection-to={to:e}"),
            "--points",
            "6",
        ]);
        let rows = v.as_array().expect("array");
        assert_eq!(rows.len(), 6);
        for (i, r) in rows.iter().enumerate() {
            let want = to * i as f64 / 5.0;
            assert!(
                (num(r, "displacement") - want).abs() < 1e-12 * to.abs(),
                "row {i}"
            );
            if i > 0 {
                assert!(
                    num(r, "force") * to > 0.0,
                    "row {i}: the force follows the deflection"
                );
            }
        }
    }
}

#[test]
fn curve_plots_svg_and_png() {
    let dir = temp_dir("plot");
    let svg = dir.join("curve.svg");
    let o = run(&["curve", "--points", "12", "--plot", p(&svg)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = fs::read_to_string(&svg).expect("the SVG is written");
    assert!(text.len() > 500);
    assert!(
        text.contains("<svg") && text.trim_end().ends_with("</svg>"),
        "not an SVG document"
    );

    let png = dir.join("curve.png");
    let o = run(&[
        "curve",
        "--points",
        "12",
        "--deflection-to",
        "1e-6",
        "--plot",
        p(&png),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = fs::read(&png).expect("the PNG is written");
    assert!(bytes.len() > 1000);
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");

    // A free contact's plot (push side) too.
    let free = params_file(
        &dir,
        "free.yaml",
        "n",
        &with(EXAMPLE, &[("contact", "free")]),
    );
    let svg2 = dir.join("free.svg");
    let o = run(&[
        "curve",
        "--params",
        p(&free),
        "--points",
        "8",
        "--plot",
        p(&svg2),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::read_to_string(&svg2).unwrap().contains("<svg"));
}

// ---------------------------------------------------------------- human output

/// The first number on the first line that starts with `label`.
fn value_on_line(out: &str, label: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with(label))
        .unwrap_or_else(|| panic!("no line {label:?} in\n{out}"));
    line.split_whitespace()
        .find_map(|t| t.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no number on {line:?}"))
}

#[test]
fn human_output_has_lab_units() {
    let o = run(&["solve", "--force", "1e-11"]);
    assert!(o.status.success());
    let out = stdout(&o);
    for unit in ["pN", "nm", "pN/nm", "cmH2O"] {
        assert!(out.contains(unit), "solve output lacks {unit}:\n{out}");
    }
    let v = json(&["solve", "--force", "1e-11", "--json"]);
    // The numbers are the JSON's, in pN and nm.
    assert!((value_on_line(&out, "force") - 10.0).abs() < 1e-3, "{out}");
    assert!(
        (value_on_line(&out, "deflection") - num(&v, "deflection") * 1e9).abs() < 1e-3,
        "{out}"
    );

    let o = run(&["stiffness"]);
    assert!(o.status.success());
    let out = stdout(&o);
    for unit in ["pN/nm", "cmH2O", "nm"] {
        assert!(out.contains(unit), "stiffness output lacks {unit}:\n{out}");
    }
    let k = json(&["stiffness", "--json"]);
    let line = out
        .lines()
        .find(|l| l.contains("29"))
        .expect("an Eq. 29 line");
    let shown = line
        .split_whitespace()
        .filter_map(|t| t.parse::<f64>().ok())
        .find(|x| (x - num(&k, "k_eq29") * 1e3).abs() < 1e-4);
    assert!(shown.is_some(), "k Eq. 29 in pN/nm not on {line:?}");

    let o = run(&["curve", "--points", "3"]);
    assert!(o.status.success());
    let out = stdout(&o);
    assert!(out.contains("nm") && out.contains("pN"), "{out}");
}

#[test]
fn argument_errors_follow_the_error_contract() {
    for args in [
        vec!["solve", "--force", "abc", "--json"],
        vec!["solve", "--json"],
        vec![
            "solve",
            "--force",
            "1e-11",
            "--deflection",
            "1e-7",
            "--json",
        ],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "bfp {args:?}");
        assert_eq!(
            stderr(&o).lines().filter(|l| !l.trim().is_empty()).count(),
            1,
            "bfp {args:?}: {}",
            stderr(&o)
        );
        let v: Value = serde_json::from_str(&stdout(&o))
            .unwrap_or_else(|e| panic!("bfp {args:?}: no JSON ({e})"));
        assert!(v["error"].as_str().is_some_and(|m| !m.is_empty()));
    }
}
