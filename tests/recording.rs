//! The recorder writes what rosbag2 would and reads it back; bad files are
//! clear errors. (The Python mcap-ros2-support checks run in tests/rclpy.)
#![cfg(feature = "ros")]

use std::collections::BTreeMap;
use std::time::Duration;

use bfp_force::record::{
    Bag, OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY,
};
use bfp_force::ros::msgs::{
    from_cdr, FluidPressure, Header, JointState, RosMessage, Time, SCHEMA_SEPARATOR,
};

fn joint(i: u32) -> JointState {
    JointState {
        header: Header::new(
            Time {
                sec: 10,
                nanosec: i * 1000,
            },
            "piezo",
        ),
        name: vec!["piezo".into()],
        position: vec![i as f64 * 1e-9],
        velocity: vec![],
        effort: vec![],
    }
}

#[test]
fn a_recording_reads_back_whole_with_schemas_and_scene() {
    let dir = std::env::temp_dir().join(format!("bfp-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("whole.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::default()).expect("create");
    let piezo = rec
        .add_topic::<JointState>("/piezo/position", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    let pressure = rec
        .add_topic::<FluidPressure>("/pipette/pressure", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    rec.metadata(
        SCENE_METADATA,
        BTreeMap::from([(
            SCENE_PARAMS_KEY.to_string(),
            "n:\n  ros__parameters: {}\n".to_string(),
        )]),
    )
    .unwrap();
    let n = 5000u32;
    for i in 0..n {
        let m = joint(i);
        assert!(rec
            .record(
                piezo,
                1_000 + i as u64,
                m.header.stamp.to_nanos() as u64,
                &m
            )
            .unwrap());
    }
    let p = FluidPressure {
        header: Header::new(
            Time {
                sec: 10,
                nanosec: 0,
            },
            "",
        ),
        fluid_pressure: 245.0,
        variance: 0.0,
    };
    assert!(rec.record(pressure, 999, 0, &p).unwrap());
    let summary = rec.finish().expect("finish");
    assert_eq!(summary.messages, n as u64 + 1);
    assert_eq!(summary.dropped, 0);

    let bag = Bag::read(&path).expect("read back");
    let piezo_msgs: Vec<_> = bag
        .messages
        .iter()
        .filter(|m| m.topic == "/piezo/position")
        .collect();
    assert_eq!(piezo_msgs.len(), n as usize);
    for (i, m) in piezo_msgs.iter().enumerate() {
        assert_eq!(m.type_name, "sensor_msgs/msg/JointState");
        assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR encapsulation header");
        let back: JointState = from_cdr(&m.data).expect("decodes");
        assert_eq!(back, joint(i as u32));
        assert_eq!(m.log_time, 1_000 + i as u64);
    }
    assert_eq!(bag.scene_yaml(), Some("n:\n  ros__parameters: {}\n"));

    // Schemas carry every dependency, rosbag2 style.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .unwrap();
    assert_eq!(header.profile, "ros2");
    for channel in summary.channels.values() {
        assert_eq!(channel.message_encoding, "cdr");
        assert!(channel.metadata.contains_key("offered_qos_profiles"));
        let schema = channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "ros2msg");
        let text = String::from_utf8(schema.data.to_vec()).unwrap();
        assert!(text.contains(&format!("{SCHEMA_SEPARATOR}\nMSG: std_msgs/Header\n")));
        assert!(text.contains(&format!(
            "{SCHEMA_SEPARATOR}\nMSG: builtin_interfaces/Time\n"
        )));
        assert!(
            text.starts_with(JointState::DEFINITION) || text.starts_with(FluidPressure::DEFINITION)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_full_queue_drops_and_counts() {
    let dir = std::env::temp_dir().join(format!("bfp-rec-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("full.mcap");
    let options = RecorderOptions {
        capacity: 4,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, options).unwrap();
    let piezo = rec
        .add_topic::<JointState>("/piezo/position", OfferedQos::BestEffort { depth: 1 })
        .unwrap();
    let mut refused = 0;
    for i in 0..20_000u32 {
        if !rec.record(piezo, i as u64, 0, &joint(i)).unwrap() {
            refused += 1;
        }
    }
    assert_eq!(rec.dropped(), refused);
    let accepted = rec.accepted();
    let summary = rec.finish().unwrap();
    assert_eq!(summary.dropped, refused);
    assert_eq!(summary.messages, accepted);
    assert_eq!(summary.messages + refused, 20_000);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_files_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("bfp-rec-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let not_mcap = dir.join("not.mcap");
    std::fs::write(&not_mcap, b"hello, this is not a bag").unwrap();
    let e = Bag::read(&not_mcap).unwrap_err().to_string();
    assert!(
        e.contains("not a readable MCAP") && e.contains("magic"),
        "{e}"
    );

    let missing = Bag::read(&dir.join("absent.mcap")).unwrap_err().to_string();
    assert!(missing.contains("absent.mcap"), "{missing}");

    // A recording cut short: no footer.
    let path = dir.join("cut.mcap");
    let mut rec = Recorder::create(
        &path,
        RecorderOptions {
            flush_interval: Duration::from_millis(10),
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let piezo = rec
        .add_topic::<JointState>("/piezo/position", OfferedQos::Reliable { depth: 10 })
        .unwrap();
    for i in 0..100 {
        rec.record(piezo, i, 0, &joint(i as u32)).unwrap();
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut-short.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = Bag::read(&cut).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
