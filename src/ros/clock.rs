//! The node's clock (ROS time): the system clock, or with `use_sim_time`
//! the time of `/clock` (`rosgraph_msgs/msg/Clock`), 0 until the first one
//! arrives, as rclcpp's ROS time is. Everything the node stamps or times
//! itself reads it: `/diagnostics` and `stiffness` headers, recording log
//! times, transition events, the worker's 1 Hz period and input rates.
//! Estimates keep their input's header stamp, whatever the clock.
//!
//! A `/clock` that goes backwards (a bag played in a loop) is a
//! [`Observed::Backward`]: whoever depends on time (rates, the pressure
//! low-pass, the event detector) starts again from it.

use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;

use crate::ros::msgs::Time;

/// What a `/clock` message did to the simulated time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observed {
    /// The first time heard.
    First,
    /// Time moved forward or stood still.
    Forward,
    /// Time went back from `from` to `to` (ns).
    Backward { from: i64, to: i64 },
}

/// The node's clock, shared by the reader tasks, the worker and the
/// calibration thread (cheap to clone).
#[derive(Clone, Debug)]
pub struct NodeClock(Arc<Inner>);

#[derive(Debug)]
struct Inner {
    sim: AtomicBool,
    /// Latest `/clock` (ns); `NONE` before the first.
    sim_ns: AtomicI64,
}

const NONE: i64 = i64::MIN;

impl NodeClock {
    /// The system clock (`use_sim_time: false`) or `/clock` (`true`).
    pub fn new(use_sim_time: bool) -> NodeClock {
        NodeClock(Arc::new(Inner {
            sim: AtomicBool::new(use_sim_time),
            sim_ns: AtomicI64::new(NONE),
        }))
    }

    pub fn is_sim(&self) -> bool {
        self.0.sim.load(Ordering::Relaxed)
    }

    /// `use_sim_time` set at run time; the `/clock` heard so far stays.
    pub fn set_sim(&self, on: bool) {
        self.0.sim.store(on, Ordering::Relaxed);
    }

    /// ROS time now.
    pub fn now(&self) -> Time {
        if self.is_sim() {
            Time::from_nanos(self.sim_nanos())
        } else {
            Time::now()
        }
    }

    /// ROS time now in ns since the epoch (0 for a time before it).
    pub fn now_ns(&self) -> u64 {
        u64::try_from(self.now().to_nanos()).unwrap_or(0)
    }

    /// The latest `/clock` (ns), 0 before the first.
    pub fn sim_nanos(&self) -> i64 {
        match self.0.sim_ns.load(Ordering::Relaxed) {
            NONE => 0,
            t => t,
        }
    }

    /// A `/clock` message; heard whether or not sim time is on, so that
    /// switching it on at run time starts from the latest time.
    pub fn observe(&self, t: Time) -> Observed {
        let ns = t.to_nanos();
        let before = self.0.sim_ns.swap(ns, Ordering::Relaxed);
        if before == NONE {
            Observed::First
        } else if ns < before {
            Observed::Backward {
                from: before,
                to: ns,
            }
        } else {
            Observed::Forward
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(s: i32) -> Time {
        Time { sec: s, nanosec: 0 }
    }

    #[test]
    fn sim_time_is_zero_until_the_first_clock_then_follows_it() {
        let c = NodeClock::new(true);
        assert_eq!(c.now(), Time::ZERO);
        assert_eq!(c.observe(t(5000)), Observed::First);
        assert_eq!(c.now(), t(5000));
        assert_eq!(c.observe(t(5001)), Observed::Forward);
        assert_eq!(c.observe(t(5001)), Observed::Forward);
        assert_eq!(c.now_ns(), 5_001_000_000_000);
        assert_eq!(
            c.observe(t(4000)),
            Observed::Backward {
                from: 5_001_000_000_000,
                to: 4_000_000_000_000
            }
        );
        assert_eq!(c.now(), t(4000));
    }

    #[test]
    fn without_sim_time_the_system_clock_whatever_clock_says() {
        let c = NodeClock::new(false);
        c.observe(t(5000));
        let now = c.now().to_secs_f64();
        let system = Time::now().to_secs_f64();
        assert!((now - system).abs() < 60.0, "{now} vs {system}");
        c.set_sim(true);
        assert_eq!(c.now(), t(5000));
        c.set_sim(false);
        assert!(c.now().sec > 1_700_000_000);
    }
}
