//! The table tier on the sample path: the interval search and the cubic
//! Hermite evaluations, with nothing allocated and no division but one.
//!
//! Every interval of a [`Table`] is turned once, at the build, into a
//! [`Piece`]: its cubics as power series in t = (dD - x0) / h, the force's
//! and the four reported columns', next to the interval's measured midpoint
//! error. A lookup then reads one record of three cache lines and runs
//! Horner's rule, instead of gathering two entries of twelve columns and
//! forming the Hermite basis with its divisions (the basis in
//! [`super::table::Basis`] stays for the build, where the midpoints are
//! checked).

use super::table::{Hint, Table, TableValue};

/// One interval of a table, ready for evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Piece {
    pub(super) x0: f64,
    pub(super) h: f64,
    inv_h: f64,
    /// Force (N) at the build pressure: c0 + c1 t + c2 t^2 + c3 t^3.
    force: [f64; 4],
    /// Contact radius, tension, curvature radius, projection length.
    columns: [[f64; 4]; 4],
    /// |Hermite - exact| at the midpoint (N).
    midpoint_error: f64,
}

/// The power-series coefficients of the cubic Hermite interpolant with
/// values y0, y1 and slopes (per unit of dD) d0, d1 over an interval of
/// width h.
fn power_series(y0: f64, y1: f64, d0: f64, d1: f64, h: f64) -> [f64; 4] {
    let (m0, m1) = (h * d0, h * d1);
    let dy = y1 - y0;
    [y0, m0, 3.0 * dy - 2.0 * m0 - m1, -2.0 * dy + m0 + m1]
}

#[inline(always)]
fn horner(c: &[f64; 4], t: f64) -> f64 {
    ((c[3] * t + c[2]) * t + c[1]) * t + c[0]
}

/// d/dt of [`horner`]'s cubic.
#[inline(always)]
fn horner_slope(c: &[f64; 4], t: f64) -> f64 {
    (3.0 * c[3] * t + 2.0 * c[2]) * t + c[1]
}

impl Piece {
    #[inline(always)]
    pub(super) fn t(&self, deflection: f64) -> f64 {
        (deflection - self.x0) * self.inv_h
    }

    /// Force (N) and df/dD (N/m) at t, at the build pressure.
    #[inline(always)]
    pub(super) fn force_and_stiffness(&self, t: f64) -> (f64, f64) {
        (
            horner(&self.force, t),
            horner_slope(&self.force, t) * self.inv_h,
        )
    }
}

/// The pieces of a table whose columns and slopes are filled.
pub(super) fn pieces(table: &Table) -> Vec<Piece> {
    let x = &table.deflection;
    (0..x.len().saturating_sub(1))
        .map(|i| {
            let h = x[i + 1] - x[i];
            let cubic = |v: &[f64], d: &[f64]| power_series(v[i], v[i + 1], d[i], d[i + 1], h);
            let (f, k) = (&table.force, &table.stiffness);
            Piece {
                x0: x[i],
                h,
                inv_h: 1.0 / h,
                force: cubic(f, k),
                columns: [
                    cubic(&table.contact_radius, &table.slopes[0]),
                    cubic(&table.tension, &table.slopes[1]),
                    cubic(&table.curvature_radius, &table.slopes[2]),
                    cubic(&table.projection_length, &table.slopes[3]),
                ],
                midpoint_error: table.midpoint_error[i],
            }
        })
        .collect()
}

/// The interval of the ascending nodes `x` holding v, if inside them: the
/// hinted one or a neighbour (samples of a ramp or a hold fall there), else
/// a binary search. A node belongs to the interval it starts, the last node
/// to the last interval.
#[inline]
pub(super) fn locate_in(x: &[f64], hint: &Hint, v: f64) -> Option<usize> {
    let n = x.len();
    if n < 2 || !(v >= x[0] && v <= x[n - 1]) {
        return None;
    }
    let inside = |i: usize| x[i] <= v && (v < x[i + 1] || i == n - 2);
    let guess = hint.get().min(n - 2);
    for i in [guess, guess + 1, guess.wrapping_sub(1)] {
        if i <= n - 2 && inside(i) {
            hint.set(i);
            return Some(i);
        }
    }
    let i = x.partition_point(|&d| d <= v).saturating_sub(1).min(n - 2);
    hint.set(i);
    Some(i)
}

impl Table {
    /// The interval holding dD, if inside the table.
    #[inline]
    pub(super) fn locate(&self, deflection: f64) -> Option<usize> {
        locate_in(&self.deflection, &self.hint, deflection)
    }

    /// Force and df/dD at dD, rescaled to `pressure`; None outside.
    #[inline]
    pub(super) fn force_and_stiffness(&self, deflection: f64, pressure: f64) -> Option<(f64, f64)> {
        let piece = &self.pieces[self.locate(deflection)?];
        let (f, k) = piece.force_and_stiffness(piece.t(deflection));
        let scale = pressure / self.pressure;
        Some((f * scale, k * scale))
    }

    /// Interpolated state at dD for pressure `pressure` (constant-area
    /// scaling: force, stiffness and tension scale with dp), with the
    /// interpolation's error bound (N).
    #[inline(always)]
    pub fn interpolate(&self, deflection: f64, pressure: f64) -> Option<TableValue> {
        let i = self.locate(deflection)?;
        Some(self.value_at(i, self.pieces[i].t(deflection), pressure))
    }

    /// [`Table::interpolate`] at t of interval i.
    #[inline(always)]
    pub(super) fn value_at(&self, i: usize, t: f64, pressure: f64) -> TableValue {
        let piece = &self.pieces[i];
        let (force, stiffness) = piece.force_and_stiffness(t);
        // The cubic Hermite error is f''''(xi)/4! (x-x0)^2 (x-x1)^2, largest
        // mid-interval; scale the measured midpoint error by that shape and
        // a safety factor of 2, and add the nodes' own (exact-tier) error.
        let shape = 16.0 * t * t * (1.0 - t) * (1.0 - t);
        let scale = pressure / self.pressure;
        let floor = self.deflection_error * self.k_linear.max(stiffness.abs());
        let bound = 2.0 * piece.midpoint_error * shape + self.node_error * force.abs() + floor;
        let [rc, tension, curvature, projection] = &piece.columns;
        TableValue {
            index: i,
            force: force * scale,
            stiffness: stiffness * scale,
            contact_radius: horner(rc, t),
            tension: horner(tension, t) * scale,
            curvature_radius: horner(curvature, t),
            projection_length: horner(projection, t),
            error_bound: bound * scale,
        }
    }

    /// The interval and t whose X = dD + f/k is `displacement`, with
    /// `nodes` from [`Table::node_displacements`] (`hint` remembers the
    /// interval): X grows with dD wherever 1 + (df/dD)/k > 0, so the
    /// interval is found among the nodes, and Newton on its cubic from the
    /// linear interpolation in X settles t.
    pub(super) fn deflection_for(
        &self,
        nodes: &[f64],
        hint: &Hint,
        displacement: f64,
        series_stiffness: f64,
        pressure: f64,
    ) -> Option<(usize, f64)> {
        let i = locate_in(nodes, hint, displacement)?;
        let piece = &self.pieces[i];
        let c = (pressure / self.pressure) / series_stiffness;
        let target = displacement - piece.x0;
        let mut t = (displacement - nodes[i]) / (nodes[i + 1] - nodes[i]);
        let f = &piece.force;
        for _ in 0..20 {
            let g = piece.h * t + c * horner(f, t) - target;
            let slope = piece.h + c * horner_slope(f, t);
            let step = g / slope;
            t = (t - step).clamp(0.0, 1.0);
            // dD to 1e-13 relative, as far as X's rounding lets it settle:
            // the step just taken, or the error Newton leaves after it,
            // |g''| step^2 / (2 |g'|) (g a cubic: no more steps needed).
            let curvature = c * (6.0 * f[3] * t + 2.0 * f[2]);
            let left = step
                .abs()
                .min(0.5 * (curvature * step * step / slope).abs());
            if left * piece.h <= 1e-13 * (piece.x0 + piece.h * t).abs() + 1e-20 {
                return Some((i, t));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The power series is the Hermite interpolant: the basis form at
    /// points of the interval, value and slope.
    #[test]
    fn power_series_matches_the_hermite_basis() {
        let (x0, x1) = (2.0e-7, 2.6e-7);
        let (y0, y1, d0, d1) = (3.1e-11, 4.4e-11, 2.0e-4, 2.5e-4);
        let c = power_series(y0, y1, d0, d1, x1 - x0);
        for k in 0..=10 {
            let x = x0 + (x1 - x0) * k as f64 / 10.0;
            let t = (x - x0) / (x1 - x0);
            let (v, s) = super::super::table::hermite(x, x0, x1, y0, y1, d0, d1);
            assert!((horner(&c, t) - v).abs() <= 1e-15 * v.abs(), "{k}");
            let slope = horner_slope(&c, t) / (x1 - x0);
            assert!((slope - s).abs() <= 1e-12 * s.abs(), "{k}: {slope} {s}");
        }
    }

    #[test]
    fn locate_in_finds_the_interval_from_any_hint() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        for start in 0..6 {
            for (v, want) in [(0.0, 0), (0.5, 0), (1.0, 1), (3.5, 3), (4.0, 3)] {
                let hint = Hint::default();
                hint.set(start);
                assert_eq!(locate_in(&x, &hint, v), Some(want), "hint {start}, v {v}");
            }
        }
        let hint = Hint::default();
        assert_eq!(locate_in(&x, &hint, -0.1), None);
        assert_eq!(locate_in(&x, &hint, 4.1), None);
        assert_eq!(locate_in(&x, &hint, f64::NAN), None);
    }
}
