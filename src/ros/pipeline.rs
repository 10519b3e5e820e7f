//! The node's per-sample path, without DDS: message in -> displacement ->
//! deflection -> tier -> estimate -> message out. The live node and
//! `bfp analyze` both run it, so a recording re-analysed with the same
//! parameters reproduces what the node published.

use crate::model::{ModelError, Solver};
use crate::ros::events::Events;
use crate::ros::msgs::{
    ContactEvent, DiagnosticStatus, FluidPressure, ForceEstimate, Header, JointState, KeyValue,
    Stiffness, WrenchStamped,
};
use crate::scene::Params;
use crate::tiers::{guard_finite, Estimate, Estimator, Status};
use crate::uncertainty::Propagation;

/// What a pressure message did.
#[derive(Clone, Debug, PartialEq)]
pub enum PressureUpdate {
    /// The model follows the pressure (if it moved at all); the calibration
    /// last reported is within `pressure_tolerance` of it.
    Unchanged,
    /// The model moved beyond `pressure_tolerance` of the last reported
    /// calibration: publish this one.
    Recomputed(Stiffness),
    /// Unusable (NaN, infinite, not positive after the offset): the model
    /// keeps the pressure it had; the reason says why.
    Rejected(String),
}

/// What a pressure message did to the model, without the stiffness report
/// (the live node computes that off the sample path, see [`CalibrationJob`]).
#[derive(Clone, Debug, PartialEq)]
pub enum PressureChange {
    /// The same pressure as in use: nothing changes.
    Unchanged,
    /// The model moved to this pressure (Pa); `republish`: beyond
    /// `pressure_tolerance` of the calibration last reported (or the first
    /// pressure message), so the calibration should be published.
    Moved { pressure: f64, republish: bool },
    /// Unusable, or the model refused it; the model keeps its pressure.
    Rejected(String),
}

/// The stiffness report of one scene at one pressure, as a job that needs
/// nothing of the [`Pipeline`] (it is `Send`): the node runs it on a thread
/// of its own so that samples never wait for it.
#[derive(Clone, Debug)]
pub struct CalibrationJob {
    /// The model in hand when the job was made.
    solver: Solver,
    /// The calibration uncertainty's propagation in hand (None without
    /// sigmas), for k_eq29_uncertainty.
    propagation: Option<Propagation>,
    /// Suction dp (Pa).
    pub pressure: f64,
}

impl CalibrationJob {
    /// The springs and limits at the job's pressure (what the `stiffness`
    /// topic and the service carry), from the model in hand moved there
    /// ([`Solver::at_pressure`]): for a scene whose shape scales with the
    /// pressure a rescaling with the limits already walked (microseconds, not
    /// the 16 ms of a fresh scene); otherwise a warm f = 0 solve and a walk
    /// of that pressure's own limits. With sigmas, k_eq29's uncertainty at
    /// that pressure (the propagation rescaled, or made anew with K_A or
    /// adhesion).
    pub fn run(&self) -> Result<Stiffness, ModelError> {
        let solver = self.solver.at_pressure(self.pressure)?;
        let mut report = solver.stiffness_report()?;
        if let Some(p) = &self.propagation {
            if let Some(p) = p.at_pressure(&solver)? {
                p.fill_stiffness(&mut report);
            }
        }
        stiffness_message(&report)
    }
}

/// Counters for diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counters {
    pub samples: u64,
    pub invalid: u64,
    pub bad_input: u64,
    pub no_solution: u64,
    pub fallback: u64,
    pub past_force_maximum: u64,
    pub rejected_pressures: u64,
    /// Valid estimates whose tier bound exceeded a tenth of their
    /// calibration uncertainty (see [`weak_tier`]).
    pub weak_tier: u64,
    /// Valid estimates whose calibration uncertainty is not to be trusted
    /// (a limit within reach of the linear propagation).
    pub uncertainty_untrusted: u64,
}

/// The tier's bound weighs against the calibration uncertainty from here:
/// a numerical error above a tenth of sigma_f adds more than 0.5 % to the
/// combined error (sqrt(1 + 0.1^2) = 1.005), so the tier, not the
/// calibration, is then the weak link.
pub const WEAK_TIER_RATIO: f64 = 0.1;

/// Forces (N) below which neither the bound nor the uncertainty means
/// anything (a femtonewton, far below what any probe resolves): at X = 0
/// the force and most sensitivities are exactly 0, and a tier's absolute
/// floor there is no weak link.
pub const NEGLIGIBLE_FORCE: f64 = 1e-15;

/// Whether an estimate's tier is the weak link: its bound on the force
/// (`force_error`, N) exceeds [`WEAK_TIER_RATIO`] of the calibration
/// uncertainty `force_uncertainty` (N, 1 sigma). False without an
/// uncertainty (NaN: no sigma set) and for bounds below [`NEGLIGIBLE_FORCE`].
pub fn weak_tier(force_error: f64, force_uncertainty: f64) -> bool {
    force_uncertainty.is_finite()
        && force_error > NEGLIGIBLE_FORCE
        && force_error > WEAK_TIER_RATIO * force_uncertainty
}

/// What the last valid estimate said about its calibration uncertainty, for
/// /diagnostics.
#[derive(Clone, Debug, PartialEq)]
struct UncertaintyHealth {
    /// N, 1 sigma (NaN without sigmas) and the tier's bound beside it (N).
    force_uncertainty: f64,
    force_error: f64,
    tier: Option<crate::scene::Tier>,
    weak_tier: bool,
    /// Why the linear propagation is not to be trusted there.
    untrusted: Option<&'static str>,
}

impl Default for UncertaintyHealth {
    fn default() -> Self {
        UncertaintyHealth {
            force_uncertainty: f64::NAN,
            force_error: f64::NAN,
            tier: None,
            weak_tier: false,
            untrusted: None,
        }
    }
}

/// One piezo sample's outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Outputs {
    pub estimate: ForceEstimate,
    /// The WrenchStamped mirror, only for valid estimates.
    pub wrench: Option<WrenchStamped>,
    /// The contact cycle this sample ended, if it ended one.
    pub event: Option<ContactEvent>,
}

/// The node's state between messages.
pub struct Pipeline {
    /// The parameter set as given (the estimator keeps its own copy, with
    /// the pressure in use and the reference pressure resolved).
    params: Params,
    estimator: Estimator,
    /// A pressure message has been accepted.
    pressure_seen: bool,
    /// The last measured suction (Pa), accepted or within tolerance.
    latest_pressure: f64,
    counters: Counters,
    last_status: Status,
    last_message: String,
    last_pressure_problem: Option<String>,
    /// The contact-event detector, fed every estimate.
    events: Events,
    /// The pressure of the calibration last reported (Pa).
    reported_pressure: f64,
    /// The low-passed suction and the stamp (ns) it is for, with
    /// `pressure_time_constant` > 0.
    filtered: Option<(f64, i64)>,
    /// The latest piezo sample's position (m), or why it had none.
    latest_position: Option<Result<f64, String>>,
    /// The calibration uncertainty of the last valid estimate.
    uncertainty: UncertaintyHealth,
}

impl Pipeline {
    pub fn new(params: &Params) -> Result<Pipeline, ModelError> {
        Ok(Pipeline {
            params: params.clone(),
            estimator: Estimator::new(&model_params(params, params.pressure))?,
            pressure_seen: false,
            latest_pressure: params.pressure,
            counters: Counters::default(),
            last_status: Status::Ok,
            last_message: String::new(),
            last_pressure_problem: None,
            events: Events::new(params.events),
            reported_pressure: params.pressure,
            filtered: None,
            latest_position: None,
            uncertainty: UncertaintyHealth::default(),
        })
    }

    /// The parameters as set (`pressure` is the parameter, see
    /// [`Pipeline::pressure`] for the one in use).
    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn estimator(&self) -> &Estimator {
        &self.estimator
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Forgets what depends on the passing of time: the pressure low-pass
    /// and the contact-event detector's state (its baseline, a cycle under
    /// way). For a clock that went backwards (a bag played in a loop), whose
    /// stamps would otherwise meet the state of a later time.
    pub fn restart_time(&mut self) {
        self.filtered = None;
        self.events = Events::new(self.params.events);
    }

    /// The contact-event detector (its summary, its state).
    pub fn events(&self) -> &Events {
        &self.events
    }

    pub fn pressure_seen(&self) -> bool {
        self.pressure_seen
    }

    /// The suction the model uses now (Pa).
    pub fn pressure(&self) -> f64 {
        self.estimator.pressure()
    }

    /// The last measured suction (Pa), or the `pressure` parameter before
    /// the first pressure message: what a service request for "the latest
    /// measured pressure" (0 or NaN) means.
    pub fn latest_pressure(&self) -> f64 {
        self.latest_pressure
    }

    /// New parameters (validated by [`Params::set`]). The model is rebuilt,
    /// at the pressure in use, only when something it depends on changed
    /// (the scene, the tier, the error budget, the `*_sigma` uncertainties,
    /// the piezo's sign while they are set (the sign of df/d piezo_zero), or
    /// `pressure` before the first pressure message); the piezo and pressure
    /// conversions take
    /// effect with the next message. On a model error nothing changes.
    /// Returns whether the model was rebuilt.
    pub fn set_params(&mut self, params: &Params) -> Result<bool, ModelError> {
        let old = &self.params;
        let rebuild = params.model_scene() != old.model_scene()
            || params.tier != old.tier
            || params.error_budget != old.error_budget
            || params.sigmas != old.sigmas
            || (params.sigmas.any() && params.piezo_sign != old.piezo_sign)
            || (!self.pressure_seen && params.pressure != old.pressure);
        if rebuild {
            let dp = if self.pressure_seen {
                self.estimator.pressure()
            } else {
                params.pressure
            };
            self.estimator = Estimator::new(&model_params(params, dp))?;
        }
        if !self.pressure_seen {
            self.latest_pressure = params.pressure;
        }
        self.events.set_params(params.events);
        self.params = params.clone();
        Ok(rebuild)
    }

    /// The stiffness report at the pressure in use, as a job to run anywhere.
    pub fn calibration_now(&self) -> CalibrationJob {
        self.calibration_at(self.estimator.pressure())
    }

    /// The stiffness report of this scene at suction `pressure` (Pa), as a
    /// job to run anywhere (no check of the pressure here: the job's
    /// [`CalibrationJob::run`] refuses an unusable one).
    pub fn calibration_at(&self, pressure: f64) -> CalibrationJob {
        CalibrationJob {
            solver: self.estimator.solver().clone(),
            propagation: self.estimator.propagation().cloned(),
            pressure,
        }
    }

    /// The calibration at the pressure in use.
    pub fn stiffness_now(&self) -> Result<Stiffness, ModelError> {
        stiffness_message(&self.estimator.stiffness()?)
    }

    /// The calibration at `pressure` (Pa), or at the latest measured one
    /// for 0 or NaN, as the recompute_stiffness service asks. A K_A scene's
    /// f = 0 state is solved anew at that pressure.
    pub fn stiffness_at(&self, pressure: f64) -> Result<Stiffness, ModelError> {
        let dp = if pressure == 0.0 || pressure.is_nan() {
            self.latest_pressure
        } else {
            pressure
        };
        if dp == self.estimator.pressure() {
            return self.stiffness_now();
        }
        self.calibration_at(dp).run()
    }

    /// A FluidPressure message: suction = fluid_pressure - pressure_offset;
    /// the tables the new pressure wants are built and the calibration is
    /// reported with it when due (all here, inline: offline use).
    pub fn on_pressure(&mut self, msg: &FluidPressure) -> PressureUpdate {
        match self.apply_pressure(msg) {
            PressureChange::Unchanged => PressureUpdate::Unchanged,
            PressureChange::Rejected(why) => PressureUpdate::Rejected(why),
            PressureChange::Moved { republish, .. } => {
                if let Err(e) = self.estimator.fill_tables(8) {
                    return PressureUpdate::Rejected(e.to_string());
                }
                if !republish {
                    return PressureUpdate::Unchanged;
                }
                match self.stiffness_now() {
                    Ok(s) => PressureUpdate::Recomputed(s),
                    Err(e) => PressureUpdate::Rejected(e.to_string()),
                }
            }
        }
    }

    /// The table build the pressure in use wants (see
    /// [`Estimator::wanted_table`]): the live node runs it off the sample
    /// path and hands the result to [`Pipeline::add_table`].
    pub fn wanted_table(&self) -> Option<crate::tiers::TableJob> {
        self.estimator.wanted_table()
    }

    pub fn add_table(&mut self, table: crate::tiers::Table) {
        self.estimator.add_table(table);
    }

    /// A pressure message that a later one supersedes before any sample
    /// uses it (the live node coalesces a backlog of them): checked and
    /// counted like any other, remembered as the latest measured pressure,
    /// but the model does not move for it.
    pub fn note_pressure(&mut self, msg: &FluidPressure) -> PressureChange {
        match self.checked_suction(msg) {
            Ok(dp) => {
                self.latest_pressure = dp;
                PressureChange::Unchanged
            }
            Err(why) => PressureChange::Rejected(why),
        }
    }

    /// The suction of a pressure message, or why it is unusable (counted,
    /// and kept for diagnostics until a usable one arrives).
    fn checked_suction(&mut self, msg: &FluidPressure) -> Result<f64, String> {
        let dp = msg.fluid_pressure - self.params.pressure_offset;
        if dp.is_finite() && dp > 0.0 {
            return Ok(self.low_pass(dp, msg.header.stamp.to_nanos()));
        }
        self.counters.rejected_pressures += 1;
        let why = format!(
            "pressure message rejected: fluid_pressure {} Pa - pressure_offset {} Pa = {dp} Pa is not a positive suction",
            msg.fluid_pressure, self.params.pressure_offset
        );
        self.last_pressure_problem = Some(why.clone());
        Err(why)
    }

    /// The first-order low-pass of `pressure_time_constant` tau on the
    /// suction, in the time of the messages' stamps: each new value moves
    /// the filtered one by 1 - exp(-dt / tau) of the way. A stamp that does
    /// not advance (or a first message) takes the value as it is.
    fn low_pass(&mut self, dp: f64, stamp_ns: i64) -> f64 {
        let tau = self.params.pressure_time_constant;
        if tau <= 0.0 {
            self.filtered = None;
            return dp;
        }
        let value = match self.filtered {
            Some((last, t)) if stamp_ns > t => {
                let w = 1.0 - (-((stamp_ns - t) as f64 * 1e-9) / tau).exp();
                last + w * (dp - last)
            }
            Some((last, t)) if stamp_ns == t => last,
            _ => dp,
        };
        self.filtered = Some((value, stamp_ns));
        value
    }

    /// As [`Pipeline::on_pressure`], without the stiffness report (run
    /// [`Pipeline::calibration_now`] for it where it does not hold up the
    /// samples).
    pub fn apply_pressure(&mut self, msg: &FluidPressure) -> PressureChange {
        let dp = match self.checked_suction(msg) {
            Ok(dp) => dp,
            Err(why) => return PressureChange::Rejected(why),
        };
        let current = self.estimator.pressure();
        let first = !self.pressure_seen;
        if !first && dp == current {
            self.last_pressure_problem = None;
            self.latest_pressure = dp;
            return PressureChange::Unchanged;
        }
        match self.estimator.set_pressure(dp) {
            Ok(()) => {
                self.last_pressure_problem = None;
                self.latest_pressure = dp;
                self.pressure_seen = true;
                let reported = self.reported_pressure;
                let republish =
                    first || (dp - reported).abs() > self.params.pressure_tolerance * reported;
                if republish {
                    self.reported_pressure = dp;
                }
                PressureChange::Moved {
                    pressure: dp,
                    republish,
                }
            }
            Err(e) => {
                self.counters.rejected_pressures += 1;
                let why = format!("pressure {dp} Pa: {e}");
                self.last_pressure_problem = Some(why.clone());
                PressureChange::Rejected(why)
            }
        }
    }

    /// A JointState sample: the estimate (always) and its wrench (if valid).
    pub fn on_piezo(&mut self, msg: &JointState) -> Outputs {
        let header = msg.header.clone();
        let params = self.params();
        // The position, or why this sample has none usable.
        let position = if params.piezo_joint.is_empty() {
            msg.position
                .first()
                .copied()
                .ok_or_else(|| "JointState has no positions".to_string())
        } else {
            match msg.name.iter().position(|n| n == &params.piezo_joint) {
                Some(i) => msg.position.get(i).copied().ok_or_else(|| {
                    format!(
                        "JointState names {:?} but has no position for it",
                        params.piezo_joint
                    )
                }),
                None => Err(format!(
                    "JointState has no joint {:?} (names: {:?})",
                    params.piezo_joint, msg.name
                )),
            }
        }
        .and_then(|x| {
            if x.is_finite() {
                Ok(x)
            } else {
                Err(format!("piezo position {x} is not finite"))
            }
        });
        let estimate = match &position {
            Ok(x) => {
                let displacement = params.piezo_sign * (x - params.piezo_zero);
                let mut e = self.estimator.estimate(displacement);
                if !self.pressure_seen && e.valid && e.status == Status::Ok {
                    e.status = Status::NoPressureYet;
                    e.message = format!(
                        "no pressure message yet: using the parameter pressure = {} Pa",
                        e.pressure
                    );
                }
                e
            }
            Err(why) => self.bad_input(why.clone()),
        };
        let estimate = guard_finite(estimate);
        self.count(&estimate);
        self.latest_position = Some(position.map_err(|why| {
            format!(
                "the latest piezo sample (stamp {}.{:09} s) has no usable position: {why}",
                header.stamp.sec, header.stamp.nanosec
            )
        }));
        let wrench = estimate
            .valid
            .then(|| WrenchStamped::axial(header.clone(), estimate.force));
        let estimate = estimate_message(header, &estimate);
        let event = self.events.push(&estimate);
        Outputs {
            estimate,
            wrench,
            event,
        }
    }

    /// The position (m, as the JointState carries it) of the latest piezo
    /// sample: what `tare` makes the new `piezo_zero`. An error says why
    /// there is none: no sample yet, or the latest one had no usable
    /// position.
    pub fn latest_position(&self) -> Result<f64, String> {
        self.latest_position
            .clone()
            .unwrap_or_else(|| Err("no piezo sample yet".to_string()))
    }

    fn bad_input(&self, why: String) -> Estimate {
        Estimate::invalid(
            f64::NAN,
            self.estimator.pressure(),
            self.params().tier,
            Status::BadInput,
            why,
        )
    }

    fn count(&mut self, e: &Estimate) {
        let c = &mut self.counters;
        c.samples += 1;
        if !e.valid {
            c.invalid += 1;
        }
        match e.status {
            Status::BadInput => c.bad_input += 1,
            Status::NoSolution => c.no_solution += 1,
            Status::TierFallback => c.fallback += 1,
            Status::PastForceMaximum => c.past_force_maximum += 1,
            Status::Ok | Status::NoPressureYet => {}
        }
        self.last_status = e.status;
        self.last_message.clone_from(&e.message);
        if e.valid {
            let weak = weak_tier(e.error_bound, e.force_uncertainty);
            c.weak_tier += weak as u64;
            c.uncertainty_untrusted += e.uncertainty_note.is_some() as u64;
            self.uncertainty = UncertaintyHealth {
                force_uncertainty: e.force_uncertainty,
                force_error: e.error_bound,
                tier: Some(e.tier),
                weak_tier: weak,
                untrusted: e.uncertainty_note,
            };
        }
    }

    /// Why the last valid estimate's calibration uncertainty calls for a
    /// WARN: the tier is the weak link, or the linear propagation is not to
    /// be trusted there.
    fn uncertainty_problem(&self) -> Option<String> {
        let u = &self.uncertainty;
        let weak = u.weak_tier.then(|| {
            format!(
                "the {} tier's bound on the force ({:.3e} N) exceeds a tenth of its calibration \
                 uncertainty ({:.3e} N, 1 sigma): the tier, not the calibration, limits the force \
                 (lower error_budget, or tier exact)",
                u.tier.map(|t| t.as_str()).unwrap_or("?"),
                u.force_error,
                u.force_uncertainty
            )
        });
        let untrusted = u
            .untrusted
            .map(|why| format!("uncertainty untrusted: {why}"));
        match (weak, untrusted) {
            (Some(a), Some(b)) => Some(format!("{a}; {b}")),
            (a, b) => a.or(b),
        }
    }

    /// The level [`Pipeline::health`] would report, without building the
    /// message (cheap enough to ask after every sample).
    pub fn health_level(&self) -> u8 {
        if self.last_pressure_problem.is_some() {
            return DiagnosticStatus::ERROR;
        }
        match self.last_status {
            Status::BadInput | Status::NoSolution => DiagnosticStatus::ERROR,
            Status::PastForceMaximum | Status::TierFallback => DiagnosticStatus::WARN,
            _ if !self.pressure_seen => DiagnosticStatus::WARN,
            _ if self.uncertainty.weak_tier || self.uncertainty.untrusted.is_some() => {
                DiagnosticStatus::WARN
            }
            _ => DiagnosticStatus::OK,
        }
    }

    /// The node's health for /diagnostics: ERROR for no solution or bad
    /// input in the last sample or a rejected pressure, WARN for no pressure
    /// yet, past the force maximum, a tier fallback, or (for the last valid
    /// estimate) a tier bound above a tenth of the calibration uncertainty or
    /// an uncertainty the linear propagation cannot vouch for, OK otherwise.
    pub fn health(&self, name: &str) -> DiagnosticStatus {
        let (level, message) = if let Some(p) = &self.last_pressure_problem {
            (DiagnosticStatus::ERROR, p.clone())
        } else {
            match self.last_status {
                Status::BadInput => (
                    DiagnosticStatus::ERROR,
                    format!("bad input: {}", self.last_message),
                ),
                Status::NoSolution => (
                    DiagnosticStatus::ERROR,
                    format!("no solution: {}", self.last_message),
                ),
                Status::PastForceMaximum => {
                    (DiagnosticStatus::WARN, "past the force maximum".to_string())
                }
                Status::TierFallback => (
                    DiagnosticStatus::WARN,
                    format!("tier fell back: {}", self.last_message),
                ),
                _ if !self.pressure_seen => (
                    DiagnosticStatus::WARN,
                    format!(
                        "no pressure message yet: using pressure = {} Pa",
                        self.estimator.pressure()
                    ),
                ),
                _ => (DiagnosticStatus::OK, "estimating".to_string()),
            }
        };
        let (level, message) = match self.uncertainty_problem() {
            Some(why) if level == DiagnosticStatus::OK => (DiagnosticStatus::WARN, why),
            Some(why) if level == DiagnosticStatus::WARN => (level, format!("{message}; {why}")),
            _ => (level, message),
        };
        let c = &self.counters;
        let p = self.params();
        DiagnosticStatus {
            level,
            name: name.to_string(),
            message,
            hardware_id: String::new(),
            values: vec![
                KeyValue::new("pressure_pa", self.estimator.pressure()),
                KeyValue::new("pressure_seen", self.pressure_seen),
                KeyValue::new("tier", p.tier),
                KeyValue::new("contact", p.contact.as_str()),
                KeyValue::new("samples", c.samples),
                KeyValue::new("invalid", c.invalid),
                KeyValue::new("bad_input", c.bad_input),
                KeyValue::new("no_solution", c.no_solution),
                KeyValue::new("tier_fallback", c.fallback),
                // The two exact methods' largest disagreement over the
                // nodes of the table in view (NaN without one).
                KeyValue::new(
                    "table_cross_check",
                    self.estimator.table_cross_check().unwrap_or(f64::NAN),
                ),
                KeyValue::new("past_force_maximum", c.past_force_maximum),
                KeyValue::new("rejected_pressures", c.rejected_pressures),
                KeyValue::new("force_uncertainty", self.uncertainty.force_uncertainty),
                KeyValue::new("force_error", self.uncertainty.force_error),
                KeyValue::new("weak_tier_samples", c.weak_tier),
                KeyValue::new("uncertainty_untrusted_samples", c.uncertainty_untrusted),
            ]
            .into_iter()
            .chain(self.events.diagnostic_values())
            .collect(),
        }
    }
}

/// The parameters the estimator is built from: the pressure in use, and the
/// reference pressure resolved (0 means "the `pressure` parameter", which must
/// not follow the measured pressure as the model moves).
fn model_params(params: &Params, pressure: f64) -> Params {
    let mut p = params.clone();
    p.reference_pressure = params.reference_pressure();
    p.pressure = pressure;
    p
}

/// The ForceEstimate message of an estimate, stamped with the input's header
/// (`error_bound` made relative, as the message defines it).
pub fn estimate_message(header: Header, e: &Estimate) -> ForceEstimate {
    ForceEstimate {
        header,
        deflection: e.deflection,
        force: e.force,
        contact_radius: e.contact_radius,
        stiffness: e.stiffness,
        tension: e.tension,
        curvature_radius: e.curvature_radius,
        projection_length: e.projection_length,
        pressure: e.pressure,
        tier: e.tier.as_str().to_string(),
        error_bound: e.relative_error_bound(),
        force_error: e.error_bound,
        force_uncertainty: e.force_uncertainty,
        valid: e.valid,
        status: e.status as u8,
        message: e.message.clone(),
    }
}

/// The Stiffness message of a report (force_maximum / force_minimum NaN when
/// the scene has none).
pub fn stiffness_message(r: &crate::model::StiffnessReport) -> Result<Stiffness, ModelError> {
    Ok(Stiffness {
        header: Header::default(),
        pressure: r.pressure,
        k_eq29: r.k_eq29,
        k_eq29_uncertainty: r.k_eq29_uncertainty.unwrap_or(f64::NAN),
        k_eq30: r.k_eq30,
        k_evans: r.k_evans,
        tension: r.tension,
        cell_radius: r.cell_radius,
        projection_length: r.projection_length,
        linear_range: r.linear_range,
        force_maximum: r.force_maximum.unwrap_or(f64::NAN),
        force_minimum: r.force_minimum.unwrap_or(f64::NAN),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{RecomputeStiffnessResponse, Time};

    fn joint(names: &[&str], positions: &[f64]) -> JointState {
        JointState {
            header: Header::new(Time { sec: 7, nanosec: 9 }, "piezo"),
            name: names.iter().map(|s| s.to_string()).collect(),
            position: positions.to_vec(),
            ..Default::default()
        }
    }

    fn pressure(p: f64) -> FluidPressure {
        FluidPressure {
            fluid_pressure: p,
            ..Default::default()
        }
    }

    /// `pressure_time_constant` tau: the suction a step from p0 to p1
    /// leaves after time t is p1 + (p0 - p1) exp(-t / tau), the
    /// first-order law, at any spacing of the stamps (here irregular, 1 to
    /// 23 ms); a stamp that does not advance changes nothing, and the model
    /// moves to the filtered value.
    #[test]
    fn the_pressure_low_pass_follows_the_first_order_step_response() {
        let tau = 0.05;
        let mut p = Pipeline::new(&Params {
            pressure_time_constant: tau,
            ..Params::default()
        })
        .unwrap();
        let at = |ns: i64, dp: f64| FluidPressure {
            header: Header::new(
                Time {
                    sec: (ns / 1_000_000_000) as i32,
                    nanosec: (ns % 1_000_000_000) as u32,
                },
                "pipette",
            ),
            fluid_pressure: dp,
            ..Default::default()
        };
        let (p0, p1) = (245.0, 300.0);
        let t0: i64 = 5_000_000_000;
        p.note_pressure(&at(t0, p0));
        assert_eq!(
            p.latest_pressure(),
            p0,
            "the first message is taken as it is"
        );
        let mut t = t0;
        let mut reached_tau = false;
        for k in 0..60 {
            t += (1 + (k * 7) % 23) * 1_000_000;
            p.note_pressure(&at(t, p1));
            let elapsed = (t - t0) as f64 * 1e-9;
            let want = p1 + (p0 - p1) * (-elapsed / tau).exp();
            let got = p.latest_pressure();
            assert!(
                (got - want).abs() <= 1e-12 * p1,
                "t = {elapsed} s: {got} vs {want}"
            );
            reached_tau |= elapsed >= tau;
        }
        assert!(reached_tau);
        let before = p.latest_pressure();
        p.note_pressure(&at(t, 1000.0));
        assert_eq!(p.latest_pressure(), before, "a stamp that does not advance");
        // The model takes the filtered value.
        t += 10_000_000;
        p.apply_pressure(&at(t, p1));
        let want = p1 + (p0 - p1) * (-((t - t0) as f64 * 1e-9) / tau).exp();
        assert!(
            (p.pressure() - want).abs() <= 1e-12 * p1,
            "{}",
            p.pressure()
        );
    }

    #[test]
    fn bad_input_is_reported_never_valid_and_the_pipeline_goes_on() {
        let params = Params {
            piezo_joint: "z".into(),
            ..Params::default()
        };
        let mut p = Pipeline::new(&params).unwrap();
        for (m, why) in [
            (joint(&["z"], &[f64::NAN]), "not finite"),
            (joint(&["z"], &[f64::INFINITY]), "not finite"),
            (joint(&["x"], &[1e-7]), "no joint"),
            (joint(&[], &[]), "no joint"),
            (joint(&["z"], &[]), "no position"),
        ] {
            let out = p.on_piezo(&m);
            assert!(!out.estimate.valid && out.wrench.is_none());
            assert_eq!(out.estimate.status, ForceEstimate::BAD_INPUT);
            assert!(
                out.estimate.message.contains(why),
                "{}",
                out.estimate.message
            );
            assert_eq!(out.estimate.header, m.header);
            assert_eq!(p.health_level(), DiagnosticStatus::ERROR);
        }
        // Before any pressure: valid, flagged, WARN.
        let out = p.on_piezo(&joint(&["a", "z"], &[0.0, 1e-7]));
        assert!(out.estimate.valid && out.estimate.force > 0.0);
        // Relative, as ForceEstimate.msg has it.
        let rel = out.estimate.error_bound;
        assert!((0.0..1e-2).contains(&rel), "{rel}");
        assert_eq!(out.estimate.status, ForceEstimate::NO_PRESSURE_YET);
        assert_eq!(p.health_level(), DiagnosticStatus::WARN);
        assert_eq!(out.wrench.unwrap().wrench.force.z, out.estimate.force);
        // Pressures: bad ones are refused, the model keeps its pressure.
        for bad in [f64::NAN, -1.0, 0.0, f64::INFINITY] {
            assert!(matches!(
                p.apply_pressure(&pressure(bad)),
                PressureChange::Rejected(_)
            ));
            assert_eq!(p.health_level(), DiagnosticStatus::ERROR);
        }
        assert_eq!(p.pressure(), params.pressure);
        assert_eq!(
            p.apply_pressure(&pressure(300.0)),
            PressureChange::Moved {
                pressure: 300.0,
                republish: true
            }
        );
        // The model follows every pressure; the calibration is republished
        // only beyond pressure_tolerance of the last one reported.
        assert_eq!(
            p.apply_pressure(&pressure(300.0 * (1.0 + 1e-4))),
            PressureChange::Moved {
                pressure: 300.0 * (1.0 + 1e-4),
                republish: false
            }
        );
        assert_eq!(p.pressure(), 300.0 * (1.0 + 1e-4));
        assert_eq!(
            p.apply_pressure(&pressure(300.0 * (1.0 + 1e-4))),
            PressureChange::Unchanged
        );
        assert!(matches!(
            p.apply_pressure(&pressure(300.0 * (1.0 + 2e-3))),
            PressureChange::Moved {
                republish: true,
                ..
            }
        ));
        let out = p.on_piezo(&joint(&["z"], &[1e-7]));
        assert_eq!(out.estimate.status, ForceEstimate::OK);
        assert_eq!(p.health_level(), DiagnosticStatus::OK);
        assert_eq!(p.health("n").level, DiagnosticStatus::OK);
    }

    #[test]
    fn latest_position_is_what_tare_takes() {
        let mut p = Pipeline::new(&Params::default()).unwrap();
        assert!(p
            .latest_position()
            .unwrap_err()
            .contains("no piezo sample yet"));
        p.on_piezo(&joint(&["z"], &[2.5e-6]));
        assert_eq!(p.latest_position(), Ok(2.5e-6));
        let why = {
            p.on_piezo(&joint(&["z"], &[f64::NAN]));
            p.latest_position().unwrap_err()
        };
        assert!(
            why.contains("7.000000009 s") && why.contains("not finite"),
            "{why}"
        );
        p.on_piezo(&joint(&[], &[]));
        assert!(p.latest_position().unwrap_err().contains("no positions"));
        // The new zero: that position gives no force, a deflection from it
        // the same force as from the old zero.
        let before = p.on_piezo(&joint(&["z"], &[4e-7])).estimate.force;
        p.on_piezo(&joint(&["z"], &[2.5e-6]));
        let params = Params {
            piezo_zero: p.latest_position().unwrap(),
            ..Params::default()
        };
        assert_eq!(p.set_params(&params), Ok(false));
        assert_eq!(p.on_piezo(&joint(&["z"], &[2.5e-6])).estimate.force, 0.0);
        let after = p.on_piezo(&joint(&["z"], &[2.5e-6 + 4e-7])).estimate.force;
        assert!(
            (after - before).abs() <= 1e-9 * before.abs(),
            "{after} vs {before}"
        );
    }

    #[test]
    fn set_params_rebuilds_only_for_the_model_and_refuses_keeping_the_old() {
        let params = Params::default();
        let mut p = Pipeline::new(&params).unwrap();
        let mut next = params.clone();
        next.piezo_sign = -1.0;
        assert!(!p.set_params(&next).unwrap());
        let out = p.on_piezo(&joint(&[], &[-1e-7]));
        assert!(out.estimate.deflection > 0.0);
        next.tier = crate::scene::Tier::Exact;
        assert!(p.set_params(&next).unwrap());
        assert_eq!(p.on_piezo(&joint(&[], &[-1e-7])).estimate.tier, "exact");
        // The pressure parameter only matters before the first message.
        p.apply_pressure(&pressure(300.0));
        next.pressure = 200.0;
        assert!(!p.set_params(&next).unwrap());
        assert_eq!(p.pressure(), 300.0);
        // Reference pressure 0 = the pressure parameter, not the measured one.
        let mut ka = params.clone();
        ka.area_modulus = 0.5;
        ka.reference_pressure = 0.0;
        let mut q = Pipeline::new(&ka).unwrap();
        assert_eq!(q.estimator().params().reference_pressure, ka.pressure);
        q.apply_pressure(&pressure(400.0));
        q.apply_pressure(&pressure(500.0));
        assert_eq!(
            q.estimator().params().model_scene().reference_pressure,
            ka.pressure
        );
    }

    #[test]
    fn absurd_deflections_in_every_scene_are_invalid_never_a_crash() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/launch_config");
        let mut scenes = vec![Params::default()];
        for f in ["bfp_pull.yaml", "push_cantilever.yaml", "adhesion.yaml"] {
            let path = std::path::Path::new(dir).join(f);
            if let Ok(p) = Params::load(&path, crate::scene::Reader::Cli) {
                scenes.push(p);
            }
        }
        for params in scenes {
            for tier in ["linear", "table", "exact", "auto"] {
                let mut p = params.clone();
                p.tier = tier.parse().unwrap();
                let Ok(mut pipe) = Pipeline::new(&p) else {
                    continue; // the model refuses the scene: the node would not start
                };
                for x in [
                    1.0,
                    -1.0,
                    1e300,
                    -1e300,
                    -5e-6,
                    5e-6,
                    f64::MIN_POSITIVE,
                    0.0,
                ] {
                    let out = pipe.on_piezo(&joint(&[], &[x]));
                    let e = &out.estimate;
                    assert!(!e.valid || e.force.is_finite(), "{tier} x={x}: {e:?}");
                    assert_eq!(out.wrench.is_some(), e.valid);
                    if x.abs() >= 1.0 {
                        assert!(!e.valid, "{tier} x={x}: {e:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_non_finite_force_is_never_valid() {
        let e = Estimate {
            displacement: 1.0,
            deflection: 1.0,
            force: f64::NAN,
            contact_radius: 0.0,
            stiffness: 0.0,
            tension: 0.0,
            curvature_radius: 0.0,
            projection_length: 0.0,
            pressure: 1.0,
            tier: crate::scene::Tier::Table,
            error_bound: 0.0,
            force_uncertainty: f64::NAN,
            uncertainty_note: None,
            valid: true,
            status: Status::Ok,
            message: String::new(),
        };
        let g = guard_finite(e);
        assert!(!g.valid && g.status == Status::NoSolution && g.message.contains("non-finite"));
    }

    #[test]
    fn calibration_jobs_match_the_pipeline() {
        // Field for field, NaN (no sigma: no k_eq29_uncertainty) equal to NaN.
        let bytes = |s: &Stiffness| crate::ros::msgs::to_cdr(s).unwrap();
        let p = Pipeline::new(&Params::default()).unwrap();
        let now = p.stiffness_now().unwrap();
        assert_eq!(bytes(&p.calibration_now().run().unwrap()), bytes(&now));
        assert!(p.calibration_at(-1.0).run().is_err());
        assert_eq!(bytes(&p.stiffness_at(0.0).unwrap()), bytes(&now));
        assert_eq!(p.stiffness_at(300.0).unwrap().pressure, 300.0);
    }

    /// The job moves the model in hand to its pressure (a rescaling, or a
    /// warm f = 0 solve with K_A); a scene set up from scratch at that
    /// pressure, limits walked anew, must report the same.
    #[test]
    fn calibration_from_the_model_in_hand_equals_a_fresh_scene() {
        use crate::model::SolveOptions;
        for area_modulus in [0.0, 0.5] {
            let params = Params {
                area_modulus,
                ..Params::default()
            };
            let p = Pipeline::new(&params).unwrap();
            for dp in [150.0, 245.16625, 400.0] {
                let job = p.calibration_at(dp).run().unwrap();
                let fresh = Solver::new(&params.model_scene(), dp, SolveOptions::default())
                    .and_then(|s| s.stiffness_report())
                    .and_then(|r| stiffness_message(&r))
                    .unwrap();
                let pairs = [
                    (job.k_eq29, fresh.k_eq29),
                    (job.k_eq30, fresh.k_eq30),
                    (job.k_evans, fresh.k_evans),
                    (job.tension, fresh.tension),
                    (job.cell_radius, fresh.cell_radius),
                    (job.projection_length, fresh.projection_length),
                    (job.linear_range, fresh.linear_range),
                    (job.force_maximum, fresh.force_maximum),
                    (job.force_minimum, fresh.force_minimum),
                ];
                for (i, (a, b)) in pairs.into_iter().enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-6 * b.abs(),
                        "K_A {area_modulus}, dp {dp}: field {i}: {a:e} vs {b:e}"
                    );
                }
            }
        }
    }

    /// The example cell with uncertainties of the pipette radius and the
    /// piezo zero only: sigma_f^2 = (df/dRp sRp)^2 + (df/dz0 sz)^2, each
    /// found here without src/uncertainty.rs (central differences of fresh
    /// solvers at fixed X; df/dz0 = -sign df/dX, the estimate's stiffness).
    fn two_sigma_params(tier: &str) -> Params {
        let mut p = Params {
            piezo_sign: -1.0,
            piezo_zero: 1.0e-6,
            ..Params::default()
        };
        p.tier = tier.parse().unwrap();
        p.sigmas.pipette_radius = 1.0e-7;
        p.sigmas.piezo_zero = 5.0e-9;
        p
    }

    fn central_force_derivative_in_rp(params: &Params, x: f64) -> f64 {
        use crate::model::SolveOptions;
        let h = 1e-4 * params.pipette_radius;
        let f = |rp: f64| {
            let p = Params {
                pipette_radius: rp,
                ..params.clone()
            };
            Solver::new(&p.model_scene(), p.pressure, SolveOptions::default())
                .and_then(|s| s.solve_displacement(x, None))
                .unwrap()
                .force
        };
        (f(params.pipette_radius + h) - f(params.pipette_radius - h)) / (2.0 * h)
    }

    #[test]
    fn force_uncertainty_is_the_propagation_at_the_displacement_and_nan_without_sigmas() {
        let params = two_sigma_params("exact");
        let mut p = Pipeline::new(&params).unwrap();
        let mut table = Pipeline::new(&two_sigma_params("table")).unwrap();
        let mut plain = Pipeline::new(&Params {
            sigmas: Default::default(),
            ..params.clone()
        })
        .unwrap();
        // The exact tier's propagation is the quadrature's.
        let q =
            crate::model::roulette::Roulette::new(&params.model_scene(), params.pressure).unwrap();
        let propagation = Propagation::for_quadrature(&q, &params.sigmas, params.piezo_sign)
            .unwrap()
            .unwrap();
        for x in [-2.0e-7, 1.0e-7, 8.0e-7, 2.0e-6] {
            // X = sign (position - zero).
            let position = params.piezo_zero + x / params.piezo_sign;
            let e = p.on_piezo(&joint(&[], &[position])).estimate;
            assert!(e.valid && e.tier == "exact", "{e:?}");
            let state = q.solve_displacement(x).unwrap();
            let want = propagation
                .quadrature_budget(&q, &state)
                .unwrap()
                .force_uncertainty;
            let u = e.force_uncertainty;
            assert!(
                (u - want).abs() <= 1e-9 * want,
                "X {x:e}: {u:e} vs {want:e}"
            );
            // Independently of src/uncertainty.rs, to the derivatives' 1e-4.
            let dfdrp = central_force_derivative_in_rp(&params, x);
            let dfdz0 = -params.piezo_sign * e.stiffness;
            let independent =
                (dfdrp * params.sigmas.pipette_radius).hypot(dfdz0 * params.sigmas.piezo_zero);
            assert!(
                (u - independent).abs() <= 1e-4 * independent,
                "X {x:e}: {u:e} vs central differences {independent:e}"
            );
            // A force with its uncertainty, not a bound: far above the
            // exact tier's numerical one.
            assert!(e.force_error < 1e-3 * u);
            // The table tier's within 1 % of the exact tier's.
            let t = table.on_piezo(&joint(&[], &[position])).estimate;
            assert_eq!(t.tier, "table");
            assert!(
                (t.force_uncertainty - u).abs() <= 1e-2 * u,
                "{t:?} vs {u:e}"
            );
            // Without sigmas: NaN, in the estimate and the message alike.
            let n = plain.on_piezo(&joint(&[], &[position])).estimate;
            assert!(n.valid && n.force_uncertainty.is_nan(), "{n:?}");
        }
        // Invalid estimates carry no uncertainty.
        let bad = p.on_piezo(&joint(&[], &[f64::NAN])).estimate;
        assert!(!bad.valid && bad.force_uncertainty.is_nan());
    }

    #[test]
    fn k_eq29_uncertainty_on_the_topic_and_the_service_at_any_pressure() {
        use crate::model::SolveOptions;
        let mut params = Params::default();
        params.sigmas.pipette_radius = 1.0e-7;
        let p = Pipeline::new(&params).unwrap();
        let k = |rp: f64, dp: f64| {
            let q = Params {
                pipette_radius: rp,
                ..params.clone()
            };
            Solver::new(&q.model_scene(), dp, SolveOptions::default())
                .unwrap()
                .zero_force_geometry()
                .k_eq29()
        };
        let h = 1e-4 * params.pipette_radius;
        for dp in [params.pressure, 400.0] {
            let want = ((k(params.pipette_radius + h, dp) - k(params.pipette_radius - h, dp))
                / (2.0 * h)
                * params.sigmas.pipette_radius)
                .abs();
            // The service's path (stiffness_at) and the topic's (a job off
            // the sample path) agree, and with the central difference.
            let service = p.stiffness_at(dp).unwrap();
            let job = p.calibration_at(dp).run().unwrap();
            for (what, s) in [("service", &service), ("job", &job)] {
                assert!(
                    (s.k_eq29_uncertainty - want).abs() <= 1e-4 * want,
                    "{what} at {dp} Pa: {:e} vs {want:e}",
                    s.k_eq29_uncertainty
                );
            }
            let r = RecomputeStiffnessResponse::from_stiffness(&service, "");
            assert_eq!(r.k_eq29_uncertainty, service.k_eq29_uncertainty);
        }
        let plain = Pipeline::new(&Params::default()).unwrap();
        assert!(plain.stiffness_now().unwrap().k_eq29_uncertainty.is_nan());
        assert!(plain
            .calibration_now()
            .run()
            .unwrap()
            .k_eq29_uncertainty
            .is_nan());
    }

    #[test]
    fn new_sigmas_rebuild_the_model() {
        let params = Params::default();
        let mut p = Pipeline::new(&params).unwrap();
        let x = joint(&[], &[5e-7]);
        assert!(p.on_piezo(&x).estimate.force_uncertainty.is_nan());
        let mut with = params.clone();
        with.set(
            "pipette_radius_sigma",
            crate::scene::ParamValue::Double(1e-7),
        )
        .unwrap();
        assert!(
            p.set_params(&with).unwrap(),
            "a new sigma rebuilds the model"
        );
        let u1 = p.on_piezo(&x).estimate.force_uncertainty;
        assert!(u1 > 0.0);
        with.set(
            "pipette_radius_sigma",
            crate::scene::ParamValue::Double(2e-7),
        )
        .unwrap();
        p.set_params(&with).unwrap();
        let u2 = p.on_piezo(&x).estimate.force_uncertainty;
        assert!((u2 / u1 - 2.0).abs() < 1e-9, "{u1:e} {u2:e}");
        // The piezo sign flips df/d piezo_zero: a rebuild while it has a sigma.
        with.set("piezo_zero_sigma", crate::scene::ParamValue::Double(5e-9))
            .unwrap();
        p.set_params(&with).unwrap();
        with.set("piezo_sign", crate::scene::ParamValue::Double(-1.0))
            .unwrap();
        assert!(p.set_params(&with).unwrap());
    }

    #[test]
    fn the_weak_tier_rule() {
        // Above a tenth of sigma_f, not at it; never without a sigma, never
        // for a femtonewton.
        assert!(weak_tier(1.1e-13, 1e-12));
        assert!(!weak_tier(1.0e-13, 1e-12));
        assert!(!weak_tier(0.9e-13, 1e-12));
        assert!(!weak_tier(1e-10, f64::NAN));
        assert!(!weak_tier(0.5e-15, 0.0));
        assert!(weak_tier(2e-15, 0.0));
    }

    #[test]
    fn diagnostics_warn_when_the_tier_is_the_weak_link_and_when_the_uncertainty_is_untrusted() {
        let mut params = two_sigma_params("linear");
        params.piezo_sign = 1.0;
        params.piezo_zero = 0.0;
        let mut p = Pipeline::new(&params).unwrap();
        p.apply_pressure(&pressure(params.pressure));
        // Near f = 0 the spring is good to far below a tenth of sigma_f.
        let e = p.on_piezo(&joint(&[], &[2e-8])).estimate;
        assert!(e.valid && e.tier == "linear" && e.force_error < 0.1 * e.force_uncertainty);
        assert_eq!(p.health_level(), DiagnosticStatus::OK);
        let h = p.health("n");
        assert_eq!(h.level, DiagnosticStatus::OK, "{}", h.message);
        let value = |h: &DiagnosticStatus, k: &str| {
            h.values
                .iter()
                .find(|v| v.key == k)
                .map(|v| v.value.clone())
                .unwrap()
        };
        assert_eq!(
            value(&h, "force_uncertainty").parse::<f64>().unwrap(),
            e.force_uncertainty
        );
        // Far out the linear spring is tens of percent off: WARN, says which
        // tier and what to do.
        let e = p.on_piezo(&joint(&[], &[2e-6])).estimate;
        assert!(
            e.valid && e.force_error > 0.1 * e.force_uncertainty,
            "{e:?}"
        );
        assert_eq!(p.health_level(), DiagnosticStatus::WARN);
        let h = p.health("n");
        assert_eq!(h.level, DiagnosticStatus::WARN);
        assert!(
            h.message.contains("linear tier") && h.message.contains("limits the force"),
            "{}",
            h.message
        );
        assert_eq!(value(&h, "weak_tier_samples"), "1");
        // Another bad sample (ERROR) keeps ERROR; a good one clears it.
        p.on_piezo(&joint(&[], &[f64::NAN]));
        assert_eq!(p.health("n").level, DiagnosticStatus::ERROR);
        p.on_piezo(&joint(&[], &[2e-8]));
        assert_eq!(p.health("n").level, DiagnosticStatus::OK);

        // The exact tier near the force maximum: the linear propagation
        // cannot vouch for sigma_f there.
        params.tier = "exact".parse().unwrap();
        let mut p = Pipeline::new(&params).unwrap();
        p.apply_pressure(&pressure(params.pressure));
        let fmax = p.stiffness_now().unwrap().force_maximum;
        let mut x = 2.5e-6;
        let e = loop {
            let e = p.on_piezo(&joint(&[], &[x])).estimate;
            assert!(e.valid, "{e:?}");
            if e.force + 2.0 * e.force_uncertainty >= fmax {
                break e;
            }
            x += 5e-8;
        };
        assert!(!weak_tier(e.force_error, e.force_uncertainty));
        let h = p.health("n");
        assert_eq!(h.level, DiagnosticStatus::WARN, "{e:?}");
        assert!(h.message.contains("uncertainty untrusted"), "{}", h.message);
        assert_eq!(value(&h, "uncertainty_untrusted_samples"), "1");
        p.on_piezo(&joint(&[], &[1e-7]));
        assert_eq!(p.health("n").level, DiagnosticStatus::OK);
    }
}
