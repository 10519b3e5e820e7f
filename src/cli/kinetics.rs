//! `bfp kinetics INPUT...`: kinetic parameters from contact events, pooled
//! over event files (the JSON array or CSV of `bfp analyze --events`, or a
//! lab's own CSV: [`super::kinetics_input`]) and MCAP recordings (their
//! events as `bfp analyze --events` finds them), folders expanded to the
//! .mcap/.json/.csv files in them. Inputs are read in parallel (`--jobs`),
//! results in input order, so they do not depend on the thread count.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};

use super::kinetics_input::{self as input, Format, NotEventFile, Window};
use crate::kinetics::{self, Event, Options, Report};

#[derive(clap::Args, Debug, Clone)]
pub struct KineticsArgs {
    /// Event files (JSON or CSV of `bfp analyze --events`), MCAP recordings, or folders of them
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Temperature (K)
    #[arg(long, default_value_t = kinetics::DEFAULT_TEMPERATURE)]
    pub temperature: f64,
    /// Print JSON (SI units)
    #[arg(long)]
    pub json: bool,
    /// Draw the spectra, the most-probable forces, the lifetimes and the
    /// adhesion frequency into FILE.svg or FILE.png
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Threads (default: all cores)
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Intervals by percentile bootstrap with N resamples instead of the
    /// profile likelihood
    #[arg(long, value_name = "N")]
    pub bootstrap: Option<usize>,
    /// The observable window's lower end for the lifetimes of event files
    /// (s; the detector's event_clamp_min_duration), for every event file.
    /// Without it a file's own `min_lifetime` column is used, else a file of
    /// `bfp analyze --events` gets the detector's default 0.02 s and any
    /// other file none (0). A recording uses the value it was recorded with
    /// (or this, if larger)
    #[arg(long, value_name = "S")]
    pub min_lifetime: Option<f64>,
    /// Read the file's column HEADER as bfp's NAME (rupture_force,
    /// loading_rate, clamp_force, lifetime, contact_duration, contact_radius,
    /// bond, cycle, min_lifetime, recording); repeatable
    #[arg(long = "column", value_name = "NAME=HEADER")]
    pub columns: Vec<String>,
    /// The unit of columns whose header states none: force=pN|nN|N,
    /// rate=pN/s|nN/s|N/s, time=s|ms|us, length=nm|um|m (default SI);
    /// repeatable
    #[arg(long = "unit", value_name = "DIM=UNIT")]
    pub units: Vec<String>,
    /// Every contact's area (um^2), for files without a contact_radius
    #[arg(long, value_name = "UM2")]
    pub contact_area: Option<f64>,
    /// Refit every clamp model with the window's lower end t_min from 0 up
    /// to the median lifetime (`clamp.window_scan`; drawn with --plot)
    #[arg(long)]
    pub window_scan: bool,
}

/// The events of one input, and where they came from.
#[derive(Debug, Clone)]
pub struct Input {
    pub path: PathBuf,
    pub events: Vec<Event>,
    /// The detector's cycle number of each event.
    pub cycles: Vec<u64>,
    /// A per-event recording name the file itself gave (a `recording`
    /// column), if any.
    pub names: Vec<Option<String>>,
    /// The window its lifetimes get unless a row states its own, and why.
    pub window: Window,
}

/// A recording's events as `bfp analyze --events` finds them (the same
/// [`crate::tools::analyze_batch::analyze_one`]): from the recorded
/// estimates when it has them, else from a re-analysis at the exact tier;
/// the window from its recorded `event_clamp_min_duration`.
#[cfg(feature = "ros")]
pub fn read_mcap(path: &Path, min_lifetime: Option<f64>) -> Result<Input> {
    use crate::tools::analyze_batch::{analyze_one, Request};
    let request = Request {
        events: true,
        ..Request::default()
    };
    let outcome = analyze_one(path, &request).with_context(|| format!("{}", path.display()))?;
    let report = outcome.events.expect("events asked for");
    let recorded = outcome.params.events.clamp_min_duration;
    let window = min_lifetime.map_or(recorded, |m| m.max(recorded));
    Ok(Input {
        path: path.to_path_buf(),
        cycles: report.events.iter().map(|e| e.cycle as u64).collect(),
        names: vec![None; report.events.len()],
        events: report
            .events
            .iter()
            .map(|e| Event {
                bond: e.bond,
                rupture_force: e.rupture_force,
                loading_rate: e.loading_rate,
                clamp_force: e.clamp_force,
                lifetime: e.lifetime,
                contact_duration: e.contact_duration,
                contact_radius: e.contact_radius,
                min_lifetime: window,
            })
            .collect(),
        window: Window {
            min_lifetime: window,
            reason: match min_lifetime {
                Some(m) if m > recorded => "--min-lifetime (above the recorded one)".into(),
                _ => "the recording's event_clamp_min_duration".into(),
            },
        },
    })
}

#[cfg(not(feature = "ros"))]
pub fn read_mcap(path: &Path, _: Option<f64>) -> Result<Input> {
    bail!(
        "{}: reading MCAP needs bfp built with the `ros` feature",
        path.display()
    )
}

/// One input by its extension.
pub fn read(path: &Path, fmt: &Format, min_lifetime: Option<f64>) -> Result<Input> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let table = match ext.as_deref() {
        Some("mcap") => {
            let mut input = read_mcap(path, min_lifetime)?;
            if let Some(a) = fmt.contact_area {
                for e in &mut input.events {
                    e.contact_radius = (a / std::f64::consts::PI).sqrt();
                }
            }
            return Ok(input);
        }
        Some("json") => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            input::json_table(path, &text)?
        }
        Some("csv") => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            input::csv_table(path, &text)?
        }
        _ => bail!(
            "{}: not an event file (.json, .csv) or a recording (.mcap)",
            path.display()
        ),
    };
    let f = input::events(path, &table, fmt, min_lifetime)?;
    Ok(Input {
        path: path.to_path_buf(),
        events: f.events,
        cycles: f.cycles,
        names: f.names,
        window: f.window,
    })
}

/// Reads every input on the current rayon pool, one progress bar for the
/// batch; results in input order.
/// Files of a folder that were not event files, and why.
pub type Skipped = Vec<(PathBuf, String)>;

/// A file found in a folder that is not an event file is skipped with a
/// note (`skipped`: the file and why); one named on the command line is an
/// error.
pub fn read_all(
    files: &[(PathBuf, bool)],
    fmt: &Format,
    min_lifetime: Option<f64>,
    bar: &indicatif::ProgressBar,
) -> Result<(Vec<Input>, Skipped)> {
    use rayon::prelude::*;
    bar.set_length(files.len() as u64);
    let out: Vec<Result<Input>> = files
        .par_iter()
        .map(|(f, _)| {
            let r = read(f, fmt, min_lifetime);
            bar.inc(1);
            r
        })
        .collect();
    let (mut inputs, mut skipped) = (Vec::new(), Vec::new());
    for (r, (f, in_folder)) in out.into_iter().zip(files) {
        match r {
            Ok(i) => inputs.push(i),
            Err(e) if *in_folder && e.downcast_ref::<NotEventFile>().is_some() => {
                skipped.push((f.clone(), e.to_string()))
            }
            Err(e) => return Err(e),
        }
    }
    Ok((inputs, skipped))
}

/// The distinct windows of an input's events: one number, or a list.
fn windows(events: &[Event]) -> Value {
    let mut w: Vec<f64> = events.iter().map(|e| e.min_lifetime).collect();
    w.sort_by(f64::total_cmp);
    w.dedup();
    match w.as_slice() {
        [one] => json!(one),
        many => json!(many),
    }
}

/// The JSON of the report, with the inputs and each excluded event's
/// recording and cycle.
pub fn to_json(report: &Report, inputs: &[Input], skipped: &[(PathBuf, String)]) -> Value {
    let mut j = serde_json::to_value(report).expect("a report serialises");
    let several = inputs.len() > 1;
    let mut owner = Vec::new();
    for (k, inp) in inputs.iter().enumerate() {
        for i in 0..inp.events.len() {
            owner.push((k, i));
        }
    }
    if let Some(list) = j.get_mut("excluded").and_then(|v| v.as_array_mut()) {
        for x in list {
            let Some(e) = x.get("event").and_then(|v| v.as_u64()) else {
                continue;
            };
            let (k, i) = owner[e as usize];
            let inp = &inputs[k];
            x["cycle"] = json!(inp.cycles[i]);
            if several || inp.names[i].is_some() {
                let name = inp.names[i]
                    .clone()
                    .unwrap_or_else(|| inp.path.display().to_string());
                x["recording"] = json!(name);
            }
        }
    }
    j["inputs"] = json!(inputs
        .iter()
        .map(|i| json!({
            "recording": i.path.display().to_string(),
            "events": i.events.len(),
            "min_lifetime": windows(&i.events),
            "window": i.window.reason,
        }))
        .collect::<Vec<_>>());
    if !skipped.is_empty() {
        j["skipped"] = json!(skipped
            .iter()
            .map(|(f, why)| json!({"file": f.display().to_string(), "reason": why}))
            .collect::<Vec<_>>());
    }
    j
}

/// The window scan's steps between t_min = 0 and the median lifetime.
const WINDOW_SCAN_STEPS: usize = 10;

pub fn run(args: KineticsArgs) -> Result<()> {
    if let Some(m) = args.min_lifetime {
        if !(m >= 0.0 && m.is_finite()) {
            bail!("--min-lifetime {m} is not a number >= 0");
        }
    }
    if args.jobs == Some(0) {
        bail!("--jobs 0: give at least 1 thread");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("the thread pool")?;
    let fmt = Format::parse(&args.columns, &args.units, args.contact_area)?;
    let files = input::expand(&args.inputs)?;
    let bar = {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::new(files.len() as u64);
        if args.json || !std::io::stderr().is_terminal() || files.len() < 2 {
            bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} inputs (eta {eta})")
                .expect("a valid template"),
        );
        bar
    };
    let opts = Options {
        temperature: args.temperature,
        bootstrap: args.bootstrap.unwrap_or(0),
    };
    let (inputs, skipped, report) = pool.install(|| -> Result<_> {
        let (inputs, skipped) = read_all(&files, &fmt, args.min_lifetime, &bar)?;
        for (f, why) in &skipped {
            eprintln!("bfp: skipped {}: not an event file ({why})", f.display());
        }
        let events: Vec<Event> = inputs
            .iter()
            .flat_map(|i| i.events.iter().cloned())
            .collect();
        let mut report = kinetics::analyze(&events, &opts)?;
        if args.window_scan {
            report.clamp.window_scan = Some(kinetics::clamp::window_scan(
                &report.clamp.data,
                &opts,
                WINDOW_SCAN_STEPS,
            ));
        }
        Ok((inputs, skipped, report))
    })?;
    bar.finish_and_clear();
    if let Some(path) = &args.plot {
        crate::plot::kinetics::draw(path, &report)?;
        eprintln!("bfp: wrote {}", path.display());
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&report, &inputs, &skipped))?
        );
    } else {
        print_table(&report, &inputs);
    }
    Ok(())
}

fn ci(e: Option<&kinetics::Estimate>, scale: f64) -> String {
    match e {
        None => "-".into(),
        Some(e) => {
            let end = |v: Option<f64>| v.map_or("inf".to_string(), |v| format!("{:.4}", v * scale));
            format!(
                "{:.4} [{} .. {}]",
                e.value * scale,
                end(e.ci95.0),
                end(e.ci95.1)
            )
        }
    }
}

fn print_table(r: &Report, inputs: &[Input]) {
    let kt = kinetics::BOLTZMANN * r.temperature;
    println!(
        "{} events from {} input(s), T = {} K, intervals: {}",
        r.events,
        inputs.len(),
        r.temperature,
        match &r.interval {
            kinetics::IntervalMethod::ProfileLikelihood => "95 % profile likelihood".to_string(),
            kinetics::IntervalMethod::Bootstrap { resamples } =>
                format!("95 % percentile bootstrap ({resamples} resamples)"),
            kinetics::IntervalMethod::Wald => "95 % Wald".to_string(),
        }
    );
    println!("rupture-force spectrum: {} ramp ruptures", r.dfs.n);
    for (name, m) in [
        ("bell", &r.dfs.bell),
        ("dhs_cusp", &r.dfs.dhs_cusp),
        ("dhs_linear_cubic", &r.dfs.dhs_linear_cubic),
    ] {
        match m {
            kinetics::ModelResult::LeftOut { reason } => {
                println!("  {name:<17} left out: {reason}")
            }
            kinetics::ModelResult::Fitted(f) => println!(
                "  {name:<17} x_beta {} nm, k_off {} 1/s{}, lnL {:.2}, AIC {:.2}",
                ci(f.get("x_beta"), 1e9),
                ci(f.get("k_off"), 1.0),
                f.get("barrier")
                    .map(|_| format!(", barrier {} kT", ci(f.get("barrier"), 1.0 / kt)))
                    .unwrap_or_default(),
                f.log_likelihood,
                f.aic
            ),
        }
    }
    println!("  best (AIC)        {}", r.dfs.best.unwrap_or("-"));
    match &r.dfs.classic {
        Some(c) => println!(
            "  classic view      {} rate bins, F* = {:.2} pN + {:.3} pN ln(r / 1 N/s): x_beta {:.4} nm, k_off {:.4} 1/s",
            c.bins.len(),
            c.intercept * 1e12,
            c.slope * 1e12,
            c.x_beta * 1e9,
            c.k_off
        ),
        None => println!(
            "  classic view      left out: {}",
            r.dfs.classic_left_out.as_deref().unwrap_or("-")
        ),
    }
    println!(
        "force-clamp lifetimes: {} (window t >= {} s)",
        r.clamp.n, r.clamp.min_lifetime
    );
    // Each window once, with how many inputs got it and why: a folder of
    // many files stays a few lines.
    let mut said: Vec<(String, String, usize)> = Vec::new();
    for i in inputs {
        let w = windows(&i.events).to_string();
        match said
            .iter_mut()
            .find(|(a, b, _)| *a == w && *b == i.window.reason)
        {
            Some(s) => s.2 += 1,
            None => said.push((w, i.window.reason.clone(), 1)),
        }
    }
    for (w, why, n) in &said {
        println!("  window t_min {w} s for {n} input(s): {why}");
    }
    for b in &r.clamp.bins {
        println!(
            "  {:>8.2} pN  n {:>4}  1/k {:.4} s [{:.4} .. {:.4}]",
            b.force * 1e12,
            b.n,
            b.lifetime_mean,
            b.lifetime_ci95[0],
            b.lifetime_ci95[1]
        );
    }
    for (name, m) in [
        ("slip", &r.clamp.slip),
        ("catch_slip", &r.clamp.catch_slip),
        ("two_state", &r.clamp.two_state),
    ] {
        match m {
            kinetics::ModelResult::LeftOut { reason } => {
                println!("  {name:<11} left out: {reason}")
            }
            kinetics::ModelResult::Fitted(f) => {
                let parts: Vec<String> = f
                    .parameters
                    .iter()
                    .map(|p| {
                        let nm = p.name.starts_with('x');
                        format!(
                            "{} {}{}",
                            p.name,
                            ci(Some(p), if nm { 1e9 } else { 1.0 }),
                            if nm { " nm" } else { " 1/s" }
                        )
                    })
                    .collect();
                println!(
                    "  {name:<11} {}, lnL {:.2}, AIC {:.2}",
                    parts.join(", "),
                    f.log_likelihood,
                    f.aic
                );
                if !f.at_bound.is_empty() {
                    println!(
                        "  {:<11} at the search range's bound: {}",
                        "",
                        f.at_bound.join(", ")
                    );
                }
            }
        }
    }
    println!("  best (AIC)  {}", r.clamp.best.unwrap_or("-"));
    if let Some(scan) = &r.clamp.window_scan {
        print_scan(scan);
    }
    println!(
        "adhesion frequency: {} cycles, {} bonds",
        r.adhesion.n, r.adhesion.bonds
    );
    for b in &r.adhesion.bins {
        println!(
            "  t_c {:>8.3} s  n {:>4}  P {:.3} [{:.3} .. {:.3}]",
            b.contact_duration, b.n, b.frequency, b.ci95[0], b.ci95[1]
        );
    }
    match &r.adhesion.fit {
        kinetics::ModelResult::LeftOut { reason } => println!("  fit left out: {reason}"),
        kinetics::ModelResult::Fitted(f) => println!(
            "  fit m_k {} 1/um^2, k_off {} 1/s, lnL {:.2}",
            ci(f.get("m_k"), 1e-12),
            ci(f.get("k_off"), 1.0),
            f.log_likelihood
        ),
    }
    if !r.excluded.is_empty() {
        println!("excluded: {} (see --json for each)", r.excluded.len());
    }
}

fn print_scan(scan: &[kinetics::clamp::ScanRow]) {
    println!("  window scan (each model refitted to the lifetimes >= t_min):");
    for row in scan {
        let parts: Vec<String> = row
            .models
            .iter()
            .map(|(name, m)| match m {
                kinetics::clamp::ScanFit::LeftOut(why) => format!("{name} left out ({why})"),
                kinetics::clamp::ScanFit::Fitted {
                    parameters, aic, ..
                } => {
                    let p: Vec<String> = parameters
                        .iter()
                        .map(|(k, v)| {
                            if k.starts_with("x_") {
                                format!("{k} {:.4} nm", v * 1e9)
                            } else {
                                format!("{k} {v:.4} 1/s")
                            }
                        })
                        .collect();
                    format!("{name} {} AIC {aic:.2}", p.join(" "))
                }
            })
            .collect();
        println!(
            "    t_min {:.4} s  n {:>4}  {}  best {}",
            row.min_lifetime,
            row.n,
            parts.join("; "),
            row.best.unwrap_or("-")
        );
    }
}
