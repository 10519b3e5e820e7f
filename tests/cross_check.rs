//! The run-time check of every table (issue 22): the quadrature builds the
//! nodes, the shooting solves each again, and the largest disagreement is
//! the table's `cross_check`, carried into its bound. A node made wrong on
//! purpose (the test-only hook `TableOptions::corrupt_node`, 1e-4 of its
//! force) makes the table refuse itself: the exact tier answers instead,
//! with TIER_FALLBACK and the reason, which the node's /diagnostics reports
//! as a WARN.

use bfp_force::model::{Contact, ModelError, SolveOptions, Solver};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::{quadrature, Estimator, Status, Table, TableOptions};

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
            "adhesion, K_A",
            Params {
                contact: Contact::Free,
                adhesion_energy: 2e-6,
                area_modulus: 0.5,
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
    ]
}

fn table_of(p: &Params, options: TableOptions) -> Result<Table, ModelError> {
    let scene = p.model_scene();
    let q = quadrature(&scene, p.pressure, SolveOptions::default())?;
    let solver = Solver::new(&scene, p.pressure, SolveOptions::default())?;
    Table::build(&q, &solver, q.zero_force_geometry().k_eq29(), options)
}

#[test]
fn every_table_carries_its_cross_check_inside_its_target_and_its_bound() {
    for (name, p) in scenes() {
        let options = TableOptions::default();
        let table = table_of(&p, options).unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = table.cross_check();
        // Two methods that agree to the last bit would say nothing: a real
        // comparison of two computations disagrees by their rounding at
        // least.
        assert!(
            c > 0.0 && c <= options.target,
            "{name}: cross_check {c:e}, target {:e}",
            options.target
        );
        // The estimator reports it, and its bound holds it: at a node the
        // interpolation is exact, so the bound is at least the disagreement.
        let mut e = Estimator::new(&Params {
            tier: Tier::Table,
            ..p.clone()
        })
        .unwrap();
        assert_eq!(e.table_cross_check(), Some(table.cross_check()), "{name}");
        let x = table.node_displacements(p.series_stiffness, p.pressure)[table.len() / 2];
        let est = e.estimate(x);
        assert!(est.valid && est.status == Status::Ok, "{name}: {est:?}");
        assert!(
            est.error_bound >= c * est.force.abs(),
            "{name}: bound {:e} < cross_check x |f| {:e}",
            est.error_bound,
            c * est.force.abs()
        );
    }
}

#[test]
fn a_wrong_node_makes_the_table_refuse_itself_and_the_exact_tier_answer() {
    for (name, p) in scenes() {
        let clean = table_of(&p, TableOptions::default()).unwrap();
        let deflections = clean.node_displacements(0.0, p.pressure);
        // Nodes before any fold (past it the exact tier says so first:
        // PAST_FORCE_MAXIMUM) and off f = 0 by 1e-3 R0 (nearer, 1e-4 of
        // the force is below what the shooting resolves, 100 tol k R0), at
        // both ends and in the middle.
        let stable: Vec<usize> = (1..clean.len() - 1)
            .filter(|&i| deflections[i].abs() >= 1e-3 * p.cell_radius)
            .filter(|&i| {
                clean
                    .interpolate(deflections[i], p.pressure)
                    .is_some_and(|v| v.stiffness > 0.0)
            })
            .collect();
        let n = stable.len();
        for i in [stable[0], stable[n / 2], stable[n - 1]] {
            let options = TableOptions {
                corrupt_node: Some(i),
                ..TableOptions::default()
            };
            match table_of(&p, options) {
                Err(ModelError::CrossCheck {
                    disagreement,
                    target,
                    ..
                }) => {
                    // The node is off by 1e-4 of its force (less where the
                    // force is below the floor of the relative scale).
                    assert!(
                        disagreement > target && disagreement <= 1.01e-4,
                        "{name}, node {i}: disagreement {disagreement:e}"
                    );
                }
                other => panic!("{name}, node {i}: the table was not refused: {other:?}"),
            }
            for tier in [Tier::Table, Tier::Auto] {
                let params = Params { tier, ..p.clone() };
                let mut e = Estimator::with_options(&params, options, SolveOptions::default())
                    .unwrap_or_else(|err| panic!("{name}: {err}"));
                assert_eq!(e.table_cross_check(), None, "{name}, {tier}");
                let mut exact = Estimator::new(&Params {
                    tier: Tier::Exact,
                    ..p.clone()
                })
                .unwrap();
                let x = clean.node_displacements(p.series_stiffness, p.pressure)[i];
                let est = e.estimate(x);
                assert!(est.valid, "{name}, {tier}: {}", est.message);
                assert_eq!(est.status, Status::TierFallback, "{name}, {tier}");
                assert_eq!(est.tier, Tier::Exact, "{name}, {tier}");
                assert!(
                    est.message.contains("cross-check"),
                    "{name}, {tier}: {}",
                    est.message
                );
                assert_eq!(est.force, exact.estimate(x).force, "{name}, {tier}");
            }
        }
    }
}
