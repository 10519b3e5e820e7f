//! Model tiers: the speed/accuracy trade (DESIGN.md, "Model tiers").
//!
//! - `linear`: f = k_eq29 dD;
//! - `table`: cubic Hermite interpolation in a curve built by the exact
//!   solver, nodes refined until the measured midpoint error meets a target;
//! - `exact`: the shooting solve, warm-started from the previous sample;
//! - `auto`: per sample, the cheapest tier whose error bound meets the budget.
//!
//! Every [`Estimate`] carries the tier used and an absolute force error
//! bound in N. With constant area the shape depends on f/dp only, so the
//! table is built once per scene and rescaled on a pressure change; with
//! K_A the f = 0 geometry moves with dp and the table is rebuilt.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::{Contact, ModelError, SolveOptions, Solver, State, StiffnessReport};
use crate::scene::{Params, Tier};

/// Why an estimate is what it is; the numbers match ForceEstimate.msg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
#[repr(u8)]
pub enum Status {
    Ok = 0,
    /// Pulling past the force maximum: df/dD < 0, the force is still exact.
    PastForceMaximum = 1,
    /// The configured tier could not serve this sample; a more accurate one did.
    TierFallback = 2,
    /// No pressure message yet: the parameter `pressure` was used.
    NoPressureYet = 3,
    /// The model has no solution here (beyond a limit, or no convergence).
    NoSolution = 4,
    /// The input itself is unusable (NaN, infinite).
    BadInput = 5,
}

/// One force estimate (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Measured displacement X (dD + f/k with a series transducer).
    pub displacement: f64,
    /// The cell's own deflection dD.
    pub deflection: f64,
    pub force: f64,
    pub contact_radius: f64,
    /// Local df/dD of the cell.
    pub stiffness: f64,
    pub tension: f64,
    pub curvature_radius: f64,
    pub projection_length: f64,
    pub pressure: f64,
    /// The tier that produced the numbers (never `auto`).
    pub tier: Tier,
    /// Bound on |force - exact force| in N.
    pub error_bound: f64,
    /// False when the numbers must not be used (they are NaN then).
    pub valid: bool,
    pub status: Status,
    pub message: String,
}

impl Estimate {
    /// The bound on |force - exact force| relative to |force|, as
    /// ForceEstimate.msg and `bfp solve --json` define `error_bound`: 0 for
    /// an exact zero force, infinite for a zero force with a nonzero bound
    /// (where a relative bound says nothing: see the absolute one), NaN for
    /// an invalid estimate.
    pub fn relative_error_bound(&self) -> f64 {
        if !self.valid {
            return f64::NAN;
        }
        let f = self.force.abs();
        if f > 0.0 {
            self.error_bound / f
        } else if self.error_bound == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }

    /// An estimate that must not be used: every number NaN, `valid` false.
    pub fn invalid(
        displacement: f64,
        pressure: f64,
        tier: Tier,
        status: Status,
        message: String,
    ) -> Self {
        Estimate {
            displacement,
            deflection: f64::NAN,
            force: f64::NAN,
            contact_radius: f64::NAN,
            stiffness: f64::NAN,
            tension: f64::NAN,
            curvature_radius: f64::NAN,
            projection_length: f64::NAN,
            pressure,
            tier,
            error_bound: f64::NAN,
            valid: false,
            status,
            message,
        }
    }
}

/// Error of the exact solve per unit of integrator tolerance: relative to
/// the force, and the deflection's own resolution in units of R0 (D - D0 is
/// a difference of two solved extensions), which the local stiffness turns
/// into a force error. Measured against solves at a 100 times tighter
/// tolerance (`bfp bench`) and against the quadrature at the extremes
/// (tests/extremes.rs: up to 1.6 tol R0 on a near-point adhesive contact
/// under a tension of 3 N/m).
pub const EXACT_RELATIVE_ERROR_PER_TOL: f64 = 100.0;
pub const EXACT_FLOOR_PER_TOL: f64 = 100.0;

/// The exact tier's bound on |force - exact force| (N) at a state of force
/// `force` and local stiffness df/dD `stiffness`: relative to the force,
/// plus the error of the deflection (a difference of two extensions,
/// resolved to about EXACT_FLOOR_PER_TOL tol R0) times the stiffer of the
/// local slope and Eq. 29's (a push with R near Rp can be 1e6 times stiffer
/// than at f = 0).
pub fn exact_error_bound(solver: &Solver, force: f64, stiffness: f64) -> f64 {
    let tol = solver.tolerance();
    let k = solver.zero_force_geometry().k_eq29().max(stiffness.abs());
    EXACT_RELATIVE_ERROR_PER_TOL * tol * force.abs()
        + EXACT_FLOOR_PER_TOL * tol * k * solver.scene().cell.cell_radius
}

/// The measured displacements with a solution: from the push (or
/// indentation) limit to the end of the pulling branch (fixed contact), the
/// unbinding bound (adhesion) or 0 (a free contact cannot pull).
pub fn displacement_domain(solver: &Solver) -> (f64, f64) {
    let lo = solver
        .push_limit()
        .map(|l| l.state.displacement)
        .unwrap_or(f64::NEG_INFINITY);
    let hi = match solver.scene().contact {
        Contact::Fixed => match solver.snap_through() {
            Some(snap) => snap.state.displacement,
            None => solver.pull_end().unwrap_or(f64::INFINITY),
        },
        Contact::Free => solver
            .force_limit()
            .map(|l| l.state.displacement)
            .unwrap_or(0.0),
    };
    (lo, hi)
}

/// A force-deflection curve of one scene from the exact solver, with the
/// other outputs alongside, at the pressure it was built at.
#[derive(Clone, Debug)]
pub struct Table {
    pressure: f64,
    deflection: Vec<f64>,
    force: Vec<f64>,
    stiffness: Vec<f64>,
    contact_radius: Vec<f64>,
    tension: Vec<f64>,
    curvature_radius: Vec<f64>,
    projection_length: Vec<f64>,
    /// Node slopes d/dD of contact radius, tension, curvature radius and
    /// projection length (three-point), for their cubic Hermite interpolants.
    slopes: [Vec<f64>; 4],
    /// Per interval: |Hermite - exact| at its midpoint (N).
    midpoint_error: Vec<f64>,
    /// Per interval: max relative error of k_eq29 dD at its ends and midpoint.
    linear_error: Vec<f64>,
    /// Relative error of the node values, and the deflection error (m)
    /// that the local stiffness turns into a force error: the exact tier's.
    node_error: f64,
    deflection_error: f64,
    /// k_eq29 at the build pressure: the floor of that stiffness.
    k_linear: f64,
    build_time: Duration,
}

/// Options of a table build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableOptions {
    /// Target relative force error of the interpolation.
    pub target: f64,
    /// Nodes per side before refinement.
    pub initial_nodes: usize,
    pub max_nodes: usize,
}

impl Default for TableOptions {
    fn default() -> Self {
        TableOptions {
            target: 2e-7,
            initial_nodes: 32,
            max_nodes: 4000,
        }
    }
}

/// The deflection range a table covers: the scene's whole branch, short of
/// the singular end of a fixed-contact pull (where dD turns) and of the
/// limits themselves.
pub fn table_range(solver: &Solver) -> (f64, f64) {
    let lo = solver
        .push_limit()
        .map(|l| 0.999 * l.state.deflection)
        .unwrap_or(0.0);
    if solver.scene().contact == Contact::Free && solver.scene().adhesion_energy == 0.0 {
        // A point contact at f = 0: f ~ dD / ln|dD| there, which no
        // polynomial follows; the last 1e-4 of the range is left to the
        // exact tier.
        return (lo, 1e-4 * lo);
    }
    let hi = match (
        solver.scene().contact,
        solver.force_limit(),
        solver.pull_end_state(),
    ) {
        (Contact::Fixed, Some(fold), Some(end)) => {
            // With a transducer in series X turns at the snap: the table
            // stops short of it, where X is still monotone in dD.
            let end_d = solver
                .snap_through()
                .map(|s| s.state.deflection)
                .unwrap_or(end.deflection);
            let fold_d = fold.state.deflection;
            fold_d + 0.8 * (end_d - fold_d)
        }
        (Contact::Free, Some(unbinding), _) => 0.999 * unbinding.state.deflection,
        _ => 0.0,
    };
    (lo, hi)
}

struct Node {
    state: State,
}

/// Slopes at the nodes of (x, y) from the parabola through each node and its
/// neighbours (one-sided at the ends).
fn three_point_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                0.0
            } else if i == 0 {
                (y[1] - y[0]) / (x[1] - x[0])
            } else if i == n - 1 {
                (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2])
            } else {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let (s0, s1) = ((y[i] - y[i - 1]) / h0, (y[i + 1] - y[i]) / h1);
                (h1 * s0 + h0 * s1) / (h0 + h1)
            }
        })
        .collect()
}

fn hermite(x: f64, x0: f64, x1: f64, y0: f64, y1: f64, d0: f64, d1: f64) -> (f64, f64) {
    let h = x1 - x0;
    let t = (x - x0) / h;
    let t2 = t * t;
    let t3 = t2 * t;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    let value = h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1;
    let dh00 = (6.0 * t2 - 6.0 * t) / h;
    let dh10 = 3.0 * t2 - 4.0 * t + 1.0;
    let dh01 = (-6.0 * t2 + 6.0 * t) / h;
    let dh11 = 3.0 * t2 - 2.0 * t;
    (value, dh00 * y0 + dh10 * d0 + dh01 * y1 + dh11 * d1)
}

impl Table {
    /// Builds the table for `solver`'s scene and pressure over `range`
    /// (deflections dD, m), refining until every interval's midpoint error is
    /// below `options.target` times the force scale there.
    pub fn build(
        solver: &Solver,
        k_linear: f64,
        options: TableOptions,
    ) -> Result<Table, ModelError> {
        let started = Instant::now();
        let (lo, hi) = table_range(solver);
        if !(hi > lo) {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: hi - lo,
                limit: "the scene has no deflection range to tabulate".into(),
            });
        }
        let zero = solver.zero_force();
        let mut nodes: Vec<Node> = Vec::new();
        // Each side from 0 (or the end nearest to it) outwards, warm-started.
        let inner = if lo < 0.0 && hi < 0.0 { hi } else { 0.0 };
        for (from, to) in [(inner, lo), (inner, hi)] {
            if to == from {
                continue;
            }
            let n = options.initial_nodes.max(2);
            let mut prev = zero.clone();
            for i in 1..=n {
                let d = from + (to - from) * i as f64 / n as f64;
                let s = solver.solve_deflection(d, Some(&prev))?;
                prev = s.clone();
                nodes.push(Node { state: s });
            }
        }
        if inner == 0.0 {
            nodes.push(Node { state: zero });
        } else {
            nodes.push(Node {
                state: solver.solve_deflection(inner, None)?,
            });
        }
        nodes.sort_by(|a, b| a.state.deflection.total_cmp(&b.state.deflection));

        // Refine: solve each interval's midpoint; split where the Hermite
        // interpolant misses it by more than the target.
        let scale = |s: &State| {
            s.force
                .abs()
                .max(k_linear * 1e-3 * solver.scene().cell.cell_radius)
        };
        let mut midpoint_error: Vec<Option<(f64, State)>> = vec![None; nodes.len() - 1];
        loop {
            let mut split = Vec::new();
            // The contact radius, interpolated as `interpolate` will: it must
            // meet 2 x target too (it is reported beside the force).
            let xs: Vec<f64> = nodes.iter().map(|n| n.state.deflection).collect();
            let rcs: Vec<f64> = nodes.iter().map(|n| n.state.contact_radius).collect();
            let rc_slopes = three_point_slopes(&xs, &rcs);
            for i in 0..nodes.len() - 1 {
                if midpoint_error[i].is_none() {
                    let (a, b) = (&nodes[i].state, &nodes[i + 1].state);
                    let mid = 0.5 * (a.deflection + b.deflection);
                    let exact = solver.solve_deflection(mid, Some(a))?;
                    let (f, _) = hermite(
                        mid,
                        a.deflection,
                        b.deflection,
                        a.force,
                        b.force,
                        a.stiffness,
                        b.stiffness,
                    );
                    midpoint_error[i] = Some(((f - exact.force).abs(), exact));
                }
                let (err, exact) = midpoint_error[i].as_ref().expect("just filled");
                let width = nodes[i + 1].state.deflection - nodes[i].state.deflection;
                let (rc, _) = hermite(
                    exact.deflection,
                    xs[i],
                    xs[i + 1],
                    rcs[i],
                    rcs[i + 1],
                    rc_slopes[i],
                    rc_slopes[i + 1],
                );
                let rc_off = (rc - exact.contact_radius).abs()
                    > 2.0 * options.target * exact.contact_radius.abs();
                if (*err > options.target * scale(exact) || rc_off) && width > 1e-6 * (hi - lo) {
                    split.push(i);
                }
            }
            if split.is_empty() {
                break;
            }
            if nodes.len() + split.len() > options.max_nodes {
                break;
            }
            for &i in split.iter().rev() {
                let (_, exact) = midpoint_error[i].take().expect("filled");
                nodes.insert(i + 1, Node { state: exact });
                midpoint_error.insert(i + 1, None);
            }
        }
        let errors: Vec<(f64, State)> = midpoint_error
            .into_iter()
            .map(|e| e.expect("filled"))
            .collect();
        let col = |f: fn(&State) -> f64| nodes.iter().map(|n| f(&n.state)).collect::<Vec<f64>>();
        let mut table = Table {
            pressure: solver.pressure(),
            deflection: col(|s| s.deflection),
            force: col(|s| s.force),
            stiffness: col(|s| s.stiffness),
            contact_radius: col(|s| s.contact_radius),
            tension: col(|s| s.tension),
            curvature_radius: col(|s| s.curvature_radius),
            projection_length: col(|s| s.projection_length),
            slopes: Default::default(),
            midpoint_error: errors.iter().map(|e| e.0).collect(),
            linear_error: Vec::new(),
            node_error: EXACT_RELATIVE_ERROR_PER_TOL * solver.tolerance(),
            deflection_error: EXACT_FLOOR_PER_TOL
                * solver.tolerance()
                * solver.scene().cell.cell_radius,
            k_linear,
            build_time: started.elapsed(),
        };
        table.slopes = [
            three_point_slopes(&table.deflection, &table.contact_radius),
            three_point_slopes(&table.deflection, &table.tension),
            three_point_slopes(&table.deflection, &table.curvature_radius),
            three_point_slopes(&table.deflection, &table.projection_length),
        ];
        table.linear_error = table.linear_errors(k_linear);
        table.build_time = started.elapsed();
        Ok(table)
    }

    /// Per interval, a bound on the error of the linear spring relative to
    /// its own force: the largest (|k dD - f| + table bound) / |k dD| over 17
    /// points of the interval, f from the table itself, plus 2 %.
    fn linear_errors(&self, k_linear: f64) -> Vec<f64> {
        (0..self.deflection.len() - 1)
            .map(|i| {
                let (a, b) = (self.deflection[i], self.deflection[i + 1]);
                (0..=16)
                    .filter_map(|j| {
                        let d = a + (b - a) * j as f64 / 16.0;
                        let v = self.interpolate(d, self.pressure)?;
                        (d != 0.0).then(|| {
                            ((k_linear * d - v.force).abs() + v.error_bound) / (k_linear * d).abs()
                        })
                    })
                    .fold(0.0, f64::max)
                    * 1.02
            })
            .collect()
    }

    pub fn len(&self) -> usize {
        self.deflection.len()
    }

    pub fn is_empty(&self) -> bool {
        self.deflection.is_empty()
    }

    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The deflection range covered.
    pub fn range(&self) -> (f64, f64) {
        (
            self.deflection[0],
            *self.deflection.last().expect("a table has nodes"),
        )
    }

    /// The interval holding dD, if inside the table.
    #[inline]
    fn locate(&self, deflection: f64) -> Option<usize> {
        let n = self.deflection.len();
        if !(deflection >= self.deflection[0] && deflection <= self.deflection[n - 1]) {
            return None;
        }
        let i = self.deflection.partition_point(|&d| d <= deflection);
        Some(i.saturating_sub(1).min(n - 2))
    }

    /// Force and df/dD at dD in interval i (at the build pressure).
    #[inline]
    fn hermite_in(&self, i: usize, deflection: f64) -> (f64, f64) {
        hermite(
            deflection,
            self.deflection[i],
            self.deflection[i + 1],
            self.force[i],
            self.force[i + 1],
            self.stiffness[i],
            self.stiffness[i + 1],
        )
    }

    /// The measured displacement X = dD + f/k at every node, for a series
    /// transducer of stiffness k at `pressure`.
    pub fn node_displacements(&self, series_stiffness: f64, pressure: f64) -> Vec<f64> {
        let scale = pressure / self.pressure;
        self.deflection
            .iter()
            .zip(&self.force)
            .map(|(d, f)| d + scale * f / series_stiffness)
            .collect()
    }

    /// The dD whose X = dD + f/k is `displacement`, with `nodes` from
    /// [`Table::node_displacements`]: one search for the interval (X grows
    /// with dD wherever 1 + (df/dD)/k > 0), then Newton on its cubic.
    fn deflection_for(
        &self,
        nodes: &[f64],
        displacement: f64,
        series_stiffness: f64,
        pressure: f64,
    ) -> Option<f64> {
        let n = nodes.len();
        if !(displacement >= nodes[0] && displacement <= nodes[n - 1]) {
            return None;
        }
        let i = nodes
            .partition_point(|&x| x <= displacement)
            .saturating_sub(1)
            .min(n - 2);
        let (x0, x1) = (nodes[i], nodes[i + 1]);
        let (d0, d1) = (self.deflection[i], self.deflection[i + 1]);
        let c = (pressure / self.pressure) / series_stiffness;
        let mut d = d0 + (displacement - x0) / (x1 - x0) * (d1 - d0);
        for _ in 0..20 {
            let (f, k) = self.hermite_in(i, d);
            let step = (d + c * f - displacement) / (1.0 + c * k);
            d = (d - step).clamp(d0, d1);
            if step.abs() <= 1e-13 * d.abs() + 1e-20 {
                return Some(d);
            }
        }
        None
    }

    /// Interpolated state at dD for pressure `pressure` (constant-area
    /// scaling: force, stiffness and tension scale with dp), with the
    /// interpolation's error bound (N).
    #[inline]
    pub fn interpolate(&self, deflection: f64, pressure: f64) -> Option<TableValue> {
        let i = self.locate(deflection)?;
        let (x0, x1) = (self.deflection[i], self.deflection[i + 1]);
        let (force, stiffness) = hermite(
            deflection,
            x0,
            x1,
            self.force[i],
            self.force[i + 1],
            self.stiffness[i],
            self.stiffness[i + 1],
        );
        let t = (deflection - x0) / (x1 - x0);
        let cubic =
            |v: &[f64], d: &[f64]| hermite(deflection, x0, x1, v[i], v[i + 1], d[i], d[i + 1]).0;
        // The cubic Hermite error is f''''(xi)/4! (x-x0)^2 (x-x1)^2, largest
        // mid-interval; scale the measured midpoint error by that shape and
        // a safety factor of 2, and add the nodes' own (exact-tier) error.
        let shape = 16.0 * t * t * (1.0 - t) * (1.0 - t);
        let scale = pressure / self.pressure;
        let floor = self.deflection_error * self.k_linear.max(stiffness.abs());
        let bound = 2.0 * self.midpoint_error[i] * shape + self.node_error * force.abs() + floor;
        Some(TableValue {
            index: i,
            force: force * scale,
            stiffness: stiffness * scale,
            contact_radius: cubic(&self.contact_radius, &self.slopes[0]),
            tension: cubic(&self.tension, &self.slopes[1]) * scale,
            curvature_radius: cubic(&self.curvature_radius, &self.slopes[2]),
            projection_length: cubic(&self.projection_length, &self.slopes[3]),
            error_bound: bound * scale,
        })
    }

    /// Bound on the linear spring's error relative to its own force, in the
    /// interval of dD.
    #[inline]
    fn linear_relative_error(&self, index: usize) -> f64 {
        self.linear_error[index]
    }
}

/// A table lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableValue {
    index: usize,
    pub force: f64,
    pub stiffness: f64,
    pub contact_radius: f64,
    pub tension: f64,
    pub curvature_radius: f64,
    pub projection_length: f64,
    pub error_bound: f64,
}

/// Turns measured displacements into force estimates with the configured
/// tier, keeping what each tier needs (solver, table, last solution).
pub struct Estimator {
    params: Params,
    solver: Solver,
    /// k_eq29 at the current pressure.
    k_linear: f64,
    table: Option<Table>,
    /// X = dD + f/k at the table's nodes, for the current pressure.
    series_nodes: Vec<f64>,
    last: Option<State>,
    /// The f = 0 state's geometry, reported by the linear tier.
    zero: ZeroSummary,
    /// The displacements with a solution: the linear tier answers only there.
    domain: (f64, f64),
    table_options: TableOptions,
}

#[derive(Clone, Copy, Debug)]
struct ZeroSummary {
    contact_radius: f64,
    tension: f64,
    curvature_radius: f64,
    projection_length: f64,
}

impl ZeroSummary {
    fn of(solver: &Solver) -> Self {
        let z = solver.zero_force();
        ZeroSummary {
            contact_radius: z.contact_radius,
            tension: z.tension,
            curvature_radius: z.curvature_radius,
            projection_length: z.projection_length,
        }
    }
}

impl Estimator {
    /// Sets up the scene of `params` at its `pressure`; builds the table
    /// when a tier needs it.
    pub fn new(params: &Params) -> Result<Estimator, ModelError> {
        Estimator::with_options(params, TableOptions::default(), SolveOptions::default())
    }

    pub fn with_options(
        params: &Params,
        table_options: TableOptions,
        solve_options: SolveOptions,
    ) -> Result<Estimator, ModelError> {
        // The reference state is where the geometry was measured: "same as
        // pressure" means the pressure given now, not every later one.
        let params = &Params {
            reference_pressure: params.reference_pressure(),
            ..params.clone()
        };
        let solver = Solver::new(&params.model_scene(), params.pressure, solve_options)?;
        let k_linear = solver.zero_force_geometry().k_eq29();
        let zero = ZeroSummary::of(&solver);
        let domain = displacement_domain(&solver);
        let mut estimator = Estimator {
            params: params.clone(),
            solver,
            k_linear,
            table: None,
            series_nodes: Vec::new(),
            last: None,
            zero,
            domain,
            table_options,
        };
        if params.tier != Tier::Exact {
            estimator.table = Some(Table::build(&estimator.solver, k_linear, table_options)?);
        }
        estimator.update_series_nodes();
        Ok(estimator)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn solver(&self) -> &Solver {
        &self.solver
    }

    pub fn table(&self) -> Option<&Table> {
        self.table.as_ref()
    }

    /// The full state of the last exact solve (the exact tier's estimates
    /// carry only the reported quantities).
    pub fn last_exact_state(&self) -> Option<&State> {
        self.last.as_ref()
    }

    pub fn pressure(&self) -> f64 {
        self.solver.pressure()
    }

    /// Moves to suction `pressure` (Pa). Constant area: the solver is set up
    /// anew (one f = 0 solve) and the table rescaled for free; with K_A the
    /// table is rebuilt. On error nothing changes.
    pub fn set_pressure(&mut self, pressure: f64) -> Result<(), ModelError> {
        if pressure == self.solver.pressure() {
            return Ok(());
        }
        let solver = self.solver.at_pressure(pressure)?;
        let k_linear = solver.zero_force_geometry().k_eq29();
        // Where the shape depends on f/dp alone the table is kept (its
        // interpolation rescales with dp); otherwise the curve moved with
        // the pressure and it is built anew.
        let rebuilt = match (&self.table, solver.scene().shape_scales_with_pressure()) {
            (Some(_), false) => Some(Table::build(&solver, k_linear, self.table_options)?),
            _ => None,
        };
        self.zero = ZeroSummary::of(&solver);
        self.domain = displacement_domain(&solver);
        self.solver = solver;
        self.k_linear = k_linear;
        if rebuilt.is_some() {
            self.table = rebuilt;
        }
        self.params.pressure = pressure;
        self.update_series_nodes();
        Ok(())
    }

    fn update_series_nodes(&mut self) {
        self.series_nodes = match (&self.table, self.params.series_stiffness > 0.0) {
            (Some(t), true) => {
                t.node_displacements(self.params.series_stiffness, self.solver.pressure())
            }
            _ => Vec::new(),
        };
    }

    /// The linear springs and limits at the current pressure.
    pub fn stiffness(&self) -> Result<StiffnessReport, ModelError> {
        self.solver.stiffness_report()
    }

    /// The force for one measured displacement X (m).
    pub fn estimate(&mut self, displacement: f64) -> Estimate {
        self.estimate_with(displacement, self.params.tier)
    }

    /// As [`Estimator::estimate`], with a tier chosen for this sample.
    pub fn estimate_with(&mut self, displacement: f64, tier: Tier) -> Estimate {
        let pressure = self.solver.pressure();
        if !displacement.is_finite() {
            return Estimate::invalid(
                displacement,
                pressure,
                tier,
                Status::BadInput,
                format!("displacement {displacement} is not a finite number"),
            );
        }
        match tier {
            Tier::Exact => self.exact(displacement, Status::Ok),
            Tier::Linear => self.linear(displacement),
            Tier::Table => match self.table_estimate(displacement) {
                Some(e) => e,
                None => {
                    let mut e = self.exact(displacement, Status::TierFallback);
                    if e.valid {
                        e.message = "outside the table's range: solved exactly".into();
                    }
                    e
                }
            },
            Tier::Auto => {
                // |error| <= bound <= budget |f_est| / (1 + budget) keeps the
                // error within budget of the exact force too.
                let budget = self.params.error_budget;
                let meets = |e: &Estimate| e.error_bound * (1.0 + budget) <= budget * e.force.abs();
                let linear = self.linear(displacement);
                if meets(&linear) {
                    return linear;
                }
                if let Some(e) = self.table_estimate(displacement) {
                    if meets(&e) && e.status != Status::PastForceMaximum {
                        return e;
                    }
                }
                self.exact(displacement, Status::Ok)
            }
        }
    }

    fn linear(&self, displacement: f64) -> Estimate {
        let (lo, hi) = self.domain;
        if !(displacement >= lo && displacement <= hi) {
            return Estimate::invalid(
                displacement,
                self.solver.pressure(),
                Tier::Linear,
                Status::NoSolution,
                format!("displacement {displacement:e} m is outside the scene's range [{lo:e}, {hi:e}] m"),
            );
        }
        // X = dD + f/k and f = k29 dD give dD = X / (1 + k29/k).
        let k = self.k_linear;
        let deflection = if self.params.series_stiffness > 0.0 {
            displacement / (1.0 + k / self.params.series_stiffness)
        } else {
            displacement
        };
        let force = k * deflection;
        let zero = self.zero;
        let error_bound = if self.params.series_stiffness > 0.0 {
            // The tabulated relative errors hold at equal dD, not at equal X:
            // compare with the table's force at this X instead.
            self.table_estimate(displacement)
                .map(|t| 1.01 * ((force - t.force).abs() + t.error_bound))
                .unwrap_or(f64::INFINITY)
        } else {
            self.table
                .as_ref()
                .and_then(|t| {
                    t.locate(deflection)
                        .map(|i| t.linear_relative_error(i) * force.abs())
                })
                .unwrap_or(f64::INFINITY)
        };
        Estimate {
            displacement,
            deflection,
            force,
            contact_radius: zero.contact_radius,
            stiffness: k,
            tension: zero.tension,
            curvature_radius: zero.curvature_radius,
            projection_length: zero.projection_length,
            pressure: self.solver.pressure(),
            tier: Tier::Linear,
            error_bound,
            valid: true,
            status: Status::Ok,
            message: String::new(),
        }
    }

    fn table_estimate(&self, displacement: f64) -> Option<Estimate> {
        let table = self.table.as_ref()?;
        let pressure = self.solver.pressure();
        let k_series = self.params.series_stiffness;
        let (deflection, v) = if k_series > 0.0 {
            let d = table.deflection_for(&self.series_nodes, displacement, k_series, pressure)?;
            (d, table.interpolate(d, pressure)?)
        } else {
            (displacement, table.interpolate(displacement, pressure)?)
        };
        let past = v.force > 0.0 && v.stiffness < 0.0;
        Some(Estimate {
            displacement,
            deflection,
            force: v.force,
            contact_radius: v.contact_radius,
            stiffness: v.stiffness,
            tension: v.tension,
            curvature_radius: v.curvature_radius,
            projection_length: v.projection_length,
            pressure,
            tier: Tier::Table,
            error_bound: v.error_bound,
            valid: true,
            status: if past {
                Status::PastForceMaximum
            } else {
                Status::Ok
            },
            message: if past {
                "past the force maximum".into()
            } else {
                String::new()
            },
        })
    }

    fn exact(&mut self, displacement: f64, status: Status) -> Estimate {
        let pressure = self.solver.pressure();
        match self
            .solver
            .solve_displacement(displacement, self.last.as_ref())
        {
            Ok(s) => {
                let past = s.past_force_maximum;
                let e = Estimate {
                    displacement,
                    deflection: s.deflection,
                    force: s.force,
                    contact_radius: s.contact_radius,
                    stiffness: s.stiffness,
                    tension: s.tension,
                    curvature_radius: s.curvature_radius,
                    projection_length: s.projection_length,
                    pressure,
                    tier: Tier::Exact,
                    error_bound: exact_error_bound(&self.solver, s.force, s.stiffness),
                    valid: true,
                    status: if past {
                        Status::PastForceMaximum
                    } else {
                        status
                    },
                    message: if past {
                        "past the force maximum".into()
                    } else {
                        String::new()
                    },
                };
                self.last = Some(s);
                e
            }
            Err(err) => Estimate::invalid(
                displacement,
                pressure,
                Tier::Exact,
                Status::NoSolution,
                err.to_string(),
            ),
        }
    }
}
