//! The table tier's cost per sample on the sweeps of `bfp bench`, by scene,
//! at the build pressure or between two tables over pressure: a plain loop
//! (no criterion), so that `valgrind --tool=callgrind` counts its
//! instructions, the same on every run (docs/tiers.md quotes both).
//!
//!   cargo bench --bench table_lookup                     # every scene, ns/sample
//!   valgrind --tool=callgrind --toggle-collect='*Estimator*estimate_with*' \
//!     target/release/deps/table_lookup-* --scene 1 --repeats 2 --between
//!
//! Arguments: `--scene N` (0 example_pull, 1 cantilever_push_ka, 2
//! stretch_pull_5cmH2O; all without), `--repeats N` (sweeps timed, 200),
//! `--between` (at 1.009 times the pressure, between tables built at
//! 1.006 and 1.012 times it).

use std::hint::black_box;
use std::time::Instant;

use bfp_force::bench::standard_scenes;
use bfp_force::scene::Tier;
use bfp_force::tiers::Estimator;

fn main() {
    let mut scene: Option<usize> = None;
    let mut repeats = 200usize;
    let mut between = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--scene" => scene = args.next().and_then(|v| v.parse().ok()),
            "--repeats" => repeats = args.next().and_then(|v| v.parse().ok()).unwrap_or(200),
            "--between" => between = true,
            _ => {} // cargo bench passes --bench
        }
    }
    let scenes = standard_scenes(2000).expect("bench scenes");
    for (i, s) in scenes.iter().enumerate() {
        if scene.is_some_and(|n| n != i) {
            continue;
        }
        let mut params = s.params.clone();
        params.tier = Tier::Table;
        let mut est = Estimator::new(&params).expect("estimator");
        if between {
            for factor in [1.03, 1.012, 1.006] {
                est.set_pressure(factor * params.pressure)
                    .expect("pressure");
                est.fill_tables(8).expect("tables");
            }
            est.set_pressure(1.009 * params.pressure).expect("pressure");
        }
        let mut tabled = 0usize;
        for &x in &s.displacements {
            tabled += usize::from(est.estimate(x).tier == Tier::Table);
        }
        let started = Instant::now();
        for _ in 0..repeats {
            for &x in &s.displacements {
                black_box(est.estimate(black_box(x)));
            }
        }
        let ns = started.elapsed().as_secs_f64() * 1e9 / (repeats * s.displacements.len()) as f64;
        println!(
            "{:<20} {:<8} {:>8.1} ns/sample  ({tabled} of {} samples from the tables)",
            s.name,
            if between { "between" } else { "at build" },
            ns,
            s.displacements.len()
        );
    }
}
