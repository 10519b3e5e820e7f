//! Agreement with the independent reference solutions (../shared/reference,
//! copied to tests/data): two unrelated methods agreeing to 1e-12; we must
//! meet them to 1e-8 relative. They pin down the conventions (A0 and V0 from
//! the reference geometry in every scene, D0 solved in the same scene, the
//! contour length including the contact disk, A_ref with K_A).

use bfp_force::model::{SolveOptions, Solver};

mod common;
use common::{close, params_of, reference_cases as cases};

#[test]
fn every_reference_case_to_1e_8() {
    let all = cases();
    for case in all["cases"].as_array().expect("cases") {
        let name = case["id"].as_str().expect("id");
        let params = params_of(&case["params"]);
        let solver = Solver::new(
            &params.model_scene(),
            params.pressure,
            SolveOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        let force = case["force"].as_f64().expect("force");
        let state = solver
            .solve_force(force)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let got = serde_json::to_value(&state).expect("state serialises");
        for (key, want) in case["expected"].as_object().expect("expected") {
            let g = got[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{name}: no key {key} in solve output"));
            close(name, key, g, want.as_f64().expect("number"), 1e-8);
        }
        // The inverse at the reference deflection gives the reference force back.
        if force != 0.0 {
            let d = case["expected"]["deflection"].as_f64().expect("deflection");
            let back = solver.solve_displacement(d, None).expect("inverse solve");
            close(name, "force (inverse)", back.force, force, 1e-8);
        }
    }
}

#[test]
fn stiffness_of_the_example_cell_to_1e_8() {
    let all = cases();
    let s = &all["stiffness_example_cell_2.5cmH2O"];
    let params = params_of(&s["params"]);
    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions::default(),
    )
    .expect("solver");
    let report =
        serde_json::to_value(solver.stiffness_report().expect("report")).expect("serialises");
    for key in ["k_eq29", "k_eq30", "k_evans", "tension"] {
        close(
            "stiffness",
            key,
            report[key].as_f64().expect(key),
            s[key].as_f64().expect(key),
            1e-8,
        );
    }
}
