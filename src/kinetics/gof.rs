//! Goodness of fit: whether a fitted model describes the events at all
//! (AIC only ranks the models fitted).
//!
//! - Lifetimes and rupture forces: each event's probability integral
//!   transform (PIT) u = F(x) under the fit, F the model's distribution of
//!   that event (its clamp force and window, its loading rate), is uniform
//!   on [0, 1] if the model is right.
//!   - Rupture forces: the Kolmogorov-Smirnov distance D of the u from
//!     uniform.
//!   - Lifetimes: a wrong force dependence pushes the u of some forces up
//!     and of others down, and pooled they can look uniform (a slip fit
//!     of a catch bond passed the pooled KS test at p = 0.06). So the u
//!     are counted in 2 to 4 equal cells of [0, 1] within each clamp-force
//!     bin, and Pearson's chi-square of those counts is the statistic
//!     ([`pit_chi_square`]).
//! - Adhesion trials (each a yes or no): Pearson's chi-square of bonds
//!   seen against expected in the contact-duration bins, each bin's
//!   variance the sum of p (1 - p) of its trials.
//!
//! The p-value. The asymptotic one (Kolmogorov's distribution; chi-square
//! with bins - 2 degrees of freedom) takes the parameters as known, while
//! they were fitted to the same events: the fit pulls the data's u towards
//! uniform, so the KS p-value comes out too large (conservative: a small
//! one still rejects). A parametric bootstrap ([`parametric_bootstrap`],
//! `--gof-bootstrap N`) is exact in that: N data sets simulated from the
//! fit at the events' own forces, windows, rates and areas, each refitted
//! and its statistic computed the same way; p = (1 + #{D* >= D}) / (N + 1).

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// A fitted model's goodness of fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Gof {
    /// KS: D; binned chi-square: X^2.
    pub statistic: f64,
    pub p_value: f64,
    /// "kolmogorov_smirnov_pit" or "chi_square_bins", with
    /// "_bootstrap" when the p-value is a parametric bootstrap's.
    pub method: String,
    /// The bootstrap's data sets refitted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resamples: Option<usize>,
    /// The chi-square's degrees of freedom (bins - 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dof: Option<usize>,
}

impl Gof {
    /// The KS test of PIT values, asymptotic p.
    pub fn ks(u: &[f64]) -> Gof {
        let d = ks_statistic(u);
        Gof {
            statistic: d,
            p_value: ks_p_value(u.len(), d),
            method: "kolmogorov_smirnov_pit".into(),
            resamples: None,
            dof: None,
        }
    }

    /// Pearson's chi-square, asymptotic p with `dof` degrees of freedom.
    pub fn chi_square(x2: f64, dof: usize, method: &str) -> Gof {
        let p = ChiSquared::new(dof as f64).map_or(f64::NAN, |c| c.sf(x2));
        Gof {
            statistic: x2,
            p_value: p,
            method: method.into(),
            resamples: None,
            dof: Some(dof),
        }
    }

    /// The same statistic with the bootstrap's p-value.
    pub fn bootstrapped(self, p_value: f64, resamples: usize) -> Gof {
        Gof {
            p_value,
            method: format!("{}_bootstrap", self.method),
            resamples: Some(resamples),
            ..self
        }
    }
}

/// Pearson's chi-square of PIT values `u` counted in equal cells of
/// [0, 1] within each group (`groups`: indices into `u`), a group of n
/// events in n / 5 cells (at least 2, at most 4: five or more expected in
/// each where the group has 20). Returns (X^2, the sum over groups of
/// cells - 1).
pub fn pit_chi_square(u: &[f64], groups: &[Vec<usize>]) -> (f64, usize) {
    let (mut x2, mut free) = (0.0, 0);
    for g in groups {
        let cells = (g.len() / 5).clamp(2, 4);
        let mut count = [0usize; 4];
        for &i in g {
            count[((u[i] * cells as f64) as usize).min(cells - 1)] += 1;
        }
        let e = g.len() as f64 / cells as f64;
        x2 += count[..cells]
            .iter()
            .map(|&o| (o as f64 - e).powi(2) / e)
            .sum::<f64>();
        free += cells - 1;
    }
    (x2, free)
}

/// The Kolmogorov-Smirnov distance of values from the uniform on [0, 1].
pub fn ks_statistic(u: &[f64]) -> f64 {
    let mut v = u.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter()
        .enumerate()
        .map(|(i, &x)| ((i + 1) as f64 / n - x).max(x - i as f64 / n))
        .fold(0.0, f64::max)
}

/// Q(lambda) = P(K > lambda), K Kolmogorov's distribution: the series in
/// e^{-pi^2 / 8 lambda^2} below 1.18 and in e^{-2 lambda^2} above (both
/// converge within four terms to double precision there).
pub fn kolmogorov_q(lambda: f64) -> f64 {
    if !(lambda > 0.0) {
        return 1.0;
    }
    if lambda < 1.18 {
        let y = (-std::f64::consts::PI.powi(2) / (8.0 * lambda * lambda)).exp();
        let k = (2.0 * std::f64::consts::PI).sqrt() / lambda
            * (y + y.powi(9) + y.powi(25) + y.powi(49));
        (1.0 - k).clamp(0.0, 1.0)
    } else {
        let x = (-2.0 * lambda * lambda).exp();
        (2.0 * (x - x.powi(4) + x.powi(9) - x.powi(16))).clamp(0.0, 1.0)
    }
}

/// P(D_n >= d) for n uniform values (parameters known): Kolmogorov's
/// limit at Stephens' (1970) scaled distance (sqrt n + 0.12 + 0.11 / sqrt
/// n) d, within a few per cent of the exact tail for n >= 5.
pub fn ks_p_value(n: usize, d: f64) -> f64 {
    if n == 0 {
        return f64::NAN;
    }
    let s = (n as f64).sqrt();
    kolmogorov_q((s + 0.12 + 0.11 / s) * d)
}

/// The p-value of `observed` against the statistics of `resamples` data
/// sets simulated from the fit: `replicate(i)` simulates set i (its own
/// seed, so the answer does not depend on the thread count), refits it
/// and gives its statistic, None where the refit found no maximum.
/// Returns (p, replicates that counted).
pub fn parametric_bootstrap(
    observed: f64,
    resamples: usize,
    replicate: impl Fn(u64) -> Option<f64> + Sync,
) -> (f64, usize) {
    use rayon::prelude::*;
    let stats: Vec<f64> = (0..resamples as u64)
        .into_par_iter()
        .filter_map(&replicate)
        .filter(|s| s.is_finite())
        .collect();
    let at_least = stats.iter().filter(|&&s| s >= observed).count();
    (
        (1 + at_least) as f64 / (1 + stats.len()) as f64,
        stats.len(),
    )
}

/// A seed per replicate of one part, apart from every other part's.
pub(crate) fn seed(part: u64, i: u64) -> u64 {
    part.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ i.wrapping_add(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kolmogorov_tail_matches_its_tabulated_quantiles() {
        // The limiting distribution's 0.10, 0.05 and 0.01 critical values.
        for (lambda, q) in [(1.2238, 0.10), (1.3581, 0.05), (1.6276, 0.01)] {
            let v = kolmogorov_q(lambda);
            assert!(
                (v - q).abs() < 2e-4 * (1.0 / q),
                "Q({lambda}) = {v}, want {q}"
            );
        }
        // Both series agree where they meet.
        let y = |l: f64| {
            let x = (-2.0 * l * l).exp();
            2.0 * (x - x.powi(4) + x.powi(9) - x.powi(16))
        };
        assert!((kolmogorov_q(1.179_999) - y(1.179_999)).abs() < 1e-9);
        assert_eq!(kolmogorov_q(0.0), 1.0);
        assert!(kolmogorov_q(0.3) > 0.999_99);
    }

    #[test]
    fn ks_p_values_of_uniform_samples_are_uniform() {
        // 2000 samples of 40 uniform values: the p-values' own KS distance
        // from uniform is small, and 5 % of them fall below 0.05.
        let mut rng = crate::noise::Noise::new(3);
        let p: Vec<f64> = (0..2000)
            .map(|_| {
                let u: Vec<f64> = (0..40).map(|_| rng.uniform()).collect();
                Gof::ks(&u).p_value
            })
            .collect();
        let below = p.iter().filter(|&&v| v < 0.05).count() as f64 / p.len() as f64;
        assert!((below - 0.05).abs() < 0.015, "{below}");
        assert!(ks_statistic(&p) < 0.04, "{}", ks_statistic(&p));
        // A shifted sample is rejected.
        let u: Vec<f64> = (0..200).map(|i| (i as f64 / 200.0).powi(2)).collect();
        assert!(Gof::ks(&u).p_value < 1e-6);
    }

    #[test]
    fn ks_distance_of_a_known_sample() {
        // Sorted 0.1, 0.4, 0.8: the pairs (i/n - u, u - (i-1)/n) are
        // (0.233, 0.1), (0.267, 0.067), (0.2, 0.133); the largest is 2/3 - 0.4.
        let d = ks_statistic(&[0.8, 0.1, 0.4]);
        assert!((d - (2.0 / 3.0 - 0.4)).abs() < 1e-15, "{d}");
    }
}
