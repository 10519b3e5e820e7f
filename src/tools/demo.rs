//! `bfp_force_node --demo`: a simulated instrument inside the node's
//! process, so that a first run shows the node at work with no lab around.
//!
//! It talks to the node the way a lab's drivers do: over DDS, from a
//! participant of its own (node `bfp_demo_instrument` in the node's
//! namespace), on the node's input topics, so every sample takes the
//! node's own path (reader task, worker, pipeline, publishers) and
//! `ros2 topic echo`, Foxglove, rclpy and a recording see what a lab would.
//! A participant of its own is also a need: RustDDS 0.15.1 cannot deliver
//! between two endpoints of one participant that has loopback locators
//! only (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` on a loopback without
//! multicast, see [`crate::ros::args::log_filter`]).
//!
//! - `piezo/position` (JointState, [`DEMO_RATE_HZ`]): a piezo [`Cycle`] of
//!   the scene in force: approach (at rest, no load), push, pull towards the
//!   force maximum, back;
//! - `pipette/pressure` (FluidPressure, 10 Hz): the scene's suction (plus
//!   `pressure_offset`) with a little Gaussian noise, a tenth of
//!   `pressure_tolerance` (so the model does not move on noise);
//! - once a second, one line on stdout with what the demo's own subscriber
//!   of `force/estimate` received: rate, force (pN), contact radius, tier
//!   and its bound, pressure, and the latency from the sample's stamp (its
//!   publication) to the estimate's receipt.
//!
//! Both publishers are reliable, keep last 1000, so they match either
//! `input_qos`.

use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, Name, NodeName, NodeOptions, QosProfile};

use crate::model::{SolveOptions, Solver};
use crate::noise::Noise;
use crate::ros::args::RosEnv;
use crate::ros::msgs::{FluidPressure, ForceEstimate, Header, JointState, RosMessage, Time};
use crate::ros::recording::TopicNames;
use crate::ros::security::{self, Security};
use crate::scene::Params;

/// Piezo samples per second.
pub const DEMO_RATE_HZ: f64 = 200.0;
/// Pressure messages per second.
pub const DEMO_PRESSURE_HZ: f64 = 10.0;
/// The demo instrument's node name.
pub const DEMO_NODE_NAME: &str = "bfp_demo_instrument";

/// Fraction of the force maximum (or f*) the pull reaches.
const PULL_FRACTION: f64 = 0.9;
/// Fraction of the push limit's force the push reaches.
const PUSH_FRACTION: f64 = 0.3;

/// The piezo's motion, in seconds of a [`Cycle::PERIOD`] s cycle: at rest
/// (the approach, no load) 0-0.5, push 0.5-1.5, from the push to the pull
/// 1.5-3.5, back to rest 3.5-4.5, at rest 4.5-5; each move a half cosine
/// (smooth at its ends).
#[derive(Clone, Debug, PartialEq)]
pub struct Cycle {
    /// Displacement (m) at the deepest push (< 0, or 0 when the scene cannot push).
    pub push: f64,
    /// Displacement (m) at the top of the pull (> 0, or 0 when the scene cannot pull).
    pub pull: f64,
    /// The forces there (N), for the start-up line.
    pub push_force: f64,
    pub pull_force: f64,
    /// `piezo_zero` and `piezo_sign` of the scene: position = zero + sign * displacement.
    pub zero: f64,
    pub sign: f64,
}

impl Cycle {
    pub const PERIOD: f64 = 5.0;

    /// The cycle of the scene `params`: the pull to 0.9 of its force
    /// maximum (glued contact) or f* (adhesion), none for a free contact
    /// without adhesion; the push to 0.3 of its push limit's force.
    pub fn for_scene(params: &Params) -> Result<Cycle, String> {
        let solver = Solver::new(
            &params.model_scene(),
            params.pressure,
            SolveOptions::default(),
        )
        .map_err(|e| format!("the demo cannot solve the scene: {e}"))?;
        let at =
            |limit: Option<crate::model::Limit>, fraction: f64| -> Result<(f64, f64), String> {
                match limit {
                    None => Ok((0.0, 0.0)),
                    Some(l) => {
                        let f = fraction * l.state.force;
                        let s = solver
                            .solve_force(f)
                            .map_err(|e| format!("the demo cannot solve f = {f:e} N: {e}"))?;
                        Ok((s.displacement, f))
                    }
                }
            };
        let (pull, pull_force) = at(solver.force_limit(), PULL_FRACTION)?;
        let (push, push_force) = at(solver.push_limit(), PUSH_FRACTION)?;
        Ok(Cycle {
            push,
            pull,
            push_force,
            pull_force,
            zero: params.piezo_zero,
            sign: params.piezo_sign,
        })
    }

    /// The displacement (m) at `t` s.
    pub fn displacement(&self, t: f64) -> f64 {
        let u = t.rem_euclid(Self::PERIOD);
        let ease = |a: f64, b: f64, from: f64, to: f64| {
            let s = ((u - a) / (b - a)).clamp(0.0, 1.0);
            from + (to - from) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        };
        match u {
            u if u < 0.5 => 0.0,
            u if u < 1.5 => ease(0.5, 1.5, 0.0, self.push),
            u if u < 3.5 => ease(1.5, 3.5, self.push, self.pull),
            u if u < 4.5 => ease(3.5, 4.5, self.pull, 0.0),
            _ => 0.0,
        }
    }

    /// The piezo position (m) the instrument reports at `t` s.
    pub fn position(&self, t: f64) -> f64 {
        self.zero + self.sign * self.displacement(t)
    }
}

/// What the demo needs of the node's configuration.
pub struct DemoConfig {
    pub env: RosEnv,
    pub namespace: String,
    pub topics: TopicNames,
    pub params: Params,
    /// The node's DDS-Security (one enclave per process, as rcl has it).
    pub security: Security,
}

/// The running demo instrument.
pub struct Demo {
    tasks: Vec<tokio::task::JoinHandle<()>>,
    node: Option<ros2_client::Node>,
    context: Option<Context>,
}

fn dds(what: &str, e: impl std::fmt::Debug) -> String {
    format!("demo instrument: {what}: {e:?}")
}

/// The summary of one second of estimates, as the status line shows it.
#[derive(Default)]
struct Second {
    count: u64,
    latency_sum_ms: f64,
    last: Option<ForceEstimate>,
}

impl Second {
    fn line(&self, seconds: f64) -> String {
        let Some(e) = &self.last else {
            return "demo: no estimate from the node yet (waiting for the DDS match)".to_string();
        };
        if self.count == 0 {
            return "demo: no estimate in the last second (is the node still running?)".to_string();
        }
        let rate = self.count as f64 / seconds;
        let latency = self.latency_sum_ms / self.count.max(1) as f64;
        if e.valid {
            format!(
                "demo: {rate:4.0} Hz  force {:8.1} pN  contact {:.3} um  tier {:<6} bound {:.1e}  dp {:.2} Pa  latency {latency:.2} ms",
                e.force * 1e12,
                e.contact_radius * 1e6,
                e.tier,
                e.error_bound,
                e.pressure,
            )
        } else {
            format!(
                "demo: {rate:4.0} Hz  no valid estimate (status {}): {}  latency {latency:.2} ms",
                e.status, e.message
            )
        }
    }
}

impl Demo {
    /// Opens the demo's participant and node and starts publishing and
    /// listening, until SIGINT or SIGTERM (or [`Demo::stop`]). Prints the
    /// cycle it runs on stdout. Call it inside the tokio runtime.
    pub fn start(config: DemoConfig) -> Result<Demo, String> {
        let cycle = Cycle::for_scene(&config.params)?;
        let participant = security::participant_builder(&config.env, &config.security)
            .build()
            .map_err(|e| dds("participant", e))?;
        let context =
            Context::from_domain_participant(participant).map_err(|e| dds("context", e))?;
        let name =
            NodeName::new(&config.namespace, DEMO_NODE_NAME).map_err(|e| dds("node name", e))?;
        let mut node = context
            .new_node(name, NodeOptions::new().start_parameter_services(false))
            .map_err(|e| dds("node", e))?;
        // No ros2-client Spinner (see crate::ros::node::run: it would put a
        // wrongly typed /clock reader into the graph).

        let reliable = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 1000 });
        fn topic<M: RosMessage>(
            node: &ros2_client::Node,
            name: &str,
            q: &QosProfile,
        ) -> Result<rustdds::Topic, String> {
            let n = Name::parse(name).map_err(|e| dds(name, e))?;
            node.create_topic(&n, M::message_type_name(), q)
                .map_err(|e| dds(name, e))
        }
        let t = topic::<JointState>(&node, &config.topics.piezo, &reliable)?;
        let piezo = node
            .create_publisher::<JointState>(&t, Some(reliable.clone()))
            .map_err(|e| dds("piezo publisher", e))?;
        let t = topic::<FluidPressure>(&node, &config.topics.pressure, &reliable)?;
        let pressure = node
            .create_publisher::<FluidPressure>(&t, Some(reliable.clone()))
            .map_err(|e| dds("pressure publisher", e))?;
        let t = topic::<ForceEstimate>(&node, &config.topics.estimate, &reliable)?;
        let estimates = node
            .create_subscription::<ForceEstimate>(&t, Some(reliable.clone()))
            .map_err(|e| dds("estimate subscription", e))?;

        println!(
            "demo: simulated instrument {}/{DEMO_NODE_NAME}: piezo at {DEMO_RATE_HZ} Hz on {}, \
             a {} s cycle (rest, push to {:.0} nm / {:.0} pN, pull to {:.0} nm / {:.0} pN, back), \
             suction {:.2} Pa on {} at {DEMO_PRESSURE_HZ} Hz; Ctrl-C stops",
            config.namespace.trim_end_matches('/'),
            config.topics.piezo,
            Cycle::PERIOD,
            cycle.push * 1e9,
            cycle.push_force * 1e12,
            cycle.pull * 1e9,
            cycle.pull_force * 1e12,
            config.params.pressure,
            config.topics.pressure,
        );

        let joint = if config.params.piezo_joint.is_empty() {
            "piezo".to_string()
        } else {
            config.params.piezo_joint.clone()
        };
        let suction = config.params.pressure + config.params.pressure_offset;
        let noise_std = 0.1 * config.params.pressure_tolerance * config.params.pressure;
        // SIGINT or SIGTERM, which end the node, stop the instrument at once
        // (tokio hands a signal to every listener).
        let stopped = || -> Result<_, String> {
            use tokio::signal::unix::{signal, SignalKind};
            let mut int = signal(SignalKind::interrupt()).map_err(|e| dds("SIGINT", e))?;
            let mut term = signal(SignalKind::terminate()).map_err(|e| dds("SIGTERM", e))?;
            Ok(async move {
                tokio::select! {
                    _ = int.recv() => {},
                    _ = term.recv() => {},
                }
            })
        };
        let stop_publisher = stopped()?;
        let stop_listener = stopped()?;
        let publisher = tokio::spawn(async move {
            let mut stop = std::pin::pin!(stop_publisher);
            let started = Instant::now();
            let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / DEMO_RATE_HZ));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let per_pressure = (DEMO_RATE_HZ / DEMO_PRESSURE_HZ).round().max(1.0) as u64;
            let mut noise = Noise::new(0x9e37_79b9_7f4a_7c15);
            let mut n = 0u64;
            loop {
                tokio::select! {
                    biased;
                    _ = &mut stop => break,
                    _ = tick.tick() => {},
                }
                let stamp = Time::now();
                if n.is_multiple_of(per_pressure) {
                    let msg = FluidPressure {
                        header: Header::new(stamp, "pipette"),
                        fluid_pressure: suction + noise_std * noise.gaussian(),
                        variance: noise_std * noise_std,
                    };
                    if let Err(e) = pressure.publish(msg) {
                        tracing::debug!("demo: publishing a pressure: {e:?}");
                    }
                }
                let msg = JointState {
                    header: Header::new(stamp, "piezo"),
                    name: vec![joint.clone()],
                    position: vec![cycle.position(started.elapsed().as_secs_f64())],
                    velocity: vec![],
                    effort: vec![],
                };
                if let Err(e) = piezo.publish(msg) {
                    tracing::debug!("demo: publishing a piezo sample: {e:?}");
                }
                n += 1;
            }
        });
        let listener = tokio::spawn(async move {
            let mut stop = std::pin::pin!(stop_listener);
            let mut stream = std::pin::pin!(estimates.async_stream());
            let mut report = tokio::time::interval(Duration::from_secs(1));
            report.tick().await;
            let mut second = Second::default();
            let mut since = Instant::now();
            loop {
                tokio::select! {
                    biased;
                    _ = &mut stop => break,
                    Some(r) = stream.next() => if let Ok((e, _)) = r {
                        let now = Time::now().to_nanos();
                        second.count += 1;
                        second.latency_sum_ms += (now - e.header.stamp.to_nanos()) as f64 * 1e-6;
                        second.last = Some(e);
                    },
                    _ = report.tick() => {
                        println!("{}", second.line(since.elapsed().as_secs_f64()));
                        second = Second { last: second.last.take(), ..Second::default() };
                        since = Instant::now();
                    }
                }
            }
        });
        Ok(Demo {
            tasks: vec![publisher, listener],
            node: Some(node),
            context: Some(context),
        })
    }

    /// Stops publishing, closes the node, then the participant.
    pub async fn stop(mut self) {
        for t in &self.tasks {
            t.abort();
        }
        for t in self.tasks.drain(..) {
            let _ = t.await;
        }
        drop(self.node.take());
        drop(self.context.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_cycle_pushes_pulls_and_rests() {
        let c = Cycle::for_scene(&Params::default()).unwrap();
        // The paper's cell: f_max 887.54 pN; pushed, the membrane meets the
        // pipette face at -989.19 pN (tests/headline_figures.rs).
        assert!((c.pull_force * 1e12 - 0.9 * 887.54).abs() < 0.1, "{c:?}");
        assert!((c.push_force * 1e12 + 0.3 * 989.19).abs() < 0.1, "{c:?}");
        assert!(c.push < 0.0 && c.pull > 0.0);
        assert_eq!(c.displacement(0.25), 0.0);
        assert!((c.displacement(1.5) - c.push).abs() < 1e-15);
        assert!((c.displacement(3.5) - c.pull).abs() < 1e-15);
        assert_eq!(c.displacement(4.75), 0.0);
        assert_eq!(c.displacement(Cycle::PERIOD + 0.25), 0.0);
        // Continuous: no step bigger than the largest slope allows.
        let dt = 1.0 / DEMO_RATE_HZ;
        let fastest = [-c.push, (c.pull - c.push) / 2.0, c.pull]
            .into_iter()
            .fold(0.0, f64::max);
        let max_step = std::f64::consts::PI / 2.0 * fastest * dt * 1.01;
        let mut t = 0.0;
        while t < 2.0 * Cycle::PERIOD {
            assert!(
                (c.displacement(t + dt) - c.displacement(t)).abs() <= max_step,
                "t = {t}"
            );
            t += dt;
        }
    }

    #[test]
    fn a_free_contact_only_pushes_and_the_zero_is_the_scenes() {
        let p = Params {
            contact: crate::model::Contact::Free,
            piezo_zero: 1e-5,
            piezo_sign: -1.0,
            ..Params::default()
        };
        let c = Cycle::for_scene(&p).unwrap();
        assert_eq!((c.pull, c.pull_force), (0.0, 0.0));
        assert!(c.push < 0.0);
        assert_eq!(c.position(0.0), 1e-5);
        assert!((c.position(1.5) - (1e-5 - c.push)).abs() < 1e-18);
    }
}
