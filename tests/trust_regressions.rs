//! Confident wrong numbers found from outside (issue 8), each pinned by a
//! test that failed before its fix. Items 1 (the glued push past the pipette
//! face) and 3 (strong adhesion refused) are in tests/errors.rs
//! (`glued_push_stops_at_the_pipette_face`) and tests/extremes.rs
//! (`adhesive_zero_state_wider_than_the_pipette`), item 2 (adhesion after a
//! pressure change) in tests/tier_bounds.rs, item 5 (`bfp solve --tier`) in
//! tests/cli.rs.

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, ModelError, SolveOptions, Solver};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{displacement_domain, Estimator};

/// Item 4: a free contact against a soft cantilever (1e-4 N/m in series).
/// X = -9.046859 um is -1.046859 um of the cell plus -800 pN / k: inside
/// the push range (X reaches -11.1 um at the face), and on the branch from
/// f = 0 the state is f = -800 pN. The series solve used to return -733 pN
/// at dD = -1.713 um, a state whose meridian loops a full turn past the
/// pipette face (psi_p = 365 deg).
#[test]
fn soft_cantilever_series_solve_stays_on_the_branch() {
    let p = Params {
        contact: Contact::Free,
        series_stiffness: 1e-4,
        ..Params::default()
    };
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let q = Roulette::new(&p.model_scene(), p.pressure).unwrap();
    let x = -9.046859e-6;
    let st = s
        .solve_displacement(x, None)
        .expect("inside the push range");
    let qt = q.solve_displacement(x).expect("the quadrature's state");
    assert!(
        (st.force - qt.force).abs() < 1e-8 * qt.force.abs(),
        "{:e} vs {:e}",
        st.force,
        qt.force
    );
    assert!((st.force - -8e-10).abs() < 1e-15, "{:e}", st.force);
    // The direct solve of that force is the same state.
    let direct = s.solve_force(st.force).unwrap();
    assert!((direct.deflection - st.deflection).abs() < 1e-15);
    // Beyond the face: refused, from the series solve as from the direct one.
    let face = s.push_limit().unwrap().state.displacement;
    assert!(face < -11e-6, "{face:e}");
    assert!(matches!(
        s.solve_displacement(1.01 * face, None),
        Err(ModelError::PushLimit { .. } | ModelError::BeyondDomain { .. })
    ));
}

/// Item 6: a free contact at f = 0 is a point, where df/dD is 0 (f ~ dD /
/// ln|dD|), not the small negative number a finite difference gave
/// (-4.4e-5 N/m). Its pushes are stiffer than 0, rising.
#[test]
fn free_point_contact_has_zero_stiffness() {
    let p = Params {
        contact: Contact::Free,
        ..Params::default()
    };
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    assert_eq!(s.zero_force().stiffness, 0.0);
    let mut last = 0.0;
    for f in [-1e-14, -1e-12, -1e-10] {
        let k = s.solve_force(f).unwrap().stiffness;
        assert!(k > last, "f = {f:e}: k = {k:e} after {last:e}");
        last = k;
    }
}

/// Item 8: a glued pull with a transducer in series (1 pN/nm, with and
/// without K_A) could not start: the table build walked to the end of the
/// pull branch in units of X where it meant dD, and failed there. Every tier
/// now builds, and its answers hold their bounds against the quadrature up
/// to where the cell and the spring snap through.
#[test]
fn glued_pull_with_a_series_spring_starts_and_holds_its_bounds() {
    for ka in [0.0, 0.5] {
        for tier in [Tier::Auto, Tier::Table, Tier::Linear, Tier::Exact] {
            let p = Params {
                series_stiffness: 1e-3,
                area_modulus: ka,
                tier,
                ..Params::default()
            };
            let mut e =
                Estimator::new(&p).unwrap_or_else(|err| panic!("K_A {ka}, {tier}: refused: {err}"));
            let q = Roulette::new(&p.model_scene(), p.pressure).unwrap();
            let (lo, hi) = displacement_domain(e.solver());
            let snap = e
                .solver()
                .snap_through()
                .expect("a snap-through past f_max");
            assert_eq!(hi, snap.state.displacement);
            for i in 1..=20 {
                let x = hi * i as f64 / 20.0 * 0.999;
                let est = e.estimate(x);
                assert!(est.valid, "K_A {ka}, {tier}, X = {x:e}: {}", est.message);
                let t = q.solve_displacement(x).unwrap();
                assert!(
                    (est.force - t.force).abs() <= est.error_bound + 1e-10 * t.force.abs(),
                    "K_A {ka}, {tier}, X = {x:e}: {:e} vs {:e}, bound {:e}",
                    est.force,
                    t.force,
                    est.error_bound
                );
            }
            assert!(lo < 0.0);
            // Past the snap: an error of its own, never a state elsewhere.
            let past = e.estimate(1.05 * hi);
            assert!(!past.valid);
            assert!(
                past.message.contains("snap") || past.message.contains("outside the scene's range"),
                "{}",
                past.message
            );
        }
    }
}
