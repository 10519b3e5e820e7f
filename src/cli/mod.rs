//! The `bfp` command line: one module per subcommand, each with its clap
//! arguments (`<X>Args`), a `run` that computes, prints and draws; here the
//! scene options every scene-taking subcommand shares. `src/bin/bfp.rs`
//! only parses, dispatches and reports errors.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::model::{SolveOptions, Solver};
use crate::scene::{Params, Reader};

#[cfg(feature = "ros")]
pub mod analyze;
pub mod bench;
pub mod curve;
pub mod fit_stiffness;
pub mod kinetics;
pub mod kinetics_input;
#[cfg(feature = "ros")]
pub mod load;
#[cfg(feature = "ros")]
pub mod param;
#[cfg(feature = "ros")]
pub mod play;
#[cfg(feature = "ros")]
pub mod recover;
pub mod security;
pub mod solve;
pub mod stiffness;
pub mod uncertainty;

/// An answer of no, after which `bfp` exits with status 1 rather than 2:
/// the command did its work and printed its output (its JSON too), and
/// what it asked for was refused (a node refusing a parameter value).
/// `bfp` prints the message on stderr only.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// The scene of `bfp solve`, `stiffness` and `curve`: a params file, the
/// pressure and tolerance over it, and JSON output.
#[derive(Args, Clone)]
pub struct SceneArgs {
    /// ROS 2 params YAML (first entry's ros__parameters); default: the paper's example cell
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Suction pressure dp in Pa (overrides `pressure` of the params file)
    #[arg(long, value_name = "PA", allow_hyphen_values = true)]
    pub pressure: Option<f64>,
    /// Integrator tolerance of the exact solve (lengths relative to R0)
    #[arg(long, default_value_t = SolveOptions::default().tolerance)]
    pub tolerance: f64,
    /// Print JSON (SI units) instead of a table
    #[arg(long)]
    pub json: bool,
}

/// The scene (the paper's example cell without `--params`) and its solver at
/// the scene's (or `--pressure`'s) suction.
pub fn load(scene: &SceneArgs) -> Result<(Params, Solver)> {
    let params = match &scene.params {
        Some(path) => Params::load(path, Reader::Cli)?,
        None => Params::default(),
    };
    at_pressure(params, scene.pressure, scene.tolerance)
}

/// A scene at `pressure` (Pa; None: its own `pressure`) and its solver at
/// integrator tolerance `tolerance`: what [`load`] makes of a params file,
/// for scenes made otherwise (the Python package's `Scene`).
pub fn at_pressure(
    params: Params,
    pressure: Option<f64>,
    tolerance: f64,
) -> Result<(Params, Solver)> {
    let params = with_pressure(params, pressure)?;
    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions { tolerance },
    )?;
    Ok((params, solver))
}

/// `params` with `pressure` (Pa) set, if given, as `--pressure` sets it.
pub fn with_pressure(mut params: Params, pressure: Option<f64>) -> Result<Params> {
    if let Some(p) = pressure {
        params
            .set("pressure", crate::scene::ParamValue::Double(p))
            .context("--pressure")?;
    }
    Ok(params)
}
