//! Helpers shared by the integration tests, one copy each: a test file
//! takes them with `mod common;` (Cargo does not build this folder as a
//! test of its own). A helper only one file uses stays in that file.

// Each test crate compiles all of this and uses only part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

use bfp_force::scene::{ParamValue, Params};
use serde_json::Value;

// ------------------------------------------------ scratch dirs, the binary

/// `<temp>/bfp-<prefix>-<name>-<pid>`, created: the process id keeps
/// concurrent runs of the suite apart, the prefix one test file's from
/// another's.
pub fn scratch_dir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bfp-{prefix}-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `bfp args` as built for this test run; its whole output.
pub fn run_bfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bfp"))
        .args(args)
        .output()
        .expect("bfp runs")
}

/// `bfp args`: its exit code (-1 if killed by a signal), stdout, stderr.
pub fn bfp(args: &[&str]) -> (i32, String, String) {
    let out = run_bfp(args);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `s` as JSON; a failure shows the text.
pub fn parse_json(s: &str) -> Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
}

// ---------------------------------------------------- the reference cases

/// tests/data/reference-cases.json (from ../shared/reference).
pub fn reference_cases() -> Value {
    serde_json::from_str(include_str!("../data/reference-cases.json"))
        .expect("reference file parses")
}

/// A reference case's `params` object as a scene.
pub fn params_of(v: &Value) -> Params {
    let mut p = Params::default();
    let values = v.as_object().expect("params object").iter().map(|(k, v)| {
        let value = match v {
            Value::String(s) => ParamValue::String(s.clone()),
            Value::Number(n) => ParamValue::Double(n.as_f64().expect("number")),
            other => panic!("unexpected parameter value {other}"),
        };
        (k.as_str(), value)
    });
    p.set_many(values).expect("reference parameters are valid");
    p
}

/// Asserts `got` within `rel` of the reference value `want` of `key`.
pub fn close(name: &str, key: &str, got: f64, want: f64, rel: f64) {
    // Deflections at f = 0 are round-off around zero: compare absolutely
    // against the extension they are a difference of.
    let scale = if key == "deflection" && want.abs() < 1e-15 {
        1e-5
    } else {
        want.abs().max(1e-300)
    };
    let err = (got - want).abs() / scale;
    assert!(
        err <= rel,
        "{name}: {key} = {got:e}, reference {want:e}, relative error {err:e}"
    );
}
