//! The ODE shooting (src/model/solver/) against the second exact method,
//! the meridian by quadrature of its first integral (src/model/roulette/).
//! The two share nothing but the problem statement (Eqs. 1-21 and the
//! reference geometry's A0 and V0), so where they agree to 1e-9 relative
//! both are right, and where one finds a limit the other must find it too.
//!
//! Random scenes of every contact kind, with and without K_A, adhesion and
//! a transducer in series, at pressures away from the reference one, and
//! forces from 1e-3 of the limit to 0.999 of it on both sides; a fixed seed,
//! so CI sees the same 1200 cases every run. On 40 of the same kind of
//! scenes the table and auto tiers answer every displacement the exact
//! tier answers, within their bound of the quadrature (issue 16).

use bfp_force::model::roulette::{Roulette, RouletteState};
use bfp_force::model::{Cell, Contact, ModelError, ModelScene, SolveOptions, Solver, State};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{displacement_domain, Estimator};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError};

/// Agreement asked for, relative.
const REL: f64 = 1e-9;
/// Both methods at this tolerance: well below REL.
const TOLERANCE: f64 = 1e-12;

#[derive(Clone, Debug)]
struct Case {
    scene: ModelScene,
    pressure: f64,
    /// +1 pulls, -1 pushes.
    side: f64,
    /// Fraction of the way to the limit, log-uniform in [1e-3, 0.999].
    fraction: f64,
}

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..=hi.ln()).prop_map(f64::exp)
}

/// kind 0: glued, 1: free, 2: free with adhesion.
fn case() -> impl Strategy<Value = Case> {
    (
        (
            0usize..3,
            log_uniform(1e-6, 1e-5),
            0.15..0.8f64,
            0.05..0.6f64,
        ),
        (
            2.0..8.0f64,
            log_uniform(5.0, 5e3),
            any::<bool>(),
            log_uniform(0.6, 1.6),
        ),
        (
            log_uniform(10.0, 1e3),
            0.0..1.0f64,
            any::<bool>(),
            log_uniform(0.1, 10.0),
        ),
        (any::<bool>(), log_uniform(1e-3, 0.999)),
    )
        .prop_map(
            |(
                (kind, r0, rp, rc),
                (lp, dp, stretch, dp_ratio),
                (ka, g, series, k_ratio),
                (pull, fraction),
            )| {
                let rp_si = rp * r0;
                let sigma0 = 0.5 * dp * r0 * rp / (1.0 - rp);
                let area_modulus = if stretch { ka * sigma0 } else { 0.0 };
                // Adhesion from a small contact to one nearly as wide as the pipette.
                let adhesion_energy = if kind == 2 {
                    2.0 * sigma0 * (1e-4f64.ln() + g * (0.12f64.ln() - 1e-4f64.ln())).exp()
                } else {
                    0.0
                };
                let contact = if kind == 0 {
                    Contact::Fixed
                } else {
                    Contact::Free
                };
                // A spring in series around the cell's own Eq. 29 scale.
                let k29 = 2.0 * std::f64::consts::PI * sigma0 / 3.0;
                let series_stiffness = if series { k_ratio * k29 } else { 0.0 };
                Case {
                    scene: ModelScene {
                        cell: Cell {
                            pipette_radius: rp_si,
                            cell_radius: r0,
                            contact_radius: if kind == 0 { rc * r0 } else { 0.0 },
                            projection_length: rp_si + lp * r0 / rp,
                        },
                        contact,
                        reference_pressure: dp,
                        area_modulus,
                        adhesion_energy,
                        series_stiffness,
                    },
                    // A pressure change: only K_A and adhesion feel it beyond a scale.
                    pressure: dp * dp_ratio,
                    // A free contact without adhesion cannot pull.
                    side: if pull && kind != 1 { 1.0 } else { -1.0 },
                    fraction,
                }
            },
        )
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

/// Every key of the two states to REL; the force with a floor of 1e-3 of
/// its scale dp R0^2 (at f = 0 it is round-off), the lengths that are
/// differences (deflection, displacement) with the shooting's resolution of
/// D as a floor, the contact angle against 1 rad.
fn same_state(c: &Case, s: &State, q: &RouletteState, what: &str) -> Result<(), TestCaseError> {
    let r0 = c.scene.cell.cell_radius;
    let force_unit = c.pressure * r0 * r0;
    // The shooting resolves D - D0 to EXACT_FLOOR_PER_TOL tol R0 (the floor
    // of the exact tier's bound), as a scale for REL.
    let resolution = bfp_force::tiers::EXACT_FLOOR_PER_TOL * TOLERANCE / REL * r0;
    let keys: [(&str, f64, f64, f64); 13] = [
        ("force", s.force, q.force, q.force.abs() + 1e-3 * force_unit),
        (
            "deflection",
            s.deflection,
            q.deflection,
            q.deflection.abs() + resolution,
        ),
        (
            "displacement",
            s.displacement,
            q.displacement,
            q.displacement.abs() + resolution,
        ),
        ("extension", s.extension, q.extension, q.extension.abs()),
        (
            "extension_at_zero_force",
            s.extension_at_zero_force,
            q.extension_at_zero_force,
            r0,
        ),
        (
            "curvature_radius",
            s.curvature_radius,
            q.curvature_radius,
            q.curvature_radius,
        ),
        (
            "contour_length",
            s.contour_length,
            q.contour_length,
            q.contour_length,
        ),
        (
            "projection_length",
            s.projection_length,
            q.projection_length,
            q.projection_length,
        ),
        ("tension", s.tension, q.tension, q.tension),
        (
            "contact_radius",
            s.contact_radius,
            q.contact_radius,
            q.contact_radius.abs() + 1e-6 * r0,
        ),
        ("contact_angle", s.contact_angle, q.contact_angle, 1.0),
        ("area", s.area, q.area, q.area),
        ("volume", s.volume, q.volume, q.volume),
    ];
    for (key, got, want, scale) in keys {
        let e = rel(got, want, scale);
        prop_assert!(
            e <= REL,
            "{what}: {key} shooting {got:e}, quadrature {want:e}, relative {e:e} ({c:?})"
        );
    }
    Ok(())
}

/// The two answers to one question: equal states, or both errors.
fn same_answer(
    c: &Case,
    s: Result<State, ModelError>,
    q: Result<RouletteState, ModelError>,
    what: &str,
) -> Result<Option<(State, RouletteState)>, TestCaseError> {
    match (s, q) {
        (Ok(s), Ok(q)) => {
            same_state(c, &s, &q, what)?;
            Ok(Some((s, q)))
        }
        (Err(_), Err(_)) => Ok(None),
        (Ok(s), Err(e)) => Err(TestCaseError::fail(format!(
            "{what}: shooting f = {:e} dD = {:e}, quadrature: {e} ({c:?})",
            s.force, s.deflection
        ))),
        (Err(e), Ok(q)) => Err(TestCaseError::fail(format!(
            "{what}: quadrature f = {:e} dD = {:e}, shooting: {e} ({c:?})",
            q.force, q.deflection
        ))),
    }
}

fn check(c: Case) -> Result<(), TestCaseError> {
    let shooting = Solver::new(
        &c.scene,
        c.pressure,
        SolveOptions {
            tolerance: TOLERANCE,
        },
    );
    let quadrature = Roulette::with_tolerance(&c.scene, c.pressure, TOLERANCE);
    let (shooting, quadrature) = match (shooting, quadrature) {
        (Ok(s), Ok(q)) => (s, q),
        // Both refuse the scene (K_A below the tension, no projection left).
        (Err(_), Err(_)) => return Err(TestCaseError::reject("no f = 0 state")),
        (Ok(_), Err(e)) => {
            return Err(TestCaseError::fail(format!(
                "the quadrature refuses a scene the shooting takes: {e} ({c:?})"
            )))
        }
        (Err(e), Ok(_)) => {
            return Err(TestCaseError::fail(format!(
                "the shooting refuses a scene the quadrature takes: {e} ({c:?})"
            )))
        }
    };
    same_state(
        &c,
        &shooting.zero_force(),
        &quadrature.zero_force(),
        "f = 0",
    )?;

    // The limit on this side, found by both.
    let (limit_s, limit_q) = if c.side > 0.0 {
        (shooting.force_limit(), quadrature.pull_limit().map(|l| l.1))
    } else {
        (shooting.push_limit(), quadrature.push_limit())
    };
    // Every limit is a margin crossing, a fold (where f is flat) or a turn
    // of D (a root of dD/ds, which both methods take from exact
    // derivatives: the quadrature's dual numbers, the shooting's
    // variational equations), and meets 1e-7. With forward differences the
    // turns of D were up to 1.3e-3 off.
    let limit_s = limit_s.map(|l| l.state);
    let limit = match (&limit_s, &limit_q) {
        (Some(s), Some(q)) => {
            let e = rel(s.force, q.force, q.force.abs());
            prop_assert!(
                e <= 1e-7,
                "limit force: shooting {:e}, quadrature {:e}, relative {e:e} ({c:?})",
                s.force,
                q.force
            );
            q.force
        }
        (None, None) => return Err(TestCaseError::reject("no limit on this side")),
        (s, q) => {
            return Err(TestCaseError::fail(format!(
                "limit on side {}: shooting {:?}, quadrature {:?} ({c:?})",
                c.side,
                s.as_ref().map(|s| s.force),
                q.as_ref().map(|q| q.force)
            )))
        }
    };

    // A force on the way there, forward and back.
    let f = c.fraction * limit;
    let answer = same_answer(
        &c,
        shooting.solve_force(f),
        quadrature.solve_force(f),
        &format!("force {f:e}"),
    )?;
    let Some((_, q)) = answer else {
        return Ok(());
    };
    // The inverse: the force for that displacement. D is known to about
    // 1e-11 R0 in both methods, so a state found from D carries that error
    // times the local stiffness (df/dD) on top of REL; every key of the
    // forward solve above met REL without it.
    let x = q.displacement;
    let what = format!("displacement {x:e}");
    match (
        shooting.solve_displacement(x, None),
        quadrature.solve_displacement(x),
    ) {
        (Ok(s), Ok(qi)) => {
            let r0 = c.scene.cell.cell_radius;
            let resolution = bfp_force::tiers::EXACT_FLOOR_PER_TOL * TOLERANCE * r0;
            let allowed = REL * qi.force.abs() + qi.stiffness.abs() * resolution;
            prop_assert!(
                (s.force - qi.force).abs() <= allowed,
                "{what}: force shooting {:e}, quadrature {:e}, allowed {allowed:e} ({c:?})",
                s.force,
                qi.force
            );
            // Back to the force, where displacement control reaches this
            // state (before X turns: past it the same X belongs to an
            // earlier state, and both methods give that one).
            if (qi.force - f).abs() <= allowed + REL * f.abs() {
                prop_assert!(
                    (s.force - f).abs() <= allowed + REL * f.abs(),
                    "{what}: the inverse gives {:e} back for {f:e} ({c:?})",
                    s.force
                );
            }
        }
        (Err(e), _) => {
            return Err(TestCaseError::fail(format!(
                "{what}: the shooting has no inverse of its own forward state: {e} ({c:?})"
            )))
        }
        (Ok(_), Err(e)) => {
            return Err(TestCaseError::fail(format!(
                "{what}: the quadrature has no inverse of its own forward state: {e} ({c:?})"
            )))
        }
    }
    Ok(())
}

fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        max_shrink_iters: 64,
        max_global_rejects: 4 * cases,
        ..Config::default()
    }
}

/// CI's seed, or another from `BFP_SECOND_METHOD_SEED` (to look for
/// disagreements beyond the cases CI sees; docs/physics.md lists what other
/// seeds found).
fn seed() -> u64 {
    std::env::var("BFP_SECOND_METHOD_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261215)
}

proptest! {
    #![proptest_config(config(1200, seed()))]

    #[test]
    fn shooting_agrees_with_the_quadrature(c in case()) {
        check(c)?;
    }
}

/// The table and auto tiers (issue 16): on the same random scenes, every
/// measured displacement the exact tier answers, both answer too, within
/// their bound of the quadrature's force. Samples across both sides of the
/// displacement domain, walked out from 0 as an experiment does.
fn check_tiers(c: Case) -> Result<(), TestCaseError> {
    let Ok(quadrature) = Roulette::with_tolerance(&c.scene, c.pressure, TOLERANCE) else {
        return Err(TestCaseError::reject("no f = 0 state"));
    };
    let m = &c.scene;
    let params = |tier| Params {
        contact: m.contact,
        pipette_radius: m.cell.pipette_radius,
        cell_radius: m.cell.cell_radius,
        contact_radius: m.cell.contact_radius,
        projection_length: m.cell.projection_length,
        reference_pressure: m.reference_pressure,
        pressure: c.pressure,
        area_modulus: m.area_modulus,
        adhesion_energy: m.adhesion_energy,
        series_stiffness: m.series_stiffness,
        tier,
        ..Params::default()
    };
    let Ok(mut exact) = Estimator::new(&params(Tier::Exact)) else {
        return Err(TestCaseError::reject("no f = 0 state for the shooting"));
    };
    let (lo, hi) = displacement_domain(exact.solver());
    let mut xs: Vec<f64> = [1e-3, 0.1, 0.4, 0.7, 0.9, 0.99, c.fraction]
        .iter()
        .flat_map(|u| [u * lo, u * hi])
        .filter(|x| x.is_finite() && *x != 0.0)
        .collect();
    xs.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let wanted: Vec<(f64, bool)> = xs.iter().map(|&x| (x, exact.estimate(x).valid)).collect();
    for tier in [Tier::Table, Tier::Auto] {
        let mut e = Estimator::new(&params(tier)).map_err(|err| {
            TestCaseError::fail(format!("{tier} refuses a scene with states: {err} ({c:?})"))
        })?;
        for &(x, answered) in &wanted {
            let est = e.estimate(x);
            if !answered {
                continue;
            }
            prop_assert!(
                est.valid,
                "{tier} at X = {x:e}: {} where the exact tier answers ({c:?})",
                est.message
            );
            let Ok(q) = quadrature.solve_displacement(x) else {
                continue;
            };
            let err = (est.force - q.force).abs();
            prop_assert!(
                err <= est.error_bound + 1e-10 * q.force.abs() + 1e-22,
                "{tier} ({}) at X = {x:e}: {:e} vs the quadrature's {:e}, error {err:e} > bound {:e} ({c:?})",
                est.tier,
                est.force,
                q.force,
                est.error_bound
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(40, seed()))]

    #[test]
    fn table_and_auto_answer_where_the_exact_tier_does(c in case()) {
        check_tiers(c)?;
    }
}

/// Cases the random scenes once found disagreeing, each checked as above.
#[test]
fn regressions() {
    let cell = |r0: f64, rp: f64, rc: f64, lp: f64| Cell {
        pipette_radius: rp,
        cell_radius: r0,
        contact_radius: rc,
        projection_length: lp,
    };
    let case = |cell: Cell, contact, dp_ref, options: [f64; 3], pressure, side, fraction| Case {
        scene: ModelScene {
            cell,
            contact,
            reference_pressure: dp_ref,
            area_modulus: options[0],
            adhesion_energy: options[1],
            series_stiffness: options[2],
        },
        pressure,
        side,
        fraction,
    };
    let folded = cell(
        1e-5,
        7.285334110383938e-6,
        4.536747777815393e-6,
        3.4737746994912564e-5,
    );
    let folded_rc = cell(
        2.4066870412519737e-6,
        1.7533519194652004e-6,
        0.0,
        1.84431108426874e-5,
    );
    let lengthening = cell(
        1e-5,
        7.97483020570471e-6,
        3.4297484508147383e-6,
        5.433737461365929e-5,
    );
    let two_spheres = cell(
        3.705986318210274e-6,
        2.8456014470522744e-6,
        1.1283526834576841e-6,
        2.8584584073244003e-5,
    );
    let pushed_near_face = |fraction| {
        case(
            cell(
                4.991265500551679e-6,
                3.909139045469979e-6,
                0.0,
                3.307522397446443e-5,
            ),
            Contact::Free,
            366.0313978138448,
            [1.0766612510305682, 0.0, 0.0],
            336.12000495848,
            -1.0,
            fraction,
        )
    };
    let cases = [
        // A glued push past its fold in psi_c (to the force minimum).
        case(
            folded,
            Contact::Fixed,
            5.0,
            [6.709236427815353e-4, 0.0, 0.0],
            5.0,
            -1.0,
            0.999,
        ),
        case(
            folded,
            Contact::Fixed,
            5.0,
            [6.709236427815353e-4, 0.0, 0.0],
            5.0,
            -1.0,
            0.86,
        ),
        // A free push past its fold in Rc, with and without a spring.
        case(
            folded_rc,
            Contact::Free,
            18.113308413260057,
            [8.910484072688279e-4, 0.0, 1.297149191360319e-4],
            16.634839765739446,
            -1.0,
            0.2334942468332561,
        ),
        case(
            folded_rc,
            Contact::Free,
            18.113308413260057,
            [8.910484072688279e-4, 0.0, 0.0],
            16.634839765739446,
            -1.0,
            0.5,
        ),
        // The push lengthens the cell (negative stiffness at f = 0).
        case(
            lengthening,
            Contact::Fixed,
            5.0,
            [9.84464392586865e-4, 0.0, 0.0],
            5.0,
            -1.0,
            0.999,
        ),
        // Two f = 0 spheres, 0.89 R0 and 1.12 R0: the nearer one.
        case(
            two_spheres,
            Contact::Fixed,
            463.12981579729046,
            [0.04694706187912566, 0.0, 0.0],
            342.7461304683765,
            -1.0,
            0.010076775538880948,
        ),
        // A glued push that raises psi_c (f = 0 just past a fold in p).
        case(
            cell(
                4.747715831074787e-6,
                3.15126100178547e-6,
                2.7203520720739363e-6,
                3.0292069092983817e-5,
            ),
            Contact::Fixed,
            806.6629102831098,
            [0.04078497684003944, 0.0, 0.0],
            858.8433126800525,
            -1.0,
            0.012381940442187704,
        ),
        // Free pushes where the continuation in f from f = 0 lands on a state
        // of the same force past the face: the march finds the one on the
        // branch (these were refused as "past the push limit").
        case(
            cell(
                1.7197729134961264e-6,
                1.3679436138428077e-6,
                0.0,
                1.0998766826728738e-5,
            ),
            Contact::Free,
            508.56297894216937,
            [0.0, 0.0, 0.012159822623474701],
            401.6467443703138,
            -1.0,
            0.9028987247313409,
        ),
        case(
            cell(
                5.193993140807607e-6,
                4.148276627800735e-6,
                0.0,
                4.236838634775665e-5,
            ),
            Contact::Free,
            5.52603271469703,
            [0.0, 0.0, 4.790141702488807e-5],
            8.41722111395298,
            -1.0,
            0.8804898203134767,
        ),
        // Strong adhesion with K_A: the push's force turns in a sharp S (a
        // fold at -546 nN and its return within 2 % of the force), which a
        // whole march step straddled; the shooting then walked on to the
        // face at -843 nN. Step doubling sees into it.
        case(
            cell(
                3.6990220651926174e-6,
                2.9059900923958412e-6,
                0.0,
                2.5919455750785405e-5,
            ),
            Contact::Free,
            2115.789509951168,
            [3.739031254989851, 3.818581160469779e-5, 0.0],
            1581.9524781814553,
            -1.0,
            0.9,
        ),
        // Free contact with K_A at a pressure below the reference, pushed
        // towards the face: a second family of states (the one through the
        // f = 0 root near R = Rp) comes within 0.4 % in R of the branch and
        // overlaps it in force. The shooting's force continuation landed on
        // it at 0.89 of the limit (Rc^2 0.38 R0^2 against 0.505), and the
        // quadrature's march stepped onto it and reported the face at
        // -337 nN instead of -224.7 nN. Both now keep the handedness of the
        // branch (the sense of its own tangent, or the sign of the fixed-p
        // Jacobian) from step to step.
        pushed_near_face(0.8945),
        pushed_near_face(0.969),
        // The same kind of scene above the reference pressure: the
        // quadrature's march reported the face at -72.7 nN instead of -50.7.
        case(
            cell(
                7.15962205495234e-6,
                5.5510163182141765e-6,
                0.0,
                5.8217446142864516e-5,
            ),
            Contact::Free,
            31.862164708682236,
            [0.18700360465003787, 0.0, 0.0],
            38.772487294578056,
            -1.0,
            0.95,
        ),
        // Free contact with K_A pushed: p = Rc^2 folds at Rc = 0.0196 R0,
        // inside the quadrature's first piece (continuation in p from the
        // point contact), which took the fold for the branch's end, 1.5e-4
        // short of the force's turn at -102.18 pN.
        case(
            cell(
                3.076050258417085e-6,
                1.9887714053941404e-6,
                0.0,
                2.020413557073941e-5,
            ),
            Contact::Free,
            2853.758029134247,
            [0.13694693462323307, 0.0, 0.0],
            3523.205885109976,
            -1.0,
            0.5,
        ),
        // A glued contact wider than the pipette, pulled to the neck at the mouth.
        case(
            cell(3e-6, 1e-6, 1.5e-6, 4e-6),
            Contact::Fixed,
            245.0,
            [0.0; 3],
            245.0,
            1.0,
            0.999,
        ),
    ];
    for c in cases {
        if let Err(e) = check(c.clone()) {
            panic!("{e} ({c:?})");
        }
    }
}
