//! bfp_force: calibrated forces from pipette-aspirated membrane force probes.
//!
//! Layers, each depending only on itself and those before it (imports go
//! one way; `tests/layering.rs` checks it):
//!
//! model, events, noise <- scene <- uncertainty <- tiers
//! <- curve, bench, fit, kinetics <- record <- ros (the node) <- tools
//! <- plot <- cli <- src/bin
//!
//! - [`model`]: the paper's physics, pure math (no I/O);
//! - [`events`]: the contact-event detector, pure (no I/O, no ROS types);
//!   [`noise`]: a deterministic Gaussian source;
//! - [`scene`]: the parameter set (ROS 2 params YAML) shared by node and CLI;
//! - [`uncertainty`]: the calibration uncertainty: the measured inputs'
//!   errors propagated through the exact model (linear, and Monte Carlo);
//! - [`tiers`]: the linear, table, exact and auto estimators of a force;
//! - [`curve`], [`bench`]: force-deflection sweeps, the tiers' cost and
//!   error on standard scenes;
//! - [`fit`]: the cantilever stiffness of push curves (Fig. 4B as a fit);
//! - [`kinetics`]: bond kinetics fitted to contact events by likelihood;
//! - `record` (feature `ros`): MCAP files as rosbag2 writes them (any
//!   `record::Recordable` message; no ROS types);
//! - `ros` (feature `ros`): the node only: messages, the per-sample
//!   pipeline, parameters, recording, the worker threads, the DDS wiring;
//! - `tools` (feature `ros`): around the node, not the node: the demo
//!   instrument, the load generator, the recorder bench, offline
//!   re-analysis of recordings;
//! - [`plot`]: the plotting primitives and one module per figure;
//! - [`cli`]: one module per `bfp` subcommand (its arguments, its run, its
//!   printing); the binaries in `src/bin/` only parse, dispatch and report.

// `!(x > limit)` is how this crate rejects NaN together with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod cli;
pub mod curve;
pub mod events;
pub mod fit;
pub mod kinetics;
pub mod model;
pub mod noise;
pub mod plot;
#[cfg(feature = "ros")]
pub mod record;
#[cfg(feature = "ros")]
pub mod ros;
pub mod scene;
pub mod tiers;
#[cfg(feature = "ros")]
pub mod tools;
pub mod uncertainty;
