//! Contact events of a biomembrane force probe (BFP) experiment, found in the
//! force stream one estimate at a time: a state machine with no ROS, no I/O
//! and no clock of its own (only the samples' stamps), so the node and
//! `bfp analyze` give the same events for the same estimates.
//!
//! A BFP experiment is cycles of touch, hold and retract. Per cycle the
//! [`EventDetector`] reports a [`ContactEvent`]: the contact (start, end,
//! duration), the impingement (the compressive force averaged over its
//! plateau, the model's contact radius there), whether a bond formed (a
//! tensile excursion above a threshold set from the measured baseline
//! noise), and for a bond the rupture (force, stamp), the loading rate (a
//! line fit of force against time over the ramp before the rupture) and,
//! where the force held a plateau before the rupture (a force clamp), the
//! clamp force and the lifetime at it. [`Summary`] keeps the numbers over
//! cycles: the adhesion frequency with its Wilson score interval, the
//! median rupture force, the mean contact area.
//!
//! The rules (docs/events.md, "The detector's rules", says the same in prose):
//!
//! 1. **Baseline.** The first `baseline_duration` seconds of valid samples
//!    (after the start, a reset or a parameter change) give the baseline
//!    level (their median) and the noise (1.4826 x their median absolute
//!    deviation). From then on, the samples between cycles that lie within
//!    `min(contact_threshold, bond_threshold)` noise of the level keep both
//!    up to date: mean and standard deviation of the last
//!    [`BASELINE_WINDOW`] seconds of them. The noise is never taken below
//!    [`NOISE_FLOOR`]. Each cycle is judged with the level and noise of the
//!    moment it starts, and reports them (`baseline`, `noise`).
//! 2. **Contact.** A sample more than `contact_threshold` noise below the
//!    level opens a cycle; its samples run from the first of the run more
//!    than one noise below the level that leads to that crossing, to the
//!    last before the force comes back to within one noise of the level. A
//!    compressive excursion shorter than `min_contact` is a glitch and
//!    ignored. The plateau's level: from the contact's 10th percentile, the
//!    mean of the samples within [`PLATEAU_BAND`] noise, four times over.
//!    Lines fitted to the approach and the retraction where they are
//!    unambiguous (between the contact threshold and four fifths of the way
//!    to the plateau) give `contact_start` and `contact_end` where they cross
//!    the baseline level (kept within the samples' own bracket: the start
//!    no further before the run's first sample than the threshold crossing
//!    is after it, or than the line takes to fall three noise; the end
//!    likewise after the sample that ended the contact), and bound the
//!    plateau where they cross its level: the
//!    impingement force is the mean of the samples between, within
//!    [`PLATEAU_BAND`] noise of the level; the contact radius is the
//!    model's over the same samples.
//! 3. **Bond.** After the contact, a sample more than `bond_threshold` noise
//!    above the level starts a tensile excursion; it is a bond if the
//!    excursion (first to last sample above the threshold, short dips
//!    included) lasts at least `min_bond`. Without one, the cycle ends (no
//!    bond) once the force has stayed at the baseline for `separation`; a
//!    compressive sample before that continues the same contact.
//! 4. **Rupture.** A bond's excursion ends when the force has stayed at the
//!    baseline (below the bond threshold, above the contact threshold) for
//!    `separation`. It ended in a rupture if the force fell from half the
//!    excursion's maximum (relative to the level) to the baseline within
//!    `rupture_time`; the rupture stamp is the last sample at or above that
//!    half (the last loaded sample). A slower return (the bond survived and
//!    the load was taken off) is a bond without rupture (NaN fields).
//! 5. **Ramp or clamp.** The samples from the contact's end to the rupture
//!    are fitted two ways: one line (a ramp), and a line followed by a
//!    constant (a ramp up to a force clamp), with the break searched over
//!    every sample. It is a clamp if the plateau lasts at least
//!    `clamp_min_duration`, the two-piece fit improves on the line by at
//!    least `clamp_threshold` noise (the square root of the drop in the sum
//!    of squared residuals, in units of the noise), the plateau is above
//!    the bond threshold and flat (its own slope within a quarter of the
//!    ramp's, plus three of its standard errors). A ramp: the loading rate
//!    is the line's slope, the rupture force the line's value at the
//!    rupture stamp. A clamp: the loading rate is the slope of the ramp
//!    part, the clamp force (and rupture force) the plateau's mean, the
//!    lifetime the time from where the ramp's line meets the plateau to the
//!    rupture stamp.
//! 6. **Resets.** A stamp that does not increase, or a gap of more than
//!    [`MAX_GAP`], discards an open cycle (counted in
//!    [`Summary::discarded`]) and starts a new baseline. Invalid estimates
//!    are skipped (and counted in the open cycle's `invalid_samples`).
//!
//! Every force is the model's force, as the estimates give it (not
//! baseline-subtracted). Each reported force (and the loading rate) comes
//! with the model's error bound for it: the estimates' `force_error`
//! carried linearly through the mean or the fit (sum of |weight| x bound),
//! which bounds the model's contribution; the noise is separate. And with
//! its calibration uncertainty (`*_uncertainty`, 1 sigma): the estimates'
//! `force_uncertainty` carried through the same mean or fit. The calibration
//! error is one error of the measured inputs (a pipette radius a pixel off),
//! so it moves every sample of a session the same way: fully correlated,
//! sample i off by u_i z with one common z. A mean (or a fit, any linear
//! combination sum w_i f_i) is then off by (sum w_i u_i) z: its uncertainty is
//! the mean (the fitted value) of the per-sample uncertainties, not that over
//! sqrt(n) as for independent noise. (Exact where the samples' budgets are
//! proportional, as over a plateau or a ramp of one session; in general, for
//! a mean, a bound by the triangle inequality.)

use std::collections::VecDeque;

use serde::Serialize;

/// The noise is never taken below this (N): a stream without noise (a
/// simulation) still has thresholds.
pub const NOISE_FLOOR: f64 = 1e-15;
/// Seconds of baseline samples the level and noise are computed from.
pub const BASELINE_WINDOW: f64 = 1.0;
/// A gap between two stamps longer than this (s) resets the detector.
pub const MAX_GAP: f64 = 1.0;
/// Half-width of the impingement plateau, in units of the noise.
pub const PLATEAU_BAND: f64 = 3.0;
/// Fewest baseline samples the level and noise are updated from.
const BASELINE_MIN_SAMPLES: usize = 20;
/// Longest cycle kept (samples): beyond it the cycle is discarded.
const MAX_CYCLE_SAMPLES: usize = 4_000_000;
/// z of the 95 % Wilson score interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The detector's parameters: thresholds in units of the baseline noise,
/// durations in seconds (validated by `scene::Params`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EventParams {
    /// A compressive excursion starts below baseline - this x noise.
    pub contact_threshold: f64,
    /// A tensile excursion (a bond) starts above baseline + this x noise.
    pub bond_threshold: f64,
    /// Least improvement of the ramp + plateau fit over a line for a clamp.
    pub clamp_threshold: f64,
    /// Seconds of samples that give the first baseline and noise.
    pub baseline_duration: f64,
    /// Shortest compressive excursion that is a contact (s).
    pub min_contact: f64,
    /// Shortest tensile excursion that is a bond (s).
    pub min_bond: f64,
    /// Time at the baseline that ends a cycle (s).
    pub separation: f64,
    /// Longest fall from half the bond's load to the baseline that is a rupture (s).
    pub rupture_time: f64,
    /// Shortest plateau that is a force clamp (s).
    pub clamp_min_duration: f64,
}

impl Default for EventParams {
    fn default() -> Self {
        EventParams {
            contact_threshold: 5.0,
            bond_threshold: 5.0,
            clamp_threshold: 8.0,
            baseline_duration: 0.2,
            min_contact: 0.005,
            min_bond: 0.002,
            separation: 0.1,
            rupture_time: 0.003,
            clamp_min_duration: 0.02,
        }
    }
}

/// One estimate as the detector sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// The sample's stamp, ns since the epoch.
    pub stamp_ns: i64,
    /// The model's force (N), pulling positive.
    pub force: f64,
    /// The model's bound on |force - exact| (N).
    pub force_error: f64,
    /// The calibration uncertainty of the force (N, 1 sigma; NaN when no
    /// `*_sigma` is set).
    pub force_uncertainty: f64,
    /// The model's contact radius (m).
    pub contact_radius: f64,
    pub valid: bool,
}

/// One contact cycle (SI; NaN where a value does not apply).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactEvent {
    /// 1, 2, ... in the order the cycles ended.
    pub cycle: u32,
    /// The sample at which the cycle was closed (when it is reported).
    pub stamp_ns: i64,
    pub contact_start_ns: i64,
    pub contact_end_ns: i64,
    /// contact_end - contact_start (s).
    pub contact_duration: f64,
    /// Mean force over the impingement plateau (N, < 0), its model bound and
    /// its calibration uncertainty (1 sigma, NaN without sigmas).
    pub compressive_force: f64,
    pub compressive_force_error: f64,
    pub compressive_force_uncertainty: f64,
    /// The model's contact radius over the plateau (m).
    pub contact_radius: f64,
    pub bond: bool,
    /// The last loaded sample before the rupture.
    pub rupture_ns: Option<i64>,
    pub rupture_force: f64,
    pub rupture_force_error: f64,
    pub rupture_force_uncertainty: f64,
    /// N/s.
    pub loading_rate: f64,
    pub loading_rate_error: f64,
    pub clamp_force: f64,
    pub clamp_force_error: f64,
    pub clamp_force_uncertainty: f64,
    /// Time at the clamp force until the rupture (s).
    pub lifetime: f64,
    /// The baseline noise (N, a standard deviation) the thresholds came from.
    pub noise: f64,
    /// The baseline level (N) the thresholds are relative to.
    pub baseline: f64,
    /// Valid samples in the cycle, and invalid ones skipped.
    pub samples: u32,
    pub invalid_samples: u32,
}

/// Numbers over the cycles reported so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    pub cycles: u64,
    pub bonds: u64,
    /// Bonds with a rupture force.
    pub ruptures: u64,
    pub clamps: u64,
    /// Open cycles thrown away by a reset (stamp gap, parameter change).
    pub discarded: u64,
    /// Sorted.
    #[serde(skip)]
    rupture_forces: Vec<f64>,
    #[serde(skip)]
    area_sum: f64,
    #[serde(skip)]
    area_count: u64,
    #[serde(skip)]
    duration_sum: f64,
}

impl Summary {
    fn add(&mut self, e: &ContactEvent) {
        self.cycles += 1;
        if e.bond {
            self.bonds += 1;
        }
        if e.rupture_force.is_finite() {
            self.ruptures += 1;
            let i = self
                .rupture_forces
                .partition_point(|&f| f < e.rupture_force);
            self.rupture_forces.insert(i, e.rupture_force);
        }
        if e.clamp_force.is_finite() {
            self.clamps += 1;
        }
        if e.contact_radius.is_finite() {
            self.area_sum += std::f64::consts::PI * e.contact_radius * e.contact_radius;
            self.area_count += 1;
        }
        self.duration_sum += e.contact_duration;
    }

    /// Bonds / cycles (NaN before the first cycle).
    pub fn adhesion_frequency(&self) -> f64 {
        if self.cycles == 0 {
            f64::NAN
        } else {
            self.bonds as f64 / self.cycles as f64
        }
    }

    /// The 95 % Wilson score interval of the adhesion frequency.
    pub fn adhesion_frequency_interval(&self) -> (f64, f64) {
        wilson_interval(self.bonds, self.cycles, Z95)
    }

    /// Median of the rupture forces (N; NaN without one).
    pub fn median_rupture_force(&self) -> f64 {
        let v = &self.rupture_forces;
        match v.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => v[n / 2],
            n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        }
    }

    /// The rupture forces so far, sorted (N).
    pub fn rupture_forces(&self) -> &[f64] {
        &self.rupture_forces
    }

    /// Mean of pi Rc^2 over the cycles (m^2).
    pub fn mean_contact_area(&self) -> f64 {
        if self.area_count == 0 {
            f64::NAN
        } else {
            self.area_sum / self.area_count as f64
        }
    }

    /// Mean contact duration (s).
    pub fn mean_contact_duration(&self) -> f64 {
        if self.cycles == 0 {
            f64::NAN
        } else {
            self.duration_sum / self.cycles as f64
        }
    }

    /// The mean number of bonds per contact of the two-dimensional kinetics
    /// assay, <n> = -ln(1 - P_a) (Poisson; infinite when every cycle bonded).
    pub fn bonds_per_contact(&self) -> f64 {
        -(1.0 - self.adhesion_frequency()).ln()
    }
}

/// The Wilson score interval of `k` successes in `n` trials at normal
/// quantile `z` (1.96 for 95 %): (NaN, NaN) for n = 0.
pub fn wilson_interval(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let n = n as f64;
    let p = k as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let center = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    ((center - half).max(0.0), (center + half).min(1.0))
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Pt {
    t: i64,
    f: f64,
    e: f64,
    /// Calibration uncertainty (N, 1 sigma; NaN without sigmas).
    u: f64,
    rc: f64,
}

/// The baseline level and noise from a window of samples between cycles.
#[derive(Clone, Debug)]
struct Baseline {
    window: VecDeque<Pt>,
    /// Sums of (f - reference) and its square over the window.
    reference: f64,
    s1: f64,
    s2: f64,
    pushes: usize,
    level: f64,
    noise: f64,
}

impl Baseline {
    /// From the first samples: median and 1.4826 x MAD, then a window of
    /// those within `band` noise.
    fn from_warmup(pts: &[Pt], band: f64) -> Baseline {
        let mut f: Vec<f64> = pts.iter().map(|p| p.f).collect();
        let level = median(&mut f);
        let mut dev: Vec<f64> = pts.iter().map(|p| (p.f - level).abs()).collect();
        let noise = (1.4826 * median(&mut dev)).max(NOISE_FLOOR);
        let mut b = Baseline {
            window: VecDeque::new(),
            reference: level,
            s1: 0.0,
            s2: 0.0,
            pushes: 0,
            level,
            noise,
        };
        for p in pts {
            if (p.f - level).abs() <= band * noise {
                b.window.push_back(*p);
            }
        }
        b.resum();
        b.update();
        b
    }

    fn resum(&mut self) {
        if let Some(n) = (!self.window.is_empty()).then_some(self.window.len()) {
            self.reference = self.window.iter().map(|p| p.f).sum::<f64>() / n as f64;
        }
        let r = self.reference;
        self.s1 = self.window.iter().map(|p| p.f - r).sum();
        self.s2 = self.window.iter().map(|p| (p.f - r) * (p.f - r)).sum();
        self.pushes = 0;
    }

    fn update(&mut self) {
        let n = self.window.len();
        if n < BASELINE_MIN_SAMPLES {
            return;
        }
        let m = self.s1 / n as f64;
        let var = (self.s2 / n as f64 - m * m).max(0.0);
        self.level = self.reference + m;
        self.noise = var.sqrt().max(NOISE_FLOOR);
    }

    /// Takes `p` into the window if it lies within `band` noise of the level.
    fn push(&mut self, p: Pt, band: f64) {
        if !((p.f - self.level).abs() <= band * self.noise) {
            return;
        }
        let r = self.reference;
        self.window.push_back(p);
        self.s1 += p.f - r;
        self.s2 += (p.f - r) * (p.f - r);
        let horizon = p.t - secs_to_ns(BASELINE_WINDOW);
        while self.window.len() > BASELINE_MIN_SAMPLES
            && self.window.front().is_some_and(|q| q.t < horizon)
        {
            if let Some(q) = self.window.pop_front() {
                self.s1 -= q.f - r;
                self.s2 -= (q.f - r) * (q.f - r);
            }
        }
        self.pushes += 1;
        if self.pushes >= self.window.len().max(64) {
            self.resum();
        }
        self.update();
    }

    /// The window's samples from the end back to the last one not below
    /// `below`, taken out (oldest first): the approach of a contact.
    fn take_approach(&mut self, below: f64) -> Vec<Pt> {
        let mut out = Vec::new();
        while self.window.back().is_some_and(|q| q.f < below) {
            if let Some(q) = self.window.pop_back() {
                let r = self.reference;
                self.s1 -= q.f - r;
                self.s2 -= (q.f - r) * (q.f - r);
                out.push(q);
            }
        }
        out.reverse();
        self.update();
        out
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

fn ns_to_secs(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Collecting the first baseline.
    Warmup,
    /// Between cycles.
    Baseline,
    /// A compressive excursion.
    Contact,
    /// After the contact, no tensile excursion (yet).
    Separated,
    /// A tensile excursion.
    Bonded,
    /// After a tensile excursion, at the baseline (confirming the end).
    Released,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Warmup => "warmup",
            Phase::Baseline => "baseline",
            Phase::Contact => "contact",
            Phase::Separated => "separated",
            Phase::Bonded => "bonded",
            Phase::Released => "released",
        }
    }
}

/// The state machine: feed it every estimate with [`EventDetector::push`];
/// it returns the cycle's event when a cycle ends.
#[derive(Clone, Debug)]
pub struct EventDetector {
    params: EventParams,
    phase: Phase,
    warmup: Vec<Pt>,
    baseline: Option<Baseline>,
    /// The open cycle's samples, from its contact start on.
    cycle: Vec<Pt>,
    invalid: u32,
    /// Level and noise the open cycle is judged with.
    level: f64,
    noise: f64,
    /// Indices into `cycle`: the sample that crossed the contact threshold,
    cross: usize,
    contact_end: usize,
    tensile_start: usize,
    first_above: usize,
    last_above: usize,
    release: usize,
    last_stamp: Option<i64>,
    cycles: u32,
    summary: Summary,
}

impl EventDetector {
    pub fn new(params: EventParams) -> EventDetector {
        EventDetector {
            params,
            phase: Phase::Warmup,
            warmup: Vec::new(),
            baseline: None,
            cycle: Vec::new(),
            invalid: 0,
            level: f64::NAN,
            noise: f64::NAN,
            cross: 0,
            contact_end: 0,
            tensile_start: 0,
            first_above: 0,
            last_above: 0,
            release: 0,
            last_stamp: None,
            cycles: 0,
            summary: Summary::default(),
        }
    }

    pub fn params(&self) -> &EventParams {
        &self.params
    }

    /// New parameters: the baseline is measured anew (an open cycle is
    /// discarded); the cycle count and the summary go on.
    pub fn set_params(&mut self, params: EventParams) {
        if params != self.params {
            self.params = params;
            self.reset();
        }
    }

    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// What the detector is doing: warmup, baseline, contact, separated,
    /// bonded or released.
    pub fn phase(&self) -> &'static str {
        self.phase.name()
    }

    /// The current baseline level and noise (N), once measured.
    pub fn baseline(&self) -> Option<(f64, f64)> {
        self.baseline.as_ref().map(|b| (b.level, b.noise))
    }

    fn in_cycle(&self) -> bool {
        matches!(
            self.phase,
            Phase::Contact | Phase::Separated | Phase::Bonded | Phase::Released
        )
    }

    fn reset(&mut self) {
        if self.in_cycle() {
            self.summary.discarded += 1;
        }
        self.phase = Phase::Warmup;
        self.warmup.clear();
        self.baseline = None;
        self.cycle.clear();
        self.invalid = 0;
    }

    fn band(&self) -> f64 {
        self.params
            .contact_threshold
            .min(self.params.bond_threshold)
    }

    /// One estimate; the event of the cycle it ends, if it ends one.
    pub fn push(&mut self, s: Sample) -> Option<ContactEvent> {
        if let Some(prev) = self.last_stamp {
            if s.stamp_ns <= prev || ns_to_secs(s.stamp_ns - prev) > MAX_GAP {
                self.reset();
            }
        }
        self.last_stamp = Some(s.stamp_ns);
        if !(s.valid && s.force.is_finite()) {
            if self.in_cycle() {
                self.invalid = self.invalid.saturating_add(1);
            }
            return None;
        }
        let p = Pt {
            t: s.stamp_ns,
            f: s.force,
            e: if s.force_error.is_finite() {
                s.force_error.abs()
            } else {
                f64::NAN
            },
            u: s.force_uncertainty.abs(),
            rc: s.contact_radius,
        };
        if self.in_cycle() && self.cycle.len() >= MAX_CYCLE_SAMPLES {
            self.reset();
        }
        match self.phase {
            Phase::Warmup => {
                if self.warmup.len() >= MAX_CYCLE_SAMPLES {
                    self.warmup.clear(); // stamps that hardly advance: start again
                }
                self.warmup.push(p);
                let first = self.warmup[0].t;
                if p.t - first >= secs_to_ns(self.params.baseline_duration) {
                    let band = self.band();
                    self.baseline = Some(Baseline::from_warmup(&self.warmup, band));
                    self.warmup.clear();
                    self.phase = Phase::Baseline;
                }
                None
            }
            Phase::Baseline => {
                self.at_baseline(p);
                None
            }
            Phase::Contact => self.in_contact(p),
            Phase::Separated | Phase::Bonded | Phase::Released => self.after_contact(p),
        }
    }

    fn at_baseline(&mut self, p: Pt) {
        let band = self.band();
        let Some(b) = self.baseline.as_mut() else {
            return;
        };
        if p.f < b.level - self.params.contact_threshold * b.noise {
            self.start_contact(p);
        } else {
            b.push(p, band);
        }
    }

    /// `p` crossed the contact threshold: a cycle opens, from the first
    /// sample below the level before it.
    fn start_contact(&mut self, p: Pt) {
        let Some(b) = self.baseline.as_mut() else {
            return;
        };
        self.level = b.level;
        self.noise = b.noise;
        self.cycle = b.take_approach(self.level - self.noise);
        self.cycle.push(p);
        self.cross = self.cycle.len() - 1;
        self.invalid = 0;
        self.phase = Phase::Contact;
    }

    fn in_contact(&mut self, p: Pt) -> Option<ContactEvent> {
        self.cycle.push(p);
        if p.f < self.level - self.noise {
            return None;
        }
        // Back within one noise of the level: the compressive excursion is over.
        let i = self.cycle.len() - 1;
        let end = i - 1;
        if ns_to_secs(self.cycle[end].t - self.cycle[0].t) < self.params.min_contact {
            // A glitch: no contact.
            self.cycle.clear();
            self.phase = Phase::Baseline;
            self.at_baseline(p);
            return None;
        }
        self.contact_end = end;
        self.tensile_start = i;
        self.phase = Phase::Separated;
        self.judge_after_contact(i)
    }

    fn after_contact(&mut self, p: Pt) -> Option<ContactEvent> {
        self.cycle.push(p);
        let i = self.cycle.len() - 1;
        self.judge_after_contact(i)
    }

    /// The open cycle's sample `i` (the newest) after its contact.
    fn judge_after_contact(&mut self, i: usize) -> Option<ContactEvent> {
        let p = self.cycle[i];
        let tensile = p.f > self.level + self.params.bond_threshold * self.noise;
        let compressive = p.f < self.level - self.params.contact_threshold * self.noise;
        match self.phase {
            Phase::Separated => {
                if tensile {
                    self.first_above = i;
                    self.last_above = i;
                    self.phase = Phase::Bonded;
                    None
                } else if compressive {
                    // Compressive again before any bond or separation: the
                    // same contact (the way out was noise, or a re-touch).
                    self.phase = Phase::Contact;
                    None
                } else if ns_to_secs(p.t - self.cycle[self.tensile_start].t)
                    >= self.params.separation
                {
                    Some(self.close(i + 1))
                } else {
                    None
                }
            }
            Phase::Bonded | Phase::Released => {
                if tensile {
                    self.last_above = i;
                    self.phase = Phase::Bonded;
                    return None;
                }
                if self.phase == Phase::Bonded {
                    self.release = i;
                    self.phase = Phase::Released;
                }
                if compressive {
                    self.close_then_contact(i)
                } else if ns_to_secs(p.t - self.cycle[self.release].t) >= self.params.separation {
                    Some(self.close(i + 1))
                } else {
                    None
                }
            }
            _ => None,
        }
    }

    /// Sample `i` starts a new contact: the open cycle ends before it.
    fn close_then_contact(&mut self, i: usize) -> Option<ContactEvent> {
        let p = self.cycle[i];
        let event = self.close(i);
        self.start_contact(p);
        Some(event)
    }

    /// Ends the open cycle with its samples `..upto`; the samples after its
    /// contact (no bond) or its release (a bond) go to the baseline.
    fn close(&mut self, upto: usize) -> ContactEvent {
        let cycle = std::mem::take(&mut self.cycle);
        let pts = &cycle[..upto];
        let bonded = matches!(self.phase, Phase::Bonded | Phase::Released)
            && ns_to_secs(pts[self.last_above].t - pts[self.first_above].t) >= self.params.min_bond;
        let tail_from = if matches!(self.phase, Phase::Released) {
            self.release
        } else if matches!(self.phase, Phase::Bonded) {
            upto
        } else {
            self.tensile_start
        };
        self.cycles += 1;
        // The decision was taken at the newest sample; the release may be it.
        let now = cycle[cycle.len() - 1].t;
        let release_t = cycle.get(self.release).map_or(now, |p| p.t);
        let mut ev = self.analyse(pts, bonded, self.cycles, now, release_t);
        ev.invalid_samples = self.invalid;
        let band = self.band();
        if let Some(b) = self.baseline.as_mut() {
            for p in &pts[tail_from.min(upto)..] {
                b.push(*p, band);
            }
        }
        self.phase = Phase::Baseline;
        self.invalid = 0;
        self.summary.add(&ev);
        let mut reuse = cycle;
        reuse.clear();
        self.cycle = reuse;
        ev
    }

    fn analyse(
        &self,
        pts: &[Pt],
        bonded: bool,
        cycle: u32,
        stamp_ns: i64,
        release_t: i64,
    ) -> ContactEvent {
        let (level, noise) = (self.level, self.noise);
        let ce = self.contact_end;
        let contact = &pts[..=ce];
        let top = plateau_level(contact, noise);
        // The approach and the retraction as lines where they are
        // unambiguous: between the contact threshold and four fifths of the
        // way to the plateau. The contact's start and end are their
        // crossings of the level; the plateau lies between their crossings
        // of the plateau's level (the ramps' samples near it left out).
        let deep = level + 0.8 * (top - level);
        let threshold = level - self.params.contact_threshold * noise;
        let i1 = self.cross.min(ce);
        let i2 = (i1..=ce).find(|&k| pts[k].f < deep).unwrap_or(ce);
        let i2 = if i2 == i1 { (i1 + 1).min(ce) } else { i2 };
        let approach = &pts[i1..=i2];
        // Within the samples' own bracket: the start no earlier before the
        // run's first sample than that is before the threshold crossing (or
        // than the line takes to fall three noise), the end as far after the
        // sample that ended the contact.
        let allowance = |seg: &[Pt], span: i64| {
            let rise = fit_line_any(seg, seg[0].t)
                .map_or(0, |(slope, _, _)| secs_to_ns(3.0 * noise / slope.abs()));
            span.max(rise.min(secs_to_ns(MAX_GAP)))
        };
        let lead = allowance(approach, pts[i1].t - pts[0].t);
        let start = crossing(approach, level, 4.0 * noise, true)
            .map_or(pts[0].t, |t| t.clamp(pts[0].t - lead, pts[i1].t));
        let j2 = (0..=ce).rev().find(|&k| pts[k].f < threshold).unwrap_or(ce);
        let j1 = (0..=j2).rev().find(|&k| pts[k].f < deep).unwrap_or(j2);
        let j1 = if j1 == j2 { j1.saturating_sub(1) } else { j1 };
        let retraction = &pts[j1..=j2];
        let exit = pts.get(ce + 1).map_or(pts[ce].t, |p| p.t);
        let lag = allowance(retraction, exit - pts[j2].t);
        let end = crossing(retraction, level, 4.0 * noise, false)
            .map_or(pts[ce].t, |t| t.clamp(pts[j2].t, exit + lag));
        let top_from = line_time_at(approach, top).unwrap_or(i64::MIN);
        let top_to = line_time_at(retraction, top).unwrap_or(i64::MAX);
        let on_top: Vec<Pt> = contact
            .iter()
            .filter(|p| p.t >= top_from && p.t <= top_to)
            .filter(|p| (p.f - top).abs() <= PLATEAU_BAND * noise)
            .copied()
            .collect();
        let (
            compressive_force,
            compressive_force_error,
            compressive_force_uncertainty,
            contact_radius,
        ) = if on_top.is_empty() {
            mean_stats(
                contact
                    .iter()
                    .filter(|p| (p.f - top).abs() <= PLATEAU_BAND * noise),
            )
        } else {
            mean_stats(on_top.iter())
        };
        let mut ev = ContactEvent {
            cycle,
            stamp_ns,
            contact_start_ns: start,
            contact_end_ns: end,
            contact_duration: ns_to_secs(end - start),
            compressive_force,
            compressive_force_error,
            compressive_force_uncertainty,
            contact_radius,
            bond: bonded,
            rupture_ns: None,
            rupture_force: f64::NAN,
            rupture_force_error: f64::NAN,
            rupture_force_uncertainty: f64::NAN,
            loading_rate: f64::NAN,
            loading_rate_error: f64::NAN,
            clamp_force: f64::NAN,
            clamp_force_error: f64::NAN,
            clamp_force_uncertainty: f64::NAN,
            lifetime: f64::NAN,
            noise,
            baseline: level,
            samples: pts.len().min(u32::MAX as usize) as u32,
            invalid_samples: 0,
        };
        if !bonded || !matches!(self.phase, Phase::Released) {
            return ev;
        }
        // The rupture: the last sample at or above half the excursion's
        // maximum, then the baseline within rupture_time.
        let s = self.tensile_start;
        let last = self.last_above;
        let max = pts[s..=last]
            .iter()
            .map(|p| p.f)
            .fold(f64::NEG_INFINITY, f64::max);
        let half = level + 0.5 * (max - level);
        let kr = (s..=last).rev().find(|&k| pts[k].f >= half).unwrap_or(last);
        // The first sample back at the baseline after it (a noise spike
        // above the threshold later on does not move it).
        let tensile = level + self.params.bond_threshold * noise;
        let back = pts[kr + 1..]
            .iter()
            .find(|p| p.f <= tensile)
            .map_or(release_t, |p| p.t);
        let fall = ns_to_secs(back - pts[kr].t);
        if fall > self.params.rupture_time * (1.0 + 1e-9) {
            return ev;
        }
        ev.rupture_ns = Some(pts[kr].t);
        let ramp = &pts[s..=kr];
        match fit_ramp_or_clamp(ramp, level, noise, &self.params) {
            Shape::Clamp {
                ramp: r,
                plateau: (force, error, uncertainty),
                lifetime,
            } => {
                ev.rupture_force = force;
                ev.rupture_force_error = error;
                ev.rupture_force_uncertainty = uncertainty;
                ev.clamp_force = force;
                ev.clamp_force_error = error;
                ev.clamp_force_uncertainty = uncertainty;
                ev.lifetime = lifetime;
                if let Some(r) = r {
                    ev.loading_rate = r.slope;
                    ev.loading_rate_error = r.slope_error;
                }
            }
            Shape::Ramp(Some(r)) => {
                ev.loading_rate = r.slope;
                ev.loading_rate_error = r.slope_error;
                ev.rupture_force = r.end_value;
                ev.rupture_force_error = r.end_error;
                ev.rupture_force_uncertainty = r.end_uncertainty;
            }
            Shape::Ramp(None) => {
                let p = pts[kr];
                ev.rupture_force = p.f;
                ev.rupture_force_error = p.e;
                ev.rupture_force_uncertainty = p.u;
            }
        }
        ev
    }
}

/// The level of a contact's impingement plateau: from its 10th percentile
/// (the most compressive part), the mean of the samples within
/// [`PLATEAU_BAND`] noise about it, four times.
fn plateau_level(contact: &[Pt], noise: f64) -> f64 {
    let mut f: Vec<f64> = contact.iter().map(|p| p.f).collect();
    f.sort_by(f64::total_cmp);
    // From the 10th percentile (the most compressive part), to the mean of
    // the samples within the band about it, four times.
    let mut center = f[(f.len() - 1) / 10];
    for _ in 0..4 {
        let (mut sum, mut n) = (0.0, 0usize);
        for p in contact {
            if (p.f - center).abs() <= PLATEAU_BAND * noise {
                sum += p.f;
                n += 1;
            }
        }
        if n == 0 {
            break;
        }
        center = sum / n as f64;
    }
    center
}

/// Mean force, mean model bound, mean calibration uncertainty (fully
/// correlated between samples: the mean of theirs, not over sqrt(n)) and
/// mean (finite) contact radius of samples.
fn mean_stats<'a>(pts: impl Iterator<Item = &'a Pt>) -> (f64, f64, f64, f64) {
    let chosen: Vec<&Pt> = pts.collect();
    if chosen.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN, f64::NAN);
    }
    let n = chosen.len() as f64;
    let force = chosen.iter().map(|p| p.f).sum::<f64>() / n;
    let error = chosen.iter().map(|p| p.e).sum::<f64>() / n;
    let uncertainty = chosen.iter().map(|p| p.u).sum::<f64>() / n;
    let rcs: Vec<f64> = chosen
        .iter()
        .map(|p| p.rc)
        .filter(|r| r.is_finite())
        .collect();
    let rc = if rcs.is_empty() {
        f64::NAN
    } else {
        rcs.iter().sum::<f64>() / rcs.len() as f64
    };
    (force, error, uncertainty, rc)
}

/// Where a line through `seg` (least squares) crosses `level`, for the
/// start of a contact (the force falling) or its end (rising): within the
/// segment, or beyond its level side by at most the time the line takes
/// to rise from the edge sample's distance to the level plus `margin` (N);
/// `None` without a usable line (fewer than 2 samples, the wrong slope, too
/// far out).
fn crossing(seg: &[Pt], level: f64, margin: f64, start: bool) -> Option<i64> {
    if seg.len() < 2 {
        return None;
    }
    let (first, last) = (seg[0].t, seg[seg.len() - 1].t);
    let (slope, t_mean, f_mean) = fit_line_any(seg, first)?;
    if (start && !(slope < 0.0)) || (!start && !(slope > 0.0)) {
        return None;
    }
    let t = t_mean + (level - f_mean) / slope; // s from `first`
    let span = ns_to_secs(last - first);
    let edge = if start { seg[0] } else { seg[seg.len() - 1] };
    let reach = ((edge.f - level).abs() + margin) / slope.abs();
    let (lo, hi) = if start {
        (-reach, span)
    } else {
        (0.0, span + reach)
    };
    (t >= lo && t <= hi).then(|| first + secs_to_ns(t))
}

/// When the least-squares line through `seg` has force `f` (ns), if it has
/// a slope.
fn line_time_at(seg: &[Pt], f: f64) -> Option<i64> {
    if seg.len() < 2 {
        return None;
    }
    let t0 = seg[0].t;
    let (slope, t_mean, f_mean) = fit_line_any(seg, t0)?;
    let t = t_mean + (f - f_mean) / slope;
    (slope != 0.0 && t.is_finite() && t.abs() < 1e6).then(|| t0 + secs_to_ns(t))
}

/// Slope (N/s), mean time (s from `t0`) and mean force of the least-squares
/// line through 2 or more samples.
fn fit_line_any(pts: &[Pt], t0: i64) -> Option<(f64, f64, f64)> {
    let n = pts.len() as f64;
    let xm = pts.iter().map(|p| ns_to_secs(p.t - t0)).sum::<f64>() / n;
    let fm = pts.iter().map(|p| p.f).sum::<f64>() / n;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for p in pts {
        let x = ns_to_secs(p.t - t0) - xm;
        sxx += x * x;
        sxy += x * (p.f - fm);
    }
    (sxx > 0.0).then(|| (sxy / sxx, xm, fm))
}

/// A line fitted to force against time (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Line {
    /// N/s and its model bound.
    slope: f64,
    slope_error: f64,
    /// The line at the last sample (N), its model bound and its calibration
    /// uncertainty.
    end_value: f64,
    end_error: f64,
    end_uncertainty: f64,
    /// The line's mean time (s from the first sample) and mean force (N).
    t_mean: f64,
    f_mean: f64,
}

enum Shape {
    Ramp(Option<Line>),
    Clamp {
        ramp: Option<Line>,
        /// Mean force, model bound, calibration uncertainty.
        plateau: (f64, f64, f64),
        lifetime: f64,
    },
}

/// Least-squares line through `pts` (time from `t0`), with the model
/// bounds carried through its weights; `None` for fewer than 3 samples.
fn fit_line(pts: &[Pt], t0: i64) -> Option<Line> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let x: Vec<f64> = pts.iter().map(|p| ns_to_secs(p.t - t0)).collect();
    let nf = n as f64;
    let xm = x.iter().sum::<f64>() / nf;
    let fm = pts.iter().map(|p| p.f).sum::<f64>() / nf;
    let sxx: f64 = x.iter().map(|xi| (xi - xm) * (xi - xm)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let sxy: f64 = x
        .iter()
        .zip(pts)
        .map(|(xi, p)| (xi - xm) * (p.f - fm))
        .sum();
    let slope = sxy / sxx;
    let xe = x[n - 1];
    let mut slope_error = 0.0;
    let mut end_error = 0.0;
    // The calibration errors u_i z share one z: the line's end value is off
    // by sum w_i u_i z, signed weights, so its sigma is the fitted line of
    // the u_i at the end (no sqrt(n), no |w_i|).
    let mut end_uncertainty = 0.0;
    for (xi, p) in x.iter().zip(pts) {
        let v = (xi - xm) / sxx;
        let w = 1.0 / nf + (xe - xm) * v;
        slope_error += v.abs() * p.e;
        end_error += w.abs() * p.e;
        end_uncertainty += w * p.u;
    }
    Some(Line {
        slope,
        slope_error,
        end_value: fm + slope * (xe - xm),
        end_error,
        end_uncertainty: end_uncertainty.abs(),
        t_mean: xm,
        f_mean: fm,
    })
}

/// Prefix sums of x, x^2, y, y^2, xy (y in units of the noise about the level).
struct Prefix {
    x: Vec<f64>,
    xx: Vec<f64>,
    y: Vec<f64>,
    yy: Vec<f64>,
    xy: Vec<f64>,
}

impl Prefix {
    fn new(xs: &[f64], ys: &[f64]) -> Prefix {
        let n = xs.len();
        let mut p = Prefix {
            x: vec![0.0; n + 1],
            xx: vec![0.0; n + 1],
            y: vec![0.0; n + 1],
            yy: vec![0.0; n + 1],
            xy: vec![0.0; n + 1],
        };
        for i in 0..n {
            let (x, y) = (xs[i], ys[i]);
            p.x[i + 1] = p.x[i] + x;
            p.xx[i + 1] = p.xx[i] + x * x;
            p.y[i + 1] = p.y[i] + y;
            p.yy[i + 1] = p.yy[i] + y * y;
            p.xy[i + 1] = p.xy[i] + x * y;
        }
        p
    }

    /// Sums over `a..b`: n, x, xx, y, yy, xy.
    fn sums(&self, a: usize, b: usize) -> [f64; 6] {
        [
            (b - a) as f64,
            self.x[b] - self.x[a],
            self.xx[b] - self.xx[a],
            self.y[b] - self.y[a],
            self.yy[b] - self.yy[a],
            self.xy[b] - self.xy[a],
        ]
    }

    /// Residual sum of squares of a line over `a..b`.
    fn sse_line(&self, a: usize, b: usize) -> f64 {
        let [n, sx, sxx, sy, syy, sxy] = self.sums(a, b);
        let cxx = sxx - sx * sx / n;
        let cyy = syy - sy * sy / n;
        let cxy = sxy - sx * sy / n;
        if cxx > 0.0 {
            (cyy - cxy * cxy / cxx).max(0.0)
        } else {
            cyy.max(0.0)
        }
    }

    /// Residual sum of squares of a constant over `a..b`.
    fn sse_const(&self, a: usize, b: usize) -> f64 {
        let [n, _, _, sy, syy, _] = self.sums(a, b);
        (syy - sy * sy / n).max(0.0)
    }

    /// Slope of a line over `a..b` and its standard error for unit noise.
    fn slope(&self, a: usize, b: usize) -> (f64, f64) {
        let [n, sx, sxx, sy, _, sxy] = self.sums(a, b);
        let cxx = sxx - sx * sx / n;
        let cxy = sxy - sx * sy / n;
        if cxx > 0.0 {
            (cxy / cxx, 1.0 / cxx.sqrt())
        } else {
            (f64::NAN, f64::INFINITY)
        }
    }
}

/// Rule 5: the samples from the contact's end to the rupture as one ramp,
/// or as a ramp up to a clamp.
fn fit_ramp_or_clamp(pts: &[Pt], level: f64, noise: f64, params: &EventParams) -> Shape {
    let n = pts.len();
    let t0 = pts[0].t;
    let line = fit_line(pts, t0);
    if n < 6 {
        return Shape::Ramp(line);
    }
    let xs: Vec<f64> = pts.iter().map(|p| ns_to_secs(p.t - t0)).collect();
    let ys: Vec<f64> = pts.iter().map(|p| (p.f - level) / noise).collect();
    let pre = Prefix::new(&xs, &ys);
    let sse1 = pre.sse_line(0, n);
    let t_end = xs[n - 1];
    // Plateau b..n: at least clamp_min_duration and 3 samples; ramp 0..b: at least 3.
    let mut best: Option<(usize, f64)> = None;
    for (b, &xb) in xs.iter().enumerate().take(n - 2).skip(3) {
        if t_end - xb < params.clamp_min_duration * (1.0 - 1e-9) {
            break;
        }
        let sse2 = pre.sse_line(0, b) + pre.sse_const(b, n);
        if best.is_none_or(|(_, s)| sse2 < s) {
            best = Some((b, sse2));
        }
    }
    let Some((b, sse2)) = best else {
        return Shape::Ramp(line);
    };
    let gain = (sse1 - sse2).max(0.0).sqrt();
    let (ramp_slope, _) = pre.slope(0, b);
    let (plateau_slope, plateau_se) = pre.slope(b, n);
    let [np, _, _, sy, _, _] = pre.sums(b, n);
    let plateau_level = sy / np;
    let flat = plateau_slope.abs() <= 0.25 * ramp_slope.abs() + 3.0 * plateau_se;
    let is_clamp = gain >= params.clamp_threshold
        && ramp_slope > 0.0
        && plateau_level > params.bond_threshold
        && flat;
    if !is_clamp {
        return Shape::Ramp(line);
    }
    let plateau_pts = &pts[b..];
    let m = plateau_pts.len() as f64;
    let force = plateau_pts.iter().map(|p| p.f).sum::<f64>() / m;
    let error = plateau_pts.iter().map(|p| p.e).sum::<f64>() / m;
    // Fully correlated between the samples: the mean, not over sqrt(m).
    let uncertainty = plateau_pts.iter().map(|p| p.u).sum::<f64>() / m;
    let ramp = fit_line(&pts[..b], t0);
    // Where the ramp's line meets the plateau: the start of the clamp.
    let start = match ramp {
        Some(r) if r.slope > 0.0 => (r.t_mean + (force - r.f_mean) / r.slope).clamp(0.0, t_end),
        _ => xs[b],
    };
    Shape::Clamp {
        ramp,
        plateau: (force, error, uncertainty),
        lifetime: t_end - start,
    }
}

#[cfg(test)]
mod tests;
