//! Around the node, not the node (feature `ros`): a simulated instrument, a
//! load generator, the recorder bench and the offline re-analysis of
//! recordings. They use [`crate::ros`] (its messages, pipeline and
//! environment); the node does not use them.
//!
//! - [`demo`]: `bfp_force_node --demo`, a simulated instrument talking to
//!   the node over DDS;
//! - [`load`]: `bfp load`, a native load generator and receiver for a node;
//! - [`play`]: `bfp play`, a recording republished at its pace (with `/clock`);
//! - [`param`]: `bfp param`, a parameter client (get, set) of a running node;
//! - `keystore`, `policy` (feature `security`): `bfp security`, SROS2
//!   keystores and enclaves, sros2 policies as DDS permissions;
//! - [`recorder_bench`]: `bfp bench --recorder`;
//! - [`analyze`]: `bfp analyze`, a recording re-run through the pipeline;
//! - [`analyze_events`]: `bfp analyze --events`, the node's contact events
//!   offline, from a recording;
//! - [`analyze_batch`]: many recordings over the cores (`bfp analyze IN...`,
//!   `bfp kinetics` on recordings), a synthetic session of contact cycles,
//!   `bfp bench --batch`.

pub mod analyze;
pub mod analyze_batch;
pub mod analyze_events;
pub mod demo;
#[cfg(feature = "security")]
pub mod keystore;
pub mod load;
pub mod param;
pub mod play;
#[cfg(feature = "security")]
pub mod policy;
pub mod recorder_bench;
