//! The worker's tests: its threads' priorities, the sample path through
//! stand-in outlets, and the clock (sim time).

use super::*;
use std::sync::mpsc::Receiver as StdReceiver;

#[cfg(target_os = "linux")]
#[test]
fn background_threads_run_under_sched_idle_and_the_caller_does_not() {
    // SAFETY: plain syscall, pid 0 = the calling thread.
    let policy = || unsafe { libc::sched_getscheduler(0) };
    let background = std::thread::spawn(move || {
        background_priority();
        policy()
    })
    .join()
    .unwrap();
    assert_eq!(background, libc::SCHED_IDLE);
    assert_eq!(policy(), libc::SCHED_OTHER);
}

#[derive(Clone)]
struct Collect(mpsc::Sender<(String, String)>);

impl SampleOutlets for Collect {
    fn estimate(&self, msg: ForceEstimate) -> Result<(), String> {
        let _ = self.0.send((
            "estimate".into(),
            format!("{}|{}|{}", msg.valid, msg.status, msg.force),
        ));
        Ok(())
    }
    fn wrench(&self, msg: WrenchStamped) -> Result<(), String> {
        let _ = self
            .0
            .send(("wrench".into(), format!("{}", msg.wrench.force.z)));
        Ok(())
    }
    fn diagnostics(&self, msg: DiagnosticArray) -> Result<(), String> {
        let st = &msg.status[0];
        let rate = st
            .values
            .iter()
            .find(|kv| kv.key == "piezo_rate_hz")
            .map(|kv| kv.value.clone())
            .unwrap_or_default();
        let _ = self.0.send((
            "diagnostics".into(),
            format!(
                "{}|{}|{}|{rate}",
                st.level,
                msg.header.stamp.to_nanos(),
                st.hardware_id
            ),
        ));
        Ok(())
    }
}
impl StiffnessOutlet for Collect {
    fn stiffness(&self, msg: Stiffness) -> Result<(), String> {
        let _ = self
            .0
            .send(("stiffness".into(), format!("{}", msg.pressure)));
        let _ = self.0.send((
            "stiffness_stamp".into(),
            format!("{}", msg.header.stamp.to_nanos()),
        ));
        Ok(())
    }
}

fn wait(rx: &StdReceiver<(String, String)>, kind: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if let Ok((k, v)) = rx.recv_timeout(Duration::from_millis(100)) {
            if k == kind {
                return v;
            }
        }
    }
    panic!("no {kind} within 20 s");
}

fn joint(x: f64) -> JointState {
    JointState {
        position: vec![x],
        ..Default::default()
    }
}

#[test]
fn rate_drop_needs_two_low_periods_of_a_flowing_stream() {
    let r = |v: &[f64]| rate_drop(&v.iter().copied().collect());
    assert!(r(&[1000.0, 1000.0, 300.0, 200.0]).is_some());
    assert!(r(&[1000.0, 1000.0, 1000.0, 200.0]).is_none());
    assert!(r(&[1000.0, 1000.0, 400.0, 0.0]).is_none());
    assert!(r(&[1000.0, 0.0, 0.0]).is_none());
    assert!(r(&[3.0, 1.0, 1.0]).is_none());
}

#[test]
fn samples_pressure_params_and_service() {
    let (tx, rx) = mpsc::channel();
    let c = Collect(tx);
    let params = Params::default();
    let worker = Worker::start(WorkerSetup {
        pipeline: Pipeline::new(&params).unwrap(),
        samples: c.clone(),
        stiffness: c,
        recording: RecordingSlot::default(),
        node_name: "n".into(),
        node_fqn: "/n".into(),
        diagnostics_period: Duration::from_secs(1),
        problems: ProblemSlot::default(),
        clock: NodeClock::new(false),
    })
    .unwrap();
    let s = worker.sender();
    // Stiffness at start, at the parameter pressure.
    assert_eq!(wait(&rx, "stiffness"), format!("{}", params.pressure));
    // Before the first pressure: valid, status NO_PRESSURE_YET.
    s.send(Command::Piezo {
        msg: joint(1e-7),
        received_ns: 0,
        taken_ns: hops::mono_ns(),
    });
    let e = wait(&rx, "estimate");
    assert!(e.starts_with("true|3|"), "{e}");
    wait(&rx, "wrench");
    // A bad sample: invalid, no wrench, the node goes on.
    s.send(Command::Piezo {
        msg: JointState::default(),
        received_ns: 0,
        taken_ns: hops::mono_ns(),
    });
    assert!(wait(&rx, "estimate").starts_with("false|5|"));
    // A pressure: the calibration follows.
    s.send(Command::Pressure {
        msg: FluidPressure {
            fluid_pressure: 300.0,
            ..Default::default()
        },
        received_ns: 0,
    });
    assert_eq!(wait(&rx, "stiffness"), "300");
    s.send(Command::Piezo {
        msg: joint(1e-7),
        received_ns: 0,
        taken_ns: hops::mono_ns(),
    });
    assert!(wait(&rx, "estimate").starts_with("true|0|"));
    // The service: a bad pressure is refused with a reason, 0 = latest.
    let (t, r) = oneshot::channel();
    s.send(Command::Stiffness {
        pressure: -1.0,
        reply: t,
    });
    assert!(r.blocking_recv().unwrap().unwrap_err().contains("positive"));
    let (t, r) = oneshot::channel();
    s.send(Command::Stiffness {
        pressure: 0.0,
        reply: t,
    });
    assert_eq!(r.blocking_recv().unwrap().unwrap().pressure, 300.0);
    // Parameters: accepted ones rebuild the model.
    let mut p = params.clone();
    p.tier = crate::scene::Tier::Exact;
    let (t, r) = oneshot::channel();
    s.send(Command::SetParams {
        params: Box::new(p),
        reply: t,
    });
    assert!(r.blocking_recv().unwrap().unwrap());
    worker.shutdown();
}

fn clock_at(s: &WorkerSender, clock: &NodeClock, sec: i32) {
    let t = Time { sec, nanosec: 0 };
    let observed = clock.observe(t);
    s.send(Command::Clock {
        observed,
        ns: t.to_nanos(),
    });
}

/// Under sim time the worker's own stamps and its 1 Hz period follow
/// `/clock` (the test steps it; no wall time passes between periods),
/// a backwards jump starts the rates again, and `hardware_id` names
/// the instrument.
#[test]
fn sim_time_stamps_and_periods_follow_clock() {
    let (tx, rx) = mpsc::channel();
    let c = Collect(tx);
    let params = Params {
        hardware_id: "rig1_pipette".into(),
        ..Params::default()
    };
    let clock = NodeClock::new(true);
    let worker = Worker::start(WorkerSetup {
        pipeline: Pipeline::new(&params).unwrap(),
        samples: c.clone(),
        stiffness: c,
        recording: RecordingSlot::default(),
        node_name: "n".into(),
        node_fqn: "/n".into(),
        diagnostics_period: Duration::from_secs(1),
        problems: ProblemSlot::default(),
        clock: clock.clone(),
    })
    .unwrap();
    let s = worker.sender();
    // Messages of every kind, in order, kept until asked for (the
    // calibration thread and the worker race to publish first).
    let mut stash: Vec<(String, String)> = Vec::new();
    let mut wait = |_: &StdReceiver<(String, String)>, kind: &str| -> String {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(i) = stash.iter().position(|(k, _)| k == kind) {
                return stash.remove(i).1;
            }
            assert!(Instant::now() < deadline, "no {kind} within 20 s");
            if let Ok(m) = rx.recv_timeout(Duration::from_millis(100)) {
                stash.push(m);
            }
        }
    };
    // Before any /clock: time 0.
    assert_eq!(wait(&rx, "stiffness_stamp"), "0");
    let d: Vec<String> = wait(&rx, "diagnostics")
        .split('|')
        .map(String::from)
        .collect();
    assert_eq!((d[1].as_str(), d[2].as_str()), ("0", "rig1_pipette"));
    clock_at(&s, &clock, 5000);
    // The first clock is far past the first period's end: one report, at 5000 s.
    let d = wait(&rx, "diagnostics");
    assert_eq!(d.split('|').nth(1), Some("5000000000000"), "{d}");
    // 200 samples in the next second of /clock: a rate of 200 Hz.
    for _ in 0..200 {
        s.send(Command::Piezo {
            msg: joint(1e-7),
            received_ns: 0,
            taken_ns: hops::mono_ns(),
        });
    }
    clock_at(&s, &clock, 5001);
    let d = loop {
        let d = wait(&rx, "diagnostics");
        if d.split('|').nth(1) == Some("5001000000000") {
            break d;
        }
    };
    assert_eq!(d.split('|').nth(3), Some("200.0"), "{d}");
    // Back to 4000 s (a bag that loops): the period starts again there
    // (the 4001 s report comes one period later, not at the old grid's
    // 5002 s); its rate is 0, as no sample came in that period (the rate
    // window empties at every report, so this part holds with or without the
    // restart: the 4001 s stamp is what the restart shows).
    clock_at(&s, &clock, 4000);
    clock_at(&s, &clock, 4001);
    let d = loop {
        let d = wait(&rx, "diagnostics");
        let stamp: i64 = d.split('|').nth(1).unwrap().parse().unwrap();
        if stamp == 4_001_000_000_000 {
            break d;
        }
    };
    assert_eq!(d.split('|').nth(3), Some("0.0"), "{d}");
    // A new pressure's stiffness is stamped on /clock too.
    s.send(Command::Pressure {
        msg: FluidPressure {
            fluid_pressure: 300.0,
            ..Default::default()
        },
        received_ns: 0,
    });
    clock_at(&s, &clock, 4003);
    let stamp = loop {
        let st: i64 = wait(&rx, "stiffness_stamp").parse().unwrap();
        if st >= 4_000_000_000_000 {
            break st;
        }
    };
    assert!(stamp <= 4_003_000_000_000, "{stamp}");
    worker.shutdown();
}
