//! rosbag2's own description of a bag, stored inside the MCAP file.
//!
//! rosbag2's MCAP storage plugin (`rosbag2_storage_mcap`, `update_metadata`)
//! writes a Metadata record named `rosbag2` whose one key,
//! `serialized_metadata`, holds `YAML::Dump` of its `BagMetadata`
//! (`rosbag2_storage/yaml.hpp`): the same map a bag folder's `metadata.yaml`
//! holds under `rosbag2_bagfile_information`, without that wrapper. `ros2 bag
//! info` and `ros2 bag play` on a bare `.mcap` read it (with the Statistics
//! record and the channels) when there is no `metadata.yaml` beside the file.
//! Version 9 is what Kilted writes: QoS policies as names (`keep_last`,
//! `reliable`), `offered_qos_profiles` a YAML sequence (not a string as in
//! versions 4 to 8), `type_description_hash` and `ros_distro` present.

use std::collections::BTreeMap;

use serde::Serialize;

/// Name of the Metadata record rosbag2 reads.
pub const ROSBAG2_METADATA: &str = "rosbag2";
/// Its one key.
pub const SERIALIZED_METADATA_KEY: &str = "serialized_metadata";
/// Channel metadata key of the type's RIHS01 hash (rosbag2's `create_topic`).
pub const TOPIC_TYPE_HASH_KEY: &str = "topic_type_hash";
/// Channel metadata key of the QoS the publishers offered.
pub const OFFERED_QOS_KEY: &str = "offered_qos_profiles";
/// The `BagMetadata` version rosbag2 on Kilted writes.
pub const BAG_METADATA_VERSION: u32 = 9;

/// One topic of a bag, as its description lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicCount {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub serialization_format: String,
    /// The channel's `offered_qos_profiles` text (a YAML sequence, or empty).
    pub offered_qos_profiles: String,
    /// RIHS01 hash, empty when unknown (as rosbag2 writes it then).
    pub type_hash: String,
    pub messages: u64,
}

/// What the description says of the whole file.
#[derive(Clone, Debug, PartialEq)]
pub struct BagCounts {
    /// The file's name (rosbag2 writes it relative to the bag folder).
    pub file_name: String,
    pub topics: Vec<TopicCount>,
    /// Earliest and latest log time, ns since the epoch; `None` without messages.
    pub log_times: Option<(u64, u64)>,
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicMetadata {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    serialization_format: String,
    offered_qos_profiles: serde_yaml_ng::Value,
    type_description_hash: String,
}

#[derive(Serialize)]
struct TopicInformation {
    topic_metadata: TopicMetadata,
    message_count: u64,
}

#[derive(Serialize)]
struct FileInformation {
    path: String,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

/// Field order is yaml-cpp's in `convert<BagMetadata>::encode`.
#[derive(Serialize)]
struct BagMetadata {
    version: u32,
    storage_identifier: &'static str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicInformation>,
    compression_format: &'static str,
    compression_mode: &'static str,
    relative_file_paths: Vec<String>,
    files: Vec<FileInformation>,
    custom_data: Option<BTreeMap<String, String>>,
    ros_distro: String,
}

/// The `serialized_metadata` YAML of a bag with these counts. A channel
/// whose QoS text is not YAML is an error naming the topic.
pub fn serialized_metadata(counts: &BagCounts) -> Result<String, String> {
    // rosbag2 starts from time_point::max() and lowers it with each message,
    // so a bag without messages says so.
    let (start, end) = counts
        .log_times
        .unwrap_or((i64::MAX as u64, i64::MAX as u64));
    let duration = end.saturating_sub(start);
    let message_count = counts.topics.iter().map(|t| t.messages).sum();
    let mut topics = Vec::with_capacity(counts.topics.len());
    for t in &counts.topics {
        let qos = if t.offered_qos_profiles.trim().is_empty() {
            serde_yaml_ng::Value::Sequence(Vec::new())
        } else {
            serde_yaml_ng::from_str(&t.offered_qos_profiles)
                .map_err(|e| format!("{}: offered_qos_profiles is not YAML: {e}", t.name))?
        };
        topics.push(TopicInformation {
            topic_metadata: TopicMetadata {
                name: t.name.clone(),
                type_name: t.type_name.clone(),
                serialization_format: t.serialization_format.clone(),
                offered_qos_profiles: qos,
                type_description_hash: t.type_hash.clone(),
            },
            message_count: t.messages,
        });
    }
    let metadata = BagMetadata {
        version: BAG_METADATA_VERSION,
        storage_identifier: "mcap",
        duration: Nanoseconds {
            nanoseconds: duration,
        },
        starting_time: SinceEpoch {
            nanoseconds_since_epoch: start,
        },
        message_count,
        topics_with_message_count: topics,
        // Chunk compression is the storage plugin's own: rosbag2 leaves
        // these empty unless it compresses files or messages itself.
        compression_format: "",
        compression_mode: "",
        relative_file_paths: vec![counts.file_name.clone()],
        files: vec![FileInformation {
            path: counts.file_name.clone(),
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start,
            },
            duration: Nanoseconds {
                nanoseconds: duration,
            },
            message_count,
        }],
        custom_data: None,
        // rosbag2 stores the recording environment's ROS_DISTRO, empty when unset.
        ros_distro: std::env::var("ROS_DISTRO").unwrap_or_default(),
    };
    serde_yaml_ng::to_string(&metadata).map_err(|e| e.to_string())
}

/// The `rosbag2` Metadata record for these counts.
pub fn metadata_record(counts: &BagCounts) -> Result<mcap::records::Metadata, String> {
    Ok(mcap::records::Metadata {
        name: ROSBAG2_METADATA.to_string(),
        metadata: BTreeMap::from([(
            SERIALIZED_METADATA_KEY.to_string(),
            serialized_metadata(counts)?,
        )]),
    })
}
