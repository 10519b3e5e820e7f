//! `bfp kinetics INPUT...`: kinetic parameters from contact events, pooled
//! over event files (the JSON array or CSV of `bfp analyze --events`) and
//! MCAP recordings (their events as `bfp analyze --events` finds them),
//! folders expanded to the .mcap/.json/.csv files in them. Inputs are read
//! in parallel (`--jobs`), results in input order, so they do not depend on
//! the thread count.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Value};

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
    /// (s; the detector's event_clamp_min_duration). A recording uses the
    /// value it was recorded with (or this, if larger)
    #[arg(long, value_name = "S")]
    pub min_lifetime: Option<f64>,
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
    pub min_lifetime: f64,
}

/// Files and folders -> files, folders expanded (sorted) to their
/// .mcap/.json/.csv.
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    #[cfg(feature = "ros")]
    {
        crate::cli::analyze::expand(inputs, &["mcap", "json", "csv"])
    }
    #[cfg(not(feature = "ros"))]
    {
        let mut out = Vec::new();
        for p in inputs {
            if p.is_file() {
                out.push(p.clone());
            } else {
                bail!(
                    "{}: no such file (folders need bfp built with the `ros` feature)",
                    p.display()
                );
            }
        }
        Ok(out)
    }
}

fn number(v: Option<&Value>, key: &str, path: &Path, row: usize) -> Result<f64> {
    match v {
        None => bail!("{}: event {row} has no `{key}`", path.display()),
        Some(Value::Null) => Ok(f64::NAN),
        Some(Value::Number(n)) => n
            .as_f64()
            .ok_or_else(|| anyhow!("{}: event {row}: `{key}` is not a number", path.display())),
        Some(other) => bail!(
            "{}: event {row}: `{key}` is {other}, not a number",
            path.display()
        ),
    }
}

const KEYS: [&str; 7] = [
    "rupture_force",
    "loading_rate",
    "clamp_force",
    "lifetime",
    "contact_duration",
    "contact_radius",
    "cycle",
];

/// The JSON array `bfp analyze --events --json` prints (NaN as null).
pub fn read_json(path: &Path, text: &str, min_lifetime: f64) -> Result<Input> {
    let v: Value =
        serde_json::from_str(text).with_context(|| format!("{}: not JSON", path.display()))?;
    let rows = v
        .as_array()
        .ok_or_else(|| anyhow!("{}: expected a JSON array of events", path.display()))?;
    let mut input = Input {
        path: path.to_path_buf(),
        events: Vec::new(),
        cycles: Vec::new(),
        names: Vec::new(),
        min_lifetime,
    };
    for (i, r) in rows.iter().enumerate() {
        let row = i + 1;
        let bond = match r.get("bond") {
            Some(Value::Bool(b)) => *b,
            _ => bail!("{}: event {row} has no boolean `bond`", path.display()),
        };
        let x: Vec<f64> = KEYS
            .iter()
            .map(|k| number(r.get(*k), k, path, row))
            .collect::<Result<_>>()?;
        input.events.push(Event {
            bond,
            rupture_force: x[0],
            loading_rate: x[1],
            clamp_force: x[2],
            lifetime: x[3],
            contact_duration: x[4],
            contact_radius: x[5],
            min_lifetime,
        });
        input.cycles.push(if x[6].is_finite() {
            x[6] as u64
        } else {
            row as u64
        });
        input.names.push(
            r.get("recording")
                .and_then(|v| v.as_str())
                .map(str::to_string),
        );
    }
    Ok(input)
}

/// The CSV `bfp analyze --events --csv` writes (a header row, NaN as an
/// empty field); columns found by name.
pub fn read_csv(path: &Path, text: &str, min_lifetime: f64) -> Result<Input> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| anyhow!("{}: empty CSV", path.display()))?
        .split(',')
        .map(str::trim)
        .collect();
    let col = |k: &str| {
        header
            .iter()
            .position(|h| *h == k)
            .ok_or_else(|| anyhow!("{}: no `{k}` column", path.display()))
    };
    let bond_col = col("bond")?;
    let cols: Vec<usize> = KEYS.iter().map(|k| col(k)).collect::<Result<_>>()?;
    let rec_col = header.iter().position(|h| *h == "recording");
    let mut input = Input {
        path: path.to_path_buf(),
        events: Vec::new(),
        cycles: Vec::new(),
        names: Vec::new(),
        min_lifetime,
    };
    for (i, line) in lines.enumerate() {
        let row = i + 1;
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != header.len() {
            bail!(
                "{}: row {row} has {} fields, the header {}",
                path.display(),
                f.len(),
                header.len()
            );
        }
        let bond = match f[bond_col] {
            "true" => true,
            "false" => false,
            other => bail!(
                "{}: row {row}: bond {other:?} is not true or false",
                path.display()
            ),
        };
        let x: Vec<f64> = cols
            .iter()
            .zip(KEYS)
            .map(|(&c, k)| {
                if f[c].is_empty() {
                    Ok(f64::NAN)
                } else {
                    f[c].parse::<f64>().map_err(|_| {
                        anyhow!(
                            "{}: row {row}: `{k}` {:?} is not a number",
                            path.display(),
                            f[c]
                        )
                    })
                }
            })
            .collect::<Result<_>>()?;
        input.events.push(Event {
            bond,
            rupture_force: x[0],
            loading_rate: x[1],
            clamp_force: x[2],
            lifetime: x[3],
            contact_duration: x[4],
            contact_radius: x[5],
            min_lifetime,
        });
        input.cycles.push(if x[6].is_finite() {
            x[6] as u64
        } else {
            row as u64
        });
        input
            .names
            .push(rec_col.map(|c| f[c].to_string()).filter(|s| !s.is_empty()));
    }
    Ok(input)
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
        min_lifetime: window,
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
pub fn read(path: &Path, min_lifetime: Option<f64>) -> Result<Input> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let window = min_lifetime.unwrap_or(kinetics::DEFAULT_MIN_LIFETIME);
    match ext.as_deref() {
        Some("mcap") => read_mcap(path, min_lifetime),
        Some("json") => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            read_json(path, &text, window)
        }
        Some("csv") => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            read_csv(path, &text, window)
        }
        _ => bail!(
            "{}: not an event file (.json, .csv) or a recording (.mcap)",
            path.display()
        ),
    }
}

/// Reads every input on the current rayon pool, one progress bar for the
/// batch; results in input order.
pub fn read_all(
    files: &[PathBuf],
    min_lifetime: Option<f64>,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<Input>> {
    use rayon::prelude::*;
    bar.set_length(files.len() as u64);
    let out: Vec<Result<Input>> = files
        .par_iter()
        .map(|f| {
            let r = read(f, min_lifetime);
            bar.inc(1);
            r
        })
        .collect();
    out.into_iter().collect()
}

/// The JSON of the report, with the inputs and each excluded event's
/// recording and cycle.
pub fn to_json(report: &Report, inputs: &[Input]) -> Value {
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
            "min_lifetime": i.min_lifetime,
        }))
        .collect::<Vec<_>>());
    j
}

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
    let files = expand(&args.inputs)?;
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
    let (inputs, report) = pool.install(|| -> Result<_> {
        let inputs = read_all(&files, args.min_lifetime, &bar)?;
        let events: Vec<Event> = inputs
            .iter()
            .flat_map(|i| i.events.iter().cloned())
            .collect();
        let report = kinetics::analyze(&events, &opts)?;
        Ok((inputs, report))
    })?;
    bar.finish_and_clear();
    if let Some(path) = &args.plot {
        crate::plot::kinetics::draw(path, &report)?;
        eprintln!("bfp: wrote {}", path.display());
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&report, &inputs))?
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
    for (name, m) in [("slip", &r.clamp.slip), ("catch_slip", &r.clamp.catch_slip)] {
        match m {
            kinetics::ModelResult::LeftOut { reason } => {
                println!("  {name:<11} left out: {reason}")
            }
            kinetics::ModelResult::Fitted(f) => {
                let parts: Vec<String> = f
                    .parameters
                    .iter()
                    .map(|p| {
                        let nm = p.name.starts_with("x_");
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
            }
        }
    }
    println!("  best (AIC)  {}", r.clamp.best.unwrap_or("-"));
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
