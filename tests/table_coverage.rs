//! Tables for every scene that has states (issue 16): a side that ends at a
//! limit the table reaches smoothly (Lp = Rp, the equator at the pipette
//! mouth, the face) ends on the limit state itself, so the build never
//! lands a rounding past it; a side the build cannot follow to its end
//! keeps what it built and the exact tier serves the rest of it (status
//! TIER_FALLBACK), the other side untouched. Each scene here refused every
//! deflection at the table and auto tiers before.

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, LimitKind, SolveOptions, Solver};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{displacement_domain, Estimator, Status, TableOptions};

/// Every tier that tabulates starts on `p` and answers across its whole
/// displacement domain within its bound of the quadrature (the second
/// method); returns the estimates of the table tier.
fn serves_the_whole_domain(p: &Params, what: &str) {
    let q = Roulette::with_tolerance(&p.model_scene(), p.pressure, 1e-12).expect("quadrature");
    for tier in [Tier::Table, Tier::Auto] {
        let mut e = Estimator::new(&Params { tier, ..p.clone() })
            .unwrap_or_else(|err| panic!("{what}, {tier}: refused: {err}"));
        let (lo, hi) = displacement_domain(e.solver());
        assert!(lo < 0.0 && hi > 0.0, "{what}: domain {lo:e}..{hi:e}");
        let fractions = [1e-3, 0.05, 0.2, 0.5, 0.8, 0.95, 0.99, 0.999];
        let xs = fractions
            .iter()
            .map(|u| u * lo)
            .chain(fractions.iter().map(|u| u * hi));
        for x in xs {
            let est = e.estimate(x);
            assert!(est.valid, "{what}, {tier}, X = {x:e}: {}", est.message);
            let t = q.solve_displacement(x).expect("the quadrature's state");
            let err = (est.force - t.force).abs();
            assert!(
                err <= est.error_bound + 1e-10 * t.force.abs(),
                "{what}, {tier}, X = {x:e}: {:e} vs {:e}, bound {:e}",
                est.force,
                t.force,
                est.error_bound
            );
        }
    }
}

/// The table of `p` reaches both planned ends, the one at `end` (the
/// glued pull's end, a limit state) exactly, and answers there.
fn table_ends_on_the_limit(p: &Params, kind: LimitKind, what: &str) {
    let mut e = Estimator::new(&Params {
        tier: Tier::Table,
        ..p.clone()
    })
    .unwrap_or_else(|err| panic!("{what}: refused: {err}"));
    let s = e.solver();
    assert_eq!(s.pull_end_kind(), Some(kind), "{what}");
    // The shooting's end (the other method's), and the quadrature's, which
    // built the table.
    let shot_end = s.pull_end_state().expect("a pull end");
    let (_, end) = e
        .quadrature()
        .deflection_pull_limit()
        .expect("the quadrature's pull end");
    let table = e.table().expect("a table");
    assert_eq!(table.cut(), [None, None], "{what}");
    assert_eq!(table.range(), table.planned_range(), "{what}");
    assert_eq!(
        table.range().1,
        end.deflection,
        "{what}: the last node is the limit state itself"
    );
    let at = e.estimate(end.deflection);
    assert!(at.valid && at.tier == Tier::Table, "{what}: {at:?}");
    assert!(
        (at.force - end.force).abs() <= at.error_bound,
        "{what}: {:e} at the end vs {:e}",
        at.force,
        end.force
    );
    // The two methods put the end at nearly one place: a limit is where a
    // margin crosses 0, located to about the square root of each one's
    // resolution along a fold (the equator at the mouth), better elsewhere.
    assert!(
        (shot_end.deflection - end.deflection).abs() <= 1e-6 * end.deflection.abs(),
        "{what}: the ends at dD {:e} (shooting) and {:e} (quadrature)",
        shot_end.deflection,
        end.deflection
    );
}

/// Small Lp0: the glued pull ends where the projection reaches the pipette
/// radius (Lp = Rp) before any fold. The build's last step used to land at
/// Lp = Rp (1 - 4e-13), refused, and with it every deflection.
#[test]
fn a_pull_that_ends_at_the_projection_end_is_tabulated_to_it() {
    let p = Params {
        projection_length: 1.4e-6,
        ..Params::default()
    };
    table_ends_on_the_limit(&p, LimitKind::ProjectionEnd, "Lp0 = 1.4 um");
    serves_the_whole_domain(&p, "Lp0 = 1.4 um");
}

/// A pipette wide against the cell (Rp = 2/3 R0) and a wide contact: the
/// glued pull ends where the equator reaches the pipette mouth (psi_p = 90
/// deg), the build's last step landed 4e-17 m past it.
#[test]
fn a_pull_that_ends_at_the_mouth_is_tabulated_to_it() {
    let p = Params {
        pipette_radius: 2e-6,
        contact_radius: 2.5e-6,
        projection_length: 8e-6,
        ..Params::default()
    };
    table_ends_on_the_limit(&p, LimitKind::EquatorAtMouth, "Rp = 2 um");
    serves_the_whole_domain(&p, "Rp = 2 um");
}

/// The scene of issue 16 itself (K_A, the pull ending at the mouth, where
/// the force also turns): `bfp solve --tier table` refused a push of 4.4 nm.
#[test]
fn the_issue_scene_serves_its_push() {
    let p = Params {
        pipette_radius: 7.514755417166702e-07,
        cell_radius: 2.25371856537643e-06,
        contact_radius: 1.1205643228450099e-06,
        projection_length: 4.08846761232334e-06,
        reference_pressure: 310.7403964577071,
        pressure: 310.7403964577071,
        area_modulus: 1.252435360047054,
        ..Params::default()
    };
    let mut e = Estimator::new(&Params {
        tier: Tier::Table,
        ..p.clone()
    })
    .expect("the table builds");
    let est = e.estimate(-4.396617474906605e-09);
    assert!(est.valid && est.tier == Tier::Table, "{est:?}");
    serves_the_whole_domain(&p, "issue 16");
}

/// An adhesive push with K_A and a soft cantilever in series. The
/// shooting's continuation cannot follow this push past about -7.06e-7 m of
/// dD (its shape solve gives a NaN residual where the contact radius
/// turns); checked from each node's own shape it can, and the table covers
/// the push whole. Where the check does fail (the test hook, at the same
/// place), the push side keeps what it built, the exact tier serves the
/// rest of it and says so, and the pull side is whole. Before, such a
/// failure refused every deflection of the scene.
#[test]
fn a_push_the_build_cannot_follow_keeps_its_table_and_falls_back_past_it() {
    let p = Params {
        contact: Contact::Free,
        pipette_radius: 8.091122797405846e-7,
        cell_radius: 1.2190847494986586e-6,
        contact_radius: 1.2190847494986588e-7,
        projection_length: 4.735108235394689e-6,
        reference_pressure: 914.9585205606571,
        pressure: 726.5320408508668,
        area_modulus: 1.1957384081091189e-2,
        adhesion_energy: 7.612901645626887e-7,
        series_stiffness: 5.752352379507823e-4,
        ..Params::default()
    };
    let q = Roulette::with_tolerance(&p.model_scene(), p.pressure, 1e-12).expect("quadrature");
    let whole = Estimator::new(&Params {
        tier: Tier::Table,
        ..p.clone()
    })
    .expect("the table builds");
    assert_eq!(whole.table().expect("a table").cut(), [None, None]);
    let options = TableOptions {
        uncheckable_past: Some(-7.06e-7),
        ..TableOptions::default()
    };
    for tier in [Tier::Table, Tier::Auto] {
        let mut e = Estimator::with_options(
            &Params { tier, ..p.clone() },
            options,
            SolveOptions::default(),
        )
        .unwrap_or_else(|err| panic!("{tier}: refused: {err}"));
        let table = e.table().expect("a table").clone();
        let [push_cut, pull_cut] = table.cut();
        assert!(
            push_cut.is_some(),
            "{tier}: the push was expected to stop short"
        );
        assert_eq!(pull_cut, None, "{tier}: the pull side is untouched");
        let ((lo, hi), (plo, phi)) = (table.range(), table.planned_range());
        // (solved at the planned end: its deflection to a rounding)
        assert!(
            (hi - phi).abs() <= 1e-9 * phi.abs(),
            "{tier}: {hi:e} of {phi:e}"
        );
        assert!(lo > plo && lo < 0.9 * plo, "{tier}: {lo:e} of {plo:e}");
        let (x_lo, x_hi) = displacement_domain(e.solver());
        // The table's own end in X, and the side's end.
        let k = p.series_stiffness;
        let x_cut = lo
            + q.solve_deflection(lo)
                .expect("the quadrature at the cut")
                .force
                / k;
        let mut fell_back = 0;
        for u in [0.05, 0.3, 0.6, 0.9, 0.99, 0.999] {
            for x in [u * x_hi, u * x_lo] {
                let est = e.estimate(x);
                assert!(est.valid, "{tier}, X = {x:e}: {}", est.message);
                let t = q.solve_displacement(x).expect("the quadrature's state");
                assert!(
                    (est.force - t.force).abs() <= est.error_bound + 1e-10 * t.force.abs(),
                    "{tier}, X = {x:e}: {:e} vs {:e}, bound {:e}",
                    est.force,
                    t.force,
                    est.error_bound
                );
                if x < x_cut {
                    assert_eq!(est.tier, Tier::Exact, "{tier}, X = {x:e}");
                    assert_eq!(est.status, Status::TierFallback, "{tier}, X = {x:e}");
                    assert!(
                        est.message.contains("stops short"),
                        "{tier}: {}",
                        est.message
                    );
                    fell_back += 1;
                } else if tier == Tier::Table {
                    assert_eq!(est.tier, Tier::Table, "{tier}, X = {x:e}");
                }
            }
        }
        assert!(fell_back > 0, "{tier}: no sample past the cut");
    }
}

/// Adhesion: the force turns a little before the unbinding bound R_c*
/// (2.3e-5 above f* in this scene), so the branch's own maximum is
/// `force_maximum` and f* of Eq. 20 is reported beside it. The maximum is
/// checked against a direct maximisation of the quadrature's force over
/// the deflection, f* against Eq. 20 at the unbinding state.
#[test]
fn adhesion_reports_the_branch_maximum_and_f_star_beside_it() {
    let p = Params {
        contact: Contact::Free,
        pipette_radius: 4.93431502729475e-7,
        cell_radius: 1.0842328854308637e-6,
        contact_radius: 1.0842328854308637e-7,
        projection_length: 1.5973087653723585e-5,
        reference_pressure: 829.1233500876152,
        pressure: 619.7674566831088,
        adhesion_energy: 6.94370624093482e-5,
        series_stiffness: 7.262817232695512e-3,
        ..Params::default()
    };
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let r = s.stiffness_report().unwrap();
    let top = r.force_maximum.expect("a force maximum");
    let f_star = r.adhesion_force_eq20.expect("f* of Eq. 20");
    let unbinding = s.force_limit().expect("the unbinding bound");
    assert_eq!(unbinding.kind, LimitKind::Unbinding);
    // Eq. 20 at the unbinding state: f* = pi R gamma (1 - gamma / (2 sigma)).
    let (radius, sigma, gamma) = (
        unbinding.state.curvature_radius,
        unbinding.state.tension,
        p.adhesion_energy,
    );
    let eq20 = std::f64::consts::PI * radius * gamma * (1.0 - gamma / (2.0 * sigma));
    assert!(
        (f_star - eq20).abs() <= 1e-8 * eq20,
        "{f_star:e} vs {eq20:e}"
    );
    assert!(top > f_star * (1.0 + 1e-5), "{top:e} vs f* {f_star:e}");
    // Golden-section search of the quadrature's f(dD) between half the
    // unbinding deflection and the unbinding deflection.
    let q = Roulette::with_tolerance(&p.model_scene(), p.pressure, 1e-12).unwrap();
    let f = |d: f64| q.solve_deflection(d).expect("a state").force;
    let (mut a, mut b) = (0.5 * unbinding.state.deflection, unbinding.state.deflection);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let direct = f(0.5 * (a + b));
    assert!(
        (top - direct).abs() <= 1e-9 * direct,
        "branch maximum {top:e}, direct maximisation {direct:e}"
    );
    // Every force up to it is solved, none past it.
    for u in [0.5, 0.99, 0.999_999_9] {
        let force = f_star + u * (top - f_star);
        let st = s
            .solve_force(force)
            .unwrap_or_else(|e| panic!("{force:e}: {e}"));
        assert!((st.force - force).abs() <= 1e-9 * force);
    }
    assert!(s.solve_force(top * (1.0 + 1e-6)).is_err());
}
