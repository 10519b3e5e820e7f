//! The tiers keep their promises: every estimate's error bound holds against
//! the exact force, the table meets 1e-6 on the example cell up to 0.95 f_max,
//! a pressure change rescales a constant-area table and rebuilds a K_A one.

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, SolveOptions, Solver};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{exact_error_bound, Estimator, Status, TableOptions};

/// The shooting's forces at a tight tolerance (the other method than the
/// exact tier's quadrature), each with its own error bound.
fn reference(params: &Params, xs: &[f64]) -> Vec<(f64, f64)> {
    let s = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions { tolerance: 1e-12 },
    )
    .expect("scene");
    let mut prev = None;
    xs.iter()
        .map(|&x| {
            let st = s
                .solve_displacement(x, prev.as_ref())
                .expect("reference solve");
            let f = (st.force, exact_error_bound(&s, st.force, st.stiffness));
            prev = Some(st);
            f
        })
        .collect()
}

fn check_bounds(params: &Params, xs: &[f64]) {
    let want = reference(params, xs);
    for tier in [Tier::Linear, Tier::Table, Tier::Exact, Tier::Auto] {
        let mut p = params.clone();
        p.tier = tier;
        let mut e = Estimator::new(&p).expect("estimator");
        for (&x, &(f, reference_bound)) in xs.iter().zip(&want) {
            let est = e.estimate(x);
            assert!(est.valid, "{tier} at {x:e}: {}", est.message);
            assert!(
                (est.force - f).abs() <= est.error_bound + reference_bound,
                "{tier} at {x:e}: error {:e} > bound {:e} + the reference's {reference_bound:e}",
                (est.force - f).abs(),
                est.error_bound
            );
            if tier == Tier::Auto {
                assert!(
                    (est.force - f).abs() <= p.error_budget * f.abs(),
                    "auto over budget at {x:e}"
                );
            }
            assert_ne!(
                est.tier,
                Tier::Auto,
                "an estimate names the tier that made it"
            );
        }
    }
}

#[test]
fn bounds_hold_on_the_example_pull() {
    let p = Params::default();
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).expect("scene");
    let fold = s.force_limit().expect("f_max").state.deflection;
    let xs: Vec<f64> = (1..=120)
        .map(|i| -0.5e-6 + (fold + 0.5e-6) * i as f64 / 120.0)
        .collect();
    check_bounds(&p, &xs);
}

#[test]
fn bounds_hold_on_a_cantilever_push_with_area_stretch() {
    let p = Params {
        contact: Contact::Free,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        ..Params::default()
    };
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).expect("scene");
    let limit = s.push_limit().expect("push limit").state.displacement;
    let xs: Vec<f64> = (1..=80).map(|i| 0.99 * limit * i as f64 / 80.0).collect();
    check_bounds(&p, &xs);
}

/// A tight table (target 1e-9) holds its bound between its nodes, not only
/// at their midpoints, on a dense sweep against the quadrature at 1e-14
/// solved cold (tests/exact_bound.rs checks it against the shooting; the
/// shooting's own floor, 100 tol k R0, is too coarse for 1e-9 near f = 0).
/// Node slopes from warm solves stopped at a Newton step of 1e-6 were good
/// to only about 1e-7: slope errors of one sign at both ends of an interval
/// vanish at its midpoint, where the build measures the error, and broke
/// the bound 2.3 times elsewhere (`bfp bench`, before the table's solves
/// were made as converged as cold ones).
#[test]
fn a_tight_table_holds_its_bound_between_its_nodes() {
    let p = Params {
        tier: Tier::Table,
        ..Params::default()
    };
    let options = TableOptions {
        target: 1e-9,
        ..TableOptions::default()
    };
    let mut e = Estimator::with_options(&p, options, SolveOptions::default()).expect("estimator");
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).expect("scene");
    let to = s
        .solve_force(0.95 * s.force_limit().expect("f_max").state.force)
        .expect("0.95 f_max");
    let truth = Roulette::with_tolerance(&p.model_scene(), p.pressure, 1e-14).expect("scene");
    let k29 = truth.zero_force_geometry().k_eq29();
    let mut worst: f64 = 0.0;
    for i in 1..=2000 {
        let x = to.deflection * i as f64 / 2000.0;
        let est = e.estimate(x);
        assert_eq!(est.tier, Tier::Table, "X = {x:e}: {}", est.message);
        let t = truth.solve_displacement(x).expect("the truth");
        let ratio = (est.force - t.force).abs() / (est.error_bound + truth.error_bound(&t, k29));
        assert!(
            ratio <= 1.0,
            "X = {x:e}: error {:e} > bound {:e}",
            (est.force - t.force).abs(),
            est.error_bound
        );
        worst = worst.max(ratio);
    }
    println!("worst error / bound {worst:.3}");
}

#[test]
fn table_meets_1e_6_up_to_095_fmax() {
    let p = Params {
        tier: Tier::Table,
        ..Params::default()
    };
    let mut e = Estimator::new(&p).expect("estimator");
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).expect("scene");
    let to = s
        .solve_force(0.95 * s.force_limit().expect("f_max").state.force)
        .expect("0.95 f_max");
    let xs: Vec<f64> = (1..=400)
        .map(|i| to.deflection * i as f64 / 400.0)
        .collect();
    let want = reference(&p, &xs);
    let worst = xs
        .iter()
        .zip(&want)
        .map(|(&x, &(f, _))| (e.estimate(x).force - f).abs() / f.abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-6, "table max relative error {worst:e}");
}

/// A pressure change never builds a table: a constant-area table rescales
/// at once; with K_A the exact tier answers (at the new pressure) until the
/// table the estimator asks for is built and added, then the table does.
#[test]
fn pressure_change_rescales_constant_area_and_rebuilds_area_stretch() {
    for area_modulus in [0.0, 0.5] {
        let p = Params {
            tier: Tier::Table,
            area_modulus,
            ..Params::default()
        };
        let mut e = Estimator::with_options(&p, TableOptions::default(), SolveOptions::default())
            .expect("estimator");
        let dp = 3.0 * p.pressure;
        e.set_pressure(dp).expect("new pressure");
        let q = Params {
            pressure: dp,
            ..p.clone()
        };
        let (want, reference_bound) = reference(&q, &[2e-7, 8e-7])[1];
        let check = |got: &bfp_force::tiers::Estimate| {
            assert!(
                (got.force - want).abs() <= got.error_bound + reference_bound,
                "K_A {area_modulus}: {:e} vs {want:e} ({:?})",
                got.force,
                got.tier
            );
            assert_eq!(got.pressure, dp);
        };
        let got = e.estimate(8e-7);
        check(&got);
        if area_modulus == 0.0 {
            assert_eq!(got.tier, Tier::Table);
            assert!(e.wanted_table().is_none());
        } else {
            assert_eq!(got.tier, Tier::Exact);
            assert_eq!(got.status, Status::TierFallback);
            let job = e.wanted_table().expect("a table for the new pressure");
            assert_eq!(job.pressure(), dp, "a jump is tabulated where it lands");
            e.add_table(job.run().expect("table"));
            let got = e.estimate(8e-7);
            assert_eq!(got.tier, Tier::Table);
            check(&got);
        }
    }
}

#[test]
fn past_the_fold_is_flagged_and_beyond_the_branch_is_no_solution() {
    let mut e = Estimator::new(&Params {
        tier: Tier::Exact,
        ..Params::default()
    })
    .expect("estimator");
    let end = e.solver().pull_end().expect("branch end");
    let fold = e.solver().force_limit().expect("f_max").state.deflection;
    let past = e.estimate(0.5 * (fold + end));
    assert!(past.valid && past.status == Status::PastForceMaximum && past.stiffness < 0.0);
    let beyond = e.estimate(1.01 * end);
    assert!(!beyond.valid && beyond.status == Status::NoSolution && beyond.force.is_nan());
}

#[test]
fn table_contact_radius_and_geometry_follow_the_exact_solve() {
    let p = Params {
        contact: Contact::Free,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        tier: Tier::Table,
        ..Params::default()
    };
    let mut e = Estimator::new(&p).expect("estimator");
    let s = Solver::new(
        &p.model_scene(),
        p.pressure,
        SolveOptions { tolerance: 1e-12 },
    )
    .expect("scene");
    let limit = s.push_limit().expect("push limit").state.displacement;
    let mut worst: f64 = 0.0;
    for i in 1..=60 {
        let x = 0.95 * limit * i as f64 / 60.0;
        let t = e.estimate(x);
        if t.tier != Tier::Table {
            continue;
        }
        let x_exact = s.solve_displacement(x, None).expect("exact");
        for (a, b) in [
            (t.contact_radius, x_exact.contact_radius),
            (t.curvature_radius, x_exact.curvature_radius),
            (t.projection_length, x_exact.projection_length),
            (t.tension, x_exact.tension),
        ] {
            worst = worst.max((a - b).abs() / b.abs());
        }
    }
    // Cubic Hermite with three-point slopes (linear interpolation was 5e-4 off).
    assert!(worst < 5e-6, "table geometry off by {worst:e} relative");
}

/// At the build pressure and between two tables over pressure, with a
/// cantilever in series, every sample of a ramp is answered by the tables:
/// X = dD + f/k holds for the
/// deflection found, and the force meets its bound against the shooting at
/// that pressure (the other exact method).
#[test]
fn between_two_tables_a_series_spring_answers_every_sample_of_a_ramp() {
    let p = Params {
        tier: Tier::Table,
        contact: Contact::Free,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        ..Params::default()
    };
    let mut e = Estimator::new(&p).expect("estimator");
    // At the build pressure (one table) first.
    let (lo, _) = bfp_force::tiers::displacement_domain(e.solver());
    for i in 1..=300 {
        let x = 0.97 * lo * i as f64 / 300.0;
        let est = e.estimate(x);
        assert_eq!(est.tier, Tier::Table, "X = {x:e}: {}", est.message);
        let closure = est.deflection + est.force / p.series_stiffness;
        assert!(
            (closure - x).abs() <= 1e-12 * x.abs(),
            "one table, X = {x:e}: dD + f/k = {closure:e}"
        );
    }
    // Tables at p, 1.03 p and where the gap between them is split; then a
    // pressure that none of them was built at.
    for factor in [1.03, 1.012, 1.006] {
        e.set_pressure(factor * p.pressure).expect("pressure");
        e.fill_tables(8).expect("tables");
    }
    let between = 1.009 * p.pressure;
    e.set_pressure(between).expect("pressure");
    assert!(e.table_count() >= 3, "{} tables", e.table_count());
    let lower = e.table().expect("a table in view").pressure();
    assert!(lower < between, "the lower table of two: {lower} Pa");
    let q = Params {
        pressure: between,
        ..p.clone()
    };
    let (lo, hi) = bfp_force::tiers::displacement_domain(e.solver());
    // A free contact is pushed only (its pull side is the f = 0 state).
    assert!(lo < 0.0 && hi == 0.0, "domain {lo:e}..{hi:e}");
    let xs: Vec<f64> = (1..=300).map(|i| 0.97 * lo * i as f64 / 300.0).collect();
    let want = reference(&q, &xs);
    for (&x, &(f, reference_bound)) in xs.iter().zip(&want) {
        let est = e.estimate(x);
        assert_eq!(est.tier, Tier::Table, "X = {x:e}: {}", est.message);
        let closure = est.deflection + est.force / p.series_stiffness;
        assert!(
            (closure - x).abs() <= 1e-12 * x.abs(),
            "X = {x:e}: dD + f/k = {closure:e}"
        );
        assert!(
            (est.force - f).abs() <= est.error_bound + reference_bound,
            "X = {x:e}: {:e} vs {f:e}, bound {:e}",
            est.force,
            est.error_bound
        );
    }
}
