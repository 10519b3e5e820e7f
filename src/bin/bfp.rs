//! `bfp`: the offline command line over the bfp_force library. It parses,
//! dispatches to `bfp_force::cli::<subcommand>::run` and reports errors.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use serde_json::json;

use bfp_force::cli::{
    self, bench::BenchArgs, curve::CurveArgs, fit_stiffness::FitStiffnessArgs,
    kinetics::KineticsArgs, security::SecurityArgs, solve::SolveArgs, stiffness::StiffnessArgs,
};
#[cfg(feature = "ros")]
use bfp_force::cli::{
    analyze::AnalyzeArgs, load::LoadArgs, param::ParamArgs, play::PlayArgs, recover::RecoverArgs,
};

#[derive(Parser)]
#[command(
    name = "bfp",
    version,
    about = "Force versus axial deflection of pipette-aspirated closed membranes (BFP), exact and linear models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve one state, for a force or for a measured deflection
    Solve(SolveArgs),
    /// The linear spring constants (Eq. 29, Eq. 30, Evans) and the scene's limits
    Stiffness(StiffnessArgs),
    /// A force-deflection curve, as a table, CSV, JSON or plot
    Curve(CurveArgs),
    /// Re-compute every force of a recording (MCAP) with any tier
    #[cfg(feature = "ros")]
    Analyze(AnalyzeArgs),
    /// Load a running node: piezo samples at a rate and a noisy 100 Hz
    /// pressure in, estimates back, round-trip latency out
    #[cfg(feature = "ros")]
    Load(LoadArgs),
    /// Get or set a running node's parameters over DDS (ros2 param get/set),
    /// secured as `bfp load` is
    #[cfg(feature = "ros")]
    Param(ParamArgs),
    /// Republish recordings at their recorded pace (ros2 bag play), with
    /// /clock on request
    #[cfg(feature = "ros")]
    Play(PlayArgs),
    #[cfg(feature = "ros")]
    /// Rewrite a recording cut off by SIGKILL or power loss into a complete
    /// file, reporting what was kept
    #[cfg(feature = "ros")]
    Recover(RecoverArgs),
    /// The cantilever's stiffness k (and every curve's contact point) from
    /// push curves at several suctions: Fig. 4B as a fit
    FitStiffness(FitStiffnessArgs),
    /// Kinetic parameters from contact events (event files or recordings):
    /// rupture-force spectra, clamp lifetimes, adhesion frequency
    Kinetics(KineticsArgs),
    /// Cost and error of every tier on standard scenes (pull, cantilever push with K_A, stretch)
    Bench(BenchArgs),
    /// SROS2 keystores and enclaves for DDS-Security (a build with the
    /// `security` feature)
    Security(SecurityArgs),
}

impl Command {
    /// Whether the output asked for is JSON (an error is then also printed
    /// as `{"error": ...}` on stdout).
    fn json(&self) -> bool {
        match self {
            Command::Solve(a) => a.scene.json,
            Command::Stiffness(a) => a.scene.json,
            Command::Curve(a) => a.scene.json,
            Command::Bench(a) => a.json,
            Command::FitStiffness(a) => a.json,
            Command::Kinetics(a) => a.json,
            Command::Security(_) => false,
            #[cfg(feature = "ros")]
            Command::Analyze(a) => a.json,
            #[cfg(feature = "ros")]
            Command::Load(a) => a.json,
            #[cfg(feature = "ros")]
            Command::Param(a) => a.json(),
            #[cfg(feature = "ros")]
            Command::Play(_) => false,
            #[cfg(feature = "ros")]
            Command::Recover(a) => a.json,
        }
    }

    fn run(self) -> anyhow::Result<()> {
        match self {
            Command::Solve(a) => cli::solve::run(a),
            Command::Stiffness(a) => cli::stiffness::run(a),
            Command::Curve(a) => cli::curve::run(a),
            Command::Bench(a) => cli::bench::run(a),
            Command::FitStiffness(a) => cli::fit_stiffness::run(a),
            Command::Kinetics(a) => cli::kinetics::run(a),
            Command::Security(a) => cli::security::run(a),
            #[cfg(feature = "ros")]
            Command::Analyze(a) => cli::analyze::run(a),
            #[cfg(feature = "ros")]
            Command::Load(a) => cli::load::run(a),
            #[cfg(feature = "ros")]
            Command::Param(a) => cli::param::run(a),
            #[cfg(feature = "ros")]
            Command::Play(a) => cli::play::run(a),
            #[cfg(feature = "ros")]
            Command::Recover(a) => cli::recover::run(a),
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // One line, as every other error: clap's first, without its usage text.
            let rendered = e.render().to_string();
            let line = rendered
                .lines()
                .next()
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            eprintln!("bfp: {line} (see bfp --help)");
            if std::env::args().any(|a| a == "--json") {
                println!("{}", json!({ "error": line }));
            }
            return ExitCode::from(2);
        }
    };
    let json = cli.command.json();
    match cli.command.run() {
        Ok(()) => ExitCode::SUCCESS,
        // A refusal (the output, JSON too, is printed already): exit 1.
        Err(e) if e.downcast_ref::<cli::Refused>().is_some() => {
            eprintln!("bfp: {e}");
            ExitCode::from(1)
        }
        Err(e) => {
            let message = format!("{e:#}");
            eprintln!("bfp: {message}");
            if json {
                println!("{}", json!({ "error": message }));
            }
            ExitCode::from(2)
        }
    }
}
