//! Tables over pressure for a scene whose curve moves with it (K_A,
//! adhesion): where each is, which serve a pressure, and the state between
//! two of them.

use super::*;

/// Tables at several pressures of a scene whose curve moves with the
/// pressure (K_A, adhesion: [`crate::model::ModelScene::shape_scales_with_pressure`]
/// is false). Between two of them the force at a deflection is interpolated
/// linearly in pressure; the error of that is measured where a table is
/// added inside a gap (the new table against the interpolation of its
/// neighbours), and the gaps it leaves are bounded by that measurement
/// (linear interpolation errors go as the square of the gap: a quarter,
/// times a safety factor of 2).
#[derive(Clone, Debug, Default)]
pub(super) struct Slices {
    /// Sorted by pressure.
    pub(super) tables: Vec<Table>,
    /// Per gap between tables i and i + 1: the largest relative error of the
    /// interpolation in pressure (at the gap's middle), or None where no
    /// measurement bounds it yet.
    pub(super) gaps: Vec<Option<f64>>,
}

/// Widest step in pressure (relative) by which the slices grow outwards.
pub(super) const SLICE_STEP: f64 = 0.02;
/// Gaps narrower than this (relative) are not split further.
pub(super) const MIN_GAP: f64 = 1e-4;
/// Interpolation in pressure is refined until its bound is below this
/// (relative to the force).
pub(super) const PRESSURE_TARGET: f64 = 1e-6;
/// At most this many tables are kept (the farthest from the pressure in use
/// go first).
pub(super) const MAX_SLICES: usize = 48;

/// How the tables serve the pressure in use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum View {
    /// No table for this pressure: the exact tier serves it.
    None,
    /// One table, at this pressure or rescaled to it.
    One(usize),
    /// Between tables `lo` and `lo + 1`, a fraction `t` of the way, with
    /// the relative bound of the interpolation in pressure there.
    Between { lo: usize, t: f64, bound: f64 },
}

impl Slices {
    pub(super) fn view(&self, pressure: f64) -> View {
        let n = self.tables.len();
        if n == 0 {
            return View::None;
        }
        let i = self.tables.partition_point(|t| t.pressure < pressure);
        if i < n && self.tables[i].pressure == pressure {
            return View::One(i);
        }
        if i == 0 || i == n {
            return View::None;
        }
        let lo = i - 1;
        let (a, b) = (self.tables[lo].pressure, self.tables[i].pressure);
        let t = (pressure - a) / (b - a);
        match self.gaps[lo] {
            Some(mid) => View::Between {
                lo,
                t,
                bound: mid * 4.0 * t * (1.0 - t),
            },
            None => View::None,
        }
    }

    /// The pressure of the table that would serve `pressure` better, if any.
    pub(super) fn wanted(&self, pressure: f64) -> Option<f64> {
        let n = self.tables.len();
        let (first, last) = (self.tables.first()?.pressure, self.tables.last()?.pressure);
        if pressure > last {
            return Some(if pressure > last * (1.0 + SLICE_STEP) {
                pressure
            } else {
                last * (1.0 + SLICE_STEP)
            });
        }
        if pressure < first {
            return Some(if pressure < first * (1.0 - SLICE_STEP) {
                pressure
            } else {
                first * (1.0 - SLICE_STEP)
            });
        }
        let i = self.tables.partition_point(|t| t.pressure < pressure);
        if i < n && self.tables[i].pressure == pressure {
            return None;
        }
        let (a, b) = (self.tables[i - 1].pressure, self.tables[i].pressure);
        let coarse = match self.gaps[i - 1] {
            None => true,
            Some(bound) => bound > PRESSURE_TARGET,
        };
        (coarse && b - a > MIN_GAP * a).then_some(0.5 * (a + b))
    }

    /// Adds a table; inside a gap, measures that gap's interpolation error.
    pub(super) fn insert(&mut self, table: Table, in_use: f64) {
        let p = table.pressure;
        let i = self.tables.partition_point(|t| t.pressure < p);
        if i < self.tables.len() && self.tables[i].pressure == p {
            self.tables[i] = table;
            return;
        }
        let n = self.tables.len();
        if i == 0 || i == n {
            self.tables.insert(i, table);
            self.gaps.insert(i.min(self.gaps.len()), None);
        } else {
            let (a, b) = (&self.tables[i - 1], &self.tables[i]);
            let t = (p - a.pressure) / (b.pressure - a.pressure);
            let coarse = interpolation_error(a, b, &table, t);
            // The linear interpolant's error at fraction t of a gap of width
            // h is C t (1 - t) h^2; the halves left have widths t h and
            // (1 - t) h, so their largest errors are C (t h)^2 / 4 and
            // C ((1 - t) h)^2 / 4, here with a safety factor of 2.
            let c = coarse / (t * (1.0 - t)).max(1e-12);
            let left = coarse.is_finite().then(|| 2.0 * c * t * t / 4.0);
            let right = coarse
                .is_finite()
                .then(|| 2.0 * c * (1.0 - t) * (1.0 - t) / 4.0);
            self.tables.insert(i, table);
            self.gaps[i - 1] = left;
            self.gaps.insert(i, right);
        }
        while self.tables.len() > MAX_SLICES {
            let (first, last) = (
                self.tables[0].pressure,
                self.tables[self.tables.len() - 1].pressure,
            );
            if (in_use - first).abs() > (last - in_use).abs() {
                self.tables.remove(0);
                self.gaps.remove(0);
            } else {
                self.tables.pop();
                self.gaps.pop();
            }
        }
    }
}

/// The largest error, relative to the force, of interpolating tables `a`
/// and `b` linearly in pressure at fraction `t`, measured against `mid`
/// (built there) at its nodes inside all three ranges. Infinite where they
/// share no range.
pub(super) fn interpolation_error(a: &Table, b: &Table, mid: &Table, t: f64) -> f64 {
    let p = mid.pressure;
    let floor = mid.k_linear * 1e-3 * mid.length;
    let mut worst: f64 = 0.0;
    let mut seen = 0;
    for (&d, &f) in mid.deflection.iter().zip(&mid.force) {
        let (Some(va), Some(vb)) = (a.interpolate(d, p), b.interpolate(d, p)) else {
            continue;
        };
        let g = (1.0 - t) * va.force + t * vb.force;
        worst = worst.max((g - f).abs() / f.abs().max(floor));
        seen += 1;
    }
    if seen == 0 {
        f64::INFINITY
    } else {
        worst
    }
}

/// What serves a pressure: one table that rescales with dp, or tables over
/// pressure.
#[derive(Clone, Debug)]
pub(super) enum Tables {
    /// The exact tier alone needs none.
    None,
    /// Constant area, no adhesion: one table for every pressure.
    Scaled(Box<Table>),
    Slices(Slices),
}

/// The state at dD between tables `a` and `b` (a fraction `t` of the way in
/// pressure), both rescaled to `pressure` and combined linearly, with both
/// tables' bounds and the pressure interpolation's (`bound`, relative).
pub(super) fn between(
    a: &Table,
    b: &Table,
    t: f64,
    bound: f64,
    d: f64,
    pressure: f64,
) -> Option<TableValue> {
    let (va, vb) = (a.interpolate(d, pressure)?, b.interpolate(d, pressure)?);
    let mix = |x: f64, y: f64| (1.0 - t) * x + t * y;
    let force = mix(va.force, vb.force);
    let floor =
        mix(a.k_linear, b.k_linear) * (pressure / mix(a.pressure, b.pressure)) * 1e-3 * a.length;
    Some(TableValue {
        index: va.index,
        force,
        stiffness: mix(va.stiffness, vb.stiffness),
        contact_radius: mix(va.contact_radius, vb.contact_radius),
        tension: mix(va.tension, vb.tension),
        curvature_radius: mix(va.curvature_radius, vb.curvature_radius),
        projection_length: mix(va.projection_length, vb.projection_length),
        error_bound: mix(va.error_bound, vb.error_bound) + bound * force.abs().max(floor),
    })
}

/// The dD whose X = dD + f(dD)/k is `displacement`, f from `at` (force and
/// df/dD), inside the range both tables cover: X grows with dD there
/// (1 + (df/dD)/k > 0 before a snap), so a bracketed Newton finds it.
/// `start` (table a's own answer: the tables differ by a step in pressure)
/// is tried first, Newton alone from there, which settles in a few steps
/// without leaving the intervals the lookups' hints hold.
pub(super) fn series_deflection(
    a: &Table,
    b: &Table,
    displacement: f64,
    k_series: f64,
    start: Option<f64>,
    at: impl Fn(f64) -> Option<(f64, f64)>,
) -> Option<f64> {
    let (a0, a1) = a.range();
    let (b0, b1) = b.range();
    let (mut lo, mut hi) = (a0.max(b0), a1.min(b1));
    let x = |d: f64| at(d).map(|(f, k)| (d + f / k_series - displacement, 1.0 + k / k_series));
    if let Some(mut d) = start.filter(|d| (lo..=hi).contains(d)) {
        for _ in 0..8 {
            let Some((g, slope)) = x(d) else { break };
            let next = d - g / slope;
            if !(slope > 0.0 && (lo..=hi).contains(&next)) {
                break;
            }
            if (next - d).abs() <= 1e-13 * d.abs() + 1e-22 {
                return Some(next);
            }
            d = next;
        }
    }
    let (glo, _) = x(lo)?;
    let (ghi, _) = x(hi)?;
    if !(glo <= 0.0 && ghi >= 0.0) {
        return None;
    }
    let mut d = lo + (hi - lo) * (-glo / (ghi - glo));
    for _ in 0..60 {
        let (g, slope) = x(d)?;
        if g == 0.0 {
            return Some(d);
        }
        if g < 0.0 {
            lo = d;
        } else {
            hi = d;
        }
        let newton = d - g / slope;
        let next = if slope > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - d).abs() <= 1e-13 * d.abs() + 1e-22 {
            return Some(next);
        }
        d = next;
    }
    Some(d)
}
