//! The ROS 2 adapter (feature `ros`): message layouts, the node's per-sample
//! pipeline, and the node itself on ros2-client + RustDDS + tokio.
//!
//! - [`msgs`]: every message layout (CDR, schemas);
//! - [`events`]: the contact-event detector on ForceEstimate messages;
//! - [`pipeline`]: DDS-free per-sample logic, shared with `bfp analyze`;
//! - [`args`]: the node's command line and ROS 2 environment;
//! - [`params`]: parameter loading and the parameter services' answers;
//! - [`recording`]: the node side of MCAP recording;
//! - [`worker`]: the sample worker and calibration threads;
//! - [`node`]: the DDS wiring (topics, services, signals);
//! - [`load`]: `bfp load`, a native load generator and receiver for a node.

pub mod args;
pub mod events;
pub mod load;
pub mod msgs;
pub mod node;
pub mod params;
pub mod pipeline;
pub mod recording;
pub mod worker;
