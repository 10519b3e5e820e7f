//! Kinetic parameters from contact events, by maximum likelihood on every
//! event (pure math: no I/O, no ROS).
//!
//! Three views of the same bonds, each from its own kind of event:
//!
//! - [`dfs`]: dynamic force spectroscopy, the rupture forces of the ramps
//!   (bonds that ruptured without a force clamp), each at its own loading
//!   rate: Bell-Evans and Dudko-Hummer-Szabo (nu = 1/2, 2/3) densities;
//!   plus the classic view, the most-probable force per loading-rate bin
//!   against ln(rate).
//! - [`clamp`]: force-clamp lifetimes, slip and two-pathway catch-slip
//!   bonds, and [`two_state`], the two-state catch bond.
//! - [`adhesion`]: the adhesion frequency against contact duration
//!   (Chesla, Selvaraj and Zhu 1998), with each contact's own area.
//!
//! The observable window. The detector calls a plateau before a rupture a
//! force clamp only if it lasted at least `event_clamp_min_duration`
//! (t_min): a bond that broke sooner at the clamp force is no clamp event
//! at all. The lifetimes seen are therefore the lifetimes >= t_min, and the
//! clamp likelihood is the density conditional on t >= t_min (for an
//! exponential, k exp(-k (t - t_min)), by memorylessness). Fitting the
//! plain exponential to the observed lifetimes would bias every rate low.
//! Each event carries its own t_min, so recordings made with different
//! detector settings pool correctly.
//!
//! Parameters are fitted as logarithms (rates, lengths and the barrier
//! stay positive) in internal units of pN, nm, s and kT, and reported in
//! SI (x_beta in m, rates in 1/s, the barrier in J). Intervals are 95 %
//! profile-likelihood intervals ([`optim`]); an end the likelihood does not
//! bound within a factor e^40 of the estimate is `None` (the lower end of
//! a positive parameter then is 0).

pub mod adhesion;
pub mod clamp;
pub mod dfs;
pub mod gof;
pub mod optim;
pub mod two_state;

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// Boltzmann's constant (J/K, exact in SI since 2019).
pub const BOLTZMANN: f64 = 1.380_649e-23;
/// The temperature unless the user says otherwise (K).
pub const DEFAULT_TEMPERATURE: f64 = 298.15;
/// The detector's default `event_clamp_min_duration` (s): the lower end of
/// the observable lifetime window for an event file.
pub const DEFAULT_MIN_LIFETIME: f64 = 0.02;
/// A model is fitted only with at least this many events per parameter.
pub const MIN_EVENTS_PER_PARAMETER: usize = 3;

/// The optimiser keeps every log-parameter within +-this (e^60): beyond,
/// the objective is a penalty that leads back.
pub(crate) const LOG_BOX: f64 = 60.0;
/// The objective's value where the model is infeasible, scaled by how far
/// (so that Nelder-Mead finds its way back); far below any real lnL.
pub(crate) const PENALTY: f64 = -1e200;

/// One contact cycle, as the kinetics need it (SI; NaN where a value does
/// not apply, as the detector reports it).
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub bond: bool,
    /// N
    pub rupture_force: f64,
    /// N/s
    pub loading_rate: f64,
    /// N
    pub clamp_force: f64,
    /// s
    pub lifetime: f64,
    /// s
    pub contact_duration: f64,
    /// m
    pub contact_radius: f64,
    /// The observable window's lower end for this event's lifetime (s):
    /// the detector's `event_clamp_min_duration` it was found with.
    pub min_lifetime: f64,
}

impl Event {
    /// From a detector event, found with clamp window `min_lifetime`.
    pub fn from_contact_event(e: &crate::events::ContactEvent, min_lifetime: f64) -> Event {
        Event {
            bond: e.bond,
            rupture_force: e.rupture_force,
            loading_rate: e.loading_rate,
            clamp_force: e.clamp_force,
            lifetime: e.lifetime,
            contact_duration: e.contact_duration,
            contact_radius: e.contact_radius,
            min_lifetime,
        }
    }
}

/// What the analysis needs besides the events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// K
    pub temperature: f64,
    /// Intervals by percentile bootstrap with this many resamples instead
    /// of the profile likelihood (0: profile likelihood).
    pub bootstrap: usize,
    /// Goodness-of-fit p-values by a parametric bootstrap of this many
    /// simulated data sets, each refitted (0: the asymptotic p-value).
    pub gof_bootstrap: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            temperature: DEFAULT_TEMPERATURE,
            bootstrap: 0,
            gof_bootstrap: 0,
        }
    }
}

impl Options {
    /// kT in pN nm, the internal energy unit.
    pub fn kt_pn_nm(&self) -> f64 {
        BOLTZMANN * self.temperature * 1e21
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum KineticsError {
    #[error("no events to fit")]
    NoEvents,
    #[error("temperature {0} K is not a positive number")]
    Temperature(f64),
    #[error("bootstrap needs at least 20 resamples for a 95 % interval, got {0}")]
    Bootstrap(usize),
    #[error(
        "a goodness-of-fit bootstrap needs at least 19 resamples for a p-value of 5 %, got {0}"
    )]
    GofBootstrap(usize),
}

/// How an interval was found.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IntervalMethod {
    ProfileLikelihood,
    Bootstrap {
        resamples: usize,
    },
    /// From the observed information in the fitted (log / tanh)
    /// parameters, mapped back: the two-state model's.
    Wald,
}

/// One fitted parameter (SI) and its 95 % interval (`None`: not bounded by
/// the data on that side).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub name: &'static str,
    pub value: f64,
    pub ci95: (Option<f64>, Option<f64>),
}

/// A fitted model.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub model: &'static str,
    /// Events the likelihood is over.
    pub n: usize,
    pub parameters: Vec<Estimate>,
    pub log_likelihood: f64,
    /// 2 k - 2 lnL.
    pub aic: f64,
    pub interval: IntervalMethod,
    /// The optimiser's log-parameters (internal units), for plots and
    /// warm starts.
    pub theta: Vec<f64>,
    /// Parameters whose estimate sits at the search range's bound (their
    /// interval is open on that side).
    pub at_bound: Vec<&'static str>,
    /// Parameters the data hardly determine, and why.
    pub weakly_identified: Vec<Weak>,
    /// Whether the model describes the data ([`gof`]).
    pub gof: Option<Box<gof::Gof>>,
    /// The unit of the density whose log the log-likelihood sums ("1/s"
    /// for lifetimes, "1/N" for rupture forces, "1" for the adhesion
    /// trials' probabilities): lnL and AIC change with it, differences
    /// between models of one part do not.
    pub density_unit: &'static str,
}

/// A parameter the data hardly determine.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weak {
    pub parameter: &'static str,
    /// "upper end open", "lower end open", "at the search range's bound",
    /// or "ridge with NAME (correlation R)".
    pub reason: String,
}

/// |correlation| of two log-parameters above which the likelihood is a
/// ridge along them: only a combination of the two is determined.
pub const RIDGE_CORRELATION: f64 = 0.99;

/// The weakly identified parameters of a maximum: ends the interval
/// search left open (`open[j]`: lower, upper), parameters at the search
/// range's bound, and pairs whose correlation exceeds
/// [`RIDGE_CORRELATION`] (`corr`: the parameters its rows are, and the
/// correlation matrix of the log-parameters at the maximum).
pub(crate) fn weakness(
    names: &[&'static str],
    open: &[(bool, bool)],
    at_bound: &[&'static str],
    corr: Option<(&[usize], nalgebra::DMatrix<f64>)>,
) -> Vec<Weak> {
    let mut out = Vec::new();
    let mut say = |j: usize, reason: String| {
        out.push(Weak {
            parameter: names[j],
            reason,
        })
    };
    for (j, name) in names.iter().enumerate() {
        if at_bound.contains(name) {
            say(j, "at the search range's bound".into());
        }
        if open[j].0 {
            say(j, "lower end open".into());
        }
        if open[j].1 {
            say(j, "upper end open".into());
        }
    }
    if let Some((rows, c)) = corr {
        for (a, &i) in rows.iter().enumerate() {
            for (b, &k) in rows.iter().enumerate() {
                if i != k && c[(a, b)].abs() > RIDGE_CORRELATION {
                    say(
                        i,
                        format!("ridge with {} (correlation {:+.3})", names[k], c[(a, b)]),
                    );
                }
            }
        }
    }
    out
}

impl Fit {
    /// The estimate named `name` (SI).
    pub fn get(&self, name: &str) -> Option<&Estimate> {
        self.parameters.iter().find(|e| e.name == name)
    }

    /// The value named `name` (SI; NaN if absent).
    pub fn value(&self, name: &str) -> f64 {
        self.get(name).map_or(f64::NAN, |e| e.value)
    }
}

/// A model fitted, or left out with the reason.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelResult {
    Fitted(Fit),
    LeftOut { reason: String },
}

impl ModelResult {
    pub fn fit(&self) -> Option<&Fit> {
        match self {
            ModelResult::Fitted(f) => Some(f),
            ModelResult::LeftOut { .. } => None,
        }
    }
}

impl Serialize for ModelResult {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ModelResult::LeftOut { reason } => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("left_out", reason)?;
                m.end()
            }
            ModelResult::Fitted(f) => {
                let mut m = s.serialize_map(None)?;
                for p in &f.parameters {
                    m.serialize_entry(p.name, &p.value)?;
                    m.serialize_entry(&format!("{}_ci95", p.name), &[p.ci95.0, p.ci95.1])?;
                }
                m.serialize_entry("log_likelihood", &f.log_likelihood)?;
                m.serialize_entry("aic", &f.aic)?;
                m.serialize_entry("n", &f.n)?;
                m.serialize_entry("density_unit", &f.density_unit)?;
                m.serialize_entry("interval", &f.interval)?;
                m.serialize_entry("at_bound", &f.at_bound)?;
                m.serialize_entry("weakly_identified", &f.weakly_identified)?;
                m.serialize_entry("gof", &f.gof)?;
                m.end()
            }
        }
    }
}

/// Sets `gof` of a fitted model.
pub(crate) fn with_gof(mut r: ModelResult, g: impl FnOnce(&Fit) -> gof::Gof) -> ModelResult {
    if let ModelResult::Fitted(f) = &mut r {
        f.gof = Some(Box::new(g(f)));
    }
    r
}

/// The fitted model with the lowest AIC, by name.
pub fn best(models: &[(&'static str, &ModelResult)]) -> Option<&'static str> {
    models
        .iter()
        .filter_map(|(name, r)| r.fit().map(|f| (*name, f.aic)))
        .filter(|(_, a)| a.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(n, _)| n)
}

/// An event left out of one part of the analysis, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Exclusion {
    /// Index into the events given.
    pub event: usize,
    /// "dfs", "clamp" or "adhesion".
    pub part: &'static str,
    /// The reason with this event's values.
    pub reason: String,
    /// The reason without them, the same for every event left out so:
    /// what exclusions are counted by.
    pub kind: &'static str,
}

/// How many events each part left out for each kind of reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExclusionCount {
    pub part: &'static str,
    pub kind: &'static str,
    pub events: usize,
}

/// The exclusions counted by (part, kind), in order of first appearance.
pub fn count_exclusions(excluded: &[Exclusion]) -> Vec<ExclusionCount> {
    let mut out: Vec<ExclusionCount> = Vec::new();
    for x in excluded {
        match out
            .iter_mut()
            .find(|c| c.part == x.part && c.kind == x.kind)
        {
            Some(c) => c.events += 1,
            None => out.push(ExclusionCount {
                part: x.part,
                kind: x.kind,
                events: 1,
            }),
        }
    }
    out
}

/// A model's description for the generic fit: parameter names, the factor
/// lnL of the log-parameters.
pub(crate) type Objective<'a> = Box<dyn Fn(&[f64]) -> f64 + Sync + 'a>;

/// from exp(theta) to SI, and the objective.
pub(crate) struct Model<'a> {
    pub name: &'static str,
    pub names: &'static [&'static str],
    /// SI value = exp(theta_j) * scale_j.
    pub scales: Vec<f64>,
    /// lnL (with [`PENALTY`] where infeasible), log-parameters.
    pub objective: Objective<'a>,
    pub starts: Vec<Vec<f64>>,
    pub n: usize,
    /// [`Fit::density_unit`].
    pub density_unit: &'static str,
}

/// The objective's guard: the search box and NaN.
pub(crate) fn boxed(theta: &[f64], lnl: impl FnOnce() -> f64) -> f64 {
    let excess: f64 = theta.iter().map(|t| (t.abs() - LOG_BOX).max(0.0)).sum();
    if excess > 0.0 || theta.iter().any(|t| !t.is_finite()) {
        return PENALTY * (1.0 + excess.min(1e6));
    }
    let v = lnl();
    if v.is_nan() {
        PENALTY
    } else {
        v
    }
}

/// Too few events for `k` parameters?
pub(crate) fn too_few(n: usize, k: usize, what: &str) -> Option<ModelResult> {
    let need = MIN_EVENTS_PER_PARAMETER * k;
    (n < need).then(|| ModelResult::LeftOut {
        reason: format!(
            "needs at least {need} {what} ({MIN_EVENTS_PER_PARAMETER} per parameter), has {n}"
        ),
    })
}

impl Model<'_> {
    /// The maximum: (theta, lnL), or None if no start is feasible.
    pub fn maximum(&self) -> Option<(Vec<f64>, f64)> {
        let f = |t: &[f64]| (self.objective)(t);
        optim::maximize(&f, &self.starts).filter(|(_, v)| *v > PENALTY * 0.5)
    }

    fn si(&self, j: usize, t: f64) -> f64 {
        t.exp() * self.scales[j]
    }

    /// Fit with profile-likelihood intervals.
    pub fn fit(&self) -> ModelResult {
        let Some((theta, lmax)) = self.maximum() else {
            return ModelResult::LeftOut {
                reason: "no parameters give the data a finite likelihood".into(),
            };
        };
        let f = |t: &[f64]| (self.objective)(t);
        let ends = optim::profile_intervals(&f, &theta, lmax);
        let at_bound = self.at_bound(&theta);
        let open: Vec<(bool, bool)> = ends
            .iter()
            .map(|e| (e.0.is_none(), e.1.is_none()))
            .collect();
        let all: Vec<usize> = (0..theta.len()).collect();
        let corr = optim::correlations(&f, &theta).map(|c| (all.as_slice(), c));
        let weakly_identified = weakness(self.names, &open, &at_bound, corr);
        let parameters = self
            .names
            .iter()
            .enumerate()
            .map(|(j, name)| Estimate {
                name,
                value: self.si(j, theta[j]),
                ci95: (
                    Some(ends[j].0.map_or(0.0, |t| self.si(j, t))),
                    ends[j].1.map(|t| self.si(j, t)),
                ),
            })
            .collect();
        ModelResult::Fitted(Fit {
            model: self.name,
            n: self.n,
            parameters,
            log_likelihood: lmax,
            aic: 2.0 * theta.len() as f64 - 2.0 * lmax,
            interval: IntervalMethod::ProfileLikelihood,
            theta,
            at_bound,
            weakly_identified,
            gof: None,
            density_unit: self.density_unit,
        })
    }

    /// Parameters within e^0.5 of the search box's edge.
    fn at_bound(&self, theta: &[f64]) -> Vec<&'static str> {
        theta
            .iter()
            .zip(self.names)
            .filter(|(t, _)| t.abs() > LOG_BOX - 0.5)
            .map(|(_, n)| *n)
            .collect()
    }

    /// The maximum started from `theta` alone (a refit of data simulated
    /// from a fit, whose maximum lies near it).
    pub fn maximum_from(&self, theta: &[f64]) -> Option<(Vec<f64>, f64)> {
        let f = |t: &[f64]| (self.objective)(t);
        optim::maximize(&f, &[theta.to_vec()]).filter(|(_, v)| *v > PENALTY * 0.5)
    }
}

/// Percentile-bootstrap intervals: `refit(i)` fits resample i (the
/// caller draws it from its own seed, so the answer does not depend on
/// the thread count) and gives its log-parameters.
pub(crate) fn bootstrap_fit(
    model: &Model<'_>,
    resamples: usize,
    refit: impl Fn(usize) -> Option<Vec<f64>> + Sync,
) -> ModelResult {
    use rayon::prelude::*;
    let Some((theta, lmax)) = model.maximum() else {
        return ModelResult::LeftOut {
            reason: "no parameters give the data a finite likelihood".into(),
        };
    };
    let draws: Vec<Vec<f64>> = (0..resamples).into_par_iter().filter_map(&refit).collect();
    let f = |t: &[f64]| (model.objective)(t);
    let at_bound = model.at_bound(&theta);
    let open: Vec<(bool, bool)> = (0..theta.len())
        .map(|j| {
            // A percentile end at the search box is no end.
            let mut v: Vec<f64> = draws.iter().map(|d| d[j]).collect();
            v.sort_by(f64::total_cmp);
            let q = |p: f64| {
                v.get(((v.len().max(1) - 1) as f64 * p).round() as usize)
                    .copied()
            };
            (
                q(0.025).is_none_or(|t| t < -(LOG_BOX - 0.5)),
                q(0.975).is_none_or(|t| t > LOG_BOX - 0.5),
            )
        })
        .collect();
    let all: Vec<usize> = (0..theta.len()).collect();
    let corr = optim::correlations(&f, &theta).map(|c| (all.as_slice(), c));
    let weakly_identified = weakness(model.names, &open, &at_bound, corr);
    let parameters = model
        .names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let mut v: Vec<f64> = draws.iter().map(|d| d[j]).collect();
            v.sort_by(f64::total_cmp);
            let q = |p: f64| -> Option<f64> {
                if v.is_empty() {
                    return None;
                }
                let i = ((v.len() - 1) as f64 * p).round() as usize;
                Some(model.si(j, v[i]))
            };
            Estimate {
                name,
                value: model.si(j, theta[j]),
                ci95: (q(0.025), q(0.975)),
            }
        })
        .collect();
    ModelResult::Fitted(Fit {
        model: model.name,
        n: model.n,
        parameters,
        log_likelihood: lmax,
        aic: 2.0 * theta.len() as f64 - 2.0 * lmax,
        interval: IntervalMethod::Bootstrap {
            resamples: draws.len(),
        },
        theta,
        at_bound,
        weakly_identified,
        gof: None,
        density_unit: model.density_unit,
    })
}

/// A small deterministic generator for bootstrap resamples (splitmix64):
/// resample i of a run is always the same.
pub(crate) fn resample_indices(n: usize, seed: u64) -> Vec<usize> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z % n as u64) as usize
        })
        .collect()
}

/// Groups of `values` (indices into them, ascending by value) for a binned
/// view; equal values are never split between groups. In order of
/// preference:
///
/// 1. few distinct values (at most `max_bins`, each at least
///    `min(min_per_bin, 3)` times): one group per value;
/// 2. clusters, the levels an experiment set (clamp forces, pulling
///    speeds): the k - 1 widest gaps, each wider than twice the standard
///    deviation of the cluster on either side, every cluster with at
///    least `min(min_per_bin, 3)` members; the largest such k <= `max_bins`;
/// 3. else `max_bins` or fewer groups of near-equal count (at least
///    `min_per_bin` each where there are enough), filled with whole runs
///    of equal values: a run larger than a group's share is a group of
///    its own, and the rest share the remaining groups.
pub(crate) fn groups(values: &[f64], max_bins: usize, min_per_bin: usize) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..values.len()).collect();
    idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let n = idx.len();
    if n == 0 {
        return Vec::new();
    }
    let max_bins = max_bins.max(1);
    let least = min_per_bin.clamp(1, 3);
    let v = |k: usize| values[idx[k]];
    // Runs of equal values: [start, end) into idx.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for k in 0..n {
        match runs.last_mut() {
            Some(r) if v(k) == v(r.0) => r.1 = k + 1,
            _ => runs.push((k, k + 1)),
        }
    }
    let cut = |bounds: &[usize]| -> Vec<Vec<usize>> {
        bounds
            .windows(2)
            .map(|w| idx[w[0]..w[1]].to_vec())
            .collect()
    };
    if runs.len() <= max_bins && runs.iter().all(|r| r.1 - r.0 >= least) {
        let mut b: Vec<usize> = runs.iter().map(|r| r.0).collect();
        b.push(n);
        return cut(&b);
    }
    if let Some(b) = clusters(&v, n, &runs, max_bins, least) {
        return cut(&b);
    }
    let nb = (n / min_per_bin.max(1)).clamp(1, max_bins);
    let mut bounds = vec![0];
    let (mut start, mut left) = (0, nb);
    for r in &runs {
        // Close the group before or after this run, whichever lands
        // nearer its share.
        let share = (n - start) as f64 / left as f64;
        let (before, after) = ((r.0 - start) as f64, (r.1 - start) as f64);
        if left > 1 && after >= share {
            let at = if before > 0.0 && share - before < after - share {
                r.0
            } else {
                r.1
            };
            bounds.push(at);
            start = at;
            left -= 1;
            if at == r.0 && left > 1 && (r.1 - start) as f64 >= (n - start) as f64 / left as f64 {
                bounds.push(r.1);
                start = r.1;
                left -= 1;
            }
        }
    }
    if *bounds.last().expect("0 is in") != n {
        bounds.push(n);
    }
    // A last group far below its share joins the one before.
    let k = bounds.len();
    if k > 2 && (n - bounds[k - 2]) * 2 < n / nb {
        bounds.remove(k - 2);
    }
    cut(&bounds)
}

/// The cluster boundaries of [`groups`] (positions into the sorted
/// values, 0 and n included), or None if the values form no clear clusters.
fn clusters(
    v: &impl Fn(usize) -> f64,
    n: usize,
    runs: &[(usize, usize)],
    max_bins: usize,
    least: usize,
) -> Option<Vec<usize>> {
    if runs.len() < 2 || max_bins < 2 {
        return None;
    }
    // Gaps between runs, widest first: (width, position of the run after).
    let mut gaps: Vec<(f64, usize)> = runs
        .windows(2)
        .map(|w| (v(w[1].0) - v(w[0].0), w[1].0))
        .collect();
    gaps.sort_by(|a, b| b.0.total_cmp(&a.0));
    let sd = |a: usize, b: usize| -> f64 {
        let m = (a..b).map(v).sum::<f64>() / (b - a) as f64;
        ((a..b).map(|k| (v(k) - m).powi(2)).sum::<f64>() / (b - a) as f64).sqrt()
    };
    for k in (2..=max_bins.min(gaps.len() + 1)).rev() {
        let mut b: Vec<usize> = gaps[..k - 1].iter().map(|g| g.1).collect();
        b.push(0);
        b.push(n);
        b.sort_unstable();
        if b.windows(2).any(|w| w[1] - w[0] < least) {
            continue;
        }
        let clear = (1..b.len() - 1).all(|j| {
            let gap = v(b[j]) - v(b[j] - 1);
            gap > 2.0 * sd(b[j - 1], b[j]).max(sd(b[j], b[j + 1]))
        });
        if clear {
            return Some(b);
        }
    }
    None
}

/// The whole analysis of a pooled set of events.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// K
    pub temperature: f64,
    /// Events given.
    pub events: usize,
    pub interval: IntervalMethod,
    pub dfs: dfs::DfsReport,
    pub clamp: clamp::ClampReport,
    pub adhesion: adhesion::AdhesionReport,
    /// Events left out of a part, with the reason.
    pub excluded: Vec<Exclusion>,
    /// Those counted by part and kind of reason.
    pub excluded_counts: Vec<ExclusionCount>,
    /// What a reader must not miss: a best model that its goodness of fit
    /// rejects at 5 %.
    pub notes: Vec<String>,
}

/// (rupture force, loading rate) of the ramps, the clamp lifetimes, the
/// adhesion trials, and the events left out.
pub type Partition = (
    Vec<(f64, f64)>,
    Vec<clamp::Lifetime>,
    Vec<adhesion::Trial>,
    Vec<Exclusion>,
);

/// The events each part fits, and those left out. A ramp rupture (a bond
/// with a rupture force and no clamp) goes to the spectrum, a clamp event
/// to the lifetimes, every cycle with a contact duration and a contact
/// radius to the adhesion frequency. An event is left out of a part only
/// if it has that part's values and they are wrong: a cycle without a
/// contact duration (a file of lifetimes only) is no adhesion trial, and
/// no exclusion either.
pub fn partition(events: &[Event]) -> Partition {
    let (mut ruptures, mut lifetimes, mut trials, mut excluded) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut out = |event: usize, part: &'static str, kind: &'static str, reason: String| {
        excluded.push(Exclusion {
            event,
            part,
            reason,
            kind,
        })
    };
    for (i, e) in events.iter().enumerate() {
        if e.contact_duration.is_nan() {
        } else if !(e.contact_duration.is_finite() && e.contact_duration > 0.0) {
            out(
                i,
                "adhesion",
                "contact duration not a positive number",
                format!(
                    "contact duration {} s is not a positive number",
                    e.contact_duration
                ),
            );
        } else if e.contact_radius.is_finite() && e.contact_radius > 0.0 {
            trials.push(adhesion::Trial {
                bond: e.bond,
                contact_duration: e.contact_duration,
                contact_area: std::f64::consts::PI * e.contact_radius * e.contact_radius,
            });
        } else {
            out(
                i,
                "adhesion",
                "contact radius not a positive number",
                format!(
                    "contact radius {:e} m is not a positive number",
                    e.contact_radius
                ),
            );
        }
        let clamped = e.clamp_force.is_finite();
        if e.lifetime.is_finite() || clamped {
            if !clamped {
                out(
                    i,
                    "clamp",
                    "a lifetime without a clamp force",
                    format!("a lifetime ({} s) without a clamp force", e.lifetime),
                );
            } else if !e.bond {
                out(
                    i,
                    "clamp",
                    "a clamp force on a cycle without a bond",
                    "a clamp force on a cycle without a bond".into(),
                );
            } else if !(e.lifetime > 0.0) {
                out(
                    i,
                    "clamp",
                    "a clamp force without a lifetime",
                    format!("clamp force without a lifetime (lifetime {})", e.lifetime),
                );
            } else if !(e.min_lifetime >= 0.0) {
                out(
                    i,
                    "clamp",
                    "the window's lower end not a number >= 0",
                    format!(
                        "observable window's lower end {} is not a number >= 0",
                        e.min_lifetime
                    ),
                );
            } else if e.lifetime < e.min_lifetime {
                out(
                    i,
                    "clamp",
                    "lifetime below the window's lower end",
                    format!(
                        "lifetime {} s below the observable window's lower end {} s",
                        e.lifetime, e.min_lifetime
                    ),
                );
            } else {
                lifetimes.push(clamp::Lifetime {
                    force: e.clamp_force,
                    lifetime: e.lifetime,
                    min_lifetime: e.min_lifetime,
                });
            }
        } else if e.bond && e.rupture_force.is_finite() {
            if !(e.loading_rate.is_finite() && e.loading_rate > 0.0) {
                out(
                    i,
                    "dfs",
                    "loading rate not a positive number",
                    format!(
                        "loading rate {:e} N/s is not a positive number",
                        e.loading_rate
                    ),
                );
            } else if !(e.rupture_force > 0.0) {
                out(
                    i,
                    "dfs",
                    "rupture force not positive",
                    format!("rupture force {:e} N is not positive", e.rupture_force),
                );
            } else {
                ruptures.push((e.rupture_force, e.loading_rate));
            }
        }
    }
    (ruptures, lifetimes, trials, excluded)
}

/// Every part over `events`: errors only when there is nothing to fit or
/// the options are wrong; a part or model that cannot be fitted says why.
pub fn analyze(events: &[Event], opts: &Options) -> Result<Report, KineticsError> {
    if !(opts.temperature > 0.0 && opts.temperature.is_finite()) {
        return Err(KineticsError::Temperature(opts.temperature));
    }
    if opts.bootstrap != 0 && opts.bootstrap < 20 {
        return Err(KineticsError::Bootstrap(opts.bootstrap));
    }
    if opts.gof_bootstrap != 0 && opts.gof_bootstrap < 19 {
        return Err(KineticsError::GofBootstrap(opts.gof_bootstrap));
    }
    if events.is_empty() {
        return Err(KineticsError::NoEvents);
    }
    let (ruptures, lifetimes, trials, excluded) = partition(events);
    let (dfs, (clamp, adhesion)) = rayon::join(
        || dfs::fit(&ruptures, opts),
        || {
            rayon::join(
                || clamp::fit(&lifetimes, opts),
                || adhesion::fit(&trials, opts),
            )
        },
    );
    Ok(Report {
        temperature: opts.temperature,
        events: events.len(),
        interval: if opts.bootstrap == 0 {
            IntervalMethod::ProfileLikelihood
        } else {
            IntervalMethod::Bootstrap {
                resamples: opts.bootstrap,
            }
        },
        notes: notes(&dfs, &clamp, &adhesion),
        dfs,
        clamp,
        adhesion,
        excluded_counts: count_exclusions(&excluded),
        excluded,
    })
}

/// A note for each part whose best model (the adhesion fit: its only
/// one) its goodness of fit rejects at 5 %.
fn notes(
    dfs: &dfs::DfsReport,
    clamp: &clamp::ClampReport,
    adhesion: &adhesion::AdhesionReport,
) -> Vec<String> {
    let mut out = Vec::new();
    let parts = [
        (
            "the rupture-force spectrum",
            dfs.best.map(|b| (b, dfs.by_name(b))),
        ),
        (
            "the clamp lifetimes",
            clamp.best.map(|b| (b, clamp.by_name(b))),
        ),
        ("the adhesion frequency", Some(("adhesion", &adhesion.fit))),
    ];
    for (part, best) in parts {
        let Some((name, Some(fit))) = best.map(|(n, r)| (n, r.fit())) else {
            continue;
        };
        if let Some(g) = &fit.gof {
            if g.p_value < 0.05 {
                out.push(format!(
                    "{part}: the best model, {name}, is rejected by its goodness of fit ({}, p = {:.2e}): no model fitted here describes these data",
                    g.method, g.p_value
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every group's values, and whether no value is in two groups.
    fn spans(values: &[f64], g: &[Vec<usize>]) -> Vec<(f64, f64, usize)> {
        let mut seen: Vec<usize> = g.iter().flatten().copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..values.len()).collect::<Vec<_>>(), "a partition");
        let s: Vec<(f64, f64, usize)> = g
            .iter()
            .map(|c| {
                let lo = c.iter().map(|&i| values[i]).fold(f64::MAX, f64::min);
                let hi = c.iter().map(|&i| values[i]).fold(f64::MIN, f64::max);
                (lo, hi, c.len())
            })
            .collect();
        for w in s.windows(2) {
            assert!(w[0].1 < w[1].0, "ordered, no value split: {s:?}");
        }
        s
    }

    #[test]
    fn groups_find_set_levels_and_else_split_evenly() {
        let levels: Vec<f64> = (0..30)
            .map(|i| [10.0, 20.0, 40.0][i % 3] + 0.01 * i as f64)
            .collect();
        let g = groups(&levels, 8, 5);
        assert_eq!(g.len(), 3);
        assert!(g.iter().all(|c| c.len() == 10));
        spans(&levels, &g);
        // Evenly spread values: no clusters, equal counts.
        let spread: Vec<f64> = (0..100).map(|i| (i as f64 * 0.37).sin()).collect();
        let g = groups(&spread, 8, 20);
        assert_eq!(g.len(), 5);
        assert!(spans(&spread, &g).iter().all(|s| s.2 == 20));
        let uniform: Vec<f64> = (0..301).map(|i| ((i * 7919) % 301) as f64).collect();
        let g = groups(&uniform, 10, 10);
        assert_eq!(g.len(), 10);
        assert!(spans(&uniform, &g).iter().all(|s| s.2 == 30 || s.2 == 31));
    }

    #[test]
    fn groups_keep_ties_together() {
        // 92 events at zero force and 209 spread over 5..40 pN: the zeros
        // are one group, the rest share the other nine evenly.
        let mut f = vec![0.0; 92];
        f.extend((0..209).map(|i| 5.0 + 35.0 * ((i * 37) % 209) as f64 / 208.0));
        let g = groups(&f, 10, 10);
        let s = spans(&f, &g);
        assert_eq!(s[0], (0.0, 0.0, 92), "{s:?}");
        assert_eq!(s.len(), 10, "{s:?}");
        assert!(s[1..].iter().all(|x| x.2 == 23 || x.2 == 24), "{s:?}");
        // Ties inside the spread part: never split, counts near equal.
        let t: Vec<f64> = (0..200).map(|i| (i / 7) as f64).collect();
        let s = spans(&t, &groups(&t, 10, 10));
        assert_eq!(s.len(), 10);
        assert!(s.iter().all(|x| (14..=28).contains(&x.2)), "{s:?}");
        // Few distinct forces: one group each, however unequal.
        let few: Vec<f64> = (0..60)
            .map(|i| {
                if i < 50 {
                    0.0
                } else if i < 55 {
                    10e-12
                } else {
                    20e-12
                }
            })
            .collect();
        let s = spans(&few, &groups(&few, 10, 10));
        assert_eq!(s.iter().map(|x| x.2).collect::<Vec<_>>(), vec![50, 5, 5]);
    }

    #[test]
    fn groups_find_four_pulling_speeds_in_the_loading_rates() {
        // ln of rates at 0.5, 1, 2, 4 um/s with +-10 % per event: four
        // clusters ln 2 apart, each as wide as a third of the gap.
        let mut rng = crate::noise::Noise::new(5);
        let ln_r: Vec<f64> = (0..240)
            .map(|i| {
                (1e-10 * [1.0, 2.0, 4.0, 8.0][i % 4] * (1.0 + 0.1 * (2.0 * rng.uniform() - 1.0)))
                    .ln()
            })
            .collect();
        let g = groups(&ln_r, 6, 40);
        let s = spans(&ln_r, &g);
        assert_eq!(
            s.iter().map(|x| x.2).collect::<Vec<_>>(),
            vec![60; 4],
            "{s:?}"
        );
        // Unequal clusters are still clusters.
        let lop: Vec<f64> = ln_r
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 4 != 0 || *i < 40)
            .map(|(_, v)| *v)
            .collect();
        let s = spans(&lop, &groups(&lop, 6, 40));
        assert_eq!(
            s.iter().map(|x| x.2).collect::<Vec<_>>(),
            vec![10, 60, 60, 60],
            "{s:?}"
        );
    }

    #[test]
    fn best_is_the_lowest_aic_of_the_fitted() {
        let fit = |aic: f64| {
            ModelResult::Fitted(Fit {
                model: "m",
                n: 10,
                parameters: vec![],
                log_likelihood: -aic / 2.0,
                aic,
                interval: IntervalMethod::ProfileLikelihood,
                theta: vec![],
                at_bound: vec![],
                weakly_identified: vec![],
                gof: None,
                density_unit: "1",
            })
        };
        let (a, b) = (fit(10.0), fit(8.0));
        let c = ModelResult::LeftOut {
            reason: "few".into(),
        };
        assert_eq!(best(&[("a", &a), ("b", &b), ("c", &c)]), Some("b"));
        assert_eq!(best(&[("c", &c)]), None);
    }

    #[test]
    fn resamples_are_reproducible_and_in_range() {
        let a = resample_indices(50, 7);
        assert_eq!(a, resample_indices(50, 7));
        assert_ne!(a, resample_indices(50, 8));
        assert!(a.iter().all(|&i| i < 50));
    }
}
