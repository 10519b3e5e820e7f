//! The cell's own force-deflection curve at one suction pressure, and the
//! series-spring problem of a cantilever pushed by it.
//!
//! The curve f(dD) does not depend on the cantilever: it is built once per
//! pressure (a [`Table`] of the exact solver at a tight target) and every
//! trial k of the fit solves a scalar equation on it.

use crate::model::{ModelError, ModelScene, SolveOptions, Solver};
use crate::tiers::{Table, TableOptions};

/// Points between the table's inner end and the point contact, log-spaced:
/// the table leaves the last 1e-4 of the push range to the exact tier
/// (f ~ dD / ln|dD| at a free point contact, which no cubic follows), and
/// the fit needs f there too (every curve starts at its contact point).
const INNER_POINTS: i32 = 16;

/// f(dD) of one scene at one pressure over the push branch, dD in [lo, 0].
#[derive(Clone, Debug)]
pub struct CellCurve {
    pressure: f64,
    table: Table,
    /// (dD, f) from the table's inner end to the point contact (0, 0),
    /// ascending; f/dD linear in ln|dD| between them.
    inner: Vec<(f64, f64)>,
    lo: f64,
    hi: f64,
    /// f and dD at the push end (the table's outer end).
    push_end: (f64, f64),
}

/// Where the series-spring problem has its root: the cantilever's deflection
/// and what the fit needs of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeriesPoint {
    /// The cantilever's deflection delta = -f / k (m, >= 0 in contact).
    pub deflection: f64,
    /// The cell's deflection dD = delta - u (m, <= 0).
    pub cell_deflection: f64,
    /// The cell's local stiffness s = df/dD there (N/m).
    pub stiffness: f64,
}

impl SeriesPoint {
    /// d delta / dk at fixed compression u: from X = dD + f/k with X = -u
    /// fixed, d(dD)/dk = f / (k (k + s)), so d delta / dk = f / (k (k + s))
    /// = -delta / (k + s) (a stiffer cantilever deflects less).
    pub fn d_stiffness(&self, k: f64) -> f64 {
        -self.deflection / (k + self.stiffness)
    }

    /// d delta / du = s / (k + s): the share of a piezo step the cantilever
    /// takes (d delta / dp_c is its negative, u = piezo - p_c).
    pub fn d_compression(&self, k: f64) -> f64 {
        self.stiffness / (k + self.stiffness)
    }
}

/// Why a sample has no model value.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SeriesError {
    /// The compression would push the cell past the end of its branch (the
    /// pipette face): no state of the model.
    #[error("the push at u = {compression:e} m with k = {stiffness:e} N/m goes past the cell's push limit ({limit_force:e} N)")]
    PastPushLimit {
        compression: f64,
        stiffness: f64,
        limit_force: f64,
    },
}

impl CellCurve {
    /// The curve of `scene` (its series spring dropped: that is what the fit
    /// finds) at suction `pressure`, interpolation target `target`
    /// (relative force error, e.g. 1e-9).
    pub fn build(scene: &ModelScene, pressure: f64, target: f64) -> Result<CellCurve, ModelError> {
        let scene = ModelScene {
            series_stiffness: 0.0,
            ..*scene
        };
        let solver = Solver::new(&scene, pressure, SolveOptions::default())?;
        let q = crate::tiers::quadrature(&scene, pressure, SolveOptions::default())?;
        let table = Table::build(
            &q,
            &solver,
            q.zero_force_geometry().k_eq29(),
            TableOptions {
                target,
                ..TableOptions::default()
            },
        )?;
        let (lo, hi) = table.range();
        if !(lo < hi && hi <= 0.0) {
            return Err(ModelError::InvalidInput {
                quantity: "contact",
                value: hi,
                limit: "fit-stiffness needs a scene that pushes (free contact)".into(),
            });
        }
        let at = |d: f64| table.interpolate(d, pressure).map(|v| v.force);
        let mut inner = vec![(hi, at(hi).expect("the table's end is inside it"))];
        if hi < 0.0 {
            for j in 1..=INNER_POINTS {
                let d = hi * 10f64.powf(-0.5 * f64::from(j));
                // A solve that fails this near the point contact only
                // widens one linear piece.
                if let Ok(s) = q.solve_deflection(d) {
                    if s.force < 0.0 && s.force > inner.last().expect("seeded").1 {
                        inner.push((s.deflection, s.force));
                    }
                }
            }
            inner.push((0.0, 0.0));
        }
        let push_end = (at(lo).expect("the table's end is inside it"), lo);
        Ok(CellCurve {
            pressure,
            table,
            inner,
            lo,
            hi,
            push_end,
        })
    }

    /// The suction (Pa) the curve is for.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// The deflections covered: from the push end to 0 (the point contact).
    pub fn range(&self) -> (f64, f64) {
        (self.lo, 0.0)
    }

    /// f (N, <= 0) and df/dD (N/m) at the cell's deflection dD in [lo, 0].
    pub fn force(&self, deflection: f64) -> Option<(f64, f64)> {
        if !(deflection >= self.lo && deflection <= 0.0) {
            return None;
        }
        if deflection <= self.hi {
            let v = self.table.interpolate(deflection, self.pressure)?;
            return Some((v.force, v.stiffness));
        }
        // f/dD is smooth in ln|dD| near the point contact (f ~ dD / ln|dD|):
        // interpolate it linearly there; f = dD q(L), df/dD = q + dq/dL.
        let n = self.inner.len();
        let i = self
            .inner
            .partition_point(|p| p.0 <= deflection)
            .clamp(1, n - 1);
        let ((d0, f0), (d1, f1)) = (self.inner[i - 1], self.inner[i]);
        let (q0, l0) = (f0 / d0, (-d0).ln());
        if d1 == 0.0 || deflection == 0.0 {
            // Closer to the contact than the last exact point (1e-8 of the
            // table's inner end): f/dD held at its last value.
            return Some((q0 * deflection, q0));
        }
        let (q1, l1) = (f1 / d1, (-d1).ln());
        let slope = (q1 - q0) / (l1 - l0);
        let q = q0 + slope * ((-deflection).ln() - l0);
        Some((q * deflection, q + slope))
    }

    /// The series-spring problem (DESIGN: X = dD + f/k): a cell compressed by
    /// u = piezo - p_c > 0 against a cantilever of stiffness k, X = -u;
    /// the cantilever takes delta = -f/k, the cell dD = delta - u.
    /// Out of contact (u <= 0) delta = 0. Safeguarded Newton on
    /// h(dD) = dD + f(dD)/k + u, increasing (h' = 1 + s/k > 0 on the push
    /// branch), bracketed by h(-u) = f(-u)/k <= 0 and h(0) = u > 0.
    pub fn series(&self, compression: f64, k: f64) -> Result<SeriesPoint, SeriesError> {
        if !(compression > 0.0) {
            return Ok(SeriesPoint {
                deflection: 0.0,
                cell_deflection: 0.0,
                stiffness: 0.0,
            });
        }
        let u = compression;
        let h = |d: f64| self.force(d).map(|(f, s)| (d + f / k + u, f, s));
        let mut a = -u;
        if a < self.lo {
            a = self.lo;
            let (ha, _, _) = h(a).expect("inside the curve");
            if ha > 0.0 {
                return Err(SeriesError::PastPushLimit {
                    compression: u,
                    stiffness: k,
                    limit_force: self.push_end.0,
                });
            }
        }
        let mut b = 0.0;
        let mut d = a;
        let tol = 1e-13 * u + 1e-20;
        for _ in 0..100 {
            let (hd, f, s) = h(d).expect("inside the bracket");
            if hd == 0.0 {
                return Ok(self.point(d, f, s, k));
            }
            if hd < 0.0 {
                a = d;
            } else {
                b = d;
            }
            let newton = d - hd / (1.0 + s / k);
            let next = if newton > a && newton < b {
                newton
            } else {
                0.5 * (a + b)
            };
            if (next - d).abs() <= tol || b - a <= tol {
                let (_, f, s) = h(next).expect("inside the bracket");
                return Ok(self.point(next, f, s, k));
            }
            d = next;
        }
        let (_, f, s) = h(d).expect("inside the bracket");
        Ok(self.point(d, f, s, k))
    }

    fn point(&self, cell_deflection: f64, force: f64, stiffness: f64, k: f64) -> SeriesPoint {
        SeriesPoint {
            deflection: -force / k,
            cell_deflection,
            stiffness,
        }
    }
}
