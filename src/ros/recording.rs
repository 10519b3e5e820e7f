//! The node side of recording (issue 5): every input as received and every
//! output as published, into one [`Recorder`] (rosbag2-layout MCAP), with the
//! scene stored once as metadata, and every accepted parameter change as a
//! `/parameter_events` message (so that `bfp analyze` follows a `tare`).
//!
//! Times: log time = when the node received (inputs) or published (outputs)
//! the message, ns since the Unix epoch; publish time = the message's header
//! stamp (0 for a stamp before the epoch). Inputs are re-serialised from the
//! decoded message (exact CDR, no trailing bytes). Writing never blocks the
//! caller: a full queue drops the message and counts it
//! ([`NodeRecording::dropped`]), which the node reports on `/diagnostics`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::record::{
    ChannelId, OfferedQos, RecordError, RecordSummary, Recorder, RecorderOptions, SCENE_FQN_KEY,
    SCENE_METADATA, SCENE_PARAMS_KEY,
};
use crate::ros::msgs::{
    ContactEvent, DiagnosticArray, FluidPressure, ForceEstimate, JointState, ParameterEvent,
    RosMessage, Stiffness, Time, WrenchStamped,
};
use crate::scene::{InputQos, Params};

/// The node key the stored scene is written under (the CLI reads the first
/// entry whatever its key; the node would read `bfp_force_node` back).
pub const SCENE_NODE_KEY: &str = "bfp_force_node";

/// Fully qualified names of the node's topics, and the QoS each was offered with.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicNames {
    pub piezo: String,
    pub pressure: String,
    pub estimate: String,
    pub wrench: String,
    pub stiffness: String,
    pub diagnostics: String,
    /// `/parameter_events` (where ROS 2 nodes announce parameter changes).
    pub parameter_events: String,
    /// The node's fully qualified name (stored with the scene).
    pub node: String,
    /// `contact_events`.
    pub events: String,
}

/// QoS of the input subscriptions with `input_qos: reliable` (reliable,
/// volatile, keep last).
pub const INPUT_DEPTH: u32 = 1000;
/// QoS of the input subscriptions with `input_qos: sensor_data` (best
/// effort, volatile, keep last; rclcpp's SensorDataQoS).
pub const SENSOR_DATA_DEPTH: u32 = 5;
/// QoS of the per-sample outputs (reliable, volatile, keep last).
pub const OUTPUT_DEPTH: u32 = 1000;
/// QoS of `/diagnostics` (reliable, volatile, keep last).
pub const DIAGNOSTICS_DEPTH: u32 = 10;
/// QoS of `/parameter_events` (rclcpp's ParameterEventsQoS: reliable, keep last 1000).
pub const PARAMETER_EVENTS_DEPTH: u32 = 1000;
/// QoS of `contact_events` (reliable, transient local, keep last).
pub const EVENTS_DEPTH: u32 = 100;

/// One open recording of the node.
pub struct NodeRecording {
    recorder: Recorder,
    piezo: ChannelId,
    pressure: ChannelId,
    estimate: ChannelId,
    wrench: ChannelId,
    stiffness: ChannelId,
    diagnostics: ChannelId,
    parameter_events: ChannelId,
    events: ChannelId,
    /// Messages that could not be serialised (never expected).
    failed: AtomicU64,
}

/// What gets recorded, by kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    Piezo,
    Pressure,
    Estimate,
    Wrench,
    Stiffness,
    Diagnostics,
    ParameterEvents,
    Events,
}

impl NodeRecording {
    /// Creates `path` (truncating it), registers the seven topics and stores
    /// the scene (`params` as a params YAML, under [`SCENE_NODE_KEY`]).
    pub fn start(path: &Path, topics: &TopicNames, params: &Params) -> Result<Self, RecordError> {
        let mut recorder = Recorder::create(path, RecorderOptions::default())?;
        let reliable = |depth| OfferedQos::Reliable { depth };
        let input = match params.input_qos {
            InputQos::Reliable => reliable(INPUT_DEPTH),
            InputQos::SensorData => OfferedQos::BestEffort {
                depth: SENSOR_DATA_DEPTH,
            },
        };
        let piezo = recorder.add_topic::<JointState>(&topics.piezo, input)?;
        let pressure = recorder.add_topic::<FluidPressure>(&topics.pressure, input)?;
        let estimate =
            recorder.add_topic::<ForceEstimate>(&topics.estimate, reliable(OUTPUT_DEPTH))?;
        let wrench = recorder.add_topic::<WrenchStamped>(&topics.wrench, reliable(OUTPUT_DEPTH))?;
        let stiffness = recorder
            .add_topic::<Stiffness>(&topics.stiffness, OfferedQos::TransientLocal { depth: 1 })?;
        let diagnostics = recorder
            .add_topic::<DiagnosticArray>(&topics.diagnostics, reliable(DIAGNOSTICS_DEPTH))?;
        let parameter_events = recorder.add_topic::<ParameterEvent>(
            &topics.parameter_events,
            reliable(PARAMETER_EVENTS_DEPTH),
        )?;
        let events = recorder.add_topic::<ContactEvent>(
            &topics.events,
            OfferedQos::TransientLocal {
                depth: EVENTS_DEPTH,
            },
        )?;
        recorder.metadata(
            SCENE_METADATA,
            BTreeMap::from([
                (SCENE_PARAMS_KEY.to_string(), params.to_yaml(SCENE_NODE_KEY)),
                (SCENE_FQN_KEY.to_string(), topics.node.clone()),
            ]),
        )?;
        Ok(NodeRecording {
            recorder,
            piezo,
            pressure,
            estimate,
            wrench,
            stiffness,
            diagnostics,
            parameter_events,
            events,
            failed: AtomicU64::new(0),
        })
    }

    pub fn path(&self) -> &Path {
        self.recorder.path()
    }

    /// Queues one message of `stream`; `log_time_ns` is the receipt or
    /// publish time, the publish time is the header stamp.
    pub fn record<M: RosMessage + serde::Serialize>(
        &self,
        stream: Stream,
        log_time_ns: u64,
        stamp: Time,
        msg: &M,
    ) {
        let channel = match stream {
            Stream::Piezo => self.piezo,
            Stream::Pressure => self.pressure,
            Stream::Estimate => self.estimate,
            Stream::Wrench => self.wrench,
            Stream::Stiffness => self.stiffness,
            Stream::Diagnostics => self.diagnostics,
            Stream::ParameterEvents => self.parameter_events,
            Stream::Events => self.events,
        };
        let publish_time = u64::try_from(stamp.to_nanos()).unwrap_or(0);
        if let Err(e) = self
            .recorder
            .record(channel, log_time_ns, publish_time, msg)
        {
            if self.failed.fetch_add(1, Ordering::Relaxed) == 0 {
                tracing::error!("recording {}: {e}", self.path().display());
            }
        }
    }

    /// Messages dropped because the writer's queue was full (plus any that
    /// could not be serialised).
    pub fn dropped(&self) -> u64 {
        self.recorder.dropped() + self.failed.load(Ordering::Relaxed)
    }

    /// Messages queued for writing.
    pub fn accepted(&self) -> u64 {
        self.recorder.accepted()
    }

    /// Writes what is queued, the summary section and the footer.
    pub fn finish(self) -> Result<RecordSummary, RecordError> {
        self.recorder.finish()
    }
}

/// The recording in force, shared by the threads that record (the reader
/// tasks, the sample worker, the calibration thread) and the one that
/// starts and stops it.
#[derive(Clone, Default)]
pub struct RecordingSlot(Arc<SlotInner>);

#[derive(Default)]
struct SlotInner {
    slot: Mutex<Option<Arc<NodeRecording>>>,
    /// Whether `slot` holds one: without a recording, asking per message
    /// costs one atomic load, not a lock.
    on: AtomicBool,
}

impl RecordingSlot {
    /// The current recording, if any (a cheap clone of an `Arc`). Users
    /// hold it only while they record one message:
    /// [`finish`] waits for them to let go.
    pub fn current(&self) -> Option<Arc<NodeRecording>> {
        if !self.0.on.load(Ordering::Acquire) {
            return None;
        }
        self.0
            .slot
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Puts `next` in force and returns the one it replaces.
    pub fn replace(&self, next: Option<NodeRecording>) -> Option<Arc<NodeRecording>> {
        let mut slot = self.0.slot.lock().unwrap_or_else(|e| e.into_inner());
        let on = next.is_some();
        let old = std::mem::replace(&mut *slot, next.map(Arc::new));
        self.0.on.store(on, Ordering::Release);
        old
    }
}

/// Finishes a recording taken out of a [`RecordingSlot`]: waits (at most
/// `patience`) until no thread still holds it, then closes the file. Logs
/// the outcome; returns the summary when the file was finished here.
pub fn finish(recording: Arc<NodeRecording>, patience: Duration) -> Option<RecordSummary> {
    let path: PathBuf = recording.path().to_path_buf();
    let deadline = Instant::now() + patience;
    let mut rec = recording;
    let owned = loop {
        match Arc::try_unwrap(rec) {
            Ok(r) => break Some(r),
            Err(shared) if Instant::now() < deadline => {
                rec = shared;
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(_) => break None,
        }
    };
    match owned.map(NodeRecording::finish) {
        Some(Ok(summary)) => {
            tracing::info!(
                "recording {} finished: {} messages, {} dropped",
                path.display(),
                summary.messages,
                summary.dropped
            );
            Some(summary)
        }
        Some(Err(e)) => {
            tracing::error!("finishing the recording {}: {e}", path.display());
            None
        }
        None => {
            tracing::warn!(
                "recording {}: still in use after {patience:?}; it is finished when the last user lets go",
                path.display()
            );
            None
        }
    }
}

/// Nanoseconds since the Unix epoch, now (0 before the epoch).
pub fn now_ns() -> u64 {
    u64::try_from(Time::now().to_nanos()).unwrap_or(0)
}
