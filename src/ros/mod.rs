//! The ROS 2 node (feature `ros`): message layouts, the per-sample pipeline,
//! and the node itself on ros2-client + RustDDS + tokio. What runs around
//! the node (the demo instrument, the load generator, offline re-analysis)
//! is in [`crate::tools`].
//!
//! - [`msgs`]: every message layout (CDR, schemas; recordable by
//!   [`crate::record`]);
//! - [`events`]: the contact-event detector on ForceEstimate messages;
//! - [`pipeline`]: DDS-free per-sample logic, shared with `bfp analyze`;
//! - [`args`]: the node's command line and ROS 2 environment;
//! - [`params`]: parameter loading and the parameter services' answers;
//! - [`recording`]: the node side of MCAP recording;
//! - [`worker`]: the sample worker and calibration threads;
//! - [`security`]: DDS-Security: the `ROS_SECURITY_*` variables, enclaves;
//! - [`node`]: the DDS wiring (topics, services, signals).

pub mod args;
pub mod clock;
pub mod events;
pub mod hops;
pub mod lifecycle;
pub mod msgs;
pub mod node;
pub mod params;
pub mod pipeline;
pub mod recording;
pub mod security;
pub mod worker;
