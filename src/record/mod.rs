//! Recording to MCAP files laid out as rosbag2 writes them, and reading them
//! back. This module knows the file layout, not the messages: a type it
//! records is [`Recordable`] (its name, schema and CDR bytes come from the
//! type; the node's messages are, in `crate::ros::msgs`). Nothing here
//! imports the ROS layer; the ROS layer uses this one (the node's
//! recordings, `bfp analyze`).
//!
//! Layout (the rosbag2 MCAP storage plugin's): header profile `ros2`;
//! schemas `pkg/msg/Type` in `ros2msg` encoding with every dependency
//! ([`Recordable::schema`]); channels in `cdr` encoding with the
//! `offered_qos_profiles` metadata key (and `topic_type_hash` where the
//! type's hash is known); payloads are CDR with the 4-byte encapsulation
//! header; log time = receipt time, publish time = the header stamp. Chunks
//! are zstd-compressed. [`Recorder::finish`] adds rosbag2's own description
//! of the bag, the `rosbag2` metadata record ([`rosbag2`]).
//!
//! Writing happens on a thread of its own behind a bounded channel: the
//! caller's hot path only serialises and `try_send`s. A full channel drops the
//! message and counts it ([`Recorder::dropped`]), never silently. The writer
//! closes a chunk (and hands it to the kernel) at least every
//! `flush_interval` and whenever it reaches `chunk_size`, so a SIGKILL loses
//! at most the messages of that interval (plus those still queued), never
//! what was flushed.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub mod recover;
pub mod rosbag2;

pub use recover::{recover, Recovery};
pub use rosbag2::{
    BagCounts, TopicCount, OFFERED_QOS_KEY, ROSBAG2_METADATA, SERIALIZED_METADATA_KEY,
    TOPIC_TYPE_HASH_KEY,
};

/// A message type a recording can hold.
pub trait Recordable {
    /// The ROS type name, `pkg/msg/Type`.
    const TYPE_NAME: &'static str;
    /// The `ros2msg` schema text: the type's `.msg` text and every
    /// dependency's, as rosbag2 writes it.
    fn schema() -> String;
    /// The CDR payload, with its 4-byte encapsulation header.
    fn cdr(&self) -> Result<Vec<u8>, String>;
    /// The type's RIHS01 hash (`RIHS01_<64 hex>`), if known: rosbag2 stores
    /// it on the channel and in its bag description.
    fn type_hash() -> Option<&'static str> {
        None
    }
}

/// Metadata record name under which the node stores its scene.
pub const SCENE_METADATA: &str = "bfp_force.scene";
/// Key of the params YAML inside [`SCENE_METADATA`].
pub const SCENE_PARAMS_KEY: &str = "params_yaml";
/// Key of the recording node's fully qualified name inside [`SCENE_METADATA`].
pub const SCENE_FQN_KEY: &str = "node";

/// Why recording or reading failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a readable MCAP file: {message}")]
    Mcap { path: PathBuf, message: String },
    #[error("recording: {0}")]
    Writer(String),
    #[error("{0}")]
    Refused(String),
    #[error("no schema text for type {0}")]
    UnknownType(String),
    #[error("serialising a {type_name}: {message}")]
    Serialise {
        type_name: &'static str,
        message: String,
    },
}

/// QoS a channel was offered with, for the `offered_qos_profiles` key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OfferedQos {
    /// Reliable, volatile, keep last `depth`.
    Reliable { depth: u32 },
    /// Reliable, transient local, keep last `depth` (latched: Stiffness).
    TransientLocal { depth: u32 },
    /// Best effort, volatile, keep last `depth`.
    BestEffort { depth: u32 },
}

impl OfferedQos {
    /// One profile in the YAML rosbag2 on Kilted writes (bag metadata
    /// version 9: policies by their rmw names, zero durations =
    /// unspecified; versions up to 8 wrote the rmw enum values as integers,
    /// which rosbag2 still reads).
    pub fn yaml(self) -> String {
        let (depth, reliability, durability) = match self {
            OfferedQos::Reliable { depth } => (depth, "reliable", "volatile"),
            OfferedQos::TransientLocal { depth } => (depth, "reliable", "transient_local"),
            OfferedQos::BestEffort { depth } => (depth, "best_effort", "volatile"),
        };
        format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: {durability}\n  \
             deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: automatic\n  \
             liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n"
        )
    }
}

/// Tuning of a recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecorderOptions {
    /// Messages the channel to the writer thread holds.
    pub capacity: usize,
    /// Uncompressed bytes after which a chunk is closed.
    pub chunk_size: u64,
    /// Longest time a message waits in an open chunk.
    pub flush_interval: Duration,
    /// zstd level.
    pub compression_level: u32,
    /// Wait for room instead of dropping (offline writing, no hot path).
    pub block_when_full: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            capacity: 65_536,
            chunk_size: 1 << 20,
            flush_interval: Duration::from_millis(250),
            compression_level: 3,
            block_when_full: false,
        }
    }
}

/// A channel of a recording, as [`Recorder::add_topic`] returns it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ChannelId(u16);

enum Command {
    Channel {
        id: u16,
        topic: String,
        type_name: String,
        schema: String,
        qos: String,
        type_hash: Option<String>,
    },
    Message {
        channel: u16,
        log_time: u64,
        publish_time: u64,
        payload: Vec<u8>,
    },
    Metadata {
        name: String,
        entries: BTreeMap<String, String>,
    },
    Finish,
}

/// What a finished recording holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub messages: u64,
    pub dropped: u64,
    pub chunks_flushed: u64,
    pub per_topic: BTreeMap<String, u64>,
}

/// An open recording (see the module doc).
pub struct Recorder {
    path: PathBuf,
    tx: SyncSender<Command>,
    block_when_full: bool,
    dropped: Arc<AtomicU64>,
    accepted: Arc<AtomicU64>,
    next_channel: u16,
    topics: HashMap<String, u16>,
    thread: Option<JoinHandle<Result<RecordSummary, RecordError>>>,
}

impl Recorder {
    /// Creates (truncates) `path` and starts the writer thread.
    pub fn create(path: &Path, options: RecorderOptions) -> Result<Recorder, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("bfp_force ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::new(file))
            .map_err(|e| RecordError::Mcap {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let (tx, rx) = mpsc::sync_channel(options.capacity.max(1));
        let dropped = Arc::new(AtomicU64::new(0));
        let owned = path.to_path_buf();
        let dropped_in_thread = dropped.clone();
        let thread = std::thread::Builder::new()
            .name("bfp-recorder".into())
            .spawn(move || write_loop(owned, writer, rx, options, dropped_in_thread))
            .map_err(|e| RecordError::Writer(format!("cannot start the writer thread: {e}")))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            tx,
            block_when_full: options.block_when_full,
            dropped,
            accepted: Arc::new(AtomicU64::new(0)),
            next_channel: 1,
            topics: HashMap::new(),
            thread: Some(thread),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Registers a topic of type `M` (fully qualified name, e.g. `/rig1/force/estimate`).
    pub fn add_topic<M: Recordable>(
        &mut self,
        topic: &str,
        qos: OfferedQos,
    ) -> Result<ChannelId, RecordError> {
        self.add_topic_raw(topic, M::TYPE_NAME, M::schema(), M::type_hash(), qos)
    }

    /// As [`Recorder::add_topic`], with the type given by its name, its
    /// `ros2msg` schema text and its RIHS01 hash if known.
    pub fn add_topic_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema: String,
        type_hash: Option<&str>,
        qos: OfferedQos,
    ) -> Result<ChannelId, RecordError> {
        if let Some(&id) = self.topics.get(topic) {
            return Ok(ChannelId(id));
        }
        let id = self.next_channel;
        self.next_channel += 1;
        // Registration must not be lost: block until the writer takes it.
        self.tx
            .send(Command::Channel {
                id,
                topic: topic.to_string(),
                type_name: type_name.to_string(),
                schema,
                qos: qos.yaml(),
                type_hash: type_hash.map(str::to_string),
            })
            .map_err(|_| RecordError::Writer("the writer thread has stopped".into()))?;
        self.topics.insert(topic.to_string(), id);
        Ok(ChannelId(id))
    }

    /// Queues one CDR payload (with its encapsulation header). Returns false,
    /// and counts it, when the queue is full or the writer has stopped.
    pub fn record_payload(
        &self,
        channel: ChannelId,
        log_time: u64,
        publish_time: u64,
        payload: Vec<u8>,
    ) -> bool {
        let command = Command::Message {
            channel: channel.0,
            log_time,
            publish_time,
            payload,
        };
        let sent = if self.block_when_full {
            self.tx.send(command).is_ok()
        } else {
            match self.tx.try_send(command) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            }
        };
        if sent {
            self.accepted.fetch_add(1, Ordering::Relaxed);
        } else {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        sent
    }

    /// Serialises `message` to CDR and queues it.
    pub fn record<M: Recordable>(
        &self,
        channel: ChannelId,
        log_time: u64,
        publish_time: u64,
        message: &M,
    ) -> Result<bool, RecordError> {
        let payload = message.cdr().map_err(|message| RecordError::Serialise {
            type_name: M::TYPE_NAME,
            message,
        })?;
        Ok(self.record_payload(channel, log_time, publish_time, payload))
    }

    /// Writes a metadata record (the scene, say); blocks until queued.
    pub fn metadata(
        &self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.tx
            .send(Command::Metadata {
                name: name.to_string(),
                entries,
            })
            .map_err(|_| RecordError::Writer("the writer thread has stopped".into()))
    }

    /// Messages dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Messages queued for writing.
    pub fn accepted(&self) -> u64 {
        self.accepted.load(Ordering::Relaxed)
    }

    /// Writes what is queued, rosbag2's description of the bag (the
    /// `rosbag2` metadata record: counts, start and duration are known only
    /// now), the summary section and the footer, and closes the file.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<RecordSummary, RecordError> {
        let Some(thread) = self.thread.take() else {
            return Err(RecordError::Writer("already finished".into()));
        };
        let _ = self.tx.send(Command::Finish);
        thread
            .join()
            .map_err(|_| RecordError::Writer("the writer thread panicked".into()))?
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            if let Err(e) = self.finish_inner() {
                tracing::error!("finishing the recording {}: {e}", self.path.display());
            }
        }
    }
}

/// The writer thread's state.
struct Sink {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    sequences: HashMap<u16, u32>,
    /// What rosbag2's description lists, by channel id.
    topics: BTreeMap<u16, TopicCount>,
    log_times: Option<(u64, u64)>,
    summary: RecordSummary,
}

impl Sink {
    fn error(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            message: e.to_string(),
        }
    }

    fn channel(
        &mut self,
        id: u16,
        topic: String,
        type_name: &str,
        schema: &str,
        qos: String,
        type_hash: Option<String>,
    ) -> Result<(), RecordError> {
        let schema_id = self
            .writer
            .add_schema(type_name, "ros2msg", schema.as_bytes())
            .map_err(|e| self.error(e))?;
        let mut metadata = BTreeMap::from([(OFFERED_QOS_KEY.to_string(), qos.clone())]);
        if let Some(hash) = &type_hash {
            metadata.insert(TOPIC_TYPE_HASH_KEY.to_string(), hash.clone());
        }
        self.writer
            .add_channel_with_id(id, schema_id, &topic, "cdr", &metadata)
            .map_err(|e| self.error(e))?;
        self.topics.insert(
            id,
            TopicCount {
                name: topic,
                type_name: type_name.to_string(),
                serialization_format: "cdr".to_string(),
                offered_qos_profiles: qos,
                type_hash: type_hash.unwrap_or_default(),
                messages: 0,
            },
        );
        Ok(())
    }

    /// Writes the `rosbag2` metadata record from what was written.
    fn rosbag2_metadata(&mut self) -> Result<(), RecordError> {
        let counts = BagCounts {
            file_name: file_name(&self.path),
            topics: self.topics.values().cloned().collect(),
            log_times: self.log_times,
        };
        let record = rosbag2::metadata_record(&counts).map_err(RecordError::Writer)?;
        self.writer
            .write_metadata(&record)
            .map_err(|e| self.error(e))
    }

    fn message(
        &mut self,
        channel: u16,
        log_time: u64,
        publish_time: u64,
        payload: &[u8],
    ) -> Result<(), RecordError> {
        let sequence = self.sequences.entry(channel).or_insert(0);
        *sequence = sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time,
            publish_time,
        };
        self.writer
            .write_to_known_channel(&header, payload)
            .map_err(|e| self.error(e))?;
        self.summary.messages += 1;
        self.log_times = Some(match self.log_times {
            None => (log_time, log_time),
            Some((first, last)) => (first.min(log_time), last.max(log_time)),
        });
        if let Some(t) = self.topics.get_mut(&channel) {
            t.messages += 1;
            *self.summary.per_topic.entry(t.name.clone()).or_insert(0) += 1;
        }
        Ok(())
    }
}

/// How long the writer thread sleeps when its queue is empty.
const POLL_INTERVAL: Duration = Duration::from_millis(5);

fn write_loop(
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    rx: Receiver<Command>,
    options: RecorderOptions,
    dropped: Arc<AtomicU64>,
) -> Result<RecordSummary, RecordError> {
    if !options.block_when_full {
        // A live recording: its chunks' compression waits for an idle core,
        // the queue in front absorbs the wait (offline writers block instead).
        background_priority();
    }
    let mut sink = Sink {
        summary: RecordSummary {
            path: path.clone(),
            ..RecordSummary::default()
        },
        path,
        writer,
        sequences: HashMap::new(),
        topics: BTreeMap::new(),
        log_times: None,
    };
    let mut last_flush = Instant::now();
    let mut unflushed = 0u64;
    loop {
        // The queue is polled, not waited on: a sender then never has to
        // wake this thread (at 5 kHz that was 15 000 wake-ups a second,
        // each a context switch beside the node's sample path on a small
        // machine); it takes what came in the last few milliseconds at once.
        let command = match rx.try_recv() {
            Ok(c) => Some(c),
            Err(TryRecvError::Disconnected) => Some(Command::Finish),
            Err(TryRecvError::Empty) => {
                let wait = options.flush_interval.saturating_sub(last_flush.elapsed());
                let nap = wait.min(POLL_INTERVAL);
                if !nap.is_zero() {
                    std::thread::sleep(nap);
                }
                None
            }
        };
        match command {
            Some(Command::Channel {
                id,
                topic,
                type_name,
                schema,
                qos,
                type_hash,
            }) => sink.channel(id, topic, &type_name, &schema, qos, type_hash)?,
            Some(Command::Message {
                channel,
                log_time,
                publish_time,
                payload,
            }) => {
                sink.message(channel, log_time, publish_time, &payload)?;
                unflushed += 1;
            }
            Some(Command::Metadata { name, entries }) => {
                let record = mcap::records::Metadata {
                    name,
                    metadata: entries,
                };
                sink.writer
                    .write_metadata(&record)
                    .map_err(|e| sink.error(e))?;
            }
            Some(Command::Finish) => {
                // Take what is still queued, then close the file properly.
                while let Ok(c) = rx.try_recv() {
                    if let Command::Message {
                        channel,
                        log_time,
                        publish_time,
                        payload,
                    } = c
                    {
                        sink.message(channel, log_time, publish_time, &payload)?;
                    }
                }
                sink.rosbag2_metadata()?;
                sink.writer.finish().map_err(|e| sink.error(e))?;
                sink.summary.dropped = dropped.load(Ordering::Relaxed);
                return Ok(sink.summary);
            }
            None => {}
        }
        if last_flush.elapsed() >= options.flush_interval {
            if unflushed > 0 {
                sink.writer.flush().map_err(|e| sink.error(e))?;
                sink.summary.chunks_flushed += 1;
                unflushed = 0;
            }
            last_flush = Instant::now();
        }
    }
}

/// The last component of `path`, as rosbag2 names a bag's files.
pub(crate) fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// One message read from a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct BagMessage {
    pub topic: String,
    /// Schema name, `pkg/msg/Type`.
    pub type_name: String,
    pub log_time: u64,
    pub publish_time: u64,
    /// CDR payload with its encapsulation header.
    pub data: Vec<u8>,
}

/// The messages and metadata of an MCAP file, in file order.
#[derive(Clone, Debug, Default)]
pub struct Bag {
    pub messages: Vec<BagMessage>,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Bag {
    /// Reads a whole MCAP file (rosbag2's or the node's). Truncated or
    /// corrupt files are an error naming what went wrong.
    pub fn read(path: &Path) -> Result<Bag, RecordError> {
        let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |message: String| RecordError::Mcap {
            path: path.to_path_buf(),
            message,
        };
        if bytes.len() < 8 || &bytes[..8] != b"\x89MCAP0\r\n" {
            return Err(bad("no MCAP magic at the start".into()));
        }
        let mut bag = Bag::default();
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut channels: HashMap<u16, (String, u16)> = HashMap::new();
        let reader = mcap::read::ChunkFlattener::new(&bytes).map_err(|e| bad(e.to_string()))?;
        let mut saw_footer = false;
        for record in reader {
            let record = record.map_err(|e| bad(format!("{e} (truncated or corrupt: `bfp recover IN.mcap OUT.mcap` rewrites a recording killed before it finished)")))?;
            use mcap::records::Record;
            match record {
                Record::Schema { header, .. } => {
                    schemas.insert(header.id, header.name.clone());
                }
                Record::Channel(c) => {
                    channels.insert(c.id, (c.topic.clone(), c.schema_id));
                }
                Record::Message { header, data } => {
                    let (topic, schema_id) = channels.get(&header.channel_id).ok_or_else(|| {
                        bad(format!("message on unknown channel {}", header.channel_id))
                    })?;
                    bag.messages.push(BagMessage {
                        topic: topic.clone(),
                        type_name: schemas.get(schema_id).cloned().unwrap_or_default(),
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.into_owned(),
                    });
                }
                Record::Metadata(m) => {
                    bag.metadata.insert(m.name.clone(), m.metadata.clone());
                }
                Record::Footer(_) => saw_footer = true,
                _ => {}
            }
        }
        if !saw_footer {
            return Err(bad(
                "no footer: the file is truncated (`bfp recover IN.mcap OUT.mcap` makes it whole)"
                    .into(),
            ));
        }
        Ok(bag)
    }

    /// The fully qualified name of the node that recorded the scene, if stored.
    pub fn scene_node(&self) -> Option<&str> {
        self.metadata
            .get(SCENE_METADATA)
            .and_then(|m| m.get(SCENE_FQN_KEY))
            .map(String::as_str)
    }

    /// The params YAML the node stored, if any.
    pub fn scene_yaml(&self) -> Option<&str> {
        self.metadata
            .get(SCENE_METADATA)
            .and_then(|m| m.get(SCENE_PARAMS_KEY))
            .map(String::as_str)
    }
}

/// Puts the calling thread under SCHED_IDLE: the node's table builder,
/// calibration and live recording writer (whose zstd workers inherit it). The
/// first two do tens of milliseconds of work at a time; at normal priority
/// (and at nice 19 too: the EEVDF scheduler lets a running task finish its
/// slice, about 3 ms, before a woken one preempts it) each burst holds the
/// sample path's threads off the CPU on a 2-core machine. Measured with `bfp
/// load` at 1 kHz: a 1 Hz stiffness report under a noisy pressure doubled the
/// p99 latency. A SCHED_IDLE thread is preempted at once by any normal one
/// and still gets the idle time, which is most of it.
pub fn background_priority() {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `param` outlives the call; pid 0 is the calling thread
        // (scheduling policy is per thread on Linux).
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
        if rc != 0 {
            tracing::debug!(
                "could not lower the priority of {:?}: {}",
                std::thread::current().name(),
                std::io::Error::last_os_error()
            );
        }
    }
}
