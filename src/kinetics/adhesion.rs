//! Adhesion frequency against contact duration (Chesla, Selvaraj and Zhu,
//! Biophys. J. 75, 1553 (1998), Eq. 3 there): for a contact of area A_c
//! held for t_c, the chance of at least one bond is
//!
//!   P = 1 - exp(-A_c m_k (1 - exp(-k_off t_c))),   m_k = m_r m_l K_a
//!
//! (small-number, first-order kinetics; the mean number of bonds is
//! <n> = A_c m_k (1 - e^{-k_off t_c})). Each cycle is a Bernoulli trial at
//! its own area (A_c = pi Rc^2 from the model's contact radius) and its own
//! contact duration, and the fit is the binomial maximum likelihood over
//! every cycle, not least squares on -ln(1 - P) of binned frequencies with
//! the area lumped into one number.

use serde::Serialize;

use super::gof::{self, Gof};
use super::{boxed, too_few, Fit, Model, ModelResult, Options};
use crate::events::{wilson_interval, Z95};

/// One cycle: bond or not, contact duration (s), contact area (m^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trial {
    pub bond: bool,
    pub contact_duration: f64,
    pub contact_area: f64,
}

/// <n> = A m_k (1 - e^{-k t}), SI.
pub fn mean_bonds(area: f64, t: f64, m_k: f64, k_off: f64) -> f64 {
    area * m_k * -(-k_off * t).exp_m1()
}

/// P = 1 - e^{-<n>}.
pub fn probability(area: f64, t: f64, m_k: f64, k_off: f64) -> f64 {
    -(-mean_bonds(area, t, m_k, k_off)).exp_m1()
}

/// The binomial log-likelihood, SI parameters.
pub fn log_likelihood(trials: &[Trial], m_k: f64, k_off: f64) -> f64 {
    trials
        .iter()
        .map(|c| {
            let n = mean_bonds(c.contact_area, c.contact_duration, m_k, k_off);
            if c.bond {
                (-(-n).exp_m1()).ln()
            } else {
                -n
            }
        })
        .sum()
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DurationBin {
    /// Mean contact duration (s).
    pub contact_duration: f64,
    pub n: usize,
    pub bonds: usize,
    pub frequency: f64,
    /// Wilson score interval.
    pub ci95: [f64; 2],
    /// Mean pi Rc^2 (m^2).
    pub contact_area: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdhesionReport {
    pub n: usize,
    pub bonds: usize,
    pub bins: Vec<DurationBin>,
    /// `m_k` (1/m^2) and `k_off` (1/s).
    pub fit: ModelResult,
    #[serde(skip)]
    pub trials: Vec<Trial>,
}

/// Bins by contact duration (the durations the experiment set, else equal
/// counts; grouped in ln t).
pub fn bins(trials: &[Trial]) -> Vec<DurationBin> {
    duration_groups(trials)
        .into_iter()
        .map(|g| {
            let n = g.len();
            let bonds = g.iter().filter(|&&i| trials[i].bond).count();
            let (lo, hi) = wilson_interval(bonds as u64, n as u64, Z95);
            DurationBin {
                contact_duration: g.iter().map(|&i| trials[i].contact_duration).sum::<f64>()
                    / n as f64,
                n,
                bonds,
                frequency: bonds as f64 / n as f64,
                ci95: [lo, hi],
                contact_area: g.iter().map(|&i| trials[i].contact_area).sum::<f64>() / n as f64,
            }
        })
        .collect()
}

/// Pearson's chi-square of bonds seen against expected in the bins of
/// [`bins`]: sum over bins of (O - E)^2 / V, E and V the sums of p and
/// p (1 - p) of the bin's trials (each at its own area and duration).
pub fn chi_square(trials: &[Trial], groups: &[Vec<usize>], m_k: f64, k_off: f64) -> f64 {
    groups
        .iter()
        .map(|g| {
            let (mut o, mut e, mut v) = (0.0, 0.0, 0.0);
            for &i in g {
                let c = &trials[i];
                let p = probability(c.contact_area, c.contact_duration, m_k, k_off);
                o += c.bond as u8 as f64;
                e += p;
                v += p * (1.0 - p);
            }
            if v > 0.0 {
                (o - e).powi(2) / v
            } else {
                0.0
            }
        })
        .sum()
}

fn duration_groups(trials: &[Trial]) -> Vec<Vec<usize>> {
    let ln_t: Vec<f64> = trials.iter().map(|c| c.contact_duration.ln()).collect();
    super::groups(&ln_t, 10, 20)
}

/// The binned chi-square test of the fit (bins - 2 degrees of freedom;
/// None with fewer than three bins); a parametric bootstrap of
/// `resamples` sets when nonzero (each trial a Bernoulli draw at its p).
pub fn goodness(trials: &[Trial], fit: &Fit, resamples: usize) -> Option<Gof> {
    let groups = duration_groups(trials);
    if groups.len() < 3 {
        return None;
    }
    let (m, k) = si(&fit.theta);
    let g = Gof::chi_square(
        chi_square(trials, &groups, m, k),
        groups.len() - 2,
        "chi_square_bins",
    );
    if resamples == 0 {
        return Some(g);
    }
    let (pv, n) = gof::parametric_bootstrap(g.statistic, resamples, |i| {
        let mut rng = crate::noise::Noise::new(gof::seed(0xad4, i));
        let sim: Vec<Trial> = trials
            .iter()
            .map(|c| Trial {
                bond: rng.uniform() < probability(c.contact_area, c.contact_duration, m, k),
                ..*c
            })
            .collect();
        let (theta, _) = model(&sim).maximum_from(&fit.theta)?;
        let (ms, ks) = si(&theta);
        Some(chi_square(&sim, &groups, ms, ks))
    });
    Some(g.bootstrapped(pv, n))
}

/// theta = [ln(m_k um^2), ln(k_off s)].
fn si(theta: &[f64]) -> (f64, f64) {
    (theta[0].exp() * 1e12, theta[1].exp())
}

fn starts(trials: &[Trial]) -> Vec<Vec<f64>> {
    let mut t: Vec<f64> = trials.iter().map(|c| c.contact_duration).collect();
    t.sort_by(f64::total_cmp);
    let t_mid = t[t.len() / 2];
    let area = trials.iter().map(|c| c.contact_area).sum::<f64>() / trials.len() as f64 * 1e12;
    let mut out = Vec::new();
    for i in 0..8 {
        let k = 0.01 / t_mid * (1e4f64).powf(i as f64 / 7.0);
        for j in 0..8 {
            let m = 0.01 / area * (1e4f64).powf(j as f64 / 7.0);
            out.push(vec![m.ln(), k.ln()]);
        }
    }
    out
}

fn model(trials: &[Trial]) -> Model<'_> {
    Model {
        name: "adhesion",
        names: &["m_k", "k_off"],
        scales: vec![1e12, 1.0],
        objective: Box::new(move |t: &[f64]| {
            boxed(t, || {
                let (m, k) = si(t);
                log_likelihood(trials, m, k)
            })
        }),
        starts: starts(trials),
        n: trials.len(),
        density_unit: "1",
    }
}

/// Bins and the fit over cycles already checked (positive finite duration
/// and area).
pub fn fit(trials: &[Trial], opts: &Options) -> AdhesionReport {
    let bonds = trials.iter().filter(|c| c.bond).count();
    let (shortest, longest) = trials.iter().fold((f64::MAX, f64::MIN), |(a, b), c| {
        (a.min(c.contact_duration), b.max(c.contact_duration))
    });
    let fit = if let Some(r) = too_few(trials.len(), 2, "contact cycles") {
        r
    } else if bonds == 0 || bonds == trials.len() {
        ModelResult::LeftOut {
            reason: format!(
                "{} of {} cycles bonded: the likelihood has no finite maximum without both outcomes",
                bonds,
                trials.len()
            ),
        }
    } else if longest < 1.5 * shortest {
        ModelResult::LeftOut {
            reason: "needs contact durations that differ by at least 1.5 times (at one duration m_k and k_off are confounded)".into(),
        }
    } else if opts.bootstrap == 0 {
        model(trials).fit()
    } else {
        super::bootstrap_fit(&model(trials), opts.bootstrap, |i| {
            let idx = super::resample_indices(trials.len(), 0xad + i as u64);
            let d: Vec<Trial> = idx.iter().map(|&j| trials[j]).collect();
            let best = model(&d).maximum().map(|p| p.0);
            best
        })
    };
    let fit = match fit {
        ModelResult::Fitted(mut f) => {
            f.gof = goodness(trials, &f, opts.gof_bootstrap).map(Box::new);
            ModelResult::Fitted(f)
        }
        left_out => left_out,
    };
    AdhesionReport {
        n: trials.len(),
        bonds,
        bins: bins(trials),
        fit,
        trials: trials.to_vec(),
    }
}
