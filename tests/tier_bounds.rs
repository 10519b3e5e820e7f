//! Every tier's error bound holds against the second exact method (the
//! quadrature of src/model/roulette/, which shares nothing with the
//! shooting behind the tiers), for every contact kind, with and without K_A,
//! adhesion and a transducer in series, at the pressure the estimator was
//! built at and after pressure changes (issue 8: an adhesion table kept
//! across a pressure change was 2-10 % off with a 1e-7 bound).

use bfp_force::model::roulette::Roulette;
use bfp_force::model::Contact;
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{displacement_domain, Estimator};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError};

#[derive(Clone, Debug)]
struct Case {
    params: Params,
    /// Pressures to move to, as factors of the first.
    moves: Vec<f64>,
    /// Where in the displacement domain to sample, in (-1, 1).
    samples: Vec<f64>,
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..=hi.ln()).prop_map(f64::exp)
}

fn case() -> impl Strategy<Value = Case> {
    (
        (0usize..3, 0.3..0.55f64, 0.15..0.45f64, 3.0..6.0f64),
        (
            log_uniform(50.0, 2e3),
            any::<bool>(),
            log_uniform(20.0, 1e3),
            any::<bool>(),
        ),
        (log_uniform(1e-3, 0.06), log_uniform(0.3, 5.0), 0usize..4),
        prop::collection::vec(log_uniform(0.7, 1.4), 1..3),
        prop::collection::vec(-0.97..0.97f64, 8),
    )
        .prop_map(
            |(
                (kind, rp, rc, lp),
                (dp, stretch, ka, series),
                (g, k_ratio, tier),
                moves,
                samples,
            )| {
                let r0 = 3e-6;
                let sigma0 = 0.5 * dp * r0 * rp / (1.0 - rp);
                let k29 = 2.0 * std::f64::consts::PI * sigma0 / 3.0;
                let params = Params {
                    contact: if kind == 0 {
                        Contact::Fixed
                    } else {
                        Contact::Free
                    },
                    pipette_radius: rp * r0,
                    cell_radius: r0,
                    contact_radius: rc * r0,
                    projection_length: rp * r0 + lp * r0 / rp,
                    reference_pressure: dp,
                    pressure: dp,
                    area_modulus: if stretch { ka * sigma0 } else { 0.0 },
                    adhesion_energy: if kind == 2 { 2.0 * sigma0 * g } else { 0.0 },
                    series_stiffness: if series { k_ratio * k29 } else { 0.0 },
                    tier: [Tier::Linear, Tier::Table, Tier::Exact, Tier::Auto][tier],
                    ..Params::default()
                };
                Case {
                    params,
                    moves,
                    samples,
                }
            },
        )
}

/// Samples the displacement domain of the estimator's current pressure and
/// holds each valid estimate to its bound against the quadrature there.
fn check_at(c: &Case, e: &mut Estimator) -> Result<usize, TestCaseError> {
    let pressure = e.pressure();
    let truth =
        Roulette::with_tolerance(&e.params().model_scene(), pressure, 1e-12).map_err(|err| {
            TestCaseError::fail(format!("quadrature at {pressure} Pa: {err} ({c:?})"))
        })?;
    let (lo, hi) = displacement_domain(e.solver());
    let mut checked = 0;
    // Walk out from 0 on each side, as an experiment does.
    let mut xs: Vec<f64> = c
        .samples
        .iter()
        .map(|&u| {
            let end = if u < 0.0 { lo } else { hi };
            let end = if end.is_finite() { end } else { 0.0 };
            u.abs() * end
        })
        .collect();
    xs.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    for x in xs {
        let est = e.estimate(x);
        prop_assert!(
            est.pressure == pressure,
            "the estimate reports the pressure its model is for"
        );
        if !est.valid {
            continue;
        }
        let Ok(t) = truth.solve_displacement(x) else {
            // An answer where the quadrature has none: only inside the
            // quadrature's own resolution of a limit.
            return Err(TestCaseError::fail(format!(
                "{} at X = {x:e}, {pressure} Pa: f = {:e} where the quadrature has no state ({c:?})",
                est.tier, est.force
            )));
        };
        // The quadrature's own error, far below any tier's bound.
        let slack = 1e-10 * t.force.abs() + 1e-22;
        let err = (est.force - t.force).abs();
        prop_assert!(
            err <= est.error_bound + slack,
            "{} at X = {x:e}, {pressure} Pa: error {err:e} > bound {:e} (f = {:e}, true {:e}) ({c:?})",
            est.tier,
            est.error_bound,
            est.force,
            t.force
        );
        if est.tier != bfp_force::scene::Tier::Linear {
            let rc_err = (est.contact_radius - t.contact_radius).abs();
            prop_assert!(
                rc_err <= 1e-5 * t.contact_radius.max(1e-3 * c.params.cell_radius),
                "{} at X = {x:e}, {pressure} Pa: contact radius {:e}, true {:e} ({c:?})",
                est.tier,
                est.contact_radius,
                t.contact_radius
            );
        }
        checked += 1;
    }
    Ok(checked)
}

fn check(c: Case) -> Result<(), TestCaseError> {
    let Ok(mut e) = Estimator::new(&c.params) else {
        return Err(TestCaseError::reject("no estimator for this scene"));
    };
    let mut checked = check_at(&c, &mut e)?;
    for &m in &c.moves {
        let p = c.params.pressure * m;
        if e.set_pressure(p).is_err() {
            continue;
        }
        prop_assert_eq!(e.pressure(), p);
        // What serves a new pressure at once (the exact tier, or a table
        // that rescales), then after the tables it asks for are built.
        checked += check_at(&c, &mut e)?;
        if e.fill_tables(8).is_ok() {
            checked += check_at(&c, &mut e)?;
        }
    }
    prop_assert!(checked > 0, "no estimate checked ({c:?})");
    Ok(())
}

proptest! {
    #![proptest_config(Config {
        cases: 96,
        rng_seed: RngSeed::Fixed(20261208),
        failure_persistence: None,
        max_shrink_iters: 32,
        ..Config::default()
    })]

    #[test]
    fn every_bound_holds_after_pressure_changes(c in case()) {
        check(c)?;
    }
}

/// The case: the adhesion scene moved to 150 Pa and 400 Pa; the
/// table's forces were 2-10 % off with bounds of 1e-8..1e-7, its contact
/// radius did not move, and at 400 Pa it answered deflections the exact
/// solve has no solution for.
#[test]
fn adhesion_table_after_a_pressure_change() {
    let params = Params::load(
        std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/launch_config/adhesion.yaml"
        )),
        bfp_force::scene::Reader::Cli,
    )
    .expect("adhesion.yaml");
    for tier in [Tier::Table, Tier::Auto] {
        let mut e = Estimator::new(&Params {
            tier,
            ..params.clone()
        })
        .expect("estimator");
        let rc_before = e.estimate(-2e-7).contact_radius;
        for p in [150.0, 400.0] {
            e.set_pressure(p).expect("pressure");
            let truth = Roulette::with_tolerance(&e.params().model_scene(), p, 1e-12).unwrap();
            let (lo, hi) = displacement_domain(e.solver());
            for i in 1..40 {
                let x = lo + (hi - lo) * i as f64 / 40.0;
                let est = e.estimate(x);
                match truth.solve_displacement(x) {
                    Ok(t) => {
                        assert!(est.valid, "{tier} {p} Pa X = {x:e}: {}", est.message);
                        assert!(
                            (est.force - t.force).abs() <= est.error_bound + 1e-10 * t.force.abs(),
                            "{tier} {p} Pa X = {x:e}: {:e} vs {:e}, bound {:e}",
                            est.force,
                            t.force,
                            est.error_bound
                        );
                    }
                    Err(_) => assert!(
                        !est.valid,
                        "{tier} {p} Pa X = {x:e}: answered {:e} where there is no state",
                        est.force
                    ),
                }
            }
            let rc = e.estimate(-2e-7).contact_radius;
            assert!(
                (rc - rc_before).abs() > 1e-3 * rc_before,
                "the contact radius moves with the pressure ({rc_before:e} -> {rc:e})"
            );
        }
    }
}

/// A transducer's pressure: noise of a few tenths of a pascal and a slow
/// drift around 245 Pa, for a K_A scene and an adhesive one. After the first
/// moves the tables over pressure serve every sample by interpolation in
/// pressure; every bound holds against the quadrature at each estimate's
/// own pressure.
#[test]
fn noisy_and_drifting_pressure_keeps_every_bound() {
    let scenes = [
        Params {
            contact: Contact::Free,
            area_modulus: 0.5,
            series_stiffness: 7.1e-3,
            ..Params::default()
        },
        Params {
            contact: Contact::Free,
            adhesion_energy: 2e-6,
            ..Params::default()
        },
        Params {
            area_modulus: 0.5,
            ..Params::default()
        },
    ];
    for params in scenes {
        for tier in [Tier::Table, Tier::Auto, Tier::Linear] {
            let mut e = Estimator::new(&Params {
                tier,
                ..params.clone()
            })
            .unwrap();
            let (mut tabled, mut checked) = (0, 0);
            let mut rng = 12345u64;
            let mut uniform = || {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (rng >> 11) as f64 / (1u64 << 53) as f64
            };
            for step in 0..40 {
                let drift = 1.0 + 0.01 * (step as f64 / 40.0);
                let p = 245.16625 * drift + 0.5 * (uniform() - 0.5) * 2.0;
                e.set_pressure(p).unwrap();
                e.fill_tables(8).unwrap();
                let truth = Roulette::with_tolerance(&e.params().model_scene(), p, 1e-12).unwrap();
                let (lo, hi) = displacement_domain(e.solver());
                let hi = if hi.is_finite() { hi } else { 0.0 };
                for u in [-0.9, -0.5, -0.1, 0.3, 0.8] {
                    let x = if u < 0.0 { -u * lo } else { u * hi };
                    if x == 0.0 {
                        continue;
                    }
                    let est = e.estimate(x);
                    assert_eq!(est.pressure, p);
                    let t = truth.solve_displacement(x).unwrap();
                    assert!(est.valid, "{tier} {p} Pa X = {x:e}: {}", est.message);
                    assert!(
                        (est.force - t.force).abs() <= est.error_bound + 1e-10 * t.force.abs(),
                        "{tier} {p} Pa X = {x:e}: {:e} vs {:e}, bound {:e} ({:?})",
                        est.force,
                        t.force,
                        est.error_bound,
                        est.tier
                    );
                    checked += 1;
                    if est.tier == Tier::Table {
                        tabled += 1;
                    }
                }
            }
            if tier == Tier::Table {
                assert!(
                    tabled * 10 >= checked * 9,
                    "{tabled} of {checked} answered by the tables"
                );
            }
            assert!(
                e.table_count() >= 2,
                "tables over pressure: {}",
                e.table_count()
            );
        }
    }
}
