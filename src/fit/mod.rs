//! `bfp fit-stiffness`: the unknown stiffness k of a cantilever, and every
//! curve's contact point, from push curves at several suction pressures (the
//! paper's Fig. 4B as a fit instead of "by eye"). Pure: no I/O.
//!
//! The model of a sample (piezo position `piezo`, growing towards the
//! cantilever; measured cantilever deflection `delta`, away from the cell):
//! with the curve's contact point p_c and u = piezo - p_c, out of contact
//! (u <= 0) delta = 0; in contact the cell is compressed by u - delta and
//! k delta is the magnitude of the cell's push force there, at the curve's
//! suction. That is the series-spring problem X = dD + f/k of DESIGN.md with
//! X = -u, dD = delta - u, f = -k delta (push force negative); see
//! [`CellCurve::series`]. The cell's curve f(dD) is the exact model's (free
//! contact, K_A), built once per pressure.
//!
//! k and every p_c are fitted together by Levenberg-Marquardt on the
//! deflection residuals, with analytic derivatives from the cell's local
//! stiffness s = df/dD (d delta/dk = -delta/(k + s), d delta/dp_c =
//! -s/(k + s)). The 95 % interval of k is the profile likelihood's: the
//! p_c refitted at fixed k, and the k where the residual sum of squares
//! rises by 3.841 s^2 above its minimum (s^2 the residual variance). The
//! curvature interval (k +- 1.96 sqrt(s^2 (J^T J)^-1_kk)) is reported
//! beside it as a second method.

pub mod cell;

pub use cell::{CellCurve, SeriesError, SeriesPoint};

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::model::{ModelError, ModelScene};
use crate::scene::{ParamValue, Params};

/// chi^2 with one degree of freedom at 95 %.
const CHI2_95: f64 = 3.841_458_820_694_124;
/// The normal quantile at 97.5 %.
const Z_975: f64 = 1.959_963_984_540_054;

/// One push curve: samples of one approach at one suction (SI).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub name: String,
    /// Suction dp (Pa).
    pub pressure: f64,
    /// Pipette position (m), growing towards the cantilever; any origin.
    pub piezo: Vec<f64>,
    /// Cantilever deflection away from the cell (m), 0 out of contact.
    pub deflection: Vec<f64>,
}

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the fit did not converge: {0}")]
    NoConvergence(String),
}

/// What a fit found for one curve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurveFit {
    pub curve: String,
    pub pressure: f64,
    /// p_c (m), in the curve's own piezo origin.
    pub piezo_contact: f64,
    pub points: usize,
    /// Samples in contact at the fit (u > 0).
    pub contact_points: usize,
    /// Root mean square deflection residual (m).
    pub rms: f64,
}

/// The fit of k and the contact points (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// k (N/m).
    pub series_stiffness: f64,
    /// 95 % profile-likelihood interval of k.
    pub series_stiffness_ci95: [f64; 2],
    /// 95 % interval from the curvature, k +- 1.96 se.
    pub series_stiffness_ci95_curvature: [f64; 2],
    /// se of k from the curvature, sqrt(s^2 (J^T J)^-1_kk).
    pub series_stiffness_se: f64,
    pub curves: Vec<CurveFit>,
    /// Root mean square residual over all samples (m).
    pub rms: f64,
    pub points: usize,
    /// s^2 = SS / (points - parameters) (m^2).
    pub residual_variance: f64,
    /// Levenberg-Marquardt iterations of the joint fit.
    pub iterations: usize,
}

/// Options of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Start value of k (N/m); None = the best of a scan from 0.1 to 100
    /// pN/nm. A start value is also scanned against, so a poor one costs
    /// nothing but time.
    pub start: Option<f64>,
    /// Skip the scan and start at `start` (the bootstrap's refits).
    pub scan: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            start: None,
            scan: true,
        }
    }
}

/// The curves and the cell's curve at each one's suction.
pub struct Problem<'a> {
    curves: &'a [Curve],
    cells: Vec<&'a CellCurve>,
}

/// A least-squares problem's state at one parameter vector: the residual
/// sum of squares, J^T J and J^T r (J = dr/dtheta, r = measured - model).
struct Normal {
    ss: f64,
    jtj: DMatrix<f64>,
    jtr: DVector<f64>,
}

/// One curve's share of the normal equations at (k, p_c).
#[derive(Clone, Copy, Debug, Default)]
struct CurveNormal {
    ss: f64,
    kk: f64,
    kp: f64,
    pp: f64,
    kr: f64,
    pr: f64,
    contact: usize,
}

/// The noise of a curve's deflection, robustly: the median absolute first
/// difference (in piezo order) over 0.6745 sqrt 2, blind to the slow signal.
fn noise_estimate(curve: &Curve) -> f64 {
    let order = piezo_order(curve);
    let mut diffs: Vec<f64> = order
        .windows(2)
        .map(|w| (curve.deflection[w[1]] - curve.deflection[w[0]]).abs())
        .collect();
    if diffs.is_empty() {
        return 0.0;
    }
    diffs.sort_by(f64::total_cmp);
    diffs[diffs.len() / 2] / (0.674_489_75 * std::f64::consts::SQRT_2)
}

fn piezo_order(curve: &Curve) -> Vec<usize> {
    let mut order: Vec<usize> = (0..curve.piezo.len()).collect();
    order.sort_by(|&a, &b| curve.piezo[a].total_cmp(&curve.piezo[b]));
    order
}

/// Fewest samples clearly above the noise that make a touch.
const TOUCH_SAMPLES: usize = 5;

/// Whether a curve touches the cantilever: at least [`TOUCH_SAMPLES`]
/// deflections above 5 times its noise.
pub fn touches(curve: &Curve) -> bool {
    let level = (5.0 * noise_estimate(curve)).max(1e-15);
    curve.deflection.iter().filter(|&&d| d > level).count() >= TOUCH_SAMPLES
}

/// A start for p_c: the last piezo position, before the largest
/// deflection, whose deflection is still below max(3 noise, 2 % of the
/// largest). The soft start of a free contact (f ~ dD/ln|dD|) puts the
/// true contact a little before it; the fit moves it there.
fn contact_guess(curve: &Curve) -> f64 {
    let order = piezo_order(curve);
    let (i_max, d_max) = order.iter().map(|&i| (i, curve.deflection[i])).fold(
        (order[0], f64::NEG_INFINITY),
        |a, b| if b.1 > a.1 { b } else { a },
    );
    let level = (3.0 * noise_estimate(curve)).max(0.02 * d_max);
    let mut guess = curve.piezo[order[0]];
    for &i in &order {
        if i == i_max || curve.piezo[i] >= curve.piezo[i_max] {
            break;
        }
        if curve.deflection[i] < level {
            guess = curve.piezo[i];
        }
    }
    guess
}

impl<'a> Problem<'a> {
    /// The problem of `curves`, `cells[i]` being the cell's curve at
    /// `curves[i]`'s suction. Every input checked: finite numbers, equal
    /// lengths, at least two curves.
    pub fn new(curves: &'a [Curve], cells: Vec<&'a CellCurve>) -> Result<Problem<'a>, FitError> {
        if curves.len() != cells.len() {
            return Err(FitError::Input(format!(
                "{} curves but {} cell curves",
                curves.len(),
                cells.len()
            )));
        }
        for c in curves {
            if c.piezo.len() != c.deflection.len() {
                return Err(FitError::Input(format!(
                    "curve {}: {} piezo positions but {} deflections",
                    c.name,
                    c.piezo.len(),
                    c.deflection.len()
                )));
            }
            if let Some(i) = (0..c.piezo.len())
                .find(|&i| !c.piezo[i].is_finite() || !c.deflection[i].is_finite())
            {
                return Err(FitError::Input(format!(
                    "curve {}: sample {} is not finite (piezo {}, deflection {})",
                    c.name,
                    i + 1,
                    c.piezo[i],
                    c.deflection[i]
                )));
            }
            if !(c.pressure.is_finite() && c.pressure > 0.0) {
                return Err(FitError::Input(format!(
                    "curve {}: suction {} Pa must be finite and > 0",
                    c.name, c.pressure
                )));
            }
            if !touches(c) {
                return Err(FitError::Input(format!(
                    "curve {} never touches (fewer than {TOUCH_SAMPLES} deflections above 5 times its noise)",
                    c.name
                )));
            }
        }
        if curves.len() < 2 {
            return Err(FitError::Input(format!(
                "{} curve(s) with contact: k and the contact points need at least two",
                curves.len()
            )));
        }
        Ok(Problem { curves, cells })
    }

    pub fn points(&self) -> usize {
        self.curves.iter().map(|c| c.piezo.len()).sum()
    }

    /// One curve's residuals at (k, p_c), folded into its normal equations.
    fn curve_normal(&self, c: usize, k: f64, p: f64) -> Result<CurveNormal, SeriesError> {
        let curve = &self.curves[c];
        let cell = self.cells[c];
        let mut n = CurveNormal::default();
        for (&x, &d) in curve.piezo.iter().zip(&curve.deflection) {
            let pt = cell.series(x - p, k)?;
            let r = d - pt.deflection;
            // r = measured - model: dr/dk = -d delta/dk, dr/dp_c = +d delta/du.
            let jk = -pt.d_stiffness(k);
            let jp = pt.d_compression(k);
            n.ss += r * r;
            n.kk += jk * jk;
            n.kp += jk * jp;
            n.pp += jp * jp;
            n.kr += jk * r;
            n.pr += jp * r;
            if x - p > 0.0 {
                n.contact += 1;
            }
        }
        Ok(n)
    }

    /// The joint problem at theta = (k, p_1 .. p_n).
    fn joint(&self, theta: &DVector<f64>) -> Option<Normal> {
        let k = theta[0];
        if !(k > 0.0) {
            return None;
        }
        let n = self.curves.len();
        let mut jtj = DMatrix::zeros(n + 1, n + 1);
        let mut jtr = DVector::zeros(n + 1);
        let mut ss = 0.0;
        for c in 0..n {
            let cn = self.curve_normal(c, k, theta[c + 1]).ok()?;
            ss += cn.ss;
            jtj[(0, 0)] += cn.kk;
            jtj[(0, c + 1)] = cn.kp;
            jtj[(c + 1, 0)] = cn.kp;
            jtj[(c + 1, c + 1)] = cn.pp;
            jtr[0] += cn.kr;
            jtr[c + 1] = cn.pr;
        }
        Some(Normal { ss, jtj, jtr })
    }

    /// One curve's p_c at fixed k (a one-parameter least-squares problem):
    /// the optimum and its sum of squares.
    fn fit_contact(&self, c: usize, k: f64, start: f64) -> Option<(f64, f64)> {
        let eval = |t: &DVector<f64>| {
            let cn = self.curve_normal(c, k, t[0]).ok()?;
            Some(Normal {
                ss: cn.ss,
                jtj: DMatrix::from_element(1, 1, cn.pp),
                jtr: DVector::from_element(1, cn.pr),
            })
        };
        let (t, normal, _) = levenberg_marquardt(DVector::from_element(1, start), eval)?;
        Some((t[0], normal.ss))
    }

    /// The profile at k: every p_c refitted (each curve alone: at fixed k
    /// the curves share nothing), from `starts`.
    fn profile(&self, k: f64, starts: &[f64]) -> Option<(f64, Vec<f64>)> {
        let mut ss = 0.0;
        let mut ps = Vec::with_capacity(starts.len());
        for (c, &p0) in starts.iter().enumerate() {
            let (p, s) = self.fit_contact(c, k, p0)?;
            ss += s;
            ps.push(p);
        }
        Some((ss, ps))
    }

    /// The residual sum of squares at k with every p_c at its best (the
    /// profile), for checks from outside.
    pub fn profile_sum_of_squares(&self, k: f64, starts: &[f64]) -> Option<f64> {
        self.profile(k, starts).map(|(ss, _)| ss)
    }

    /// The start values of the contact points (see `contact_guess`).
    pub fn contact_guesses(&self) -> Vec<f64> {
        self.curves.iter().map(contact_guess).collect()
    }

    /// Fits k and every p_c; the interval of k from the profile likelihood.
    pub fn fit(&self, options: FitOptions) -> Result<Fit, FitError> {
        let guesses = self.contact_guesses();
        let (k0, p0) = self.start(options, &guesses)?;
        let mut theta0 = DVector::zeros(self.curves.len() + 1);
        theta0[0] = k0;
        for (c, p) in p0.iter().enumerate() {
            theta0[c + 1] = *p;
        }
        let (theta, normal, iterations) = levenberg_marquardt(theta0, |t| self.joint(t))
            .ok_or_else(|| {
                FitError::NoConvergence(format!(
                    "no sample set inside the model's range at the start k = {k0:e} N/m"
                ))
            })?;
        let k = theta[0];
        let contacts: Vec<f64> = theta.iter().skip(1).copied().collect();
        let points = self.points();
        let parameters = contacts.len() + 1;
        if points <= parameters {
            return Err(FitError::Input(format!(
                "{points} samples for {parameters} parameters"
            )));
        }
        let s2 = normal.ss / (points - parameters) as f64;
        let se = scaled_inverse(&normal.jtj)
            .map(|inv| (s2 * inv[(0, 0)]).sqrt())
            .unwrap_or(f64::NAN);
        if !(se.is_finite() && se > 0.0) {
            return Err(FitError::NoConvergence(format!(
                "k = {k:e} N/m is not determined by the data (singular curvature)"
            )));
        }
        let ci = self.profile_interval(k, normal.ss, s2, se, &contacts)?;
        let mut curves = Vec::with_capacity(self.curves.len());
        for (c, curve) in self.curves.iter().enumerate() {
            let cn = self
                .curve_normal(c, k, contacts[c])
                .map_err(|e| FitError::NoConvergence(e.to_string()))?;
            curves.push(CurveFit {
                curve: curve.name.clone(),
                pressure: curve.pressure,
                piezo_contact: contacts[c],
                points: curve.piezo.len(),
                contact_points: cn.contact,
                rms: (cn.ss / curve.piezo.len() as f64).sqrt(),
            });
        }
        Ok(Fit {
            series_stiffness: k,
            series_stiffness_ci95: ci,
            series_stiffness_ci95_curvature: [k - Z_975 * se, k + Z_975 * se],
            series_stiffness_se: se,
            curves,
            rms: (normal.ss / points as f64).sqrt(),
            points,
            residual_variance: s2,
            iterations,
        })
    }

    /// The start of the joint fit: the best k of a log scan from 0.1 to 100
    /// pN/nm (and the start value), each with its profiled contact points.
    fn start(&self, options: FitOptions, guesses: &[f64]) -> Result<(f64, Vec<f64>), FitError> {
        let mut ks: Vec<f64> = Vec::new();
        if let Some(k) = options.start {
            if !(k.is_finite() && k > 0.0) {
                return Err(FitError::Input(format!(
                    "start value of k {k} N/m must be finite and > 0"
                )));
            }
            ks.push(k);
        }
        if options.scan || ks.is_empty() {
            ks.extend((0..=12).map(|j| 1e-4 * 10f64.powf(0.25 * f64::from(j))));
        }
        ks.iter()
            .filter_map(|&k| self.profile(k, guesses).map(|(ss, ps)| (ss, k, ps)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, k, ps)| (k, ps))
            .ok_or_else(|| {
                FitError::NoConvergence(
                    "no k from 0.1 to 100 pN/nm keeps every sample inside the model's push range"
                        .into(),
                )
            })
    }

    /// Where the profile's sum of squares rises by 3.841 s^2 above its
    /// minimum `ss_min`, on each side of k (bracketed outwards from 2 se,
    /// then regula falsi, Illinois variant).
    fn profile_interval(
        &self,
        k: f64,
        ss_min: f64,
        s2: f64,
        se: f64,
        contacts: &[f64],
    ) -> Result<[f64; 2], FitError> {
        let rise = CHI2_95 * s2;
        let g = |kt: f64| -> Option<f64> {
            self.profile(kt, contacts).map(|(ss, _)| ss - ss_min - rise)
        };
        let mut ends = [0.0; 2];
        for (side, sign) in [(0usize, -1.0), (1, 1.0)] {
            // Outwards in log k from 2 se, doubling: k stays > 0.
            let mut t = 2.0 * se / k;
            let mut far = None;
            for _ in 0..40 {
                let kt = k * (sign * t).exp();
                // Past the model's range (the push limit) counts as beyond
                // the interval: no state explains the data there.
                let gv = g(kt).unwrap_or(f64::INFINITY);
                if gv > 0.0 {
                    far = Some((kt, gv));
                    break;
                }
                t *= 2.0;
            }
            let (mut b, mut gb) = far.ok_or_else(|| {
                FitError::NoConvergence(format!(
                    "the profile likelihood of k does not close on the {} side",
                    if sign < 0.0 { "low" } else { "high" }
                ))
            })?;
            let (mut a, mut ga) = (k, -rise);
            if !gb.is_finite() {
                // Bisect into the range first.
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    match g(m) {
                        Some(v) if v > 0.0 => {
                            b = m;
                            gb = v;
                            break;
                        }
                        Some(v) => {
                            a = m;
                            ga = v;
                        }
                        None => b = m,
                    }
                }
            }
            let mut last_side = 0;
            for _ in 0..100 {
                let m = if gb.is_finite() {
                    b - gb * (b - a) / (gb - ga)
                } else {
                    0.5 * (a + b)
                };
                let gm = g(m).unwrap_or(f64::INFINITY);
                if (b - a).abs() <= 1e-7 * k || gm.abs() <= 1e-9 * rise {
                    a = m;
                    break;
                }
                if gm > 0.0 {
                    b = m;
                    gb = gm;
                    if last_side == 1 {
                        ga *= 0.5;
                    }
                    last_side = 1;
                } else {
                    a = m;
                    ga = gm;
                    if last_side == -1 {
                        gb *= 0.5;
                    }
                    last_side = -1;
                }
            }
            ends[side] = a;
        }
        Ok(ends)
    }
}

/// (D^-1/2 A D^-1/2)^-1 scaled back: the inverse of a badly scaled
/// symmetric positive matrix (k in N/m beside p_c in m).
fn scaled_inverse(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let d: Vec<f64> = (0..a.nrows())
        .map(|i| {
            let v = a[(i, i)];
            if v > 0.0 {
                1.0 / v.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let scaled = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * d[i] * d[j]);
    let inv = scaled.cholesky()?.inverse();
    Some(DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| {
        inv[(i, j)] * d[i] * d[j]
    }))
}

/// Levenberg-Marquardt with Marquardt's scaling (the damping lambda times
/// diag(J^T J), so the step does not care that k is in N/m and p_c in m).
/// A trial point where `eval` has no value (a sample past the push limit,
/// k <= 0) is a rejected step. Hand-written rather than a crate: the
/// joint problem has an arrow-shaped J^T J assembled per curve, the
/// profile refits are one-parameter problems of the same code, and the
/// model's domain must veto a step; ~40 lines on nalgebra do all three.
/// Returns the optimum, its normal equations and the iterations taken.
fn levenberg_marquardt(
    theta0: DVector<f64>,
    eval: impl Fn(&DVector<f64>) -> Option<Normal>,
) -> Option<(DVector<f64>, Normal, usize)> {
    let mut theta = theta0;
    let mut normal = eval(&theta)?;
    let mut lambda = 1e-3;
    let n = theta.len();
    let mut iterations = 0;
    while iterations < 200 {
        iterations += 1;
        let diag: Vec<f64> = (0..n).map(|i| normal.jtj[(i, i)].max(1e-300)).collect();
        let scale: Vec<f64> = diag.iter().map(|d| 1.0 / d.sqrt()).collect();
        let a = DMatrix::from_fn(n, n, |i, j| {
            normal.jtj[(i, j)] * scale[i] * scale[j] + if i == j { lambda } else { 0.0 }
        });
        let b = DVector::from_fn(n, |i, _| -normal.jtr[i] * scale[i]);
        let Some(y) = a.cholesky().map(|c| c.solve(&b)) else {
            lambda *= 10.0;
            if lambda > 1e16 {
                break;
            }
            continue;
        };
        let step = DVector::from_fn(n, |i, _| y[i] * scale[i]);
        let trial = &theta + &step;
        match eval(&trial) {
            Some(next) if next.ss <= normal.ss => {
                let gain = normal.ss - next.ss;
                let damped = lambda > 1.0;
                theta = trial;
                normal = next;
                lambda = (lambda / 10.0).max(1e-12);
                // Converged where the residuals are orthogonal to every
                // column of J (MINPACK's gtol), or where a nearly undamped
                // step gains nothing measurable (a heavily damped one may
                // be short for want of trust, not of a minimum).
                let cosine = (0..n)
                    .map(|i| {
                        let d = normal.jtj[(i, i)] * normal.ss;
                        if d > 0.0 {
                            normal.jtr[i].abs() / d.sqrt()
                        } else {
                            0.0
                        }
                    })
                    .fold(0.0, f64::max);
                if cosine < 1e-10 || (!damped && (gain <= 1e-13 * normal.ss || y.norm() < 1e-12)) {
                    break;
                }
            }
            _ => {
                lambda *= 10.0;
                if lambda > 1e16 {
                    break;
                }
            }
        }
    }
    Some((theta, normal, iterations))
}

/// One input of the scene moved by its standard uncertainty, for the
/// calibration-widened interval of k.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Perturbation {
    /// A numeric scene key: cell_radius, pipette_radius, projection_length,
    /// contact_radius, area_modulus, reference_pressure, ...
    pub input: String,
    /// Its standard uncertainty (SI).
    pub sigma: f64,
}

/// How k moves when one input moves by +- sigma.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sensitivity {
    pub input: String,
    pub sigma: f64,
    /// k refitted with the input at value - sigma and + sigma (N/m).
    pub series_stiffness_minus: f64,
    pub series_stiffness_plus: f64,
    /// |k+ - k-| / 2: k's standard uncertainty from this input.
    pub series_stiffness_sigma: f64,
}

/// The cell's curve at every distinct suction of `pressures`, in order of
/// first appearance; built on up to four threads.
pub fn cell_curves(
    scene: &ModelScene,
    pressures: &[f64],
    target: f64,
) -> Result<Vec<CellCurve>, ModelError> {
    let mut distinct: Vec<f64> = Vec::new();
    for &p in pressures {
        if !distinct.contains(&p) {
            distinct.push(p);
        }
    }
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 4);
    let mut out: Vec<Option<Result<CellCurve, ModelError>>> =
        (0..distinct.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        for (chunk, slots) in distinct.chunks(threads.max(1)).zip(out.chunks_mut(threads)) {
            let handles: Vec<_> = chunk
                .iter()
                .map(|&p| s.spawn(move || CellCurve::build(scene, p, target)))
                .collect();
            for (slot, h) in slots.iter_mut().zip(handles) {
                *slot = Some(h.join().expect("a table build does not panic"));
            }
        }
    });
    out.into_iter()
        .map(|r| r.expect("every slot filled"))
        .collect()
}

/// For each curve, the cell's curve of its suction (from [`cell_curves`]).
pub fn cells_for<'a>(curves: &[Curve], cells: &'a [CellCurve]) -> Vec<&'a CellCurve> {
    curves
        .iter()
        .map(|c| {
            cells
                .iter()
                .find(|m| m.pressure() == c.pressure)
                .expect("a cell curve for every suction")
        })
        .collect()
}

/// Fits `curves` against `params`' scene: the cell's curves built at every
/// suction (interpolation target `target`), k started at the scene's
/// `series_stiffness` if set.
pub fn fit_scene(params: &Params, curves: &[Curve], target: f64) -> Result<Fit, FitError> {
    let pressures: Vec<f64> = curves.iter().map(|c| c.pressure).collect();
    let cells = cell_curves(&params.model_scene(), &pressures, target)?;
    let problem = Problem::new(curves, cells_for(curves, &cells))?;
    problem.fit(FitOptions {
        start: (params.series_stiffness > 0.0).then_some(params.series_stiffness),
        scan: true,
    })
}

/// The inputs whose `<input>_sigma` scene keys (the calibration-uncertainty
/// keys) move k: the geometry, the suction's common offset, K_A, gamma and
/// the video's length scale. Not `series_stiffness` (the fit's unknown) nor
/// `piezo_zero` (every curve's contact point absorbs it).
pub const SIGMA_INPUTS: [&str; 8] = [
    "pipette_radius",
    "cell_radius",
    "contact_radius",
    "projection_length",
    "pressure",
    "area_modulus",
    "adhesion_energy",
    "length_scale",
];

/// The perturbations a scene's `*_sigma` keys give (those > 0 of
/// [`SIGMA_INPUTS`]); none where the scene has no such keys.
pub fn scene_perturbations(params: &Params) -> Vec<Perturbation> {
    SIGMA_INPUTS
        .iter()
        .filter_map(|input| match params.get(&format!("{input}_sigma")) {
            Ok(ParamValue::Double(sigma)) if sigma > 0.0 => Some(Perturbation {
                input: input.to_string(),
                sigma,
            }),
            _ => None,
        })
        .collect()
}

/// The scene and curves with one input moved by `delta`: a numeric scene
/// key; `pressure`, an offset common to every curve's suction and to the
/// reference pressure (a pressure transducer's zero); `length_scale`, a
/// relative error of the video's length calibration, common to Rp, R0, Rc
/// and Lp0 (the piezo and the cantilever are measured otherwise).
fn perturbed(
    params: &Params,
    curves: &[Curve],
    input: &str,
    delta: f64,
) -> Result<(Params, Vec<Curve>), FitError> {
    let bad = |e: crate::scene::ParamError| FitError::Input(format!("{input} {delta:+e}: {e}"));
    let mut moved = params.clone();
    let mut curves = curves.to_vec();
    match input {
        "pressure" => {
            moved
                .set_many([
                    (
                        "reference_pressure",
                        ParamValue::Double(params.reference_pressure() + delta),
                    ),
                    ("pressure", ParamValue::Double(params.pressure + delta)),
                ])
                .map_err(bad)?;
            for c in &mut curves {
                c.pressure += delta;
            }
        }
        "length_scale" => {
            let f = 1.0 + delta;
            moved
                .set_many([
                    (
                        "pipette_radius",
                        ParamValue::Double(params.pipette_radius * f),
                    ),
                    ("cell_radius", ParamValue::Double(params.cell_radius * f)),
                    (
                        "contact_radius",
                        ParamValue::Double(params.contact_radius * f),
                    ),
                    (
                        "projection_length",
                        ParamValue::Double(params.projection_length * f),
                    ),
                ])
                .map_err(bad)?;
        }
        _ => {
            let value = match params.get(input) {
                Ok(ParamValue::Double(x)) => x,
                Ok(_) => {
                    return Err(FitError::Input(format!(
                        "{input} is not a numeric scene key"
                    )))
                }
                Err(e) => return Err(FitError::Input(e.to_string())),
            };
            moved
                .set(input, ParamValue::Double(value + delta))
                .map_err(bad)?;
        }
    }
    Ok((moved, curves))
}

/// k refitted with each input moved by -sigma and +sigma (the cell's curves
/// rebuilt each time), from the fit in hand. Inputs: see [`SIGMA_INPUTS`]
/// (`pressure` and `length_scale` as the scene's `*_sigma` keys mean them),
/// or any numeric scene key.
pub fn calibration(
    params: &Params,
    curves: &[Curve],
    fit: &Fit,
    perturbations: &[Perturbation],
    target: f64,
) -> Result<Vec<Sensitivity>, FitError> {
    let mut out = Vec::new();
    for pert in perturbations {
        if !(pert.sigma.is_finite() && pert.sigma >= 0.0) {
            return Err(FitError::Input(format!(
                "sigma of {} = {} must be finite and >= 0",
                pert.input, pert.sigma
            )));
        }
        let mut ks = [0.0; 2];
        for (i, sign) in [-1.0, 1.0].into_iter().enumerate() {
            let (moved, curves) = perturbed(params, curves, &pert.input, sign * pert.sigma)?;
            let pressures: Vec<f64> = curves.iter().map(|c| c.pressure).collect();
            let cells = cell_curves(&moved.model_scene(), &pressures, target)?;
            let problem = Problem::new(&curves, cells_for(&curves, &cells))?;
            ks[i] = problem
                .fit(FitOptions {
                    start: Some(fit.series_stiffness),
                    scan: false,
                })?
                .series_stiffness;
        }
        out.push(Sensitivity {
            input: pert.input.clone(),
            sigma: pert.sigma,
            series_stiffness_minus: ks[0],
            series_stiffness_plus: ks[1],
            series_stiffness_sigma: 0.5 * (ks[1] - ks[0]).abs(),
        });
    }
    Ok(out)
}

/// The statistical interval widened by the inputs' uncertainty: each side's
/// half-width and 1.96 times the quadrature sum of the sensitivities added
/// in quadrature (the calibration error is systematic for a session and
/// independent of the noise).
pub fn calibration_interval(fit: &Fit, sensitivities: &[Sensitivity]) -> [f64; 2] {
    let sigma = sensitivities
        .iter()
        .map(|s| s.series_stiffness_sigma.powi(2))
        .sum::<f64>()
        .sqrt();
    let k = fit.series_stiffness;
    let [lo, hi] = fit.series_stiffness_ci95;
    let widen = |half: f64| (half * half + (Z_975 * sigma).powi(2)).sqrt();
    [k - widen(k - lo), k + widen(hi - k)]
}

/// k at the tip of a rectangular beam from k at the contact: k (X/L)^3, X
/// the contact's distance from the clamped base, L the beam's length
/// (a point load at X deflects the beam there by F X^3 / (3 E I)).
pub fn tip_stiffness(k: f64, beam_length: f64, contact_distance: f64) -> Result<f64, FitError> {
    if !(beam_length.is_finite() && beam_length > 0.0) {
        return Err(FitError::Input(format!(
            "--beam-length {beam_length} m must be finite and > 0"
        )));
    }
    if !(contact_distance.is_finite() && contact_distance > 0.0 && contact_distance <= beam_length)
    {
        return Err(FitError::Input(format!(
            "--contact-distance {contact_distance} m must be in (0, beam length {beam_length} m]"
        )));
    }
    Ok(k * (contact_distance / beam_length).powi(3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Contact;

    fn scene() -> ModelScene {
        Params {
            contact: Contact::Free,
            area_modulus: 0.5,
            ..Params::default()
        }
        .model_scene()
    }

    /// The analytic derivatives of delta against central differences of the
    /// solved deflection itself.
    #[test]
    fn series_derivatives_match_central_differences() {
        let cell = CellCurve::build(&scene(), 245.16625, 1e-9).expect("curve");
        for &(u, k) in &[
            (50e-9, 7.1e-3),
            (300e-9, 1e-3),
            (600e-9, 20e-3),
            (5e-9, 7.1e-3),
        ] {
            let pt = cell.series(u, k).expect("in range");
            let hk = 1e-6 * k;
            let dk = (cell.series(u, k + hk).unwrap().deflection
                - cell.series(u, k - hk).unwrap().deflection)
                / (2.0 * hk);
            let hu = 1e-4 * u;
            let du = (cell.series(u + hu, k).unwrap().deflection
                - cell.series(u - hu, k).unwrap().deflection)
                / (2.0 * hu);
            assert!(
                (pt.d_stiffness(k) - dk).abs() <= 1e-4 * dk.abs(),
                "u {u} k {k}: {} vs {dk}",
                pt.d_stiffness(k)
            );
            assert!(
                (pt.d_compression(k) - du).abs() <= 1e-3 * du.abs(),
                "u {u} k {k}: {} vs {du}",
                pt.d_compression(k)
            );
            // The root itself: k delta = |f| at the cell's compression.
            let (f, _) = cell.force(pt.cell_deflection).unwrap();
            assert!((k * pt.deflection + f).abs() <= 1e-12 * f.abs());
            assert!((pt.cell_deflection - pt.deflection + u).abs() <= 1e-15);
        }
        assert_eq!(cell.series(-1e-9, 7.1e-3).unwrap().deflection, 0.0);
    }

    #[test]
    fn tip_stiffness_is_the_cube_of_the_lever_ratio() {
        let k = tip_stiffness(7.1e-3, 200e-6, 176e-6).unwrap();
        assert!((k - 7.1e-3 * 0.88f64.powi(3)).abs() < 1e-15);
        assert!(tip_stiffness(7.1e-3, 200e-6, 300e-6).is_err());
        assert!(tip_stiffness(7.1e-3, f64::NAN, 1e-6).is_err());
    }
}
