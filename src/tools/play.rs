//! `bfp play`: a recording's messages republished at their recorded pace,
//! what `ros2 bag play` does, for labs without ROS's command-line tools and
//! for the tests.
//!
//! - [`Recording::load`] reads the files (through [`crate::record::Bag`])
//!   and each channel's type and offered QoS; nothing of a message is
//!   decoded: its CDR body goes out as recorded ([`RawCdr`]).
//! - [`Schedule`] is the pacing without DDS: the messages of every file
//!   merged by log time, their instants under `--rate`, the passes of
//!   `--loop`, the `/clock` ticks and the clock value sent before each
//!   message. It is what the unit tests check.
//! - [`run`] opens a node (`bfp_play`) and walks the schedule.
//!
//! The player never runs ros2-client's `Spinner`: its `spin()` opens a
//! `/clock` reader typed `builtin_interfaces/msg/Time`, which other nodes
//! would see as a wrongly typed `/clock` endpoint, and nothing here needs it
//! (no parameters, no services; the node's graph entry is broadcast by the
//! context when a publisher is made; matches are counted from the
//! participant's own status events, see [`run`]).

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use serde::ser::SerializeTuple;
use serde::Serialize;

use crate::record::Bag;
use crate::ros::args::RosEnv;
use crate::ros::msgs::{Clock, RosMessage, Time};
use crate::ros::security;

/// `--clock` without a value: what `ros2 bag play --clock` publishes at.
pub const DEFAULT_CLOCK_HZ: f64 = 40.0;
/// Depth of a channel recorded without QoS (and of keep-last 0).
pub const DEFAULT_DEPTH: u32 = 1000;
/// How long the player stays up after its last message. Dropping a
/// reliable writer loses what its readers have not acknowledged yet; RustDDS
/// heartbeats every 100 ms while a reader is behind, so a second is several
/// rounds of repair for a lost tail sample, and short next to any recording.
pub const LINGER: Duration = Duration::from_secs(1);
/// The node's name in the graph.
pub const NODE_NAME: &str = "bfp_play";
/// The topic of `--clock`.
pub const CLOCK_TOPIC: &str = "/clock";

/// The QoS a channel is played with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlayQos {
    pub reliable: bool,
    pub transient_local: bool,
    /// Keep last `depth`; `None` = keep all.
    pub depth: Option<u32>,
}

impl Default for PlayQos {
    /// What a channel recorded without QoS gets: reliable, volatile, keep
    /// last 1000 (the node's input QoS).
    fn default() -> Self {
        PlayQos {
            reliable: true,
            transient_local: false,
            depth: Some(DEFAULT_DEPTH),
        }
    }
}

impl PlayQos {
    /// From a channel's `offered_qos_profiles` YAML (empty: the default).
    /// rosbag2 writes the rmw enums as integers (history 1 keep last, 2 keep
    /// all; reliability 1 reliable, 2 best effort; durability 1 transient
    /// local, 2 volatile; 0 system default) or, in newer releases, as their
    /// names. Several profiles (several publishers recorded) are merged as
    /// `ros2 bag play` does: reliable only if all were, transient local
    /// only if all were; the largest depth, keep all if any kept all.
    pub fn from_offered(yaml: &str) -> Result<PlayQos, String> {
        if yaml.trim().is_empty() {
            return Ok(PlayQos::default());
        }
        let value: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(yaml).map_err(|e| format!("offered_qos_profiles: {e}"))?;
        let profiles = match value {
            serde_yaml_ng::Value::Sequence(s) => s,
            serde_yaml_ng::Value::Null => return Ok(PlayQos::default()),
            other => vec![other],
        };
        if profiles.is_empty() {
            return Ok(PlayQos::default());
        }
        let mut merged: Option<PlayQos> = None;
        for p in &profiles {
            let q = Self::one_profile(p)?;
            merged = Some(match merged {
                None => q,
                Some(m) => PlayQos {
                    reliable: m.reliable && q.reliable,
                    transient_local: m.transient_local && q.transient_local,
                    depth: match (m.depth, q.depth) {
                        (Some(a), Some(b)) => Some(a.max(b)),
                        _ => None,
                    },
                },
            });
        }
        Ok(merged.unwrap_or_default())
    }

    fn one_profile(p: &serde_yaml_ng::Value) -> Result<PlayQos, String> {
        // An enum as an integer or a name; None = absent or system default.
        let policy = |key: &str| -> Result<Option<String>, String> {
            match p.get(key) {
                None | Some(serde_yaml_ng::Value::Null) => Ok(None),
                Some(serde_yaml_ng::Value::Number(n)) => match n.as_u64() {
                    Some(0) => Ok(None),
                    Some(i) => Ok(Some(i.to_string())),
                    None => Err(format!(
                        "offered_qos_profiles: {key}: {n} is not an rmw enum"
                    )),
                },
                Some(serde_yaml_ng::Value::String(s)) => {
                    let s = s.trim().to_ascii_lowercase();
                    Ok((s != "system_default" && !s.is_empty()).then_some(s))
                }
                Some(other) => Err(format!(
                    "offered_qos_profiles: {key}: {other:?} is not an rmw enum"
                )),
            }
        };
        let d = PlayQos::default();
        let reliable = match policy("reliability")?.as_deref() {
            None | Some("1") | Some("reliable") => true,
            Some("2") | Some("best_effort") => false,
            Some(o) => return Err(format!("offered_qos_profiles: reliability {o:?} unknown")),
        };
        let transient_local = match policy("durability")?.as_deref() {
            None | Some("2") | Some("volatile") => false,
            Some("1") | Some("transient_local") => true,
            Some(o) => return Err(format!("offered_qos_profiles: durability {o:?} unknown")),
        };
        let depth = match policy("history")?.as_deref() {
            Some("2") | Some("keep_all") => None,
            None | Some("1") | Some("keep_last") => {
                match p.get("depth").and_then(serde_yaml_ng::Value::as_u64) {
                    // Keep last 0 is rmw's "the default depth".
                    None | Some(0) => d.depth,
                    Some(n) => Some(u32::try_from(n).unwrap_or(u32::MAX)),
                }
            }
            Some(o) => return Err(format!("offered_qos_profiles: history {o:?} unknown")),
        };
        Ok(PlayQos {
            reliable,
            transient_local,
            depth,
        })
    }

    /// As ros2-client takes it.
    pub fn profile(self) -> QosProfile {
        QosProfile::publisher_default()
            .reliability(if self.reliable {
                Reliability::Reliable {
                    when_full: WhenFull::DEFAULT,
                }
            } else {
                Reliability::BestEffort
            })
            .durability(if self.transient_local {
                Durability::TransientLocal
            } else {
                Durability::Volatile
            })
            .history(match self.depth {
                Some(depth) => History::KeepLast {
                    depth: depth.max(1) as usize,
                },
                None => History::KeepAll,
            })
    }

    /// In words, for the start-up line.
    pub fn describe(self) -> String {
        format!(
            "{}, {}, {}",
            if self.reliable {
                "reliable"
            } else {
                "best effort"
            },
            if self.transient_local {
                "transient local"
            } else {
                "volatile"
            },
            match self.depth {
                Some(d) => format!("keep last {d}"),
                None => "keep all".to_string(),
            }
        )
    }
}

/// rclcpp's ClockQoS, what `/clock` is published with: best effort,
/// volatile, keep last 1.
pub fn clock_qos() -> PlayQos {
    PlayQos {
        reliable: false,
        transient_local: false,
        depth: Some(1),
    }
}

/// `pkg/msg/Type` (or `pkg/Type`) -> (`pkg`, `Type`), as ros2-client names a type.
pub fn type_parts(type_name: &str) -> Result<(String, String), String> {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", name] | [pkg, name] if !pkg.is_empty() && !name.is_empty() => {
            Ok((pkg.to_string(), name.to_string()))
        }
        _ => Err(format!(
            "type {type_name:?}: not a ROS message type name pkg/msg/Type"
        )),
    }
}

/// A topic of the recording, as it is played.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayTopic {
    pub name: String,
    /// `pkg/msg/Type`, the schema name.
    pub type_name: String,
    pub qos: PlayQos,
}

/// One message to play: its topic (index into [`Recording::topics`]), its
/// log time, and its CDR body (after the 4-byte encapsulation header).
#[derive(Clone, Debug, PartialEq)]
pub struct PlayMessage {
    pub topic: usize,
    pub log_time: u64,
    pub body: Arc<[u8]>,
}

/// What `bfp play` plays: topics and messages in log-time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    pub topics: Vec<PlayTopic>,
    pub messages: Vec<PlayMessage>,
}

/// Topic -> (type, offered QoS YAML) from the channel records, which
/// [`Bag`] does not keep: from the summary section when there is one, else
/// from the records themselves.
fn channel_qos(path: &Path) -> Result<HashMap<String, String>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = HashMap::new();
    let mut take = |topic: &str, metadata: &BTreeMap<String, String>| {
        out.entry(topic.to_string()).or_insert_with(|| {
            metadata
                .get("offered_qos_profiles")
                .cloned()
                .unwrap_or_default()
        });
    };
    match mcap::Summary::read(&bytes) {
        Ok(Some(summary)) if !summary.channels.is_empty() => {
            let mut channels: Vec<_> = summary.channels.values().collect();
            channels.sort_by_key(|c| c.id);
            for c in channels {
                take(&c.topic, &c.metadata);
            }
        }
        _ => {
            let records = mcap::read::ChunkFlattener::new(&bytes)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            for r in records {
                if let Ok(mcap::records::Record::Channel(c)) = r {
                    take(&c.topic, &c.metadata);
                }
            }
        }
    }
    Ok(out)
}

impl Recording {
    /// Reads `paths` (each a whole, finished MCAP file) and keeps the
    /// `topics` given (all when empty). With `clock`, a recorded `/clock`
    /// is left out: the player's own clock replaces it. Messages are sorted
    /// by log time, ties in the order of the files and within each file.
    pub fn load(paths: &[PathBuf], topics: &[String], clock: bool) -> Result<Recording, String> {
        if paths.is_empty() {
            return Err("no recording given".into());
        }
        let mut rec = Recording::default();
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut recorded: Vec<String> = Vec::new();
        let mut bags = Vec::new();
        for path in paths {
            let bag = Bag::read(path).map_err(|e| e.to_string())?;
            let qos = channel_qos(path)?;
            bags.push((path, bag, qos));
        }
        for (_, bag, _) in &bags {
            for m in &bag.messages {
                if !recorded.contains(&m.topic) {
                    recorded.push(m.topic.clone());
                }
            }
        }
        for t in topics {
            if !recorded.contains(t) {
                let mut all = recorded.clone();
                all.sort();
                return Err(format!(
                    "--topics {t}: not in the recording (its topics: {})",
                    if all.is_empty() {
                        "none".to_string()
                    } else {
                        all.join(" ")
                    }
                ));
            }
        }
        let keep = |t: &str| {
            (topics.is_empty() || topics.iter().any(|k| k == t)) && !(clock && t == CLOCK_TOPIC)
        };
        for (path, bag, qos) in bags {
            for m in bag.messages {
                if !keep(&m.topic) {
                    continue;
                }
                let topic = match index.get(&m.topic) {
                    Some(&i) => {
                        if rec.topics[i].type_name != m.type_name {
                            return Err(format!(
                                "{}: topic {} is {} here but {} in an earlier file",
                                path.display(),
                                m.topic,
                                m.type_name,
                                rec.topics[i].type_name
                            ));
                        }
                        i
                    }
                    None => {
                        type_parts(&m.type_name)
                            .map_err(|e| format!("{}: topic {}: {e}", path.display(), m.topic))?;
                        let q = PlayQos::from_offered(
                            qos.get(&m.topic).map(String::as_str).unwrap_or(""),
                        )
                        .map_err(|e| format!("{}: topic {}: {e}", path.display(), m.topic))?;
                        rec.topics.push(PlayTopic {
                            name: m.topic.clone(),
                            type_name: m.type_name.clone(),
                            qos: q,
                        });
                        index.insert(m.topic.clone(), rec.topics.len() - 1);
                        rec.topics.len() - 1
                    }
                };
                // The writer labels what it sends little-endian plain CDR;
                // anything else would reach the subscriber mislabelled.
                if m.data.len() < 4 || m.data[..2] != [0x00, 0x01] {
                    return Err(format!(
                        "{}: a message on {} is not little-endian plain CDR (encapsulation {:02x?}); bfp play republishes only that",
                        path.display(),
                        m.topic,
                        &m.data[..m.data.len().min(4)]
                    ));
                }
                rec.messages.push(PlayMessage {
                    topic,
                    log_time: m.log_time,
                    body: Arc::from(&m.data[4..]),
                });
            }
        }
        rec.messages.sort_by_key(|m| m.log_time);
        Ok(rec)
    }
}

/// A CDR body written verbatim: a tuple of bytes has no length prefix, and
/// a byte's alignment of 1 leaves CDR's alignment (counted from the body's
/// start, which the recorded body shares with the sent one) untouched; the
/// writer adds the encapsulation header.
#[derive(Clone, Debug, PartialEq)]
pub struct RawCdr(pub Arc<[u8]>);

impl Serialize for RawCdr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(self.0.len())?;
        for b in self.0.iter() {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

// ------------------------------------------------------------------ the schedule

/// What to do at a step of the playback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Publish `/clock` with this recording time (ns since the epoch).
    Clock(u64),
    /// Publish message `i` of [`Recording::messages`].
    Message(usize),
}

/// One step: its instant (from the start of playback, wall time) and action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    pub at: Duration,
    pub action: Action,
    /// The pass (0 first; `--loop` counts up).
    pub pass: u64,
}

/// Why a schedule cannot be made.
pub fn check_rate(rate: f64) -> Result<(), String> {
    if rate > 0.0 && rate.is_finite() {
        Ok(())
    } else {
        Err(format!("--rate {rate}: must be > 0"))
    }
}

/// Why a clock rate is refused.
pub fn check_clock_hz(hz: f64) -> Result<(), String> {
    if hz > 0.0 && hz <= 10_000.0 {
        Ok(())
    } else {
        Err(format!("--clock {hz} Hz: must be in (0, 10000]"))
    }
}

/// The playback as a sequence of [`Step`]s (an iterator; endless with
/// `looping`). Positions are counted in recording nanoseconds since the
/// first message's log time (integers, so a clock tick and a message at the
/// same position are ordered exactly: the tick first); a position's wall
/// instant is that divided by the rate.
///
/// - Message `i` of pass `k` sits at `k * period + (log_i - log_0)`; the
///   period of a pass is the recording's span plus its mean gap between
///   messages (1 s for a single message), so a loop's first message follows
///   the last as the messages follow each other.
/// - Clock tick `j` sits at wall instant `j / hz`, with the recording time
///   of its position (`log_0 + position`, modulo the period when looping: the
///   clock jumps back at each new pass); without `looping` the ticks stop
///   at the last message.
/// - Before each message comes a clock step with its log time, unless the
///   clock already shows that time, so a node under sim time never sees a
///   message from its future.
#[derive(Clone, Debug)]
pub struct Schedule {
    offsets: Vec<u64>,
    first: u64,
    period: u64,
    rate: f64,
    clock_hz: Option<f64>,
    looping: bool,
    pass: u64,
    next_message: usize,
    next_tick: u64,
    last_clock: Option<u64>,
    pending: Option<Step>,
}

impl Schedule {
    /// `log_times` in playback order (sorted); `clock_hz` None = no clock.
    pub fn new(
        log_times: &[u64],
        rate: f64,
        clock_hz: Option<f64>,
        looping: bool,
    ) -> Result<Schedule, String> {
        check_rate(rate)?;
        if let Some(hz) = clock_hz {
            check_clock_hz(hz)?;
        }
        if log_times.windows(2).any(|w| w[1] < w[0]) {
            return Err("the messages are not in log-time order".into());
        }
        let first = log_times.first().copied().unwrap_or(0);
        let offsets: Vec<u64> = log_times.iter().map(|t| t - first).collect();
        let span = offsets.last().copied().unwrap_or(0);
        let period = if offsets.len() > 1 {
            span + (span / (offsets.len() as u64 - 1)).max(1)
        } else {
            1_000_000_000
        };
        Ok(Schedule {
            offsets,
            first,
            period,
            rate,
            clock_hz,
            looping,
            pass: 0,
            next_message: 0,
            next_tick: 0,
            last_clock: None,
            pending: None,
        })
    }

    /// Recording nanoseconds of one pass (the loop's period).
    pub fn period(&self) -> u64 {
        self.period
    }

    fn wall(&self, position: u128) -> Duration {
        Duration::from_secs_f64(position as f64 * 1e-9 / self.rate)
    }

    /// Position of clock tick `j`.
    fn tick_position(&self, j: u64) -> Option<u128> {
        let hz = self.clock_hz?;
        Some((j as f64 / hz * self.rate * 1e9).floor() as u128)
    }

    fn message_position(&self) -> Option<u128> {
        let offset = *self.offsets.get(self.next_message)?;
        Some(self.pass as u128 * self.period as u128 + offset as u128)
    }

    fn clock_step(&mut self, at: Duration, value: u64, pass: u64) -> Step {
        self.last_clock = Some(value);
        Step {
            at,
            action: Action::Clock(value),
            pass,
        }
    }
}

impl Iterator for Schedule {
    type Item = Step;

    fn next(&mut self) -> Option<Step> {
        if let Some(s) = self.pending.take() {
            return Some(s);
        }
        if self.offsets.is_empty() {
            return None;
        }
        let message = self.message_position();
        let tick = self.tick_position(self.next_tick);
        let last = self.offsets.len() - 1;
        let tick_due = match (tick, message) {
            (Some(t), Some(m)) => t <= m,
            // After the last message of a single pass the clock stops.
            (Some(_), None) => false,
            (None, _) => false,
        };
        if tick_due {
            let t = tick.unwrap_or(0);
            self.next_tick += 1;
            let in_pass = if self.looping {
                (t % self.period as u128) as u64
            } else {
                t as u64
            };
            let pass = (t / self.period as u128) as u64;
            let at = self.wall(t);
            return Some(self.clock_step(at, self.first + in_pass, pass));
        }
        let m = message?;
        let i = self.next_message;
        let at = self.wall(m);
        let step = Step {
            at,
            action: Action::Message(i),
            pass: self.pass,
        };
        self.next_message += 1;
        if self.next_message > last && self.looping {
            self.next_message = 0;
            self.pass += 1;
        }
        let value = self.first + self.offsets[i];
        if self.clock_hz.is_some() && self.last_clock != Some(value) {
            let pass = step.pass;
            self.pending = Some(step);
            return Some(self.clock_step(at, value, pass));
        }
        Some(step)
    }
}

// ------------------------------------------------------------------ playing

/// How to play.
#[derive(Clone, Debug)]
pub struct PlayOptions {
    pub rate: f64,
    pub clock_hz: Option<f64>,
    pub looping: bool,
    /// Before starting, wait until every played topic has at least this
    /// many matched subscriptions (`/clock` not counted: a node not under
    /// sim time never reads it).
    pub wait_for_subscribers: usize,
    /// Wall time before the first message (after that wait).
    pub delay: Duration,
}

/// What was played.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlayReport {
    /// Messages sent per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// `/clock` messages sent.
    pub clock: u64,
    /// Publications that failed (a reliable writer's window stayed full).
    pub failed: u64,
    /// Passes begun (1 without `--loop`).
    pub passes: u64,
    /// Stopped by SIGINT/SIGTERM before the end.
    pub interrupted: bool,
}

impl PlayReport {
    /// The final line.
    pub fn line(&self) -> String {
        let total: u64 = self.per_topic.values().sum();
        let topics: Vec<String> = self
            .per_topic
            .iter()
            .map(|(t, n)| format!("{t} {n}"))
            .collect();
        let mut s = format!("bfp play: sent {total} messages");
        if !topics.is_empty() {
            s += &format!(" ({})", topics.join(", "));
        }
        if self.clock > 0 {
            s += &format!(", {} on /clock", self.clock);
        }
        if self.passes > 1 {
            s += &format!(", {} passes", self.passes);
        }
        if self.failed > 0 {
            s += &format!(", {} failed (reliable window full)", self.failed);
        }
        if self.interrupted {
            s += ", stopped by a signal";
        }
        s
    }
}

fn dds(what: &str, e: impl std::fmt::Debug) -> String {
    format!("bfp play: {what}: {e:?}")
}

/// Plays `rec` in `env`'s domain until its end (or forever with
/// `looping`), SIGINT or SIGTERM; then lingers [`LINGER`] and returns what
/// was sent. `progress` is told every message (position in a pass).
pub fn run(
    rec: &Recording,
    options: &PlayOptions,
    env: &RosEnv,
    progress: &indicatif::ProgressBar,
) -> Result<PlayReport, String> {
    let log_times: Vec<u64> = rec.messages.iter().map(|m| m.log_time).collect();
    let schedule = Schedule::new(&log_times, options.rate, options.clock_hz, options.looping)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    runtime.block_on(play(rec, schedule, options, env, progress))
}

async fn play(
    rec: &Recording,
    schedule: Schedule,
    options: &PlayOptions,
    env: &RosEnv,
    progress: &indicatif::ProgressBar,
) -> Result<PlayReport, String> {
    use futures::StreamExt;
    use rustdds::StatusEvented;
    use tokio::signal::unix::{signal, SignalKind};

    // Signals first: one arriving during discovery also stops cleanly.
    let (stop_tx, mut stop) = tokio::sync::watch::channel(false);
    let mut int = signal(SignalKind::interrupt()).map_err(|e| dds("SIGINT", e))?;
    let mut term = signal(SignalKind::terminate()).map_err(|e| dds("SIGTERM", e))?;
    let signals = tokio::spawn(async move {
        tokio::select! {
            _ = int.recv() => {},
            _ = term.recv() => {},
        }
        let _ = stop_tx.send(true);
    });

    let (context, _) = security::client_context(env, None, &format!("/{NODE_NAME}"), "bfp play")?;
    let participant = context.domain_participant();
    // Matches come from the participant's status events (the spinner would
    // count them, see the module doc). The channel is bounded and RustDDS
    // complains when it is full, so it is drained for the whole run.
    let (match_tx, match_rx) = tokio::sync::watch::channel(HashMap::<rustdds::GUID, usize>::new());
    let status_participant = participant.clone();
    let statuses = tokio::spawn(async move {
        let listener = status_participant.status_listener();
        let mut stream = std::pin::pin!(listener.as_async_status_stream());
        let mut readers: HashMap<rustdds::GUID, HashSet<rustdds::GUID>> = HashMap::new();
        while let Some(event) = stream.next().await {
            use rustdds::DomainParticipantStatusEvent as E;
            match event {
                E::RemoteReaderMatched {
                    local_writer,
                    remote_reader,
                } => {
                    readers
                        .entry(local_writer)
                        .or_default()
                        .insert(remote_reader);
                }
                E::ReaderLost { guid, .. } => {
                    for r in readers.values_mut() {
                        r.remove(&guid);
                    }
                }
                E::ParticipantLost { id, .. } => {
                    for r in readers.values_mut() {
                        r.retain(|g| g.prefix != id);
                    }
                }
                _ => continue,
            }
            let counts = readers.iter().map(|(w, r)| (*w, r.len())).collect();
            let _ = match_tx.send(counts);
        }
    });

    let name = NodeName::new("/", NODE_NAME).map_err(|e| dds("node name", e))?;
    let mut node = context
        .new_node(name, NodeOptions::new().start_parameter_services(false))
        .map_err(|e| dds("node", e))?;

    let mut publishers = Vec::with_capacity(rec.topics.len());
    for t in &rec.topics {
        let (pkg, ty) = type_parts(&t.type_name)?;
        let q = t.qos.profile();
        let n = Name::parse(&t.name).map_err(|e| format!("topic {:?}: {e:?}", t.name))?;
        let topic = node
            .create_topic(&n, MessageTypeName::new(&pkg, &ty), &q)
            .map_err(|e| dds(&t.name, e))?;
        let p = node
            .create_publisher::<RawCdr>(&topic, Some(q))
            .map_err(|e| dds(&t.name, e))?;
        publishers.push(p);
    }
    let clock = match options.clock_hz {
        Some(_) => {
            let q = clock_qos().profile();
            let n = Name::parse(CLOCK_TOPIC).map_err(|e| dds(CLOCK_TOPIC, e))?;
            let topic = node
                .create_topic(&n, Clock::message_type_name(), &q)
                .map_err(|e| dds(CLOCK_TOPIC, e))?;
            Some(
                node.create_publisher::<Clock>(&topic, Some(q))
                    .map_err(|e| dds(CLOCK_TOPIC, e))?,
            )
        }
        None => None,
    };

    let mut report = PlayReport {
        per_topic: rec.topics.iter().map(|t| (t.name.clone(), 0)).collect(),
        ..PlayReport::default()
    };
    let stopped = |stop: &tokio::sync::watch::Receiver<bool>| *stop.borrow();

    if options.wait_for_subscribers > 0 && !stopped(&stop) {
        let writers: Vec<rustdds::GUID> = publishers.iter().map(|p| p.guid()).collect();
        let need = options.wait_for_subscribers;
        let mut rx = match_rx.clone();
        let enough = |m: &HashMap<rustdds::GUID, usize>| {
            writers
                .iter()
                .all(|w| m.get(w).copied().unwrap_or(0) >= need)
        };
        loop {
            if enough(&rx.borrow_and_update()) || stopped(&stop) {
                break;
            }
            tokio::select! {
                r = rx.changed() => if r.is_err() { break },
                _ = stop.changed() => {},
            }
        }
    }

    if !options.delay.is_zero() && !stopped(&stop) {
        tokio::select! {
            _ = tokio::time::sleep(options.delay) => {},
            _ = stop.changed() => {},
        }
    }
    let start = tokio::time::Instant::now();
    let mut passes_seen = 0u64;
    for step in schedule {
        if stopped(&stop) {
            report.interrupted = true;
            break;
        }
        let due = start + step.at;
        if due > tokio::time::Instant::now() {
            tokio::select! {
                _ = tokio::time::sleep_until(due) => {},
                _ = stop.changed() => {
                    report.interrupted = true;
                    break;
                }
            }
        }
        passes_seen = passes_seen.max(step.pass + 1);
        match step.action {
            Action::Clock(value) => {
                if let Some(c) = &clock {
                    let msg = Clock {
                        clock: Time::from_nanos(i64::try_from(value).unwrap_or(i64::MAX)),
                    };
                    match c.publish(msg) {
                        Ok(()) => report.clock += 1,
                        Err(_) => report.failed += 1,
                    }
                }
            }
            Action::Message(i) => {
                let m = &rec.messages[i];
                match publishers[m.topic].publish(RawCdr(m.body.clone())) {
                    Ok(()) => {
                        *report
                            .per_topic
                            .entry(rec.topics[m.topic].name.clone())
                            .or_insert(0) += 1
                    }
                    Err(_) => report.failed += 1,
                }
                progress.set_position(i as u64 + 1);
            }
        }
    }
    report.passes = passes_seen.max(1);

    // Let reliable readers have the tail; a second signal does not cut it
    // short (it is the same request to stop).
    tokio::time::sleep(LINGER).await;
    signals.abort();
    drop(publishers);
    drop(clock);
    drop(node);
    statuses.abort();
    let _ = statuses.await;
    drop(context);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;
    const MS: u64 = 1_000_000;

    fn steps(s: Schedule, n: usize) -> Vec<Step> {
        s.take(n).collect()
    }

    fn messages(steps: &[Step]) -> Vec<(usize, Duration)> {
        steps
            .iter()
            .filter_map(|s| match s.action {
                Action::Message(i) => Some((i, s.at)),
                _ => None,
            })
            .collect()
    }

    fn clocks(steps: &[Step]) -> Vec<(u64, Duration)> {
        steps
            .iter()
            .filter_map(|s| match s.action {
                Action::Clock(v) => Some((v, s.at)),
                _ => None,
            })
            .collect()
    }

    fn close(a: Duration, b: f64) -> bool {
        (a.as_secs_f64() - b).abs() < 1e-8
    }

    #[test]
    fn messages_come_in_order_at_their_log_times_from_the_start() {
        let t0 = 1_700_000_000 * S;
        let log = [t0, t0 + 10 * MS, t0 + 10 * MS, t0 + 250 * MS, t0 + 2 * S];
        let s = Schedule::new(&log, 1.0, None, false).unwrap();
        let all: Vec<Step> = s.collect();
        let m = messages(&all);
        assert_eq!(all.len(), 5, "no clock steps without --clock: {all:?}");
        assert_eq!(m.iter().map(|x| x.0).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
        for ((_, at), want) in m.iter().zip([0.0, 0.01, 0.01, 0.25, 2.0]) {
            assert!(close(*at, want), "{at:?} vs {want}");
        }
    }

    #[test]
    fn the_rate_divides_the_pace() {
        let log = [5 * S, 6 * S, 9 * S];
        for (rate, want) in [(2.0, [0.0, 0.5, 2.0]), (0.5, [0.0, 2.0, 8.0])] {
            let m = messages(
                &Schedule::new(&log, rate, None, false)
                    .unwrap()
                    .collect::<Vec<_>>(),
            );
            for ((_, at), w) in m.iter().zip(want) {
                assert!(close(*at, w), "rate {rate}: {at:?} vs {w}");
            }
        }
    }

    #[test]
    fn clock_ticks_at_hz_through_the_recording_and_stop_at_its_end() {
        let t0 = 100 * S;
        let log = [t0, t0 + S];
        let all: Vec<Step> = Schedule::new(&log, 1.0, Some(10.0), false)
            .unwrap()
            .collect();
        let c = clocks(&all);
        // Ticks at 0, 0.1, ..., 1.0 s (11), each showing the recording's
        // time then; the messages' own clock values coincide with ticks 0
        // and 10, so no extra step.
        assert_eq!(c.len(), 11, "{c:?}");
        for (j, (v, at)) in c.iter().enumerate() {
            assert_eq!(*v, t0 + j as u64 * 100 * MS);
            assert!(close(*at, j as f64 * 0.1));
        }
        // The tick at the message's instant comes first.
        assert_eq!(all[0].action, Action::Clock(t0));
        assert_eq!(all[1].action, Action::Message(0));
        assert_eq!(all.last().unwrap().action, Action::Message(1));
        // Under --rate 2 the ticks are still 10 a second of wall time, each
        // 0.2 s of recording apart.
        let c = clocks(
            &Schedule::new(&log, 2.0, Some(10.0), false)
                .unwrap()
                .collect::<Vec<_>>(),
        );
        assert_eq!(c.len(), 6, "{c:?}");
        assert_eq!(c[1].0, t0 + 200 * MS);
        assert!(close(c[1].1, 0.1));
    }

    #[test]
    fn a_message_between_ticks_gets_its_own_clock_first_and_the_clock_never_runs_ahead() {
        let t0 = 100 * S;
        let log = [t0 + 30 * MS, t0 + 30 * MS, t0 + 170 * MS, t0 + 400 * MS];
        let all: Vec<Step> = Schedule::new(&log, 1.0, Some(10.0), false)
            .unwrap()
            .collect();
        let mut clock = 0u64;
        let mut seen = 0;
        for (k, s) in all.iter().enumerate() {
            match s.action {
                Action::Clock(v) => {
                    assert!(v >= clock, "the clock went back at step {k}: {all:?}");
                    clock = v;
                }
                Action::Message(i) => {
                    assert_eq!(i, seen);
                    seen += 1;
                    assert_eq!(clock, log[i], "message {i} without its clock: {all:?}");
                }
            }
            if k > 0 {
                assert!(s.at >= all[k - 1].at, "steps out of time order: {all:?}");
            }
        }
        assert_eq!(seen, 4);
        // Two messages at one log time: one clock step for both.
        assert_eq!(
            all[..3].iter().map(|s| s.action).collect::<Vec<_>>(),
            [
                Action::Clock(t0 + 30 * MS),
                Action::Message(0),
                Action::Message(1)
            ]
        );
    }

    #[test]
    fn loop_repeats_the_passes_and_the_clock_jumps_back() {
        let t0 = 50 * S;
        let log = [t0, t0 + S, t0 + 2 * S];
        let s = Schedule::new(&log, 1.0, Some(2.0), true).unwrap();
        // Span 2 s plus the mean gap 1 s.
        assert_eq!(s.period(), 3 * S);
        let all = steps(s, 40);
        let m = messages(&all);
        assert!(m.len() >= 9, "{all:?}");
        let order: Vec<usize> = m.iter().map(|x| x.0).take(9).collect();
        assert_eq!(order, [0, 1, 2, 0, 1, 2, 0, 1, 2]);
        for (k, (_, at)) in m.iter().take(9).enumerate() {
            assert!(close(*at, k as f64), "{k}: {at:?}");
        }
        let passes: Vec<u64> = all
            .iter()
            .filter(|s| matches!(s.action, Action::Message(_)))
            .map(|s| s.pass)
            .take(7)
            .collect();
        assert_eq!(passes, [0, 0, 0, 1, 1, 1, 2]);
        // The clock runs from t0 to t0 + 2.5 s, then back to t0 at 3 s.
        let c = clocks(&all);
        let at_3s = c.iter().position(|(_, at)| close(*at, 3.0)).unwrap();
        assert_eq!(c[at_3s - 1].0, t0 + 2_500 * MS);
        assert_eq!(c[at_3s].0, t0);
        let jumps = c.windows(2).filter(|w| w[1].0 < w[0].0).count();
        assert!(jumps >= 2, "{c:?}");
    }

    #[test]
    fn an_empty_recording_plays_nothing_and_a_single_message_loops_each_second() {
        assert_eq!(
            Schedule::new(&[], 1.0, Some(40.0), true).unwrap().count(),
            0
        );
        let m = messages(&steps(Schedule::new(&[7], 1.0, None, true).unwrap(), 3));
        assert_eq!(m.len(), 3);
        assert!(close(m[2].1, 2.0));
    }

    #[test]
    fn bad_rates_are_refused_in_words() {
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = Schedule::new(&[1, 2], r, None, false).unwrap_err();
            assert!(
                e.starts_with("--rate ") && e.ends_with("must be > 0"),
                "{e}"
            );
        }
        let e = Schedule::new(&[1], 1.0, Some(0.0), false).unwrap_err();
        assert_eq!(e, "--clock 0 Hz: must be in (0, 10000]");
        assert!(Schedule::new(&[2, 1], 1.0, None, false).is_err());
    }

    #[test]
    fn offered_qos_is_read_in_both_spellings_and_merged_as_ros2_bag_play_does() {
        use crate::record::OfferedQos;
        assert_eq!(PlayQos::from_offered("").unwrap(), PlayQos::default());
        let q = PlayQos::from_offered(&OfferedQos::BestEffort { depth: 5 }.yaml()).unwrap();
        assert_eq!(
            q,
            PlayQos {
                reliable: false,
                transient_local: false,
                depth: Some(5)
            }
        );
        let q = PlayQos::from_offered(&OfferedQos::TransientLocal { depth: 1 }.yaml()).unwrap();
        assert_eq!(
            q,
            PlayQos {
                reliable: true,
                transient_local: true,
                depth: Some(1)
            }
        );
        let named = "- history: keep_all\n  depth: 0\n  reliability: best_effort\n  durability: transient_local\n";
        assert_eq!(
            PlayQos::from_offered(named).unwrap(),
            PlayQos {
                reliable: false,
                transient_local: true,
                depth: None
            }
        );
        let two = format!(
            "{}{}",
            OfferedQos::TransientLocal { depth: 3 }.yaml(),
            OfferedQos::Reliable { depth: 7 }.yaml()
        );
        assert_eq!(
            PlayQos::from_offered(&two).unwrap(),
            PlayQos {
                reliable: true,
                transient_local: false,
                depth: Some(7)
            }
        );
        let zero = "- history: 1\n  depth: 0\n  reliability: 0\n  durability: 0\n";
        assert_eq!(PlayQos::from_offered(zero).unwrap(), PlayQos::default());
        assert!(PlayQos::from_offered("- reliability: 9\n")
            .unwrap_err()
            .contains("reliability"));
    }

    #[test]
    fn raw_cdr_goes_out_as_the_recorded_body() {
        use crate::ros::msgs::{to_cdr, FluidPressure, Header};
        let m = FluidPressure {
            header: Header::new(Time::from_nanos(1_234_567_891), "pipette"),
            fluid_pressure: 245.16625,
            variance: 0.5,
        };
        let recorded = to_cdr(&m).unwrap();
        let sent = to_cdr(&RawCdr(Arc::from(&recorded[4..]))).unwrap();
        assert_eq!(sent, recorded);
        // An odd length is no problem: bytes are never padded.
        let odd: Vec<u8> = (0..13).collect();
        assert_eq!(
            crate::ros::msgs::to_cdr_body(&RawCdr(Arc::from(&odd[..]))).unwrap(),
            odd
        );
    }

    /// A channel to write: topic, type, QoS, [(log time, body byte)].
    type TestChannel<'a> = (&'a str, &'a str, OfferedQos, &'a [(u64, u8)]);

    /// A recording written by the node's recorder.
    fn write(name: &str, channels: &[TestChannel]) -> PathBuf {
        use crate::record::{Recorder, RecorderOptions};
        let dir = std::env::temp_dir().join(format!("bfp-play-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        let mut r = Recorder::create(
            &path,
            RecorderOptions {
                block_when_full: true,
                ..RecorderOptions::default()
            },
        )
        .unwrap();
        let ids: Vec<_> = channels
            .iter()
            .map(|(t, ty, q, _)| r.add_topic_raw(t, ty, String::new(), None, *q).unwrap())
            .collect();
        let mut all: Vec<(u64, usize, u8)> = Vec::new();
        for (c, (_, _, _, m)) in channels.iter().enumerate() {
            all.extend(m.iter().map(|&(t, b)| (t, c, b)));
        }
        // In log-time order within the file, as the node writes them.
        all.sort_by_key(|x| x.0);
        for (t, c, b) in all {
            assert!(r.record_payload(ids[c], t, t, vec![0, 1, 0, 0, b, b]));
        }
        r.finish().unwrap();
        path
    }

    use crate::record::OfferedQos;
    const REL: OfferedQos = OfferedQos::Reliable { depth: 1000 };

    #[test]
    fn files_merge_by_log_time_ties_in_file_order_and_topics_filter() {
        let a = write(
            "merge-a.mcap",
            &[
                ("/a", "std_msgs/msg/String", REL, &[(10, 1), (30, 3)]),
                ("/clock", "rosgraph_msgs/msg/Clock", REL, &[(10, 9)]),
            ],
        );
        let b = write(
            "merge-b.mcap",
            &[(
                "/b",
                "std_msgs/msg/UInt8",
                OfferedQos::BestEffort { depth: 5 },
                &[(5, 0), (10, 2), (40, 4)],
            )],
        );
        let rec = Recording::load(&[a.clone(), b.clone()], &[], false).unwrap();
        let order: Vec<(u64, u8)> = rec
            .messages
            .iter()
            .map(|m| (m.log_time, m.body[0]))
            .collect();
        assert_eq!(
            order,
            [(5, 0), (10, 1), (10, 9), (10, 2), (30, 3), (40, 4)],
            "by log time; at 10 ns file a (its records in file order) before file b"
        );
        // The body after the encapsulation header, as recorded.
        assert_eq!(&rec.messages[0].body[..], &[0, 0]);
        let b_topic = &rec.topics[rec.messages[0].topic];
        assert_eq!(b_topic.name, "/b");
        assert_eq!(b_topic.type_name, "std_msgs/msg/UInt8");
        assert_eq!(
            b_topic.qos,
            PlayQos {
                reliable: false,
                transient_local: false,
                depth: Some(5)
            }
        );
        // --clock leaves a recorded /clock out; --topics keeps the named.
        let rec = Recording::load(&[a.clone(), b.clone()], &[], true).unwrap();
        assert!(rec.topics.iter().all(|t| t.name != "/clock"));
        assert_eq!(rec.messages.len(), 5);
        let rec = Recording::load(&[a.clone(), b.clone()], &["/b".to_string()], false).unwrap();
        assert_eq!(rec.topics.len(), 1);
        assert_eq!(
            rec.messages.iter().map(|m| m.log_time).collect::<Vec<_>>(),
            [5, 10, 40]
        );
        let e = Recording::load(&[a, b], &["/nope".to_string()], false).unwrap_err();
        assert_eq!(
            e,
            "--topics /nope: not in the recording (its topics: /a /b /clock)"
        );
    }

    #[test]
    fn bad_files_are_refused_naming_the_file_and_the_problem() {
        let good = write(
            "bad-good.mcap",
            &[("/a", "std_msgs/msg/String", REL, &[(1, 1), (2, 2)])],
        );
        let dir = good.parent().unwrap().to_path_buf();
        let missing = dir.join("bad-missing.mcap");
        let e = Recording::load(std::slice::from_ref(&missing), &[], false).unwrap_err();
        assert!(e.starts_with(&format!("{}: ", missing.display())), "{e}");
        let bytes = std::fs::read(&good).unwrap();
        let truncated = dir.join("bad-truncated.mcap");
        std::fs::write(&truncated, &bytes[..bytes.len() - 40]).unwrap();
        let e = Recording::load(std::slice::from_ref(&truncated), &[], false).unwrap_err();
        assert!(
            e.starts_with(&format!(
                "{}: not a readable MCAP file",
                truncated.display()
            )),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
        let other = write(
            "bad-type.mcap",
            &[("/a", "std_msgs/msg/UInt8", REL, &[(3, 3)])],
        );
        let e = Recording::load(&[good.clone(), other], &[], false).unwrap_err();
        assert!(
            e.ends_with(
                "topic /a is std_msgs/msg/UInt8 here but std_msgs/msg/String in an earlier file"
            ),
            "{e}"
        );
        assert_eq!(
            Recording::load(&[], &[], false).unwrap_err(),
            "no recording given"
        );
    }

    #[test]
    fn type_names_split_as_ros2_client_wants() {
        assert_eq!(
            type_parts("sensor_msgs/msg/JointState").unwrap(),
            ("sensor_msgs".to_string(), "JointState".to_string())
        );
        assert_eq!(type_parts("std_msgs/Header").unwrap().1, "Header");
        assert!(type_parts("").is_err());
        assert!(type_parts("a/srv/B/C").is_err());
    }

    #[test]
    fn the_final_line_names_every_topic() {
        let r = PlayReport {
            per_topic: BTreeMap::from([("/a".to_string(), 3), ("/b".to_string(), 0)]),
            clock: 5,
            failed: 0,
            passes: 2,
            interrupted: true,
        };
        assert_eq!(
            r.line(),
            "bfp play: sent 3 messages (/a 3, /b 0), 5 on /clock, 2 passes, stopped by a signal"
        );
    }
}
