//! The two-state catch bond (Barsegov and Thirumalai 2005; Evans et al.
//! 2004 in its two-state form): bound states 1 and 2, dissociation
//! k10 e^{F x10/kT} from 1 and k20 e^{F x20/kT} from 2, transitions
//! k12 e^{F x12/kT} (1 -> 2) and k21 e^{-F x21/kT} (2 -> 1). The bond is
//! formed at zero force in the equilibrium of the two states, a fraction
//! k21 / (k12 + k21) in state 1, and held at F from then on.
//!
//! With M the 2x2 generator of the bound states at F (rows: from),
//! p0 the initial occupation and k = (k1, k2) the dissociation rates,
//! the survival is S(t) = p0^T e^{M t} 1 and the density
//! f(t) = p0^T e^{M t} k: a sum of two exponentials. e^{M t} is written
//! with a = tr M / 2 and d = sqrt(((m11 - m22)/2)^2 + m12 m21) >= 0 as
//! e^{a t} [cosh(d t) I + sinh(d t)/d (M - a I)], factored as
//! e^{(a + d) t} [(1 + e^{-2dt})/2 I + (1 - e^{-2dt})/(2d) (M - a I)] so
//! that neither a long lifetime (overflow) nor equal eigenvalues (d -> 0)
//! lose digits.
//!
//! The window: a lifetime t >= t_min has density f(t) / S(t_min).
//!
//! Fitted over theta = [ln k10, u10, ln k20, u20, ln k12, u12, ln k21,
//! u21] (rates in 1/s, x = X_MAX tanh(u)): rates in log space within
//! [e^-RATE_LOG, e^RATE_LOG] 1/s, distances signed within +-X_MAX. The
//! likelihood is multimodal (and symmetric under relabelling the states),
//! so many seeded starts are ranked and the best few refined; the answer
//! is labelled so that state 1 dissociates faster at zero force
//! (k10 >= k20). Intervals: Wald, from the observed information in theta
//! (a numerical Hessian), mapped back through exp and tanh; profiling
//! eight parameters costs 16 interval ends of seven-dimensional fits,
//! tens of seconds per data set.

use super::{Estimate, Fit, IntervalMethod, ModelResult, PENALTY};

/// The distances' bound (m): |x| <= 5 nm, a few times any bond's reach.
pub const X_MAX: f64 = 5e-9;
/// |ln(k s)| <= this: rates between 1e-9 and 1e9 1/s.
pub const RATE_LOG: f64 = 20.7;
/// Names, in theta's order.
pub const PARAMETERS: [&str; 8] = ["k10", "x10", "k20", "x20", "k12", "x12", "k21", "x21"];
/// tanh's argument is kept within this (|x| <= X_MAX tanh(8)).
const U_MAX: f64 = 8.0;

/// The four force-dependent rates at F (N), SI parameters
/// [k10, x10, k20, x20, k12, x12, k21, x21]: (k1 out, k2 out, k12, k21).
fn rates(f: f64, p: &[f64], kt: f64) -> [f64; 4] {
    [
        p[0] * (f * p[1] / kt).exp(),
        p[2] * (f * p[3] / kt).exp(),
        p[4] * (f * p[5] / kt).exp(),
        p[6] * (-f * p[7] / kt).exp(),
    ]
}

/// The zero-force equilibrium fraction in state 1.
fn p1(p: &[f64]) -> f64 {
    let s = p[4] + p[6];
    if s > 0.0 {
        p[6] / s
    } else {
        1.0
    }
}

/// ln(p0^T e^{M t} v) for the generator at force F, v a column vector.
fn ln_propagate(f: f64, p: &[f64], kt: f64, t: f64, v: [f64; 2]) -> f64 {
    let [k1, k2, a12, a21] = rates(f, p, kt);
    let (m11, m12, m21, m22) = (-(k1 + a12), a12, a21, -(k2 + a21));
    let a = 0.5 * (m11 + m22);
    let h = 0.5 * (m11 - m22);
    let d = (h * h + m12 * m21).sqrt();
    // The slow eigenvalue a + d cancels when one state's rates dwarf the
    // other's: from the determinant (a sum of positive terms) instead.
    let fast = a - d;
    let det = k1 * k2 + k1 * a21 + a12 * k2;
    let slow = if fast < 0.0 { det / fast } else { a + d };
    let q1 = p1(p);
    let q = [q1, 1.0 - q1];
    if 2.0 * d * t < 1.0 {
        // Near-equal eigenvalues: the factored form, whose two terms are
        // of one size here (no cancellation), and -> t as d -> 0.
        let e = (-2.0 * d * t).exp();
        let c = 0.5 * (1.0 + e);
        let s = if d * t > 1e-8 {
            -(-2.0 * d * t).exp_m1() / (2.0 * d)
        } else {
            t
        };
        let w = [(m11 - a) * v[0] + m12 * v[1], m21 * v[0] + (m22 - a) * v[1]];
        let inner = c * (q[0] * v[0] + q[1] * v[1]) + s * (q[0] * w[0] + q[1] * w[1]);
        return slow * t + inner.max(1e-300).ln();
    }
    // Apart: the two exponentials one by one, A+ e^{l+ t} + A- e^{l- t},
    // l+- = a +- d, A+ = p0 (M - l- I) v / 2d, A- = -p0 (M - l+ I) v / 2d.
    // The diagonal differences m_ii - l are h +- d and -h +- d; the one of
    // each pair that cancels is written as m12 m21 / (sum) so that a
    // vanishing transition gives an exactly vanishing weight (a state never
    // entered must not add its slower exponential by rounding).
    let g = m12 * m21;
    let (hpd, hmd) = if h >= 0.0 {
        (h + d, -g / (h + d))
    } else {
        (g / (d - h), h - d)
    };
    // m11 - l- = h + d, m22 - l- = d - h = -(h - d); m11 - l+ = h - d,
    // m22 - l+ = -(h + d).
    let minus = [hpd * v[0] + m12 * v[1], m21 * v[0] - hmd * v[1]];
    let plus = [hmd * v[0] + m12 * v[1], m21 * v[0] - hpd * v[1]];
    let ap = (q[0] * minus[0] + q[1] * minus[1]) / (2.0 * d);
    let am = -(q[0] * plus[0] + q[1] * plus[1]) / (2.0 * d);
    // ln(A+ e^{(a+d)t} + A- e^{(a-d)t}), relative to the larger term.
    let (lp, lm) = (slow * t, fast * t);
    let total = if ap != 0.0 {
        ap + am * (lm - lp).exp()
    } else {
        am
    };
    let lead = if ap != 0.0 { lp } else { lm };
    lead + total.max(1e-300).ln()
}

/// The survival S(t) at clamp force F (N), SI parameters.
pub fn survival(f: f64, p: &[f64], kt: f64, t: f64) -> f64 {
    ln_propagate(f, p, kt, t, [1.0, 1.0]).exp()
}

/// ln of the lifetime density f(t) at clamp force F.
pub fn ln_density(f: f64, p: &[f64], kt: f64, t: f64) -> f64 {
    let [k1, k2, ..] = rates(f, p, kt);
    ln_propagate(f, p, kt, t, [k1, k2])
}

/// The mean lifetime at F (s): p0^T (-M)^{-1} 1.
pub fn mean_lifetime(f: f64, p: &[f64], kt: f64) -> f64 {
    let [k1, k2, a12, a21] = rates(f, p, kt);
    let det = k1 * k2 + k1 * a21 + a12 * k2;
    let q1 = p1(p);
    (q1 * (a12 + k2 + a21) + (1.0 - q1) * (k1 + a12 + a21)) / det
}

/// lnL of clamp lifetimes (force N, lifetime s, window's lower end s),
/// each conditional on its window.
pub fn log_likelihood(data: &[super::clamp::Lifetime], p: &[f64], kt: f64) -> f64 {
    data.iter()
        .map(|d| {
            let w = if d.min_lifetime > 0.0 {
                ln_propagate(d.force, p, kt, d.min_lifetime, [1.0, 1.0])
            } else {
                0.0
            };
            ln_density(d.force, p, kt, d.lifetime) - w
        })
        .sum()
}

/// SI parameters from theta.
pub fn si(theta: &[f64]) -> Vec<f64> {
    theta
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            if j % 2 == 0 {
                t.exp()
            } else {
                X_MAX * t.tanh()
            }
        })
        .collect()
}

/// The same chain with the states' labels swapped.
fn relabel(theta: &[f64]) -> Vec<f64> {
    vec![
        theta[2], theta[3], theta[0], theta[1], theta[6], -theta[7], theta[4], -theta[5],
    ]
}

fn objective(data: &[super::clamp::Lifetime], kt: f64, theta: &[f64]) -> f64 {
    let out: f64 = theta
        .iter()
        .enumerate()
        .map(|(j, &t)| (t.abs() - if j % 2 == 0 { RATE_LOG } else { U_MAX }).max(0.0))
        .sum();
    if out > 0.0 || theta.iter().any(|t| !t.is_finite()) {
        return PENALTY * (1.0 + out.min(1e6));
    }
    let v = log_likelihood(data, &si(theta), kt);
    if v.is_finite() {
        v
    } else {
        PENALTY
    }
}

/// Deterministic starts: rates around the data's own overall rate
/// (n / sum (t - t_min)) within +-e^4, distances over +-4 nm, from a
/// splitmix64 stream of fixed seed.
fn starts(data: &[super::clamp::Lifetime], count: usize) -> Vec<Vec<f64>> {
    let tau: f64 = data.iter().map(|d| d.lifetime - d.min_lifetime).sum();
    let k0 = (data.len() as f64 / tau.max(1e-300))
        .ln()
        .clamp(-15.0, 15.0);
    let mut s: u64 = 0x2_57a7e;
    let mut uniform = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            (0..8)
                .map(|j| {
                    let r = 2.0 * uniform() - 1.0;
                    if j % 2 == 0 {
                        k0 + 4.0 * r
                    } else {
                        (0.8 * r).atanh()
                    }
                })
                .collect()
        })
        .collect()
}

/// The maximum: (theta, lnL), labelled k10 >= k20.
pub fn maximum(data: &[super::clamp::Lifetime], kt: f64) -> Option<(Vec<f64>, f64)> {
    maximum_from(data, kt, None, 8)
}

/// The maximum from the `refine` best of the seeded starts, and from
/// `warm` (a nearby data set's maximum) if given.
pub fn maximum_from(
    data: &[super::clamp::Lifetime],
    kt: f64,
    warm: Option<&[f64]>,
    refine: usize,
) -> Option<(Vec<f64>, f64)> {
    use rayon::prelude::*;
    let f = |t: &[f64]| objective(data, kt, t);
    let mut ranked: Vec<(f64, Vec<f64>)> = starts(data, 200)
        .into_iter()
        .map(|s| (f(&s), s))
        .filter(|(v, _)| v.is_finite() && *v > PENALTY * 0.5)
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    ranked.truncate(refine);
    if let Some(w) = warm {
        ranked.push((f(w), w.to_vec()));
    }
    let (theta, v) = ranked
        .par_iter()
        .map(|(_, s)| super::optim::nelder_mead(&f, s, 0.7))
        .filter(|(_, v)| v.is_finite() && *v > PENALTY * 0.5)
        .collect::<Vec<_>>()
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let theta = if theta[0] < theta[2] {
        relabel(&theta)
    } else {
        theta
    };
    Some((theta, v))
}

/// Parameters at their bound (within 1 % of |x| = X_MAX, a rate within
/// e^0.5 of its limit), by name.
pub fn at_bound(theta: &[f64]) -> Vec<&'static str> {
    theta
        .iter()
        .enumerate()
        .filter(|(j, &t)| {
            if j % 2 == 0 {
                t.abs() > RATE_LOG - 0.5
            } else {
                t.tanh().abs() > 0.99
            }
        })
        .map(|(j, _)| PARAMETERS[j])
        .collect()
}

/// Fit with Wald intervals in theta (`None` ends where the information
/// does not bound the parameter: a singular information, a parameter at
/// its bound, or an interval beyond the search range).
pub fn fit(data: &[super::clamp::Lifetime], kt: f64) -> ModelResult {
    if let Some(r) = super::too_few(data.len(), 8, "clamp lifetimes") {
        return r;
    }
    let Some((theta, lmax)) = maximum(data, kt) else {
        return ModelResult::LeftOut {
            reason: "no parameters give the data a finite likelihood".into(),
        };
    };
    let f = |t: &[f64]| objective(data, kt, t);
    let bound = at_bound(&theta);
    // The information over the free parameters only: one at its bound has
    // no curvature to invert (its ends are left open).
    let free: Vec<usize> = (0..8)
        .filter(|j| !bound.contains(&PARAMETERS[*j]))
        .collect();
    let info = super::optim::information(&f, &theta);
    let sub = nalgebra::DMatrix::from_fn(free.len(), free.len(), |a, b| info[(free[a], free[b])]);
    let cov_free = super::optim::inverse_pd(sub);
    let var = |j: usize| -> f64 {
        match (&cov_free, free.iter().position(|&i| i == j)) {
            (Some(c), Some(k)) => c[(k, k)],
            _ => f64::NAN,
        }
    };
    let z = super::optim::CHI2_1_95.sqrt();
    let p = si(&theta);
    let corr = cov_free.as_ref().map(|c| {
        let m = nalgebra::DMatrix::from_fn(free.len(), free.len(), |a, b| {
            c[(a, b)] / (c[(a, a)] * c[(b, b)]).sqrt()
        });
        (free.as_slice(), m)
    });
    let parameters: Vec<Estimate> = PARAMETERS
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let se = var(j).sqrt();
            let limit = if j % 2 == 0 { RATE_LOG } else { U_MAX };
            let ok = se.is_finite() && !bound.contains(name);
            let end = |t: f64| {
                (ok && t.abs() < limit).then(|| {
                    if j % 2 == 0 {
                        t.exp()
                    } else {
                        X_MAX * t.tanh()
                    }
                })
            };
            Estimate {
                name,
                value: p[j],
                ci95: (end(theta[j] - z * se), end(theta[j] + z * se)),
            }
        })
        .collect();
    let open: Vec<(bool, bool)> = parameters
        .iter()
        .map(|e| (e.ci95.0.is_none(), e.ci95.1.is_none()))
        .collect();
    ModelResult::Fitted(Fit {
        model: "two_state",
        n: data.len(),
        parameters,
        log_likelihood: lmax,
        aic: 16.0 - 2.0 * lmax,
        interval: IntervalMethod::Wald,
        theta,
        weakly_identified: super::weakness(&PARAMETERS, &open, &bound, corr),
        at_bound: bound,
        gof: None,
        density_unit: "1/s",
    })
}

/// Each lifetime's probability integral transform under SI parameters:
/// 1 - S(t) / S(t_min).
pub fn pit(data: &[super::clamp::Lifetime], p: &[f64], kt: f64) -> Vec<f64> {
    data.iter()
        .map(|d| {
            let w = ln_propagate(d.force, p, kt, d.min_lifetime, [1.0, 1.0]);
            -(ln_propagate(d.force, p, kt, d.lifetime, [1.0, 1.0]) - w).exp_m1()
        })
        .collect()
}

/// One lifetime at force F drawn from the chain (the bond formed in the
/// zero-force equilibrium, jumps by their rates until it dissociates),
/// conditional on t >= t_min by drawing again; None if 10^4 draws all
/// fell short (S(t_min) below about 1e-3).
pub fn sample(
    f: f64,
    p: &[f64],
    kt: f64,
    t_min: f64,
    rng: &mut crate::noise::Noise,
) -> Option<f64> {
    let [k1, k2, a12, a21] = rates(f, p, kt);
    let q1 = p1(p);
    for _ in 0..10_000 {
        let mut in1 = rng.uniform() < q1;
        let mut t = 0.0;
        loop {
            let (out, jump) = if in1 { (k1, a12) } else { (k2, a21) };
            let total = out + jump;
            if !(total > 0.0) {
                return None;
            }
            t -= (1.0 - rng.uniform()).ln() / total;
            if rng.uniform() * total < out {
                break;
            }
            in1 = !in1;
        }
        if t >= t_min {
            return Some(t);
        }
    }
    None
}

/// The test of a fitted two-state model on the PIT of its lifetimes
/// ([`super::clamp::pit_test`]); a parametric bootstrap of `resamples`
/// sets when nonzero, each refitted by Nelder-Mead from the fit's own
/// maximum.
pub fn goodness(
    data: &[super::clamp::Lifetime],
    fit: &Fit,
    kt: f64,
    resamples: usize,
) -> super::gof::Gof {
    use super::gof;
    let p = si(&fit.theta);
    let groups = super::clamp::force_groups(data);
    let g = super::clamp::pit_test(&pit(data, &p, kt), &groups, 8);
    if resamples == 0 {
        return g;
    }
    let (pv, n) = gof::parametric_bootstrap(g.statistic, resamples, |i| {
        let mut rng = crate::noise::Noise::new(gof::seed(0x25, i));
        let sim: Vec<super::clamp::Lifetime> = data
            .iter()
            .map(|d| {
                sample(d.force, &p, kt, d.min_lifetime, &mut rng)
                    .map(|t| super::clamp::Lifetime { lifetime: t, ..*d })
            })
            .collect::<Option<_>>()?;
        let f = |t: &[f64]| objective(&sim, kt, t);
        let (theta, v) = super::optim::nelder_mead(&f, &fit.theta, 0.3);
        (v > PENALTY * 0.5)
            .then(|| super::clamp::pit_test(&pit(&sim, &si(&theta), kt), &groups, 8).statistic)
    });
    g.bootstrapped(pv, n)
}
