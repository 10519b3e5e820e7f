//! `bfp` subcommands, one module each: `#[derive(clap::Args)] pub struct
//! <X>Args` and `pub fn run(args: <X>Args) -> anyhow::Result<()>`.

pub mod fit_stiffness;
