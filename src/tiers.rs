//! Model tiers: the speed/accuracy trade (DESIGN.md, "Model tiers").
//!
//! - `linear`: f = k_eq29 dD;
//! - `table`: cubic Hermite interpolation in a curve built by the exact
//!   solver, nodes refined until the measured midpoint error meets a target;
//! - `exact`: the quadrature of the meridian's first integral
//!   (src/model/roulette/), warm-started from the previous sample; the
//!   shooting (src/model/solver/) checks every table node it builds;
//! - `auto`: per sample, the cheapest tier whose error bound meets the budget.
//!
//! Every [`Estimate`] carries the tier used and an absolute force error
//! bound in N. With constant area the shape depends on f/dp only, so the
//! table is built once per scene and rescaled on a pressure change; with
//! K_A the f = 0 geometry moves with dp and the table is rebuilt.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::roulette::{Roulette, RouletteLimit, RouletteState};
use crate::model::{Contact, ModelError, SolveOptions, Solver, State, StiffnessReport};
use crate::scene::{Params, Tier};
use crate::uncertainty::{Budget, CellDerivatives, Propagation, Sigmas};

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
    /// Calibration uncertainty of the force (N, 1 sigma): how far the exact
    /// model's force moves within the `*_sigma` of the measured inputs
    /// (src/uncertainty.rs). NaN when no sigma is set.
    pub force_uncertainty: f64,
    /// Where the linear propagation of the uncertainty is not to be trusted
    /// (a limit within two sigma), why; None elsewhere.
    pub uncertainty_note: Option<&'static str>,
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
            force_uncertainty: f64::NAN,
            uncertainty_note: None,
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
        .displacement_end_state()
        .map(|s| s.displacement)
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
    /// The scene and pressure (Pa) it was built for.
    scene: crate::model::ModelScene,
    pressure: f64,
    /// R0 (m), the scale of its floors.
    length: f64,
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
    /// The largest disagreement of the shooting with the quadrature over
    /// the nodes, relative to the force scale there (the table's target
    /// bounds it: a table beyond is refused).
    cross_check: f64,
    /// k_eq29 at the build pressure: the floor of that stiffness.
    k_linear: f64,
    /// The deflection range planned ([`table_range`]).
    planned: (f64, f64),
    /// Why the table stops short of its planned low end and high end: a
    /// solve the build could not make there (the exact tier serves past).
    cut: [Option<String>; 2],
    /// Per node, df/dtheta at fixed dD of the inputs with a sigma that need
    /// the closure (src/uncertainty.rs), at the build pressure; empty
    /// without sigmas. Interpolated linearly with the force.
    uncertainty: Vec<CellDerivatives>,
    build_time: Duration,
    hint: Hint,
}

/// Options of a table build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableOptions {
    /// Target relative force error of the interpolation.
    pub target: f64,
    /// Nodes per side before refinement.
    pub initial_nodes: usize,
    pub max_nodes: usize,
    /// Test hook: the node of this index is put off by 1e-4 of its force
    /// before the cross-check (which must then refuse the table).
    #[doc(hidden)]
    pub corrupt_node: Option<usize>,
}

impl Default for TableOptions {
    fn default() -> Self {
        TableOptions {
            target: 2e-7,
            initial_nodes: 32,
            max_nodes: 4000,
            corrupt_node: None,
        }
    }
}

/// Where one side of a table ends.
#[derive(Clone, Debug)]
enum SideEnd {
    /// Short of a singular end (where dD turns, or the contact radius at
    /// the unbinding bound of Eq. 21: f(dD) has an infinite slope there,
    /// which no polynomial follows), solved at this deflection.
    Short(f64),
    /// At a limit that f(dD) reaches with a finite slope (the pipette face,
    /// the rod wrap, Lp = Rp, the equator at the mouth): the limit state
    /// itself, as the limit walk found it. A solve aimed at the limit's
    /// deflection lands a rounding past it, where the limit's own check
    /// refuses it.
    Limit(Box<RouletteState>),
}

impl SideEnd {
    fn deflection(&self) -> f64 {
        match self {
            SideEnd::Short(d) => *d,
            SideEnd::Limit(s) => s.deflection,
        }
    }
}

/// The ends of a table's push side and pull side: the scene's whole branch,
/// short of the singular ends (the fixed-contact pull past its fold, where
/// dD turns; the push where dD or the force turns; the unbinding bound) and
/// at the limits themselves elsewhere.
fn side_ends(q: &Roulette) -> (SideEnd, SideEnd) {
    use RouletteLimit as K;
    let push = match q.push_limit_kind().zip(q.push_limit()) {
        Some((K::PipetteFace | K::RodWrap | K::ProjectionExhausted, limit)) => {
            SideEnd::Limit(Box::new(limit))
        }
        Some((_, end)) => SideEnd::Short(0.999 * end.deflection),
        None => SideEnd::Short(0.0),
    };
    let scene = q.scene();
    if scene.contact == Contact::Free && scene.adhesion_energy == 0.0 {
        // A point contact at f = 0: f ~ dD / ln|dD| there, which no
        // polynomial follows; the last 1e-4 of the range is left to the
        // exact tier.
        let inner = 1e-4 * push.deflection();
        return (push, SideEnd::Short(inner));
    }
    let snap = match q.displacement_pull_limit() {
        Some((K::BranchEnd, s)) if scene.series_stiffness > 0.0 => Some(s),
        _ => None,
    };
    let pull = match (scene.contact, q.pull_limit(), q.deflection_pull_limit()) {
        // Past the fold the branch goes on smoothly to Lp = Rp or the
        // equator at the mouth (no spring in series to snap before).
        (
            Contact::Fixed,
            Some((K::ForceMaximum, _)),
            Some((K::ProjectionExhausted | K::EquatorAtMouth, end)),
        ) if snap.is_none() => SideEnd::Limit(Box::new(end)),
        (Contact::Fixed, Some((K::ForceMaximum, fold)), Some((_, end))) => {
            // With a transducer in series X turns at the snap: the table
            // stops short of it, where X is still monotone in dD.
            let end_d = snap.map(|s| s.deflection).unwrap_or(end.deflection);
            let fold_d = fold.deflection;
            SideEnd::Short(fold_d + 0.8 * (end_d - fold_d))
        }
        (_, Some((K::ProjectionExhausted | K::EquatorAtMouth, limit)), _) => {
            SideEnd::Limit(Box::new(limit))
        }
        // dD turns first (a soft cell).
        (Contact::Fixed, Some(_), Some((_, end))) => SideEnd::Short(0.999 * end.deflection),
        // The unbinding bound, or dD turning first.
        (Contact::Free, Some((_, limit)), _) => SideEnd::Short(0.999 * limit.deflection),
        _ => SideEnd::Short(0.0),
    };
    (push, pull)
}

/// The deflection range a table is planned to cover (see [`side_ends`]);
/// [`Table::range`] is what it covers, shorter where a side could not be
/// followed to its end.
pub fn table_range(q: &Roulette) -> (f64, f64) {
    let (push, pull) = side_ends(q);
    (push.deflection(), pull.deflection())
}

struct Node {
    state: RouletteState,
}

/// The shooting's state at deflection `d` warm-started from `from`, by way
/// of the halfway deflections (at most `depth` halvings) where the direct
/// continuation fails: a step near a sharp turn of the branch (a glued pull
/// with a spring in series near its snap) that a shorter one follows.
fn solve_on_from(solver: &Solver, from: &State, d: f64, depth: u32) -> Result<State, ModelError> {
    match solver.solve_deflection(d, Some(from)) {
        Err(_) if depth > 0 => {
            let half = solve_on_from(solver, from, 0.5 * (from.deflection + d), depth - 1)?;
            solve_on_from(solver, &half, d, depth - 1)
        }
        result => result,
    }
}

/// The shooting's tolerance for checking a table of relative target
/// `target`: its own error (about 100 tol, measured) a decade below
/// the target, within what it can reach.
fn check_tolerance(target: f64) -> f64 {
    (1e-3 * target).clamp(1e-12, 1e-8)
}

/// The exact tier's solver: the quadrature at the solve options'
/// tolerance (the same number as the shooting's integrator tolerance; the
/// quadrature takes at most 1e-4).
pub fn quadrature(
    scene: &crate::model::ModelScene,
    pressure: f64,
    options: SolveOptions,
) -> Result<Roulette, ModelError> {
    Roulette::with_tolerance(scene, pressure, options.tolerance.min(1e-4))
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
    let b = Basis::new(x, x0, x1);
    (b.value(y0, y1, d0, d1), b.slope(y0, y1, d0, d1))
}

/// The cubic Hermite basis at x in [x0, x1], made once for every column a
/// lookup interpolates.
struct Basis {
    h: f64,
    /// Weights of y0, h d0, y1, h d1 for the value; of y0, d0, y1, d1 for
    /// the slope.
    value: [f64; 4],
    slope: [f64; 4],
}

impl Basis {
    #[inline]
    fn new(x: f64, x0: f64, x1: f64) -> Basis {
        let h = x1 - x0;
        let t = (x - x0) / h;
        let t2 = t * t;
        let t3 = t2 * t;
        Basis {
            h,
            value: [
                2.0 * t3 - 3.0 * t2 + 1.0,
                t3 - 2.0 * t2 + t,
                -2.0 * t3 + 3.0 * t2,
                t3 - t2,
            ],
            slope: [
                (6.0 * t2 - 6.0 * t) / h,
                3.0 * t2 - 4.0 * t + 1.0,
                (-6.0 * t2 + 6.0 * t) / h,
                3.0 * t2 - 2.0 * t,
            ],
        }
    }

    #[inline]
    fn value(&self, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
        let w = &self.value;
        w[0] * y0 + w[1] * self.h * d0 + w[2] * y1 + w[3] * self.h * d1
    }

    #[inline]
    fn slope(&self, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
        let w = &self.slope;
        w[0] * y0 + w[1] * d0 + w[2] * y1 + w[3] * d1
    }
}

/// The interval the last lookup found: samples of a ramp or a hold fall in
/// it or its neighbour, so most lookups need no search. Shared by the
/// threads that read one table (a relaxed atomic: a stale hint only costs
/// the search).
#[derive(Debug, Default)]
struct Hint(std::sync::atomic::AtomicUsize);

impl Clone for Hint {
    fn clone(&self) -> Hint {
        Hint(std::sync::atomic::AtomicUsize::new(self.get()))
    }
}

impl Hint {
    #[inline]
    fn get(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }

    #[inline]
    fn set(&self, i: usize) {
        self.0.store(i, std::sync::atomic::Ordering::Relaxed)
    }
}

impl Table {
    /// Builds the table for the scene and pressure of `q` (the quadrature,
    /// which solves every node) over its deflection range, refining until
    /// every interval's midpoint error is below `options.target` times the
    /// force scale there; `checker` (the shooting, at the same scene and
    /// pressure) solves every node again ([`Table::cross_check`]).
    pub fn build(
        q: &Roulette,
        checker: &Solver,
        k_linear: f64,
        options: TableOptions,
    ) -> Result<Table, ModelError> {
        Table::build_with(q, checker, k_linear, options, None)
    }

    /// [`Table::build`], carrying at each node the derivatives of
    /// `propagation` (made for `checker`).
    pub fn build_with(
        q: &Roulette,
        checker: &Solver,
        k_linear: f64,
        options: TableOptions,
        propagation: Option<&Propagation>,
    ) -> Result<Table, ModelError> {
        let started = Instant::now();
        let q = &q.for_tables();
        let length = q.scene().cell.cell_radius;
        // The check must resolve the target: the shooting's own error is
        // about 100 tol (relative).
        let tight;
        let checker = if checker.tolerance() > check_tolerance(options.target) {
            tight = Solver::new(
                checker.scene(),
                checker.pressure(),
                SolveOptions {
                    tolerance: check_tolerance(options.target),
                },
            )?;
            &tight
        } else {
            checker
        };
        let (push_end, pull_end) = side_ends(q);
        let (lo, hi) = (push_end.deflection(), pull_end.deflection());
        if !(hi > lo) {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: hi - lo,
                limit: "the scene has no deflection range to tabulate".into(),
            });
        }
        // Each side from 0 (or the end nearest to it) outwards, warm-started.
        let inner_d = if lo < 0.0 && hi < 0.0 { hi } else { 0.0 };
        let inner = if inner_d == 0.0 {
            q.zero_force()
        } else {
            q.solve_deflection(inner_d)?
        };
        // Why a side stops short of its planned end (low end, high end).
        let mut cut: [Option<String>; 2] = [None, None];
        let mut nodes: Vec<Node> = vec![Node {
            state: inner.clone(),
        }];
        for (side, end) in [&push_end, &pull_end].into_iter().enumerate() {
            let to = end.deflection();
            if to == inner_d {
                continue;
            }
            let n = options.initial_nodes.max(2);
            let mut prev = inner.clone();
            for i in 1..=n {
                let d = inner_d + (to - inner_d) * i as f64 / n as f64;
                let next = match end {
                    SideEnd::Limit(limit) if i == n => Ok((**limit).clone()),
                    SideEnd::Short(d) if i == n => q.solve_deflection_from(*d, Some(&prev)),
                    _ => q.solve_deflection_from(d, Some(&prev)),
                };
                match next {
                    Ok(s) => {
                        prev = s.clone();
                        nodes.push(Node { state: s });
                    }
                    // A turn the build cannot follow: the side keeps what
                    // it built, the exact tier serves the rest of it.
                    Err(e) => {
                        cut[side] = Some(format!("dD = {d:e} m: {e}"));
                        break;
                    }
                }
            }
        }
        nodes.sort_by(|a, b| a.state.deflection.total_cmp(&b.state.deflection));
        if nodes.len() < 2 {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: 0.0,
                limit: format!(
                    "no state beside dD = {inner_d:e} m could be tabulated ({})",
                    cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                ),
            });
        }

        // Refine: solve each interval's midpoint; split where the Hermite
        // interpolant misses it by more than the target.
        let scale = |f: f64| f.abs().max(k_linear * 1e-3 * length);
        let mut midpoint_error: Vec<Option<(f64, RouletteState)>> = vec![None; nodes.len() - 1];
        loop {
            let mut split = Vec::new();
            // The contact radius, interpolated as `interpolate` will: it must
            // meet 2 x target too (it is reported beside the force).
            let xs: Vec<f64> = nodes.iter().map(|n| n.state.deflection).collect();
            let rcs: Vec<f64> = nodes.iter().map(|n| n.state.contact_radius).collect();
            let rc_slopes = three_point_slopes(&xs, &rcs);
            let mut failed = None;
            for i in 0..nodes.len() - 1 {
                if midpoint_error[i].is_none() {
                    let (a, b) = (&nodes[i].state, &nodes[i + 1].state);
                    let mid = 0.5 * (a.deflection + b.deflection);
                    let exact = match q
                        .solve_deflection_from(mid, Some(a))
                        .or_else(|_| q.solve_deflection_from(mid, Some(b)))
                    {
                        Ok(s) => s,
                        Err(e) => {
                            failed = Some((i, format!("dD = {mid:e} m: {e}")));
                            break;
                        }
                    };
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
                if (*err > options.target * scale(exact.force) || rc_off)
                    && width > 1e-6 * (hi - lo)
                {
                    split.push(i);
                }
            }
            if let Some((i, why)) = failed {
                // An interval the build cannot follow (a turn of the
                // contact radius, say): its side ends before it.
                if nodes[i + 1].state.deflection <= inner_d {
                    nodes.drain(..=i);
                    midpoint_error.drain(..=i);
                    cut[0] = Some(why);
                } else {
                    nodes.truncate(i + 1);
                    midpoint_error.truncate(i);
                    cut[1] = Some(why);
                }
                if nodes.len() < 2 {
                    return Err(ModelError::InvalidInput {
                        quantity: "table range",
                        value: 0.0,
                        limit: format!(
                            "no interval beside dD = {inner_d:e} m could be tabulated ({})",
                            cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                        ),
                    });
                }
                continue;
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
        let mut midpoint: Vec<f64> = midpoint_error
            .into_iter()
            .map(|e| e.expect("filled").0)
            .collect();
        if let Some(i) = options.corrupt_node.filter(|&i| i < nodes.len()) {
            // The test hook: a node off by 1e-4 of its force, as a wrong
            // solve would leave it, for the cross-check to find.
            nodes[i].state.force *= 1.0 + 1e-4;
        }

        // The other exact method solves every node again, warm from the
        // inner node outwards on each side; a node it cannot reach cuts its
        // side there (only checked nodes are served).
        // The inner node's deflection is its solve's, within rounding of
        // inner_d: the nearest node is it.
        let at_inner = (0..nodes.len())
            .min_by(|&a, &b| {
                let off = |i: usize| (nodes[i].state.deflection - inner_d).abs();
                off(a).total_cmp(&off(b))
            })
            .expect("at least two nodes");
        let mut checked: Vec<Option<State>> = vec![None; nodes.len()];
        let mut cross_check: f64 = 0.0;
        // The node furthest past what is allowed it, and its disagreement.
        let mut worst_excess: f64 = 0.0;
        let mut worst_at = (inner_d, 0.0);
        let inner_shot = if inner_d == 0.0 {
            Ok(checker.zero_force())
        } else {
            checker.solve_deflection(inner_d, None)
        };
        let mut keep = (0, nodes.len());
        if let Ok(first) = inner_shot {
            for order in [
                (at_inner..nodes.len()).collect::<Vec<_>>(),
                (0..=at_inner).rev().collect(),
            ] {
                let mut prev = first.clone();
                for i in order {
                    let node = &nodes[i].state;
                    let off = |s: &State| (s.force - node.force).abs() / scale(node.force);
                    let shot = if i == at_inner {
                        Ok(prev.clone())
                    } else {
                        match solve_on_from(checker, &prev, node.deflection, 3) {
                            // A warm start can land on another state near a
                            // limit (a contact radius at Rp): the cold solve
                            // decides before the methods are said to differ.
                            Ok(s) if off(&s) <= options.target => Ok(s),
                            warm => checker.solve_deflection(node.deflection, None).or(warm),
                        }
                    };
                    match shot {
                        Ok(shot) => {
                            let off = off(&shot);
                            if off > cross_check {
                                cross_check = off;
                            }
                            // Beyond the target by more than the two
                            // methods' own bounds allow (the shooting's
                            // floor, 100 tol k R0, is above a tight target
                            // near a point contact's f = 0).
                            let allowed = options.target * scale(node.force)
                                + exact_error_bound(checker, node.force, node.stiffness)
                                + q.error_bound(node, k_linear);
                            let excess = (shot.force - node.force).abs() / allowed;
                            if excess > worst_excess {
                                worst_excess = excess;
                                worst_at = (node.deflection, off);
                            }
                            prev = shot.clone();
                            checked[i] = Some(shot);
                        }
                        Err(e) => {
                            let why = format!(
                                "dD = {:e} m: the shooting cannot check this node ({e})",
                                node.deflection
                            );
                            if i > at_inner {
                                keep.1 = i;
                                cut[1] = Some(why);
                            } else {
                                keep.0 = i + 1;
                                cut[0] = Some(why);
                            }
                            break;
                        }
                    }
                }
            }
        } else {
            keep = (at_inner, at_inner + 1);
        }
        if worst_excess > 1.0 {
            return Err(ModelError::CrossCheck {
                deflection: worst_at.0,
                disagreement: worst_at.1,
                target: options.target,
            });
        }
        if keep.1 - keep.0 < 2 {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: 0.0,
                limit: format!(
                    "the shooting could check no interval beside dD = {inner_d:e} m ({})",
                    cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                ),
            });
        }
        let nodes: Vec<Node> = nodes.drain(keep.0..keep.1).collect();
        let checked: Vec<State> = checked
            .drain(keep.0..keep.1)
            .map(|s| s.expect("every kept node was checked"))
            .collect();
        let midpoint_error: Vec<f64> = midpoint.drain(keep.0..keep.1 - 1).collect();

        let col =
            |f: fn(&RouletteState) -> f64| nodes.iter().map(|n| f(&n.state)).collect::<Vec<f64>>();
        // A node without a derivative (the side's end where D turns: the
        // linear propagation diverges there) keeps its force; its
        // uncertainty is NaN, not a refusal of the table.
        let uncertainty = match propagation {
            Some(p) => checked
                .iter()
                .map(|s| p.cell_derivatives(checker, s).unwrap_or([f64::NAN; 10]))
                .collect(),
            None => Vec::new(),
        };
        let (node_error, deflection_error) = q.error_floors();
        let mut table = Table {
            scene: *q.scene(),
            pressure: q.pressure(),
            length,
            deflection: col(|s| s.deflection),
            force: col(|s| s.force),
            stiffness: col(|s| s.stiffness),
            contact_radius: col(|s| s.contact_radius),
            tension: col(|s| s.tension),
            curvature_radius: col(|s| s.curvature_radius),
            projection_length: col(|s| s.projection_length),
            slopes: Default::default(),
            midpoint_error,
            linear_error: Vec::new(),
            // The nodes are the quadrature's; how far the shooting puts
            // them is added, so the bound holds against either method.
            node_error: node_error + cross_check,
            deflection_error,
            cross_check,
            k_linear,
            planned: (lo, hi),
            cut,
            uncertainty,
            build_time: started.elapsed(),
            hint: Hint::default(),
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

    /// The largest relative disagreement of the two exact methods over the
    /// nodes (the shooting against the quadrature's node force, relative to
    /// the force scale there).
    pub fn cross_check(&self) -> f64 {
        self.cross_check
    }

    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The deflection range planned: the scene's branch, short of its
    /// singular ends.
    pub fn planned_range(&self) -> (f64, f64) {
        self.planned
    }

    /// Why the table stops short of its planned low end and high end (None
    /// where it reaches it).
    pub fn cut(&self) -> [Option<&str>; 2] {
        [self.cut[0].as_deref(), self.cut[1].as_deref()]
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
        let x = &self.deflection;
        let n = x.len();
        if !(deflection >= x[0] && deflection <= x[n - 1]) {
            return None;
        }
        // The hinted interval or a neighbour, else the search; the same
        // interval either way (a node belongs to the interval it starts,
        // the last node to the last interval).
        let inside = |i: usize| x[i] <= deflection && (deflection < x[i + 1] || i == n - 2);
        let hint = self.hint.get().min(n - 2);
        for i in [hint, hint + 1, hint.wrapping_sub(1)] {
            if i <= n - 2 && inside(i) {
                self.hint.set(i);
                return Some(i);
            }
        }
        let i = x
            .partition_point(|&d| d <= deflection)
            .saturating_sub(1)
            .min(n - 2);
        self.hint.set(i);
        Some(i)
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
    /// transducer of stiffness k at `pressure` (X = dD without one, k = 0).
    pub fn node_displacements(&self, series_stiffness: f64, pressure: f64) -> Vec<f64> {
        let scale = pressure / self.pressure;
        self.deflection
            .iter()
            .zip(&self.force)
            .map(|(d, f)| {
                if series_stiffness > 0.0 {
                    d + scale * f / series_stiffness
                } else {
                    *d
                }
            })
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
        let basis = Basis::new(deflection, x0, x1);
        let (f, k) = (&self.force, &self.stiffness);
        let force = basis.value(f[i], f[i + 1], k[i], k[i + 1]);
        let stiffness = basis.slope(f[i], f[i + 1], k[i], k[i + 1]);
        let t = (deflection - x0) / (x1 - x0);
        let cubic = |v: &[f64], d: &[f64]| basis.value(v[i], v[i + 1], d[i], d[i + 1]);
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

    /// The carried derivatives at dD in interval `index`, rescaled to
    /// `pressure` (at fixed dD the closure's derivatives scale with dp where
    /// the table does); None without them.
    #[inline]
    fn cell_derivatives(
        &self,
        index: usize,
        deflection: f64,
        pressure: f64,
    ) -> Option<CellDerivatives> {
        let (a, b) = (
            self.uncertainty.get(index)?,
            self.uncertainty.get(index + 1)?,
        );
        let (x0, x1) = (self.deflection[index], self.deflection[index + 1]);
        let t = (deflection - x0) / (x1 - x0);
        let scale = pressure / self.pressure;
        let mut out = [0.0; 10];
        for i in 0..out.len() {
            out[i] = ((1.0 - t) * a[i] + t * b[i]) * scale;
        }
        Some(out)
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

/// A table build for one pressure, to run anywhere (it is `Send`): the node
/// runs these on a thread of its own, so that a pressure change never waits
/// for a table.
#[derive(Clone, Debug)]
pub struct TableJob {
    scene: crate::model::ModelScene,
    pressure: f64,
    /// The uncertainties whose derivatives the table carries, and the
    /// piezo's sign.
    sigmas: Sigmas,
    piezo_sign: f64,
    table_options: TableOptions,
    solve_options: SolveOptions,
}

impl TableJob {
    /// The pressure (Pa) the table is for.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// Builds the table (tens of ms).
    pub fn run(&self) -> Result<Table, ModelError> {
        let q = quadrature(&self.scene, self.pressure, self.solve_options)?;
        let solver = Solver::new(&self.scene, self.pressure, self.solve_options)?;
        let propagation = Propagation::new(&solver, &self.sigmas, self.piezo_sign)?;
        Table::build_with(
            &q,
            &solver,
            q.zero_force_geometry().k_eq29(),
            self.table_options,
            propagation.as_ref(),
        )
    }
}

/// Tables at several pressures of a scene whose curve moves with the
/// pressure (K_A, adhesion: [`crate::model::ModelScene::shape_scales_with_pressure`]
/// is false). Between two of them the force at a deflection is interpolated
/// linearly in pressure; the error of that is measured where a table is
/// added inside a gap (the new table against the interpolation of its
/// neighbours), and the gaps it leaves are bounded by that measurement
/// (linear interpolation errors go as the square of the gap: a quarter,
/// times a safety factor of 2).
#[derive(Clone, Debug, Default)]
struct Slices {
    /// Sorted by pressure.
    tables: Vec<Table>,
    /// Per gap between tables i and i + 1: the largest relative error of the
    /// interpolation in pressure (at the gap's middle), or None where no
    /// measurement bounds it yet.
    gaps: Vec<Option<f64>>,
}

/// Widest step in pressure (relative) by which the slices grow outwards.
const SLICE_STEP: f64 = 0.02;
/// Gaps narrower than this (relative) are not split further.
const MIN_GAP: f64 = 1e-4;
/// Interpolation in pressure is refined until its bound is below this
/// (relative to the force).
const PRESSURE_TARGET: f64 = 1e-6;
/// At most this many tables are kept (the farthest from the pressure in use
/// go first).
const MAX_SLICES: usize = 48;

/// How the tables serve the pressure in use.
#[derive(Clone, Copy, Debug, PartialEq)]
enum View {
    /// No table for this pressure: the exact tier serves it.
    None,
    /// One table, at this pressure or rescaled to it.
    One(usize),
    /// Between tables `lo` and `lo + 1`, a fraction `t` of the way, with
    /// the relative bound of the interpolation in pressure there.
    Between { lo: usize, t: f64, bound: f64 },
}

impl Slices {
    fn view(&self, pressure: f64) -> View {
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
    fn wanted(&self, pressure: f64) -> Option<f64> {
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
    fn insert(&mut self, table: Table, in_use: f64) {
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
fn interpolation_error(a: &Table, b: &Table, mid: &Table, t: f64) -> f64 {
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
enum Tables {
    /// The exact tier alone needs none.
    None,
    /// Constant area, no adhesion: one table for every pressure.
    Scaled(Box<Table>),
    Slices(Slices),
}

/// Turns measured displacements into force estimates with the configured
/// tier, keeping what each tier needs (solver, tables, last solution).
///
/// A pressure change ([`Estimator::set_pressure`]) never builds a table: it
/// moves the solver (a rescaling, or one warm f = 0 solve) and picks what
/// the tables in hand can serve at the new pressure, with the bound of
/// that; where they cannot, the exact tier answers until
/// [`Estimator::wanted_table`]'s job has run (off the sample path in the
/// node) and [`Estimator::add_table`] took its result.
pub struct Estimator {
    params: Params,
    /// The exact tier's solver (the quadrature) at the current pressure.
    quadrature: Roulette,
    /// The shooting at the current pressure: the limits and stiffness
    /// report, the calibration uncertainty's derivatives, and the check of
    /// every table node. Moved to a new pressure when first asked for
    /// there, not on the sample path: a K_A scene's shooting solves its
    /// f = 0 state anew (tens of microseconds), the quadrature's is closed.
    shooting: Shooting,
    /// k_eq29 at the current pressure.
    k_linear: f64,
    tables: Tables,
    view: View,
    /// X = dD + f/k at the nodes of the table in view (View::One), for the
    /// current pressure.
    series_nodes: Vec<f64>,
    /// The exact tier's last state (its warm start).
    last: Option<RouletteState>,
    /// The shooting's state at the exact tier's last displacement, where
    /// the uncertainty needed it (its derivatives come from the shooting).
    last_shot: Option<(f64, State)>,
    /// The f = 0 state's geometry, reported by the linear tier.
    zero: ZeroSummary,
    table_options: TableOptions,
    /// Why there is no table at all (its build failed outright).
    table_problem: Option<String>,
    /// The calibration uncertainty's propagation at the current pressure
    /// (None without sigmas).
    propagation: Option<Propagation>,
}

/// The shooting made at some pressure, and at the current one once asked
/// for.
struct Shooting {
    made: Solver,
    now: std::sync::OnceLock<Result<Solver, ModelError>>,
}

impl Shooting {
    fn new(made: Solver) -> Shooting {
        let now = std::sync::OnceLock::new();
        let _ = now.set(Ok(made.clone()));
        Shooting { made, now }
    }

    /// The shooting at `pressure` (the estimator's current one).
    fn at(&self, pressure: f64) -> Result<&Solver, ModelError> {
        self.now
            .get_or_init(|| self.made.at_pressure(pressure))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Forgets the current pressure's solver (keeping the latest one made,
    /// to move from).
    fn moved(&mut self) {
        if let Some(Ok(s)) = self.now.take() {
            self.made = s;
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct ZeroSummary {
    contact_radius: f64,
    tension: f64,
    curvature_radius: f64,
    projection_length: f64,
}

impl ZeroSummary {
    fn of(q: &Roulette) -> Self {
        let z = q.zero_force();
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
        let q = quadrature(&params.model_scene(), params.pressure, solve_options)?;
        let solver = Solver::new(&params.model_scene(), params.pressure, solve_options)?;
        let k_linear = q.zero_force_geometry().k_eq29();
        let propagation = Propagation::new(&solver, &params.sigmas, params.piezo_sign)?;
        let mut table_problem = None;
        let tables = if params.tier == Tier::Exact {
            Tables::None
        } else {
            // A table that cannot be built at all (no state beside f = 0
            // could be tabulated) leaves the exact tier to serve: a scene
            // with states is never refused for its table.
            match Table::build_with(&q, &solver, k_linear, table_options, propagation.as_ref()) {
                Ok(table) if solver.scene().shape_scales_with_pressure() => {
                    Tables::Scaled(Box::new(table))
                }
                Ok(table) => Tables::Slices(Slices {
                    tables: vec![table],
                    gaps: Vec::new(),
                }),
                Err(e) => {
                    table_problem = Some(e.to_string());
                    Tables::None
                }
            }
        };
        let mut estimator = Estimator {
            params: params.clone(),
            zero: ZeroSummary::of(&q),
            quadrature: q,
            shooting: Shooting::new(solver),
            k_linear,
            tables,
            view: View::None,
            series_nodes: Vec::new(),
            last: None,
            last_shot: None,
            table_options,
            table_problem,
            propagation,
        };
        estimator.update_view();
        Ok(estimator)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The shooting at the current pressure (limits, the stiffness
    /// report, the uncertainty's derivatives, the tables' check), made
    /// here if a pressure move left it for later. Should the shooting
    /// refuse a pressure the quadrature took, this is the shooting at the
    /// last pressure it took, and [`Estimator::shooting`] says why.
    pub fn solver(&self) -> &Solver {
        self.shooting().unwrap_or(&self.shooting.made)
    }

    /// The shooting at the current pressure, or why it has none.
    pub fn shooting(&self) -> Result<&Solver, ModelError> {
        self.shooting.at(self.pressure())
    }

    /// The exact tier's solver (the quadrature) at the current pressure.
    pub fn quadrature(&self) -> &Roulette {
        &self.quadrature
    }

    /// The cross-check of the table in view (the largest relative
    /// disagreement of the two exact methods over its nodes); None without
    /// a table.
    pub fn table_cross_check(&self) -> Option<f64> {
        self.table().map(Table::cross_check)
    }

    /// The table serving the pressure in use, or the nearest one.
    pub fn table(&self) -> Option<&Table> {
        match (&self.tables, self.view) {
            (Tables::None, _) => None,
            (Tables::Scaled(t), _) => Some(t),
            (Tables::Slices(s), View::One(i) | View::Between { lo: i, .. }) => s.tables.get(i),
            (Tables::Slices(s), View::None) => {
                let p = self.pressure();
                s.tables
                    .iter()
                    .min_by(|a, b| (a.pressure - p).abs().total_cmp(&(b.pressure - p).abs()))
            }
        }
    }

    /// How many tables are in hand (one for a scene that rescales).
    pub fn table_count(&self) -> usize {
        match &self.tables {
            Tables::None => 0,
            Tables::Scaled(_) => 1,
            Tables::Slices(s) => s.tables.len(),
        }
    }

    /// The full state of the last exact solve (the exact tier's estimates
    /// carry only the reported quantities).
    pub fn last_exact_state(&self) -> Option<&RouletteState> {
        self.last.as_ref()
    }

    pub fn pressure(&self) -> f64 {
        self.quadrature.pressure()
    }

    /// Moves to suction `pressure` (Pa): the solver rescaled (constant area,
    /// no adhesion: nothing is solved) or set up with one warm f = 0 solve,
    /// and the tables in hand looked up for it. Never builds a table. On
    /// error nothing changes.
    pub fn set_pressure(&mut self, pressure: f64) -> Result<(), ModelError> {
        if pressure == self.quadrature.pressure() {
            return Ok(());
        }
        let q = self.quadrature.at_pressure(pressure)?;
        // With sigmas the propagation needs the shooting at once; without,
        // it is made when first asked for.
        let moved = match &self.propagation {
            Some(p) => {
                let solver = self.solver().at_pressure(pressure)?;
                Some((p.at_pressure(&solver)?, solver))
            }
            None => None,
        };
        self.shooting.moved();
        if let Some((propagation, solver)) = moved {
            self.propagation = propagation;
            self.shooting = Shooting::new(solver);
        }
        self.k_linear = q.zero_force_geometry().k_eq29();
        self.zero = ZeroSummary::of(&q);
        self.quadrature = q;
        self.params.pressure = pressure;
        self.update_view();
        Ok(())
    }

    /// The table build that would serve the pressure in use better (none
    /// for a scene that rescales, or when the tables in hand serve it within
    /// their target): run it anywhere, then [`Estimator::add_table`].
    pub fn wanted_table(&self) -> Option<TableJob> {
        let Tables::Slices(s) = &self.tables else {
            return None;
        };
        let pressure = s.wanted(self.pressure())?;
        Some(TableJob {
            scene: self.params.model_scene(),
            pressure,
            sigmas: self.params.sigmas,
            piezo_sign: self.params.piezo_sign,
            table_options: self.table_options,
            solve_options: SolveOptions {
                tolerance: self.shooting.made.tolerance(),
            },
        })
    }

    /// Takes a table a [`TableJob`] built (of this scene; one of another
    /// scene, after a parameter change, is ignored).
    pub fn add_table(&mut self, table: Table) {
        let in_use = self.pressure();
        if let Tables::Slices(s) = &mut self.tables {
            if table.scene == self.params.model_scene() {
                s.insert(table, in_use);
            }
        }
        self.update_view();
    }

    /// Builds, here and now, every table the pressure in use wants (at most
    /// `max` of them): for offline use, where nothing runs in the
    /// background.
    pub fn fill_tables(&mut self, max: usize) -> Result<(), ModelError> {
        for _ in 0..max {
            let Some(job) = self.wanted_table() else {
                break;
            };
            self.add_table(job.run()?);
        }
        Ok(())
    }

    fn update_view(&mut self) {
        let pressure = self.pressure();
        self.view = match &self.tables {
            Tables::None => View::None,
            Tables::Scaled(_) => View::One(0),
            Tables::Slices(s) => s.view(pressure),
        };
        let k_series = self.params.series_stiffness;
        self.series_nodes = match (self.view, k_series > 0.0) {
            (View::One(_), true) => self
                .table()
                .map(|t| t.node_displacements(k_series, pressure))
                .unwrap_or_default(),
            _ => Vec::new(),
        };
    }

    /// The linear springs and limits at the current pressure.
    pub fn stiffness(&self) -> Result<StiffnessReport, ModelError> {
        let mut report = self.shooting()?.stiffness_report()?;
        if let Some(p) = &self.propagation {
            p.fill_stiffness(&mut report);
        }
        Ok(report)
    }

    /// The force for one measured displacement X (m).
    pub fn estimate(&mut self, displacement: f64) -> Estimate {
        self.estimate_with(displacement, self.params.tier)
    }

    /// As [`Estimator::estimate`], with a tier chosen for this sample.
    pub fn estimate_with(&mut self, displacement: f64, tier: Tier) -> Estimate {
        let pressure = self.pressure();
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
                    let why = self.no_table_here(displacement);
                    let mut e = self.exact(displacement, Status::TierFallback);
                    if e.valid {
                        e.message = match why {
                            Some(why) => format!("{why}: solved exactly"),
                            None if self.view == View::None => {
                                "no table for this pressure yet: solved exactly".into()
                            }
                            None => "outside the table's range: solved exactly".into(),
                        };
                    }
                    e
                }
            },
            Tier::Auto => {
                // |error| <= bound <= budget |f_est| / (1 + budget) keeps the
                // error within budget of the exact force too.
                let budget = self.params.error_budget;
                let meets = |e: &Estimate| e.error_bound * (1.0 + budget) <= budget * e.force.abs();
                if let Some(table) = self.table_estimate(displacement) {
                    if let Some(linear) = self.linear_from(displacement, Some(&table)) {
                        if meets(&linear) {
                            return linear;
                        }
                    }
                    if meets(&table) && table.status != Status::PastForceMaximum {
                        return table;
                    }
                } else if let Some(why) = self.no_table_here(displacement) {
                    // Where the table was meant to serve and could not be
                    // built: the estimate says so.
                    let mut e = self.exact(displacement, Status::TierFallback);
                    if e.valid {
                        e.message = format!("{why}: solved exactly");
                    }
                    return e;
                }
                self.exact(displacement, Status::Ok)
            }
        }
    }

    /// Why no table serves X (m) where one was planned to: the build
    /// failed outright, or stopped short of this side's end. None where the
    /// table was never meant to serve (past its planned range, or no table
    /// for this pressure yet).
    fn no_table_here(&self, displacement: f64) -> Option<String> {
        if let Some(why) = &self.table_problem {
            return Some(format!("no table could be built ({why})"));
        }
        if self.view == View::None {
            return None;
        }
        let table = self.table()?;
        let k = self.params.series_stiffness;
        let scale = self.pressure() / table.pressure;
        let x = |i: usize| {
            let d = table.deflection[i];
            if k > 0.0 {
                d + scale * table.force[i] / k
            } else {
                d
            }
        };
        let n = table.len();
        let why = if displacement < x(0) {
            table.cut[0].as_deref()
        } else if displacement > x(n - 1) {
            table.cut[1].as_deref()
        } else {
            None
        }?;
        Some(format!(
            "the table stops short of this side's end, where its build could not follow the branch ({why})"
        ))
    }

    fn linear(&mut self, displacement: f64) -> Estimate {
        let table = self.table_estimate(displacement);
        if let Some(e) = self.linear_from(displacement, table.as_ref()) {
            return e;
        }
        // No table covers this sample: the exact solve gives the bound (and
        // says where there is no state at all).
        let exact = self.exact(displacement, Status::Ok);
        if !exact.valid {
            return Estimate {
                tier: Tier::Linear,
                ..exact
            };
        }
        Estimate {
            force_uncertainty: exact.force_uncertainty,
            uncertainty_note: exact.uncertainty_note,
            ..self.spring(displacement, |force| {
                1.01 * ((force - exact.force).abs() + exact.error_bound)
            })
        }
    }

    /// The linear spring's estimate with its bound from the table's answer
    /// here (None without one).
    fn linear_from(&self, displacement: f64, table: Option<&Estimate>) -> Option<Estimate> {
        let table = table?;
        let tabulated = match (self.view, self.params.series_stiffness > 0.0) {
            // The tabulated relative errors hold at equal dD at the table's
            // own pressure (or one it rescales to).
            (View::One(_), false) => self
                .table()
                .and_then(|t| t.locate(displacement).map(|i| t.linear_relative_error(i))),
            _ => None,
        };
        let spring = match tabulated {
            Some(rel) => self.spring(displacement, |force| rel * force.abs()),
            // Elsewhere, and with a series spring (equal X, not dD):
            // against the table's force at this X.
            None => self.spring(displacement, |force| {
                1.01 * ((force - table.force).abs() + table.error_bound)
            }),
        };
        // The calibration uncertainty is the model's, whichever tier
        // approximates the model: the table's here.
        Some(Estimate {
            force_uncertainty: table.force_uncertainty,
            uncertainty_note: table.uncertainty_note,
            ..spring
        })
    }

    /// f = k29 dD with the bound `bound(force)`.
    fn spring(&self, displacement: f64, bound: impl Fn(f64) -> f64) -> Estimate {
        // X = dD + f/k and f = k29 dD give dD = X / (1 + k29/k).
        let k = self.k_linear;
        let deflection = if self.params.series_stiffness > 0.0 {
            displacement / (1.0 + k / self.params.series_stiffness)
        } else {
            displacement
        };
        let force = k * deflection;
        let zero = self.zero;
        Estimate {
            displacement,
            deflection,
            force,
            contact_radius: zero.contact_radius,
            stiffness: k,
            tension: zero.tension,
            curvature_radius: zero.curvature_radius,
            projection_length: zero.projection_length,
            pressure: self.pressure(),
            tier: Tier::Linear,
            error_bound: bound(force),
            force_uncertainty: f64::NAN,
            uncertainty_note: None,
            valid: true,
            status: Status::Ok,
            message: String::new(),
        }
    }

    fn table_estimate(&self, displacement: f64) -> Option<Estimate> {
        self.table_lookup(displacement).map(|(e, _)| e)
    }

    /// The table tier's estimate at X and, with sigmas, its uncertainty
    /// budget from the derivatives the table carries.
    fn table_lookup(&self, displacement: f64) -> Option<(Estimate, Option<Budget>)> {
        let pressure = self.pressure();
        let k_series = self.params.series_stiffness;
        let carried = self.propagation.is_some();
        let (deflection, v, cell) = match (self.view, &self.tables) {
            (View::None, _) | (_, Tables::None) => return None,
            (View::One(_), _) => {
                let table = self.table()?;
                let d = if k_series > 0.0 {
                    table.deflection_for(&self.series_nodes, displacement, k_series, pressure)?
                } else {
                    displacement
                };
                let v = table.interpolate(d, pressure)?;
                let cell = carried
                    .then(|| table.cell_derivatives(v.index, d, pressure))
                    .flatten();
                (d, v, cell)
            }
            (View::Between { lo, t, bound }, Tables::Slices(s)) => {
                let (a, b) = (&s.tables[lo], &s.tables[lo + 1]);
                let at = |d: f64| between(a, b, t, bound, d, pressure);
                let d = if k_series > 0.0 {
                    series_deflection(a, b, displacement, k_series, |d| {
                        at(d).map(|v| (v.force, v.stiffness))
                    })?
                } else {
                    displacement
                };
                let cell = carried
                    .then(|| {
                        let of = |t: &Table| t.cell_derivatives(t.locate(d)?, d, pressure);
                        let (ca, cb) = (of(a)?, of(b)?);
                        let mut out = ca;
                        for i in 0..out.len() {
                            out[i] = (1.0 - t) * ca[i] + t * cb[i];
                        }
                        Some(out)
                    })
                    .flatten();
                (d, at(d)?, cell)
            }
            (View::Between { .. }, Tables::Scaled(_)) => return None,
        };
        let budget = self
            .propagation
            .as_ref()
            .zip(cell)
            .map(|(p, c)| p.compose(v.force, v.stiffness, deflection, &c));
        let (force_uncertainty, uncertainty_note) = self.uncertainty_of(v.force, budget.as_ref());
        let past = v.force > 0.0 && v.stiffness < 0.0;
        let e = Estimate {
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
            force_uncertainty,
            uncertainty_note,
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
        };
        Some((e, budget))
    }

    /// sigma_f and the note on its trust, NaN and None without a budget
    /// (no sigmas, or no derivative here).
    fn uncertainty_of(&self, force: f64, budget: Option<&Budget>) -> (f64, Option<&'static str>) {
        match (budget, &self.propagation) {
            (Some(b), Some(p)) => (
                b.force_uncertainty,
                p.near_limit(force, b.force_uncertainty),
            ),
            _ => (f64::NAN, None),
        }
    }

    /// The calibration uncertainty budget of an estimate this estimator
    /// just made (the per-input contributions behind `force_uncertainty`),
    /// from the same tier: the exact tier's from its last state, the table's
    /// and the linear tier's from the derivatives the table carries. None
    /// without sigmas or for an invalid estimate.
    pub fn budget(&self, e: &Estimate) -> Option<Budget> {
        if !e.valid {
            return None;
        }
        let p = self.propagation.as_ref()?;
        match e.tier {
            Tier::Exact => {
                let (_, s) = self
                    .last_shot
                    .as_ref()
                    .filter(|(x, _)| *x == e.displacement)?;
                p.budget(self.shooting().ok()?, s)
            }
            _ => match self.table_lookup(e.displacement) {
                Some((_, b)) => b,
                None => {
                    let from = self.last_shot.as_ref().map(|(_, s)| s);
                    let solver = self.shooting().ok()?;
                    let s = solver.solve_displacement(e.displacement, from).ok()?;
                    p.budget(solver, &s)
                }
            },
        }
    }

    /// The calibration uncertainty's propagation in use (None without sigmas).
    pub fn propagation(&self) -> Option<&Propagation> {
        self.propagation.as_ref()
    }

    fn exact(&mut self, displacement: f64, status: Status) -> Estimate {
        let pressure = self.pressure();
        match self
            .quadrature
            .solve_displacement_from(displacement, self.last.as_ref())
        {
            Ok(s) => {
                let past = s.past_force_maximum;
                // The uncertainty's derivatives are the shooting's (its
                // linear response at the same state).
                let budget = self.propagation.as_ref().and_then(|p| {
                    let from = self.last_shot.as_ref().map(|(_, s)| s);
                    let solver = self.shooting.at(pressure).ok()?;
                    let shot = solver.solve_displacement(displacement, from).ok()?;
                    let budget = p.budget(solver, &shot);
                    self.last_shot = Some((displacement, shot));
                    budget
                });
                let (force_uncertainty, uncertainty_note) =
                    self.uncertainty_of(s.force, budget.as_ref());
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
                    error_bound: self.quadrature.error_bound(&s, self.k_linear),
                    force_uncertainty,
                    uncertainty_note,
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

/// The state at dD between tables `a` and `b` (a fraction `t` of the way in
/// pressure), both rescaled to `pressure` and combined linearly, with both
/// tables' bounds and the pressure interpolation's (`bound`, relative).
fn between(a: &Table, b: &Table, t: f64, bound: f64, d: f64, pressure: f64) -> Option<TableValue> {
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
fn series_deflection(
    a: &Table,
    b: &Table,
    displacement: f64,
    k_series: f64,
    at: impl Fn(f64) -> Option<(f64, f64)>,
) -> Option<f64> {
    let (a0, a1) = a.range();
    let (b0, b1) = b.range();
    let (mut lo, mut hi) = (a0.max(b0), a1.min(b1));
    let x = |d: f64| at(d).map(|(f, k)| (d + f / k_series - displacement, 1.0 + k / k_series));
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
