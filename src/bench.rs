//! `bfp bench`: what each tier costs per sample and how far it is from the
//! exact force, measured on each scene's deflection range.
//!
//! The reference is the exact tier (the quadrature) at a tolerance 100
//! times tighter than its default, so the exact tier's own error shows too;
//! the second exact method (the ODE shooting, the tables' check) is
//! measured against the same reference, warm-started as the tier is. Times
//! are medians over repeated sweeps, the samples of a sweep in order (a
//! ramp, as a piezo delivers them), so the exact tier runs warm as in the
//! node.

use std::hint::black_box;
use std::time::Instant;

use serde::Serialize;

use crate::model::{ModelError, SolveOptions, Solver};
use crate::scene::{Params, Tier};
use crate::tiers::{Estimator, TableOptions};
use crate::uncertainty::Sigmas;

/// One row of the benchmark table (and of `bfp bench --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchRow {
    pub scene: String,
    pub tier: String,
    pub setting: String,
    pub ns_per_sample: f64,
    pub max_rel_error: f64,
    pub median_rel_error: f64,
    /// Time to set the tier up (the table build where it needs one), us.
    pub build_us: f64,
    /// Largest |error| / error_bound over the sweep (<= 1 when every bound holds).
    #[serde(skip)]
    pub max_error_over_bound: f64,
    /// Table rows: the largest relative disagreement of the two exact
    /// methods over the table's nodes (null elsewhere).
    pub cross_check: Option<f64>,
}

/// A scene to benchmark and the displacements to sweep.
pub struct BenchScene {
    pub name: String,
    pub params: Params,
    pub displacements: Vec<f64>,
}

/// The scenes of the bench table in docs/tiers.md: the paper's example cell pulled to
/// 0.95 f_max, a cantilever push with area stretch and a series spring to
/// 0.99 of the push limit, and a stretchable cell pulled at twice its
/// reference pressure (its table is rebuilt at that pressure).
pub fn standard_scenes(samples: usize) -> Result<Vec<BenchScene>, ModelError> {
    let mut scenes = Vec::new();
    let ramp = |to: f64| -> Vec<f64> {
        (1..=samples)
            .map(|i| to * i as f64 / samples as f64)
            .collect()
    };

    let pull = Params::default();
    let s = Solver::new(&pull.model_scene(), pull.pressure, SolveOptions::default())?;
    let to = s.solve_force(
        0.95 * s
            .force_limit()
            .expect("fixed contact has f_max")
            .state
            .force,
    )?;
    scenes.push(BenchScene {
        name: "example_pull".into(),
        params: pull,
        displacements: ramp(to.displacement),
    });

    let push = Params {
        contact: crate::model::Contact::Free,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        ..Params::default()
    };
    let s = Solver::new(&push.model_scene(), push.pressure, SolveOptions::default())?;
    let limit = s
        .push_limit()
        .expect("free contact has a push limit")
        .state
        .displacement;
    scenes.push(BenchScene {
        name: "cantilever_push_ka".into(),
        params: push,
        displacements: ramp(0.99 * limit),
    });

    let stretch = Params {
        area_modulus: 0.5,
        pressure: 2.0 * Params::default().pressure,
        ..Params::default()
    };
    let s = Solver::new(
        &stretch.model_scene(),
        stretch.pressure,
        SolveOptions::default(),
    )?;
    let to = s.solve_force(
        0.95 * s
            .force_limit()
            .expect("fixed contact has f_max")
            .state
            .force,
    )?;
    scenes.push(BenchScene {
        name: "stretch_pull_5cmH2O".into(),
        params: stretch,
        displacements: ramp(to.displacement),
    });
    Ok(scenes)
}

struct Setting {
    tier: Tier,
    label: String,
    table: TableOptions,
    solve: SolveOptions,
    budget: f64,
    /// With the calibration uncertainty on (every estimate carries it).
    uncertainty: bool,
}

/// The sigmas of the uncertainty rows: every input the scene has, at a
/// lab's typical errors (0.1 um on the radii, 0.2 um on the projection, a
/// 2 Pa pressure offset, 10 % of K_A and gamma, 5 % of k, 10 nm of piezo
/// zero, 1 % of length scale).
pub fn typical_sigmas(p: &Params) -> Sigmas {
    Sigmas {
        pipette_radius: 0.1e-6,
        cell_radius: 0.1e-6,
        contact_radius: if p.contact_radius > 0.0 { 0.1e-6 } else { 0.0 },
        projection_length: 0.2e-6,
        pressure: 2.0,
        area_modulus: 0.1 * p.area_modulus,
        adhesion_energy: 0.1 * p.adhesion_energy,
        series_stiffness: 0.05 * p.series_stiffness,
        piezo_zero: 10e-9,
        length_scale: 0.01,
    }
}

fn settings() -> Vec<Setting> {
    let base = |tier, label: &str| Setting {
        tier,
        label: label.to_string(),
        table: TableOptions::default(),
        solve: SolveOptions::default(),
        budget: 1e-3,
        uncertainty: false,
    };
    let mut out = vec![base(Tier::Linear, "k_eq29")];
    for target in [1e-5, 2e-7, 1e-9] {
        let mut s = base(Tier::Table, "");
        s.table.target = target;
        s.label = format!("target {target:.0e}");
        out.push(s);
    }
    for tol in [1e-8, 1e-10] {
        let mut s = base(Tier::Exact, "");
        s.solve.tolerance = tol;
        s.label = format!("tolerance {tol:.0e}");
        out.push(s);
    }
    for budget in [1e-3, 1e-6] {
        let mut s = base(Tier::Auto, "");
        s.budget = budget;
        s.label = format!("budget {budget:.0e}");
        out.push(s);
    }
    // The default table and exact settings again with every estimate's
    // calibration uncertainty: its cost beside theirs.
    let mut table = base(Tier::Table, "target 2e-7 + sigma_f");
    table.uncertainty = true;
    out.push(table);
    let mut exact = base(Tier::Exact, "tolerance 1e-10 + sigma_f");
    exact.uncertainty = true;
    out.push(exact);
    out
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Runs every setting on every scene; `progress` hears of each row.
pub fn run(
    scenes: &[BenchScene],
    mut progress: impl FnMut(&BenchRow),
) -> Result<Vec<BenchRow>, ModelError> {
    let mut rows = Vec::new();
    for scene in scenes {
        // Reference forces: exact at a tolerance 100x tighter than the default.
        let reference = {
            let tight = SolveOptions {
                tolerance: SolveOptions::default().tolerance * 1e-2,
            };
            let mut params = scene.params.clone();
            params.tier = Tier::Exact;
            let mut e = Estimator::with_options(&params, TableOptions::default(), tight)?;
            scene
                .displacements
                .iter()
                .map(|&x| {
                    let est = e.estimate(x);
                    if est.valid {
                        Ok(est.force)
                    } else {
                        Err(ModelError::NoConvergence {
                            what: format!("benchmark reference at {x:e} m: {}", est.message),
                            iterations: 0,
                            residual: f64::NAN,
                        })
                    }
                })
                .collect::<Result<Vec<f64>, ModelError>>()?
        };
        for setting in settings() {
            let mut params = scene.params.clone();
            params.tier = setting.tier;
            params.error_budget = setting.budget;
            if setting.uncertainty {
                params.sigmas = typical_sigmas(&params);
            }
            let started = Instant::now();
            let mut est = Estimator::with_options(&params, setting.table, setting.solve)?;
            let build_us = started.elapsed().as_secs_f64() * 1e6;
            let mut errors = Vec::with_capacity(reference.len());
            let mut over_bound: f64 = 0.0;
            for (&x, &f_ref) in scene.displacements.iter().zip(&reference) {
                let e = est.estimate(x);
                let err = (e.force - f_ref).abs();
                // A row with the uncertainty on that does not deliver one
                // has not measured its cost.
                let uncertain = !setting.uncertainty || e.force_uncertainty.is_finite();
                errors.push(if e.valid && uncertain {
                    err / f_ref.abs()
                } else {
                    f64::INFINITY
                });
                over_bound = over_bound.max(err / e.error_bound);
            }
            let repeats = if setting.tier == Tier::Exact { 3 } else { 30 };
            let mut times = Vec::with_capacity(repeats);
            for _ in 0..repeats {
                let t = Instant::now();
                for &x in &scene.displacements {
                    black_box(est.estimate(black_box(x)));
                }
                times.push(t.elapsed().as_secs_f64() * 1e9 / scene.displacements.len() as f64);
            }
            let label = match (setting.tier, est.table()) {
                (Tier::Table, Some(_)) if setting.uncertainty => setting.label.clone(),
                (Tier::Table, Some(t)) => format!("{} ({} nodes)", setting.label, t.len()),
                _ => setting.label.clone(),
            };
            let max = errors.iter().copied().fold(0.0, f64::max);
            let cross_check = match setting.tier {
                Tier::Table | Tier::Auto => est.table_cross_check(),
                _ => None,
            };
            let row = BenchRow {
                scene: scene.name.clone(),
                tier: setting.tier.as_str().to_string(),
                setting: label,
                ns_per_sample: median(&mut times),
                max_rel_error: max,
                median_rel_error: median(&mut errors),
                build_us,
                max_error_over_bound: over_bound,
                cross_check,
            };
            progress(&row);
            rows.push(row);
        }
        // The second exact method beside the tiers: the ODE shooting
        // (src/model/solver/), warm-started from the previous sample as
        // the exact tier is.
        for tolerance in [1e-8, 1e-10] {
            let started = Instant::now();
            let solver = Solver::new(
                &scene.params.model_scene(),
                scene.params.pressure,
                SolveOptions { tolerance },
            )?;
            let build_us = started.elapsed().as_secs_f64() * 1e6;
            let sweep = || {
                let mut last = None;
                scene
                    .displacements
                    .iter()
                    .map(|&x| {
                        let s = solver.solve_displacement(black_box(x), last.as_ref()).ok();
                        let force = s.as_ref().map(|s| s.force);
                        if s.is_some() {
                            last = s;
                        }
                        force
                    })
                    .collect::<Vec<_>>()
            };
            let mut errors: Vec<f64> = sweep()
                .iter()
                .zip(&reference)
                .map(|(f, f_ref)| match f {
                    Some(f) => (f - f_ref).abs() / f_ref.abs(),
                    None => f64::INFINITY,
                })
                .collect();
            let mut times = Vec::with_capacity(3);
            for _ in 0..3 {
                let t = Instant::now();
                black_box(sweep());
                times.push(t.elapsed().as_secs_f64() * 1e9 / scene.displacements.len() as f64);
            }
            let row = BenchRow {
                scene: scene.name.clone(),
                tier: "shooting".into(),
                setting: format!("tolerance {tolerance:.0e}"),
                ns_per_sample: median(&mut times),
                max_rel_error: errors.iter().copied().fold(0.0, f64::max),
                median_rel_error: median(&mut errors),
                build_us,
                max_error_over_bound: f64::NAN,
                cross_check: None,
            };
            progress(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}
