//! A tier's cost per sample on the sweeps of `bfp bench`, by scene, at the
//! build pressure or between two tables over pressure: a plain loop (no
//! criterion), so that `valgrind --tool=callgrind` counts its
//! instructions, the same on every run (docs/tiers.md quotes both).
//!
//!   cargo bench --bench tier_sweep                       # every scene, ns/sample
//!   valgrind --tool=callgrind --toggle-collect='*Estimator*estimate_with*' \
//!     target/release/deps/tier_sweep-<hash> --scene 1 --repeats 1 --between
//!
//! Arguments: `--scene N` (0 example_pull, 1 cantilever_push_ka, 2
//! stretch_pull_5cmH2O; all without), `--repeats N` (sweeps timed, 200),
//! `--between` (at 1.009 times the pressure, between tables built at
//! 1.006 and 1.012 times it), `--tier T` (table, the default; exact, auto,
//! linear), `--tolerance TOL` (the exact tier's, 1e-10).

use std::hint::black_box;
use std::time::Instant;

use bfp_force::bench::standard_scenes;
use bfp_force::model::SolveOptions;
use bfp_force::scene::Tier;
use bfp_force::tiers::{Estimator, TableOptions};

fn main() {
    let mut scene: Option<usize> = None;
    let mut repeats = 200usize;
    let mut between = false;
    let mut tier = Tier::Table;
    let mut tolerance = 1e-10;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--scene" => scene = args.next().and_then(|v| v.parse().ok()),
            "--repeats" => repeats = args.next().and_then(|v| v.parse().ok()).unwrap_or(200),
            "--between" => between = true,
            "--tier" => tier = args.next().and_then(|v| v.parse().ok()).unwrap_or(tier),
            "--tolerance" => {
                tolerance = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(tolerance)
            }
            _ => {} // cargo bench passes --bench
        }
    }
    let scenes = standard_scenes(2000).expect("bench scenes");
    for (i, s) in scenes.iter().enumerate() {
        if scene.is_some_and(|n| n != i) {
            continue;
        }
        let mut params = s.params.clone();
        params.tier = tier;
        let mut est =
            Estimator::with_options(&params, TableOptions::default(), SolveOptions { tolerance })
                .expect("estimator");
        if between {
            for factor in [1.03, 1.012, 1.006] {
                est.set_pressure(factor * params.pressure)
                    .expect("pressure");
                est.fill_tables(8).expect("tables");
            }
            est.set_pressure(1.009 * params.pressure).expect("pressure");
        }
        let mut served = 0usize;
        for &x in &s.displacements {
            served += usize::from(est.estimate(x).tier == tier);
        }
        let started = Instant::now();
        for _ in 0..repeats {
            for &x in &s.displacements {
                black_box(est.estimate(black_box(x)));
            }
        }
        let ns = started.elapsed().as_secs_f64() * 1e9 / (repeats * s.displacements.len()) as f64;
        println!(
            "{:<20} {tier:<6} {:<8} {:>9.1} ns/sample  ({served} of {} samples by that tier)",
            s.name,
            if between { "between" } else { "at build" },
            ns,
            s.displacements.len()
        );
    }
}
