//! The calibration uncertainty in `bfp solve` and `bfp stiffness`: the JSON
//! fields, the plain-text line, and `--monte-carlo` with its progress bar.

use std::time::{Duration, Instant};

use serde_json::{json, Map, Value};

use crate::model::SolveOptions;
use crate::scene::Params;
use crate::uncertainty::{monte_carlo, Budget, MonteCarlo};

/// `force_uncertainty` (N, null without sigmas), `uncertainty_budget` (an
/// object, empty without sigmas) and, where the linear propagation is not
/// to be trusted, `uncertainty_note`.
pub fn json_fields(budget: Option<&Budget>, note: Option<&str>) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert(
        "force_uncertainty".into(),
        match budget {
            Some(b) => json!(b.force_uncertainty),
            None => Value::Null,
        },
    );
    o.insert(
        "uncertainty_budget".into(),
        match budget {
            Some(b) => json!(b),
            None => json!({}),
        },
    );
    if let Some(note) = note {
        o.insert("uncertainty_note".into(), json!(note));
    }
    o
}

/// The plain-text line: sigma_f, relative, and the largest contribution.
pub fn line(force: f64, budget: &Budget, unit: f64, unit_name: &str) -> String {
    let top = budget
        .entries()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|(i, c)| format!("; largest {} {:+.3} {unit_name}", i.name(), c * unit))
        .unwrap_or_default();
    format!(
        "{:12.4} {unit_name} (1 sigma, {:.2} %){top}",
        budget.force_uncertainty * unit,
        100.0 * budget.force_uncertainty / force.abs()
    )
}

/// `bfp solve --monte-carlo N`: the draws, with a progress bar on stderr
/// once they have run for a second (hidden where stderr is no terminal).
pub fn run_monte_carlo(
    params: &Params,
    displacement: f64,
    draws: usize,
    seed: u64,
    options: SolveOptions,
) -> MonteCarlo {
    let started = Instant::now();
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(draws as u64);
    let mut shown = false;
    let mc = monte_carlo(params, displacement, draws, seed, options, || {
        bar.inc(1);
        if !shown && started.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            shown = true;
        }
    });
    bar.finish_and_clear();
    mc
}
