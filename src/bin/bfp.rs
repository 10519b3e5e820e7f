//! `bfp`: the offline command line over the bfp_force library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use serde_json::json;

use bfp_force::bench::{self, BenchRow};
use bfp_force::curve::{self, CurvePoint, Sweep};
use bfp_force::model::{SolveOptions, Solver, State, StiffnessReport};
use bfp_force::plot::{self, Panel, Series};
use bfp_force::scene::{Params, Reader, Tier, CMH2O};
use bfp_force::tiers::{Estimate, Estimator};
use bfp_force::uncertainty::Propagation;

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

#[derive(Args, Clone)]
struct SceneArgs {
    /// ROS 2 params YAML (first entry's ros__parameters); default: the paper's example cell
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Suction pressure dp in Pa (overrides `pressure` of the params file)
    #[arg(long, value_name = "PA", allow_hyphen_values = true)]
    pressure: Option<f64>,
    /// Integrator tolerance of the exact solve (lengths relative to R0)
    #[arg(long, default_value_t = SolveOptions::default().tolerance)]
    tolerance: f64,
    /// Print JSON (SI units) instead of a table
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Solve one state, for a force or for a measured deflection
    Solve {
        #[command(flatten)]
        scene: SceneArgs,
        /// Axial force f in N (> 0 pulls)
        #[arg(
            long,
            conflicts_with = "deflection",
            required_unless_present = "deflection",
            allow_hyphen_values = true
        )]
        force: Option<f64>,
        /// Measured deflection in m: dD, or dD + f/k with a series transducer
        #[arg(long, allow_hyphen_values = true)]
        deflection: Option<f64>,
        /// Model tier for --deflection (default: the params file's `tier`);
        /// a --force is always solved exactly
        #[arg(long, value_name = "linear|table|exact|auto")]
        tier: Option<Tier>,
        /// Check the calibration uncertainty: N exact solves at --deflection
        /// with the inputs drawn from their *_sigma (independent normals)
        #[arg(long, value_name = "N", requires = "deflection")]
        monte_carlo: Option<usize>,
        /// Seed of the --monte-carlo draws
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// The linear spring constants (Eq. 29, Eq. 30, Evans) and the scene's limits
    Stiffness {
        #[command(flatten)]
        scene: SceneArgs,
    },
    /// A force-deflection curve, as a table, CSV, JSON or plot
    Curve {
        #[command(flatten)]
        scene: SceneArgs,
        /// First force of a force sweep (N)
        #[arg(long, requires = "to", allow_hyphen_values = true)]
        from: Option<f64>,
        /// Last force of a force sweep (N)
        #[arg(long, requires = "from", allow_hyphen_values = true)]
        to: Option<f64>,
        /// Sweep measured deflection from 0 to this value (m)
        #[arg(long, conflicts_with_all = ["from", "to"], allow_hyphen_values = true)]
        deflection_to: Option<f64>,
        /// Number of points
        #[arg(long, default_value_t = 50)]
        points: usize,
        /// Print CSV
        #[arg(long, conflicts_with = "json")]
        csv: bool,
        /// Draw force (and contact radius) against deflection into FILE.svg or FILE.png
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
    },
    /// Re-compute every force of a recording (MCAP) with any tier
    #[cfg(feature = "ros")]
    Analyze(AnalyzeArgs),
    /// Load a running node: piezo samples at a rate and a noisy 100 Hz
    /// pressure in, estimates back, round-trip latency out
    #[cfg(feature = "ros")]
    Load(LoadArgs),
    /// Cost and error of every tier on standard scenes (pull, cantilever push with K_A, stretch)
    Bench {
        /// Samples per sweep
        #[arg(long, default_value_t = 2000)]
        samples: usize,
        /// Print the rows as a JSON array
        #[arg(long)]
        json: bool,
        /// Draw error against cost into FILE.svg or FILE.png
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
        /// Measure the MCAP recorder instead: throughput, file size, re-analysis time
        #[cfg(feature = "ros")]
        #[arg(long)]
        recorder: bool,
    },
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
    let json = match &cli.command {
        Command::Solve { scene, .. }
        | Command::Stiffness { scene }
        | Command::Curve { scene, .. } => scene.json,
        Command::Bench { json, .. } => *json,
        #[cfg(feature = "ros")]
        Command::Analyze(a) => a.json,
        #[cfg(feature = "ros")]
        Command::Load(a) => a.json,
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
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

fn load(scene: &SceneArgs) -> Result<(Params, Solver)> {
    let mut params = match &scene.params {
        Some(path) => Params::load(path, Reader::Cli)?,
        None => Params::default(),
    };
    if let Some(p) = scene.pressure {
        params
            .set("pressure", bfp_force::scene::ParamValue::Double(p))
            .context("--pressure")?;
    }
    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions {
            tolerance: scene.tolerance,
        },
    )?;
    Ok((params, solver))
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Solve {
            scene,
            force,
            deflection,
            tier,
            monte_carlo,
            seed,
        } => solve(&scene, force, deflection, tier, monte_carlo.map(|n| (n, seed)))?,
        Command::Stiffness { scene } => {
            let (params, solver) = load(&scene)?;
            let mut report = solver.stiffness_report()?;
            if let Some(p) = Propagation::new(&solver, &params.sigmas, params.piezo_sign)? {
                p.fill_stiffness(&mut report);
            }
            if scene.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print_report(&report, &solver);
            }
        }
        Command::Curve {
            scene,
            from,
            to,
            deflection_to,
            points,
            csv,
            plot,
        } => {
            let (params, solver) = load(&scene)?;
            let report = solver.stiffness_report()?;
            let sweep = match (from, to, deflection_to) {
                (Some(from), Some(to), None) => Sweep::Force { from, to },
                (None, None, Some(to)) => Sweep::Displacement { to },
                _ => curve::default_sweep(&solver),
            };
            let rows = curve::sweep(&solver, &report, sweep, points)?;
            if let Some(path) = &plot {
                draw_curve(path, &params, &solver, &rows)?;
                eprintln!("bfp: wrote {}", path.display());
            }
            if scene.json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else if csv {
                print_csv(&rows);
            } else if plot.is_none() {
                print_curve(&rows);
            }
        }
        #[cfg(feature = "ros")]
        Command::Analyze(a) => analyze(a)?,
        #[cfg(feature = "ros")]
        Command::Load(a) => load_node(a)?,
        #[cfg(feature = "ros")]
        Command::Bench {
            samples,
            json,
            recorder: true,
            ..
        } => {
            let report = bfp_force::ros::recorder_bench::run(
                &std::env::temp_dir(),
                (samples as u64).max(100) * 50,
            )?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!("messages written            {:>12}", report.messages);
                println!("dropped                     {:>12}", report.dropped);
                println!(
                    "messages/s                  {:>12.0}",
                    report.messages_per_second
                );
                println!(
                    "payload MB/s (CDR in)       {:>12.2}",
                    report.payload_megabytes_per_second
                );
                println!(
                    "file MB/s (zstd out)        {:>12.2}",
                    report.file_megabytes_per_second
                );
                println!(
                    "file MB per minute at 1 kHz {:>12.3}",
                    report.megabytes_per_minute_at_1khz
                );
                println!(
                    "analyze exact, s / 1e6      {:>12.2}",
                    report.analyze_exact_seconds_per_million
                );
                println!(
                    "analyze table, s / 1e6      {:>12.2}",
                    report.analyze_table_seconds_per_million
                );
            }
        }
        Command::Bench {
            samples,
            json,
            plot,
            ..
        } => {
            let scenes = bench::standard_scenes(samples)?;
            let rows = bench::run(&scenes, |row| {
                if !json {
                    eprintln!("bfp bench: {} {} {} done", row.scene, row.tier, row.setting);
                }
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                print_bench(&rows);
            }
            if let Some(path) = &plot {
                draw_bench(path, &rows)?;
                eprintln!("bfp: wrote {}", path.display());
            }
        }
    }
    Ok(())
}

fn print_bench(rows: &[BenchRow]) {
    println!(
        "| {:<20} | {:<10} | {:<26} | {:>12} | {:>13} | {:>13} | {:>10} | {:>11} |",
        "scene",
        "tier",
        "setting",
        "ns/sample",
        "max rel err",
        "median rel",
        "build ms",
        "err/bound"
    );
    println!(
        "|{:-<22}|{:-<12}|{:-<28}|{:->14}|{:->15}|{:->15}|{:->12}|{:->13}|",
        "", "", "", "", "", "", "", ""
    );
    for r in rows {
        // The quadrature carries no bound of its own: it is the check.
        let over = if r.max_error_over_bound.is_nan() {
            "-".to_string()
        } else {
            format!("{:.3}", r.max_error_over_bound)
        };
        println!(
            "| {:<20} | {:<10} | {:<26} | {:>12.1} | {:>13.2e} | {:>13.2e} | {:>10.2} | {:>11} |",
            r.scene,
            r.tier,
            r.setting,
            r.ns_per_sample,
            r.max_rel_error,
            r.median_rel_error,
            r.build_us / 1e3,
            over
        );
    }
}

fn draw_bench(path: &std::path::Path, rows: &[BenchRow]) -> Result<()> {
    let colors = [
        plotters::style::RGBColor(200, 30, 30),
        plotters::style::RGBColor(30, 90, 200),
        plotters::style::RGBColor(0, 130, 60),
        plotters::style::RGBColor(150, 60, 160),
    ];
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    let groups: Vec<plot::Scatter> = scenes
        .iter()
        .enumerate()
        .map(|(i, s)| plot::Scatter {
            label: s.to_string(),
            color: colors[i % colors.len()],
            points: rows
                .iter()
                .filter(|r| r.scene == *s)
                .map(|r| {
                    (
                        r.ns_per_sample,
                        r.max_rel_error.max(1e-16),
                        format!("{} {}", r.tier, r.setting),
                    )
                })
                .collect(),
        })
        .collect();
    plot::draw_loglog(
        path,
        "bfp tiers: cost against accuracy",
        "time per sample [ns]",
        "max relative force error",
        &groups,
    )
}

/// `bfp solve`: a force is solved exactly; a measured deflection goes
/// through the tier asked for (or the params file's), as the node would
/// answer it, with the tier's bound.
fn solve(
    scene: &SceneArgs,
    force: Option<f64>,
    deflection: Option<f64>,
    tier: Option<Tier>,
    monte_carlo: Option<(usize, u64)>,
) -> Result<()> {
    let (mut params, solver) = load(scene)?;
    if monte_carlo.is_some() && !params.sigmas.any() {
        bail!("--monte-carlo draws the inputs from their *_sigma: the scene sets none");
    }
    let series = solver.scene().series_stiffness > 0.0;
    let (state, estimate, budget) = match (force, deflection) {
        (Some(f), None) => {
            if matches!(tier, Some(Tier::Linear | Tier::Table)) {
                bail!("--tier linear and table answer a measured --deflection; a --force is solved exactly");
            }
            let s = solver.solve_force(f)?;
            // The uncertainty of the force at this state's displacement.
            let budget = Propagation::new(&solver, &params.sigmas, params.piezo_sign)?
                .and_then(|p| p.budget(&solver, &s));
            (Some(s), None, budget)
        }
        (None, Some(x)) => {
            if let Some(t) = tier {
                params.tier = t;
            }
            let mut estimator = Estimator::with_options(
                &params,
                Default::default(),
                SolveOptions {
                    tolerance: scene.tolerance,
                },
            )?;
            let e = estimator.estimate(x);
            if !e.valid {
                bail!("{}", e.message);
            }
            let state = (e.tier == Tier::Exact)
                .then(|| estimator.last_exact_state().cloned())
                .flatten();
            let budget = estimator.budget(&e);
            (state, Some(e), budget)
        }
        _ => bail!("give exactly one of --force and --deflection"),
    };
    let force_now = state
        .as_ref()
        .map(|s| s.force)
        .or(estimate.as_ref().map(|e| e.force))
        .unwrap_or(f64::NAN);
    let mut note: Option<String> = estimate
        .as_ref()
        .and_then(|e| e.uncertainty_note)
        .or_else(|| {
            let s = state.as_ref()?;
            let p = Propagation::new(&solver, &params.sigmas, params.piezo_sign).ok()??;
            p.near_limit(s.force, budget.as_ref()?.force_uncertainty)
        })
        .map(str::to_string);
    let mc = match (monte_carlo, deflection) {
        (Some((n, seed)), Some(x)) => {
            let mc = bfp_force::cli::uncertainty::run_monte_carlo(
                &params,
                x,
                n,
                seed,
                SolveOptions {
                    tolerance: scene.tolerance,
                },
            );
            if let (Some(b), None) = (&budget, &note) {
                note = bfp_force::uncertainty::disagreement(&mc, force_now, b.force_uncertainty);
            }
            Some(mc)
        }
        _ => None,
    };
    if scene.json {
        let mut v = match (&state, &estimate) {
            (Some(s), _) => serde_json::to_value(s)?,
            (None, Some(e)) => json!({
                "force": e.force,
                "deflection": e.deflection,
                "displacement": e.displacement,
                "curvature_radius": e.curvature_radius,
                "projection_length": e.projection_length,
                "tension": e.tension,
                "contact_radius": e.contact_radius,
                "stiffness": e.stiffness,
                "past_force_maximum": e.status == bfp_force::tiers::Status::PastForceMaximum,
            }),
            (None, None) => unreachable!("a solve gives a state or an estimate"),
        };
        let (tier, bound, force_error, status) = match &estimate {
            Some(e) => (e.tier, e.relative_error_bound(), e.error_bound, e.status),
            None => {
                let s = state.as_ref().expect("a force solve gives a state");
                let e = exact_bound(&solver, s);
                let rel = if s.force != 0.0 {
                    e / s.force.abs()
                } else {
                    f64::INFINITY
                };
                (Tier::Exact, rel, e, bfp_force::tiers::Status::Ok)
            }
        };
        let o = v.as_object_mut().expect("an object");
        o.insert("pressure".into(), json!(solver.pressure()));
        o.insert("tier".into(), json!(tier));
        // serde_json writes a non-finite number as null: say so in words.
        o.insert(
            "error_bound".into(),
            if bound.is_finite() {
                json!(bound)
            } else {
                json!("inf")
            },
        );
        o.insert("force_error".into(), json!(force_error));
        o.insert("status".into(), json!(status));
        o.extend(bfp_force::cli::uncertainty::json_fields(
            budget.as_ref(),
            note.as_deref(),
        ));
        if let Some(mc) = &mc {
            if let serde_json::Value::Object(m) = serde_json::to_value(mc)? {
                o.extend(m);
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        match (&state, &estimate) {
            (Some(s), _) => print_state(s, solver.pressure(), series),
            (None, Some(e)) => print_estimate(e, series),
            (None, None) => {}
        }
        let (tier, force_error) = match &estimate {
            Some(e) => (e.tier, e.error_bound),
            None => {
                let s = state.as_ref().expect("a force solve gives a state");
                (Tier::Exact, exact_bound(&solver, s))
            }
        };
        println!(
            "tier                {:>12} (error bound {:.3e} pN)",
            tier.as_str(),
            force_error * 1e12
        );
        if let Some(b) = &budget {
            println!(
                "calibration sigma_f {}",
                bfp_force::cli::uncertainty::line(force_now, b, 1e12, "pN")
            );
        }
        if let Some(mc) = &mc {
            println!(
                "Monte Carlo ({} draws) mean {:.4} pN, std {:.4} pN, 95 % in [{:.4}, {:.4}] pN; refused {}, no state {}",
                mc.mc_draws,
                mc.mc_mean * 1e12,
                mc.mc_std * 1e12,
                mc.mc_p2_5 * 1e12,
                mc.mc_p97_5 * 1e12,
                mc.mc_refused,
                mc.mc_no_state
            );
        }
        if let Some(note) = &note {
            println!("{note}");
        }
    }
    Ok(())
}

/// The exact tier's bound for a force solve: the one the estimator gives.
fn exact_bound(solver: &Solver, s: &State) -> f64 {
    bfp_force::tiers::exact_error_bound(solver, s.force, s.stiffness)
}

fn print_estimate(e: &Estimate, series: bool) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        e.pressure,
        e.pressure / CMH2O
    );
    println!("force               {:12.4} pN", e.force * 1e12);
    println!("deflection dD       {:12.4} nm", e.deflection * 1e9);
    if series {
        println!(
            "displacement X      {:12.4} nm (dD + f/k)",
            e.displacement * 1e9
        );
    }
    println!("stiffness df/dD     {:12.6} pN/nm", e.stiffness * 1e3);
    println!("curvature radius R  {:12.6} um", e.curvature_radius * 1e6);
    println!("projection Lp       {:12.6} um", e.projection_length * 1e6);
    println!("contact radius Rc   {:12.6} um", e.contact_radius * 1e6);
    println!("tension sigma       {:12.6} mN/m", e.tension * 1e3);
    if !e.message.is_empty() {
        println!("{}", e.message);
    }
}

fn print_state(s: &State, pressure: f64, series: bool) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        pressure,
        pressure / CMH2O
    );
    println!("force               {:12.4} pN", s.force * 1e12);
    println!("deflection dD       {:12.4} nm", s.deflection * 1e9);
    if series {
        println!(
            "displacement X      {:12.4} nm (dD + f/k)",
            s.displacement * 1e9
        );
    }
    println!(
        "extension D         {:12.6} um (D0 = {:.6} um)",
        s.extension * 1e6,
        s.extension_at_zero_force * 1e6
    );
    println!("stiffness df/dD     {:12.6} pN/nm", s.stiffness * 1e3);
    println!("curvature radius R  {:12.6} um", s.curvature_radius * 1e6);
    println!("contour length L    {:12.6} um", s.contour_length * 1e6);
    println!("projection Lp       {:12.6} um", s.projection_length * 1e6);
    println!("contact radius Rc   {:12.6} um", s.contact_radius * 1e6);
    println!(
        "contact angle psi_c {:12.6} deg",
        s.contact_angle.to_degrees()
    );
    println!("tension sigma       {:12.6} mN/m", s.tension * 1e3);
    println!("area A              {:12.6} um^2", s.area * 1e12);
    println!("volume V            {:12.6} um^3", s.volume * 1e18);
    if s.past_force_maximum {
        println!("past the force maximum: df/dD < 0");
    }
}

fn print_report(r: &StiffnessReport, solver: &Solver) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        r.pressure,
        r.pressure / CMH2O
    );
    println!("k Eq. 29 (exact)    {:12.6} pN/nm", r.k_eq29 * 1e3);
    println!(
        "k Eq. 30            {:12.6} pN/nm ({:+.3} % of Eq. 29)",
        r.k_eq30 * 1e3,
        100.0 * (r.k_eq30 / r.k_eq29 - 1.0)
    );
    println!(
        "k Evans et al. 1995 {:12.6} pN/nm ({:+.3} % of Eq. 29)",
        r.k_evans * 1e3,
        100.0 * (r.k_evans / r.k_eq29 - 1.0)
    );
    println!("tension sigma0      {:12.6} mN/m", r.tension * 1e3);
    println!("cell radius R0      {:12.6} um", r.cell_radius * 1e6);
    println!("projection Lp0      {:12.6} um", r.projection_length * 1e6);
    println!("extension D0        {:12.6} um", r.extension * 1e6);
    println!("area A0             {:12.6} um^2", r.area * 1e12);
    println!("volume V0           {:12.6} um^3", r.volume * 1e18);
    println!("linear range (1 %)  {:12.4} nm", r.linear_range * 1e9);
    if let Some(u) = r.k_eq29_uncertainty {
        println!(
            "k Eq. 29 sigma      {:12.6} pN/nm (1 sigma, {:.2} %, calibration)",
            u * 1e3,
            100.0 * u / r.k_eq29
        );
    }
    for (label, limit) in [
        ("force limit", solver.force_limit()),
        ("push limit", solver.push_limit()),
    ] {
        if let Some(limit) = limit {
            println!(
                "{label:<19} {:12.4} pN at dD = {:.4} nm ({:?})",
                limit.state.force * 1e12,
                limit.state.deflection * 1e9,
                limit.kind
            );
        }
    }
    if let Some(end) = solver.pull_end() {
        println!(
            "largest deflection  {:12.4} nm (the branch ends there)",
            end * 1e9
        );
    }
}

const CSV_HEADER: &str = "force,deflection,displacement,extension,curvature_radius,contour_length,projection_length,tension,contact_radius,contact_angle,stiffness,past_force_maximum,force_eq29,force_eq30,force_evans";

fn print_csv(rows: &[CurvePoint]) {
    println!("{CSV_HEADER}");
    for r in rows {
        let s = &r.state;
        println!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e}",
            s.force,
            s.deflection,
            s.displacement,
            s.extension,
            s.curvature_radius,
            s.contour_length,
            s.projection_length,
            s.tension,
            s.contact_radius,
            s.contact_angle,
            s.stiffness,
            s.past_force_maximum,
            r.force_eq29,
            r.force_eq30,
            r.force_evans
        );
    }
}

fn print_curve(rows: &[CurvePoint]) {
    println!(
        "{:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "dD [nm]", "f [pN]", "Eq29 [pN]", "Evans [pN]", "Rc [um]", "k [pN/nm]", "Lp [um]"
    );
    for r in rows {
        let s = &r.state;
        println!(
            "{:12.3} {:12.4} {:12.4} {:12.4} {:12.5} {:12.5} {:12.5}{}",
            s.deflection * 1e9,
            s.force * 1e12,
            r.force_eq29 * 1e12,
            r.force_evans * 1e12,
            s.contact_radius * 1e6,
            s.stiffness * 1e3,
            s.projection_length * 1e6,
            if s.past_force_maximum {
                "  past f_max"
            } else {
                ""
            }
        );
    }
}

fn draw_curve(
    path: &std::path::Path,
    params: &Params,
    solver: &Solver,
    rows: &[CurvePoint],
) -> Result<()> {
    let dd: Vec<f64> = rows.iter().map(|r| r.state.deflection * 1e9).collect();
    let line = |label: &str, color, dashed, ys: Vec<f64>| Series {
        label: label.to_string(),
        color,
        dashed,
        points: dd.iter().copied().zip(ys).collect(),
    };
    let force = Panel {
        x_label: "deflection dD [nm]".into(),
        y_label: "force f [pN]".into(),
        series: vec![
            line(
                "exact (shooting solve)",
                plotters::style::RGBColor(0, 0, 0),
                false,
                rows.iter().map(|r| r.state.force * 1e12).collect(),
            ),
            line(
                "linear, Eq. 29",
                plotters::style::RGBColor(200, 30, 30),
                true,
                rows.iter().map(|r| r.force_eq29 * 1e12).collect(),
            ),
            line(
                "linear, Eq. 30",
                plotters::style::RGBColor(230, 140, 0),
                true,
                rows.iter().map(|r| r.force_eq30 * 1e12).collect(),
            ),
            line(
                "linear, Evans et al. 1995",
                plotters::style::RGBColor(30, 90, 200),
                true,
                rows.iter().map(|r| r.force_evans * 1e12).collect(),
            ),
        ],
    };
    // A glued contact keeps its radius: show how its angle turns instead.
    let contact = if params.contact == bfp_force::model::Contact::Fixed {
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "contact angle psi_c [deg]".into(),
            series: vec![line(
                "contact angle (f_max near 90 deg)",
                plotters::style::RGBColor(0, 120, 60),
                false,
                rows.iter()
                    .map(|r| r.state.contact_angle.to_degrees())
                    .collect(),
            )],
        }
    } else {
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "contact radius Rc [um]".into(),
            series: vec![line(
                "contact radius",
                plotters::style::RGBColor(0, 120, 60),
                false,
                rows.iter().map(|r| r.state.contact_radius * 1e6).collect(),
            )],
        }
    };
    let title = format!(
        "{} contact, R0 {} um, Rp {} um, Rc {} um, dp {:.3} cmH2O",
        params.contact.as_str(),
        params.cell_radius * 1e6,
        params.pipette_radius * 1e6,
        params.contact_radius * 1e6,
        solver.pressure() / CMH2O
    );
    plot::draw(path, &title, &[force, contact])
}

#[cfg(feature = "ros")]
#[derive(Args)]
struct AnalyzeArgs {
    /// The recording: the node's --record file, or a `ros2 bag record` MCAP with the input topics
    input: PathBuf,
    /// Tier to re-analyse with [default: exact]; with --events, giving it
    /// re-analyses (else the recorded estimates are used)
    #[arg(long, value_name = "linear|table|exact|auto")]
    tier: Option<String>,
    /// Scene to use instead of the one stored in the bag
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Write a new bag (same layout) with the re-analysed estimates
    #[arg(
        short = 'o',
        long = "output",
        value_name = "OUT.mcap",
        conflicts_with = "csv"
    )]
    output: Option<PathBuf>,
    /// Write the re-analysed samples (with --events: the events) as CSV
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
    /// Draw force against time and against deflection (with --events: the
    /// force trace with the events marked, and the rupture-force histogram)
    /// into FILE.svg or FILE.png
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// Contact events (cycles, bonds, ruptures, loading rates, clamps and
    /// lifetimes): from the recorded force/estimate messages, so they are
    /// the node's live ones exactly, or from a re-analysis when --tier is
    /// given or the bag has no estimates. --csv, --json and --plot then
    /// give the events
    #[arg(long)]
    events: bool,
    /// Topic (suffix) of the piezo JointState
    #[arg(long, default_value = "piezo/position")]
    piezo_topic: String,
    /// Topic (suffix) of the pipette FluidPressure
    #[arg(long, default_value = "pipette/pressure")]
    pressure_topic: String,
    /// Print the summary as JSON
    #[arg(long)]
    json: bool,
}

#[cfg(feature = "ros")]
#[cfg(feature = "ros")]
#[derive(Args)]
struct LoadArgs {
    /// The node's namespace
    #[arg(long, default_value = "/")]
    namespace: String,
    /// Piezo samples per second
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// How long to publish (s)
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Mean suction published on pipette/pressure (Pa)
    #[arg(long, default_value_t = 245.16625)]
    pressure: f64,
    /// Standard deviation of the pressure's Gaussian noise (Pa)
    #[arg(long, default_value_t = 0.0)]
    pressure_noise: f64,
    /// Peak of the piezo triangle wave (m; negative pushes with piezo_sign +1)
    #[arg(long, default_value_t = -2e-7, allow_hyphen_values = true)]
    amplitude: f64,
    /// Print one JSON object (sent, received, valid, rate_hz, p50_ms, p99_ms, max_ms)
    #[arg(long)]
    json: bool,
}

#[cfg(feature = "ros")]
fn load_node(a: LoadArgs) -> Result<()> {
    use bfp_force::ros::{args, load};
    let env = args::ros_env(|k| std::env::var(k).ok()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let report = load::run(
        &load::LoadOptions {
            namespace: a.namespace.clone(),
            rate_hz: a.rate,
            seconds: a.seconds,
            pressure: a.pressure,
            pressure_noise: a.pressure_noise,
            amplitude: a.amplitude,
        },
        &env,
    )
    .map_err(|e| anyhow::anyhow!(e))?;
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "sent {} received {} valid {} at {:.1} Hz (pressure messages {}): latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            report.sent,
            report.received,
            report.valid,
            report.rate_hz,
            report.pressures,
            report.p50_ms,
            report.p99_ms,
            report.max_ms
        );
    }
    Ok(())
}

fn analyze(a: AnalyzeArgs) -> Result<()> {
    use std::io::IsTerminal;

    use bfp_force::record::Bag;
    use bfp_force::ros::analyze::{self, Topics};

    let bag = Bag::read(&a.input)?;
    let mut params = analyze::scene_params(&bag, a.params.as_deref())?;
    let tier = a.tier.clone().unwrap_or_else(|| "exact".to_string());
    params
        .set("tier", bfp_force::scene::ParamValue::String(tier.clone()))
        .context("--tier")?;
    let topics = Topics {
        piezo: a.piezo_topic.clone(),
        pressure: a.pressure_topic.clone(),
        ..Topics::default()
    };
    if a.events {
        return analyze_events(&a, &bag, &params, &topics);
    }
    let bar = indicatif::ProgressBar::new(0);
    if a.json || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} samples ({per_sec}, eta {eta})",
        )
        .expect("a valid template"),
    );
    let (samples, summary) = analyze::analyze(&bag, &params, &topics, |done, total| {
        if done % 1000 == 0 || done == total {
            bar.set_length(total);
            bar.set_position(done);
        }
    })?;
    bar.finish_and_clear();
    if let Some(path) = &a.csv {
        analyze::write_csv(path, &samples)?;
    }
    if let Some(path) = &a.output {
        analyze::write_bag(path, &bag, &params, &topics, &samples)?;
    }
    if let Some(path) = &a.plot {
        draw_analysis(path, &samples)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("samples             {:>12}", summary.samples);
        println!("valid               {:>12}", summary.valid);
        println!("past force maximum  {:>12}", summary.past_force_maximum);
        println!("pressure messages   {:>12}", summary.pressure_messages);
        println!("parameter changes   {:>12}", summary.parameter_changes);
        println!("compared with live  {:>12}", summary.compared);
        println!(
            "max |live - now|    {:>12.4} pN",
            summary.max_force_difference * 1e12
        );
        println!(
            "rms |live - now|    {:>12.4} pN",
            summary.rms_force_difference * 1e12
        );
        println!(
            "time                {:>12.3} s ({:.2} s per million samples, tier {})",
            summary.seconds, summary.seconds_per_million_samples, tier
        );
    }
    Ok(())
}

/// `bfp analyze --events`: the events, their summary, the comparison with
/// the live ones recorded; CSV, JSON (an array of events) and a figure.
#[cfg(feature = "ros")]
fn analyze_events(
    a: &AnalyzeArgs,
    bag: &bfp_force::record::Bag,
    params: &Params,
    topics: &bfp_force::ros::analyze::Topics,
) -> Result<()> {
    use bfp_force::ros::{analyze, analyze_events as events};

    let recorded_source = a.tier.is_none() && events::recorded_estimate_count(bag, topics) > 0;
    let mut samples = Vec::new();
    let report = if recorded_source && a.output.is_none() {
        events::from_recorded_estimates(bag, params, topics)?
    } else {
        let (s, summary) = analyze::analyze(bag, params, topics, |_, _| {})?;
        samples = s;
        if let Some(path) = &a.output {
            analyze::write_bag(path, bag, params, topics, &samples)?;
        }
        if recorded_source {
            events::from_recorded_estimates(bag, params, topics)?
        } else {
            events::from_reanalysis(bag, &samples, summary.events, topics)?
        }
    };
    if let Some(path) = &a.csv {
        events::write_csv(path, &report.events)?;
    }
    if let Some(path) = &a.plot {
        let trace: Vec<(f64, f64)> = if report.source == events::Source::Recorded {
            recorded_trace(bag, topics)?
        } else {
            samples
                .iter()
                .filter(|s| s.estimate.valid)
                .map(|s| (s.stamp, s.estimate.force))
                .collect()
        };
        draw_events(path, &trace, &report)?;
        eprintln!("bfp: wrote {}", path.display());
    }
    let s = &report.summary;
    let (lo, hi) = s.adhesion_frequency_interval();
    let matching = report.matching_recorded();
    let source = match report.source {
        events::Source::Recorded => "the recorded estimates".to_string(),
        events::Source::Reanalysed => {
            format!(
                "a re-analysis, tier {}",
                a.tier.as_deref().unwrap_or("exact")
            )
        }
    };
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&events::records(&report.events))?
        );
        eprintln!(
            "bfp analyze: {} events from {source}; {} of {} recorded live events identical",
            report.events.len(),
            matching,
            report.recorded.len()
        );
        return Ok(());
    }
    let t0 = report
        .events
        .first()
        .map(|e| e.contact_start.to_secs_f64())
        .unwrap_or(0.0);
    println!(
        "{:>5} {:>10} {:>9} {:>10} {:>5} {:>10} {:>11} {:>9} {:>9}",
        "cycle",
        "start s",
        "contact s",
        "comp pN",
        "bond",
        "rupt pN",
        "rate pN/s",
        "clamp pN",
        "life s"
    );
    let cell = |v: f64, scale: f64, prec: usize| {
        if v.is_finite() {
            format!("{:.*}", prec, v * scale)
        } else {
            "-".to_string()
        }
    };
    for e in &report.events {
        println!(
            "{:>5} {:>10.3} {:>9.3} {:>10} {:>5} {:>10} {:>11} {:>9} {:>9}",
            e.cycle,
            e.contact_start.to_secs_f64() - t0,
            e.contact_duration,
            cell(e.compressive_force, 1e12, 2),
            if e.bond { "yes" } else { "no" },
            cell(e.rupture_force, 1e12, 2),
            cell(e.loading_rate, 1e12, 1),
            cell(e.clamp_force, 1e12, 2),
            cell(e.lifetime, 1.0, 3),
        );
    }
    println!("cycles              {:>12}", s.cycles);
    println!("bonds               {:>12}", s.bonds);
    println!(
        "adhesion frequency  {:>12.4} (95 % Wilson interval {:.4} .. {:.4})",
        s.adhesion_frequency(),
        lo,
        hi
    );
    println!(
        "bonds per contact   {:>12.4} (-ln(1 - P_a))",
        s.bonds_per_contact()
    );
    println!(
        "median rupture      {:>12.3} pN ({} ruptures, {} clamps)",
        s.median_rupture_force() * 1e12,
        s.ruptures,
        s.clamps
    );
    println!(
        "mean contact        {:>12.4} s, area {:.4} um^2 (pi Rc^2)",
        s.mean_contact_duration(),
        s.mean_contact_area() * 1e12
    );
    println!("discarded cycles    {:>12}", s.discarded);
    println!("events from         {source}");
    println!(
        "recorded live       {:>12} ({} identical)",
        report.recorded.len(),
        matching
    );
    Ok(())
}

/// (stamp s, force N) of the valid recorded estimates.
#[cfg(feature = "ros")]
fn recorded_trace(
    bag: &bfp_force::record::Bag,
    topics: &bfp_force::ros::analyze::Topics,
) -> Result<Vec<(f64, f64)>> {
    use bfp_force::ros::msgs::{from_cdr, ForceEstimate};
    let suffix = format!("/{}", topics.estimate.trim_start_matches('/'));
    let mut out = Vec::new();
    for m in &bag.messages {
        if m.topic == topics.estimate || m.topic.ends_with(&suffix) {
            let e: ForceEstimate = from_cdr(&m.data)
                .map_err(|e| anyhow::anyhow!("a force/estimate message does not decode: {e}"))?;
            if e.valid {
                out.push((e.header.stamp.to_secs_f64(), e.force));
            }
        }
    }
    Ok(out)
}

/// The force trace with the contacts, ruptures and clamps marked, above the
/// rupture-force histogram. The trace is drawn as the minimum and maximum
/// of each of 3000 time columns (every excursion stays visible).
#[cfg(feature = "ros")]
fn draw_events(
    path: &std::path::Path,
    trace: &[(f64, f64)],
    report: &bfp_force::ros::analyze_events::EventsReport,
) -> Result<()> {
    use plotters::style::RGBColor;
    let t0 = trace.first().map(|p| p.0).unwrap_or(0.0);
    let t1 = trace.last().map(|p| p.0).unwrap_or(1.0);
    let columns = 3000usize;
    let width = ((t1 - t0) / columns as f64).max(1e-9);
    let mut points: Vec<(f64, f64)> = Vec::with_capacity(2 * columns);
    // (column, its lowest point, its highest point)
    type Column = (usize, (f64, f64), (f64, f64));
    let mut column: Option<Column> = None;
    let flush = |c: Column, points: &mut Vec<(f64, f64)>| {
        let (_, lo, hi) = c;
        if lo.0 <= hi.0 {
            points.push(lo);
            points.push(hi);
        } else {
            points.push(hi);
            points.push(lo);
        }
    };
    for &(t, f) in trace {
        let x = t - t0;
        let y = f * 1e12;
        let k = (x / width) as usize;
        column = match column {
            Some((ck, lo, hi)) if ck == k => Some((
                ck,
                if y < lo.1 { (x, y) } else { lo },
                if y > hi.1 { (x, y) } else { hi },
            )),
            other => {
                if let Some(c) = other {
                    flush(c, &mut points);
                }
                Some((k, (x, y), (x, y)))
            }
        };
    }
    if let Some(c) = column {
        flush(c, &mut points);
    }
    let rel = |t: bfp_force::ros::msgs::Time| t.to_secs_f64() - t0;
    let ev = &report.events;
    let marks = vec![
        plot::Marks {
            label: "contact (impingement force)".into(),
            color: RGBColor(30, 90, 200),
            spans: ev
                .iter()
                .map(|e| plot::Span {
                    x0: rel(e.contact_start),
                    x1: rel(e.contact_end),
                    y: e.compressive_force * 1e12,
                })
                .collect(),
            points: vec![],
            filled: true,
        },
        plot::Marks {
            label: "clamp (force, lifetime)".into(),
            color: RGBColor(0, 150, 70),
            spans: ev
                .iter()
                .filter(|e| e.clamp_force.is_finite())
                .map(|e| plot::Span {
                    x0: rel(e.rupture_stamp) - e.lifetime,
                    x1: rel(e.rupture_stamp),
                    y: e.clamp_force * 1e12,
                })
                .collect(),
            points: vec![],
            filled: true,
        },
        plot::Marks {
            label: "rupture".into(),
            color: RGBColor(200, 30, 30),
            spans: vec![],
            points: ev
                .iter()
                .filter(|e| e.rupture_force.is_finite())
                .map(|e| (rel(e.rupture_stamp), e.rupture_force * 1e12))
                .collect(),
            filled: true,
        },
        plot::Marks {
            label: "no bond".into(),
            color: RGBColor(120, 120, 120),
            spans: vec![],
            points: ev
                .iter()
                .filter(|e| !e.bond)
                .map(|e| (rel(e.contact_end), 0.0))
                .collect(),
            filled: false,
        },
    ];
    let s = &report.summary;
    let (lo, hi) = s.adhesion_frequency_interval();
    let title = format!(
        "contact events: {} cycles, adhesion frequency {:.2} (95 % Wilson {:.2}..{:.2}), median rupture {:.1} pN",
        s.cycles,
        s.adhesion_frequency(),
        lo,
        hi,
        s.median_rupture_force() * 1e12
    );
    let ruptures: Vec<f64> = ev
        .iter()
        .filter(|e| e.rupture_force.is_finite())
        .map(|e| e.rupture_force * 1e12)
        .collect();
    let bins = (2 * (ruptures.len() as f64).sqrt().ceil() as usize).clamp(8, 40);
    plot::draw_trace_and_histogram(
        path,
        &title,
        &Series {
            label: "force".into(),
            color: RGBColor(0, 0, 0),
            dashed: false,
            points,
        },
        &marks,
        ("time [s]", "force [pN]"),
        &ruptures,
        bins,
        ("rupture force [pN]", "cycles"),
    )
}

#[cfg(feature = "ros")]
fn draw_analysis(
    path: &std::path::Path,
    samples: &[bfp_force::ros::analyze::Sample],
) -> Result<()> {
    let valid: Vec<_> = samples.iter().filter(|s| s.estimate.valid).collect();
    let t0 = valid.first().map(|s| s.stamp).unwrap_or(0.0);
    let black = plotters::style::RGBColor(0, 0, 0);
    let red = plotters::style::RGBColor(200, 30, 30);
    let mut time_series = vec![Series {
        label: "re-analysed".into(),
        color: black,
        dashed: false,
        points: valid
            .iter()
            .map(|s| (s.stamp - t0, s.estimate.force * 1e12))
            .collect(),
    }];
    let live: Vec<(f64, f64)> = valid
        .iter()
        .filter_map(|s| s.live_force.map(|f| (s.stamp - t0, f * 1e12)))
        .collect();
    if !live.is_empty() {
        time_series.push(Series {
            label: "live (recorded)".into(),
            color: red,
            dashed: true,
            points: live,
        });
    }
    let panels = [
        Panel {
            x_label: "time [s]".into(),
            y_label: "force [pN]".into(),
            series: time_series,
        },
        Panel {
            x_label: "deflection dD [nm]".into(),
            y_label: "force [pN]".into(),
            series: vec![Series {
                label: "re-analysed".into(),
                color: black,
                dashed: false,
                points: valid
                    .iter()
                    .map(|s| (s.estimate.deflection * 1e9, s.estimate.force * 1e12))
                    .collect(),
            }],
        },
    ];
    plot::draw(path, "bfp analyze: force of the recording", &panels)
}
