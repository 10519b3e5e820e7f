//! Dormand-Prince 5(4), an explicit Runge-Kutta method of order 5 with an
//! embedded order-4 error estimate and a PI step-size controller.
//!
//! Besides the usual adaptive mode it can replay a recorded step mesh (as
//! fractions of the interval). The shooting Newton uses that to make the
//! discrete map smooth in its unknowns: a finite-difference Jacobian then
//! sees no step-size jitter, and the final iterations converge to the root
//! of one fixed discrete problem.

use nalgebra::SVector;

use super::tableau::{A, B, C, E};

/// Error tolerances and limits of one integration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub rtol: f64,
    pub atol: f64,
    pub max_steps: usize,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            rtol: 1e-10,
            atol: 1e-10,
            max_steps: 20_000,
        }
    }
}

/// How the steps are chosen.
pub enum Mesh<'a> {
    /// Error-controlled steps; the accepted step ends are written to the
    /// vector as fractions of the interval (0 excluded, 1 included).
    Adaptive(&'a mut Vec<f64>),
    /// Steps at the given fractions of the interval, no error control.
    Replay(&'a [f64]),
}

/// Why an integration stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegrationError {
    /// The right-hand side is undefined at the current state (the caller
    /// knows why: a neck pinching to the axis, say).
    Domain,
    /// The step size fell below 1e-14 of the interval, or max_steps was hit.
    StepLimit,
    /// A component became NaN or infinite.
    NotFinite,
}

/// Integrates y' = f(y) (autonomous) from 0 to `t_end`; returns y(t_end) and
/// the number of right-hand side evaluations.
pub fn integrate<const N: usize, F>(
    mut f: F,
    y0: SVector<f64, N>,
    t_end: f64,
    tol: Tolerance,
    mesh: Mesh<'_>,
) -> Result<(SVector<f64, N>, usize), IntegrationError>
where
    F: FnMut(&SVector<f64, N>) -> Option<SVector<f64, N>>,
{
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(IntegrationError::Domain);
    }
    let mut evals = 0usize;
    let mut y = y0;
    let mut k = [SVector::<f64, N>::zeros(); 7];
    k[0] = f(&y).ok_or(IntegrationError::Domain)?;
    evals += 1;

    match mesh {
        Mesh::Replay(fractions) => {
            let mut t = 0.0;
            for &frac in fractions {
                let t_next = frac * t_end;
                let h = t_next - t;
                if h <= 0.0 {
                    continue;
                }
                y = stages(&mut f, &y, h, &mut k)?;
                evals += 6;
                k[0] = k[6];
                t = t_next;
            }
            if (t - t_end).abs() > 1e-12 * t_end {
                return Err(IntegrationError::StepLimit);
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(IntegrationError::NotFinite);
            }
            Ok((y, evals))
        }
        Mesh::Adaptive(record) => {
            record.clear();
            let mut t = 0.0;
            let mut h = 0.02 * t_end;
            let mut err_prev: f64 = 1e-4;
            let mut rejected = false;
            for _ in 0..tol.max_steps {
                if t + 1.01 * h >= t_end {
                    h = t_end - t;
                }
                let y_new = match stages(&mut f, &y, h, &mut k) {
                    Ok(r) => r,
                    // A stage left the domain: shrink the step and retry.
                    Err(_) => {
                        evals += 6;
                        h *= 0.25;
                        rejected = true;
                        if h < 1e-14 * t_end {
                            return Err(IntegrationError::Domain);
                        }
                        continue;
                    }
                };
                evals += 6;
                let mut sum = 0.0;
                for i in 0..N {
                    let mut e = 0.0;
                    for s in 0..7 {
                        e += E[s] * k[s][i];
                    }
                    let scale = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
                    let q = h * e / scale;
                    sum += q * q;
                }
                let err = (sum / N as f64).sqrt();
                if !err.is_finite() {
                    h *= 0.25;
                    rejected = true;
                    if h < 1e-14 * t_end {
                        return Err(IntegrationError::NotFinite);
                    }
                    continue;
                }
                if err <= 1.0 {
                    // PI controller (Hairer, Norsett & Wanner, II.4).
                    let mut fac = 0.9 * err.max(1e-10).powf(-0.7 / 5.0) * err_prev.powf(0.4 / 5.0);
                    fac = fac.clamp(0.2, 5.0);
                    if rejected {
                        fac = fac.min(1.0);
                    }
                    t += h;
                    y = y_new;
                    k[0] = k[6];
                    err_prev = err.max(1e-4);
                    rejected = false;
                    if t >= t_end {
                        record.push(1.0);
                        return Ok((y, evals));
                    }
                    record.push(t / t_end);
                    h *= fac;
                } else {
                    let fac = (0.9 * err.powf(-1.0 / 5.0)).clamp(0.2, 1.0);
                    h *= fac;
                    rejected = true;
                }
                if h < 1e-14 * t_end {
                    return Err(IntegrationError::StepLimit);
                }
            }
            Err(IntegrationError::StepLimit)
        }
    }
}

/// One Dormand-Prince step of size h from y, with k[0] = f(y) on entry; leaves
/// the stages in k (k[6] = f at the new point) and returns the 5th-order solution.
#[inline]
fn stages<const N: usize, F>(
    f: &mut F,
    y: &SVector<f64, N>,
    h: f64,
    k: &mut [SVector<f64, N>; 7],
) -> Result<SVector<f64, N>, IntegrationError>
where
    F: FnMut(&SVector<f64, N>) -> Option<SVector<f64, N>>,
{
    for s in 1..7 {
        let mut ys = *y;
        for j in 0..s {
            let a = A[s][j];
            if a != 0.0 {
                ys += k[j] * (h * a);
            }
        }
        k[s] = f(&ys).ok_or(IntegrationError::Domain)?;
    }
    // FSAL: the last stage point is the 5th-order solution (B equals A[6]).
    let mut y_new = *y;
    for s in 0..6 {
        if B[s] != 0.0 {
            y_new += k[s] * (h * B[s]);
        }
    }
    debug_assert_eq!(C[6], 1.0);
    Ok(y_new)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifth_order_on_the_exponential() {
        // y' = y on [0, 1]: e, independent of the method's internals.
        let f = |y: &SVector<f64, 1>| Some(*y);
        let mut mesh = Vec::new();
        let tol = Tolerance {
            rtol: 1e-12,
            atol: 1e-12,
            max_steps: 10_000,
        };
        let (y, _) = integrate(
            f,
            SVector::<f64, 1>::new(1.0),
            1.0,
            tol,
            Mesh::Adaptive(&mut mesh),
        )
        .unwrap();
        assert!((y[0] - std::f64::consts::E).abs() < 1e-10);
        // Halving a fixed mesh cuts the error by about 2^5.
        let coarse: Vec<f64> = (1..=8).map(|i| i as f64 / 8.0).collect();
        let fine: Vec<f64> = (1..=16).map(|i| i as f64 / 16.0).collect();
        let e = |m: &[f64]| {
            let (y, _) =
                integrate(f, SVector::<f64, 1>::new(1.0), 1.0, tol, Mesh::Replay(m)).unwrap();
            (y[0] - std::f64::consts::E).abs()
        };
        let ratio = e(&coarse) / e(&fine);
        assert!(ratio > 25.0 && ratio < 40.0, "order ratio {ratio}");
    }
}
