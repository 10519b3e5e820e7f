//! The quadrature solver (src/model/roulette.rs) against the independent
//! reference solutions, closed forms and the physics' own limits.

use bfp_force::model::roulette::{Roulette, RouletteLimit, RouletteState};
use bfp_force::model::ModelScene;
use bfp_force::scene::{ParamValue, Params};
use serde_json::Value;

fn cases() -> Value {
    serde_json::from_str(include_str!("data/reference-cases.json")).expect("reference file parses")
}

fn params_of(v: &Value) -> Params {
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

fn close(name: &str, key: &str, got: f64, want: f64, rel: f64) {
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

#[test]
fn every_reference_case_to_1e_8() {
    let all = cases();
    for case in all["cases"].as_array().expect("cases") {
        let name = case["id"].as_str().expect("id");
        let params = params_of(&case["params"]);
        let solver = Roulette::new(&params.model_scene(), params.pressure)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let force = case["force"].as_f64().expect("force");
        let state = solver
            .solve_force(force)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let got = serde_json::to_value(&state).expect("state serialises");
        for (key, want) in case["expected"].as_object().expect("expected") {
            let g = got[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{name}: no key {key}"));
            eprintln!("{name} {key}: {g:e} vs {:e}", want.as_f64().unwrap());
            close(name, key, g, want.as_f64().expect("number"), 1e-8);
        }
    }
}
