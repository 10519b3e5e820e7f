//! Dynamic force spectroscopy: the rupture forces of bonds loaded at a
//! constant rate r, each event at its own rate.
//!
//! With a force-dependent off-rate k(F) and F = r t, the survival of the
//! bond to force F is S(F) = exp(-int_0^F k(f)/r df) and the rupture-force
//! density p(F) = k(F)/r S(F) (Evans and Ritchie 1997; Dudko, Hummer and
//! Szabo, PRL 96, 108101 (2006), Eq. 1-2).
//!
//! Dudko-Hummer-Szabo (DHS, their Eq. 3), with beta = 1/kT, barrier dG,
//! distance x and u(F) = 1 - nu F x / dG:
//!
//!   k(F) = k0 u^(1/nu - 1) exp(beta dG [1 - u^(1/nu)])
//!
//! nu = 1/2 a cusp, nu = 2/3 a linear-cubic potential; nu = 1 is Bell,
//! k = k0 exp(beta F x), whatever dG. The survival integral in closed form:
//! with G(F) = beta dG [1 - u^(1/nu)], dG/dF = beta x u^(1/nu - 1), so
//! k(F) dF = (k0 / (beta x)) e^G dG and
//!
//!   int_0^F k/r df = k0 / (beta x r) (e^{G(F)} - 1)                  (S)
//!
//! (Bell: G = beta F x). The unit tests check (S) against quadrature. For
//! nu < 1 the model holds only below the critical force F_c = dG / (nu x)
//! where the barrier vanishes: a rupture at or beyond it has zero density,
//! so its log-likelihood is -inf.
//!
//! The classic view (Evans): most-probable rupture force per loading-rate
//! bin, which for Bell is F* = (kT/x) ln(r x / (k0 kT)), a line in ln r.
//! Its slope and intercept give x and k0, which start the likelihood fit.

use serde::Serialize;

use super::gof::{self, Gof};
use super::{boxed, too_few, Fit, Model, ModelResult, Options, PENALTY};

/// The models of the spectrum, by their JSON names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Bell-Evans, nu = 1.
    Bell,
    /// DHS nu = 1/2.
    Cusp,
    /// DHS nu = 2/3.
    LinearCubic,
}

impl Shape {
    pub const ALL: [Shape; 3] = [Shape::Bell, Shape::Cusp, Shape::LinearCubic];

    pub fn nu(self) -> f64 {
        match self {
            Shape::Bell => 1.0,
            Shape::Cusp => 0.5,
            Shape::LinearCubic => 2.0 / 3.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Shape::Bell => "bell",
            Shape::Cusp => "dhs_cusp",
            Shape::LinearCubic => "dhs_linear_cubic",
        }
    }

    fn parameters(self) -> &'static [&'static str] {
        match self {
            Shape::Bell => &["x_beta", "k_off"],
            _ => &["x_beta", "k_off", "barrier"],
        }
    }
}

/// beta dG [1 - u^(1/nu)] and ln u at force `f` (SI), or None at or past
/// the critical force. Written with ln1p/expm1 so that a large barrier
/// (the Bell limit) keeps its digits.
fn exponent(nu: f64, f: f64, x: f64, barrier: f64, kt: f64) -> Option<(f64, f64)> {
    if nu == 1.0 {
        return Some((f * x / kt, 0.0));
    }
    let s = nu * f * x / barrier;
    if !(s < 1.0) {
        return None;
    }
    let ln_u = (-s).ln_1p();
    Some((-(barrier / kt) * (ln_u / nu).exp_m1(), ln_u))
}

/// ln k(F) (1/s), SI arguments; -inf at or past the critical force.
pub fn log_rate(shape: Shape, f: f64, x: f64, k0: f64, barrier: f64, kt: f64) -> f64 {
    let nu = shape.nu();
    match exponent(nu, f, x, barrier, kt) {
        Some((g, ln_u)) => k0.ln() + (1.0 / nu - 1.0) * ln_u + g,
        None => f64::NEG_INFINITY,
    }
}

/// int_0^F k(f)/r df, the closed form (S) (dimensionless; inf past F_c).
pub fn integrated_hazard(
    shape: Shape,
    f: f64,
    rate: f64,
    x: f64,
    k0: f64,
    barrier: f64,
    kt: f64,
) -> f64 {
    match exponent(shape.nu(), f, x, barrier, kt) {
        Some((g, _)) => k0 * kt / (x * rate) * g.exp_m1(),
        None => f64::INFINITY,
    }
}

/// ln p(F) of a rupture at force `f` (N) under loading rate `rate` (N/s),
/// in 1/N; -inf at or past the critical force.
#[allow(clippy::too_many_arguments)]
pub fn log_density(shape: Shape, f: f64, rate: f64, x: f64, k0: f64, barrier: f64, kt: f64) -> f64 {
    log_rate(shape, f, x, k0, barrier, kt)
        - rate.ln()
        - integrated_hazard(shape, f, rate, x, k0, barrier, kt)
}

/// Sum of [`log_density`] over (force N, rate N/s) ruptures.
pub fn log_likelihood(
    shape: Shape,
    ruptures: &[(f64, f64)],
    x: f64,
    k0: f64,
    barrier: f64,
    kt: f64,
) -> f64 {
    ruptures
        .iter()
        .map(|&(f, r)| log_density(shape, f, r, x, k0, barrier, kt))
        .sum()
}

/// The k0 that maximises the likelihood for given x and barrier:
/// d lnL / d k0 = n/k0 - sum (e^G - 1) kT / (x r) = 0.
fn best_k0(shape: Shape, ruptures: &[(f64, f64)], x: f64, barrier: f64, kt: f64) -> f64 {
    let s: f64 = ruptures
        .iter()
        .map(|&(f, r)| integrated_hazard(shape, f, r, x, 1.0, barrier, kt))
        .sum();
    ruptures.len() as f64 / s
}

/// The most-probable force of each loading-rate bin and the line through them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Classic {
    pub bins: Vec<RateBin>,
    /// dF*/d ln r (N).
    pub slope: f64,
    /// F* at r = 1 N/s (N).
    pub intercept: f64,
    /// kT / slope (m).
    pub x_beta: f64,
    /// (x / kT) exp(-intercept / slope) (1/s).
    pub k_off: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RateBin {
    /// Geometric mean of the bin's loading rates (N/s), and its ln (r in N/s).
    pub rate: f64,
    pub ln_rate: f64,
    pub n: usize,
    /// The mode of a Gaussian kernel density (Silverman's bandwidth) of
    /// the bin's rupture forces (N).
    pub most_probable_force: f64,
    /// Indices into the ruptures.
    #[serde(skip)]
    pub members: Vec<usize>,
}

/// The spectrum's fits.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DfsReport {
    /// Ruptures fitted.
    pub n: usize,
    pub bell: ModelResult,
    pub dhs_cusp: ModelResult,
    pub dhs_linear_cubic: ModelResult,
    /// Lowest AIC.
    pub best: Option<&'static str>,
    pub classic: Option<Classic>,
    /// Why there is no classic view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub classic_left_out: Option<String>,
    /// (force N, rate N/s) of the ruptures fitted.
    #[serde(skip)]
    pub ruptures: Vec<(f64, f64)>,
}

impl DfsReport {
    pub fn model(&self, shape: Shape) -> &ModelResult {
        match shape {
            Shape::Bell => &self.bell,
            Shape::Cusp => &self.dhs_cusp,
            Shape::LinearCubic => &self.dhs_linear_cubic,
        }
    }

    /// A model by its JSON name.
    pub fn by_name(&self, name: &str) -> &ModelResult {
        match name {
            "bell" => &self.bell,
            "dhs_cusp" => &self.dhs_cusp,
            _ => &self.dhs_linear_cubic,
        }
    }
}

/// Mode of a Gaussian kernel density estimate (Silverman's rule).
pub fn kde_mode(v: &[f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n == 1 {
        return v[0];
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let mean = s.iter().sum::<f64>() / n as f64;
    let sd = (s.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt();
    let q = |p: f64| s[((n - 1) as f64 * p).round() as usize];
    let iqr = q(0.75) - q(0.25);
    let spread = if iqr > 0.0 { sd.min(iqr / 1.34) } else { sd };
    if !(spread > 0.0) {
        return mean;
    }
    let h = 0.9 * spread * (n as f64).powf(-0.2);
    let (lo, hi) = (s[0], s[n - 1]);
    let density = |x: f64| -> f64 {
        s.iter()
            .map(|y| {
                let z = (x - y) / h;
                (-0.5 * z * z).exp()
            })
            .sum()
    };
    let grid = 400;
    let mut best = (lo, f64::MIN);
    for i in 0..=grid {
        let x = lo + (hi - lo) * i as f64 / grid as f64;
        let d = density(x);
        if d > best.1 {
            best = (x, d);
        }
    }
    best.0
}

/// Bins of the loading rate (equal count, or the rates the experiment set)
/// with their most-probable forces, and the weighted line F* = a + b ln r.
pub fn classic(ruptures: &[(f64, f64)], kt: f64) -> Result<Classic, String> {
    let ln_r: Vec<f64> = ruptures.iter().map(|p| p.1.ln()).collect();
    let groups = super::groups(&ln_r, 6, (ruptures.len() / 2).min(40));
    let bins: Vec<RateBin> = groups
        .into_iter()
        .filter(|g| g.len() >= 5)
        .map(|g| {
            let lr = g.iter().map(|&i| ln_r[i]).sum::<f64>() / g.len() as f64;
            let forces: Vec<f64> = g.iter().map(|&i| ruptures[i].0).collect();
            RateBin {
                rate: lr.exp(),
                ln_rate: lr,
                n: g.len(),
                most_probable_force: kde_mode(&forces),
                members: g,
            }
        })
        .collect();
    if bins.len() < 2 {
        return Err(format!(
            "needs at least two loading-rate bins of 5 ruptures, has {}",
            bins.len()
        ));
    }
    let w: f64 = bins.iter().map(|b| b.n as f64).sum();
    let mx = bins.iter().map(|b| b.n as f64 * b.ln_rate).sum::<f64>() / w;
    let my = bins
        .iter()
        .map(|b| b.n as f64 * b.most_probable_force)
        .sum::<f64>()
        / w;
    let sxx: f64 = bins
        .iter()
        .map(|b| b.n as f64 * (b.ln_rate - mx).powi(2))
        .sum();
    let sxy: f64 = bins
        .iter()
        .map(|b| b.n as f64 * (b.ln_rate - mx) * (b.most_probable_force - my))
        .sum();
    if !(sxx > 0.0) {
        return Err("the loading rates do not spread".into());
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let (x_beta, k_off) = if slope > 0.0 {
        let x = kt / slope;
        (x, x / kt * (-intercept / slope).exp())
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(Classic {
        bins,
        slope,
        intercept,
        x_beta,
        k_off,
    })
}

/// theta = [ln(x/nm), ln(k0 s), ln(dG/kT)] (the last for DHS only).
fn si(shape: Shape, theta: &[f64], kt: f64) -> (f64, f64, f64) {
    let x = theta[0].exp() * 1e-9;
    let k0 = theta[1].exp();
    let barrier = match shape {
        Shape::Bell => f64::INFINITY,
        _ => theta[2].exp() * kt,
    };
    (x, k0, barrier)
}

/// e^g - 1: expm1 where it keeps digits (|g| small), exp otherwise (glibc's
/// expm1 is many times slower than exp for large arguments, and the
/// optimiser visits them).
#[inline]
fn exp_m1(g: f64) -> f64 {
    if g.abs() < 0.5 {
        g.exp_m1()
    } else {
        g.exp() - 1.0
    }
}

/// The ruptures as the objective reads them: [`log_likelihood`] with the
/// sums that do not depend on the parameters taken once.
struct Spectrum {
    force: Vec<f64>,
    inv_rate: Vec<f64>,
    sum_ln_rate: f64,
    fmax: f64,
}

impl Spectrum {
    fn new(ruptures: &[(f64, f64)]) -> Spectrum {
        Spectrum {
            force: ruptures.iter().map(|p| p.0).collect(),
            inv_rate: ruptures.iter().map(|p| 1.0 / p.1).collect(),
            sum_ln_rate: ruptures.iter().map(|p| p.1.ln()).sum(),
            fmax: ruptures.iter().map(|p| p.0).fold(f64::MIN, f64::max),
        }
    }

    /// sum ln k(F_i) - ln r_i - k0 kT/(x r_i) (e^{G_i} - 1), as
    /// [`log_likelihood`]; -inf past the critical force.
    fn log_likelihood(&self, shape: Shape, x: f64, k0: f64, barrier: f64, kt: f64) -> f64 {
        let n = self.force.len() as f64;
        let c = k0 * kt / x;
        let nu = shape.nu();
        let (mut sum_exponent, mut sum_hazard) = (0.0, 0.0);
        if shape == Shape::Bell {
            let b = x / kt;
            for (f, ir) in self.force.iter().zip(&self.inv_rate) {
                let g = f * b;
                sum_exponent += g;
                sum_hazard += exp_m1(g) * ir;
            }
        } else {
            if !(nu * self.fmax * x / barrier < 1.0) {
                return f64::NEG_INFINITY;
            }
            let (a, bdg) = (nu * x / barrier, barrier / kt);
            for (f, ir) in self.force.iter().zip(&self.inv_rate) {
                let ln_u = (-a * f).ln_1p();
                let g = -bdg * exp_m1(ln_u / nu);
                sum_exponent += (1.0 / nu - 1.0) * ln_u + g;
                sum_hazard += exp_m1(g) * ir;
            }
        }
        n * k0.ln() + sum_exponent - self.sum_ln_rate - c * sum_hazard
    }
}

fn objective(shape: Shape, data: &Spectrum, theta: &[f64], kt: f64) -> f64 {
    boxed(theta, || {
        let (x, k0, barrier) = si(shape, theta, kt);
        if shape != Shape::Bell {
            // Past the critical force: no density. The penalty grows with
            // the overshoot so that the search finds its way back.
            let s = shape.nu() * data.fmax * x / barrier;
            if !(s < 1.0) {
                return PENALTY * (1.0 + s.min(1e6));
            }
        }
        data.log_likelihood(shape, x, k0, barrier, kt)
    })
}

/// Starts: a scan of x (k0 at its best for each), from the classic line
/// and, for DHS, from Bell's answer with barriers of 3 to 100 kT.
fn starts(shape: Shape, ruptures: &[(f64, f64)], kt: f64, bell: Option<&[f64]>) -> Vec<Vec<f64>> {
    let mut f: Vec<f64> = ruptures.iter().map(|p| p.0).collect();
    f.sort_by(f64::total_cmp);
    let fmed = f[f.len() / 2].max(1e-15);
    let fmax = f[f.len() - 1];
    let mut out = Vec::new();
    let x_scan: Vec<f64> = (0..32)
        .map(|i| {
            kt / fmed * (0.03f64).powf(1.0 - i as f64 / 31.0) * (30.0f64).powf(i as f64 / 31.0)
        })
        .collect();
    let push = |x: f64, barrier: f64, out: &mut Vec<Vec<f64>>| {
        let k0 = best_k0(shape, ruptures, x, barrier, kt);
        if k0.is_finite() && k0 > 0.0 {
            let mut t = vec![(x * 1e9).ln(), k0.ln()];
            if shape != Shape::Bell {
                t.push((barrier / kt).ln());
            }
            out.push(t);
        }
    };
    match shape {
        Shape::Bell => {
            for &x in &x_scan {
                push(x, f64::INFINITY, &mut out);
            }
            if let Ok(c) = classic(ruptures, kt) {
                if c.x_beta.is_finite() {
                    push(c.x_beta, f64::INFINITY, &mut out);
                }
            }
        }
        _ => {
            let nu = shape.nu();
            let xs: Vec<f64> = match bell {
                Some(b) => [1.0, 1.5, 2.5]
                    .iter()
                    .map(|m| b[0].exp() * 1e-9 * m)
                    .collect(),
                None => x_scan.iter().step_by(4).copied().collect(),
            };
            for &x in &xs {
                for m in [3.0, 6.0, 12.0, 25.0, 50.0, 100.0] {
                    // Keep the critical force above every rupture.
                    let barrier = (m * kt).max(1.05 * nu * fmax * x);
                    push(x, barrier, &mut out);
                }
            }
        }
    }
    out
}

fn model<'a>(shape: Shape, ruptures: &'a [(f64, f64)], kt: f64, bell: Option<&[f64]>) -> Model<'a> {
    let kt_j = kt;
    Model {
        name: shape.name(),
        names: shape.parameters(),
        scales: match shape {
            Shape::Bell => vec![1e-9, 1.0],
            _ => vec![1e-9, 1.0, kt_j],
        },
        objective: {
            let data = Spectrum::new(ruptures);
            Box::new(move |t: &[f64]| objective(shape, &data, t, kt_j))
        },
        starts: starts(shape, ruptures, kt_j, bell),
        n: ruptures.len(),
        density_unit: "1/N",
    }
}

/// Each rupture's probability integral transform under the model (SI
/// parameters): 1 - e^{-H(F)} at its own loading rate.
pub fn pit(
    shape: Shape,
    ruptures: &[(f64, f64)],
    x: f64,
    k0: f64,
    barrier: f64,
    kt: f64,
) -> Vec<f64> {
    ruptures
        .iter()
        .map(|&(f, r)| -(-integrated_hazard(shape, f, r, x, k0, barrier, kt)).exp_m1())
        .collect()
}

/// A rupture force at loading rate `r` (N/s) drawn from the model:
/// H(F) = E, E exponential of mean 1, solved in closed form:
/// e^{g(F)} = 1 + E x r / (k0 kT), g = F x / kT (Bell) or
/// beta dG [1 - (1 - nu F x / dG)^(1/nu)] (DHS). Where E exceeds the
/// hazard at the critical force the barrier is gone and the bond breaks
/// there (just below it, where the density is finite).
pub fn sample(shape: Shape, r: f64, x: f64, k0: f64, barrier: f64, kt: f64, e: f64) -> f64 {
    let g = (e * x * r / (k0 * kt)).ln_1p();
    let nu = shape.nu();
    if nu == 1.0 {
        return g * kt / x;
    }
    let a = g * kt / barrier;
    let fc = barrier / (nu * x);
    if !(a < 1.0) {
        return fc * (1.0 - 1e-12);
    }
    (-(nu * (-a).ln_1p()).exp_m1() * fc).min(fc * (1.0 - 1e-12))
}

/// The KS test of a fitted spectrum model on the PIT of its ruptures; a
/// parametric bootstrap of `resamples` sets when nonzero.
pub fn goodness(
    shape: Shape,
    ruptures: &[(f64, f64)],
    fit: &Fit,
    kt: f64,
    resamples: usize,
) -> Gof {
    let (x, k0, barrier) = si(shape, &fit.theta, kt);
    let g = Gof::ks(&pit(shape, ruptures, x, k0, barrier, kt));
    if resamples == 0 {
        return g;
    }
    let part = match shape {
        Shape::Bell => 0xdf1,
        Shape::Cusp => 0xdf2,
        Shape::LinearCubic => 0xdf3,
    };
    let (pv, n) = gof::parametric_bootstrap(g.statistic, resamples, |i| {
        let mut rng = crate::noise::Noise::new(gof::seed(part, i));
        let sim: Vec<(f64, f64)> = ruptures
            .iter()
            .map(|&(_, r)| {
                let e = -(1.0 - rng.uniform()).ln();
                (sample(shape, r, x, k0, barrier, kt, e), r)
            })
            .collect();
        let (theta, _) = model(shape, &sim, kt, None).maximum_from(&fit.theta)?;
        let (xs, ks, bs) = si(shape, &theta, kt);
        Some(gof::ks_statistic(&pit(shape, &sim, xs, ks, bs, kt)))
    });
    g.bootstrapped(pv, n)
}

/// One model of the spectrum; DHS starts from `bell` (Bell's log-parameters) when given.
pub fn fit_model(
    shape: Shape,
    ruptures: &[(f64, f64)],
    opts: &Options,
    bell: Option<&[f64]>,
) -> ModelResult {
    let k = shape.parameters().len();
    if let Some(r) = too_few(ruptures.len(), k, "ruptures") {
        return r;
    }
    let kt = opts.kt_pn_nm() * 1e-21;
    let m = model(shape, ruptures, kt, bell);
    let with_gof = |r: ModelResult| {
        super::with_gof(r, |f| goodness(shape, ruptures, f, kt, opts.gof_bootstrap))
    };
    if opts.bootstrap == 0 {
        return with_gof(m.fit());
    }
    with_gof(super::bootstrap_fit(&m, opts.bootstrap, |i| {
        let idx = super::resample_indices(ruptures.len(), 0xdf5 + i as u64);
        let data: Vec<(f64, f64)> = idx.iter().map(|&j| ruptures[j]).collect();
        let b = if shape == Shape::Bell {
            None
        } else {
            model(Shape::Bell, &data, kt, None).maximum().map(|p| p.0)
        };
        let best = model(shape, &data, kt, b.as_deref()).maximum().map(|p| p.0);
        best
    }))
}

/// All three fits, `best`, and the classic view, over (force N, rate N/s)
/// ruptures already checked (rates and forces positive and finite).
pub fn fit(ruptures: &[(f64, f64)], opts: &Options) -> DfsReport {
    let kt = opts.kt_pn_nm() * 1e-21;
    let bell = fit_model(Shape::Bell, ruptures, opts, None);
    let bell_theta = bell.fit().map(|f| f.theta.clone());
    let (dhs_cusp, dhs_linear_cubic) = rayon::join(
        || fit_model(Shape::Cusp, ruptures, opts, bell_theta.as_deref()),
        || fit_model(Shape::LinearCubic, ruptures, opts, bell_theta.as_deref()),
    );
    let best = super::best(&[
        ("bell", &bell),
        ("dhs_cusp", &dhs_cusp),
        ("dhs_linear_cubic", &dhs_linear_cubic),
    ]);
    let (classic, classic_left_out) = match classic(ruptures, kt) {
        Ok(c) => (Some(c), None),
        Err(e) => (None, Some(e)),
    };
    DfsReport {
        n: ruptures.len(),
        bell,
        dhs_cusp,
        dhs_linear_cubic,
        best,
        classic,
        classic_left_out,
        ruptures: ruptures.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KT: f64 = 1.380_649e-23 * 298.15;

    /// Composite Gauss-Legendre (5 points) of k(f)/r over [0, F].
    fn quadrature(shape: Shape, f: f64, r: f64, x: f64, k0: f64, dg: f64) -> f64 {
        let nodes = [
            (0.0, 128.0 / 225.0),
            (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
            (0.906_179_845_938_664, 0.236_926_885_056_189_1),
        ];
        let m = 400;
        let h = f / m as f64;
        let mut s = 0.0;
        for i in 0..m {
            let c = (i as f64 + 0.5) * h;
            for (z, w) in nodes {
                let ff = c + 0.5 * h * z;
                s += 0.5 * h * w * log_rate(shape, ff, x, k0, dg, KT).exp() / r;
            }
        }
        s
    }

    #[test]
    fn survival_closed_form_equals_quadrature_of_the_rate() {
        let (x, k0, dg, r) = (0.8e-9, 0.3, 15.0 * KT, 2e-10);
        for shape in Shape::ALL {
            for f in [5e-12, 20e-12, 45e-12] {
                let closed = integrated_hazard(shape, f, r, x, k0, dg, KT);
                let quad = quadrature(shape, f, r, x, k0, dg);
                assert!(
                    (closed / quad - 1.0).abs() < 1e-10,
                    "{shape:?} F {f}: {closed} vs {quad}"
                );
            }
        }
    }

    #[test]
    fn density_integrates_to_one_below_the_critical_force() {
        // p = k/r S: the integral to F is 1 - S(F); with a high barrier the
        // mass past F_c is negligible.
        let (x, k0, dg, r) = (0.8e-9, 0.3, 20.0 * KT, 2e-10);
        for shape in Shape::ALL {
            let fc = if shape == Shape::Bell {
                200e-12
            } else {
                dg / (shape.nu() * x)
            };
            let m = 20_000;
            let h = fc / m as f64;
            let total: f64 = (0..m)
                .map(|i| {
                    let f = (i as f64 + 0.5) * h;
                    h * log_density(shape, f, r, x, k0, dg, KT).exp()
                })
                .sum();
            assert!((total - 1.0).abs() < 1e-6, "{shape:?}: {total}");
        }
    }

    #[test]
    fn dhs_tends_to_bell_for_a_high_barrier_and_has_no_density_past_fc() {
        let (f, r, x, k0) = (30e-12, 1e-10, 0.5e-9, 0.1);
        let bell = log_density(Shape::Bell, f, r, x, k0, f64::INFINITY, KT);
        for shape in [Shape::Cusp, Shape::LinearCubic] {
            let far = log_density(shape, f, r, x, k0, 1e7 * KT, KT);
            assert!((far - bell).abs() < 1e-4, "{far} vs {bell}");
            let fc = 10.0 * KT / (shape.nu() * x);
            assert_eq!(
                log_density(shape, fc * 1.0001, r, x, k0, 10.0 * KT, KT),
                f64::NEG_INFINITY
            );
            assert!(log_density(shape, fc * 0.9, r, x, k0, 10.0 * KT, KT).is_finite());
        }
    }

    #[test]
    fn best_k0_is_where_the_likelihood_peaks_in_k0() {
        let data = [
            (10e-12, 1e-10),
            (14e-12, 3e-10),
            (8e-12, 5e-11),
            (20e-12, 1e-9),
        ];
        for shape in Shape::ALL {
            let (x, dg) = (0.7e-9, 12.0 * KT);
            let k = best_k0(shape, &data, x, dg, KT);
            let l = |k0: f64| log_likelihood(shape, &data, x, k0, dg, KT);
            assert!(l(k) > l(k * 1.01) && l(k) > l(k * 0.99));
        }
    }

    #[test]
    fn the_objective_sums_the_densities() {
        let data = [
            (10e-12, 1e-10),
            (14e-12, 3e-10),
            (8e-12, 5e-11),
            (20e-12, 1e-9),
        ];
        let sp = Spectrum::new(&data);
        for shape in Shape::ALL {
            let (x, k0, dg) = (0.7e-9, 0.2, 12.0 * KT);
            let a = sp.log_likelihood(shape, x, k0, dg, KT);
            let b = log_likelihood(shape, &data, x, k0, dg, KT);
            assert!((a - b).abs() < 1e-9 * b.abs(), "{shape:?}: {a} vs {b}");
        }
    }

    #[test]
    fn kde_mode_of_a_skewed_sample_sits_at_its_peak() {
        // Gumbel-like: many near 10, a tail to 20.
        let v: Vec<f64> = (1..200)
            .map(|i| {
                let u = i as f64 / 200.0;
                10.0 - (-u.ln()).ln()
            })
            .collect();
        let m = kde_mode(&v);
        // The Gumbel's mode is its location, 10.
        assert!((m - 10.0).abs() < 0.6, "{m}");
    }
}
