//! `bfp recover` on recordings cut off at every chunk boundary and inside
//! chunks: the output is a complete file (the summary-based reader opens
//! it), holds exactly the messages of the whole chunks (plus, inside a cut
//! chunk, only an unbroken prefix of its messages), keeps the scene
//! metadata and describes itself as rosbag2 does; `bfp analyze` reads it.
//! Which message lies in which chunk is taken from the finished file's
//! chunk indexes, what was written from this test's own list.
#![cfg(feature = "ros")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use bfp_force::record::{
    recover, OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY,
};
use bfp_force::ros::msgs::{FluidPressure, Header, JointState, Time};
use bfp_force::scene::Params;

mod common;
use common::run_bfp as bfp;

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("recover", name)
}

/// A message as written: topic, log time, publish time, payload.
type Written = (String, u64, u64, Vec<u8>);

/// Pseudo-random positions so chunks compress as real data does (not to nothing).
fn position(i: u32) -> f64 {
    let mut x = u64::from(i).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    x ^= x >> 29;
    (x % 2_000_000) as f64 * 1e-12 - 1e-6
}

fn piezo(i: u32) -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 100 + (i / 1000) as i32,
                nanosec: (i % 1000) * 1_000_000,
            },
            "piezo",
        ),
        name: vec!["piezo".into()],
        position: vec![position(i)],
        velocity: vec![],
        effort: vec![],
    }
}

/// A session as the node records it (scene, a pressure every 100 samples,
/// piezo samples), in chunks of `chunk_size`; the messages written, in order.
fn write_session(path: &Path, params: &Params, n: u32, chunk_size: u64) -> Vec<Written> {
    let mut rec = Recorder::create(
        path,
        RecorderOptions {
            block_when_full: true,
            chunk_size,
            flush_interval: std::time::Duration::from_secs(3600),
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let p = rec
        .add_topic::<FluidPressure>("/pipette/pressure", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    let j = rec
        .add_topic::<JointState>("/piezo/position", OfferedQos::BestEffort { depth: 5 })
        .unwrap();
    rec.metadata(
        SCENE_METADATA,
        BTreeMap::from([(
            SCENE_PARAMS_KEY.to_string(),
            params.to_yaml("bfp_force_node"),
        )]),
    )
    .unwrap();
    let mut written = Vec::new();
    for i in 0..n {
        let log = 1_700_000_000_000_000_000 + u64::from(i) * 1_000_000;
        if i % 100 == 0 {
            let m = FluidPressure {
                header: Header::new(
                    Time {
                        sec: 100,
                        nanosec: 0,
                    },
                    "",
                ),
                fluid_pressure: params.pressure,
                variance: 0.0,
            };
            rec.record(p, log, 0, &m).unwrap();
            written.push((
                "/pipette/pressure".to_string(),
                log,
                0,
                bfp_force::ros::msgs::to_cdr(&m).unwrap(),
            ));
        }
        let m = piezo(i);
        let publish = m.header.stamp.to_nanos() as u64;
        rec.record(j, log, publish, &m).unwrap();
        written.push((
            "/piezo/position".to_string(),
            log,
            publish,
            bfp_force::ros::msgs::to_cdr(&m).unwrap(),
        ));
    }
    rec.finish().unwrap();
    written
}

/// The messages of a finished file through its summary (chunk indexes),
/// in file order; panics if there is no summary.
fn read_by_summary(bytes: &[u8]) -> Vec<Written> {
    let summary = mcap::Summary::read(bytes)
        .unwrap()
        .expect("a summary section");
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    let mut out = Vec::new();
    for c in &chunks {
        for m in summary.stream_chunk(bytes, c).unwrap() {
            let m = m.unwrap();
            out.push((
                m.channel.topic.clone(),
                m.log_time,
                m.publish_time,
                m.data.into_owned(),
            ));
        }
    }
    out
}

/// (start, end of the chunk record, number of messages in it) of every
/// chunk of a finished file, in file order.
fn chunk_layout(bytes: &[u8]) -> Vec<(u64, u64, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    chunks
        .iter()
        .map(|c| {
            let n = summary.stream_chunk(bytes, c).unwrap().count();
            (
                c.chunk_start_offset,
                c.chunk_start_offset + c.chunk_length,
                n,
            )
        })
        .collect()
}

/// The metadata records of a finished file: name -> entries (one each).
fn metadata(bytes: &[u8]) -> Vec<(String, BTreeMap<String, String>)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(bytes, i).unwrap();
            (m.name, m.metadata)
        })
        .collect()
}

#[test]
fn cut_at_every_chunk_boundary_and_inside_chunks_keeps_the_whole_chunks() {
    let d = dir("cuts");
    let whole = d.join("whole.mcap");
    let params = Params::default();
    let written = write_session(&whole, &params, 3000, 16 * 1024);
    let bytes = std::fs::read(&whole).unwrap();
    let layout = chunk_layout(&bytes);
    assert!(layout.len() > 10, "{} chunks", layout.len());
    assert_eq!(
        layout.iter().map(|c| c.2).sum::<usize>(),
        written.len(),
        "the chunks hold every message"
    );
    let scene = metadata(&bytes)
        .into_iter()
        .find(|(name, _)| name == SCENE_METADATA)
        .unwrap()
        .1;
    let scene_end = {
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let i = summary
            .metadata_indexes
            .iter()
            .find(|i| i.name == SCENE_METADATA)
            .unwrap();
        i.offset + i.length
    };
    let data_end = layout.last().unwrap().1;

    let mut cuts: Vec<u64> = vec![0, 8, 9, 20, scene_end - 1, scene_end];
    for &(start, end, _) in &layout {
        cuts.extend([
            start,
            start + 1,
            start + 40,
            (start + end) / 2,
            end - 1,
            end,
            end + 5,
        ]);
    }
    cuts.extend([data_end + 3, bytes.len() as u64 - 1]);
    cuts.sort();
    cuts.dedup();
    let mut with_partial = 0;
    for &cut in &cuts {
        let cut_path = d.join("cut.mcap");
        let out_path = d.join("recovered.mcap");
        std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();
        if cut < 8 {
            assert!(
                recover(&cut_path, &out_path).is_err(),
                "cut at {cut}: no magic"
            );
            continue;
        }
        let report = recover(&cut_path, &out_path).unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        let out = std::fs::read(&out_path).unwrap();
        let got = read_by_summary(&out);

        let complete: usize = layout.iter().filter(|c| c.1 <= cut).map(|c| c.2).sum();
        let torn = layout.iter().find(|c| c.0 < cut && cut < c.1);
        let at_most = complete + torn.map_or(0, |c| c.2);
        assert!(
            complete <= got.len() && got.len() <= at_most,
            "cut at {cut}: {} messages, whole chunks hold {complete}, at most {at_most}",
            got.len()
        );
        assert!(
            got[..] == written[..got.len()],
            "cut at {cut}: not the messages written, in order"
        );
        if torn.is_none() {
            assert_eq!(
                got.len(),
                complete,
                "cut at {cut}: exactly the whole chunks"
            );
        }
        if got.len() > complete {
            with_partial += 1;
        }
        assert_eq!(report.messages as usize, got.len());
        assert_eq!(report.partial_chunk_messages as usize, got.len() - complete);
        assert_eq!(
            report.per_topic.values().sum::<u64>() as usize,
            got.len(),
            "cut at {cut}"
        );
        assert_eq!(report.input_bytes, cut);
        // Only the end magic cut off: the footer is whole, nothing is lost.
        let footer_whole = cut as usize >= bytes.len() - 8;
        assert_eq!(report.finished, footer_whole, "cut at {cut}");
        assert!(report.bytes_dropped <= cut, "cut at {cut}");
        if let Some(last) = got.last() {
            assert_eq!(report.log_times, Some((got[0].1, last.1)));
        }

        let metas = metadata(&out);
        let scenes: Vec<_> = metas.iter().filter(|m| m.0 == SCENE_METADATA).collect();
        if cut >= scene_end {
            assert_eq!(scenes.len(), 1, "cut at {cut}: the scene survives");
            assert_eq!(scenes[0].1, scene);
        } else {
            assert!(scenes.is_empty(), "cut at {cut}: no scene was whole");
        }
        // A fresh description, of this file's messages.
        let rosbag2: Vec<_> = metas.iter().filter(|m| m.0 == "rosbag2").collect();
        assert_eq!(rosbag2.len(), 1, "cut at {cut}");
        let yaml: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(&rosbag2[0].1["serialized_metadata"]).unwrap();
        assert_eq!(yaml["message_count"], got.len() as u64, "cut at {cut}");
        assert_eq!(yaml["relative_file_paths"][0], "recovered.mcap");
        for t in yaml["topics_with_message_count"].as_sequence().unwrap() {
            let name = t["topic_metadata"]["name"].as_str().unwrap();
            let n = got.iter().filter(|m| m.0 == name).count();
            assert_eq!(t["message_count"], n as u64, "cut at {cut}: {name}");
        }
    }
    eprintln!(
        "{} cuts over {} chunks; {with_partial} gave messages from the torn chunk",
        cuts.len(),
        layout.len()
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_cut_inside_a_large_chunk_keeps_the_prefix_that_still_decompresses() {
    let d = dir("large");
    let whole = d.join("whole.mcap");
    // One chunk of about 1 MiB uncompressed: zstd blocks of 128 KiB, so a
    // cut late in the chunk leaves whole blocks to decode.
    let written = write_session(&whole, &Params::default(), 8000, 1 << 30);
    let bytes = std::fs::read(&whole).unwrap();
    let layout = chunk_layout(&bytes);
    let (start, end, n) = *layout.iter().max_by_key(|c| c.2).unwrap();
    assert!(n > 7000, "{n} messages in the large chunk");
    let before: usize = layout.iter().filter(|c| c.1 <= start).map(|c| c.2).sum();
    let cut = start + (end - start) * 9 / 10;
    let cut_path = d.join("cut.mcap");
    let out_path = d.join("out.mcap");
    std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();
    let report = recover(&cut_path, &out_path).unwrap();
    let got = read_by_summary(&std::fs::read(&out_path).unwrap());
    assert!(
        got[..] == written[..got.len()],
        "a prefix of what was written"
    );
    assert!(
        got.len() > before + n / 2,
        "only {} of the torn chunk's {n} messages",
        got.len() - before
    );
    assert!(got.len() < before + n);
    assert_eq!(report.partial_chunk_messages as usize, got.len() - before);
    assert_eq!(report.bytes_dropped, cut - start);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn zeros_after_a_power_loss_are_dropped_with_the_torn_chunk() {
    let d = dir("zeros");
    let whole = d.join("whole.mcap");
    let written = write_session(&whole, &Params::default(), 2000, 16 * 1024);
    let bytes = std::fs::read(&whole).unwrap();
    let layout = chunk_layout(&bytes);
    let (_, end, _) = layout[layout.len() / 2];
    let complete: usize = layout.iter().filter(|c| c.1 <= end).map(|c| c.2).sum();
    // The file's length reached the disk, its last pages did not.
    let mut cut = bytes[..end as usize].to_vec();
    cut.extend(std::iter::repeat_n(0u8, 8192));
    let cut_path = d.join("cut.mcap");
    std::fs::write(&cut_path, &cut).unwrap();
    let out_path = d.join("out.mcap");
    let report = recover(&cut_path, &out_path).unwrap();
    let got = read_by_summary(&std::fs::read(&out_path).unwrap());
    assert!(got[..] == written[..complete]);
    assert!(report.bytes_dropped >= 8192, "{report:?}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_finished_file_recovers_to_the_same_messages() {
    let d = dir("finished");
    let whole = d.join("whole.mcap");
    let written = write_session(&whole, &Params::default(), 2500, 16 * 1024);
    let out_path = d.join("again.mcap");
    let out = bfp(&[
        "recover",
        whole.to_str().unwrap(),
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(&format!("{} messages", written.len())),
        "{text}"
    );
    assert!(text.contains("nothing dropped"), "{text}");
    assert!(text.contains(SCENE_METADATA), "{text}");
    let pressures = written
        .iter()
        .filter(|m| m.0 == "/pipette/pressure")
        .count();
    assert!(
        text.lines()
            .any(|l| l.split_whitespace().collect::<Vec<_>>()
                == ["/pipette/pressure", &pressures.to_string()]),
        "{text}"
    );
    let original = std::fs::read(&whole).unwrap();
    let again = std::fs::read(&out_path).unwrap();
    assert!(read_by_summary(&again) == written);
    assert!(read_by_summary(&original) == written);
    assert_eq!(
        metadata(&again)
            .into_iter()
            .filter(|m| m.0 == SCENE_METADATA)
            .collect::<Vec<_>>(),
        metadata(&original)
            .into_iter()
            .filter(|m| m.0 == SCENE_METADATA)
            .collect::<Vec<_>>()
    );
    // The same channels (ids, topics, QoS, hashes) and schemas.
    let (a, b) = (
        mcap::Summary::read(&original).unwrap().unwrap(),
        mcap::Summary::read(&again).unwrap().unwrap(),
    );
    assert_eq!(a.channels, b.channels);
    let report = recover(&whole, &d.join("third.mcap")).unwrap();
    assert!(report.finished && report.bytes_dropped == 0 && report.stopped.is_none());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bfp_analyze_reads_a_recovered_recording() {
    let d = dir("analyze");
    let whole = d.join("whole.mcap");
    let params = Params::default();
    let written = write_session(&whole, &params, 1500, 16 * 1024);
    let bytes = std::fs::read(&whole).unwrap();
    let layout = chunk_layout(&bytes);
    let (start, end, _) = layout[layout.len() * 2 / 3];
    let cut = (start + end) / 2;
    let cut_path = d.join("killed.mcap");
    std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();
    // A cut file is refused by analyze, and says how to fix it.
    let refused = bfp(&["analyze", cut_path.to_str().unwrap(), "--json"]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("bfp recover"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );

    let out_path = d.join("recovered.mcap");
    let out = bfp(&[
        "recover",
        cut_path.to_str().unwrap(),
        out_path.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let piezo = report["per_topic"]["/piezo/position"].as_u64().unwrap();
    let complete: usize = layout.iter().filter(|c| c.1 <= cut).map(|c| c.2).sum();
    let expected_piezo = written[..complete]
        .iter()
        .filter(|m| m.0 == "/piezo/position")
        .count() as u64;
    assert!(piezo >= expected_piezo && piezo < 1500, "{report}");

    let analysis = bfp(&[
        "analyze",
        out_path.to_str().unwrap(),
        "--tier",
        "linear",
        "--json",
    ]);
    assert!(
        analysis.status.success(),
        "{}",
        String::from_utf8_lossy(&analysis.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&analysis.stdout).unwrap();
    assert_eq!(summary["samples"], piezo, "{summary}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn errors_exit_2_with_one_line() {
    let d = dir("errors");
    let whole = d.join("whole.mcap");
    write_session(&whole, &Params::default(), 200, 16 * 1024);
    let text = d.join("notes.txt");
    std::fs::write(&text, "not a recording\n").unwrap();
    let empty = d.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let w = whole.to_str().unwrap();
    let same_spelled_otherwise = format!("{}/./whole.mcap", d.display());
    let missing_dir = d.join("no/such/dir/out.mcap");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                d.join("missing.mcap").display().to_string(),
                d.join("o1.mcap").display().to_string(),
            ],
            "missing.mcap",
        ),
        (
            vec![
                text.display().to_string(),
                d.join("o2.mcap").display().to_string(),
            ],
            "not a readable MCAP file",
        ),
        (
            vec![
                empty.display().to_string(),
                d.join("o3.mcap").display().to_string(),
            ],
            "not a readable MCAP file",
        ),
        (
            vec![w.to_string(), w.to_string()],
            "the output is the input",
        ),
        (
            vec![w.to_string(), same_spelled_otherwise],
            "the output is the input",
        ),
        (
            vec![w.to_string(), missing_dir.display().to_string()],
            "does not exist",
        ),
        (vec![w.to_string()], "required arguments"),
    ];
    let before = std::fs::read(&whole).unwrap();
    for (args, says) in cases {
        let mut full = vec!["recover"];
        full.extend(args.iter().map(String::as_str));
        let out = bfp(&full);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("bfp: ") && err.contains(says),
            "{args:?}: {err}"
        );
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        before,
        "the input is never written"
    );
    assert!(!missing_dir.exists());
    for o in ["o1.mcap", "o2.mcap", "o3.mcap"] {
        assert!(!d.join(o).exists(), "{o} written for a refused input");
    }
    std::fs::remove_dir_all(&d).ok();
}
