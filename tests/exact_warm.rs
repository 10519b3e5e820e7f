//! The exact tier's warm start (issue 22): the quadrature solved from the
//! previous sample's state gives the state the cold solve gives (from the
//! f = 0 sphere and the stored branch), on every scene kind, for ramps
//! through f = 0, past the fold of a glued pull, up to the limits, for
//! samples in random order (warm starts from far away), and for every
//! controlled quantity; a target past a limit is the same error warm or
//! cold. The cold solve is itself checked against the shooting in
//! tests/second_method.rs, so this ties the served numbers to both.

use bfp_force::model::roulette::{Roulette, RouletteState};
use bfp_force::model::{Contact, ModelError, SolveOptions, Solver};
use bfp_force::scene::Params;
use bfp_force::tiers::displacement_domain;

/// Warm and cold agree to this (relative to the force scale): the warm
/// Newton stops at a step of 1e-6 R0, which leaves O(1e-12).
const AGREE: f64 = 1e-10;
/// The stiffness's agreement (see `same`).
const STIFFNESS_AGREE: f64 = 1e-5;

fn scenes() -> Vec<(&'static str, Params)> {
    vec![
        ("glued pull and push", Params::default()),
        (
            "free push",
            Params {
                contact: Contact::Free,
                ..Params::default()
            },
        ),
        (
            "free push, K_A, a cantilever in series",
            Params {
                contact: Contact::Free,
                area_modulus: 0.5,
                series_stiffness: 7.1e-3,
                ..Params::default()
            },
        ),
        (
            "adhesion, K_A, another pressure",
            Params {
                contact: Contact::Free,
                adhesion_energy: 2e-6,
                area_modulus: 0.5,
                pressure: 300.0,
                reference_pressure: 245.0,
                ..Params::default()
            },
        ),
        (
            "glued, K_A, a soft spring in series (snap-through)",
            Params {
                area_modulus: 0.5,
                series_stiffness: 1e-3,
                ..Params::default()
            },
        ),
        (
            "glued, wide pipette",
            Params {
                pipette_radius: 0.8 * Params::default().cell_radius,
                ..Params::default()
            },
        ),
    ]
}

fn same(
    what: &str,
    warm: &Result<RouletteState, ModelError>,
    cold: &Result<RouletteState, ModelError>,
    q: &Roulette,
    force: f64,
) {
    let scale = scale(q, force);
    // The stiffness against Eq. 29's (it passes 0 at the fold).
    let k29 = q.zero_force_geometry().k_eq29();
    match (warm, cold) {
        (Ok(w), Ok(c)) => {
            // The force: within the two solves' bounds of each other (the
            // warm one's carries its longer last Newton step), and to
            // AGREE of the force wherever that is looser.
            let bounds = q.error_bound(w, k29) + q.error_bound(c, k29);
            assert!(
                (w.force - c.force).abs() <= bounds.max(AGREE * scale),
                "{what}: force warm {:e} cold {:e}, bounds {bounds:e}",
                w.force,
                c.force
            );
            for (key, a, b, unit) in [
                ("deflection", w.deflection, c.deflection, 1e-6),
                ("contact_radius", w.contact_radius, c.contact_radius, 1e-6),
                ("tension", w.tension, c.tension, c.tension.abs()),
                (
                    "stiffness",
                    w.stiffness,
                    c.stiffness,
                    c.stiffness.abs().max(k29),
                ),
            ] {
                // The stiffness is the tangent at the last Newton iterate,
                // which a warm solve stops a step of up to 1e-6 (in R0)
                // earlier than a cold one: good to O(step), where the state
                // is to O(step^2) (measured: up to 2.4e-7 relative, 5.5e-6
                // at 1e-3 R0 from a free point contact, where the stiffness
                // changes fastest).
                let agree = if key == "stiffness" {
                    STIFFNESS_AGREE
                } else {
                    AGREE
                };
                assert!(
                    (a - b).abs() <= agree * unit.max(1e-300),
                    "{what}: {key} warm {a:e} cold {b:e}"
                );
            }
            assert_eq!(w.past_force_maximum, c.past_force_maximum, "{what}");
        }
        (Err(w), Err(c)) => assert_eq!(w.to_string(), c.to_string(), "{what}"),
        (w, c) => panic!("{what}: warm {w:?}, cold {c:?}"),
    }
}

/// A force scale: |f| or, near f = 0, the force of a 1 nm deflection.
fn scale(q: &Roulette, force: f64) -> f64 {
    force.abs().max(q.zero_force_geometry().k_eq29() * 1e-9)
}

#[test]
fn warm_solves_are_the_cold_ones_on_ramps_through_zero_and_to_the_limits() {
    for (name, p) in scenes() {
        let scene = p.model_scene();
        let q = Roulette::new(&scene, p.pressure).unwrap();
        let shooting = Solver::new(&scene, p.pressure, SolveOptions::default()).unwrap();
        let (lo, hi) = displacement_domain(&shooting);
        let lo = if lo.is_finite() { lo } else { -1e-6 };
        let hi = if hi.is_finite() { hi } else { 1e-6 };
        // From past the push end to past the pull end, through 0: the ends
        // are errors, warm and cold alike.
        let n = 400;
        let mut last: Option<RouletteState> = None;
        let mut warm_ok = 0;
        for i in 0..=n {
            let x = 1.01 * lo + (1.01 * hi - 1.01 * lo) * i as f64 / n as f64;
            let warm = q.solve_displacement_from(x, last.as_ref());
            let cold = q.solve_displacement(x);
            let f = cold.as_ref().map(|s| s.force).unwrap_or(0.0);
            same(&format!("{name}, X = {x:e}"), &warm, &cold, &q, f);
            if let Ok(s) = warm {
                warm_ok += 1;
                last = Some(s);
            }
        }
        assert!(
            warm_ok > n / 2,
            "{name}: only {warm_ok} of {n} samples solved"
        );
    }
}

#[test]
fn warm_solves_from_far_away_and_for_every_target_are_the_cold_ones() {
    for (name, p) in scenes() {
        let scene = p.model_scene();
        let q = Roulette::new(&scene, p.pressure).unwrap();
        let shooting = Solver::new(&scene, p.pressure, SolveOptions::default()).unwrap();
        let (lo, hi) = displacement_domain(&shooting);
        let lo = if lo.is_finite() { lo } else { -1e-6 };
        let hi = if hi.is_finite() { hi } else { 1e-6 };
        // A fixed shuffle of the domain (a multiplicative walk mod 101).
        let xs: Vec<f64> = (0..101)
            .map(|i| {
                let j = (i * 37) % 101;
                0.999 * lo + (0.999 * hi - 0.999 * lo) * j as f64 / 100.0
            })
            .collect();
        let mut last: Option<RouletteState> = None;
        for &x in &xs {
            let warm = q.solve_displacement_from(x, last.as_ref());
            let cold = q.solve_displacement(x);
            let f = cold.as_ref().map(|s| s.force).unwrap_or(0.0);
            same(&format!("{name}, shuffled X = {x:e}"), &warm, &cold, &q, f);
            if let Ok(s) = warm {
                last = Some(s);
            }
        }
        // Deflection and force targets, warm from the neighbouring state.
        let mut last: Option<RouletteState> = None;
        for i in 1..=60 {
            let d = 0.98 * lo * i as f64 / 60.0;
            let warm = q.solve_deflection_from(d, last.as_ref());
            let cold = q.solve_deflection(d);
            let f = cold.as_ref().map(|s| s.force).unwrap_or(0.0);
            same(&format!("{name}, dD = {d:e}"), &warm, &cold, &q, f);
            last = warm.ok().or(last);
        }
        let f_lo = q.push_limit().map(|s| s.force).unwrap_or(-1e-9);
        let mut last: Option<RouletteState> = None;
        for i in 1..=60 {
            let f = 0.98 * f_lo * i as f64 / 60.0;
            let warm = q.solve_force_from(f, last.as_ref());
            let cold = q.solve_force(f);
            same(&format!("{name}, f = {f:e}"), &warm, &cold, &q, f);
            last = warm.ok().or(last);
        }
    }
}

#[test]
fn a_warm_start_from_another_pressure_still_gives_this_pressures_state() {
    // K_A: the curve moves with the pressure; the previous sample's state
    // at the old pressure seeds the solve at the new one.
    let p = Params {
        area_modulus: 0.5,
        ..Params::default()
    };
    let scene = p.model_scene();
    let q = Roulette::new(&scene, p.pressure).unwrap();
    let from = q.solve_displacement(200e-9).unwrap();
    for factor in [0.98, 1.02, 1.5] {
        let moved = q.at_pressure(factor * p.pressure).unwrap();
        let warm = moved.solve_displacement_from(201e-9, Some(&from));
        let cold = Roulette::new(&scene, factor * p.pressure)
            .unwrap()
            .solve_displacement(201e-9);
        let f = cold.as_ref().unwrap().force;
        same(&format!("K_A at {factor} x dp"), &warm, &cold, &moved, f);
    }
}
