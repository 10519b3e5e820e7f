//! Rewrites a recording that was cut off (SIGKILL, power loss: no summary,
//! no footer, perhaps half a chunk at the end) into a complete file, as
//! `mcap recover` does, plus rosbag2's description of what was kept.
//!
//! The recorder closes a chunk at least every `flush_interval`, so a cut
//! file is a run of whole records followed by a torn one. Kept: every
//! schema, channel, metadata record (the scene `bfp analyze` needs) and
//! attachment, and every message of every whole chunk whose CRC holds; then,
//! if the file was cut inside a chunk, the messages that still decompress
//! from that chunk's first bytes (zstd decodes a prefix of its input; a
//! record is kept only when it is whole). A whole chunk that does not
//! decompress or fails its CRC ends the recovery there: what follows cannot
//! be trusted. The old `rosbag2` record, if any, is replaced by one that
//! counts what this file holds.

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::Serialize;

use super::rosbag2::{self, BagCounts, TopicCount, ROSBAG2_METADATA};
use super::{file_name, RecordError, OFFERED_QOS_KEY, TOPIC_TYPE_HASH_KEY};

/// What [`recover`] kept and dropped.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Recovery {
    pub input: PathBuf,
    pub output: PathBuf,
    /// Messages written to the output.
    pub messages: u64,
    /// Messages per topic (every channel, with or without messages).
    pub per_topic: BTreeMap<String, u64>,
    /// Earliest and latest log time kept, ns since the epoch.
    pub log_times: Option<(u64, u64)>,
    /// Whole chunks read.
    pub chunks: u64,
    /// Messages taken from the torn chunk at the end (included in `messages`).
    pub partial_chunk_messages: u64,
    /// Metadata record names kept, in file order (`rosbag2` is rewritten, not listed).
    pub metadata: Vec<String>,
    pub attachments: u64,
    /// Messages on a channel the file never declared (not written).
    pub orphan_messages: u64,
    /// Size of the input.
    pub input_bytes: u64,
    /// Bytes after the last whole record that could be used (a torn
    /// record or chunk, or what followed a corrupt chunk).
    pub bytes_dropped: u64,
    /// Why reading stopped before the footer, if it did.
    pub stopped: Option<String>,
    /// The input had its footer (it was finished; nothing was lost).
    pub finished: bool,
}

/// The top-level records of `bytes` (after the magic) that are whole: opcode,
/// offset of the record and length of its body; and why the walk ended short
/// of the end of the bytes, if it did.
fn whole_records(bytes: &[u8]) -> (Vec<(u8, usize, usize)>, Option<String>) {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_emit_chunks(true)
            .with_record_length_limit(bytes.len()),
    );
    let start = mcap::MAGIC.len();
    let mut fed = start;
    let mut offset = start;
    let mut records = Vec::new();
    let stop = loop {
        match reader.next_event() {
            None => break None,
            Some(Ok(LinearReadEvent::ReadRequest(want))) => {
                let n = want.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                records.push((opcode, offset, data.len()));
                offset += 1 + 8 + data.len();
                if opcode == op::FOOTER {
                    break None;
                }
            }
            Some(Err(e)) => break Some(e.to_string()),
        }
    };
    (records, stop)
}

/// The output being written and what it holds.
struct Rewriter {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u16, TopicCount>,
    report: Recovery,
}

impl Rewriter {
    fn error(&self, e: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            message: e.to_string(),
        }
    }

    fn take(&mut self, record: Record<'_>, partial: bool) -> Result<(), RecordError> {
        match record {
            // Schema 0 means none; a known id is a repeat (the summary's).
            Record::Schema { header, data }
                if header.id != 0 && !self.schemas.contains_key(&header.id) =>
            {
                self.writer
                    .add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                    .map_err(|e| self.error(e))?;
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                let schema_known = c.schema_id == 0 || self.schemas.contains_key(&c.schema_id);
                if schema_known && !self.channels.contains_key(&c.id) {
                    self.writer
                        .add_channel_with_id(
                            c.id,
                            c.schema_id,
                            &c.topic,
                            &c.message_encoding,
                            &c.metadata,
                        )
                        .map_err(|e| self.error(e))?;
                    self.report.per_topic.entry(c.topic.clone()).or_insert(0);
                    self.channels.insert(
                        c.id,
                        TopicCount {
                            type_name: self.schemas.get(&c.schema_id).cloned().unwrap_or_default(),
                            serialization_format: c.message_encoding,
                            offered_qos_profiles: c
                                .metadata
                                .get(OFFERED_QOS_KEY)
                                .cloned()
                                .unwrap_or_default(),
                            type_hash: c
                                .metadata
                                .get(TOPIC_TYPE_HASH_KEY)
                                .cloned()
                                .unwrap_or_default(),
                            name: c.topic,
                            messages: 0,
                        },
                    );
                }
            }
            Record::Message { header, data } => {
                let Some(channel) = self.channels.get_mut(&header.channel_id) else {
                    self.report.orphan_messages += 1;
                    return Ok(());
                };
                channel.messages += 1;
                *self
                    .report
                    .per_topic
                    .entry(channel.name.clone())
                    .or_insert(0) += 1;
                self.writer
                    .write_to_known_channel(&header, &data)
                    .map_err(|e| self.error(e))?;
                let t = header.log_time;
                self.report.log_times = Some(match self.report.log_times {
                    None => (t, t),
                    Some((first, last)) => (first.min(t), last.max(t)),
                });
                self.report.messages += 1;
                if partial {
                    self.report.partial_chunk_messages += 1;
                }
            }
            // The old `rosbag2` record is replaced at the end by a
            // description of this file.
            Record::Metadata(m) if m.name != ROSBAG2_METADATA => {
                self.writer.write_metadata(&m).map_err(|e| self.error(e))?;
                self.report.metadata.push(m.name);
            }
            Record::Attachment { header, data, .. } => {
                self.writer
                    .attach(&mcap::Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name,
                        media_type: header.media_type,
                        data,
                    })
                    .map_err(|e| self.error(e))?;
                self.report.attachments += 1;
            }
            // Indexes, statistics and the like describe the old file; the
            // writer makes its own.
            _ => {}
        }
        Ok(())
    }

    fn finish(mut self) -> Result<Recovery, RecordError> {
        let counts = BagCounts {
            file_name: file_name(&self.path),
            topics: self.channels.values().cloned().collect(),
            log_times: self.report.log_times,
        };
        let record = rosbag2::metadata_record(&counts).map_err(RecordError::Writer)?;
        self.writer
            .write_metadata(&record)
            .map_err(|e| self.error(e))?;
        self.writer.finish().map_err(|e| self.error(e))?;
        Ok(self.report)
    }
}

/// Refuses what would lose data or cannot work: `output` the same file as
/// `input`, or in a directory that does not exist.
fn check_paths(input: &Path, output: &Path) -> Result<(), RecordError> {
    let refused = |m: String| RecordError::Refused(m);
    let input_real = input.canonicalize().map_err(|source| RecordError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    let parent = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(refused(format!(
            "{}: the output's directory {} does not exist",
            output.display(),
            parent.display()
        )));
    }
    let output_real = match output.canonicalize() {
        Ok(p) => p,
        Err(_) => parent
            .canonicalize()
            .map(|p| p.join(output.file_name().unwrap_or_default()))
            .unwrap_or_else(|_| output.to_path_buf()),
    };
    if output_real == input_real {
        return Err(refused(format!(
            "{}: the output is the input; give another file (the input is only read)",
            output.display()
        )));
    }
    Ok(())
}

/// Rewrites `input` (a finished or cut-off MCAP file) into `output` (see the
/// module doc). An input that is not an MCAP file, or cannot be read, is an
/// error; a torn tail is not.
pub fn recover(input: &Path, output: &Path) -> Result<Recovery, RecordError> {
    check_paths(input, output)?;
    let bytes = std::fs::read(input).map_err(|source| RecordError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
        return Err(RecordError::Mcap {
            path: input.to_path_buf(),
            message: "no MCAP magic at the start".into(),
        });
    }
    let (records, walk_stop) = whole_records(&bytes);
    let body = |offset: usize, len: usize| &bytes[offset + 9..offset + 9 + len];

    let profile = match records.first() {
        Some(&(op::HEADER, offset, len)) => match mcap::parse_record(op::HEADER, body(offset, len))
        {
            Ok(Record::Header(h)) => h.profile,
            _ => "ros2".to_string(),
        },
        _ => "ros2".to_string(),
    };
    let file = File::create(output).map_err(|source| RecordError::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let writer = mcap::WriteOptions::new()
        .profile(profile)
        .library(concat!("bfp_force ", env!("CARGO_PKG_VERSION")))
        .compression(Some(mcap::Compression::Zstd))
        .create(BufWriter::new(file))
        .map_err(|e| RecordError::Mcap {
            path: output.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut out = Rewriter {
        path: output.to_path_buf(),
        writer,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        report: Recovery {
            input: input.to_path_buf(),
            output: output.to_path_buf(),
            input_bytes: bytes.len() as u64,
            ..Recovery::default()
        },
    };

    // The end of the last record used; what follows is dropped.
    let mut used_to = mcap::MAGIC.len();
    let mut stop = walk_stop;
    let mut corrupt = false;
    let known: HashSet<u8> = (op::HEADER..=op::DATA_END).collect();
    for &(opcode, offset, len) in &records {
        if !known.contains(&opcode) && opcode < 0x80 {
            // Not an MCAP record: zeros after a power loss, or garbage.
            stop = Some(format!(
                "no MCAP record at byte {offset} (opcode {opcode:#04x})"
            ));
            corrupt = true;
            break;
        }
        let data = body(offset, len);
        match opcode {
            op::FOOTER => {
                out.report.finished = true;
                used_to = bytes.len();
                break;
            }
            op::CHUNK => {
                let inner = match mcap::parse_record(opcode, data) {
                    Ok(Record::Chunk { header, data }) => {
                        mcap::read::ChunkReader::new(header, &data).and_then(|r| {
                            r.map(|x| x.map(Record::into_owned))
                                .collect::<Result<Vec<_>, _>>()
                        })
                    }
                    Ok(_) => unreachable!("a chunk opcode parses to a chunk"),
                    Err(e) => Err(e),
                };
                match inner {
                    Ok(inner) => {
                        for r in inner {
                            out.take(r, false)?;
                        }
                        out.report.chunks += 1;
                    }
                    Err(e) => {
                        stop = Some(format!("the chunk at byte {offset} is corrupt: {e}"));
                        corrupt = true;
                        break;
                    }
                }
            }
            _ => match mcap::parse_record(opcode, data) {
                Ok(r) => out.take(r, false)?,
                Err(e) => {
                    stop = Some(format!("the record at byte {offset} is corrupt: {e}"));
                    corrupt = true;
                    break;
                }
            },
        }
        used_to = offset + 9 + len;
    }

    // Cut inside a chunk: take the whole records its first bytes still hold.
    if !out.report.finished && !corrupt && bytes.get(used_to) == Some(&op::CHUNK) {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_record_length_limit(bytes.len()),
        );
        let tail = &bytes[used_to..];
        let mut fed = 0;
        let mut inner = Vec::new();
        while let Some(Ok(event)) = reader.next_event() {
            match event {
                LinearReadEvent::ReadRequest(want) => {
                    let n = want.min(tail.len() - fed);
                    reader.insert(n).copy_from_slice(&tail[fed..fed + n]);
                    reader.notify_read(n);
                    fed += n;
                }
                LinearReadEvent::Record { opcode, data } => {
                    match mcap::parse_record(opcode, data) {
                        Ok(r) => inner.push(r.into_owned()),
                        Err(_) => break,
                    }
                }
            }
        }
        for r in inner {
            out.take(r, true)?;
        }
    }
    out.report.bytes_dropped = (bytes.len() - used_to) as u64;
    out.report.stopped = if out.report.finished {
        None
    } else if corrupt {
        stop
    } else if used_to == bytes.len() {
        Some("the file ends between records, without its summary and footer".into())
    } else if bytes[used_to] == op::CHUNK {
        Some(format!(
            "cut off inside the chunk at byte {used_to}, which was never finished"
        ))
    } else {
        Some(format!(
            "cut off inside the record at byte {used_to} ({})",
            stop.unwrap_or_else(|| "torn".into())
        ))
    };
    out.finish()
}
