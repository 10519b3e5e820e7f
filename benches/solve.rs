//! Criterion benchmarks of one exact solve (cold and warm start), of the
//! second exact method (the quadrature) and of the cheaper tiers, on the
//! paper's example cell. `cargo bench --bench solve`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{SolveOptions, Solver};
use bfp_force::scene::{Params, Tier};
use bfp_force::tiers::Estimator;

fn exact_solves(c: &mut Criterion) {
    let p = Params::default();
    let solver = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).expect("scene");
    c.bench_function("exact cold: force 250 pN from f = 0", |b| {
        b.iter(|| solver.solve_force(black_box(2.5e-10)).expect("solve"))
    });
    c.bench_function("exact cold: deflection 437 nm from f = 0", |b| {
        b.iter(|| {
            solver
                .solve_displacement(black_box(437e-9), None)
                .expect("solve")
        })
    });
    let near = solver.solve_displacement(436e-9, None).expect("solve");
    c.bench_function("exact warm: deflection 437 nm from 436 nm", |b| {
        b.iter(|| {
            solver
                .solve_displacement(black_box(437e-9), Some(&near))
                .expect("solve")
        })
    });
    c.bench_function("scene setup: f = 0 state", |b| {
        b.iter(|| {
            Solver::new(
                &p.model_scene(),
                black_box(p.pressure),
                SolveOptions::default(),
            )
            .expect("scene")
        })
    });
}

/// The second exact method, beside the shooting: the same questions.
fn quadrature_solves(c: &mut Criterion) {
    let p = Params::default();
    let q = Roulette::new(&p.model_scene(), p.pressure).expect("scene");
    c.bench_function("quadrature: force 250 pN from f = 0", |b| {
        b.iter(|| q.solve_force(black_box(2.5e-10)).expect("solve"))
    });
    c.bench_function("quadrature: deflection 437 nm from f = 0", |b| {
        b.iter(|| q.solve_deflection(black_box(437e-9)).expect("solve"))
    });
    c.bench_function("quadrature scene setup: f = 0 sphere", |b| {
        b.iter(|| Roulette::new(&p.model_scene(), black_box(p.pressure)).expect("scene"))
    });
}

fn tiers(c: &mut Criterion) {
    let mut e = Estimator::new(&Params::default()).expect("estimator");
    for tier in [Tier::Linear, Tier::Table, Tier::Auto] {
        let mut x = 0.0;
        c.bench_function(&format!("tier {tier}: one sample on a 0-1 um ramp"), |b| {
            b.iter(|| {
                x = if x > 1e-6 { 1e-9 } else { x + 1e-9 };
                e.estimate_with(black_box(x), tier)
            })
        });
    }
}

/// What a pressure change costs the sample path: constant area (a
/// rescaling) and K_A (one warm f = 0 solve; the tables over pressure are
/// built elsewhere), alternating between two nearby pressures as a noisy
/// transducer does.
fn pressure_moves(c: &mut Criterion) {
    for (name, ka) in [("constant area", 0.0), ("K_A 0.5 N/m", 0.5)] {
        let p = Params {
            area_modulus: ka,
            ..Params::default()
        };
        let mut e = Estimator::new(&p).expect("estimator");
        let mut flip = false;
        c.bench_function(&format!("pressure move, {name}"), |b| {
            b.iter(|| {
                flip = !flip;
                let dp = if flip { 245.5 } else { 244.9 };
                e.set_pressure(black_box(dp)).expect("pressure")
            })
        });
    }
}

criterion_group! {
    name = benches;
    // Criterion's own plots need a system font plotters cannot find here;
    // the numbers are what matters.
    config = Criterion::default().without_plots();
    targets = exact_solves, quadrature_solves, tiers, pressure_moves
}
criterion_main!(benches);
