//! bfp_force: calibrated forces from pipette-aspirated membrane force probes.
//!
//! Layers, each depending only on those above it:
//! - [`model`]: the paper's physics, pure math (no I/O);
//! - [`scene`]: the parameter set (ROS 2 params YAML) shared by node and CLI;
//! - `record` (feature `ros`): MCAP files as rosbag2 writes them (any
//!   [`record::Recordable`] message; no ROS types);
//! - `ros` (feature `ros`): the ROS 2 adapter (messages, the per-sample
//!   pipeline, the node, `bfp analyze`), which records through `record`.

// `!(x > limit)` is how this crate rejects NaN together with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod cli;
pub mod curve;
pub mod events;
pub mod model;
pub mod noise;
pub mod plot;
#[cfg(feature = "ros")]
pub mod record;
#[cfg(feature = "ros")]
pub mod ros;
pub mod scene;
pub mod tiers;
pub mod uncertainty;
