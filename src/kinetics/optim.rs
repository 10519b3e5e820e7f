//! Maximum likelihood over log-parameters: Nelder-Mead (argmin) from
//! several starts with restarts, and 95 % profile-likelihood intervals.
//!
//! Every model in [`crate::kinetics`] hands in its log-likelihood as a
//! function of unconstrained parameters (logarithms of rates, lengths,
//! energies), returning `-inf` where the model gives the data zero density
//! (outside its search box, or past a DHS force's critical force).

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;

/// The 0.95 quantile of chi-square with one degree of freedom: the
/// profile-likelihood interval is where 2 (lnL_max - lnL_profile) <= this
/// (Wilks).
pub const CHI2_1_95: f64 = 3.841_458_820_694_124;

/// Largest step (in log-parameter) the interval search takes from the
/// maximum before calling that side unbounded: e^40 ~ 2e17 fold.
const MAX_LOG_SPAN: f64 = 40.0;

struct Negated<'a, F: Fn(&[f64]) -> f64> {
    lnl: &'a F,
}

impl<F: Fn(&[f64]) -> f64> CostFunction for Negated<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        let v = (self.lnl)(p);
        // NaN (a model evaluated where it is undefined) counts as no density.
        Ok(if v.is_nan() { f64::INFINITY } else { -v })
    }
}

/// Nelder-Mead from `start` with initial simplex edges `step`, restarted
/// from its own answer until a restart no longer improves (a collapsed
/// simplex is Nelder-Mead's known failure). Returns (argmax, max).
pub fn nelder_mead(lnl: &impl Fn(&[f64]) -> f64, start: &[f64], step: f64) -> (Vec<f64>, f64) {
    let n = start.len();
    let mut best = start.to_vec();
    let mut best_val = lnl(start);
    if n == 0 {
        return (best, best_val);
    }
    // Nelder-Mead stops when the simplex's values agree to this: relative,
    // since a log-likelihood of thousands has no absolute digits at 1e-12.
    for round in 0..6 {
        let tol = 1e-11 * (1.0 + best_val.abs().min(1e12));
        let s = if round == 0 { step } else { step * 0.3 };
        let mut simplex = vec![best.clone()];
        for i in 0..n {
            let mut p = best.clone();
            p[i] += s;
            simplex.push(p);
        }
        let solver = match NelderMead::new(simplex).with_sd_tolerance(tol) {
            Ok(s) => s,
            Err(_) => break,
        };
        let run = Executor::new(Negated { lnl }, solver)
            .configure(|state| state.max_iters(200 * n as u64 + 200))
            .run();
        let Ok(res) = run else { break };
        let state = res.state();
        let Some(p) = state.get_best_param().cloned() else {
            break;
        };
        let v = lnl(&p);
        let improved = v > best_val + 1e-9 * (1.0 + best_val.abs());
        if v > best_val || !best_val.is_finite() {
            best = p;
            best_val = v;
        }
        if round > 0 && !improved {
            break;
        }
    }
    (best, best_val)
}

/// The best of Nelder-Mead runs from each start.
pub fn maximize(lnl: &impl Fn(&[f64]) -> f64, starts: &[Vec<f64>]) -> Option<(Vec<f64>, f64)> {
    // Rank the starts first and refine the few best: most starts of a
    // multi-start grid lie in the same basin.
    let mut ranked: Vec<(f64, &Vec<f64>)> = starts
        .iter()
        .map(|s| (lnl(s), s))
        .filter(|(v, _)| v.is_finite())
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    ranked
        .iter()
        .take(4)
        .map(|(_, s)| nelder_mead(lnl, s, 0.5))
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The profile log-likelihood of parameter `j` at value `v`: the maximum
/// over the other parameters, started from `guess` (whose j-th entry is
/// ignored). Returns (the full parameter vector, lnL).
pub fn profile(lnl: &impl Fn(&[f64]) -> f64, j: usize, v: f64, guess: &[f64]) -> (Vec<f64>, f64) {
    let others: Vec<f64> = guess
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != j)
        .map(|(_, x)| *x)
        .collect();
    let full = |o: &[f64]| {
        let mut p = Vec::with_capacity(o.len() + 1);
        p.extend_from_slice(&o[..j]);
        p.push(v);
        p.extend_from_slice(&o[j..]);
        p
    };
    let reduced = |o: &[f64]| lnl(&full(o));
    let (o, val) = nelder_mead(&reduced, &others, 0.2);
    (full(&o), val)
}

/// One end of the 95 % profile-likelihood interval of parameter `j`
/// (`dir` = +1 upper, -1 lower), in log-parameter; `None` when the profile
/// does not fall by [`CHI2_1_95`]/2 within [`MAX_LOG_SPAN`] (the data do
/// not bound the parameter on that side).
pub fn profile_end(
    lnl: &impl Fn(&[f64]) -> f64,
    theta: &[f64],
    lmax: f64,
    j: usize,
    dir: f64,
) -> Option<f64> {
    let target = lmax - 0.5 * CHI2_1_95;
    // g(d) = profile(theta_j + dir d) - target: positive at d = 0. Each
    // profile starts from the optimum at the inner end of the bracket
    // (inside the interval, where the others are well placed) and from
    // the maximum itself, the better kept: a start from an outer point,
    // far from the valley, can stall Nelder-Mead.
    let g_at = |d: f64, inner: &[f64]| -> (f64, Vec<f64>) {
        let v = theta[j] + dir * d;
        let (p1, v1) = profile(lnl, j, v, inner);
        let (p2, v2) = profile(lnl, j, v, theta);
        if v2 > v1 {
            (v2 - target, p2)
        } else {
            (v1 - target, p1)
        }
    };
    let (mut a, mut ga, mut pa) = (0.0, lmax - target, theta.to_vec());
    let mut d = 0.02;
    let (mut b, mut gb) = loop {
        let (g, p) = g_at(d, &pa);
        if g < 0.0 {
            break (d, g);
        }
        if d >= MAX_LOG_SPAN {
            return None;
        }
        (a, ga, pa) = (d, g, p);
        d = (d * 2.0).min(MAX_LOG_SPAN);
    };
    // Illinois (regula falsi that keeps both ends moving) on [a, b];
    // bisection where an end is a penalty value with no slope to follow.
    let mut side = 0;
    for _ in 0..80 {
        let sane = ga.abs() < 1e6 && gb.abs() < 1e6;
        let c = b - gb * (b - a) / (gb - ga);
        let c = if sane && c.is_finite() && c > a.min(b) && c < a.max(b) {
            c
        } else {
            0.5 * (a + b)
        };
        let (gc, pc) = g_at(c, &pa);
        if gc.abs() < 1e-6 || (b - a).abs() < 1e-8 {
            return Some(theta[j] + dir * c);
        }
        if gc < 0.0 {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            (a, ga, pa) = (c, gc, pc);
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    Some(theta[j] + dir * 0.5 * (a + b))
}

/// Both ends of the 95 % profile-likelihood interval of every parameter,
/// in log-parameter (`None`: unbounded on that side).
pub fn profile_intervals(
    lnl: &impl Fn(&[f64]) -> f64,
    theta: &[f64],
    lmax: f64,
) -> Vec<(Option<f64>, Option<f64>)> {
    (0..theta.len())
        .map(|j| {
            (
                profile_end(lnl, theta, lmax, j, -1.0),
                profile_end(lnl, theta, lmax, j, 1.0),
            )
        })
        .collect()
}

/// The observed information -d2 lnL / d theta2 at `theta`, by central
/// differences of step 1e-3 (in log-parameter: a relative step).
pub fn information(lnl: &impl Fn(&[f64]) -> f64, theta: &[f64]) -> nalgebra::DMatrix<f64> {
    let n = theta.len();
    let h = 1e-3;
    let f0 = lnl(theta);
    let at = |di: &[(usize, f64)]| {
        let mut t = theta.to_vec();
        for &(i, d) in di {
            t[i] += d;
        }
        lnl(&t)
    };
    let mut out = nalgebra::DMatrix::zeros(n, n);
    for i in 0..n {
        out[(i, i)] = -(at(&[(i, h)]) - 2.0 * f0 + at(&[(i, -h)])) / (h * h);
        for j in 0..i {
            let v = -(at(&[(i, h), (j, h)]) - at(&[(i, h), (j, -h)]) - at(&[(i, -h), (j, h)])
                + at(&[(i, -h), (j, -h)]))
                / (4.0 * h * h);
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// The inverse of a positive-definite matrix (Cholesky), or None.
pub fn inverse_pd(a: nalgebra::DMatrix<f64>) -> Option<nalgebra::DMatrix<f64>> {
    Some(a.cholesky()?.inverse())
}

/// The correlations of the log-parameters at a maximum, from the inverse
/// of the observed information; None where it is not positive definite
/// (no curvature in some direction) or not finite.
pub fn correlations(lnl: &impl Fn(&[f64]) -> f64, theta: &[f64]) -> Option<nalgebra::DMatrix<f64>> {
    let info = information(lnl, theta);
    if info.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let cov = inverse_pd(info)?;
    let n = theta.len();
    Some(nalgebra::DMatrix::from_fn(n, n, |i, j| {
        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock_maximum_is_found() {
        let f = |p: &[f64]| -((1.0 - p[0]).powi(2) + 100.0 * (p[1] - p[0] * p[0]).powi(2));
        let (p, v) = maximize(&f, &[vec![-1.2, 1.0], vec![2.0, 2.0]]).unwrap();
        assert!(
            (p[0] - 1.0).abs() < 1e-4 && (p[1] - 1.0).abs() < 1e-4,
            "{p:?}"
        );
        assert!(v > -1e-8);
    }

    #[test]
    fn profile_interval_of_a_gaussian_is_its_wald_interval() {
        // lnL of a bivariate normal with correlation: the profile of each
        // coordinate is exactly quadratic, so the 95 % interval is
        // mu +- 1.96 sigma_marginal.
        let (s1, s2, r) = (0.3, 0.7, 0.6);
        let f = |p: &[f64]| {
            let (a, b) = ((p[0] - 1.0) / s1, (p[1] + 2.0) / s2);
            -0.5 * (a * a - 2.0 * r * a * b + b * b) / (1.0 - r * r)
        };
        let (theta, lmax) = maximize(&f, &[vec![0.0, 0.0]]).unwrap();
        let iv = profile_intervals(&f, &theta, lmax);
        let z = CHI2_1_95.sqrt();
        let (lo, hi) = (iv[0].0.unwrap(), iv[0].1.unwrap());
        assert!((lo - (1.0 - z * s1)).abs() < 1e-4, "{lo}");
        assert!((hi - (1.0 + z * s1)).abs() < 1e-4, "{hi}");
        let (lo, hi) = (iv[1].0.unwrap(), iv[1].1.unwrap());
        assert!((lo - (-2.0 - z * s2)).abs() < 1e-4, "{lo}");
        assert!((hi - (-2.0 + z * s2)).abs() < 1e-4, "{hi}");
    }

    #[test]
    fn correlations_of_a_gaussian_are_its_own() {
        let (s1, s2, r) = (0.3, 0.7, -0.6);
        let f = |p: &[f64]| {
            let (a, b) = (p[0] / s1, p[1] / s2);
            -0.5 * (a * a - 2.0 * r * a * b + b * b) / (1.0 - r * r)
        };
        let c = correlations(&f, &[0.0, 0.0]).unwrap();
        assert!((c[(0, 1)] - r).abs() < 1e-6 && (c[(1, 0)] - r).abs() < 1e-6);
        assert!((c[(0, 0)] - 1.0).abs() < 1e-12);
        // Flat along one direction: no inverse.
        assert!(correlations(&|p: &[f64]| -p[0] * p[0], &[0.0, 0.0]).is_none());
    }

    #[test]
    fn a_flat_side_is_unbounded() {
        // Rises to a plateau: bounded below, not above.
        let f = |p: &[f64]| -(-p[0]).exp() - 0.5 * p[1] * p[1];
        let theta = [5.0, 0.0];
        let lmax = f(&theta);
        let lo = profile_end(&f, &theta, lmax, 0, -1.0);
        let hi = profile_end(&f, &theta, lmax, 0, 1.0);
        assert!(hi.is_none(), "{hi:?}");
        // -e^{-p} = lmax - 1.92 at p = -ln(1.92 + e^-5).
        let want = -(0.5 * CHI2_1_95 + (-5.0f64).exp()).ln();
        assert!((lo.unwrap() - want).abs() < 1e-4, "{lo:?} vs {want}");
    }
}
