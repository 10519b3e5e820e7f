//! The ROS 2 adapter (feature `ros`): message layouts, the node's per-sample
//! pipeline, and the node itself on ros2-client + RustDDS + tokio.
//!
//! - [`msgs`]: every message layout (CDR, schemas; recordable by
//!   [`crate::record`]);
//! - [`events`]: the contact-event detector on ForceEstimate messages;
//! - [`analyze_events`]: the same events offline, from a recording;
//! - [`pipeline`]: DDS-free per-sample logic, shared with `bfp analyze`;
//! - [`analyze`]: `bfp analyze`, a recording re-run through the pipeline;
//! - [`recorder_bench`]: `bfp bench --recorder`;
//! - [`args`]: the node's command line and ROS 2 environment;
//! - [`demo`]: `--demo`, a simulated instrument talking to the node over DDS;
//! - [`params`]: parameter loading and the parameter services' answers;
//! - [`recording`]: the node side of MCAP recording;
//! - [`worker`]: the sample worker and calibration threads;
//! - [`node`]: the DDS wiring (topics, services, signals);
//! - [`load`]: `bfp load`, a native load generator and receiver for a node.

pub mod analyze;
pub mod analyze_events;
pub mod args;
pub mod demo;
pub mod events;
pub mod load;
pub mod msgs;
pub mod node;
pub mod params;
pub mod pipeline;
pub mod recorder_bench;
pub mod recording;
pub mod worker;
