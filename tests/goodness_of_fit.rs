//! Goodness of fit and weak identification of the kinetics fits, checked
//! over repeated synthetic data sets drawn here (not with the library's
//! samplers): under the true model the bootstrap's p-values are uniform,
//! the asymptotic ones conservative; under a wrong model they are small;
//! a best model that is rejected gets a note; and on an adhesion design
//! at low frequency, where the likelihood is a ridge, the intervals keep
//! their coverage and the output says which parameters are weak.

use bfp_force::kinetics::clamp::{self, Bond, Lifetime};
use bfp_force::kinetics::gof::ks_statistic;
use bfp_force::kinetics::{self, adhesion, dfs, Event, Options};
use bfp_force::noise::Noise;

mod common;
use common::fitted;

const KT: f64 = 1.380_649e-23 * 298.15;
const PN: f64 = 1e-12;
const NM: f64 = 1e-9;

/// Lifetimes >= t_min at forces 5..20 pN under rate k(F), by rejection
/// (a lifetime below the window is never seen).
fn lifetimes(seed: u64, n: usize, t_min: f64, k: impl Fn(f64) -> f64) -> Vec<Lifetime> {
    common::clamp_lifetimes(seed, n, t_min, (5.0, 15.0), k)
}

fn slip(f: f64) -> f64 {
    (f * 0.4 * NM / KT).exp()
}

/// The fraction of `p` below 0.05, and their KS distance from uniform.
fn spread(p: &[f64]) -> (f64, f64) {
    let below = p.iter().filter(|&&v| v < 0.05).count() as f64 / p.len() as f64;
    (below, ks_statistic(p))
}

#[test]
fn under_the_true_model_bootstrap_p_values_are_uniform_and_asymptotic_ones_near() {
    // 100 slip data sets of 60 lifetimes, 99 bootstrap sets each. With
    // 100 p-values the KS distance from uniform exceeds 0.163 with
    // probability 1 %; p is on a grid of 0.01, which adds at most 0.01.
    let (mut boot, mut asym) = (Vec::new(), Vec::new());
    for seed in 0..100 {
        let data = lifetimes(100 + seed, 60, 0.02, slip);
        let r = clamp::fit_one(Bond::Slip, &data, &Options::default());
        let f = fitted(&r);
        let g = clamp::goodness(Bond::Slip, &data, f, KT, 99);
        assert_eq!(g.resamples, Some(99));
        boot.push(g.p_value);
        asym.push(clamp::goodness(Bond::Slip, &data, f, KT, 0).p_value);
    }
    let (below, d) = spread(&boot);
    eprintln!("bootstrap: {below} below 0.05, KS {d}");
    assert!(below <= 0.11 && d < 0.17, "below {below}, D {d}");
    // The asymptotic p (chi-square with cells - 1 - k degrees of freedom)
    // is approximate at five expected events a cell: measured 10 % below
    // 0.05 on these sets, which is why --gof-bootstrap exists.
    let (below_a, d_a) = spread(&asym);
    eprintln!("asymptotic: {below_a} below 0.05, KS {d_a}");
    assert!(below_a <= 0.15 && d_a < 0.25, "below {below_a}, D {d_a}");
}

#[test]
fn a_wrong_model_is_rejected_and_the_best_one_if_rejected_gets_a_note() {
    // A catch-slip bond: the mean lifetime rises five-fold from 5 to
    // 10 pN, then falls seven-fold by 20 pN. The slip model is rejected,
    // catch-slip is not. (The test pools every event's PIT: a wrong force
    // dependence shows only where it distorts the pooled distribution, as
    // here; a milder one is seen in the survival curves per force bin.)
    let catch = |f: f64| 10.0 * (-f * 2.0 * NM / KT).exp() + 0.01 * (f * 1.0 * NM / KT).exp();
    let data = lifetimes(7, 300, 0.02, catch);
    let opts = Options::default();
    let s = clamp::fit_one(Bond::Slip, &data, &opts);
    let c = clamp::fit_one(Bond::CatchSlip, &data, &opts);
    let gs = clamp::goodness(Bond::Slip, &data, fitted(&s), KT, 0);
    let gc = clamp::goodness(Bond::CatchSlip, &data, fitted(&c), KT, 0);
    eprintln!("slip {gs:?}, catch_slip {gc:?}");
    assert!(gs.p_value < 1e-3, "{gs:?}");
    assert!(gc.p_value > 0.05, "{gc:?}");
    // Lifetimes no exponential (nor two) describes: every one 0.1 s or
    // 10 s, nothing between. The best model is rejected, and said so.
    let mut rng = Noise::new(3);
    let events: Vec<Event> = (0..200)
        .map(|i| {
            let f = (5.0 + 15.0 * rng.uniform()) * PN;
            Event {
                bond: true,
                rupture_force: f,
                loading_rate: f64::NAN,
                clamp_force: f,
                lifetime: if i % 2 == 0 { 0.1 } else { 10.0 },
                contact_duration: f64::NAN,
                contact_radius: f64::NAN,
                min_lifetime: 0.0,
            }
        })
        .collect();
    let r = kinetics::analyze(&events, &opts).unwrap();
    let best = r.clamp.best.unwrap();
    let g = fitted(r.clamp.by_name(best)).gof.as_ref().unwrap();
    assert!(g.p_value < 1e-6, "{g:?}");
    assert_eq!(r.notes.len(), 1, "{:?}", r.notes);
    assert!(
        r.notes[0].contains("clamp lifetimes")
            && r.notes[0].contains(best)
            && r.notes[0].contains("rejected"),
        "{:?}",
        r.notes
    );
    // No ramps in the file: the spectrum is empty, said in one line.
    assert_eq!(r.dfs.n, 0);
    // No contact durations in the file: no adhesion trials, and no
    // adhesion exclusions either.
    assert_eq!(r.adhesion.n, 0);
    assert!(r.excluded.is_empty(), "{:?}", r.excluded_counts);
    // The JSON carries it all.
    let j = serde_json::to_value(&r).unwrap();
    assert_eq!(j["notes"][0], r.notes[0].as_str());
    assert!(j["clamp"]["slip"]["gof"]["p_value"].is_number());
    assert_eq!(
        j["clamp"]["slip"]["gof"]["method"],
        "chi_square_pit_by_force"
    );
    assert_eq!(j["clamp"]["slip"]["density_unit"], "1/s");
}

/// A Bell rupture at loading rate r by inverting the survival
/// exp(-int_0^F k(f)/r df), the integral by the trapezoid rule on a fine
/// grid and the inverse by bisection (not the closed form).
fn bell_rupture(rng: &mut Noise, x: f64, k0: f64, r: f64) -> f64 {
    let target = -(1.0 - rng.uniform()).ln();
    let hazard = |f: f64| {
        let n = 400;
        let h = f / n as f64;
        (0..n)
            .map(|i| {
                let (a, b) = (i as f64 * h, (i + 1) as f64 * h);
                0.5 * h * (k0 * (a * x / KT).exp() + k0 * (b * x / KT).exp()) / r
            })
            .sum::<f64>()
    };
    let (mut lo, mut hi) = (0.0, 1e-12);
    while hazard(hi) < target {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if hazard(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn rupture_forces_under_bell_are_accepted_and_a_two_rate_mix_is_not() {
    let (x, k0) = (0.5 * NM, 0.1);
    let mut rng = Noise::new(21);
    let mut p = Vec::new();
    for _ in 0..40 {
        let ruptures: Vec<(f64, f64)> = (0..80)
            .map(|_| {
                let r = 300.0 * PN * (0.6 * rng.gaussian()).exp();
                (bell_rupture(&mut rng, x, k0, r), r)
            })
            .collect();
        let fit = dfs::fit_model(dfs::Shape::Bell, &ruptures, &Options::default(), None);
        let f = fitted(&fit);
        let g = f.gof.as_ref().unwrap();
        // The library's PIT, written here: 1 - e^{-H}, H in closed form.
        let (xf, kf) = (f.value("x_beta"), f.value("k_off"));
        let u: Vec<f64> = ruptures
            .iter()
            .map(|&(force, r)| 1.0 - (-kf * KT / (xf * r) * ((force * xf / KT).exp() - 1.0)).exp())
            .collect();
        assert!((ks_statistic(&u) - g.statistic).abs() < 1e-9);
        p.push(g.p_value);
    }
    // Asymptotic p-values with fitted parameters: conservative.
    let (below, _) = spread(&p);
    assert!(below <= 0.05, "{below}: {p:?}");
    // Half the bonds ten times weaker at every rate: one Bell model cannot
    // hold both populations.
    let ruptures: Vec<(f64, f64)> = (0..300)
        .map(|i| {
            let r = 300.0 * PN * (0.6 * rng.gaussian()).exp();
            let k = if i % 2 == 0 { k0 } else { 1000.0 * k0 };
            (bell_rupture(&mut rng, 1.5 * x, k, r), r)
        })
        .collect();
    let fit = dfs::fit_model(dfs::Shape::Bell, &ruptures, &Options::default(), None);
    let g = fitted(&fit).gof.clone().unwrap();
    assert!(g.p_value < 1e-3, "{g:?}");
    // The bootstrap agrees.
    let b = dfs::goodness(dfs::Shape::Bell, &ruptures, fitted(&fit), KT, 19);
    assert_eq!(b.p_value, 1.0 / 20.0, "{b:?}");
}

/// Adhesion cycles at six set durations, contact radius 0.75 um +-10 %:
/// bond with P = 1 - exp(-A m_k (1 - exp(-k_off t))).
/// (The durations exact: the chi-square test below bins by them.)
fn trials(rng: &mut Noise, n: usize, p: impl Fn(f64, f64) -> f64) -> Vec<adhesion::Trial> {
    common::adhesion_cycles(rng, n, None, p)
        .into_iter()
        .map(|c| adhesion::Trial {
            bond: c.bond,
            contact_duration: c.duration,
            contact_area: c.area,
        })
        .collect()
}

#[test]
fn adhesion_at_low_frequency_keeps_its_coverage_and_says_what_is_weak() {
    // The design of adhesion-frequency assays run at P <= 20 %: m_k A ~ 0.2,
    // k_off 1/s, 300 cycles. The likelihood is a ridge: at short contacts
    // P ~ A m_k k_off t, only the product is well determined.
    let (m_k, k_off) = (0.12e12, 1.0);
    let truth = |a: f64, t: f64| 1.0 - (-a * m_k * (1.0 - (-k_off * t).exp())).exp();
    let repeats = 200;
    let mut rng = Noise::new(77);
    let (mut hm, mut hk, mut open, mut said, mut p_low) = (0, 0, 0, 0, 0);
    let mut sets_open = 0;
    for _ in 0..repeats {
        let t = trials(&mut rng, 300, truth);
        let r = adhesion::fit(&t, &Options::default());
        let f = fitted(&r.fit);
        let covers = |name: &str, v: f64| {
            let e = f.get(name).unwrap();
            e.ci95.0.is_none_or(|lo| lo <= v) && e.ci95.1.is_none_or(|hi| v <= hi)
        };
        hm += covers("m_k", m_k) as usize;
        hk += covers("k_off", k_off) as usize;
        // Every open end is said, in the fit and its JSON.
        sets_open += f.parameters.iter().any(|e| e.ci95.1.is_none()) as usize;
        for e in &f.parameters {
            if e.ci95.1.is_none() {
                open += 1;
                assert!(
                    f.weakly_identified
                        .iter()
                        .any(|w| w.parameter == e.name && w.reason == "upper end open"),
                    "{:?}",
                    f.weakly_identified
                );
                let j = serde_json::to_value(&r.fit).unwrap();
                assert!(j["weakly_identified"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|w| w["parameter"] == e.name));
            }
        }
        said += (!f.weakly_identified.is_empty()) as usize;
        p_low += (f.gof.as_ref().unwrap().p_value < 0.05) as usize;
    }
    eprintln!(
        "low-P adhesion over {repeats}: m_k held {hm}, k_off held {hk}; {open} open upper ends in {sets_open} sets; {said} sets with a weak parameter; gof p < 0.05 in {p_low}"
    );
    // Nominal 190 of 200; fewer than 180 is < 1 % likely.
    assert!(hm >= 180 && hk >= 180, "m_k {hm}, k_off {hk}");
    // The design is weak: many sets have an open end, and each is said.
    assert!(open >= 20, "{open}");
    // A set with an open end has a weak parameter (the loop checked which).
    assert!(said >= sets_open, "{said} < {sets_open}");
    // The chi-square of the true model: rejected in about 5 % of sets.
    assert!(p_low <= 20, "{p_low}");
}

#[test]
fn adhesion_chi_square_rejects_a_frequency_that_falls_with_contact_time() {
    // P falls from 0.6 at 0.1 s to 0.1 at 5 s: no m_k, k_off give that.
    let mut rng = Noise::new(5);
    let t = trials(&mut rng, 600, |_, t| 0.6 - 0.1 * t);
    let r = adhesion::fit(&t, &Options::default());
    let g = fitted(&r.fit).gof.clone().unwrap();
    assert_eq!(g.method, "chi_square_bins");
    assert_eq!(g.dof, Some(4), "six duration bins less two parameters");
    assert!(g.p_value < 1e-6, "{g:?}");
    // The statistic, written here: sum over bins of (O - E)^2 / sum p (1 - p).
    let f = fitted(&r.fit);
    let (m, k) = (f.value("m_k"), f.value("k_off"));
    let mut x2 = 0.0;
    for d in [0.1, 0.25, 0.5, 1.0, 2.0, 5.0] {
        let (mut o, mut e, mut v) = (0.0, 0.0, 0.0);
        for c in t.iter().filter(|c| c.contact_duration == d) {
            let p = 1.0 - (-c.contact_area * m * (1.0 - (-k * d).exp())).exp();
            o += c.bond as u8 as f64;
            e += p;
            v += p * (1.0 - p);
        }
        x2 += (o - e) * (o - e) / v;
    }
    assert!(
        (x2 - g.statistic).abs() < 1e-9 * x2,
        "{x2} vs {}",
        g.statistic
    );
}

#[test]
fn clamp_bins_keep_tied_forces_together() {
    // A lab's catch bond: 92 zero-force lifetimes and 209 at forces from
    // 5 to 40 pN. The zeros are one bin (not two "0.00 pN" bins), the
    // rest share the other bins evenly, and no force is in two bins.
    let mut rng = Noise::new(9);
    let mut data: Vec<Lifetime> = (0..92)
        .map(|_| Lifetime {
            force: 0.0,
            lifetime: -rng.uniform().ln(),
            min_lifetime: 0.0,
        })
        .collect();
    data.extend((0..209).map(|_| Lifetime {
        force: (5.0 + 35.0 * rng.uniform()) * PN,
        lifetime: -rng.uniform().ln(),
        min_lifetime: 0.0,
    }));
    let r = clamp::fit(&data, &Options::default());
    let b = &r.bins;
    assert_eq!((b[0].force, b[0].n), (0.0, 92), "{b:?}");
    assert!(b.len() >= 5, "{}", b.len());
    let rest: Vec<usize> = b[1..].iter().map(|x| x.n).collect();
    assert!(
        rest.iter().max().unwrap() - rest.iter().min().unwrap() <= 1,
        "{rest:?}"
    );
    assert_eq!(b.iter().map(|x| x.n).sum::<usize>(), data.len());
    // Each bin's mean lifetime is its events' mean, written here.
    let groups = clamp::force_groups(&data);
    for (bin, g) in b.iter().zip(&groups) {
        let mean = g.iter().map(|&i| data[i].lifetime).sum::<f64>() / g.len() as f64;
        assert!((bin.lifetime_mean - mean).abs() < 1e-12);
        let (lo, hi) = g.iter().fold((f64::MAX, f64::MIN), |(a, c), &i| {
            (a.min(data[i].force), c.max(data[i].force))
        });
        for other in groups.iter().filter(|o| *o != g) {
            assert!(other
                .iter()
                .all(|&i| data[i].force < lo || data[i].force > hi));
        }
    }
}
