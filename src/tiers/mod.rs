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

mod lookup;
mod slices;
mod table;

use slices::*;
pub use table::{quadrature, table_range, Table, TableJob, TableOptions, TableValue};

/// Why an estimate is what it is; the numbers match ForceEstimate.msg, the
/// names ([`Status::as_str`]) its constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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

impl Status {
    /// Every status, in the order of its number.
    pub const ALL: [Status; 6] = [
        Status::Ok,
        Status::PastForceMaximum,
        Status::TierFallback,
        Status::NoPressureYet,
        Status::NoSolution,
        Status::BadInput,
    ];

    /// The name of ForceEstimate.msg's constant, as `bfp solve --json`
    /// writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "OK",
            Status::PastForceMaximum => "PAST_FORCE_MAXIMUM",
            Status::TierFallback => "TIER_FALLBACK",
            Status::NoPressureYet => "NO_PRESSURE_YET",
            Status::NoSolution => "NO_SOLUTION",
            Status::BadInput => "BAD_INPUT",
        }
    }

    /// The status of ForceEstimate.msg's number `code`, if there is one.
    pub fn from_code(code: u8) -> Option<Status> {
        Status::ALL.get(usize::from(code)).copied()
    }
}

impl Serialize for Status {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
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

/// Never a non-finite number marked valid, whatever a tier returned: what
/// the node publishes of every estimate, and what the Python package's
/// `Scene.forces` returns.
pub fn guard_finite(mut e: Estimate) -> Estimate {
    if e.valid && !(e.force.is_finite() && e.deflection.is_finite()) {
        e.valid = false;
        e.status = Status::NoSolution;
        e.message = format!(
            "the {} tier returned a non-finite result (force {} N, deflection {} m){}{}",
            e.tier,
            e.force,
            e.deflection,
            if e.message.is_empty() { "" } else { "; " },
            e.message
        );
    }
    e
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

/// Turns measured displacements into force estimates with the configured
/// tier, keeping what each tier needs (solver, tables, last solution).
///
/// A pressure change ([`Estimator::set_pressure`]) never builds a table: it
/// moves the solver (a rescaling, or one warm f = 0 solve) and picks what
/// the tables in hand can serve at the new pressure, with the bound of
/// that; where they cannot, the exact tier answers until
/// [`Estimator::wanted_table`]'s job has run (off the sample path in the
/// node) and [`Estimator::add_table`] took its result.
#[derive(Clone)]
pub struct Estimator {
    params: Params,
    /// The exact tier's solver (the quadrature) at the current pressure.
    quadrature: Roulette,
    /// The shooting at the current pressure: the limits and stiffness
    /// report, and the check of every table node (the calibration
    /// uncertainty's derivatives are the quadrature's). Moved to a new
    /// pressure when first asked for there, not on the sample path: a K_A
    /// scene's shooting solves its f = 0 state anew (tens of
    /// microseconds), the quadrature's is closed.
    shooting: Shooting,
    /// k_eq29 at the current pressure.
    k_linear: f64,
    tables: Tables,
    view: View,
    /// X = dD + f/k at the nodes of the table in view (View::One; the
    /// lower one for View::Between), for the current pressure.
    series_nodes: Vec<f64>,
    /// The interval of `series_nodes` the last lookup found.
    series_hint: table::Hint,
    /// The exact tier's last state (its warm start, and the state its
    /// budget is read at) and the displacement it was solved for.
    last: Option<RouletteState>,
    last_displacement: f64,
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
#[derive(Clone)]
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
        let propagation = Propagation::for_quadrature(&q, &params.sigmas, params.piezo_sign)?;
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
            series_hint: Default::default(),
            last: None,
            last_displacement: f64::NAN,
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
        // The propagation moves with the quadrature (a rescaling, or the
        // perturbed scenes' f = 0 spheres); the shooting is made when
        // first asked for.
        let propagation = match &self.propagation {
            Some(p) => p.at_quadrature_pressure(&q)?,
            None => None,
        };
        self.shooting.moved();
        self.propagation = propagation;
        // The last state stays a warm start, but no estimate's budget is
        // read at it at the new pressure.
        self.last_displacement = f64::NAN;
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
        // Between two tables, the lower one's nodes: its answer starts the
        // Newton on the interpolation of both.
        self.series_nodes = match (self.view, k_series > 0.0) {
            (View::One(_) | View::Between { .. }, true) => self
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

    #[inline(always)]
    fn table_estimate(&self, displacement: f64) -> Option<Estimate> {
        let (deflection, v) = self.table_point(displacement)?;
        let budget = self.table_budget(deflection, &v);
        Some(self.table_estimate_at(displacement, deflection, &v, budget.as_ref()))
    }

    /// The table tier's estimate at X and, with sigmas, its uncertainty
    /// budget from the derivatives the table carries.
    fn table_lookup(&self, displacement: f64) -> Option<(Estimate, Option<Budget>)> {
        let (deflection, v) = self.table_point(displacement)?;
        let budget = self.table_budget(deflection, &v);
        let e = self.table_estimate_at(displacement, deflection, &v, budget.as_ref());
        Some((e, budget))
    }

    /// The table's dD and state at X.
    #[inline(always)]
    fn table_point(&self, displacement: f64) -> Option<(f64, TableValue)> {
        let pressure = self.pressure();
        let k_series = self.params.series_stiffness;
        match (self.view, &self.tables) {
            (View::None, _) | (_, Tables::None) => None,
            (View::One(_), _) => {
                let table = self.table()?;
                if k_series > 0.0 {
                    let (i, t) = table.deflection_for(
                        &self.series_nodes,
                        &self.series_hint,
                        displacement,
                        k_series,
                        pressure,
                    )?;
                    let piece = &table.pieces[i];
                    Some((piece.x0 + piece.h * t, table.value_at(i, t, pressure)))
                } else {
                    Some((displacement, table.interpolate(displacement, pressure)?))
                }
            }
            (View::Between { lo, t, bound }, Tables::Slices(s)) => {
                let (a, b) = (&s.tables[lo], &s.tables[lo + 1]);
                let d = if k_series > 0.0 {
                    let start = a
                        .deflection_for(
                            &self.series_nodes,
                            &self.series_hint,
                            displacement,
                            k_series,
                            pressure,
                        )
                        .map(|(i, t)| a.pieces[i].x0 + a.pieces[i].h * t);
                    series_deflection(a, b, displacement, k_series, start, |d| {
                        let (fa, ka) = a.force_and_stiffness(d, pressure)?;
                        let (fb, kb) = b.force_and_stiffness(d, pressure)?;
                        Some(((1.0 - t) * fa + t * fb, (1.0 - t) * ka + t * kb))
                    })?
                } else {
                    displacement
                };
                Some((d, between(a, b, t, bound, d, pressure)?))
            }
            (View::Between { .. }, Tables::Scaled(_)) => None,
        }
    }

    /// With sigmas, the calibration uncertainty's budget at the table's
    /// state `v` at dD, from the derivatives the tables carry.
    #[inline(always)]
    fn table_budget(&self, deflection: f64, v: &TableValue) -> Option<Budget> {
        let p = self.propagation.as_ref()?;
        let pressure = self.pressure();
        let cell = match (self.view, &self.tables) {
            (View::One(_), _) => self
                .table()?
                .cell_derivatives(v.index, deflection, pressure)?,
            (View::Between { lo, t, .. }, Tables::Slices(s)) => {
                let of = |table: &Table| {
                    table.cell_derivatives(table.locate(deflection)?, deflection, pressure)
                };
                let (ca, cb) = (of(&s.tables[lo])?, of(&s.tables[lo + 1])?);
                let mut out = ca;
                for i in 0..out.len() {
                    out[i] = (1.0 - t) * ca[i] + t * cb[i];
                }
                out
            }
            _ => return None,
        };
        Some(p.compose(v.force, v.stiffness, deflection, &cell))
    }

    #[inline(always)]
    fn table_estimate_at(
        &self,
        displacement: f64,
        deflection: f64,
        v: &TableValue,
        budget: Option<&Budget>,
    ) -> Estimate {
        let (force_uncertainty, uncertainty_note) = self.uncertainty_of(v.force, budget);
        let past = v.force > 0.0 && v.stiffness < 0.0;
        Estimate {
            displacement,
            deflection,
            force: v.force,
            contact_radius: v.contact_radius,
            stiffness: v.stiffness,
            tension: v.tension,
            curvature_radius: v.curvature_radius,
            projection_length: v.projection_length,
            pressure: self.pressure(),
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
        }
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
                let s = self
                    .last
                    .as_ref()
                    .filter(|_| self.last_displacement == e.displacement)?;
                p.quadrature_budget(&self.quadrature, s)
            }
            _ => match self.table_lookup(e.displacement) {
                Some((_, b)) => b,
                None => {
                    let q = &self.quadrature;
                    let s = q
                        .solve_displacement_from(e.displacement, self.last.as_ref())
                        .ok()?;
                    p.quadrature_budget(q, &s)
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
                // The uncertainty's derivatives are the quadrature's own
                // linearization at this state (roulette/linear.rs): no
                // other solve.
                let budget = self
                    .propagation
                    .as_ref()
                    .and_then(|p| p.quadrature_budget(&self.quadrature, &s));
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
                self.last_displacement = displacement;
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

#[cfg(test)]
mod status_tests {
    use super::Status;

    #[test]
    fn every_status_has_its_number_and_its_json_name() {
        for (i, s) in Status::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i);
            assert_eq!(Status::from_code(i as u8), Some(*s));
            assert_eq!(serde_json::to_value(s).unwrap(), s.as_str());
        }
        assert_eq!(Status::from_code(6), None);
        assert_eq!(Status::PastForceMaximum.as_str(), "PAST_FORCE_MAXIMUM");
    }
}
