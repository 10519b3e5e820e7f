//! The two-state catch bond, checked against computations written here
//! independently of `kinetics::two_state`: lifetimes drawn exactly from
//! the continuous-time Markov chain (Gillespie, seeded), its survival by
//! RK4 integration of the master equation and by Monte Carlo, the
//! zero-force mean lifetime from the first-passage equations, the one-state
//! limit against the plain exponential; and the fit: it recovers known
//! parameters, AIC picks it on its own data and not on a slip bond's.

use bfp_force::kinetics::clamp::{self, Lifetime};
use bfp_force::kinetics::{two_state, Options};
use bfp_force::noise::Noise;

mod common;
use common::fitted;

const KT: f64 = 1.380_649e-23 * 298.15;
const PN: f64 = 1e-12;
const NM: f64 = 1e-9;

/// A catch bond: a weak state 1 (fast dissociation) that force drives into
/// a strong state 2; its mean lifetime peaks near 12 pN.
/// [k10, x10, k20, x20, k12, x12, k21, x21], SI.
const TRUTH: [f64; 8] = [10.0, 0.5 * NM, 0.2, 0.8 * NM, 0.5, 1.5 * NM, 2.0, 1.0 * NM];

/// (out of 1, out of 2, 1 -> 2, 2 -> 1) at force f, written out here.
fn chain(p: &[f64], f: f64) -> [f64; 4] {
    [
        p[0] * (f * p[1] / KT).exp(),
        p[2] * (f * p[3] / KT).exp(),
        p[4] * (f * p[5] / KT).exp(),
        p[6] * (-f * p[7] / KT).exp(),
    ]
}

/// One lifetime by Gillespie: the start state from the zero-force
/// equilibrium, then exponential waits and jumps until dissociation.
fn draw(rng: &mut Noise, p: &[f64], f: f64) -> f64 {
    let [k1, k2, a12, a21] = chain(p, f);
    let mut one = rng.uniform() < p[6] / (p[4] + p[6]);
    let mut t = 0.0;
    loop {
        let (out, jump) = if one { (k1, a12) } else { (k2, a21) };
        t += -rng.uniform().ln() / (out + jump);
        if rng.uniform() * (out + jump) < out {
            return t;
        }
        one = !one;
    }
}

/// `per_force` lifetimes >= t_min at each force (shorter ones are never
/// seen, as the detector never sees them).
fn events(seed: u64, p: &[f64], forces: &[f64], per_force: usize, t_min: f64) -> Vec<Lifetime> {
    let mut rng = Noise::new(seed);
    let mut out = Vec::new();
    for &f in forces {
        let mut n = 0;
        while n < per_force {
            let t = draw(&mut rng, p, f);
            if t >= t_min {
                out.push(Lifetime {
                    force: f,
                    lifetime: t,
                    min_lifetime: t_min,
                });
                n += 1;
            }
        }
    }
    out
}

const FORCES: [f64; 7] = [
    0.0,
    4.0 * PN,
    8.0 * PN,
    12.0 * PN,
    16.0 * PN,
    20.0 * PN,
    25.0 * PN,
];

/// The occupation (p1, p2) at t by RK4 on dp/dt = p M, small steps.
fn master_equation(p: &[f64], f: f64, t: f64) -> [f64; 2] {
    let [k1, k2, a12, a21] = chain(p, f);
    let d = |q: [f64; 2]| {
        [
            -(k1 + a12) * q[0] + a21 * q[1],
            a12 * q[0] - (k2 + a21) * q[1],
        ]
    };
    let pi1 = p[6] / (p[4] + p[6]);
    let mut q = [pi1, 1.0 - pi1];
    let steps = 20_000;
    let h = t / steps as f64;
    for _ in 0..steps {
        let a = d(q);
        let b = d([q[0] + 0.5 * h * a[0], q[1] + 0.5 * h * a[1]]);
        let c = d([q[0] + 0.5 * h * b[0], q[1] + 0.5 * h * b[1]]);
        let e = d([q[0] + h * c[0], q[1] + h * c[1]]);
        for i in 0..2 {
            q[i] += h / 6.0 * (a[i] + 2.0 * b[i] + 2.0 * c[i] + e[i]);
        }
    }
    q
}

#[test]
fn survival_and_density_equal_the_master_equation_and_a_monte_carlo() {
    for &f in &[0.0, 12.0 * PN, 25.0 * PN] {
        for &t in &[0.01, 0.1, 0.5, 2.0] {
            let q = master_equation(&TRUTH, f, t);
            let s = two_state::survival(f, &TRUTH, KT, t);
            assert!(
                (s - (q[0] + q[1])).abs() < 1e-9 + 1e-7 * s,
                "F {f:e} t {t}: {s} vs {}",
                q[0] + q[1]
            );
            // The density is the flux out of the bound states.
            let [k1, k2, ..] = chain(&TRUTH, f);
            let dens = q[0] * k1 + q[1] * k2;
            let ln = two_state::ln_density(f, &TRUTH, KT, t);
            assert!(
                (ln.exp() - dens).abs() < 1e-9 + 1e-6 * dens,
                "{} vs {dens}",
                ln.exp()
            );
        }
        // Monte Carlo: the fraction of 20000 chains still bound, within
        // 4.5 binomial standard deviations.
        let mut rng = Noise::new(11);
        let n = 20_000;
        let draws: Vec<f64> = (0..n).map(|_| draw(&mut rng, &TRUTH, f)).collect();
        for &t in &[0.02, 0.2, 1.0] {
            let frac = draws.iter().filter(|&&d| d > t).count() as f64 / n as f64;
            let s = two_state::survival(f, &TRUTH, KT, t);
            let sd = (s * (1.0 - s) / n as f64).sqrt();
            assert!(
                (frac - s).abs() < 4.5 * sd + 1e-4,
                "F {f:e} t {t}: MC {frac} vs {s}"
            );
        }
    }
}

#[test]
fn mean_lifetime_equals_the_first_passage_closed_form_and_the_survival_integral() {
    // Zero force: T1 = (1 + k12 T2) / (k10 + k12), T2 = (1 + k21 T1) /
    // (k20 + k21), solved by hand; started in equilibrium.
    let [k10, k20, k12, k21] = [TRUTH[0], TRUTH[2], TRUTH[4], TRUTH[6]];
    let (a, b) = (k10 + k12, k20 + k21);
    let t1 = (b + k12) / (a * b - k12 * k21);
    let t2 = (1.0 + k21 * t1) / b;
    let pi1 = k21 / (k12 + k21);
    let closed = pi1 * t1 + (1.0 - pi1) * t2;
    let m = two_state::mean_lifetime(0.0, &TRUTH, KT);
    assert!((m - closed).abs() < 1e-12 * closed, "{m} vs {closed}");
    // At a force: the mean is the integral of the survival (Simpson on
    // t = u / (1 - u), u in [0, 1)).
    for &f in &[8.0 * PN, 20.0 * PN] {
        let n = 20_000;
        let g = |u: f64| {
            let t = u / (1.0 - u);
            two_state::survival(f, &TRUTH, KT, t) / ((1.0 - u) * (1.0 - u))
        };
        let h = (1.0 - 1e-9) / n as f64;
        let mut sum = g(0.0) + g(h * n as f64);
        for i in 1..n {
            sum += g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let integral = sum * h / 3.0;
        let m = two_state::mean_lifetime(f, &TRUTH, KT);
        assert!(
            (m - integral).abs() < 1e-6 * m,
            "F {f:e}: {m} vs {integral}"
        );
    }
}

#[test]
fn without_transitions_it_is_the_slip_bond() {
    // k12 = 0: every bond starts in state 1 and stays; the lifetime is
    // exponential with rate k10 e^{F x10 / kT}.
    let p = [3.0, 0.7 * NM, 0.1, 0.2 * NM, 0.0, 1.0 * NM, 1.0, 1.0 * NM];
    for &f in &[0.0, 10.0 * PN, 30.0 * PN] {
        let k = 3.0 * (f * 0.7 * NM / KT).exp();
        for &t in &[0.0, 0.05, 0.3, 1.5] {
            let s = two_state::survival(f, &p, KT, t);
            assert!((s - (-k * t).exp()).abs() < 1e-12, "{s}");
            let ln = two_state::ln_density(f, &p, KT, t);
            assert!((ln - (k.ln() - k * t)).abs() < 1e-9, "{ln}");
        }
    }
    // And the windowed log-likelihood is the slip bond's.
    let data = [
        Lifetime {
            force: 10.0 * PN,
            lifetime: 0.3,
            min_lifetime: 0.02,
        },
        Lifetime {
            force: 0.0,
            lifetime: 0.9,
            min_lifetime: 0.0,
        },
    ];
    let k = |f: f64| 3.0 * (f * 0.7 * NM / KT).exp();
    let want = k(10.0 * PN).ln() - k(10.0 * PN) * 0.28 + k(0.0).ln() - k(0.0) * 0.9;
    let got = two_state::log_likelihood(&data, &p, KT);
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
}

#[test]
fn fit_recovers_a_two_state_bond_and_aic_picks_it() {
    let data = events(25, &TRUTH, &FORCES, 80, 0.005);
    let start = std::time::Instant::now();
    let r = clamp::fit(&data, &Options::default());
    eprintln!("clamp fit of {} events: {:?}", data.len(), start.elapsed());
    assert_eq!(r.best, Some("two_state"));
    let f = fitted(&r.two_state);
    eprintln!("{:?}", f.parameters);
    assert!(f.at_bound.is_empty(), "{:?}", f.at_bound);
    // The fit's labelling convention: state 1 dissociates faster.
    assert!(f.value("k10") >= f.value("k20"));
    // Wald intervals are approximate at a few hundred events: the truth
    // within 1.5 times each interval's half-width, in the fitted
    // coordinates (ln k, atanh(x / 5 nm)), where they are symmetric.
    for (j, e) in f.parameters.iter().enumerate() {
        let g = |v: f64| {
            if j % 2 == 0 {
                v.ln()
            } else {
                (v / 5e-9).atanh()
            }
        };
        let (lo, hi) = (g(e.ci95.0.expect("bounded")), g(e.ci95.1.expect("bounded")));
        let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        assert!(
            (g(TRUTH[j]) - mid).abs() <= 1.5 * half,
            "{}: {} [{:e}, {:e}] vs {:e}",
            e.name,
            e.value,
            e.ci95.0.unwrap(),
            e.ci95.1.unwrap(),
            TRUTH[j]
        );
    }
    // The fit's likelihood is at least the truth's (a maximum).
    assert!(f.log_likelihood >= two_state::log_likelihood(&data, &TRUTH, KT) - 1e-6);
    // Goodness of fit: the two-state model describes its own data; the
    // slip bond, whose lifetime only falls with force, does not.
    let (g2, gs) = (
        f.gof.as_ref().unwrap(),
        fitted(&r.slip).gof.as_ref().unwrap(),
    );
    eprintln!("gof two_state {g2:?}, slip {gs:?}");
    assert!(g2.p_value > 0.05, "{g2:?}");
    assert!(gs.p_value < 1e-4, "{gs:?}");
    // Its PIT, written here from the master equation: 1 - S(t)/S(t_min).
    let u: Vec<f64> = data
        .iter()
        .map(|d| {
            let s = |t: f64| {
                let [a, b] = master_equation(&two_state::si(&f.theta), d.force, t);
                a + b
            };
            1.0 - s(d.lifetime) / s(d.min_lifetime)
        })
        .collect();
    // Counted here in quarters of [0, 1] at each of the seven forces (80
    // lifetimes each: 20 expected a quarter).
    let mut x2 = 0.0;
    for &force in &FORCES {
        let mut q = [0.0f64; 4];
        for (d, u) in data.iter().zip(&u) {
            if d.force == force {
                q[((u * 4.0) as usize).min(3)] += 1.0;
            }
        }
        x2 += q.iter().map(|o| (o - 20.0).powi(2) / 20.0).sum::<f64>();
    }
    assert!((x2 - g2.statistic).abs() < 1e-9, "{x2} vs {}", g2.statistic);
    assert_eq!(g2.dof, Some(7 * 3 - 8));
    // The bootstrap's p-value: refitted sets of the same design.
    let b = two_state::goodness(&data, f, KT, 19);
    assert_eq!(b.resamples, Some(19), "{b:?}");
    assert!(b.method.ends_with("_bootstrap") && b.statistic == g2.statistic);
    assert!(b.p_value > 0.05 && b.p_value <= 1.0, "{b:?}");
}

#[test]
fn wald_intervals_cover_the_truth_over_repeats() {
    // 20 data sets of 560 lifetimes. Wald intervals are approximate at
    // this size: measured 148 of 160 (92.5 %) over all eight parameters,
    // the worst 16 of 20 (k20, the slow state's rate). Checked: all
    // parameters together at least 90 %, each at least 15 of 20 (for one
    // parameter at a true 95 %, 14 or fewer is < 0.3 % likely), and not
    // every interval holding (too wide to miss would pass the rest).
    let repeats = 20;
    let mut held = [0usize; 8];
    for seed in 0..repeats {
        let data = events(500 + seed, &TRUTH, &FORCES, 80, 0.005);
        let r = two_state::fit(&data, KT);
        let f = fitted(&r);
        for (j, e) in f.parameters.iter().enumerate() {
            let inside = e.ci95.0.is_none_or(|lo| lo <= TRUTH[j])
                && e.ci95.1.is_none_or(|hi| TRUTH[j] <= hi);
            held[j] += inside as usize;
        }
    }
    eprintln!("two_state Wald coverage over {repeats}: {held:?}");
    assert!(held.iter().all(|&h| h >= 15), "{held:?}");
    assert!(held.iter().sum::<usize>() >= 144, "{held:?}");
    assert!(held.iter().any(|&h| h < repeats as usize), "{held:?}");
}

#[test]
fn aic_does_not_pick_two_states_on_a_slip_bond() {
    // The slip bond as a chain without transitions: k12 = 0.
    let slip = [5.0, 0.6 * NM, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let data = events(7, &slip, &FORCES, 60, 0.005);
    let r = clamp::fit(&data, &Options::default());
    assert_eq!(r.best, Some("slip"), "{:?}", r.two_state);
    // Two states add nothing a slip bond does not explain: at most the
    // few units of lnL six extra parameters buy on noise.
    let (s, t) = (fitted(&r.slip), fitted(&r.two_state));
    assert!(t.log_likelihood >= s.log_likelihood - 1e-3);
    assert!(t.log_likelihood - s.log_likelihood < 10.0);
}

#[test]
fn swapping_the_states_labels_leaves_the_likelihood_and_the_mean_lifetime() {
    // The chain with 1 and 2 renamed (1 -> 2 at k12 e^{F x12} becomes
    // 2 -> 1 at k21' e^{-F x21'} with k21' = k12, x21' = -x12) is the same
    // chain: the likelihood cannot tell them apart, which is why the fit
    // names the states by convention.
    let data = events(3, &TRUTH, &FORCES, 10, 0.005);
    let t = TRUTH;
    let swapped = [t[2], t[3], t[0], t[1], t[6], -t[7], t[4], -t[5]];
    let (a, b) = (
        two_state::log_likelihood(&data, &t, KT),
        two_state::log_likelihood(&data, &swapped, KT),
    );
    assert!((a - b).abs() < 1e-9 * a.abs(), "{a} vs {b}");
    for f in [0.0, 12.0 * PN] {
        let (m, n) = (
            two_state::mean_lifetime(f, &t, KT),
            two_state::mean_lifetime(f, &swapped, KT),
        );
        assert!((m - n).abs() < 1e-12 * m);
    }
}
