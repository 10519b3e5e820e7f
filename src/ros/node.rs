//! `bfp_force_node` on ros2-client + RustDDS + tokio: a thin translation
//! between DDS and the [`Pipeline`](crate::ros::pipeline::Pipeline).
//!
//! Tasks and threads:
//! - two tokio tasks read `piezo/position` and `pipette/pressure` and hand
//!   every message, stamped with its receipt time, to the sample worker's
//!   unbounded queue ([`crate::ros::worker`]); they never wait on model work;
//! - the sample worker thread computes and publishes `force/estimate`,
//!   `force/wrench` and `/diagnostics`; the calibration thread publishes
//!   `stiffness` (see the worker module);
//! - the main task serves `recompute_stiffness`, `tare` and the six
//!   parameter services, starts and stops recordings, and waits for
//!   SIGINT/SIGTERM;
//! - the `/clock` reader task keeps the node's clock (sim time); no
//!   ros2-client Spinner runs (see [`run`]).
//!
//! QoS: inputs reliable, volatile, keep last 1000 (`input_qos: reliable`,
//! the default), or best effort, volatile, keep last 5 (`input_qos:
//! sensor_data`, rclcpp's SensorDataQoS, which also hears best-effort
//! publishers); either way the readers are drained at once into the
//! worker's queue, which is what holds samples while the worker is busy. A
//! publisher on an input topic whose QoS cannot match is reported on
//! `/diagnostics` (checked once a second against RustDDS's discovered
//! writers); `force/estimate` and `force/wrench` reliable, volatile,
//! keep last 1000, never blocking the worker (a full reliable send window,
//! i.e. a subscriber that stopped acknowledging, fails the publish: counted
//! and reported on /diagnostics); `stiffness` reliable, transient local,
//! keep last 1; `contact_events` reliable, transient local, keep last 100,
//! never blocking; `/diagnostics` reliable, volatile, keep last 10; services
//! reliable, keep last 100.

use std::future::Future;
use std::path::Path;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use futures::stream::FuturesUnordered;
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile, Server,
    ServiceMapping, ServiceTypeName,
};
use tokio::signal::unix::{signal, SignalKind};
use tokio::sync::oneshot;

use crate::record::RecordError;
use crate::ros::args::{Mapping, Names, RosEnv};
use crate::ros::clock::{NodeClock, Observed};
use crate::ros::hops;
use crate::ros::lifecycle::{self, Lifecycle, Outcome, Primary, Step};
use crate::ros::msgs::{
    ChangeStateRequest, ChangeStateResponse, Clock, ContactEvent, DiagnosticArray, EmptyRequest,
    FluidPressure, ForceEstimate, GetAvailableStatesResponse, GetAvailableTransitionsResponse,
    GetStateResponse, JointState, Parameter, ParameterEvent, ParameterValue as MsgParameterValue,
    RecomputeStiffness, RecomputeStiffnessRequest, RecomputeStiffnessResponse, RosMessage,
    RosService, Stiffness, Time, Transition, TransitionEvent, TriggerRequest, TriggerResponse,
    WrenchStamped,
};
use crate::ros::params::{self, Changes, ParamView, AUTOSTART, USE_SIM_TIME};
use crate::ros::pipeline::Pipeline;
use crate::ros::recording::{
    self, now_ns, NodeRecording, RecordingSlot, Stream, TopicNames, DIAGNOSTICS_DEPTH,
    EVENTS_DEPTH, INPUT_DEPTH, OUTPUT_DEPTH, SENSOR_DATA_DEPTH,
};
use crate::ros::security::{self, Security};
use crate::ros::worker::{
    Command, ProblemSlot, SampleOutlets, StiffnessOutlet, Worker, WorkerSender, WorkerSetup,
};
use crate::scene::{InputQos, Params};

/// The line printed on stderr once everything is up (tests wait for it).
pub const READY_LINE: &str = "bfp_force_node: ready";

/// Everything the node needs, resolved before any DDS is opened.
pub struct NodeConfig {
    pub names: Names,
    pub env: RosEnv,
    pub params: Params,
    pub use_sim_time: bool,
    /// Straight to active at start (the `autostart` parameter).
    pub autostart: bool,
    pub topics: TopicNames,
    /// Fully qualified name of the `recompute_stiffness` service.
    pub service: String,
    /// Fully qualified name of the `tare` service.
    pub tare: String,
    /// DDS-Security of the node's participant (and the demo's, in the same
    /// process), decided from the `ROS_SECURITY_*` variables.
    pub security: Security,
}

impl NodeConfig {
    /// Resolves the topic and service names (namespace, remapping) and
    /// the DDS-Security enclave (`enclave`: `--enclave`, if given); the
    /// warnings of a Permissive start without security are logged.
    pub fn new(
        names: Names,
        env: RosEnv,
        loaded: params::Loaded,
        enclave: Option<&str>,
    ) -> Result<NodeConfig, String> {
        let r = |n: &str| names.resolve(n);
        let topics = TopicNames {
            piezo: r("piezo/position")?,
            pressure: r("pipette/pressure")?,
            estimate: r("force/estimate")?,
            wrench: r("force/wrench")?,
            stiffness: r("stiffness")?,
            diagnostics: r("/diagnostics")?,
            // rcl's name, which ros2-client publishes on unremapped.
            parameter_events: "/parameter_events".to_string(),
            node: names.fully_qualified(),
            events: r("contact_events")?,
        };
        let service = r("recompute_stiffness")?;
        let tare = r("tare")?;
        let resolved = security::resolve(&env.security, enclave, &names.fully_qualified())?;
        for w in &resolved.warnings {
            tracing::warn!("{w}");
        }
        Ok(NodeConfig {
            names,
            env,
            params: loaded.params,
            use_sim_time: loaded.use_sim_time,
            autostart: loaded.autostart,
            topics,
            service,
            tare,
            security: resolved.security,
        })
    }
}

/// Why the node could not run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("DDS: {0}")]
    Dds(String),
    #[error("{0}")]
    Setup(String),
    /// The parameters or the files they name (exit status 2).
    #[error("{0}")]
    Usage(String),
}

fn dds(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Dds(format!("{e:?}"))
}

/// The ros2-client service mapping of `m` (the node's servers and `bfp
/// param`'s clients speak the same one).
pub fn service_mapping(m: Mapping) -> ServiceMapping {
    match m {
        Mapping::Enhanced => ServiceMapping::Enhanced,
        Mapping::Basic => ServiceMapping::Basic,
        Mapping::Cyclone => ServiceMapping::Cyclone,
    }
}

fn qos(depth: usize, when_full: WhenFull, durability: Durability) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable { when_full })
        .durability(durability)
        .history(History::KeepLast { depth })
}

/// The QoS of every service's request and reply (the node's servers and
/// `bfp param`'s clients): reliable, volatile, keep last 100.
pub fn service_qos() -> QosProfile {
    qos(100, WhenFull::DEFAULT, Durability::Volatile)
}

/// The QoS of the input subscriptions for `input_qos`.
pub fn input_qos_profile(input_qos: InputQos) -> QosProfile {
    match input_qos {
        InputQos::Reliable => qos(
            INPUT_DEPTH as usize,
            WhenFull::DEFAULT,
            Durability::Volatile,
        ),
        InputQos::SensorData => QosProfile::subscription_default()
            .reliability(Reliability::BestEffort)
            .durability(Durability::Volatile)
            .history(History::KeepLast {
                depth: SENSOR_DATA_DEPTH as usize,
            }),
    }
}

/// The publishers on the input topics (`(DDS topic name, ROS name)`) that
/// the subscriptions, which request `requested`, can never match, in words
/// (RustDDS discovers them but only logs the mismatch); None when there are
/// none.
fn input_qos_problems(
    participant: &rustdds::DomainParticipant,
    inputs: &[(String, String)],
    requested: &QosProfile,
    input_qos: InputQos,
) -> Option<String> {
    let requested = rustdds::QosPolicies::from(requested);
    // (participant, why) -> the input topics it publishes so.
    let mut found: std::collections::BTreeMap<(String, String), Vec<&str>> = Default::default();
    for w in participant.discovered_writers() {
        let topic = &w.publication_topic_data.topic_name;
        let Some((_, ros_name)) = inputs.iter().find(|(dds, _)| dds == topic) else {
            continue;
        };
        let offered = w.publication_topic_data.qos();
        let Some(policy) = offered.compliance_failure_wrt(&requested) else {
            continue;
        };
        let policy = format!("{policy:?}");
        let why = if policy == "Reliability" {
            format!(
                "best effort, the node requests reliable (input_qos: {}): \
                 set input_qos: sensor_data to hear it",
                input_qos.as_str()
            )
        } else {
            format!(
                "with a {policy} the node's subscription (input_qos: {}) cannot match",
                input_qos.as_str()
            )
        };
        let who = format!("{:?}", w.writer_proxy.remote_writer_guid.prefix);
        let topics = found.entry((who, why)).or_default();
        if !topics.contains(&ros_name.as_str()) {
            topics.push(ros_name);
        }
    }
    (!found.is_empty()).then(|| {
        let parts: Vec<String> = found
            .iter()
            .map(|((who, why), topics)| {
                format!("participant {who} publishes {} {why}", topics.join(" and "))
            })
            .collect();
        format!("inputs not heard, QoS mismatch: {}", parts.join("; "))
    })
}

fn topic_name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|e| NodeError::Setup(format!("topic {full:?}: {e}")))
}

/// The ros2-client publishers of the sample worker (shared: a worker made
/// again after a lifecycle cleanup publishes through the same ones).
#[derive(Clone)]
struct DdsSamples {
    estimate: Arc<Publisher<ForceEstimate>>,
    wrench: Arc<Publisher<WrenchStamped>>,
    diagnostics: Arc<Publisher<DiagnosticArray>>,
    events: Arc<Publisher<ContactEvent>>,
}

impl SampleOutlets for DdsSamples {
    fn estimate(&self, msg: ForceEstimate) -> Result<(), String> {
        self.estimate.publish(msg).map_err(|e| format!("{e:?}"))
    }
    fn wrench(&self, msg: WrenchStamped) -> Result<(), String> {
        self.wrench.publish(msg).map_err(|e| format!("{e:?}"))
    }
    fn diagnostics(&self, msg: DiagnosticArray) -> Result<(), String> {
        self.diagnostics.publish(msg).map_err(|e| format!("{e:?}"))
    }
    fn event(&self, msg: ContactEvent) -> Result<(), String> {
        self.events.publish(msg).map_err(|e| format!("{e:?}"))
    }
}

struct DdsStiffness(Arc<Publisher<Stiffness>>);

impl StiffnessOutlet for DdsStiffness {
    fn stiffness(&self, msg: Stiffness) -> Result<(), String> {
        self.0.publish(msg).map_err(|e| format!("{e:?}"))
    }
}

/// Opens the recording `path` for `params`, saying which file failed how.
pub fn start_recording(
    path: &str,
    topics: &TopicNames,
    params: &Params,
) -> Result<NodeRecording, String> {
    NodeRecording::start(Path::new(path), topics, params).map_err(|e| match e {
        RecordError::Io { path, source } => {
            format!("cannot record to {}: {source}", path.display())
        }
        other => format!("cannot record to {path}: {other}"),
    })
}

/// What the input reader tasks hand their messages to: the worker while
/// the node is configured, piezo samples only while it is active. The
/// readers keep their own copy of the worker's sender ([`CachedWorker`])
/// and look at the mutex only when the generation moved (a configure or a
/// cleanup): per message, one atomic load, no lock and no clone.
#[derive(Clone, Default)]
struct Gate(Arc<GateInner>);

#[derive(Default)]
struct GateInner {
    worker: std::sync::Mutex<Option<WorkerSender>>,
    /// Bumped after every change of `worker`.
    generation: AtomicU64,
    active: AtomicBool,
}

/// A reader task's copy of the gate's worker sender, and the generation it
/// is of.
#[derive(Default)]
struct CachedWorker {
    generation: u64,
    sender: Option<WorkerSender>,
}

impl Gate {
    /// The worker, through `cache` (refreshed when the generation moved).
    fn worker<'c>(&self, cache: &'c mut CachedWorker) -> Option<&'c WorkerSender> {
        let generation = self.0.generation.load(Ordering::Acquire);
        if generation != cache.generation {
            cache.sender = self
                .0
                .worker
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clone();
            cache.generation = generation;
        }
        cache.sender.as_ref()
    }

    fn set_worker(&self, w: Option<WorkerSender>) {
        *self.0.worker.lock().unwrap_or_else(|e| e.into_inner()) = w;
        self.0.generation.fetch_add(1, Ordering::AcqRel);
    }

    fn active(&self) -> bool {
        self.0.active.load(Ordering::Acquire)
    }

    fn set_active(&self, on: bool) {
        self.0.active.store(on, Ordering::Release);
    }
}

type Pending =
    Pin<Box<dyn Future<Output = (ros2_client::RmwRequestId, Result<Stiffness, String>)> + Send>>;

/// What a new sample worker is made of (at every lifecycle configure).
struct WorkerParts {
    samples: DdsSamples,
    stiffness: Arc<Publisher<Stiffness>>,
    node_name: String,
    node_fqn: String,
    problems: ProblemSlot,
}

/// What the main task keeps between requests.
struct Main<'a> {
    node: &'a ros2_client::Node,
    params: Params,
    use_sim_time: bool,
    autostart: bool,
    clock: NodeClock,
    lifecycle: Lifecycle,
    /// The sample worker, while configured.
    worker: Option<Worker>,
    /// The model made before the node started (autostart), for the first
    /// configure.
    first_pipeline: Option<Pipeline>,
    parts: WorkerParts,
    gate: Gate,
    slot: RecordingSlot,
    topics: &'a TopicNames,
    transition_events: Publisher<TransitionEvent>,
}

impl Main<'_> {
    fn view(&self) -> ParamView<'_> {
        ParamView {
            params: &self.params,
            use_sim_time: self.use_sim_time,
            autostart: self.autostart,
        }
    }

    fn sender(&self) -> Option<WorkerSender> {
        self.worker.as_ref().map(Worker::sender)
    }

    fn unconfigured() -> String {
        "the node is unconfigured: configure it first \
         (ros2 lifecycle set NODE configure, or ~/change_state)"
            .to_string()
    }

    /// Applies one set of changes as a whole, or refuses it with the reason
    /// (nothing changes then): validation ([`Params::set_many`]), a new
    /// recording if `record` changes while active, the model (rebuilt by
    /// the worker, when configured), then the commit (stored values,
    /// /parameter_events, recording swap).
    async fn apply(&mut self, changes: Changes) -> Result<(), String> {
        tracing::debug!("parameter request: {:?}", changes);
        let next = params::candidate(&self.params, &changes)?;
        let sim_time_same = changes.use_sim_time.is_none_or(|b| b == self.use_sim_time);
        if next == self.params && sim_time_same {
            // Nothing changes (a repeated request, say): no rebuild, no events.
            return Ok(());
        }
        let active = self.lifecycle.state() == Primary::Active;
        let record_changed = next.record != self.params.record;
        let new_recording = if active && record_changed && !next.record.is_empty() {
            Some(start_recording(&next.record, self.topics, &next)?)
        } else {
            None
        };
        // Samples received before this go through the worker before the
        // change, those after it after: the recorded event's time.
        let changed_ns = self.clock.now_ns();
        let model = match self.sender() {
            Some(worker) if !changes.scene.is_empty() => {
                let (tx, rx) = oneshot::channel();
                worker.send(Command::SetParams {
                    params: Box::new(next.clone()),
                    reply: tx,
                });
                rx.await
                    .unwrap_or_else(|_| Err("the node is shutting down".to_string()))
            }
            // Unconfigured: the model is made (and judges the scene) at configure.
            _ => Ok(false),
        };
        if let Err(why) = model {
            if let Some(rec) = new_recording {
                let path = rec.path().to_path_buf();
                let _ = tokio::task::spawn_blocking(move || {
                    let _ = rec.finish();
                    let _ = std::fs::remove_file(path);
                })
                .await;
            }
            return Err(why);
        }
        if let Some(b) = changes.use_sim_time {
            self.use_sim_time = b;
            self.clock.set_sim(b);
            tracing::info!(
                "use_sim_time = {b}: the node's clock is {}",
                if b { "/clock" } else { "the system clock" }
            );
            let _ = self
                .node
                .set_parameter(USE_SIM_TIME, ros2_client::ParameterValue::Boolean(b));
        }
        for (name, _) in &changes.scene {
            if let Ok(v) = next.get(name) {
                // Mirrors the value in ros2-client's store, which publishes
                // the /parameter_events entry.
                if let Err(e) = self.node.set_parameter(name, params::to_ros(&v)) {
                    tracing::debug!("parameter event for {name}: {e}");
                }
            }
        }
        for (name, v) in &changes.scene {
            match v {
                crate::scene::ParamValue::Double(x) => {
                    tracing::info!("parameter {name} set to {x}")
                }
                other => tracing::info!("parameter {name} set to {other}"),
            }
        }
        if !changes.scene.is_empty() {
            if let Some(rec) = self.slot.current() {
                let event = ParameterEvent {
                    stamp: Time::from_nanos(changed_ns as i64),
                    node: self.node.fully_qualified_name(),
                    changed_parameters: changes
                        .scene
                        .iter()
                        .filter_map(|(name, _)| {
                            next.get(name).ok().map(|v| Parameter {
                                name: name.clone(),
                                value: MsgParameterValue::from_scene(&v),
                            })
                        })
                        .collect(),
                    ..ParameterEvent::default()
                };
                rec.record(Stream::ParameterEvents, changed_ns, event.stamp, &event);
            }
        }
        self.params = next;
        if active && record_changed {
            let old = self.slot.replace(new_recording);
            if !self.params.record.is_empty() {
                tracing::info!("recording to {}", self.params.record);
            }
            if let Some(old) = old {
                let _ = tokio::task::spawn_blocking(move || {
                    recording::finish(old, Duration::from_secs(5))
                })
                .await;
            }
        }
        Ok(())
    }

    /// `tare`: the latest piezo sample's position becomes `piezo_zero`,
    /// through [`Main::apply`] like any parameter change (validated,
    /// logged, on `/parameter_events`, visible to `get_parameters`).
    /// Refused when there is no sample yet or the latest one had no usable
    /// position.
    async fn tare(&mut self) -> TriggerResponse {
        let latest = match self.sender() {
            Some(worker) => {
                let (tx, rx) = oneshot::channel();
                worker.send(Command::LatestPosition { reply: tx });
                rx.await
                    .unwrap_or_else(|_| Err("the node is shutting down".to_string()))
            }
            None => Err(Main::unconfigured()),
        };
        let result = match latest {
            Ok(x) => {
                let changes = Changes {
                    scene: vec![(
                        "piezo_zero".to_string(),
                        crate::scene::ParamValue::Double(x),
                    )],
                    use_sim_time: None,
                };
                self.apply(changes).await.map(|()| x)
            }
            Err(why) => Err(why),
        };
        match result {
            Ok(x) => TriggerResponse {
                success: true,
                message: format!(
                    "piezo_zero = {x:e} m (the latest piezo position): it now gives zero deflection"
                ),
            },
            Err(why) => {
                let message = format!("tare refused: {why}");
                tracing::warn!("{message}");
                TriggerResponse {
                    success: false,
                    message,
                }
            }
        }
    }

    /// `SetParameters`: each parameter is judged on its own, in order, on top
    /// of the ones accepted before it (as rclcpp does); the accepted ones are
    /// then applied together, so that the model is rebuilt once. Should the
    /// model refuse them together, they are applied one at a time instead.
    async fn set_parameters(
        &mut self,
        req: rcl::SetParametersRequest,
    ) -> Vec<raw::SetParametersResult> {
        let requested: Vec<ros2_client::Parameter> = req
            .parameter
            .into_iter()
            .map(ros2_client::Parameter::from)
            .collect();
        let mut results: Vec<Option<Result<(), String>>> = vec![None; requested.len()];
        let mut accepted = Changes::default();
        let mut candidate = self.params.clone();
        for (i, p) in requested.iter().enumerate() {
            let judged = params::changes(&[(p.name.clone(), p.value.clone())])
                .and_then(|c| params::candidate(&candidate, &c).map(|next| (c, next)));
            match judged {
                Ok((c, next)) => {
                    candidate = next;
                    accepted.scene.extend(c.scene);
                    if c.use_sim_time.is_some() {
                        accepted.use_sim_time = c.use_sim_time;
                    }
                }
                Err(why) => results[i] = Some(Err(why)),
            }
        }
        if self.apply(accepted).await.is_err() {
            for (i, p) in requested.iter().enumerate() {
                if results[i].is_none() {
                    let c = params::changes(&[(p.name.clone(), p.value.clone())]);
                    results[i] = Some(match c {
                        Ok(c) => self.apply(c).await,
                        Err(e) => Err(e),
                    });
                }
            }
        }
        requested
            .iter()
            .zip(results)
            .map(|(p, r)| {
                let r = r.unwrap_or(Ok(()));
                if let Err(why) = &r {
                    tracing::warn!("parameter {} refused: {why}", p.name);
                }
                r.into()
            })
            .collect()
    }

    async fn set_parameters_atomically(
        &mut self,
        req: rcl::SetParametersRequest,
    ) -> raw::SetParametersResult {
        let requested: Vec<(String, ros2_client::ParameterValue)> = req
            .parameter
            .into_iter()
            .map(|p| {
                let p = ros2_client::Parameter::from(p);
                (p.name, p.value)
            })
            .collect();
        let r = match params::changes(&requested) {
            Ok(c) => self.apply(c).await,
            Err(e) => Err(e),
        };
        if let Err(why) = &r {
            tracing::warn!("parameters refused: {why}");
        }
        r.into()
    }

    // ------------------------------------------------------------ lifecycle

    /// Runs the transition `asked` (`~/change_state`, autostart, shutdown
    /// on a signal) to its end, publishing a transition event per edge.
    /// Ok(()) when it reached its goal, else why not.
    async fn change_state(&mut self, asked: &Transition) -> Result<(), String> {
        let begun = self.lifecycle.begin(asked)?;
        self.publish_edge(&begun.edge);
        let (outcome, why) = match begun.step {
            Step::Configure => self.on_configure().await,
            Step::Activate => self.on_activate().await,
            Step::Deactivate => self.on_deactivate().await,
            Step::Cleanup => self.on_cleanup().await,
            Step::Shutdown => self.on_shutdown().await,
        };
        // The error path cleans up and lands unconfigured, as rclcpp's
        // default on_error does.
        let on_error = if outcome == Outcome::Error {
            self.on_shutdown().await.0
        } else {
            Outcome::Success
        };
        let edges = self.lifecycle.complete(&begun, outcome, on_error);
        for e in &edges {
            self.publish_edge(e);
        }
        let label = lifecycle::state_label(self.lifecycle.state().id());
        match why {
            None => {
                tracing::info!("lifecycle: {} -> {label}", begun.edge.transition.label);
                Ok(())
            }
            Some(why) => {
                let why = format!(
                    "lifecycle: {} failed, the node is {label}: {why}",
                    begun.edge.transition.label
                );
                tracing::warn!("{why}");
                self.report_failure(&why);
                Err(why)
            }
        }
    }

    fn publish_edge(&self, e: &lifecycle::Edge) {
        let msg = TransitionEvent {
            timestamp: self.clock.now_ns(),
            transition: e.transition.clone(),
            start_state: e.start_state.clone(),
            goal_state: e.goal_state.clone(),
        };
        if let Err(err) = self.transition_events.publish(msg) {
            tracing::warn!("publishing the transition event failed: {err:?}");
        }
    }

    /// A failed transition on `/diagnostics` (an unconfigured node has no
    /// worker to report it at 1 Hz).
    fn report_failure(&self, why: &str) {
        let named = &self.params.hardware_id;
        let status = crate::ros::msgs::DiagnosticStatus {
            level: crate::ros::msgs::DiagnosticStatus::ERROR,
            name: format!("{}: force estimation", self.parts.node_name),
            message: why.to_string(),
            hardware_id: if named.is_empty() {
                self.parts.node_fqn.clone()
            } else {
                named.clone()
            },
            values: vec![crate::ros::msgs::KeyValue::new(
                "lifecycle_state",
                lifecycle::state_label(self.lifecycle.state().id()),
            )],
        };
        let msg = DiagnosticArray {
            header: crate::ros::msgs::Header::new(self.clock.now(), ""),
            status: vec![status],
        };
        let _ = self.parts.samples.diagnostics.publish(msg);
    }

    /// Reads the parameters into a model and starts the sample worker.
    async fn on_configure(&mut self) -> (Outcome, Option<String>) {
        let pipeline = match self.first_pipeline.take() {
            Some(p) => Ok(p),
            None => Pipeline::new(&self.params),
        };
        let pipeline = match pipeline {
            Ok(p) => p,
            Err(e) => {
                return (
                    Outcome::Failure,
                    Some(format!("the model refused the parameters: {e}")),
                )
            }
        };
        let parts = &self.parts;
        match Worker::start(WorkerSetup {
            pipeline,
            samples: parts.samples.clone(),
            stiffness: DdsStiffness(parts.stiffness.clone()),
            recording: self.slot.clone(),
            node_name: parts.node_name.clone(),
            node_fqn: parts.node_fqn.clone(),
            diagnostics_period: Duration::from_secs(1),
            problems: parts.problems.clone(),
            clock: self.clock.clone(),
        }) {
            Ok(w) => {
                self.gate.set_worker(Some(w.sender()));
                self.worker = Some(w);
                (Outcome::Success, None)
            }
            Err(e) => (
                Outcome::Error,
                Some(format!("cannot start the worker threads: {e}")),
            ),
        }
    }

    /// Starts the recording (if `record` names one) and lets piezo samples
    /// through.
    async fn on_activate(&mut self) -> (Outcome, Option<String>) {
        if !self.params.record.is_empty() {
            match start_recording(&self.params.record, self.topics, &self.params) {
                Ok(rec) => {
                    tracing::info!("recording to {}", rec.path().display());
                    self.slot.replace(Some(rec));
                }
                Err(why) => return (Outcome::Failure, Some(why)),
            }
        }
        self.gate.set_active(true);
        (Outcome::Success, None)
    }

    /// Stops the per-sample outputs: no piezo sample passes any more, those
    /// queued are answered (and recorded), then the recording is finished.
    async fn on_deactivate(&mut self) -> (Outcome, Option<String>) {
        self.gate.set_active(false);
        if let Some(w) = self.sender() {
            let (tx, rx) = oneshot::channel();
            w.send(Command::LatestPosition { reply: tx });
            let _ = rx.await;
        }
        if let Some(rec) = self.slot.replace(None) {
            let _ =
                tokio::task::spawn_blocking(move || recording::finish(rec, Duration::from_secs(5)))
                    .await;
        }
        (Outcome::Success, None)
    }

    /// Stops the sample worker and drops the model.
    async fn on_cleanup(&mut self) -> (Outcome, Option<String>) {
        self.gate.set_worker(None);
        if let Some(w) = self.worker.take() {
            let _ = tokio::task::spawn_blocking(move || w.shutdown()).await;
        }
        (Outcome::Success, None)
    }

    /// From any state: deactivate and clean up as far as needed.
    async fn on_shutdown(&mut self) -> (Outcome, Option<String>) {
        if self.gate.active() || self.slot.current().is_some() {
            self.on_deactivate().await;
        }
        self.on_cleanup().await;
        (Outcome::Success, None)
    }
}

fn server<Req, Resp>(
    node: &mut ros2_client::Node,
    mapping: ServiceMapping,
    name: &str,
    pkg: &str,
    ty: &str,
) -> Result<Server<Req, Resp>, NodeError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let q = service_qos();
    node.create_server::<Req, Resp>(
        mapping,
        &topic_name(name)?,
        &ServiceTypeName::new(pkg, ty),
        q.clone(),
        q,
    )
    .map_err(dds)
}

/// One of the node's parameter services ([`params::ParamService`]).
fn param_server<Req, Resp>(
    node: &mut ros2_client::Node,
    mapping: ServiceMapping,
    fqn: &str,
    service: params::ParamService,
) -> Result<Server<Req, Resp>, NodeError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    server(
        node,
        mapping,
        &service.of(fqn),
        params::RCL_INTERFACES,
        service.type_name,
    )
}

fn transition(id: u8) -> Transition {
    Transition {
        id,
        label: String::new(),
    }
}

/// Runs the node until SIGINT or SIGTERM. `pipeline` is the model built
/// from `config.params` before start (autostart: a bad scene is refused
/// before any DDS is opened); without it the first configure builds it.
pub async fn run(config: NodeConfig, pipeline: Option<Pipeline>) -> Result<(), NodeError> {
    let NodeConfig {
        names,
        env,
        params,
        use_sim_time,
        autostart,
        topics,
        service,
        tare: tare_name,
        security,
    } = config;
    let mut sigint =
        signal(SignalKind::interrupt()).map_err(|e| NodeError::Setup(e.to_string()))?;
    let mut sigterm =
        signal(SignalKind::terminate()).map_err(|e| NodeError::Setup(e.to_string()))?;
    let clock = NodeClock::new(use_sim_time);

    // ---------------------------------------------------------------- DDS
    // Context::new() would ignore ROS_DOMAIN_ID: build the participant here.
    let participant = security::participant_builder(&env, &security)
        .build()
        .map_err(dds)?;
    let context = Context::from_domain_participant(participant).map_err(dds)?;

    let mut options = NodeOptions::new()
        .start_parameter_services(false)
        .declare_parameter(
            USE_SIM_TIME,
            ros2_client::ParameterValue::Boolean(use_sim_time),
        )
        .declare_parameter(AUTOSTART, ros2_client::ParameterValue::Boolean(autostart));
    for (name, value) in params::declared_values(&params) {
        options = options.declare_parameter(name, value);
    }
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| NodeError::Setup(e.to_string()))?;
    // No ros2-client Spinner: this node serves its parameter services
    // itself and waits for no match, and the Spinner's `spin()` would open
    // a `/clock` reader typed builtin_interfaces/msg/Time, which no ROS 2
    // clock publisher matches and which the graph shows as a second type
    // on /clock. The node's own reader below has the right type.
    let mut node = context.new_node(node_name, options).map_err(dds)?;

    let input = input_qos_profile(params.input_qos);
    let output = qos(OUTPUT_DEPTH as usize, WhenFull::Fail, Durability::Volatile);
    let latched = qos(1, WhenFull::DEFAULT, Durability::TransientLocal);
    let diag = qos(
        DIAGNOSTICS_DEPTH as usize,
        WhenFull::Fail,
        Durability::Volatile,
    );

    fn topic<M: RosMessage>(
        node: &ros2_client::Node,
        name: &str,
        q: &QosProfile,
    ) -> Result<rustdds::Topic, NodeError> {
        let t: MessageTypeName = M::message_type_name();
        node.create_topic(&topic_name(name)?, t, q).map_err(dds)
    }
    let t = topic::<JointState>(&node, &topics.piezo, &input)?;
    let mut input_topics = vec![(rustdds::TopicDescription::name(&t), topics.piezo.clone())];
    let sub_piezo = node
        .create_subscription::<JointState>(&t, Some(input.clone()))
        .map_err(dds)?;
    let t = topic::<FluidPressure>(&node, &topics.pressure, &input)?;
    input_topics.push((rustdds::TopicDescription::name(&t), topics.pressure.clone()));
    let sub_pressure = node
        .create_subscription::<FluidPressure>(&t, Some(input.clone()))
        .map_err(dds)?;
    // rclcpp's ClockQoS: best effort, volatile, keep last 1.
    let clock_qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 });
    let t = topic::<Clock>(&node, "/clock", &clock_qos)?;
    let sub_clock = node
        .create_subscription::<Clock>(&t, Some(clock_qos.clone()))
        .map_err(dds)?;
    let t = topic::<ForceEstimate>(&node, &topics.estimate, &output)?;
    let pub_estimate = node
        .create_publisher::<ForceEstimate>(&t, Some(output.clone()))
        .map_err(dds)?;
    let t = topic::<WrenchStamped>(&node, &topics.wrench, &output)?;
    let pub_wrench = node
        .create_publisher::<WrenchStamped>(&t, Some(output.clone()))
        .map_err(dds)?;
    let t = topic::<Stiffness>(&node, &topics.stiffness, &latched)?;
    let pub_stiffness = node
        .create_publisher::<Stiffness>(&t, Some(latched.clone()))
        .map_err(dds)?;
    let t = topic::<DiagnosticArray>(&node, &topics.diagnostics, &diag)?;
    let pub_diagnostics = node
        .create_publisher::<DiagnosticArray>(&t, Some(diag.clone()))
        .map_err(dds)?;
    // Transient local: a subscriber that joins late (a dashboard, or one
    // whose match with this writer is still under way) gets the recent ones.
    let events_qos = qos(
        EVENTS_DEPTH as usize,
        WhenFull::Fail,
        Durability::TransientLocal,
    );
    let t = topic::<ContactEvent>(&node, &topics.events, &events_qos)?;
    let pub_events = node
        .create_publisher::<ContactEvent>(&t, Some(events_qos.clone()))
        .map_err(dds)?;
    let fqn = names.fully_qualified();
    let svc = |s: &str| format!("{fqn}/{s}");
    // rcl_lifecycle's transition event publisher: reliable, volatile, keep last 10.
    let transition_qos = qos(10, WhenFull::DEFAULT, Durability::Volatile);
    let t = topic::<TransitionEvent>(&node, &svc("transition_event"), &transition_qos)?;
    let pub_transitions = node
        .create_publisher::<TransitionEvent>(&t, Some(transition_qos.clone()))
        .map_err(dds)?;

    let sm = service_mapping(env.mapping);
    let recompute: Server<RecomputeStiffnessRequest, RecomputeStiffnessResponse> = {
        let q = service_qos();
        node.create_server(
            sm,
            &topic_name(&service)?,
            &RecomputeStiffness::service_type_name(),
            q.clone(),
            q,
        )
        .map_err(dds)?
    };
    let tare: Server<TriggerRequest, TriggerResponse> =
        server(&mut node, sm, &tare_name, "std_srvs", "Trigger")?;
    let get_params: Server<rcl::GetParametersRequest, rcl::GetParametersResponse> =
        param_server(&mut node, sm, &fqn, params::GET_PARAMETERS)?;
    let get_types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse> =
        param_server(&mut node, sm, &fqn, params::GET_PARAMETER_TYPES)?;
    let set_params: Server<rcl::SetParametersRequest, rcl::SetParametersResponse> =
        param_server(&mut node, sm, &fqn, params::SET_PARAMETERS)?;
    let set_atomic: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse> =
        param_server(&mut node, sm, &fqn, params::SET_PARAMETERS_ATOMICALLY)?;
    let list_params: Server<rcl::ListParametersRequest, rcl::ListParametersResponse> =
        param_server(&mut node, sm, &fqn, params::LIST_PARAMETERS)?;
    let describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse> =
        param_server(&mut node, sm, &fqn, params::DESCRIBE_PARAMETERS)?;
    let lc_pkg = "lifecycle_msgs";
    let change_state: Server<ChangeStateRequest, ChangeStateResponse> =
        server(&mut node, sm, &svc("change_state"), lc_pkg, "ChangeState")?;
    let get_state: Server<EmptyRequest, GetStateResponse> =
        server(&mut node, sm, &svc("get_state"), lc_pkg, "GetState")?;
    let get_states: Server<EmptyRequest, GetAvailableStatesResponse> = server(
        &mut node,
        sm,
        &svc("get_available_states"),
        lc_pkg,
        "GetAvailableStates",
    )?;
    let get_transitions: Server<EmptyRequest, GetAvailableTransitionsResponse> = server(
        &mut node,
        sm,
        &svc("get_available_transitions"),
        lc_pkg,
        "GetAvailableTransitions",
    )?;
    let get_graph: Server<EmptyRequest, GetAvailableTransitionsResponse> = server(
        &mut node,
        sm,
        &svc("get_transition_graph"),
        lc_pkg,
        "GetAvailableTransitions",
    )?;

    // ---------------------------------------------------------------- tasks
    let slot = RecordingSlot::default();
    let problems = ProblemSlot::default();
    let gate = Gate::default();

    let piezo_task = spawn_reader(
        sub_piezo,
        "piezo/position",
        Stream::Piezo,
        Inputs {
            recording: slot.clone(),
            gate: gate.clone(),
            clock: clock.clone(),
        },
        true,
        |msg: &JointState| msg.header.stamp,
        |msg, received_ns, taken_ns| Command::Piezo {
            msg,
            received_ns,
            taken_ns,
        },
    );
    let pressure_task = spawn_reader(
        sub_pressure,
        "pipette/pressure",
        Stream::Pressure,
        Inputs {
            recording: slot.clone(),
            gate: gate.clone(),
            clock: clock.clone(),
        },
        false,
        |msg: &FluidPressure| msg.header.stamp,
        |msg, received_ns, _| Command::Pressure { msg, received_ns },
    );
    let clock_task = spawn_clock_reader(sub_clock, clock.clone(), gate.clone());

    tracing::info!(
        "node {fqn} on domain {} ({}, {:?} service mapping, discovery {:?}); \
         {}; inputs {} and {}, outputs {}, {}, {}, {}, {}; services {service}, {tare_name}; \
         clock {}",
        env.domain_id,
        env.rmw,
        sm,
        env.discovery,
        security::describe(&security),
        topics.piezo,
        topics.pressure,
        topics.estimate,
        topics.wrench,
        topics.stiffness,
        topics.diagnostics,
        topics.events,
        if use_sim_time {
            "/clock (use_sim_time)"
        } else {
            "system"
        },
    );

    // ---------------------------------------------------------------- requests
    let mut main = Main {
        node: &node,
        params,
        use_sim_time,
        autostart,
        clock: clock.clone(),
        lifecycle: Lifecycle::default(),
        worker: None,
        first_pipeline: pipeline,
        parts: WorkerParts {
            samples: DdsSamples {
                estimate: Arc::new(pub_estimate),
                wrench: Arc::new(pub_wrench),
                diagnostics: Arc::new(pub_diagnostics),
                events: Arc::new(pub_events),
            },
            stiffness: Arc::new(pub_stiffness),
            node_name: names.node.clone(),
            node_fqn: fqn.clone(),
            problems: problems.clone(),
        },
        gate: gate.clone(),
        slot: slot.clone(),
        topics: &topics,
        transition_events: pub_transitions,
    };
    if autostart {
        for id in [
            Transition::TRANSITION_CONFIGURE,
            Transition::TRANSITION_ACTIVATE,
        ] {
            if let Err(why) = main.change_state(&transition(id)).await {
                return Err(NodeError::Usage(why));
            }
        }
    } else {
        tracing::info!("autostart false: unconfigured, waiting for ~/change_state");
    }
    eprintln!("{READY_LINE}");
    {
        let mut s_recompute = std::pin::pin!(recompute.receive_request_stream());
        let mut s_tare = std::pin::pin!(tare.receive_request_stream());
        let mut s_get = std::pin::pin!(get_params.receive_request_stream());
        let mut s_types = std::pin::pin!(get_types.receive_request_stream());
        let mut s_set = std::pin::pin!(set_params.receive_request_stream());
        let mut s_atomic = std::pin::pin!(set_atomic.receive_request_stream());
        let mut s_list = std::pin::pin!(list_params.receive_request_stream());
        let mut s_describe = std::pin::pin!(describe.receive_request_stream());
        let mut s_change = std::pin::pin!(change_state.receive_request_stream());
        let mut s_state = std::pin::pin!(get_state.receive_request_stream());
        let mut s_states = std::pin::pin!(get_states.receive_request_stream());
        let mut s_transitions = std::pin::pin!(get_transitions.receive_request_stream());
        let mut s_graph = std::pin::pin!(get_graph.receive_request_stream());
        let mut pending: FuturesUnordered<Pending> = FuturesUnordered::new();
        let participant = context.domain_participant();
        let input_qos = main.params.input_qos;
        let mut qos_check = tokio::time::interval(Duration::from_secs(1));
        qos_check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let why = loop {
            tokio::select! {
                _ = sigint.recv() => break "SIGINT",
                _ = sigterm.recv() => break "SIGTERM",
                _ = qos_check.tick() => {
                    let found = input_qos_problems(&participant, &input_topics, &input, input_qos);
                    if problems.set(found.clone()) {
                        match found {
                            Some(p) => tracing::warn!("{p}"),
                            None => tracing::info!("inputs: no QoS mismatch any more"),
                        }
                    }
                },
                Some(r) = s_recompute.next() => match r {
                    Ok((id, req)) => match main.sender() {
                        Some(worker) => {
                            let (tx, rx) = oneshot::channel();
                            worker.send(Command::Stiffness { pressure: req.pressure, reply: tx });
                            pending.push(Box::pin(async move {
                                (id, rx.await.unwrap_or_else(|_| Err("the node is shutting down".into())))
                            }));
                        }
                        None => pending.push(Box::pin(async move { (id, Err(Main::unconfigured())) })),
                    },
                    Err(e) => tracing::warn!("recompute_stiffness: bad request: {e:?}"),
                },
                Some((id, result)) = pending.next(), if !pending.is_empty() => {
                    let resp = match result {
                        Ok(s) => RecomputeStiffnessResponse::from_stiffness(
                            &s,
                            format!(
                                "dp = {} Pa: k_eq29 = {:.6e} N/m, linear range {:.3e} m",
                                s.pressure, s.k_eq29, s.linear_range
                            ),
                        ),
                        Err(why) => {
                            tracing::warn!("recompute_stiffness: {why}");
                            RecomputeStiffnessResponse::failure(why)
                        }
                    };
                    if let Err(e) = recompute.async_send_response(id, resp).await {
                        tracing::warn!("recompute_stiffness: sending the response: {e:?}");
                    }
                }
                Some(r) = s_tare.next() => if let Ok((id, _)) = r {
                    let resp = main.tare().await;
                    if let Err(e) = tare.async_send_response(id, resp).await {
                        tracing::warn!("tare: sending the response: {e:?}");
                    }
                },
                Some(r) = s_get.next() => if let Ok((id, req)) = r {
                    let values = main.view().get(&req.names);
                    let _ = get_params.async_send_response(id, rcl::GetParametersResponse { values }).await;
                },
                Some(r) = s_types.next() => if let Ok((id, req)) = r {
                    let values = main.view().types(&req.names);
                    let _ = get_types.async_send_response(id, rcl::GetParameterTypesResponse { values }).await;
                },
                Some(r) = s_list.next() => if let Ok((id, req)) = r {
                    let result = main.view().list(&req.prefixes, req.depth);
                    let _ = list_params.async_send_response(id, rcl::ListParametersResponse { result }).await;
                },
                Some(r) = s_describe.next() => if let Ok((id, req)) = r {
                    let values = main.view().describe(&req.names);
                    let _ = describe.async_send_response(id, rcl::DescribeParametersResponse { values }).await;
                },
                Some(r) = s_set.next() => if let Ok((id, req)) = r {
                    let results = main.set_parameters(req).await;
                    let _ = set_params.async_send_response(id, rcl::SetParametersResponse { results }).await;
                },
                Some(r) = s_atomic.next() => if let Ok((id, req)) = r {
                    let result = main.set_parameters_atomically(req).await;
                    let _ = set_atomic.async_send_response(id, rcl::SetParametersAtomicallyResponse { result }).await;
                },
                Some(r) = s_change.next() => if let Ok((id, req)) = r {
                    let success = main.change_state(&req.transition).await.is_ok();
                    let _ = change_state.async_send_response(id, ChangeStateResponse { success }).await;
                },
                Some(r) = s_state.next() => if let Ok((id, _)) = r {
                    let current_state = main.lifecycle.state().msg();
                    let _ = get_state.async_send_response(id, GetStateResponse { current_state }).await;
                },
                Some(r) = s_states.next() => if let Ok((id, _)) = r {
                    let available_states = Lifecycle::available_states();
                    let _ = get_states.async_send_response(id, GetAvailableStatesResponse { available_states }).await;
                },
                Some(r) = s_transitions.next() => if let Ok((id, _)) = r {
                    let available_transitions = main.lifecycle.available_transitions();
                    let _ = get_transitions
                        .async_send_response(id, GetAvailableTransitionsResponse { available_transitions })
                        .await;
                },
                Some(r) = s_graph.next() => if let Ok((id, _)) = r {
                    let available_transitions = Lifecycle::transition_graph();
                    let _ = get_graph
                        .async_send_response(id, GetAvailableTransitionsResponse { available_transitions })
                        .await;
                },
            }
        };
        tracing::info!("{why}: shutting down");
    }

    // ---------------------------------------------------------------- shutdown
    // A second signal while shutting down (GNU timeout and `ros2 launch`
    // with a terminal's Ctrl-C send two within a millisecond) is the same
    // request: the recording is finished first, then the node exits at once.
    let (files_done, mut files_done_rx) = tokio::sync::watch::channel(false);
    tokio::spawn(async move {
        tokio::select! {
            _ = sigint.recv() => {},
            _ = sigterm.recv() => {},
        }
        if !*files_done_rx.borrow() {
            eprintln!(
                "bfp_force_node: second signal: finishing the recording first (at most {} s)",
                SECOND_SIGNAL_PATIENCE.as_secs()
            );
            let _ =
                tokio::time::timeout(SECOND_SIGNAL_PATIENCE, files_done_rx.wait_for(|done| *done))
                    .await;
        }
        eprintln!("bfp_force_node: second signal, exiting without a clean shutdown");
        std::process::exit(130);
    });
    piezo_task.abort();
    pressure_task.abort();
    clock_task.abort();
    let _ = piezo_task.await;
    let _ = pressure_task.await;
    let _ = clock_task.await;
    // Deactivate (the queued samples answered and recorded, the recording
    // finished) and clean up, without transition events: the node is going.
    main.on_shutdown().await;
    let _ = files_done.send(true);
    drop(main);
    drop((
        recompute,
        tare,
        get_params,
        get_types,
        set_params,
        set_atomic,
        list_params,
        describe,
    ));
    drop((
        change_state,
        get_state,
        get_states,
        get_transitions,
        get_graph,
    ));
    drop(node);
    // Dropping the node publishes the participant's ros_discovery_info
    // without it (reliable); a process that ends at once can take that
    // sample with it, and the node then stays in other participants' graph
    // until its lease ends (seen 1 run in 3 of a SIGTERM test). A moment
    // for the delivery and a repair (Fast DDS heartbeats every 100 ms with
    // scripts/fastdds-profile.xml); the ros2-client Spinner's stop gave this
    // time before, by chance.
    tokio::time::sleep(GRAPH_LEAVE_GRACE).await;
    drop(context);
    tracing::info!("stopped");
    Ok(())
}

/// How long the node waits between leaving the graph and closing DDS.
const GRAPH_LEAVE_GRACE: Duration = Duration::from_millis(300);

/// How long a second signal waits for the recording to be finished.
const SECOND_SIGNAL_PATIENCE: Duration = Duration::from_secs(10);

/// What an input reader task needs besides its subscription.
struct Inputs {
    recording: RecordingSlot,
    gate: Gate,
    clock: NodeClock,
}

/// An input's reader task: stamp the receipt time, record the message, hand
/// it to the worker; never waits on model work. Unreadable messages are
/// counted and logged (at 1, 2, 4, ... of them), not fatal. `per_sample`
/// inputs (the piezo) pass only while the node is active; the pressure
/// passes whenever it is configured (the model follows it, so that
/// `stiffness` is right when it is activated).
fn spawn_reader<M>(
    sub: ros2_client::Subscription<M>,
    label: &'static str,
    stream: Stream,
    inputs: Inputs,
    per_sample: bool,
    stamp: fn(&M) -> crate::ros::msgs::Time,
    command: fn(M, u64, u64) -> Command,
) -> tokio::task::JoinHandle<()>
where
    M: RosMessage + serde::Serialize + serde::de::DeserializeOwned + 'static,
{
    tokio::spawn(async move {
        let mut messages = std::pin::pin!(sub.async_stream());
        let mut errors = 0u64;
        let mut cache = CachedWorker::default();
        while let Some(r) = messages.next().await {
            match r {
                Ok((msg, _)) => {
                    let taken_ns = hops::mono_ns();
                    let received_ns = now_ns();
                    if per_sample && !inputs.gate.active() {
                        continue;
                    }
                    let Some(worker) = inputs.gate.worker(&mut cache) else {
                        continue;
                    };
                    if let Some(rec) = inputs.recording.current() {
                        let log_ns = if inputs.clock.is_sim() {
                            inputs.clock.now_ns()
                        } else {
                            received_ns
                        };
                        rec.record(stream, log_ns, stamp(&msg), &msg);
                    }
                    worker.send(command(msg, received_ns, taken_ns));
                }
                Err(e) => {
                    errors += 1;
                    if errors.is_power_of_two() {
                        tracing::warn!("{label}: unreadable message ({errors} so far): {e:?}");
                    }
                }
            }
        }
    })
}

/// The `/clock` reader: the node's clock follows it (used under sim time),
/// and under sim time the worker hears each one in order with the samples.
fn spawn_clock_reader(
    sub: ros2_client::Subscription<Clock>,
    clock: NodeClock,
    gate: Gate,
) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut messages = std::pin::pin!(sub.async_stream());
        let mut cache = CachedWorker::default();
        while let Some(r) = messages.next().await {
            match r {
                Ok((msg, _)) => {
                    let observed = clock.observe(msg.clock);
                    if observed == Observed::First && clock.is_sim() {
                        tracing::info!("/clock: first time {:.3} s", msg.clock.to_secs_f64());
                    }
                    if clock.is_sim() {
                        if let Some(w) = gate.worker(&mut cache) {
                            w.send(Command::Clock {
                                observed,
                                ns: msg.clock.to_nanos(),
                            });
                        }
                    }
                }
                Err(e) => tracing::debug!("/clock: unreadable message: {e:?}"),
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shutdown_reaches(w: &WorkerSender, rx: &std::sync::mpsc::Receiver<Command>) -> bool {
        w.send(Command::Shutdown) && matches!(rx.try_recv(), Ok(Command::Shutdown))
    }

    #[test]
    fn a_reader_follows_the_gates_worker_through_its_cache() {
        let gate = Gate::default();
        let mut cache = CachedWorker::default();
        assert!(gate.worker(&mut cache).is_none());
        let (a, rx_a) = WorkerSender::detached();
        gate.set_worker(Some(a));
        assert!(shutdown_reaches(gate.worker(&mut cache).unwrap(), &rx_a));
        // Cached: the same sender again, without a new generation.
        let generation = cache.generation;
        assert!(shutdown_reaches(gate.worker(&mut cache).unwrap(), &rx_a));
        assert_eq!(cache.generation, generation);
        // A cleanup: the reader sees no worker at its next message.
        gate.set_worker(None);
        assert!(gate.worker(&mut cache).is_none());
        // A new configure: the new worker, not the old one.
        let (b, rx_b) = WorkerSender::detached();
        gate.set_worker(Some(b));
        assert!(shutdown_reaches(gate.worker(&mut cache).unwrap(), &rx_b));
        assert!(rx_a.try_recv().is_err());
        // A second reader's cache is its own.
        let mut other = CachedWorker::default();
        assert!(shutdown_reaches(gate.worker(&mut other).unwrap(), &rx_b));
    }
}
