//! The node's two compute threads, free of DDS types (the publishing goes
//! through the [`SampleOutlets`] and [`StiffnessOutlet`] traits):
//!
//! - the **sample worker** owns the [`Pipeline`] and handles, strictly in
//!   arrival order, every piezo sample, pressure message, parameter change
//!   and stiffness request. The DDS reader tasks only hand messages over an
//!   unbounded queue, so nothing waits for the worker and nothing is dropped
//!   while it rebuilds a model (a K_A scene rebuilds its table on a pressure
//!   change, ~40 ms): samples that arrive meanwhile queue up and are then
//!   computed with the model of the new pressure. It publishes the estimate
//!   and wrench of each sample and `/diagnostics` (1 Hz, and at most 10 Hz
//!   on a change of level).
//! - the **calibration thread** computes stiffness reports (~10-50 ms each:
//!   the f = 0 solve, the linear range, the force maximum) from a
//!   [`CalibrationJob`] and publishes them on `stiffness`, answering the
//!   service where one asked. Reports nobody waits for are coalesced: of
//!   several queued, only the latest is computed.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::record::background_priority;
use std::time::{Duration, Instant};

use tokio::sync::oneshot;

use crate::ros::clock::{NodeClock, Observed};
use crate::ros::hops::{self, Hops, Summary, HOP_NAMES};
use crate::ros::msgs::{
    ContactEvent, DiagnosticArray, DiagnosticStatus, FluidPressure, ForceEstimate, Header,
    JointState, KeyValue, Stiffness, Time, WrenchStamped,
};
use crate::ros::pipeline::{CalibrationJob, Pipeline, PressureChange};
use crate::ros::recording::{now_ns, RecordingSlot, Stream};
use crate::scene::Params;
use crate::tiers::{Table, TableJob};

/// Where the sample worker's outputs go (the node: ros2-client publishers).
/// An `Err` is a message that could not be published (counted, reported).
pub trait SampleOutlets: Send + 'static {
    fn estimate(&self, msg: ForceEstimate) -> Result<(), String>;
    fn wrench(&self, msg: WrenchStamped) -> Result<(), String>;
    fn diagnostics(&self, msg: DiagnosticArray) -> Result<(), String>;
    /// A contact event (`contact_events`); outlets without it drop it.
    fn event(&self, _msg: ContactEvent) -> Result<(), String> {
        Ok(())
    }
}

/// Where stiffness reports go.
pub trait StiffnessOutlet: Send + 'static {
    fn stiffness(&self, msg: Stiffness) -> Result<(), String>;
}

/// A reply to whoever asked (the service, a parameter set).
pub type Reply<T> = oneshot::Sender<Result<T, String>>;

/// What the sample worker is asked to do.
pub enum Command {
    Piezo {
        msg: JointState,
        received_ns: u64,
        /// When the reader task took it ([`hops::mono_ns`]).
        taken_ns: u64,
    },
    Pressure {
        msg: FluidPressure,
        received_ns: u64,
    },
    /// Validated parameters (`Params::set`); the reply says whether the model
    /// was rebuilt, or why the model refused them (then nothing changed).
    SetParams {
        params: Box<Params>,
        reply: Reply<bool>,
    },
    /// The calibration at `pressure` (Pa; 0 or NaN = the latest measured).
    Stiffness {
        pressure: f64,
        reply: Reply<Stiffness>,
    },
    /// A table the builder thread made for a pressure change (or why not).
    Table {
        pressure: f64,
        result: Result<Box<Table>, String>,
        took: Duration,
    },
    /// The latest piezo sample's position, for `tare` (after the samples
    /// queued before this).
    LatestPosition { reply: Reply<f64> },
    /// A `/clock` message under sim time (in order with the samples: the
    /// worker's 1 Hz period runs on it).
    Clock { observed: Observed, ns: i64 },
    /// Handle what is queued before this, then stop.
    Shutdown,
}

/// The sending side of the worker's queue (cheap to clone).
#[derive(Clone)]
pub struct WorkerSender {
    tx: Sender<Command>,
    queued: Arc<AtomicUsize>,
}

impl WorkerSender {
    /// A sender and the receiving end of its queue, without a worker (tests
    /// of what hands commands over).
    #[cfg(test)]
    pub(crate) fn detached() -> (WorkerSender, Receiver<Command>) {
        let (tx, rx) = mpsc::channel();
        let queued = Arc::new(AtomicUsize::new(0));
        (WorkerSender { tx, queued }, rx)
    }

    /// Queues `cmd`; false when the worker has stopped.
    pub fn send(&self, cmd: Command) -> bool {
        self.queued.fetch_add(1, Ordering::Relaxed);
        if self.tx.send(cmd).is_err() {
            self.queued.fetch_sub(1, Ordering::Relaxed);
            return false;
        }
        true
    }
}

/// A problem the node finds outside the sample worker (a publisher on an
/// input topic whose QoS cannot match, say): reported on `/diagnostics`,
/// at WARN, for as long as it is set.
#[derive(Clone, Default)]
pub struct ProblemSlot(Arc<Mutex<Option<String>>>);

impl ProblemSlot {
    /// Sets (or clears) the problem; true when it changed.
    pub fn set(&self, problem: Option<String>) -> bool {
        let mut slot = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let changed = *slot != problem;
        *slot = problem;
        changed
    }

    pub fn get(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// What the worker needs besides its pipeline.
pub struct WorkerSetup<S: SampleOutlets, T: StiffnessOutlet> {
    pub pipeline: Pipeline,
    pub samples: S,
    pub stiffness: T,
    pub recording: RecordingSlot,
    /// The node's base name (the diagnostic status is `NAME: force estimation`).
    pub node_name: String,
    /// The node's fully qualified name (the status's hardware_id unless
    /// the `hardware_id` parameter names the instrument).
    pub node_fqn: String,
    /// The node's clock (ROS time).
    pub clock: NodeClock,
    /// Period of `/diagnostics`.
    pub diagnostics_period: Duration,
    /// Problems found outside the worker, for `/diagnostics`.
    pub problems: ProblemSlot,
}

/// The running worker (and its calibration thread).
pub struct Worker {
    sender: WorkerSender,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts both threads; the calibration at the start pressure is queued
    /// at once (`stiffness` is published at start).
    pub fn start<S: SampleOutlets, T: StiffnessOutlet>(
        setup: WorkerSetup<S, T>,
    ) -> std::io::Result<Worker> {
        let (tx, rx) = mpsc::channel();
        let queued = Arc::new(AtomicUsize::new(0));
        let calibration = Calibration::start(
            setup.stiffness,
            setup.recording.clone(),
            setup.clock.clone(),
        )?;
        let builder = Builder::start(WorkerSender {
            tx: tx.clone(),
            queued: queued.clone(),
        })?;
        let mut state = State::new(
            setup.pipeline,
            setup.samples,
            setup.recording,
            setup.node_name,
            setup.node_fqn,
            setup.diagnostics_period,
            queued.clone(),
            calibration,
            builder,
            setup.clock,
        );
        state.problems = setup.problems;
        let thread = std::thread::Builder::new()
            .name("bfp-samples".into())
            .spawn(move || state.run(rx))?;
        Ok(Worker {
            sender: WorkerSender { tx, queued },
            thread: Some(thread),
        })
    }

    pub fn sender(&self) -> WorkerSender {
        self.sender.clone()
    }

    /// Handles what is queued, stops both threads and waits for them.
    pub fn shutdown(mut self) {
        self.sender.send(Command::Shutdown);
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                tracing::error!("the sample worker panicked");
            }
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if let Some(t) = self.thread.take() {
            self.sender.send(Command::Shutdown);
            let _ = t.join();
        }
    }
}

// ------------------------------------------------------------------ background threads

// ------------------------------------------------------------------ table builder thread

/// Builds the tables a pressure change wants (a K_A or adhesion scene:
/// tables over pressure), one at a time, off the sample path; each result
/// goes back to the sample worker's queue as a [`Command::Table`].
struct Builder {
    tx: Option<Sender<TableJob>>,
    thread: Option<JoinHandle<()>>,
    /// A job is in flight.
    busy: bool,
}

impl Builder {
    fn start(back: WorkerSender) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::channel::<TableJob>();
        let thread = std::thread::Builder::new()
            .name("bfp-tables".into())
            .spawn(move || {
                background_priority();
                while let Ok(job) = rx.recv() {
                    let started = Instant::now();
                    let result = std::panic::catch_unwind(|| job.run())
                        .map_err(|panic| format!("internal error: {}", panic_text(&panic)))
                        .and_then(|r| r.map(Box::new).map_err(|e| e.to_string()));
                    back.send(Command::Table {
                        pressure: job.pressure(),
                        result,
                        took: started.elapsed(),
                    });
                }
            })?;
        Ok(Builder {
            tx: Some(tx),
            thread: Some(thread),
            busy: false,
        })
    }

    fn submit(&mut self, job: TableJob) {
        if let Some(tx) = &self.tx {
            self.busy = tx.send(job).is_ok();
        }
    }

    fn stop(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                tracing::error!("the table builder thread panicked");
            }
        }
    }
}

// ------------------------------------------------------------------ calibration thread

struct CalibrationRequest {
    job: CalibrationJob,
    reply: Option<Reply<Stiffness>>,
}

struct Calibration {
    tx: Option<Sender<CalibrationRequest>>,
    thread: Option<JoinHandle<()>>,
    /// The last failure, for diagnostics (cleared by a success).
    last_error: Arc<Mutex<Option<String>>>,
    failed_publish: Arc<AtomicU64>,
}

impl Calibration {
    fn start<T: StiffnessOutlet>(
        outlet: T,
        recording: RecordingSlot,
        clock: NodeClock,
    ) -> std::io::Result<Self> {
        let (tx, rx) = mpsc::channel::<CalibrationRequest>();
        let last_error = Arc::new(Mutex::new(None));
        let failed_publish = Arc::new(AtomicU64::new(0));
        let (err, failed) = (last_error.clone(), failed_publish.clone());
        let thread = std::thread::Builder::new()
            .name("bfp-calibration".into())
            .spawn(move || {
                background_priority();
                calibration_loop(rx, outlet, recording, clock, err, failed)
            })?;
        Ok(Calibration {
            tx: Some(tx),
            thread: Some(thread),
            last_error,
            failed_publish,
        })
    }

    fn submit(&self, job: CalibrationJob, reply: Option<Reply<Stiffness>>) {
        let Some(tx) = &self.tx else { return };
        if let Err(mpsc::SendError(req)) = tx.send(CalibrationRequest { job, reply }) {
            if let Some(r) = req.reply {
                let _ = r.send(Err("the node is shutting down".into()));
            }
        }
    }

    fn last_error(&self) -> Option<String> {
        self.last_error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    fn stop(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                tracing::error!("the calibration thread panicked");
            }
        }
    }
}

fn calibration_loop<T: StiffnessOutlet>(
    rx: Receiver<CalibrationRequest>,
    outlet: T,
    recording: RecordingSlot,
    clock: NodeClock,
    last_error: Arc<Mutex<Option<String>>>,
    failed_publish: Arc<AtomicU64>,
) {
    while let Ok(first) = rx.recv() {
        let mut batch: Vec<CalibrationRequest> = vec![first];
        batch.extend(rx.try_iter());
        let n = batch.len();
        for i in 0..n {
            let later_unasked = batch[i + 1..].iter().any(|r| r.reply.is_none());
            let req = &mut batch[i];
            if req.reply.is_none() && later_unasked {
                continue; // superseded by a later report nobody waits for either
            }
            let result = req.job.run().map_err(|e| {
                format!(
                    "stiffness report at dp = {} Pa failed: {e}",
                    req.job.pressure
                )
            });
            match &result {
                Ok(s) => {
                    *last_error.lock().unwrap_or_else(|e| e.into_inner()) = None;
                    let mut s = s.clone();
                    s.header = Header::new(clock.now(), "");
                    publish_recorded(&recording, &clock, Stream::Stiffness, &s, |m| {
                        outlet.stiffness(m)
                    })
                    .unwrap_or_else(|e| {
                        failed_publish.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!("publishing the stiffness failed: {e}");
                    });
                    tracing::info!(
                        "stiffness at dp = {:.6} Pa: k_eq29 = {:.6e} N/m, k_eq30 = {:.6e} N/m, k_evans = {:.6e} N/m",
                        s.pressure,
                        s.k_eq29,
                        s.k_eq30,
                        s.k_evans
                    );
                    if let Some(r) = req.reply.take() {
                        let _ = r.send(Ok(s));
                    }
                }
                Err(why) => {
                    tracing::warn!("{why}");
                    *last_error.lock().unwrap_or_else(|e| e.into_inner()) = Some(why.clone());
                    if let Some(r) = req.reply.take() {
                        let _ = r.send(Err(why.clone()));
                    }
                }
            }
        }
    }
}

/// Publishes `msg` through `publish`, recording it (log time = now on the
/// node's clock) when a recording is on.
fn publish_recorded<M>(
    recording: &RecordingSlot,
    clock: &NodeClock,
    stream: Stream,
    msg: &M,
    publish: impl FnOnce(M) -> Result<(), String>,
) -> Result<(), String>
where
    M: crate::ros::msgs::RosMessage + serde::Serialize + HasStamp,
{
    let t = clock.now_ns();
    let result = publish(msg.clone());
    if result.is_ok() {
        if let Some(rec) = recording.current() {
            rec.record(stream, t, msg.stamp(), msg);
        }
    }
    result
}

/// The header stamp of an output message.
pub trait HasStamp {
    fn stamp(&self) -> Time;
}

impl HasStamp for ForceEstimate {
    fn stamp(&self) -> Time {
        self.header.stamp
    }
}
impl HasStamp for WrenchStamped {
    fn stamp(&self) -> Time {
        self.header.stamp
    }
}
impl HasStamp for Stiffness {
    fn stamp(&self) -> Time {
        self.header.stamp
    }
}
impl HasStamp for DiagnosticArray {
    fn stamp(&self) -> Time {
        self.header.stamp
    }
}

// ------------------------------------------------------------------ the sample worker

/// At most one log line per kind of trouble in this interval.
const LOG_INTERVAL: Duration = Duration::from_secs(5);
/// Shortest interval between two /diagnostics messages sent for a level change.
const LEVEL_CHANGE_MIN_INTERVAL: Duration = Duration::from_millis(100);
/// `stiffness` follows a moving pressure at most this often: a transducer's
/// noise beyond `pressure_tolerance` is no news ten times a second.
const STIFFNESS_MIN_INTERVAL: Duration = Duration::from_secs(1);
/// Most commands taken off the queue at once.
const MAX_BATCH: usize = 4096;
/// Piezo periods remembered for the input-rate check.
const RATE_HISTORY: usize = 12;
/// Longest wait of the worker for a command under sim time.
const SIM_TIME_POLL: Duration = Duration::from_millis(100);

/// Now on the time line of the worker's period (ns): `/clock` under sim
/// time, else a monotonic clock (the system clock may be stepped).
fn tick_time(sim: bool, sim_now: u64, started: Instant) -> u64 {
    if sim {
        sim_now
    } else {
        u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }
}

#[derive(Default)]
struct Limited {
    last: Option<Instant>,
    suppressed: u64,
}

impl Limited {
    /// Some(number suppressed since the last line) when a line may be logged now.
    fn allow(&mut self) -> Option<u64> {
        match self.last {
            Some(t) if t.elapsed() < LOG_INTERVAL => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(Instant::now());
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }
}

struct State<S: SampleOutlets> {
    pipeline: Pipeline,
    out: S,
    recording: RecordingSlot,
    calibration: Calibration,
    builder: Builder,
    /// A pressure that a table build failed for: not asked for again.
    failed_table: Option<f64>,
    /// Tables built for pressure changes: count and time, this period and
    /// the last.
    tables_built: u64,
    table_time: Duration,
    tables_built_last: (u64, Duration),
    /// The calibration is due (the pressure moved beyond
    /// `pressure_tolerance`), and when one was last submitted.
    stiffness_due: bool,
    /// On [`State::tick_now`]'s time line (ns).
    stiffness_submitted: Option<u64>,
    status_name: String,
    node_fqn: String,
    clock: NodeClock,
    /// The time line the 1 Hz period runs on: `/clock` under sim time (as
    /// of the last [`Command::Clock`] handled, so that the samples queued
    /// before a clock message count in the period before it), else a
    /// monotonic clock (ns since `started`).
    started: Instant,
    sim_timing: bool,
    sim_now: u64,
    period: Duration,
    queued: Arc<AtomicUsize>,
    queued_max: usize,
    // diagnostics bookkeeping (ns, on the tick time line)
    next_tick: u64,
    last_diag: Option<u64>,
    published_level: Option<u8>,
    piezo_window: u64,
    pressure_window: u64,
    piezo_rates: VecDeque<f64>,
    piezo_rate: f64,
    pressure_rate: f64,
    rate_problem: Option<String>,
    publish_failed: u64,
    publish_failed_window: u64,
    node_level: u8,
    /// Receipt -> published, per piezo sample, this period (ns): sum and max.
    latency_sum: u64,
    latency_max: u64,
    latency_last: (f64, f64),
    /// Per piezo sample, this period: where its time in the node went.
    hops: Hops,
    hops_last: [Option<Summary>; 4],
    hops_samples_last: u64,
    /// The commands taken off the queue at once (kept: no allocation per
    /// wake-up; at most [`MAX_BATCH`] long).
    batch: Vec<Command>,
    /// Model moves for a pressure change: count and time, this period.
    rebuilds: u64,
    rebuild_time: Duration,
    rebuild_problem: Option<String>,
    pressure_coalesced: u64,
    problems: ProblemSlot,
    // logging
    log_bad_input: Limited,
    log_no_solution: Limited,
    log_pressure: Limited,
    log_publish: Limited,
}

impl<S: SampleOutlets> State<S> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        pipeline: Pipeline,
        out: S,
        recording: RecordingSlot,
        node_name: String,
        node_fqn: String,
        period: Duration,
        queued: Arc<AtomicUsize>,
        calibration: Calibration,
        builder: Builder,
        clock: NodeClock,
    ) -> Self {
        let sim_timing = clock.is_sim();
        let started = Instant::now();
        let sim_now = u64::try_from(clock.sim_nanos()).unwrap_or(0);
        let now = tick_time(sim_timing, sim_now, started);
        State {
            pipeline,
            out,
            recording,
            calibration,
            builder,
            failed_table: None,
            tables_built: 0,
            table_time: Duration::ZERO,
            tables_built_last: (0, Duration::ZERO),
            stiffness_due: false,
            stiffness_submitted: Some(now),
            status_name: format!("{node_name}: force estimation"),
            node_fqn,
            clock,
            started,
            sim_timing,
            sim_now,
            period,
            queued,
            queued_max: 0,
            next_tick: now + period.as_nanos() as u64,
            last_diag: None,
            published_level: None,
            piezo_window: 0,
            pressure_window: 0,
            piezo_rates: VecDeque::new(),
            piezo_rate: 0.0,
            pressure_rate: 0.0,
            rate_problem: None,
            publish_failed: 0,
            publish_failed_window: 0,
            node_level: DiagnosticStatus::OK,
            latency_sum: 0,
            latency_max: 0,
            latency_last: (0.0, 0.0),
            hops: Hops::default(),
            hops_last: [None; 4],
            hops_samples_last: 0,
            batch: Vec::with_capacity(16),
            rebuilds: 0,
            rebuild_time: Duration::ZERO,
            rebuild_problem: None,
            pressure_coalesced: 0,
            problems: ProblemSlot::default(),
            log_bad_input: Limited::default(),
            log_no_solution: Limited::default(),
            log_pressure: Limited::default(),
            log_publish: Limited::default(),
        }
    }

    fn run(mut self, rx: Receiver<Command>) {
        self.calibration
            .submit(self.pipeline.calibration_now(), None);
        self.request_table();
        self.publish_diagnostics();
        let mut stop = false;
        while !stop {
            let now = self.tick_now();
            let mut deadline = self.next_tick;
            if self.level_change_pending() {
                if let Some(t) = self.last_diag {
                    deadline = deadline.min(t + LEVEL_CHANGE_MIN_INTERVAL.as_nanos() as u64);
                }
            }
            // Under sim time the period moves with `/clock`, which comes
            // through this queue: a short wait only notices a switch of
            // `use_sim_time`.
            let wait = if self.sim_timing {
                SIM_TIME_POLL
            } else {
                Duration::from_nanos(deadline.saturating_sub(now))
            };
            let first = match rx.recv_timeout(wait) {
                Ok(c) => Some(c),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => {
                    stop = true;
                    None
                }
            };
            let Some(first) = first else {
                self.periodic();
                continue;
            };
            // Everything queued now, in order. Of the pressure messages in it,
            // only the last moves the model (each move costs 10-60 ms): the
            // samples queued before it keep the pressure in use, those after
            // it get the new one, and a backlog never costs more than one
            // rebuild.
            let mut batch = std::mem::take(&mut self.batch);
            batch.push(first);
            batch.extend(rx.try_iter().take(MAX_BATCH - 1));
            let depth = self.queued.fetch_sub(batch.len(), Ordering::Relaxed);
            self.queued_max = self.queued_max.max(depth);
            let last_pressure = batch
                .iter()
                .rposition(|c| matches!(c, Command::Pressure { .. }));
            for (i, c) in batch.drain(..).enumerate() {
                match c {
                    Command::Shutdown => stop = true,
                    Command::Pressure { msg, received_ns } => {
                        self.on_pressure(msg, received_ns, Some(i) == last_pressure)
                    }
                    other => self.handle(other),
                }
                self.periodic();
            }
            self.batch = batch;
        }
        // Whatever is still queued behind Shutdown is handled too (nothing
        // the node received is dropped on the way out).
        while let Ok(c) = rx.try_recv() {
            if !matches!(c, Command::Shutdown) {
                self.handle(c);
            }
        }
        self.builder.stop();
        self.calibration.stop();
        tracing::debug!(
            "sample worker stopped after {} samples",
            self.pipeline.counters().samples
        );
    }

    /// Now on the time line of the 1 Hz period (ns).
    fn tick_now(&self) -> u64 {
        tick_time(self.sim_timing, self.sim_now, self.started)
    }

    /// Starts the period, the input rates and whatever depends on time
    /// afresh from `now` (a clock that went back, a switch of clock).
    fn restart_timing(&mut self) {
        let now = self.tick_now();
        self.next_tick = now + self.period.as_nanos() as u64;
        self.last_diag = None;
        self.stiffness_submitted = Some(now);
        self.piezo_window = 0;
        self.pressure_window = 0;
        self.piezo_rates.clear();
        self.rate_problem = None;
        self.pipeline.restart_time();
    }

    /// The 1 Hz report, and a report on a change of level (at most 10 Hz).
    fn periodic(&mut self) {
        if self.sim_timing != self.clock.is_sim() {
            self.sim_timing = self.clock.is_sim();
            self.sim_now = u64::try_from(self.clock.sim_nanos()).unwrap_or(0);
            tracing::info!(
                "the 1 Hz reports now run on {}",
                if self.sim_timing {
                    "/clock (use_sim_time)"
                } else {
                    "the system clock"
                }
            );
            self.restart_timing();
        }
        let now = self.tick_now();
        if self.stiffness_due
            && self
                .stiffness_submitted
                .is_none_or(|t| now >= t + STIFFNESS_MIN_INTERVAL.as_nanos() as u64)
        {
            self.stiffness_due = false;
            self.stiffness_submitted = Some(now);
            self.calibration
                .submit(self.pipeline.calibration_now(), None);
        }
        if now >= self.next_tick {
            self.tick(now);
        } else if self.level_change_pending()
            && self
                .last_diag
                .is_none_or(|t| now >= t + LEVEL_CHANGE_MIN_INTERVAL.as_nanos() as u64)
        {
            self.publish_diagnostics();
        }
    }

    fn handle(&mut self, command: Command) {
        match command {
            Command::Piezo {
                msg,
                received_ns,
                taken_ns,
            } => self.on_piezo(msg, received_ns, taken_ns),
            Command::Pressure { msg, received_ns } => self.on_pressure(msg, received_ns, true),
            Command::SetParams { params, reply } => {
                let started = Instant::now();
                let result = self
                    .pipeline
                    .set_params(&params)
                    .map_err(|e| format!("the model refused the new parameters: {e}"));
                tracing::debug!(
                    "parameters applied in {:?} ({})",
                    started.elapsed(),
                    match &result {
                        Ok(true) => "model rebuilt",
                        Ok(false) => "no rebuild needed",
                        Err(_) => "refused",
                    }
                );
                if result.is_ok() {
                    self.calibration
                        .submit(self.pipeline.calibration_now(), None);
                    self.stiffness_submitted = Some(self.tick_now());
                    self.failed_table = None;
                    self.request_table();
                }
                let _ = reply.send(result);
            }
            Command::Table {
                pressure,
                result,
                took,
            } => {
                self.builder.busy = false;
                match result {
                    Ok(table) => {
                        self.tables_built += 1;
                        self.table_time += took;
                        tracing::debug!("table for dp = {pressure} Pa built in {took:?}");
                        self.pipeline.add_table(*table);
                    }
                    Err(why) => {
                        self.failed_table = Some(pressure);
                        if let Some(n) = self.log_pressure.allow() {
                            tracing::warn!(
                                "no table for dp = {pressure} Pa ({why}): the exact tier serves that pressure{}",
                                suppressed(n)
                            );
                        }
                    }
                }
                self.request_table();
            }
            Command::Stiffness { pressure, reply } => {
                let dp = if pressure == 0.0 || pressure.is_nan() {
                    self.pipeline.latest_pressure()
                } else {
                    pressure
                };
                if !(dp.is_finite() && dp > 0.0) {
                    let _ = reply.send(Err(format!(
                        "pressure {pressure} Pa: must be a positive suction (Pa), or 0/NaN for the latest measured one"
                    )));
                } else {
                    self.calibration
                        .submit(self.pipeline.calibration_at(dp), Some(reply));
                }
            }
            Command::LatestPosition { reply } => {
                let _ = reply.send(self.pipeline.latest_position());
            }
            Command::Clock { observed, ns } => {
                self.sim_now = u64::try_from(ns).unwrap_or(0);
                if let Observed::Backward { from, to } = observed {
                    tracing::info!(
                        "/clock went back from {:.3} s to {:.3} s: input rates, the pressure \
                         low-pass and the contact-event detector start again",
                        from as f64 * 1e-9,
                        to as f64 * 1e-9
                    );
                    if self.sim_timing {
                        self.restart_timing();
                    }
                }
            }
            Command::Shutdown => {}
        }
    }

    fn on_piezo(&mut self, msg: JointState, received_ns: u64, taken_ns: u64) {
        let started_ns = hops::mono_ns();
        self.piezo_window += 1;
        let recording = self.recording.current();
        // A panic in the model would be a bug; it must not take the node
        // with it: that sample is reported as having no solution.
        let out = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.pipeline.on_piezo(&msg)
        })) {
            Ok(out) => out,
            Err(panic) => {
                let what = panic_text(&panic);
                tracing::error!("the model panicked on a piezo sample: {what}");
                crate::ros::pipeline::Outputs {
                    estimate: crate::ros::pipeline::estimate_message(
                        msg.header.clone(),
                        &crate::tiers::Estimate::invalid(
                            f64::NAN,
                            self.pipeline.pressure(),
                            self.pipeline.params().tier,
                            crate::tiers::Status::NoSolution,
                            format!("internal error in the model: {what}"),
                        ),
                    ),
                    wrench: None,
                    event: None,
                }
            }
        };
        let computed_ns = hops::mono_ns();
        let e = &out.estimate;
        if !e.valid {
            let limiter = if e.status == ForceEstimate::BAD_INPUT {
                &mut self.log_bad_input
            } else {
                &mut self.log_no_solution
            };
            if let Some(n) = limiter.allow() {
                tracing::warn!(
                    "piezo sample at {}.{:09} s: no valid estimate (status {}): {}{}",
                    e.header.stamp.sec,
                    e.header.stamp.nanosec,
                    e.status,
                    e.message,
                    suppressed(n)
                );
            }
        }
        let stamp = e.header.stamp;
        self.emit(&recording, Stream::Estimate, stamp, out.estimate, |o, m| {
            o.estimate(m)
        });
        let published_ns = hops::mono_ns();
        self.hops.queue.record_span(taken_ns, started_ns);
        self.hops.compute.record_span(started_ns, computed_ns);
        self.hops.publish.record_span(computed_ns, published_ns);
        self.hops.node.record_span(taken_ns, published_ns);
        if let Some(w) = out.wrench {
            self.emit(&recording, Stream::Wrench, stamp, w, |o, m| o.wrench(m));
        }
        if let Some(ev) = out.event {
            tracing::info!(
                "contact cycle {}: {}",
                ev.cycle,
                crate::ros::events::describe(&ev)
            );
            self.emit(&recording, Stream::Events, stamp, ev, |o, m| o.event(m));
        }
        let latency = now_ns().saturating_sub(received_ns);
        self.latency_sum += latency;
        self.latency_max = self.latency_max.max(latency);
        self.check_level();
    }

    /// A pressure message; `apply` is false for one that a later queued one
    /// supersedes (checked, but the model does not move). Inputs are
    /// recorded where they are received (the node's reader tasks), so the
    /// file follows the log times even when the worker has a backlog.
    fn on_pressure(&mut self, msg: FluidPressure, _received_ns: u64, apply: bool) {
        self.pressure_window += 1;
        let started = Instant::now();
        let change = if apply {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                self.pipeline.apply_pressure(&msg)
            }))
            .unwrap_or_else(|panic| {
                PressureChange::Rejected(format!(
                    "internal error in the model at fluid_pressure {} Pa: {}",
                    msg.fluid_pressure,
                    panic_text(&panic)
                ))
            })
        } else {
            self.pressure_coalesced += 1;
            self.pipeline.note_pressure(&msg)
        };
        match change {
            PressureChange::Unchanged => {}
            PressureChange::Moved {
                pressure,
                republish,
            } => {
                self.rebuilds += 1;
                self.rebuild_time += started.elapsed();
                tracing::trace!(
                    "model moved to dp = {pressure} Pa in {:?}",
                    started.elapsed()
                );
                self.stiffness_due |= republish;
                self.request_table();
            }
            PressureChange::Rejected(why) => {
                if let Some(n) = self.log_pressure.allow() {
                    tracing::warn!("{why}{}", suppressed(n));
                }
            }
        }
        self.check_level();
    }

    /// Hands the builder thread the table the pressure in use wants, unless
    /// it is busy (its result asks again) or that pressure failed before.
    fn request_table(&mut self) {
        if self.builder.busy {
            return;
        }
        if let Some(job) = self.pipeline.wanted_table() {
            if self.failed_table != Some(job.pressure()) {
                self.builder.submit(job);
            }
        }
    }

    /// Publishes one output (recorded when a recording is on); a failure is
    /// counted for diagnostics.
    fn emit<M>(
        &mut self,
        recording: &Option<Arc<crate::ros::recording::NodeRecording>>,
        stream: Stream,
        stamp: Time,
        msg: M,
        publish: impl FnOnce(&S, M) -> Result<(), String>,
    ) where
        M: crate::ros::msgs::RosMessage + serde::Serialize,
    {
        let t = self.clock.now_ns();
        let result = match recording {
            Some(rec) => {
                let r = publish(&self.out, msg.clone());
                rec.record(stream, t, stamp, &msg);
                r
            }
            None => publish(&self.out, msg),
        };
        if let Err(e) = result {
            self.publish_failed += 1;
            self.publish_failed_window += 1;
            self.node_level = self.node_level.max(DiagnosticStatus::WARN);
            if let Some(n) = self.log_publish.allow() {
                tracing::warn!("publishing {stream:?} failed: {e}{}", suppressed(n));
            }
        }
    }

    /// The node's own problems (beside the pipeline's), as a level and a message.
    fn node_problem(&self) -> (u8, String) {
        let mut parts = Vec::new();
        if let Some(r) = &self.rate_problem {
            parts.push(r.clone());
        }
        if let Some(r) = &self.rebuild_problem {
            parts.push(r.clone());
        }
        if self.publish_failed_window > 0 {
            parts.push(format!(
                "{} outputs could not be published in the last period (a subscriber stopped acknowledging?)",
                self.publish_failed_window
            ));
        }
        if let Some(rec) = self.recording.current() {
            let d = rec.dropped();
            if d > 0 {
                parts.push(format!(
                    "recording {} dropped {d} messages (writer queue full)",
                    rec.path().display()
                ));
            }
        }
        if let Some(e) = self.calibration.last_error() {
            parts.push(e);
        }
        if let Some(p) = self.problems.get() {
            parts.push(p);
        }
        let level = if parts.is_empty() {
            DiagnosticStatus::OK
        } else {
            DiagnosticStatus::WARN
        };
        (level, parts.join("; "))
    }

    /// The level /diagnostics would report now: the pipeline's (cheap, asked
    /// after every message) and the node's own, as of the last report (or
    /// WARN since a publish failed).
    fn level(&self) -> u8 {
        self.pipeline.health_level().max(self.node_level)
    }

    fn level_change_pending(&self) -> bool {
        self.published_level.is_some_and(|l| l != self.level())
    }

    fn check_level(&mut self) {
        if self.level_change_pending()
            && self
                .last_diag
                .is_none_or(|t| self.tick_now() >= t + LEVEL_CHANGE_MIN_INTERVAL.as_nanos() as u64)
        {
            self.publish_diagnostics();
        }
    }

    /// The end of a diagnostics period: input rates, then /diagnostics.
    fn tick(&mut self, now: u64) {
        let secs = self.period.as_secs_f64();
        self.piezo_rate = self.piezo_window as f64 / secs;
        self.pressure_rate = self.pressure_window as f64 / secs;
        self.latency_last = if self.piezo_window > 0 {
            (
                self.latency_sum as f64 / self.piezo_window as f64 * 1e-6,
                self.latency_max as f64 * 1e-6,
            )
        } else {
            (0.0, 0.0)
        };
        self.latency_sum = 0;
        self.latency_max = 0;
        self.hops_last = self.hops.summaries();
        self.hops_samples_last = self.hops.node.count();
        self.hops.clear();
        let busy = self.rebuild_time.as_secs_f64() / secs;
        self.rebuild_problem = (busy > 0.5).then(|| {
            format!(
                "the model moved {} times for pressure changes in the last {secs:.0} s, {:.0} % of the time \
                 (a noisy pressure signal? pressure_time_constant low-passes it)",
                self.rebuilds,
                busy * 100.0
            )
        });
        self.rebuilds = 0;
        self.rebuild_time = Duration::ZERO;
        self.tables_built_last = (self.tables_built, self.table_time);
        self.tables_built = 0;
        self.table_time = Duration::ZERO;
        self.piezo_window = 0;
        self.pressure_window = 0;
        self.piezo_rates.push_back(self.piezo_rate);
        while self.piezo_rates.len() > RATE_HISTORY {
            self.piezo_rates.pop_front();
        }
        self.rate_problem = rate_drop(&self.piezo_rates);
        self.publish_diagnostics();
        self.publish_failed_window = 0;
        // Keep the 1 Hz grid; skip ticks missed while busy.
        while self.next_tick <= now {
            self.next_tick += self.period.as_nanos() as u64;
        }
    }

    fn publish_diagnostics(&mut self) {
        let mut status = self.pipeline.health(&self.status_name);
        let (node_level, node_message) = self.node_problem();
        self.node_level = node_level;
        if node_level > status.level {
            status.level = node_level;
            status.message = node_message;
        } else if !node_message.is_empty() {
            status.message = format!("{}; {node_message}", status.message);
        }
        let named = &self.pipeline.params().hardware_id;
        status.hardware_id.clone_from(if named.is_empty() {
            &self.node_fqn
        } else {
            named
        });
        let rec = self.recording.current();
        status.values.extend([
            KeyValue::new("piezo_rate_hz", format!("{:.1}", self.piezo_rate)),
            KeyValue::new("pressure_rate_hz", format!("{:.1}", self.pressure_rate)),
            KeyValue::new(
                "sample_latency_mean_ms",
                format!("{:.3}", self.latency_last.0),
            ),
            KeyValue::new(
                "sample_latency_max_ms",
                format!("{:.3}", self.latency_last.1),
            ),
        ]);
        // Where the last period's piezo samples spent their time in the
        // node (us; 0 without samples: see hop_samples).
        status
            .values
            .push(KeyValue::new("hop_samples", self.hops_samples_last));
        for (name, summary) in HOP_NAMES.iter().zip(self.hops_last) {
            let s = summary.unwrap_or_default();
            status.values.extend([
                KeyValue::new(format!("hop_{name}_us_p50"), s.p50),
                KeyValue::new(format!("hop_{name}_us_p99"), s.p99),
                KeyValue::new(format!("hop_{name}_us_max"), s.max),
            ]);
        }
        status.values.extend([
            KeyValue::new("pressure_coalesced", self.pressure_coalesced),
            // Tables over pressure (K_A, adhesion): built off the sample
            // path in the last period, and in hand.
            KeyValue::new("tables_built", self.tables_built_last.0),
            KeyValue::new(
                "table_build_ms",
                format!("{:.1}", self.tables_built_last.1.as_secs_f64() * 1e3),
            ),
            KeyValue::new("tables", self.pipeline.estimator().table_count()),
            KeyValue::new("queue_depth", self.queued.load(Ordering::Relaxed)),
            KeyValue::new("queue_depth_max", self.queued_max),
            KeyValue::new("publish_failed", self.publish_failed),
            KeyValue::new(
                "stiffness_publish_failed",
                self.calibration.failed_publish.load(Ordering::Relaxed),
            ),
            KeyValue::new(
                "recording",
                rec.as_ref()
                    .map(|r| r.path().display().to_string())
                    .unwrap_or_default(),
            ),
            KeyValue::new(
                "recording_messages",
                rec.as_ref().map(|r| r.accepted()).unwrap_or(0),
            ),
            KeyValue::new(
                "recording_dropped",
                rec.as_ref().map(|r| r.dropped()).unwrap_or(0),
            ),
        ]);
        let level = status.level;
        let msg = DiagnosticArray {
            header: Header::new(self.clock.now(), ""),
            status: vec![status],
        };
        let stamp = msg.header.stamp;
        if self.published_level != Some(level) {
            tracing::info!(
                "diagnostics: level {} ({})",
                level_name(level),
                msg.status[0].message
            );
        }
        self.emit(&rec, Stream::Diagnostics, stamp, msg, |o, m| {
            o.diagnostics(m)
        });
        self.published_level = Some(level);
        self.last_diag = Some(self.tick_now());
    }
}

/// A piezo stream that still flows but at less than half its usual rate, two
/// periods running (a stream that stops, or ends in the middle of a period, is
/// a pause, not a drop); the usual rate is the highest of the periods before.
fn rate_drop(rates: &VecDeque<f64>) -> Option<String> {
    let n = rates.len();
    if n < 3 {
        return None;
    }
    let expected = rates.iter().take(n - 2).copied().fold(0.0, f64::max);
    let (prev, cur) = (rates[n - 2], rates[n - 1]);
    let low = |r: f64| r > 0.0 && r < 0.5 * expected;
    (expected >= 5.0 && low(prev) && low(cur))
        .then(|| format!("piezo input rate dropped to {cur:.0} Hz (was {expected:.0} Hz)"))
}

fn level_name(level: u8) -> &'static str {
    match level {
        DiagnosticStatus::OK => "OK",
        DiagnosticStatus::WARN => "WARN",
        DiagnosticStatus::ERROR => "ERROR",
        _ => "STALE",
    }
}

fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string())
}

fn suppressed(n: u64) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" ({n} more like it since the last report)")
    }
}

#[cfg(test)]
mod tests;
