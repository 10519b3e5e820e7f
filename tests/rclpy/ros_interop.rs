//! Interoperability check of the message layouts in `bfp_force::ros::msgs`
//! against real rclpy: publishes `bfp_interfaces/msg/ForceEstimate` on
//! `/bfp_interop/force/estimate` (reliable, 20 Hz) and prints every
//! `sensor_msgs/msg/FluidPressure` received on `/bfp_interop/pipette/pressure`
//! as one JSON line, until COUNT pressures arrived and MIN seconds passed (so
//! the peer gets its estimates too), or TIMEOUT seconds passed. Exit code 0
//! when COUNT arrived.
//!
//! Run inside the private network namespace, next to
//! `tests/rclpy/interop_peer.py` (see `tests/rclpy/test_msgs_interop.py`, which runs both):
//!
//! ```text
//! scripts/netns-run.sh --domain 61 cargo run --example ros_interop -- 5 3 20
//! ```
//!
//! `ros_interop cdr` instead prints, for a sample value of every type of
//! `msgs`, a JSON line with the type name, the value and its CDR payload in
//! hex, for the peer to decode and re-encode with the generated types.
use std::time::{Duration, Instant};

use bfp_force::ros::msgs::*;
use futures::StreamExt;
use ros2_client::{
    qos::History, Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile,
};
use rustdds::DomainParticipantBuilder;
use serde::Serialize;

fn type_name<T: RosMessage>() -> MessageTypeName {
    T::message_type_name()
}

fn cdr_line<T: RosMessage + Serialize>(value: &T) -> anyhow::Result<()> {
    let hex: String = to_cdr(value)?.iter().map(|b| format!("{b:02x}")).collect();
    let line = serde_json::json!({"type": T::TYPE_NAME, "value": value, "hex": hex});
    println!("{line}");
    Ok(())
}

fn print_cdr_samples() -> anyhow::Result<()> {
    let header = |f: &str| {
        Header::new(
            Time {
                sec: 1_700_000_123,
                nanosec: 456_789_012,
            },
            f,
        )
    };
    cdr_line(&Time {
        sec: -5,
        nanosec: 999_999_999,
    })?;
    cdr_line(&header("pipette"))?;
    cdr_line(&JointState {
        header: header("piezo_frame"),
        name: vec!["piezo".into(), "z".into(), String::new()],
        position: vec![1.25e-6, -2.5e-7, 3.0],
        velocity: vec![4.0],
        effort: vec![],
    })?;
    cdr_line(&JointState::default())?;
    cdr_line(&FluidPressure {
        header: header("p"),
        fluid_pressure: 245.16625,
        variance: 0.5,
    })?;
    let v = |x: f64| Vector3 {
        x,
        y: 2.0 * x,
        z: -3.0 * x,
    };
    cdr_line(&v(1.5))?;
    cdr_line(&Wrench {
        force: v(1.0),
        torque: v(0.25),
    })?;
    cdr_line(&WrenchStamped {
        header: header("bfp"),
        wrench: Wrench {
            force: v(-1.5e-11),
            torque: v(0.0),
        },
    })?;
    cdr_line(&KeyValue::new("rate_hz", 1000))?;
    let status = DiagnosticStatus {
        level: DiagnosticStatus::WARN,
        name: "bfp_force_node: estimation".into(),
        message: "no pressure yet".into(),
        hardware_id: "b".into(),
        values: vec![KeyValue::new("tier", "exact"), KeyValue::new("k", "x")],
    };
    cdr_line(&status)?;
    cdr_line(&DiagnosticArray {
        header: header("x"),
        status: vec![
            status.clone(),
            DiagnosticStatus {
                level: DiagnosticStatus::ERROR,
                ..Default::default()
            },
        ],
    })?;
    let fe = ForceEstimate {
        header: header("cell"),
        deflection: 1.0e-7,
        force: 2.0e-12,
        contact_radius: 3.0e-7,
        stiffness: 4.0e-5,
        tension: 5.0e-5,
        curvature_radius: 6.0e-6,
        projection_length: 7.0e-6,
        pressure: 8.0,
        tier: "exact".into(),
        error_bound: 9.0e-4,
        force_error: 1.8e-15,
        force_uncertainty: 3.1e-14,
        valid: true,
        status: ForceEstimate::TIER_FALLBACK,
        message: "ok".into(),
    };
    cdr_line(&fe)?;
    cdr_line(&ForceEstimate {
        valid: false,
        tier: "table".into(),
        message: String::new(),
        ..fe
    })?;
    cdr_line(&ForceEstimate::default())?;
    let st = Stiffness {
        header: header(""),
        pressure: 1.0,
        k_eq29: 2.0,
        k_eq29_uncertainty: 0.25,
        k_eq30: 3.0,
        k_evans: 4.0,
        tension: 5.0,
        cell_radius: 6.0,
        projection_length: 7.0,
        linear_range: 8.0,
        force_maximum: 9.0,
        force_minimum: -10.0,
    };
    cdr_line(&st)?;
    let t = |sec, nanosec| Time { sec, nanosec };
    let ev = ContactEvent {
        header: header("piezo"),
        cycle: 7,
        contact_start: t(1_700_000_000, 1),
        contact_end: t(1_700_000_000, 250_000_001),
        contact_duration: 0.25,
        compressive_force: -2.0e-11,
        compressive_force_error: 1.0e-15,
        compressive_force_uncertainty: 2.5e-12,
        contact_radius: 7.5e-7,
        bond: true,
        rupture_stamp: t(1_700_000_001, 3),
        rupture_force: 3.0e-11,
        rupture_force_error: 2.0e-15,
        rupture_force_uncertainty: 4.5e-12,
        loading_rate: 3.0e-10,
        loading_rate_error: 4.0e-14,
        clamp_force: 1.0e-11,
        clamp_force_error: 5.0e-16,
        clamp_force_uncertainty: 1.5e-12,
        lifetime: 0.5,
        noise: 6.4e-13,
        baseline: 1.0e-14,
        samples: 1234,
        invalid_samples: 5,
    };
    cdr_line(&ev)?;
    cdr_line(&RecomputeStiffnessRequest { pressure: 245.0 })?;
    cdr_line(&RecomputeStiffnessResponse::from_stiffness(&st, "at 1 Pa"))?;
    cdr_line(&RecomputeStiffnessResponse {
        message: "no solution".into(),
        ..RecomputeStiffnessResponse::from_stiffness(&st, "")
    })?;
    Ok(())
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    if std::env::args().nth(1).as_deref() == Some("cdr") {
        return print_cdr_samples();
    }
    let mut args = std::env::args().skip(1);
    let count: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(5);
    let min = Duration::from_secs_f64(args.next().map(|a| a.parse()).transpose()?.unwrap_or(3.0));
    let timeout =
        Duration::from_secs_f64(args.next().map(|a| a.parse()).transpose()?.unwrap_or(20.0));
    let domain: u16 = std::env::var("ROS_DOMAIN_ID")
        .ok()
        .and_then(|d| d.parse().ok())
        .unwrap_or(0);

    // Context::new() would ignore ROS_DOMAIN_ID; keep RustDDS on loopback.
    let participant = DomainParticipantBuilder::new(domain)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .build()?;
    let context = Context::from_domain_participant(participant)?;
    let mut node = context.new_node(
        NodeName::new("/bfp_interop", "rust_peer")?,
        NodeOptions::new(),
    )?;
    let spinner = tokio::spawn(node.spinner()?.spin());

    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 100 });
    let est_topic = node.create_topic(
        &Name::new("/bfp_interop/force", "estimate")?,
        type_name::<ForceEstimate>(),
        &qos,
    )?;
    let pub_est = node.create_publisher::<ForceEstimate>(&est_topic, Some(qos.clone()))?;
    let p_topic = node.create_topic(
        &Name::new("/bfp_interop/pipette", "pressure")?,
        type_name::<FluidPressure>(),
        &qos,
    )?;
    let sub_p = node.create_subscription::<FluidPressure>(&p_topic, Some(qos.clone()))?;

    let start = Instant::now();
    let publisher = async {
        let mut i: u32 = 0;
        loop {
            let m = ForceEstimate {
                header: Header::new(
                    Time {
                        sec: 1000 + i as i32,
                        nanosec: 7,
                    },
                    "cell",
                ),
                deflection: 1.0e-7 * i as f64,
                force: 2.0e-12 * i as f64,
                contact_radius: 7.5e-7,
                stiffness: 2.0e-4,
                tension: 5.0e-5,
                curvature_radius: 3.0e-6,
                projection_length: 4.0e-6,
                pressure: 245.16625,
                tier: "exact".into(),
                error_bound: 1.0e-6,
                force_error: 2.0e-18 * i as f64,
                // NaN (no sigma set) must cross the wire as NaN, too.
                force_uncertainty: if i.is_multiple_of(3) {
                    f64::NAN
                } else {
                    3.0e-14 * i as f64
                },
                valid: i.is_multiple_of(2),
                status: (i % 6) as u8,
                message: format!("sample {i}"),
            };
            if let Err(e) = pub_est.async_publish(m).await {
                eprintln!("publish failed: {e:?}");
            }
            i += 1;
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let receiver = async {
        let mut got = 0usize;
        let mut stream = std::pin::pin!(sub_p.async_stream());
        while got < count {
            match stream.next().await {
                Some(Ok((m, _info))) => {
                    got += 1;
                    println!(
                        "{}",
                        serde_json::json!({
                            "t_ms": start.elapsed().as_secs_f64() * 1e3,
                            "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
                            "frame_id": m.header.frame_id,
                            "fluid_pressure": m.fluid_pressure, "variance": m.variance,
                        })
                    );
                }
                Some(Err(e)) => eprintln!("read error: {e:?}"),
                None => break,
            }
        }
        tokio::time::sleep(min.saturating_sub(start.elapsed())).await;
        got
    };
    let got = tokio::select! {
        got = receiver => got,
        _ = publisher => unreachable!(),
        _ = tokio::time::sleep(timeout) => 0,
    };
    drop(pub_est);
    drop(sub_p);
    drop(node);
    let _ = tokio::time::timeout(Duration::from_secs(2), spinner).await;
    drop(context);
    if got >= count {
        Ok(())
    } else {
        anyhow::bail!("received {got} of {count} FluidPressure messages within {timeout:?}")
    }
}
