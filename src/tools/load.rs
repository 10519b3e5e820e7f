//! `bfp load`: a native load generator and receiver for a running node.
//!
//! It publishes piezo samples (`piezo/position`, a triangle wave) at a set
//! rate and a 100 Hz pressure (`pipette/pressure`, with Gaussian noise of a
//! set size), receives the node's `force/estimate`, and measures each
//! sample's round trip: the estimate carries its input's stamp, which is
//! the wall-clock time the sample was published. The Python publishers top
//! out near 8-9 kHz; this one does not limit the node below 20 kHz.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use serde::Serialize;

use crate::noise::Noise;
use crate::ros::args::RosEnv;
use crate::ros::msgs::{
    DiagnosticArray, FluidPressure, ForceEstimate, Header, JointState, RosMessage, Time,
};
use crate::ros::recording::INPUT_DEPTH;
use crate::ros::security;

/// What `bfp load` does.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// The node's namespace ("" or "/" = the root).
    pub namespace: String,
    /// Piezo samples per second.
    pub rate_hz: f64,
    pub seconds: f64,
    /// Mean suction (Pa) and the standard deviation of its noise (Pa).
    pub pressure: f64,
    pub pressure_noise: f64,
    /// Peak of the triangle wave of piezo positions (m), reached from 0 and
    /// back every second.
    pub amplitude: f64,
    /// The DDS-Security enclave (`--enclave`; default `/bfp_load`, and
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` wins).
    pub enclave: Option<String>,
}

/// What it measured (`--json`: one object with these keys).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoadReport {
    pub sent: u64,
    pub received: u64,
    pub valid: u64,
    /// Piezo samples per second reached by the publisher.
    pub rate_hz: f64,
    /// Round trip publish -> estimate received (ms).
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    /// Pressure messages sent.
    pub pressures: u64,
    /// The node's own breakdown (its `/diagnostics` hop keys), when it
    /// reported one during the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub node: Option<NodeHops>,
}

/// One hop's percentiles (us), over the run's full diagnostics periods:
/// the median of the periods' p50 and of their p99, the largest max.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Hop {
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// The node's hops ([`crate::ros::hops`]), as it reported them on
/// `/diagnostics` during the run, and what is left of the round trip.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NodeHops {
    /// Diagnostics periods used (those with at least half the samples of
    /// the fullest one: the run's partial first and last are left out).
    pub periods: usize,
    /// Reader task took the sample -> the worker starts it.
    pub queue: Hop,
    /// The estimate computed.
    pub compute: Hop,
    /// The estimate's publish call.
    pub publish: Hop,
    /// Reader task took the sample -> the estimate's publish returned.
    pub node: Hop,
    /// The round trip's p50 and p99 less the node's (ms): the transport
    /// both ways (DDS in the publisher and the node up to the reader task,
    /// back to this process's receiver) and this process's receive. A
    /// difference of percentiles, not a percentile of differences.
    pub remainder_p50_ms: f64,
    pub remainder_p99_ms: f64,
}

/// The hop keys of one `/diagnostics` status: (samples, the four hops in
/// [`crate::ros::hops::HOP_NAMES`] order as (p50, p99, max) us), or None
/// when it has none.
fn hop_values(values: &[crate::ros::msgs::KeyValue]) -> Option<(u64, [[f64; 3]; 4])> {
    let get = |k: &str| {
        values
            .iter()
            .find(|kv| kv.key == k)
            .map(|kv| kv.value.as_str())
    };
    let samples: u64 = get("hop_samples")?.parse().ok()?;
    let mut hops = [[0.0; 3]; 4];
    for (h, name) in hops.iter_mut().zip(crate::ros::hops::HOP_NAMES) {
        for (v, q) in h.iter_mut().zip(["p50", "p99", "max"]) {
            *v = get(&format!("hop_{name}_us_{q}"))?.parse().ok()?;
        }
    }
    Some((samples, hops))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The run's breakdown from the periods' hop values.
fn node_hops(periods: &[(u64, [[f64; 3]; 4])], p50_ms: f64, p99_ms: f64) -> Option<NodeHops> {
    let fullest = periods.iter().map(|p| p.0).max()?;
    if fullest == 0 {
        return None;
    }
    let full: Vec<_> = periods.iter().filter(|p| 2 * p.0 >= fullest).collect();
    let hop = |i: usize| Hop {
        p50_us: median(full.iter().map(|p| p.1[i][0]).collect()),
        p99_us: median(full.iter().map(|p| p.1[i][1]).collect()),
        max_us: full.iter().map(|p| p.1[i][2]).fold(0.0, f64::max),
    };
    let node = hop(3);
    Some(NodeHops {
        periods: full.len(),
        queue: hop(0),
        compute: hop(1),
        publish: hop(2),
        node,
        remainder_p50_ms: p50_ms - node.p50_us * 1e-3,
        remainder_p99_ms: p99_ms - node.p99_us * 1e-3,
    })
}

fn dds(e: impl std::fmt::Debug) -> String {
    format!("DDS: {e:?}")
}

fn topic(namespace: &str, relative: &str) -> Result<Name, String> {
    let full = format!("{}/{relative}", namespace.trim_end_matches('/'));
    Name::parse(&full).map_err(|e| format!("topic {full:?}: {e}"))
}

/// The node's input QoS (reliable, keep last 1000), for every topic here.
fn qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: INPUT_DEPTH as usize,
        })
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Runs the load against the node in `env`'s domain and reports.
pub fn run(options: &LoadOptions, env: &RosEnv) -> Result<LoadReport, String> {
    if !(options.rate_hz > 0.0 && options.rate_hz <= 1e6) {
        return Err(format!(
            "--rate {} Hz: must be in (0, 1e6]",
            options.rate_hz
        ));
    }
    if !(options.seconds > 0.0 && options.seconds.is_finite()) {
        return Err(format!("--seconds {}: must be > 0", options.seconds));
    }
    if !(options.pressure_noise >= 0.0 && options.pressure.is_finite()) {
        return Err("--pressure and --pressure-noise must be finite, the noise >= 0".into());
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    runtime.block_on(run_async(options.clone(), env.clone()))
}

/// The load generator's node name (in the root namespace).
pub const LOAD_NODE_NAME: &str = "bfp_load";

async fn run_async(options: LoadOptions, env: RosEnv) -> Result<LoadReport, String> {
    let (context, _) = security::client_context(
        &env,
        options.enclave.as_deref(),
        &format!("/{LOAD_NODE_NAME}"),
        "bfp load",
    )?;
    let node_name = NodeName::new("/", LOAD_NODE_NAME).map_err(|e| e.to_string())?;
    let mut node = context
        .new_node(
            node_name,
            NodeOptions::new().start_parameter_services(false),
        )
        .map_err(dds)?;
    // No ros2-client Spinner (see crate::ros::node::run: it would put a
    // wrongly typed /clock reader into the graph).
    let q = qos();
    let make_topic = |relative: &str, t: MessageTypeName| {
        node.create_topic(&topic(&options.namespace, relative)?, t, &q)
            .map_err(dds)
    };
    let t_piezo = make_topic("piezo/position", JointState::message_type_name())?;
    let t_pressure = make_topic("pipette/pressure", FluidPressure::message_type_name())?;
    let t_estimate = make_topic("force/estimate", ForceEstimate::message_type_name())?;
    let piezo = node
        .create_publisher::<JointState>(&t_piezo, Some(q.clone()))
        .map_err(dds)?;
    let pressure = node
        .create_publisher::<FluidPressure>(&t_pressure, Some(q.clone()))
        .map_err(dds)?;
    let estimates = node
        .create_subscription::<ForceEstimate>(&t_estimate, Some(q.clone()))
        .map_err(dds)?;
    // The node's /diagnostics (reliable, volatile, keep last 10, as it
    // publishes them), for its hop breakdown.
    let diag_qos = QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let t_diag = node
        .create_topic(
            &Name::parse("/diagnostics").map_err(|e| e.to_string())?,
            DiagnosticArray::message_type_name(),
            &diag_qos,
        )
        .map_err(dds)?;
    let diagnostics = node
        .create_subscription::<DiagnosticArray>(&t_diag, Some(diag_qos))
        .map_err(dds)?;
    // (arrival, hop values) of every status with hop keys.
    let periods = Arc::new(Mutex::new(Vec::<(Instant, (u64, [[f64; 3]; 4]))>::new()));
    let diag_task = {
        let periods = periods.clone();
        tokio::spawn(async move {
            let mut stream = std::pin::pin!(diagnostics.async_stream());
            while let Some(r) = stream.next().await {
                let Ok((d, _)) = r else { continue };
                for st in &d.status {
                    if let Some(h) = hop_values(&st.values) {
                        periods
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .push((Instant::now(), h));
                    }
                }
            }
        })
    };

    // Receipts: stamp (ns) -> latency, kept for the run's own stamps.
    let latencies = Arc::new(Mutex::new(Vec::<f64>::new()));
    let received = Arc::new(AtomicU64::new(0));
    let valid = Arc::new(AtomicU64::new(0));
    let run_start = Arc::new(AtomicU64::new(u64::MAX));
    let probe_seen = Arc::new(AtomicBool::new(false));
    let receiver = {
        let (latencies, received, valid, run_start, probe_seen) = (
            latencies.clone(),
            received.clone(),
            valid.clone(),
            run_start.clone(),
            probe_seen.clone(),
        );
        tokio::spawn(async move {
            let mut stream = std::pin::pin!(estimates.async_stream());
            while let Some(r) = stream.next().await {
                let Ok((e, _)) = r else { continue };
                let now = Time::now().to_nanos();
                let stamp = e.header.stamp.to_nanos();
                if e.header.frame_id == "bfp_load_probe" {
                    probe_seen.store(true, Ordering::Relaxed);
                    continue;
                }
                if (stamp as u64) < run_start.load(Ordering::Relaxed) {
                    continue;
                }
                received.fetch_add(1, Ordering::Relaxed);
                if e.valid {
                    valid.fetch_add(1, Ordering::Relaxed);
                }
                latencies
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((now - stamp) as f64 * 1e-6);
            }
        })
    };

    let pressure_msg = |noise: &mut Noise| FluidPressure {
        header: Header::new(Time::now(), "bfp_load"),
        fluid_pressure: options.pressure + options.pressure_noise * noise.gaussian(),
        variance: options.pressure_noise * options.pressure_noise,
    };
    let joint = |x: f64, frame: &str| JointState {
        header: Header::new(Time::now(), frame),
        name: vec!["piezo".into()],
        position: vec![x],
        velocity: Vec::new(),
        effort: Vec::new(),
    };

    // Discovery: probe until the node answers (its reliable readers then
    // match ours), at most 20 s.
    let mut noise = Noise::new(0x5EED);
    let found = Instant::now();
    loop {
        pressure.publish(pressure_msg(&mut noise)).map_err(dds)?;
        piezo.publish(joint(0.0, "bfp_load_probe")).map_err(dds)?;
        tokio::time::sleep(Duration::from_millis(100)).await;
        if probe_seen.load(Ordering::Relaxed) {
            break;
        }
        if found.elapsed() > Duration::from_secs(20) {
            return Err(format!(
                "no node answered on {} within 20 s (ROS_DOMAIN_ID {}, namespace {:?})",
                topic(&options.namespace, "force/estimate")?,
                env.domain_id,
                options.namespace
            ));
        }
    }

    // The run: samples on a schedule, in bursts where the rate outruns the
    // timer (every sample still stamped when it is sent).
    let total = (options.rate_hz * options.seconds).round() as u64;
    let period = 1.0 / options.rate_hz;
    run_start.store(Time::now().to_nanos() as u64, Ordering::Relaxed);
    let start = Instant::now();
    let (mut sent, mut pressures) = (0u64, 0u64);
    let mut next_pressure = 0.0;
    let mut last_sent = start;
    while sent < total {
        let now = start.elapsed().as_secs_f64();
        while next_pressure <= now {
            pressure.publish(pressure_msg(&mut noise)).map_err(dds)?;
            pressures += 1;
            next_pressure += 0.01;
        }
        while sent < total && sent as f64 * period <= now {
            // A triangle from 0 to the amplitude and back, once a second.
            let phase = (sent as f64 * period).fract();
            let x = options.amplitude * (1.0 - (2.0 * phase - 1.0).abs());
            piezo.publish(joint(x, "bfp_load")).map_err(dds)?;
            sent += 1;
            last_sent = Instant::now();
        }
        let due = (sent as f64 * period).min(next_pressure);
        let wait = due - start.elapsed().as_secs_f64();
        if wait > 0.0 {
            tokio::time::sleep(Duration::from_secs_f64(wait.min(0.005))).await;
        }
    }
    let rate = if sent > 1 {
        (sent - 1) as f64 / (last_sent - start).as_secs_f64().max(1e-9)
    } else {
        0.0
    };
    // What is still on its way: until everything is in, or 3 s of silence.
    let mut quiet = Instant::now();
    let mut seen = received.load(Ordering::Relaxed);
    while seen < sent && quiet.elapsed() < Duration::from_secs(3) {
        tokio::time::sleep(Duration::from_millis(20)).await;
        let now_seen = received.load(Ordering::Relaxed);
        if now_seen != seen {
            seen = now_seen;
            quiet = Instant::now();
        }
    }
    receiver.abort();
    // The node's report of the last period that had samples of the run
    // (diagnostics come once a second).
    tokio::time::sleep(Duration::from_millis(1200)).await;
    diag_task.abort();
    let mut l = latencies.lock().unwrap_or_else(|p| p.into_inner()).clone();
    l.sort_by(f64::total_cmp);
    let (p50_ms, p99_ms) = (percentile(&l, 0.5), percentile(&l, 0.99));
    // Statuses that arrived after the first full period of the run.
    let in_run: Vec<_> = periods
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .filter(|(t, _)| t.duration_since(start) > Duration::from_millis(1100))
        .map(|(_, h)| *h)
        .collect();
    Ok(LoadReport {
        sent,
        received: received.load(Ordering::Relaxed),
        valid: valid.load(Ordering::Relaxed),
        rate_hz: rate,
        p50_ms,
        p99_ms,
        max_ms: l.last().copied().unwrap_or(f64::NAN),
        pressures,
        node: node_hops(&in_run, p50_ms, p99_ms),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_breakdown_leaves_out_partial_periods() {
        let p = |n: u64, v: f64| (n, [[v, 2.0 * v, 4.0 * v]; 4]);
        let h = node_hops(
            &[p(100, 1000.0), p(10000, 10.0), p(9000, 30.0), p(9500, 20.0)],
            1.0,
            2.0,
        )
        .unwrap();
        assert_eq!(h.periods, 3);
        assert_eq!(
            h.node,
            Hop {
                p50_us: 20.0,
                p99_us: 40.0,
                max_us: 120.0
            }
        );
        assert!((h.remainder_p50_ms - 0.98).abs() < 1e-12);
        assert!(node_hops(&[], 1.0, 1.0).is_none());
        assert!(node_hops(&[p(0, 1.0)], 1.0, 1.0).is_none());
    }

    #[test]
    fn hop_values_reads_the_keys_or_none() {
        use crate::ros::msgs::KeyValue;
        let mut kv = vec![KeyValue::new("hop_samples", 5)];
        for name in crate::ros::hops::HOP_NAMES {
            for (q, v) in [("p50", 1), ("p99", 2), ("max", 3)] {
                kv.push(KeyValue::new(format!("hop_{name}_us_{q}"), v));
            }
        }
        assert_eq!(hop_values(&kv), Some((5, [[1.0, 2.0, 3.0]; 4])));
        kv.pop();
        assert_eq!(hop_values(&kv), None);
    }
}
