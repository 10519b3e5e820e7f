//! Force-clamp lifetimes: at a constant force F a bond's lifetime is
//! exponential with rate k(F).
//!
//! - slip (Bell): k = k_off exp(F x_beta / kT);
//! - catch-slip, two pathways (Evans et al. 2004; Pereverzev et al. 2005):
//!   k = k_catch exp(-F x_catch / kT) + k_slip exp(F x_slip / kT).
//!
//! Only lifetimes t >= t_min are ever seen (the detector's shortest
//! clamp): each lifetime's density is the exponential's conditional on
//! the window, k exp(-k (t - t_min)) (memorylessness), so
//! lnL = sum ln k(F_i) - k(F_i) (t_i - t_min,i).
//!
//! The binned view: by clamp force, each bin's mean lifetime 1/k with the
//! exact interval of an exponential mean: 2 n tau_hat / tau ~ chi2(2n), so
//! tau lies in [2 n tau_hat / chi2_0.975(2n), 2 n tau_hat / chi2_0.025(2n)].
//! tau_hat is the mean of t - t_min (the MLE under the window).

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::gof::{self, Gof};
use super::{boxed, too_few, Fit, Model, ModelResult, Options};

/// One clamp event: force (N), lifetime (s), its window's lower end (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lifetime {
    pub force: f64,
    pub lifetime: f64,
    pub min_lifetime: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bond {
    Slip,
    CatchSlip,
}

impl Bond {
    pub fn name(self) -> &'static str {
        match self {
            Bond::Slip => "slip",
            Bond::CatchSlip => "catch_slip",
        }
    }
    fn parameters(self) -> &'static [&'static str] {
        match self {
            Bond::Slip => &["k_off", "x_beta"],
            Bond::CatchSlip => &["k_catch", "x_catch", "k_slip", "x_slip"],
        }
    }
}

/// k(F) (1/s), SI parameters: slip [k_off, x_beta], catch-slip
/// [k_catch, x_catch, k_slip, x_slip].
pub fn rate(bond: Bond, f: f64, p: &[f64], kt: f64) -> f64 {
    match bond {
        Bond::Slip => p[0] * (f * p[1] / kt).exp(),
        Bond::CatchSlip => p[0] * (-f * p[1] / kt).exp() + p[2] * (f * p[3] / kt).exp(),
    }
}

/// lnL of the lifetimes in the observable window, SI parameters.
pub fn log_likelihood(bond: Bond, data: &[Lifetime], p: &[f64], kt: f64) -> f64 {
    data.iter()
        .map(|d| {
            let k = rate(bond, d.force, p, kt);
            k.ln() - k * (d.lifetime - d.min_lifetime)
        })
        .sum()
}

/// A clamp-force bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForceBin {
    /// Mean clamp force (N).
    pub force: f64,
    pub n: usize,
    /// The mean lifetime 1/k at this force (s): the mean of t - t_min.
    pub lifetime_mean: f64,
    /// Its exact 95 % interval (chi-square with 2n degrees of freedom).
    pub lifetime_ci95: [f64; 2],
    /// The plain mean of the lifetimes seen (s), for comparison: biased by
    /// the window.
    pub lifetime_observed_mean: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClampReport {
    pub n: usize,
    /// The observable window's lower end (s): one value, or each distinct
    /// value when the events came with several.
    pub min_lifetime: serde_json::Value,
    pub bins: Vec<ForceBin>,
    pub slip: ModelResult,
    pub catch_slip: ModelResult,
    /// The two-state catch bond ([`super::two_state`]).
    pub two_state: ModelResult,
    pub best: Option<&'static str>,
    /// Every model refitted against the window's lower end, when asked
    /// ([`window_scan`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_scan: Option<Vec<ScanRow>>,
    #[serde(skip)]
    pub data: Vec<Lifetime>,
}

/// One model's maximum in a window scan (SI), or why it was left out.
#[derive(Clone, Debug, PartialEq)]
pub enum ScanFit {
    Fitted {
        parameters: Vec<(&'static str, f64)>,
        log_likelihood: f64,
        aic: f64,
    },
    LeftOut(String),
}

/// The clamp models fitted to the lifetimes >= `min_lifetime`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanRow {
    /// s
    pub min_lifetime: f64,
    pub n: usize,
    pub models: Vec<(&'static str, ScanFit)>,
    pub best: Option<&'static str>,
}

impl Serialize for ScanRow {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("min_lifetime", &self.min_lifetime)?;
        m.serialize_entry("n", &self.n)?;
        for (name, fit) in &self.models {
            let v = match fit {
                ScanFit::LeftOut(why) => serde_json::json!({ "left_out": why }),
                ScanFit::Fitted {
                    parameters,
                    log_likelihood,
                    aic,
                } => {
                    let mut o = serde_json::Map::new();
                    for (k, v) in parameters {
                        o.insert(k.to_string(), serde_json::json!(v));
                    }
                    o.insert("log_likelihood".into(), serde_json::json!(log_likelihood));
                    o.insert("aic".into(), serde_json::json!(aic));
                    serde_json::Value::Object(o)
                }
            };
            m.serialize_entry(name, &v)?;
        }
        m.serialize_entry("best", &self.best)?;
        m.end()
    }
}

/// How every model's maximum moves with the window: at `steps + 1` values
/// of t_min evenly from 0 to the median lifetime, each model refitted to
/// the lifetimes >= t_min with each event's window max(t_min, its own).
/// Where the answer moves with t_min, the short lifetimes disagree with
/// the model (or the window is wrong); a single exponential per force
/// would not move. Maxima only (no intervals): the scan is for the eye.
/// The two-state model at each step from the 3 best of its seeded starts
/// and from `two_state` (the full fit's maximum, when there is one):
/// eight-parameter fits from all 8 at every step would dominate the cost.
pub fn window_scan(
    data: &[Lifetime],
    opts: &Options,
    steps: usize,
    two_state: Option<&[f64]>,
) -> Vec<ScanRow> {
    use rayon::prelude::*;
    if data.is_empty() {
        return Vec::new();
    }
    let mut t: Vec<f64> = data.iter().map(|d| d.lifetime).collect();
    t.sort_by(f64::total_cmp);
    let median = if t.len() % 2 == 1 {
        t[t.len() / 2]
    } else {
        0.5 * (t[t.len() / 2 - 1] + t[t.len() / 2])
    };
    let kt = opts.kt_pn_nm() * 1e-21;
    let steps = steps.max(1);
    (0..=steps)
        .into_par_iter()
        .map(|i| {
            let t_min = median * i as f64 / steps as f64;
            let cut: Vec<Lifetime> = data
                .iter()
                .filter(|d| d.lifetime >= t_min)
                .map(|d| Lifetime {
                    min_lifetime: d.min_lifetime.max(t_min),
                    ..*d
                })
                .collect();
            let mut models: Vec<(&'static str, ScanFit)> = [Bond::Slip, Bond::CatchSlip]
                .into_iter()
                .map(|bond| {
                    let k = bond.parameters().len();
                    let fit = match too_few(cut.len(), k, "clamp lifetimes") {
                        Some(ModelResult::LeftOut { reason }) => ScanFit::LeftOut(reason),
                        _ => match model(bond, &cut, kt).maximum() {
                            None => ScanFit::LeftOut(
                                "no parameters give the data a finite likelihood".into(),
                            ),
                            Some((theta, lnl)) => ScanFit::Fitted {
                                parameters: bond
                                    .parameters()
                                    .iter()
                                    .copied()
                                    .zip(si(bond, &theta))
                                    .collect(),
                                log_likelihood: lnl,
                                aic: 2.0 * k as f64 - 2.0 * lnl,
                            },
                        },
                    };
                    (bond.name(), fit)
                })
                .collect();
            let two = match too_few(cut.len(), 8, "clamp lifetimes") {
                Some(ModelResult::LeftOut { reason }) => ScanFit::LeftOut(reason),
                _ => match super::two_state::maximum_from(&cut, kt, two_state, 3) {
                    None => {
                        ScanFit::LeftOut("no parameters give the data a finite likelihood".into())
                    }
                    Some((theta, lnl)) => ScanFit::Fitted {
                        parameters: super::two_state::PARAMETERS
                            .iter()
                            .copied()
                            .zip(super::two_state::si(&theta))
                            .collect(),
                        log_likelihood: lnl,
                        aic: 16.0 - 2.0 * lnl,
                    },
                },
            };
            models.push(("two_state", two));
            let best = models
                .iter()
                .filter_map(|(name, f)| match f {
                    ScanFit::Fitted { aic, .. } if aic.is_finite() => Some((*name, *aic)),
                    _ => None,
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(n, _)| n);
            ScanRow {
                min_lifetime: t_min,
                n: cut.len(),
                models,
                best,
            }
        })
        .collect()
}

impl ClampReport {
    pub fn model(&self, bond: Bond) -> &ModelResult {
        match bond {
            Bond::Slip => &self.slip,
            Bond::CatchSlip => &self.catch_slip,
        }
    }

    /// A model by its JSON name.
    pub fn by_name(&self, name: &str) -> &ModelResult {
        match name {
            "slip" => &self.slip,
            "catch_slip" => &self.catch_slip,
            _ => &self.two_state,
        }
    }
}

/// Each lifetime's probability integral transform under a one-exponential
/// model (SI parameters): its distribution in the window,
/// 1 - e^{-k(F) (t - t_min)}.
pub fn pit(bond: Bond, data: &[Lifetime], p: &[f64], kt: f64) -> Vec<f64> {
    data.iter()
        .map(|d| -(-rate(bond, d.force, p, kt) * (d.lifetime - d.min_lifetime)).exp_m1())
        .collect()
}

/// Lifetimes at the same forces and windows drawn from the model:
/// t_min + E / k(F), E exponential of mean 1 (memorylessness).
pub fn simulate(bond: Bond, data: &[Lifetime], p: &[f64], kt: f64, seed: u64) -> Vec<Lifetime> {
    let mut rng = crate::noise::Noise::new(seed);
    data.iter()
        .map(|d| Lifetime {
            lifetime: d.min_lifetime - (1.0 - rng.uniform()).ln() / rate(bond, d.force, p, kt),
            ..*d
        })
        .collect()
}

/// The clamp-force groups of [`bins`].
pub fn force_groups(data: &[Lifetime]) -> Vec<Vec<usize>> {
    let forces: Vec<f64> = data.iter().map(|d| d.force).collect();
    super::groups(&forces, 10, 10)
}

/// The goodness of fit of a clamp model with `k` parameters from the PIT
/// of its lifetimes ([`gof::pit_chi_square`] in the force bins), the
/// degrees of freedom the cells' less the parameters (at least 1).
pub fn pit_test(u: &[f64], groups: &[Vec<usize>], k: usize) -> Gof {
    let (x2, free) = gof::pit_chi_square(u, groups);
    Gof::chi_square(x2, free.saturating_sub(k).max(1), "chi_square_pit_by_force")
}

/// The test of a fitted one-exponential model on the PIT of its
/// lifetimes ([`pit_test`]); a parametric bootstrap of `resamples` sets
/// when nonzero.
pub fn goodness(bond: Bond, data: &[Lifetime], fit: &Fit, kt: f64, resamples: usize) -> Gof {
    let p = si(bond, &fit.theta);
    let groups = force_groups(data);
    let k = bond.parameters().len();
    let g = pit_test(&pit(bond, data, &p, kt), &groups, k);
    if resamples == 0 {
        return g;
    }
    let part = match bond {
        Bond::Slip => 0x51,
        Bond::CatchSlip => 0xca,
    };
    let (pv, n) = gof::parametric_bootstrap(g.statistic, resamples, |i| {
        let sim = simulate(bond, data, &p, kt, gof::seed(part, i));
        let (theta, _) = model(bond, &sim, kt).maximum_from(&fit.theta)?;
        Some(pit_test(&pit(bond, &sim, &si(bond, &theta), kt), &groups, k).statistic)
    });
    g.bootstrapped(pv, n)
}

/// The exact 95 % interval of an exponential's mean from n lifetimes with
/// mean `tau_hat`.
pub fn exponential_mean_interval(n: usize, tau_hat: f64) -> [f64; 2] {
    let Ok(chi) = ChiSquared::new(2.0 * n as f64) else {
        return [f64::NAN, f64::NAN];
    };
    let s = 2.0 * n as f64 * tau_hat;
    [s / chi.inverse_cdf(0.975), s / chi.inverse_cdf(0.025)]
}

/// Bins by clamp force (the levels the experiment set, else equal counts).
pub fn bins(data: &[Lifetime]) -> Vec<ForceBin> {
    force_groups(data)
        .into_iter()
        .map(|g| {
            let n = g.len();
            let force = g.iter().map(|&i| data[i].force).sum::<f64>() / n as f64;
            let excess = g
                .iter()
                .map(|&i| data[i].lifetime - data[i].min_lifetime)
                .sum::<f64>()
                / n as f64;
            let observed = g.iter().map(|&i| data[i].lifetime).sum::<f64>() / n as f64;
            ForceBin {
                force,
                n,
                lifetime_mean: excess,
                lifetime_ci95: exponential_mean_interval(n, excess),
                lifetime_observed_mean: observed,
            }
        })
        .collect()
}

/// theta: slip [ln(k_off s), ln(x/nm)], catch-slip [ln k_c, ln x_c/nm,
/// ln k_s, ln x_s/nm].
fn si(bond: Bond, theta: &[f64]) -> Vec<f64> {
    match bond {
        Bond::Slip => vec![theta[0].exp(), theta[1].exp() * 1e-9],
        Bond::CatchSlip => vec![
            theta[0].exp(),
            theta[1].exp() * 1e-9,
            theta[2].exp(),
            theta[3].exp() * 1e-9,
        ],
    }
}

/// Starts. Slip: a scan of x with k_off at its best for each
/// (n / sum e^{F x / kT} (t - t_min)). Catch-slip: a grid of the two
/// distances, the two prefactors from a few EM steps of the two-pathway
/// mixture (the likelihood is concave in them for fixed distances).
fn starts(bond: Bond, data: &[Lifetime], kt: f64) -> Vec<Vec<f64>> {
    let fs = data
        .iter()
        .map(|d| d.force.abs())
        .fold(0.0, f64::max)
        .max(1e-15);
    let scale = kt / fs;
    let tau: Vec<f64> = data.iter().map(|d| d.lifetime - d.min_lifetime).collect();
    let n = data.len() as f64;
    match bond {
        Bond::Slip => (0..24)
            .map(|i| scale * 0.01 * (1e3f64).powf(i as f64 / 23.0))
            .map(|x| {
                let s: f64 = data
                    .iter()
                    .zip(&tau)
                    .map(|(d, t)| (d.force * x / kt).exp() * t)
                    .sum();
                vec![(n / s).ln(), (x * 1e9).ln()]
            })
            .filter(|t| t.iter().all(|v| v.is_finite()))
            .collect(),
        Bond::CatchSlip => {
            let grid = [0.1, 0.3, 1.0, 3.0, 10.0];
            let mut out = Vec::new();
            for &a in &grid {
                for &b in &grid {
                    let (xc, xs) = (a * scale, b * scale);
                    let ca: Vec<f64> = data.iter().map(|d| (-d.force * xc / kt).exp()).collect();
                    let cb: Vec<f64> = data.iter().map(|d| (d.force * xs / kt).exp()).collect();
                    let sa: f64 = ca.iter().zip(&tau).map(|(c, t)| c * t).sum();
                    let sb: f64 = cb.iter().zip(&tau).map(|(c, t)| c * t).sum();
                    let (mut kc, mut ks) = (0.5 * n / sa, 0.5 * n / sb);
                    for _ in 0..30 {
                        let w: f64 = ca
                            .iter()
                            .zip(&cb)
                            .map(|(p, q)| kc * p / (kc * p + ks * q))
                            .sum();
                        kc = w / sa;
                        ks = (n - w) / sb;
                    }
                    let t = vec![kc.ln(), (xc * 1e9).ln(), ks.ln(), (xs * 1e9).ln()];
                    if t.iter().all(|v| v.is_finite()) {
                        out.push(t);
                    }
                }
            }
            out
        }
    }
}

fn model<'a>(bond: Bond, data: &'a [Lifetime], kt: f64) -> Model<'a> {
    Model {
        name: bond.name(),
        names: bond.parameters(),
        scales: match bond {
            Bond::Slip => vec![1.0, 1e-9],
            Bond::CatchSlip => vec![1.0, 1e-9, 1.0, 1e-9],
        },
        objective: Box::new(move |t: &[f64]| {
            boxed(t, || log_likelihood(bond, data, &si(bond, t), kt))
        }),
        starts: starts(bond, data, kt),
        n: data.len(),
        density_unit: "1/s",
    }
}

/// One of the one-exponential models alone (what [`fit`] does for each).
pub fn fit_one(bond: Bond, data: &[Lifetime], opts: &Options) -> ModelResult {
    if let Some(r) = too_few(data.len(), bond.parameters().len(), "clamp lifetimes") {
        return r;
    }
    let kt = opts.kt_pn_nm() * 1e-21;
    let m = model(bond, data, kt);
    if opts.bootstrap == 0 {
        return m.fit();
    }
    super::bootstrap_fit(&m, opts.bootstrap, |i| {
        let idx = super::resample_indices(data.len(), 0xc1a + i as u64);
        let d: Vec<Lifetime> = idx.iter().map(|&j| data[j]).collect();
        let best = model(bond, &d, kt).maximum().map(|p| p.0);
        best
    })
}

/// The distinct windows' lower ends of some lifetimes, as the JSON states
/// them: one number, or the list of them; 0 (no window) for none.
pub fn windows_json(windows: impl Iterator<Item = f64>) -> serde_json::Value {
    let mut w: Vec<f64> = windows.collect();
    w.sort_by(f64::total_cmp);
    w.dedup();
    match w.as_slice() {
        [] => serde_json::json!(0.0),
        [one] => serde_json::json!(one),
        many => serde_json::json!(many),
    }
}

/// Bins, both models and `best`, over clamp events already checked
/// (finite force, lifetime >= its window's lower end).
pub fn fit(data: &[Lifetime], opts: &Options) -> ClampReport {
    let kt = opts.kt_pn_nm() * 1e-21;
    let b = opts.gof_bootstrap;
    let one = |bond: Bond| {
        super::with_gof(fit_one(bond, data, opts), |f| {
            goodness(bond, data, f, kt, b)
        })
    };
    let ((slip, catch_slip), two_state) = rayon::join(
        || rayon::join(|| one(Bond::Slip), || one(Bond::CatchSlip)),
        || {
            super::with_gof(super::two_state::fit(data, kt), |f| {
                super::two_state::goodness(data, f, kt, b)
            })
        },
    );
    let best = super::best(&[
        ("slip", &slip),
        ("catch_slip", &catch_slip),
        ("two_state", &two_state),
    ]);
    let min_lifetime = windows_json(data.iter().map(|d| d.min_lifetime));
    ClampReport {
        n: data.len(),
        min_lifetime,
        bins: bins(data),
        slip,
        catch_slip,
        two_state,
        best,
        window_scan: None,
        data: data.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_interval_matches_tabulated_chi_square_quantiles() {
        // chi2(2): 0.025 -> 0.050636, 0.975 -> 7.377759 (n = 1, tau 1: [2/7.3778, 2/0.0506]).
        let [lo, hi] = exponential_mean_interval(1, 1.0);
        assert!((lo - 2.0 / 7.377_759).abs() < 1e-5, "{lo}");
        assert!((hi - 2.0 / 0.050_636).abs() < 1e-2, "{hi}");
        // chi2(20): 9.590777, 34.169607.
        let [lo, hi] = exponential_mean_interval(10, 0.5);
        assert!((lo - 10.0 / 34.169_607).abs() < 1e-5);
        assert!((hi - 10.0 / 9.590_777).abs() < 1e-5);
    }

    #[test]
    fn the_interval_covers_the_mean_at_its_rate() {
        // Monte Carlo: exponential samples of n = 5, tau = 2.
        let mut rng = crate::noise::Noise::new(11);
        let trials = 4000;
        let mut inside = 0;
        for _ in 0..trials {
            let m = (0..5).map(|_| -2.0 * rng.uniform().ln()).sum::<f64>() / 5.0;
            let [lo, hi] = exponential_mean_interval(5, m);
            if lo <= 2.0 && 2.0 <= hi {
                inside += 1;
            }
        }
        let cover = inside as f64 / trials as f64;
        assert!((cover - 0.95).abs() < 0.015, "{cover}");
    }
}
