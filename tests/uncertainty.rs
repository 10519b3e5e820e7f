//! Calibration uncertainty (src/uncertainty.rs): every derivative of the
//! linear propagation against central differences of the exact solver (a
//! new solver per perturbed scene, solved at the measured displacement), for
//! every input and every scene kind; the table tier against the exact tier;
//! Monte Carlo against linear at small sigmas; the issue's one-at-a-time
//! table of the example cell.

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, SolveOptions, Solver};
use bfp_force::noise::Noise;
use bfp_force::scene::{ParamValue, Params, Tier};
use bfp_force::tiers::Estimator;
use bfp_force::uncertainty::{disagreement, draw, monte_carlo, moved, Input, Propagation, Sigmas};

/// Sigmas on every input the scene has (lengths 0.1 um, the projection
/// 0.2 um, the pressure offset 2 Pa, K_A 10 %, gamma 10 %, k 5 %, the piezo
/// zero 10 nm, the length scale 1 %).
fn all_sigmas(p: &Params) -> Sigmas {
    Sigmas {
        pipette_radius: 0.1e-6,
        cell_radius: 0.1e-6,
        contact_radius: if p.contact_radius > 0.0 { 0.1e-6 } else { 0.0 },
        projection_length: 0.2e-6,
        pressure: 2.0,
        area_modulus: 0.1 * p.area_modulus,
        adhesion_energy: 0.1 * p.adhesion_energy,
        series_stiffness: 0.05 * p.series_stiffness,
        piezo_zero: 10e-9,
        length_scale: 0.01,
    }
}

/// The exact force at measured displacement `x` of `p` with input `input`
/// moved by `h` (relative for the length scale), from a solver of its own:
/// the route the propagation does not take.
fn force_moved(p: &Params, x: f64, input: Input, h: f64) -> f64 {
    let (s, x) = solver_moved(p, x, input, h);
    s.solve_displacement(x, None)
        .unwrap_or_else(|e| panic!("{input:?} moved by {h:e} at X = {x:e}: {e}"))
        .force
}

/// A fresh solver (tolerance 1e-12) of `p` with input `input` moved by `h`,
/// and the displacement the measured `x` means then.
fn solver_moved(p: &Params, x: f64, input: Input, h: f64) -> (Solver, f64) {
    let mut q = Params {
        reference_pressure: p.reference_pressure(),
        ..p.clone()
    };
    let mut x = x;
    match input {
        Input::PipetteRadius => q.pipette_radius += h,
        Input::CellRadius => q.cell_radius += h,
        Input::ContactRadius => q.contact_radius += h,
        Input::ProjectionLength => q.projection_length += h,
        Input::Pressure => {
            q.pressure += h;
            q.reference_pressure += h;
        }
        Input::AreaModulus => q.area_modulus += h,
        Input::AdhesionEnergy => q.adhesion_energy += h,
        Input::SeriesStiffness => q.series_stiffness += h,
        // The true zero is z0 + h: the displacement the piezo reading means
        // is X - sign h.
        Input::PiezoZero => x -= q.piezo_sign * h,
        Input::LengthScale => {
            q.pipette_radius *= 1.0 + h;
            q.cell_radius *= 1.0 + h;
            q.contact_radius *= 1.0 + h;
            q.projection_length *= 1.0 + h;
        }
    }
    let s = Solver::new(
        &q.model_scene(),
        q.pressure,
        SolveOptions { tolerance: 1e-12 },
    )
    .unwrap_or_else(|e| panic!("{input:?} moved by {h:e}: {e}"));
    (s, x)
}

/// df/dtheta at fixed X by Richardson-extrapolated central differences,
/// with the estimate of its own error (the change from h to h/2).
fn reference_derivative(p: &Params, x: f64, input: Input, size: f64) -> (f64, f64) {
    let h = 2e-3 * size;
    let d = |h: f64| (force_moved(p, x, input, h) - force_moved(p, x, input, -h)) / (2.0 * h);
    let (d1, d2) = (d(h), d(0.5 * h));
    ((4.0 * d2 - d1) / 3.0, (d2 - d1).abs() / 3.0)
}

fn size(p: &Params, input: Input) -> f64 {
    match input {
        Input::PipetteRadius => p.pipette_radius,
        Input::CellRadius => p.cell_radius,
        Input::ContactRadius => p.contact_radius,
        Input::ProjectionLength => p.projection_length,
        Input::Pressure => p.pressure,
        Input::AreaModulus => p.area_modulus,
        Input::AdhesionEnergy => p.adhesion_energy,
        Input::SeriesStiffness => p.series_stiffness,
        Input::PiezoZero => p.cell_radius,
        Input::LengthScale => 1.0,
    }
}

/// Every contribution of the budget at X against sigma times the reference
/// derivative: to 1e-4 relative, or 1e-9 of the force where a derivative
/// vanishes (the projection length of a constant-area cell, whose
/// differences are rounding, 1e-12 of the force). A floor of 1e-7 hid the
/// projection length's derivative with K_A (a few 1e-6 of the force) 1 % off
/// (issue 17 mutation check).
fn check_scene(name: &str, p: &Params, x: f64) {
    let sigmas = all_sigmas(p);
    let solver = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let state = solver.solve_displacement(x, None).unwrap();
    let prop = Propagation::new(&solver, &sigmas, p.piezo_sign)
        .unwrap()
        .expect("sigmas given");
    let budget = prop.budget(&solver, &state).expect("a budget");
    // The exact tier's route: the quadrature's own linearization.
    let q = Roulette::new(&p.model_scene(), p.pressure).unwrap();
    let q_state = q.solve_displacement(x).unwrap();
    let q_budget = Propagation::for_quadrature(&q, &sigmas, p.piezo_sign)
        .unwrap()
        .expect("sigmas given")
        .quadrature_budget(&q, &q_state)
        .expect("a budget");
    let mut n = 0;
    for (input, c) in budget.entries() {
        let sigma = sigmas.get(input);
        let (d, err) = reference_derivative(p, x, input, size(p, input));
        let want = d * sigma;
        let floor = 1e-9 * state.force.abs();
        assert!(
            err * sigma < 0.2e-4 * want.abs() + floor,
            "{name} {input:?}: the reference itself is off by {:e} of {want:e}",
            err * sigma
        );
        let cq = q_budget.contribution(input);
        eprintln!(
            "{name} {input:?}: shooting {:+.4e} pN, quadrature {:+.4e} pN, reference {:+.4e} pN, rel {:.1e} {:.1e}",
            c * 1e12,
            cq * 1e12,
            want * 1e12,
            (c - want).abs() / want.abs(),
            (cq - want).abs() / want.abs()
        );
        for (route, c) in [("shooting", c), ("quadrature", cq)] {
            assert!(
                (c - want).abs() <= 1e-4 * want.abs() + floor,
                "{name} {input:?} ({route}): contribution {c:e} N, central differences of the exact solver {want:e} N (rel {:e})",
                (c - want) / want
            );
        }
        n += 1;
    }
    assert_eq!(
        q_budget.entries().count(),
        budget.entries().count(),
        "{name}: the two routes budget the same inputs"
    );
    let expected = Input::ALL.iter().filter(|&&i| sigmas.get(i) > 0.0).count();
    assert_eq!(n, expected, "{name}: one entry per input with a sigma");
}

fn example() -> Params {
    Params::default()
}

#[test]
fn derivatives_glued_pull() {
    check_scene("glued pull", &example(), 4.3658e-7);
}

#[test]
fn derivatives_glued_pull_near_force_maximum() {
    check_scene("glued pull near f_max", &example(), 2.5e-6);
}

#[test]
fn derivatives_glued_push() {
    check_scene("glued push", &example(), -6e-7);
}

#[test]
fn derivatives_free_push() {
    let p = Params {
        contact: Contact::Free,
        ..example()
    };
    check_scene("free push", &p, -4e-7);
}

#[test]
fn derivatives_area_modulus_away_from_reference_pressure() {
    let p = Params {
        area_modulus: 0.5,
        reference_pressure: example().pressure,
        pressure: 2.0 * example().pressure,
        ..example()
    };
    check_scene("K_A pull at 2 dp_ref", &p, 4e-7);
    let free = Params {
        contact: Contact::Free,
        ..p
    };
    check_scene("K_A free push at 2 dp_ref", &free, -3e-7);
}

#[test]
fn derivatives_adhesion() {
    let p = Params {
        contact: Contact::Free,
        adhesion_energy: 5e-5,
        ..example()
    };
    check_scene("adhesion pull", &p, 1e-7);
    check_scene("adhesion push", &p, -3e-7);
}

#[test]
fn derivatives_series_spring() {
    let p = Params {
        series_stiffness: 2e-3,
        ..example()
    };
    check_scene("glued pull, series spring", &p, 6e-7);
    let cantilever = Params {
        contact: Contact::Free,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        ..example()
    };
    check_scene("cantilever push with K_A", &cantilever, -4e-7);
}

/// The closure derivatives at fixed cell deflection dD, the two routes
/// (the quadrature's implicit function theorem on F = 0 and D - D0 = dD,
/// the shooting's on its three unknowns) against each other and both
/// against full re-solves: a fresh shooting (tolerance 1e-12) of each
/// perturbed scene solved at the same dD, Richardson-extrapolated central
/// differences of the forces. Every input that takes the closure route,
/// on a glued pull and push, a free push, K_A away from the reference
/// pressure (where the pressure and the length scale take it too),
/// adhesion and a series spring; to 1e-4 relative, or 1e-9 of the force
/// per sigma where a derivative vanishes.
#[test]
fn closure_derivatives_at_fixed_deflection_two_routes_and_re_solves() {
    let ka = Params {
        area_modulus: 0.5,
        reference_pressure: example().pressure,
        pressure: 2.0 * example().pressure,
        ..example()
    };
    let adhesion = Params {
        contact: Contact::Free,
        adhesion_energy: 5e-5,
        ..example()
    };
    let cases = [
        ("glued pull", example(), 4.3658e-7),
        ("glued push", example(), -6e-7),
        (
            "free push",
            Params {
                contact: Contact::Free,
                ..example()
            },
            -4e-7,
        ),
        ("K_A pull at 2 dp_ref", ka.clone(), 4e-7),
        (
            "K_A free push at 2 dp_ref",
            Params {
                contact: Contact::Free,
                ..ka
            },
            -3e-7,
        ),
        ("adhesion pull", adhesion.clone(), 1e-7),
        ("adhesion push", adhesion, -3e-7),
        (
            "glued pull, series spring",
            Params {
                series_stiffness: 2e-3,
                ..example()
            },
            6e-7,
        ),
    ];
    for (name, p, x) in cases {
        let sigmas = all_sigmas(&p);
        let scene = p.model_scene();
        let solver = Solver::new(&scene, p.pressure, SolveOptions::default()).unwrap();
        let shot = solver.solve_displacement(x, None).unwrap();
        let q = Roulette::new(&scene, p.pressure).unwrap();
        let state = q.solve_displacement(x).unwrap();
        let dd = state.deflection;
        let shooting = Propagation::new(&solver, &sigmas, p.piezo_sign)
            .unwrap()
            .unwrap()
            .cell_derivatives(&solver, &shot)
            .expect("shooting derivatives");
        let quadrature = Propagation::for_quadrature(&q, &sigmas, p.piezo_sign)
            .unwrap()
            .unwrap()
            .quadrature_cell_derivatives(&q, &state)
            .expect("quadrature derivatives");
        let scales = scene.shape_scales_with_pressure();
        let mut n = 0;
        for (input, sigma) in sigmas.given() {
            let closure = match input {
                Input::SeriesStiffness | Input::PiezoZero => false,
                Input::Pressure | Input::LengthScale => !scales,
                _ => true,
            };
            if !closure {
                assert_eq!(quadrature[input as usize], 0.0, "{name} {input:?}");
                continue;
            }
            let force_at = |h: f64| {
                let (s, pressure) = moved(&scene, p.pressure, input, h);
                Solver::new(&s, pressure, SolveOptions { tolerance: 1e-12 })
                    .and_then(|s| s.solve_deflection(dd, None))
                    .unwrap_or_else(|e| panic!("{name} {input:?} moved by {h:e}: {e}"))
                    .force
            };
            let h = 2e-3 * size(&p, input);
            let d = |h: f64| (force_at(h) - force_at(-h)) / (2.0 * h);
            let (d1, d2) = (d(h), d(0.5 * h));
            let want = (4.0 * d2 - d1) / 3.0 * sigma;
            let floor = 1e-9 * state.force.abs();
            assert!(
                (d2 - d1).abs() / 3.0 * sigma < 0.2e-4 * want.abs() + floor,
                "{name} {input:?}: the re-solves themselves disagree"
            );
            let (cs, cq) = (
                shooting[input as usize] * sigma,
                quadrature[input as usize] * sigma,
            );
            eprintln!(
                "{name} {input:?} at dD = {dd:.4e}: quadrature {:+.5e} pN, shooting {:+.5e} pN, re-solves {:+.5e} pN",
                cq * 1e12,
                cs * 1e12,
                want * 1e12
            );
            for (route, c) in [("quadrature", cq), ("shooting", cs)] {
                assert!(
                    (c - want).abs() <= 1e-4 * want.abs() + floor,
                    "{name} {input:?} ({route}): {c:e} N against re-solves {want:e} N"
                );
            }
            assert!(
                (cq - cs).abs() <= 1e-4 * cs.abs() + floor,
                "{name} {input:?}: quadrature {cq:e} N, shooting {cs:e} N"
            );
            n += 1;
        }
        assert!(n >= 3, "{name}: {n} inputs checked");
    }
}

/// k_eq29's budget (`Propagation::stiffness_budget`, the `bfp stiffness`
/// and recompute_stiffness uncertainty) against Richardson-extrapolated
/// central differences of Eq. 29 at the f = 0 state of a fresh solver per
/// moved input, for every input and every route: the pressure offset and
/// the length scale by their scaling laws where the shape scales, by the
/// closure with K_A or adhesion; the series spring and the piezo zero give
/// 0 (the cell's own spring does not see them).
#[test]
fn k_eq29_budget_against_central_differences() {
    let cases = [
        ("example", example()),
        (
            "K_A at 2 dp_ref",
            Params {
                area_modulus: 0.5,
                reference_pressure: example().pressure,
                pressure: 2.0 * example().pressure,
                ..example()
            },
        ),
        (
            "adhesion",
            Params {
                contact: Contact::Free,
                adhesion_energy: 5e-5,
                ..example()
            },
        ),
        (
            "series spring",
            Params {
                series_stiffness: 2e-3,
                ..example()
            },
        ),
    ];
    for (name, p) in cases {
        let sigmas = all_sigmas(&p);
        let solver = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
        let k0 = solver.zero_force_geometry().k_eq29();
        let prop = Propagation::new(&solver, &sigmas, p.piezo_sign)
            .unwrap()
            .expect("sigmas given");
        let budget = prop.stiffness_budget(k0);
        let k_moved = |input, h| {
            solver_moved(&p, 0.0, input, h)
                .0
                .zero_force_geometry()
                .k_eq29()
        };
        let mut sum = 0.0;
        let mut n = 0;
        for (input, c) in budget.entries() {
            let sigma = sigmas.get(input);
            let h = 2e-3 * size(&p, input);
            let d = |h: f64| (k_moved(input, h) - k_moved(input, -h)) / (2.0 * h);
            let (d1, d2) = (d(h), d(0.5 * h));
            let want = (4.0 * d2 - d1) / 3.0 * sigma;
            let floor = 1e-7 * k0;
            eprintln!(
                "{name} k_eq29 {input:?}: {c:+.4e} N/m, reference {want:+.4e} N/m, rel {:.1e}",
                (c - want).abs() / want.abs()
            );
            assert!(
                (c - want).abs() <= 1e-4 * want.abs() + floor,
                "{name} {input:?}: k_eq29 contribution {c:e} N/m, central differences {want:e} N/m"
            );
            sum += c * c;
            n += 1;
        }
        assert_eq!(
            n,
            Input::ALL.iter().filter(|&&i| sigmas.get(i) > 0.0).count(),
            "{name}: one entry per input with a sigma"
        );
        assert!(budget.force_uncertainty > 0.0);
        assert!((budget.force_uncertainty - sum.sqrt()).abs() <= 1e-12 * sum.sqrt());
    }
}

/// The issue's table, one input at a time on the example cell at dD =
/// 4.3658e-7 m (250 pN): the linear contributions have the sign and the size
/// of the finite changes it lists (+43.7, -10.2, +12.0, 0.0, +2.0 pN).
#[test]
fn issue_table_sign_and_size() {
    let p = example();
    let sigmas = Sigmas {
        pipette_radius: 0.1e-6,
        cell_radius: 0.1e-6,
        contact_radius: 0.1e-6,
        projection_length: 0.2e-6,
        pressure: 2.0,
        ..Sigmas::default()
    };
    let solver = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let x = 4.3658e-7;
    let state = solver.solve_displacement(x, None).unwrap();
    assert!(
        (state.force - 250e-12).abs() < 0.01e-12,
        "{:e}",
        state.force
    );
    let budget = Propagation::new(&solver, &sigmas, 1.0)
        .unwrap()
        .unwrap()
        .budget(&solver, &state)
        .unwrap();
    for (input, sigma) in sigmas.given() {
        // The finite change the issue measured, recomputed here.
        let finite = force_moved(&p, x, input, sigma) - state.force;
        let linear = budget.contribution(input);
        eprintln!(
            "{input:?}: linear {:+.2} pN, finite {:+.2} pN",
            linear * 1e12,
            finite * 1e12
        );
        if finite.abs() < 0.05e-12 {
            assert!(linear.abs() < 0.05e-12, "{input:?}: {linear:e}");
        } else {
            assert!(
                linear.signum() == finite.signum() && (linear / finite - 1.0).abs() < 0.1,
                "{input:?}: linear {linear:e} N, finite change {finite:e} N"
            );
        }
    }
    let issue = [
        (Input::PipetteRadius, 43.7e-12),
        (Input::CellRadius, -10.2e-12),
        (Input::ContactRadius, 12.0e-12),
        (Input::ProjectionLength, 0.0),
        (Input::Pressure, 2.0e-12),
    ];
    for (input, change) in issue {
        let finite = force_moved(&p, x, input, sigmas.get(input)) - state.force;
        assert!(
            (finite - change).abs() < 0.06e-12,
            "{input:?}: {finite:e} vs the issue's {change:e}"
        );
    }
}

/// The keys: every `*_sigma` is a parameter, validated, and written back.
#[test]
fn sigma_keys_are_parameters() {
    let mut p = example();
    for input in Input::ALL {
        let key = format!("{}_sigma", input.name());
        assert_eq!(p.get(&key), Ok(ParamValue::Double(0.0)), "{key}");
        assert!(p.set(&key, ParamValue::Double(-1.0)).is_err(), "{key} < 0");
        assert!(
            p.set(&key, ParamValue::Double(f64::NAN)).is_err(),
            "{key} NaN"
        );
    }
    p.set("pipette_radius_sigma", ParamValue::Double(1e-7))
        .unwrap();
    assert_eq!(p.sigmas.pipette_radius, 1e-7);
    // An option's sigma needs the option.
    let err = p
        .set("area_modulus_sigma", ParamValue::Double(0.01))
        .unwrap_err();
    assert!(err.to_string().contains("needs area_modulus > 0"), "{err}");
    let yaml = p.to_yaml("bfp_force_node");
    assert!(yaml.contains("pipette_radius_sigma: 1.0e-7"), "{yaml}");
    let back = Params::from_yaml(&yaml, bfp_force::scene::Reader::Cli).unwrap();
    assert_eq!(back, p);
}

/// The scenes of the table tests: the example pull and push, a K_A cell
/// away from its reference pressure (tables over pressure), a cantilever
/// push with a series spring, a glued pull with one; every input's sigma.
fn table_cases() -> Vec<(&'static str, Params)> {
    let cases = [
        ("example", example()),
        (
            "K_A at 2 dp_ref",
            Params {
                area_modulus: 0.5,
                reference_pressure: example().pressure,
                pressure: 2.0 * example().pressure,
                ..example()
            },
        ),
        (
            "cantilever push",
            Params {
                contact: Contact::Free,
                area_modulus: 0.5,
                series_stiffness: 7.1e-3,
                ..example()
            },
        ),
        (
            "glued pull, series spring",
            Params {
                series_stiffness: 2e-3,
                ..example()
            },
        ),
    ];
    cases
        .into_iter()
        .map(|(name, p)| {
            let sigmas = all_sigmas(&p);
            (name, Params { sigmas, ..p })
        })
        .collect()
}

/// Ten displacements to 0.9 of the push limit and, for a glued cell, ten to
/// 0.9 f_max, of `solver`'s scene at its pressure.
fn table_displacements(solver: &Solver) -> Vec<f64> {
    let reach = 0.9;
    let mut xs = Vec::new();
    if let Some(l) = solver.push_limit() {
        let lo = solver
            .displacement_end_state()
            .map(|s| s.displacement)
            .unwrap_or(l.state.displacement);
        xs.extend((1..=10).map(|i| reach * lo * i as f64 / 10.0));
    }
    if solver.scene().contact == Contact::Fixed {
        let fmax = solver.force_limit().unwrap().state.force;
        let to = solver.solve_force(reach * fmax).unwrap().displacement;
        xs.extend((1..=10).map(|i| to * i as f64 / 10.0));
    }
    xs
}

/// The table tier's sigma_f and every budget entry against the exact
/// tier's, within 1 % of sigma_f, at each of `xs`.
fn assert_table_matches_exact(
    name: &str,
    table: &mut Estimator,
    exact: &mut Estimator,
    xs: &[f64],
) {
    assert!(!xs.is_empty(), "{name}: no displacement to compare at");
    for &x in xs {
        let (t, e) = (table.estimate(x), exact.estimate(x));
        assert_eq!(t.tier, Tier::Table, "{name} at {x:e}: {}", t.message);
        let (bt, be) = (table.budget(&t).unwrap(), exact.budget(&e).unwrap());
        let sigma = e.force_uncertainty;
        assert!(sigma > 0.0 && sigma == be.force_uncertainty);
        assert!(
            (t.force_uncertainty - sigma).abs() <= 1e-2 * sigma,
            "{name} at {x:e}: table {:e}, exact {sigma:e}",
            t.force_uncertainty
        );
        for (input, c) in be.entries() {
            assert!(
                (bt.contribution(input) - c).abs() <= 1e-2 * sigma,
                "{name} at {x:e} {input:?}: table {:e}, exact {c:e}",
                bt.contribution(input)
            );
        }
    }
}

fn estimators(p: &Params) -> (Estimator, Estimator) {
    let at = |tier| Estimator::new(&Params { tier, ..p.clone() }).unwrap();
    (at(Tier::Table), at(Tier::Exact))
}

/// The table tier's force_uncertainty (and every budget entry) equals the
/// exact tier's within 1 % of sigma_f along each scene's range: pull to
/// 0.9 f_max, push to 0.9 of the push limit.
#[test]
fn table_uncertainty_matches_exact() {
    for (name, p) in table_cases() {
        let (mut table, mut exact) = estimators(&p);
        let xs = table_displacements(exact.solver());
        assert_table_matches_exact(name, &mut table, &mut exact, &xs);
    }
}

/// The same after the suction moves to 1.4 times where the tables were
/// built: a constant-area table rescaled with its carried derivatives
/// (their dp scaling is what is checked), a K_A one built anew for the
/// pressure; the exact tier's propagation moves with the solver. A
/// derivative left at the build pressure (29 % low here) passed the
/// test above (issue 17 mutation check).
#[test]
fn table_uncertainty_matches_exact_after_a_pressure_change() {
    for (name, p) in table_cases() {
        let (mut table, mut exact) = estimators(&p);
        let moved = 1.4 * p.pressure;
        table.set_pressure(moved).unwrap();
        table.fill_tables(8).unwrap();
        exact.set_pressure(moved).unwrap();
        let xs = table_displacements(exact.solver());
        assert_table_matches_exact(&format!("{name} at 1.4 dp"), &mut table, &mut exact, &xs);
    }
}

/// Monte Carlo against the linear propagation at small sigmas (a tenth of
/// a lab's): the std within 5 % plus three standard errors, the mean
/// within three standard errors of the force; and at a lab's sigmas near
/// f_max the estimate says the linear sigma is not to be trusted.
#[test]
fn monte_carlo_agrees_with_linear_at_small_sigmas() {
    let small = |p: &Params| {
        let s = all_sigmas(p);
        Sigmas {
            pipette_radius: 0.1 * s.pipette_radius,
            cell_radius: 0.1 * s.cell_radius,
            contact_radius: 0.1 * s.contact_radius,
            projection_length: 0.1 * s.projection_length,
            pressure: 0.1 * s.pressure,
            area_modulus: 0.1 * s.area_modulus,
            adhesion_energy: 0.1 * s.adhesion_energy,
            series_stiffness: 0.1 * s.series_stiffness,
            piezo_zero: 0.1 * s.piezo_zero,
            length_scale: 0.1 * s.length_scale,
        }
    };
    for (name, p, x) in [
        ("example pull", example(), 4.3658e-7),
        (
            "cantilever push",
            Params {
                contact: Contact::Free,
                area_modulus: 0.5,
                series_stiffness: 7.1e-3,
                ..example()
            },
            -4e-7,
        ),
    ] {
        let p = Params {
            sigmas: small(&p),
            tier: Tier::Exact,
            ..p
        };
        let mut e = Estimator::new(&p).unwrap();
        let est = e.estimate(x);
        let sigma = est.force_uncertainty;
        let n = 500;
        let mc = monte_carlo(&p, x, n, 7, SolveOptions::default(), || {});
        assert_eq!((mc.mc_refused, mc.mc_no_state), (0, 0), "{name}");
        let se_std = sigma / (2.0 * n as f64).sqrt();
        assert!(
            (mc.mc_std - sigma).abs() < 0.05 * sigma + 3.0 * se_std,
            "{name}: MC std {:e}, linear {sigma:e}",
            mc.mc_std
        );
        assert!(
            (mc.mc_mean - est.force).abs() < 3.0 * sigma / (n as f64).sqrt(),
            "{name}: MC mean {:e}, force {:e}",
            mc.mc_mean,
            est.force
        );
        assert!(mc.mc_p2_5 < est.force && est.force < mc.mc_p97_5);
        assert!(disagreement(&mc, est.force, sigma).is_none(), "{name}");
        // A broken sigma is caught by the same comparison.
        assert!(
            disagreement(&mc, est.force, 1.3 * sigma).is_some(),
            "{name}"
        );
    }
    // Near f_max at a lab's sigmas: the note, and draws past f_max.
    let p = Params {
        sigmas: all_sigmas(&example()),
        tier: Tier::Exact,
        ..example()
    };
    let solver = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let fmax = solver.force_limit().unwrap().state.force;
    let x = solver.solve_force(0.9 * fmax).unwrap().displacement;
    let est = Estimator::new(&p).unwrap().estimate(x);
    assert!(
        est.uncertainty_note
            .is_some_and(|n| n.contains("force maximum")),
        "{est:?}"
    );
}

/// The Monte Carlo's draws (`uncertainty::draw`) against their definition,
/// by their sample statistics over 4000 draws (no solve): every input's
/// offset has mean 0 and standard deviation its sigma (within 5 %, 4.5
/// standard errors), the pressure offset moves the suction and the
/// reference pressure alike, the piezo zero moves the displacement by
/// -sign e, and the length scale is one factor on all four lengths. The
/// Monte Carlo test above compares with the linear sigma at a tolerance
/// (14 % at n = 500) that a minor input's sigma doubled passes.
#[test]
fn monte_carlo_draws_have_the_sigmas_of_the_scene() {
    let p = Params {
        area_modulus: 0.5,
        adhesion_energy: 5e-5,
        series_stiffness: 2e-3,
        piezo_sign: -1.0,
        contact: Contact::Free,
        ..example()
    };
    let all = all_sigmas(&p);
    let n = 4000;
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var.sqrt())
    };
    // Without the length scale: each input's offset on its own.
    let p1 = Params {
        sigmas: Sigmas {
            length_scale: 0.0,
            ..all
        },
        ..p.clone()
    };
    let x0 = 3e-7;
    let mut noise = Noise::new(11);
    let mut offsets: Vec<Vec<f64>> = vec![Vec::new(); 10];
    for _ in 0..n {
        let (q, x) = draw(&p1, x0, &mut noise);
        assert!(!q.sigmas.any(), "the drawn scene carries no sigmas");
        let dp = q.pressure - p1.pressure;
        assert!(
            (q.reference_pressure - p1.reference_pressure() - dp).abs() <= 1e-9 * p1.pressure,
            "the pressure offset moves both readings"
        );
        for (input, d) in [
            (Input::PipetteRadius, q.pipette_radius - p1.pipette_radius),
            (Input::CellRadius, q.cell_radius - p1.cell_radius),
            (Input::ContactRadius, q.contact_radius - p1.contact_radius),
            (
                Input::ProjectionLength,
                q.projection_length - p1.projection_length,
            ),
            (Input::Pressure, dp),
            (Input::AreaModulus, q.area_modulus - p1.area_modulus),
            (
                Input::AdhesionEnergy,
                q.adhesion_energy - p1.adhesion_energy,
            ),
            (
                Input::SeriesStiffness,
                q.series_stiffness - p1.series_stiffness,
            ),
            // X = sign (z - z0), the true zero z0 + e: X - sign e.
            (Input::PiezoZero, -(x - x0) / p1.piezo_sign),
        ] {
            offsets[input as usize].push(d);
        }
    }
    for input in Input::ALL {
        let sigma = p1.sigmas.get(input);
        let v = &offsets[input as usize];
        if sigma == 0.0 {
            assert!(
                v.iter().all(|&d| d == 0.0),
                "{input:?} without a sigma moved"
            );
            continue;
        }
        let (m, sd) = stats(v);
        assert!(
            (sd / sigma - 1.0).abs() <= 0.05,
            "{input:?}: drawn std {sd:e}, sigma {sigma:e}"
        );
        assert!(
            m.abs() <= 4.5 * sigma / (n as f64).sqrt(),
            "{input:?}: drawn mean offset {m:e}, sigma {sigma:e}"
        );
    }
    // The length scale alone: one factor on the four lengths.
    let p2 = Params {
        sigmas: Sigmas {
            length_scale: all.length_scale,
            ..Sigmas::default()
        },
        ..p.clone()
    };
    let mut noise = Noise::new(12);
    let mut factors = Vec::new();
    for _ in 0..n {
        let (q, x) = draw(&p2, x0, &mut noise);
        assert_eq!(x, x0);
        let f = q.pipette_radius / p2.pipette_radius;
        for (a, b) in [
            (q.cell_radius, p2.cell_radius),
            (q.contact_radius, p2.contact_radius),
            (q.projection_length, p2.projection_length),
        ] {
            assert!((a / b - f).abs() <= 1e-12, "one factor on every length");
        }
        assert_eq!(q.pressure, p2.pressure);
        factors.push(f - 1.0);
    }
    let (m, sd) = stats(&factors);
    let sigma = all.length_scale;
    assert!((sd / sigma - 1.0).abs() <= 0.05, "length scale: std {sd:e}");
    assert!(
        m.abs() <= 4.5 * sigma / (n as f64).sqrt(),
        "length scale: mean {m:e}"
    );
}
