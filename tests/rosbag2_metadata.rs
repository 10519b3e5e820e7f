//! Every recording carries rosbag2's own description of the bag (the
//! `rosbag2` metadata record, `serialized_metadata` = BagMetadata YAML,
//! version 9 as Kilted writes it), and every channel its type's RIHS01 hash
//! (`topic_type_hash`). The YAML is parsed back and compared with what this
//! test wrote, counted here, not taken from the recorder.
#![cfg(feature = "ros")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use bfp_force::record::{OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY};
use bfp_force::ros::msgs::{FluidPressure, Header, JointState, RosMessage, Stiffness, Time};
use serde_yaml_ng::Value;

mod common;

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("rosbag2", name)
}

fn joint(i: u32) -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 50,
                nanosec: i,
            },
            "piezo",
        ),
        name: vec!["piezo".into()],
        position: vec![i as f64 * 1e-9],
        velocity: vec![],
        effort: vec![],
    }
}

fn pressure(p: f64) -> FluidPressure {
    FluidPressure {
        header: Header::new(
            Time {
                sec: 50,
                nanosec: 0,
            },
            "",
        ),
        fluid_pressure: p,
        variance: 0.0,
    }
}

/// The `rosbag2` records of a finished file, by the summary's metadata index.
fn rosbag2_records(bytes: &[u8]) -> Vec<BTreeMap<String, String>> {
    let summary = mcap::Summary::read(bytes).unwrap().expect("a summary");
    summary
        .metadata_indexes
        .iter()
        .filter(|i| i.name == "rosbag2")
        .map(|i| mcap::read::metadata(bytes, i).unwrap().metadata)
        .collect()
}

/// The one `rosbag2` record's `serialized_metadata`, parsed.
fn bag_metadata(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let records = rosbag2_records(&bytes);
    assert_eq!(records.len(), 1, "one rosbag2 record");
    let record = &records[0];
    assert_eq!(
        record.keys().collect::<Vec<_>>(),
        ["serialized_metadata"],
        "its one key"
    );
    serde_yaml_ng::from_str(&record["serialized_metadata"]).expect("YAML")
}

/// The keys of rosbag2's `convert<BagMetadata>::encode` (rosbag2_storage/yaml.hpp).
const BAG_KEYS: [&str; 12] = [
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
];

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v
        .as_mapping()
        .expect("a map")
        .keys()
        .map(|k| k.as_str().unwrap().to_string())
        .collect();
    k.sort();
    k
}

fn sorted(names: &[&str]) -> Vec<String> {
    let mut k: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    k.sort();
    k
}

/// The RIHS01 hash the installed Kilted package generated for `type_name`,
/// if the venv is there.
fn installed_hash(type_name: &str) -> Option<String> {
    let share = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/share");
    let mut parts = type_name.split('/');
    let (pkg, kind, name) = (parts.next()?, parts.next()?, parts.next()?);
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(share.join(pkg).join(kind).join(format!("{name}.json"))).ok()?,
    )
    .ok()?;
    json["type_hashes"]
        .as_array()?
        .iter()
        .find(|h| h["type_name"] == type_name)
        .map(|h| h["hash_string"].as_str().unwrap().to_string())
}

#[test]
fn a_recording_describes_itself_as_rosbag2_does() {
    let d = dir("whole");
    let path = d.join("session.mcap");
    let mut rec = Recorder::create(
        &path,
        RecorderOptions {
            block_when_full: true,
            chunk_size: 8 * 1024,
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let piezo = rec
        .add_topic::<JointState>("/rig/piezo/position", OfferedQos::Reliable { depth: 1000 })
        .unwrap();
    let pipette = rec
        .add_topic::<FluidPressure>("/rig/pipette/pressure", OfferedQos::BestEffort { depth: 5 })
        .unwrap();
    // Registered, never written: listed with 0 messages.
    rec.add_topic::<Stiffness>("/rig/stiffness", OfferedQos::TransientLocal { depth: 1 })
        .unwrap();
    rec.metadata(
        SCENE_METADATA,
        BTreeMap::from([(SCENE_PARAMS_KEY.to_string(), "n: {}\n".to_string())]),
    )
    .unwrap();
    // Log times out of order across topics, as receipt times are: the
    // description's start is the earliest, not the first written.
    let mut written: Vec<(&str, u64)> = Vec::new();
    for i in 0..3000u32 {
        let t = 1_700_000_000_000_000_000 + 1_000_000 * i as u64;
        rec.record(piezo, t, 0, &joint(i)).unwrap();
        written.push(("/rig/piezo/position", t));
        if i % 100 == 50 {
            let early = t - 40_000_000;
            rec.record(pipette, early, 0, &pressure(245.0 + i as f64))
                .unwrap();
            written.push(("/rig/pipette/pressure", early));
        }
    }
    rec.finish().unwrap();

    let meta = bag_metadata(&path);
    assert_eq!(keys(&meta), sorted(&BAG_KEYS));
    let first = written.iter().map(|w| w.1).min().unwrap();
    let last = written.iter().map(|w| w.1).max().unwrap();
    assert_eq!(meta["version"], 9);
    assert_eq!(meta["storage_identifier"], "mcap");
    assert_eq!(meta["message_count"], written.len() as u64);
    assert_eq!(meta["starting_time"]["nanoseconds_since_epoch"], first);
    assert_eq!(meta["duration"]["nanoseconds"], last - first);
    assert_eq!(meta["compression_format"], "");
    assert_eq!(meta["compression_mode"], "");
    assert_eq!(
        meta["relative_file_paths"],
        Value::from(vec!["session.mcap"])
    );
    let files = meta["files"].as_sequence().unwrap();
    assert_eq!(files.len(), 1);
    assert_eq!(files[0]["path"], "session.mcap");
    assert_eq!(files[0]["starting_time"]["nanoseconds_since_epoch"], first);
    assert_eq!(files[0]["duration"]["nanoseconds"], last - first);
    assert_eq!(files[0]["message_count"], written.len() as u64);
    assert!(meta["custom_data"].is_null() || meta["custom_data"].as_mapping().is_some());
    assert_eq!(
        meta["ros_distro"],
        std::env::var("ROS_DISTRO").unwrap_or_default().as_str()
    );

    // Topics: every channel, with its count, QoS and hash.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics = meta["topics_with_message_count"].as_sequence().unwrap();
    assert_eq!(topics.len(), 3);
    let expected: BTreeMap<&str, (&str, u64, &str, &str)> = BTreeMap::from([
        (
            "/rig/piezo/position",
            (JointState::TYPE_NAME, 1000, "reliable", "volatile"),
        ),
        (
            "/rig/pipette/pressure",
            (FluidPressure::TYPE_NAME, 5, "best_effort", "volatile"),
        ),
        (
            "/rig/stiffness",
            (Stiffness::TYPE_NAME, 1, "reliable", "transient_local"),
        ),
    ]);
    for t in topics {
        assert_eq!(
            keys(t),
            sorted(&["topic_metadata", "message_count"]),
            "{t:?}"
        );
        let m = &t["topic_metadata"];
        assert_eq!(
            keys(m),
            sorted(&[
                "name",
                "type",
                "serialization_format",
                "offered_qos_profiles",
                "type_description_hash"
            ])
        );
        let name = m["name"].as_str().unwrap();
        let (type_name, depth, reliability, durability) = expected[name];
        let count = written.iter().filter(|w| w.0 == name).count() as u64;
        assert_eq!(t["message_count"], count, "{name}");
        assert_eq!(m["type"], type_name);
        assert_eq!(m["serialization_format"], "cdr");
        // The profiles are the channel's, as a sequence (version 9).
        let channel = summary.channels.values().find(|c| c.topic == name).unwrap();
        let on_channel: Value =
            serde_yaml_ng::from_str(&channel.metadata["offered_qos_profiles"]).unwrap();
        assert_eq!(m["offered_qos_profiles"], on_channel, "{name}");
        let qos = m["offered_qos_profiles"].as_sequence().unwrap();
        assert_eq!(qos.len(), 1);
        assert_eq!(qos[0]["history"], "keep_last");
        assert_eq!(qos[0]["depth"], depth);
        assert_eq!(qos[0]["reliability"], reliability);
        assert_eq!(qos[0]["durability"], durability);
        assert_eq!(qos[0]["liveliness"], "automatic");
        assert_eq!(qos[0]["avoid_ros_namespace_conventions"], false);
        // The hash: on the channel and in the description, RIHS01, the
        // installed package's where the venv is.
        let hash = m["type_description_hash"].as_str().unwrap();
        assert_eq!(channel.metadata["topic_type_hash"], hash, "{name}");
        assert!(
            hash.len() == 71
                && hash.starts_with("RIHS01_")
                && hash[7..]
                    .chars()
                    .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()),
            "{name}: {hash}"
        );
        if let Some(installed) = installed_hash(type_name) {
            assert_eq!(hash, installed, "{type_name}");
        }
    }
    // And the Statistics record, which rosbag2's reader trusts over the
    // description, agrees.
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, written.len() as u64);
    assert_eq!(
        (stats.message_start_time, stats.message_end_time),
        (first, last)
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_recording_without_messages_says_so() {
    let d = dir("empty");
    let path = d.join("empty.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::default()).unwrap();
    rec.add_topic::<JointState>("/piezo/position", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    rec.finish().unwrap();
    let meta = bag_metadata(&path);
    assert_eq!(keys(&meta), sorted(&BAG_KEYS));
    assert_eq!(meta["message_count"], 0);
    assert_eq!(meta["duration"]["nanoseconds"], 0);
    // rosbag2 starts from time_point::max() and never lowered it.
    assert_eq!(
        meta["starting_time"]["nanoseconds_since_epoch"],
        i64::MAX as u64
    );
    let topics = meta["topics_with_message_count"].as_sequence().unwrap();
    assert_eq!(topics.len(), 1);
    assert_eq!(topics[0]["topic_metadata"]["name"], "/piezo/position");
    assert_eq!(topics[0]["message_count"], 0);
    assert_eq!(meta["files"][0]["message_count"], 0);

    // No topic at all: an empty list, still one record.
    let bare = d.join("bare.mcap");
    Recorder::create(&bare, RecorderOptions::default())
        .unwrap()
        .finish()
        .unwrap();
    let meta = bag_metadata(&bare);
    assert_eq!(meta["topics_with_message_count"], Value::Sequence(vec![]));
    assert_eq!(meta["message_count"], 0);
    std::fs::remove_dir_all(&d).ok();
}
