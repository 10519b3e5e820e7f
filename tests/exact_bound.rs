//! The exact tier's error bound against its true error (issues 16, 22): at
//! several tolerances, the force of the exact tier (the quadrature,
//! src/model/roulette/, warm from the previous sample) against the true
//! force on scenes of every kind. The true force is the quadrature at
//! 1e-14, and it is itself checked against the other method (the ODE
//! shooting at 1e-12) within the shooting's bound at every sample. The bound
//! must hold (true / bound <= 1), must not be absurdly loose on any scene
//! (its worst true / bound at least MIN_WORST_PER_SCENE), and is nearly
//! reached where it is tightest (worst true / bound at least MIN_WORST), so
//! a bound several times smaller than the one the tier reports is broken.
//! The shooting (the tables' run-time check) is held to its own bound the
//! same way, warm from the previous sample.
//!
//! Measured (2026-12-23, this file's samples, printed with --nocapture):
//! worst true / bound 3.0e-3 to 5.0e-2 at tolerance 1e-10 (the tier's
//! default; highest on the adhesive K_A scenes), 4e-6 to 8e-5 at 1e-8 and
//! 6e-9 to 8e-6 at 1e-6: the bound's tol^1.5 law is what the hardest sweeps
//! of `bfp bench` need (22-33 tol^1.5 on the Fig. 4 cantilever sweep out to
//! its push limit), far above what these samples meet at loose tolerances.
//! The shooting's: 1.5e-3 to 4.9e-2 at every tolerance.

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, SolveOptions};
use bfp_force::model::{Solver, State};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{displacement_domain, exact_error_bound, Estimator, TableOptions};

const TOLERANCES: [f64; 3] = [1e-6, 1e-8, 1e-10];

/// Least worst true / bound of every scene: the bound within a factor 1000.
const MIN_WORST_PER_SCENE: f64 = 1e-3;
/// Least worst true / bound over all scenes.
const MIN_WORST: f64 = 0.02;

/// An adhesive free contact with K_A (random scenes where the bound was
/// tightest), with a spring in series or not.
fn adhesive(values: [f64; 9]) -> Params {
    let [rp, r0, rc, lp, dp_ref, dp, ka, gamma, k] = values;
    Params {
        contact: Contact::Free,
        pipette_radius: rp,
        cell_radius: r0,
        contact_radius: rc,
        projection_length: lp,
        reference_pressure: dp_ref,
        pressure: dp,
        area_modulus: ka,
        adhesion_energy: gamma,
        series_stiffness: k,
        ..Params::default()
    }
}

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
            "free push, K_A, a cantilever in series (Fig. 4)",
            Params {
                contact: Contact::Free,
                area_modulus: 0.5,
                series_stiffness: 7.1e-3,
                ..Params::default()
            },
        ),
        (
            "glued, K_A, a cantilever in series",
            Params {
                area_modulus: 0.5,
                series_stiffness: 1e-3,
                ..Params::default()
            },
        ),
        (
            "adhesive, soft K_A, low suction",
            adhesive([
                1.7628969422144563e-6,
                3.5453760775113228e-6,
                3.545376077511323e-7,
                3.1860135905657364e-5,
                17.36699382550052,
                14.348819947936544,
                3.980143925697075e-4,
                3.223919506301128e-8,
                0.0,
            ]),
        ),
        (
            "adhesive, stiff K_A, high suction",
            adhesive([
                3.037146544889362e-6,
                5.5360978444281096e-6,
                5.536097844428109e-7,
                6.691576110403069e-5,
                2219.5271671297355,
                1518.0710819300234,
                5.333372349212078,
                5.566150948329213e-6,
                0.0,
            ]),
        ),
        (
            "adhesive, K_A, a spring in series",
            adhesive([
                1.5219348367289931e-6,
                1.9711554498565116e-6,
                1.9711554498565118e-7,
                1.411498934763484e-5,
                2747.6623565545005,
                3086.3776692508163,
                0.6485559320281233,
                7.994382373264421e-6,
                2.2748722009660636e-2,
            ]),
        ),
    ]
}

/// Fractions of each side of the displacement domain, walked outwards from
/// 0 as an experiment would (the exact tier warm-starts from the sample
/// before).
const FRACTIONS: [f64; 12] = [
    0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 0.97, 0.99,
];

#[test]
fn the_exact_bound_holds_and_is_reached_at_every_tolerance() {
    let mut report = String::new();
    let mut worst_of_all: f64 = 0.0;
    let mut worst_shooting_of_all: f64 = 0.0;
    for (name, p) in scenes() {
        let scene = p.model_scene();
        let truth = Roulette::with_tolerance(&scene, p.pressure, 1e-14).unwrap();
        let shooting = Solver::new(&scene, p.pressure, SolveOptions { tolerance: 1e-12 }).unwrap();
        let (lo, hi) = displacement_domain(&shooting);
        let xs: Vec<f64> = [lo, hi]
            .into_iter()
            .filter(|end| end.is_finite() && *end != 0.0)
            .flat_map(|end| FRACTIONS.map(|u| u * end))
            .collect();
        // The truth, checked by the other method.
        let mut truths = Vec::with_capacity(xs.len());
        for &x in &xs {
            let t = truth.solve_displacement(x).unwrap();
            let s = shooting.solve_displacement(x, None).unwrap();
            let allowed = exact_error_bound(&shooting, s.force, s.stiffness);
            assert!(
                (t.force - s.force).abs() <= allowed,
                "{name}, X = {x:e}: quadrature at 1e-14 {:e}, shooting at 1e-12 {:e} (its bound {allowed:e})",
                t.force,
                s.force
            );
            truths.push(t.force);
        }
        let mut worst_all: f64 = 0.0;
        let mut worst_shooting: f64 = 0.0;
        for tol in TOLERANCES {
            let mut e = Estimator::with_options(
                &Params {
                    tier: Tier::Exact,
                    ..p.clone()
                },
                TableOptions::default(),
                SolveOptions { tolerance: tol },
            )
            .unwrap();
            let mut worst: f64 = 0.0;
            for (&x, &truth) in xs.iter().zip(&truths) {
                let est = e.estimate(x);
                assert!(est.valid, "{name}, tol {tol:e}, X = {x:e}: {}", est.message);
                let ratio = (est.force - truth).abs() / est.error_bound;
                assert!(
                    ratio <= 1.0,
                    "{name}, tol {tol:e}, X = {x:e}: error {:e} > bound {:e}",
                    (est.force - truth).abs(),
                    est.error_bound
                );
                worst = worst.max(ratio);
            }
            // The other method, the tables' check, keeps its bound too.
            let shooting =
                Solver::new(&scene, p.pressure, SolveOptions { tolerance: tol }).unwrap();
            let mut previous = None;
            let mut worst_shot: f64 = 0.0;
            for (&x, &truth) in xs.iter().zip(&truths) {
                let from = previous
                    .as_ref()
                    .filter(|s: &&State| s.displacement * x > 0.0);
                let s = shooting.solve_displacement(x, from).unwrap();
                let ratio =
                    (s.force - truth).abs() / exact_error_bound(&shooting, s.force, s.stiffness);
                assert!(
                    ratio <= 1.0,
                    "{name}, the shooting at tol {tol:e}, X = {x:e}: error {:e} > its bound",
                    (s.force - truth).abs()
                );
                worst_shot = worst_shot.max(ratio);
                previous = Some(s);
            }
            report += &format!(
                "{name}, tol {tol:e}: worst true/bound {worst:.3e} (the shooting's {worst_shot:.3e})\n"
            );
            worst_all = worst_all.max(worst);
            worst_shooting = worst_shooting.max(worst_shot);
        }
        assert!(
            worst_all >= MIN_WORST_PER_SCENE,
            "{name}: the bound is never approached (worst true/bound {worst_all:e}):\n{report}"
        );
        assert!(
            worst_shooting >= MIN_WORST_PER_SCENE,
            "{name}: the shooting's bound is never approached (worst true/bound {worst_shooting:e}):\n{report}"
        );
        worst_of_all = worst_of_all.max(worst_all);
        worst_shooting_of_all = worst_shooting_of_all.max(worst_shooting);
    }
    assert!(
        worst_shooting_of_all >= MIN_WORST,
        "the shooting's bound is nowhere nearly reached (worst true/bound {worst_shooting_of_all:e}):\n{report}"
    );
    println!("{report}");
    assert!(
        worst_of_all >= MIN_WORST,
        "the bound is nowhere nearly reached (worst true/bound {worst_of_all:e}):\n{report}"
    );
}
