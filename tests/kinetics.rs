//! Kinetics from contact events, checked on synthetic event sets drawn by
//! inverse transform from each model with known parameters (loading rates
//! log-normal over about a decade, cycles without a bond, clamp lifetimes
//! below the detector's window dropped as the detector drops them):
//! the estimates' intervals cover the truth at their rate, the estimator's
//! maximum equals a direct maximisation of the same likelihood written
//! here independently (a test-local Nelder-Mead and golden-section search,
//! not the library's optimiser), AIC tells catch from slip, and bad input
//! is left out with its reason.

use bfp_force::kinetics::dfs::Shape;
use bfp_force::kinetics::{self, Event, ModelResult, Options};
use bfp_force::noise::Noise;

mod common;
use common::{fitted, golden_max};

const KT: f64 = 1.380_649e-23 * 298.15;
const PN: f64 = 1e-12;
const NM: f64 = 1e-9;

// ---------------------------------------------------------------- samplers

fn empty() -> Event {
    Event {
        bond: false,
        rupture_force: f64::NAN,
        loading_rate: f64::NAN,
        clamp_force: f64::NAN,
        lifetime: f64::NAN,
        contact_duration: 0.5,
        contact_radius: 0.75e-6,
        min_lifetime: 0.02,
    }
}

/// Loading rate: log-normal around `r0` (N/s), sd of ln r 0.6 (a decade
/// holds +-1.9 sd).
fn rate(rng: &mut Noise, r0: f64) -> f64 {
    r0 * (0.6 * rng.gaussian()).exp()
}

/// A DHS (nu < 1) or Bell (nu = 1) rupture by inverse transform: S(F) = u
/// with int_0^F k/r = k0 kT/(x r) (e^G - 1), G = beta dG (1 - (1 - nu F x/dG)^(1/nu)).
fn rupture(rng: &mut Noise, nu: f64, x: f64, k0: f64, dg: f64, r: f64) -> f64 {
    loop {
        let u = rng.uniform();
        let g = (1.0 + (-u.ln()) * x * r / (k0 * KT)).ln();
        if nu == 1.0 {
            return g * KT / x;
        }
        let bdg = dg / KT;
        if g < bdg {
            return dg / (nu * x) * (1.0 - (1.0 - g / bdg).powf(nu));
        }
    }
}

/// `n` ramp ruptures (and a third as many cycles without a bond).
fn dfs_events(seed: u64, n: usize, nu: f64, x: f64, k0: f64, dg: f64) -> Vec<Event> {
    let mut rng = Noise::new(seed);
    let mut out = Vec::new();
    for i in 0..n {
        let r = rate(&mut rng, 300.0 * PN);
        out.push(Event {
            bond: true,
            rupture_force: rupture(&mut rng, nu, x, k0, dg, r),
            loading_rate: r,
            ..empty()
        });
        if i % 3 == 0 {
            out.push(empty());
        }
    }
    out
}

fn slip_rate(f: f64, k0: f64, x: f64) -> f64 {
    k0 * (f * x / KT).exp()
}

fn catch_rate(f: f64, p: [f64; 4]) -> f64 {
    p[0] * (-f * p[1] / KT).exp() + p[2] * (f * p[3] / KT).exp()
}

/// Clamp events at forces from 5 to 40 pN; lifetimes exponential at k(F),
/// those below `t_min` never seen (the detector calls them no clamp).
fn clamp_events(seed: u64, n: usize, t_min: f64, k: impl Fn(f64) -> f64) -> Vec<Event> {
    common::clamp_lifetimes(seed, n, t_min, (5.0, 35.0), k)
        .into_iter()
        .map(|l| Event {
            bond: true,
            rupture_force: l.force,
            loading_rate: 1000.0 * PN,
            clamp_force: l.force,
            lifetime: l.lifetime,
            min_lifetime: l.min_lifetime,
            ..empty()
        })
        .collect()
}

/// Adhesion cycles at the set durations (5 % jitter), contact radius
/// 0.75 um +-10 %: bond with P = 1 - exp(-A m_k (1 - exp(-k_off t))).
fn adhesion_events(seed: u64, n: usize, m_k: f64, k_off: f64) -> Vec<Event> {
    let mut rng = Noise::new(seed);
    let p = |a: f64, t: f64| 1.0 - (-a * m_k * (1.0 - (-k_off * t).exp())).exp();
    common::adhesion_cycles(&mut rng, n, Some(0.05), p)
        .into_iter()
        .map(|c| Event {
            bond: c.bond,
            contact_duration: c.duration,
            contact_radius: c.radius,
            // A bond without rupture (the load taken off): no force.
            ..empty()
        })
        .collect()
}

// ---------------------------------------------------- independent optimiser

/// Textbook Nelder-Mead (Lagarias et al. coefficients), maximising.
fn nm(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], step: f64, iters: usize) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut s: Vec<(Vec<f64>, f64)> = vec![(x0.to_vec(), f(x0))];
    for i in 0..n {
        let mut p = x0.to_vec();
        p[i] += step;
        let v = f(&p);
        s.push((p, v));
    }
    let val = |v: f64| if v.is_nan() { f64::NEG_INFINITY } else { v };
    for _ in 0..iters {
        s.sort_by(|a, b| val(b.1).total_cmp(&val(a.1)));
        let c: Vec<f64> = (0..n)
            .map(|j| s[..n].iter().map(|p| p.0[j]).sum::<f64>() / n as f64)
            .collect();
        let at = |t: f64| -> Vec<f64> { (0..n).map(|j| c[j] + t * (s[n].0[j] - c[j])).collect() };
        let xr = at(-1.0);
        let fr = val(f(&xr));
        if fr > val(s[0].1) {
            let xe = at(-2.0);
            let fe = val(f(&xe));
            s[n] = if fe > fr { (xe, fe) } else { (xr, fr) };
        } else if fr > val(s[n - 1].1) {
            s[n] = (xr, fr);
        } else {
            let xc = if fr > val(s[n].1) { at(-0.5) } else { at(0.5) };
            let fc = val(f(&xc));
            if fc > val(s[n].1).max(fr) {
                s[n] = (xc, fc);
            } else {
                let best = s[0].0.clone();
                for p in s.iter_mut().skip(1) {
                    p.0 = (0..n).map(|j| best[j] + 0.5 * (p.0[j] - best[j])).collect();
                    p.1 = val(f(&p.0));
                }
            }
        }
    }
    s.sort_by(|a, b| val(b.1).total_cmp(&val(a.1)));
    s.swap_remove(0)
}

/// The best of a coarse grid, then Nelder-Mead restarted until it stops
/// improving.
fn direct_max(f: &dyn Fn(&[f64]) -> f64, grid: &[Vec<f64>]) -> (Vec<f64>, f64) {
    let dims = grid.len();
    let mut best = (vec![0.0; dims], f64::NEG_INFINITY);
    let mut idx = vec![0usize; dims];
    loop {
        let p: Vec<f64> = (0..dims).map(|d| grid[d][idx[d]]).collect();
        let v = f(&p);
        if v > best.1 {
            best = (p, v);
        }
        let mut d = 0;
        while d < dims {
            idx[d] += 1;
            if idx[d] < grid[d].len() {
                break;
            }
            idx[d] = 0;
            d += 1;
        }
        if d == dims {
            break;
        }
    }
    for _ in 0..20 {
        let next = nm(f, &best.0, 0.3, 3000);
        let gain = next.1 - best.1;
        if next.1 > best.1 {
            best = next;
        }
        if gain < 1e-10 {
            break;
        }
    }
    best
}

fn lin(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

// ------------------------------------------- the likelihoods, written again

/// Rupture forces: ln p(F) = ln k(F) - ln r - int_0^F k/r (closed form as
/// in DHS 2006 Eq. 2, Bell for nu = 1).
fn dfs_lnl(nu: f64, data: &[(f64, f64)], x: f64, k0: f64, dg: f64) -> f64 {
    let mut s = 0.0;
    for &(f, r) in data {
        let (lnk, hazard) = if nu == 1.0 {
            let a = f * x / KT;
            (k0.ln() + a, k0 * KT / (x * r) * (a.exp() - 1.0))
        } else {
            let u = 1.0 - nu * f * x / dg;
            if u <= 0.0 {
                return f64::NEG_INFINITY;
            }
            let g = dg / KT * (1.0 - u.powf(1.0 / nu));
            (
                k0.ln() + (1.0 / nu - 1.0) * u.ln() + g,
                k0 * KT / (x * r) * (g.exp() - 1.0),
            )
        };
        s += lnk - r.ln() - hazard;
    }
    s
}

fn clamp_lnl(data: &[(f64, f64, f64)], k: impl Fn(f64) -> f64) -> f64 {
    data.iter()
        .map(|&(f, t, t0)| {
            let kf = k(f);
            kf.ln() - kf * (t - t0)
        })
        .sum()
}

fn adhesion_lnl(data: &[(bool, f64, f64)], m: f64, k: f64) -> f64 {
    data.iter()
        .map(|&(b, t, a)| {
            let n = a * m * (1.0 - (-k * t).exp());
            if b {
                (1.0 - (-n).exp()).ln()
            } else {
                -n
            }
        })
        .sum()
}

// ------------------------------------------------------------------ helpers

fn covers(fit: &kinetics::Fit, name: &str, truth: f64) -> bool {
    let e = fit.get(name).unwrap();
    let lo = e.ci95.0.unwrap_or(0.0);
    let hi = e.ci95.1.unwrap_or(f64::INFINITY);
    lo <= truth && truth <= hi
}

fn assert_covers(fit: &kinetics::Fit, truth: &[(&str, f64)]) {
    for &(name, t) in truth {
        let e = fit.get(name).unwrap();
        assert!(
            covers(fit, name, t),
            "{}: {name} = {:e} [{:?}, {:?}] does not hold the truth {t:e}",
            fit.model,
            e.value,
            e.ci95.0,
            e.ci95.1
        );
        assert!(e.ci95.0.unwrap() <= e.value && e.value <= e.ci95.1.unwrap_or(f64::INFINITY));
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

fn ruptures(events: &[Event]) -> Vec<(f64, f64)> {
    events
        .iter()
        .filter(|e| e.bond && e.rupture_force.is_finite() && e.clamp_force.is_nan())
        .map(|e| (e.rupture_force, e.loading_rate))
        .collect()
}

// -------------------------------------------------------------------- tests

#[test]
fn bell_estimate_equals_a_direct_maximisation_and_covers_the_truth() {
    let (x, k0) = (0.5 * NM, 0.1);
    let events = dfs_events(1, 300, 1.0, x, k0, f64::INFINITY);
    let report = kinetics::analyze(&events, &Options::default()).unwrap();
    let fit = fitted(&report.dfs.bell);
    assert_eq!(fit.n, 300);
    assert_covers(fit, &[("x_beta", x), ("k_off", k0)]);
    // Second method: k0 profiled out in closed form (d lnL/d k0 = 0 gives
    // k0 = n / sum (e^{F x/kT} - 1) kT/(x r)), golden section over ln x.
    let data = ruptures(&events);
    let k0_of = |x: f64| {
        data.len() as f64
            / data
                .iter()
                .map(|&(f, r)| ((f * x / KT).exp() - 1.0) * KT / (x * r))
                .sum::<f64>()
    };
    let prof = |lx: f64| {
        let x = lx.exp();
        dfs_lnl(1.0, &data, x, k0_of(x), f64::INFINITY)
    };
    let lx = golden_max(&prof, (0.01 * NM).ln(), (10.0 * NM).ln(), 1e-10);
    let (xd, kd) = (lx.exp(), k0_of(lx.exp()));
    assert!(
        close(fit.value("x_beta"), xd, 1e-4),
        "{} vs {xd}",
        fit.value("x_beta")
    );
    assert!(
        close(fit.value("k_off"), kd, 1e-3),
        "{} vs {kd}",
        fit.value("k_off")
    );
    assert!((fit.log_likelihood - prof(lx)).abs() < 1e-6);
    assert!((fit.aic - (4.0 - 2.0 * fit.log_likelihood)).abs() < 1e-9);
    // And the same by the test's Nelder-Mead over both.
    let f = |p: &[f64]| dfs_lnl(1.0, &data, p[0].exp() * NM, p[1].exp(), f64::INFINITY);
    let (p, v) = direct_max(&f, &[lin(-3.0, 2.0, 26), lin(-12.0, 3.0, 31)]);
    assert!(
        (v - fit.log_likelihood).abs() < 1e-6,
        "{v} vs {}",
        fit.log_likelihood
    );
    assert!(close(p[0].exp() * NM, fit.value("x_beta"), 1e-3));
    // The classic view's line: x from the slope of noisy modes over a
    // decade of rates, so only within a factor of two.
    let c = report.dfs.classic.as_ref().unwrap();
    assert!(c.bins.len() >= 3, "{:?}", c.bins);
    assert!(
        c.x_beta > 0.5 * x && c.x_beta < 2.0 * x,
        "classic x {:e}",
        c.x_beta
    );
}

#[test]
fn dhs_estimates_equal_a_direct_maximisation_and_cover_the_truth() {
    for (nu, name, seed) in [(0.5, "dhs_cusp", 3u64), (2.0 / 3.0, "dhs_linear_cubic", 4)] {
        let (x, k0, dg) = (0.6 * NM, 0.05, 12.0 * KT);
        let events = dfs_events(seed, 400, nu, x, k0, dg);
        let report = kinetics::analyze(&events, &Options::default()).unwrap();
        let fit = fitted(if nu == 0.5 {
            &report.dfs.dhs_cusp
        } else {
            &report.dfs.dhs_linear_cubic
        });
        assert_eq!(fit.model, name);
        assert_covers(fit, &[("x_beta", x), ("k_off", k0), ("barrier", dg)]);
        let data = ruptures(&events);
        let f = |p: &[f64]| dfs_lnl(nu, &data, p[0].exp() * NM, p[1].exp(), p[2].exp() * KT);
        let (p, v) = direct_max(
            &f,
            &[lin(-2.0, 1.5, 15), lin(-9.0, 1.0, 21), lin(1.0, 4.5, 15)],
        );
        assert!(
            (v - fit.log_likelihood).abs() < 1e-5,
            "{name}: direct {v} vs estimator {}",
            fit.log_likelihood
        );
        for (j, key, unit) in [(0, "x_beta", NM), (1, "k_off", 1.0), (2, "barrier", KT)] {
            let d = p[j].exp() * unit;
            assert!(
                close(fit.value(key), d, 1e-2),
                "{name} {key}: {} vs {d}",
                fit.value(key)
            );
        }
        // The wrong shape fits no better than the right one by much, and
        // Bell, which has no barrier, is worse: DHS data are curved in ln r.
        assert!(fit.aic < fitted(&report.dfs.bell).aic, "{name}");
    }
}

#[test]
fn bell_intervals_cover_the_truth_at_their_rate() {
    let (x, k0) = (0.5 * NM, 0.1);
    let (mut cx, mut ck) = (0, 0);
    let repeats = 100;
    for seed in 0..repeats {
        let events = dfs_events(1000 + seed, 200, 1.0, x, k0, f64::INFINITY);
        let data = ruptures(&events);
        let bell = kinetics::dfs::fit_model(Shape::Bell, &data, &Options::default(), None);
        let fit = fitted(&bell);
        cx += covers(fit, "x_beta", x) as usize;
        ck += covers(fit, "k_off", k0) as usize;
    }
    eprintln!("bell coverage over {repeats}: x_beta {cx}, k_off {ck}");
    // 95 % nominal; with 100 repeats, fewer than 88 is < 0.1 % likely.
    assert!(cx >= 88 && ck >= 88, "coverage x {cx}/100, k_off {ck}/100");
    assert!(cx < 100 || ck < 100, "intervals too wide to ever miss?");
}

#[test]
fn slip_and_adhesion_intervals_cover_the_truth_at_their_rate() {
    // 60 repeats each: nominal 57 of 60; fewer than 52 is < 0.5 % likely.
    let repeats = 60;
    let opts = Options::default();
    let (k0, xs) = (1.0, 0.3 * NM);
    let (mut ck, mut cx) = (0, 0);
    for seed in 0..repeats {
        let data: Vec<kinetics::clamp::Lifetime> =
            clamp_events(2000 + seed, 100, 0.02, |f| slip_rate(f, k0, xs))
                .iter()
                .map(|e| kinetics::clamp::Lifetime {
                    force: e.clamp_force,
                    lifetime: e.lifetime,
                    min_lifetime: e.min_lifetime,
                })
                .collect();
        // The slip model alone: the eight-parameter two-state fit of a
        // full clamp::fit would cost 60 times a second here.
        let r = kinetics::clamp::fit_one(kinetics::clamp::Bond::Slip, &data, &opts);
        let fit = fitted(&r);
        ck += covers(fit, "k_off", k0) as usize;
        cx += covers(fit, "x_beta", xs) as usize;
    }
    let (m_k, k_off) = (0.5e12, 1.0);
    let (mut cm, mut ca) = (0, 0);
    for seed in 0..repeats {
        let events = adhesion_events(3000 + seed, 300, m_k, k_off);
        let trials: Vec<kinetics::adhesion::Trial> = events
            .iter()
            .map(|e| kinetics::adhesion::Trial {
                bond: e.bond,
                contact_duration: e.contact_duration,
                contact_area: std::f64::consts::PI * e.contact_radius * e.contact_radius,
            })
            .collect();
        let r = kinetics::adhesion::fit(&trials, &opts);
        let fit = fitted(&r.fit);
        cm += covers(fit, "m_k", m_k) as usize;
        ca += covers(fit, "k_off", k_off) as usize;
    }
    eprintln!(
        "coverage over {repeats}: slip k_off {ck}, x_beta {cx}; adhesion m_k {cm}, k_off {ca}"
    );
    for (what, c) in [
        ("slip k_off", ck),
        ("slip x_beta", cx),
        ("adhesion m_k", cm),
        ("adhesion k_off", ca),
    ] {
        assert!(c >= 52, "{what}: {c}/{repeats}");
    }
    assert!([ck, cx, cm, ca].iter().any(|&c| c < repeats as usize));
}

#[test]
fn clamp_fits_equal_a_direct_maximisation_and_aic_tells_catch_from_slip() {
    let t_min = 0.02;
    // Slip.
    let (k0, xs) = (1.0, 0.3 * NM);
    let slip = clamp_events(5, 300, t_min, |f| slip_rate(f, k0, xs));
    let r = kinetics::analyze(&slip, &Options::default()).unwrap();
    assert_eq!(r.clamp.n, 300);
    assert_eq!(r.clamp.min_lifetime, serde_json::json!(0.02));
    assert_eq!(r.clamp.best, Some("slip"), "{:?}", r.clamp);
    let fit = fitted(&r.clamp.slip);
    assert_covers(fit, &[("k_off", k0), ("x_beta", xs)]);
    let data: Vec<(f64, f64, f64)> = slip
        .iter()
        .map(|e| (e.clamp_force, e.lifetime, t_min))
        .collect();
    let f = |p: &[f64]| clamp_lnl(&data, |ff| slip_rate(ff, p[0].exp(), p[1].exp() * NM));
    let (p, v) = direct_max(&f, &[lin(-4.0, 4.0, 17), lin(-4.0, 2.0, 13)]);
    assert!(
        (v - fit.log_likelihood).abs() < 1e-6,
        "{v} vs {}",
        fit.log_likelihood
    );
    assert!(close(p[0].exp(), fit.value("k_off"), 1e-3));
    assert!(close(p[1].exp() * NM, fit.value("x_beta"), 1e-3));
    // A wide window (0.2 s, most lifetimes at 40 pN shorter): the cut
    // likelihood still covers the truth, the plain exponential does not.
    let wide = clamp_events(15, 300, 0.2, |f| slip_rate(f, k0, xs));
    let r = kinetics::analyze(&wide, &Options::default()).unwrap();
    let fit = fitted(&r.clamp.slip);
    assert_covers(fit, &[("k_off", k0), ("x_beta", xs)]);
    let naive = |p: &[f64]| {
        wide.iter()
            .map(|e| {
                let k = slip_rate(e.clamp_force, p[0].exp(), p[1].exp() * NM);
                k.ln() - k * e.lifetime
            })
            .sum::<f64>()
    };
    let (q, _) = direct_max(&naive, &[lin(-4.0, 4.0, 17), lin(-6.0, 2.0, 17)]);
    let x_naive = q[1].exp() * NM;
    assert!(
        x_naive < 0.7 * xs && !covers(fit, "x_beta", x_naive),
        "ignoring the window: x {x_naive:e}"
    );

    // Catch-slip.
    let truth = [20.0, 0.6 * NM, 0.05, 0.4 * NM];
    let catch = clamp_events(6, 400, t_min, |f| catch_rate(f, truth));
    let r = kinetics::analyze(&catch, &Options::default()).unwrap();
    assert_eq!(r.clamp.best, Some("catch_slip"));
    let fit = fitted(&r.clamp.catch_slip);
    assert_covers(
        fit,
        &[
            ("k_catch", truth[0]),
            ("x_catch", truth[1]),
            ("k_slip", truth[2]),
            ("x_slip", truth[3]),
        ],
    );
    let data: Vec<(f64, f64, f64)> = catch
        .iter()
        .map(|e| (e.clamp_force, e.lifetime, t_min))
        .collect();
    let f = |p: &[f64]| {
        clamp_lnl(&data, |ff| {
            catch_rate(
                ff,
                [p[0].exp(), p[1].exp() * NM, p[2].exp(), p[3].exp() * NM],
            )
        })
    };
    let (p, v) = direct_max(
        &f,
        &[
            lin(-1.0, 5.0, 7),
            lin(-3.0, 1.5, 7),
            lin(-6.0, 1.0, 8),
            lin(-3.0, 1.5, 7),
        ],
    );
    assert!(
        (v - fit.log_likelihood).abs() < 1e-5,
        "{v} vs {}",
        fit.log_likelihood
    );
    for (j, key, unit) in [
        (0, "k_catch", 1.0),
        (1, "x_catch", NM),
        (2, "k_slip", 1.0),
        (3, "x_slip", NM),
    ] {
        assert!(close(p[j].exp() * unit, fit.value(key), 1e-2), "{key}");
    }
    // Bins: the catch shows as lifetimes that rise, then fall, with force.
    let bins = &r.clamp.bins;
    assert!(bins.len() >= 3);
    for b in bins {
        let tau = 1.0 / catch_rate(b.force, truth);
        assert!(b.lifetime_ci95[0] < b.lifetime_mean && b.lifetime_mean < b.lifetime_ci95[1]);
        // Each bin spans a range of forces: only a loose check.
        assert!(
            b.lifetime_mean / tau > 0.4 && b.lifetime_mean / tau < 2.5,
            "{b:?} vs {tau}"
        );
    }
}

#[test]
fn adhesion_fit_equals_a_direct_maximisation_and_covers_the_truth() {
    let (m_k, k_off) = (0.5e12, 1.0);
    let events = adhesion_events(7, 600, m_k, k_off);
    let r = kinetics::analyze(&events, &Options::default()).unwrap();
    assert_eq!(r.adhesion.n, 600);
    assert_eq!(r.adhesion.bins.len(), 6);
    let fit = fitted(&r.adhesion.fit);
    assert_covers(fit, &[("m_k", m_k), ("k_off", k_off)]);
    let data: Vec<(bool, f64, f64)> = events
        .iter()
        .map(|e| {
            (
                e.bond,
                e.contact_duration,
                std::f64::consts::PI * e.contact_radius * e.contact_radius,
            )
        })
        .collect();
    let f = |p: &[f64]| adhesion_lnl(&data, p[0].exp() * 1e12, p[1].exp());
    let (p, v) = direct_max(&f, &[lin(-5.0, 3.0, 33), lin(-4.0, 4.0, 33)]);
    assert!(
        (v - fit.log_likelihood).abs() < 1e-6,
        "{v} vs {}",
        fit.log_likelihood
    );
    assert!(close(p[0].exp() * 1e12, fit.value("m_k"), 1e-3));
    assert!(close(p[1].exp(), fit.value("k_off"), 1e-3));
    // Bins: frequency within Wilson, rising with contact time.
    let f: Vec<f64> = r.adhesion.bins.iter().map(|b| b.frequency).collect();
    assert!(f[0] < f[5], "{f:?}");
    for b in &r.adhesion.bins {
        assert!(b.ci95[0] <= b.frequency && b.frequency <= b.ci95[1]);
    }
}

#[test]
fn pooled_events_go_to_their_parts_and_bad_ones_are_left_out_with_the_reason() {
    let mut events = dfs_events(8, 30, 1.0, 0.5 * NM, 0.1, f64::INFINITY);
    events.extend(clamp_events(9, 20, 0.02, |f| slip_rate(f, 1.0, 0.3 * NM)));
    let n_good = events.len();
    // A negative and a NaN loading rate; a lifetime without a clamp force;
    // a clamp lifetime below the window; a cycle without a contact radius.
    let bad_rate = Event {
        bond: true,
        rupture_force: 20.0 * PN,
        loading_rate: -300.0 * PN,
        ..empty()
    };
    events.push(bad_rate.clone());
    events.push(Event {
        loading_rate: f64::NAN,
        ..bad_rate
    });
    events.push(Event {
        bond: true,
        lifetime: 0.5,
        ..empty()
    });
    events.push(Event {
        bond: true,
        clamp_force: 10.0 * PN,
        rupture_force: 10.0 * PN,
        lifetime: 0.01,
        ..empty()
    });
    events.push(Event {
        contact_radius: f64::NAN,
        ..empty()
    });
    let r = kinetics::analyze(&events, &Options::default()).unwrap();
    assert_eq!(r.events, n_good + 5);
    assert_eq!(r.dfs.n, 30);
    assert_eq!(r.clamp.n, 20);
    let reasons: Vec<(usize, &str, &str)> = r
        .excluded
        .iter()
        .map(|x| (x.event, x.part, x.reason.as_str()))
        .collect();
    assert_eq!(reasons.len(), 5, "{reasons:?}");
    assert!(
        reasons[0].0 == n_good && reasons[0].1 == "dfs" && reasons[0].2.contains("loading rate -3"),
        "{reasons:?}"
    );
    assert!(reasons[1].1 == "dfs" && reasons[1].2.contains("NaN"));
    assert!(reasons[2].1 == "clamp" && reasons[2].2.contains("without a clamp force"));
    assert!(reasons[3].1 == "clamp" && reasons[3].2.contains("below the observable window"));
    assert!(reasons[4].1 == "adhesion" && reasons[4].2.contains("contact radius"));
    // 20 clamps: slip (2 parameters) is fitted, catch-slip needs 12 and has them.
    assert!(r.clamp.slip.fit().is_some() && r.clamp.catch_slip.fit().is_some());
    // Too few for a model: left out with the reason, not fitted.
    let few = dfs_events(10, 5, 1.0, 0.5 * NM, 0.1, f64::INFINITY);
    let r = kinetics::analyze(&few, &Options::default()).unwrap();
    match &r.dfs.bell {
        ModelResult::LeftOut { reason } => assert!(
            reason.contains("needs at least 6 ruptures") && reason.contains("has 5"),
            "{reason}"
        ),
        other => panic!("{other:?}"),
    }
    assert!(r.dfs.best.is_none());
    let json = serde_json::to_value(&r).unwrap();
    assert!(json["dfs"]["dhs_cusp"]["left_out"]
        .as_str()
        .unwrap()
        .contains("has 5"));
    assert!(json["clamp"]["slip"]["left_out"].is_string());
    // Every cycle without a bond: no adhesion fit, said why.
    let none: Vec<Event> = (0..20).map(|_| empty()).collect();
    let r = kinetics::analyze(&none, &Options::default()).unwrap();
    assert!(
        matches!(&r.adhesion.fit, ModelResult::LeftOut { reason } if reason.contains("0 of 20"))
    );
    // No events at all, a bad temperature: errors.
    assert_eq!(
        kinetics::analyze(&[], &Options::default()),
        Err(kinetics::KineticsError::NoEvents)
    );
    let hot = Options {
        temperature: -1.0,
        ..Options::default()
    };
    assert!(kinetics::analyze(&none, &hot).is_err());
}

#[test]
fn json_keys_are_the_ones_scripts_rely_on() {
    let mut events = dfs_events(11, 60, 1.0, 0.5 * NM, 0.1, f64::INFINITY);
    events.extend(clamp_events(12, 60, 0.02, |f| slip_rate(f, 1.0, 0.3 * NM)));
    let r = kinetics::analyze(&events, &Options::default()).unwrap();
    let j = serde_json::to_value(&r).unwrap();
    assert_eq!(j["temperature"], 298.15);
    for m in ["bell", "dhs_cusp", "dhs_linear_cubic"] {
        let o = &j["dfs"][m];
        for k in [
            "x_beta",
            "x_beta_ci95",
            "k_off",
            "k_off_ci95",
            "log_likelihood",
            "aic",
        ] {
            assert!(!o[k].is_null(), "dfs.{m}.{k}: {o}");
        }
        assert_eq!(o["interval"], "profile_likelihood");
    }
    assert!(!j["dfs"]["dhs_cusp"]["barrier"].is_null());
    assert!(j["dfs"]["best"].is_string());
    assert!(j["dfs"]["classic"]["bins"].is_array());
    for k in ["k_off", "x_beta"] {
        assert!(!j["clamp"]["slip"][k].is_null());
    }
    for k in ["k_catch", "x_catch", "k_slip", "x_slip"] {
        assert!(!j["clamp"]["catch_slip"][format!("{k}_ci95")].is_null());
    }
    let b = &j["clamp"]["bins"][0];
    for k in ["force", "n", "lifetime_mean", "lifetime_ci95"] {
        assert!(!b[k].is_null(), "{b}");
    }
    assert_eq!(j["clamp"]["min_lifetime"], 0.02);
    assert!(j["adhesion"]["bins"][0]["ci95"].is_array());
    assert!(j["adhesion"]["fit"].is_object());
}

#[test]
fn bootstrap_intervals_agree_with_the_profile_ones_and_do_not_depend_on_threads() {
    let (x, k0) = (0.5 * NM, 0.1);
    let events = dfs_events(13, 200, 1.0, x, k0, f64::INFINITY);
    let data = ruptures(&events);
    let fit = |o: &Options| kinetics::dfs::fit_model(Shape::Bell, &data, o, None);
    let profile = fit(&Options::default());
    let boot = Options {
        bootstrap: 200,
        ..Options::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| fit(&boot));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let b = two.install(|| fit(&boot));
    assert_eq!(a, b);
    let (p, q) = (fitted(&profile), fitted(&a));
    assert_eq!(
        q.interval,
        kinetics::IntervalMethod::Bootstrap { resamples: 200 }
    );
    for name in ["x_beta", "k_off"] {
        let (pp, qq) = (p.get(name).unwrap(), q.get(name).unwrap());
        assert_eq!(pp.value, qq.value);
        // Two methods, one answer: interval ends within a third of the
        // profile interval's width.
        let w = pp.ci95.1.unwrap() - pp.ci95.0.unwrap();
        assert!(
            (pp.ci95.0.unwrap() - qq.ci95.0.unwrap()).abs() < w / 3.0,
            "{name} {pp:?} {qq:?}"
        );
        assert!(
            (pp.ci95.1.unwrap() - qq.ci95.1.unwrap()).abs() < w / 3.0,
            "{name} {pp:?} {qq:?}"
        );
    }
}
