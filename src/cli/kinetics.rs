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
    /// Goodness-of-fit p-values by a parametric bootstrap of N simulated
    /// data sets per model, each refitted, instead of the asymptotic ones
    /// (which take the fitted parameters as known, and so come out large)
    #[arg(long, value_name = "N")]
    pub gof_bootstrap: Option<usize>,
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
    kinetics::clamp::windows_json(events.iter().map(|e| e.min_lifetime))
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
        gof_bootstrap: args.gof_bootstrap.unwrap_or(0),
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
            let warm = report.clamp.two_state.fit().map(|f| f.theta.clone());
            report.clamp.window_scan = Some(kinetics::clamp::window_scan(
                &report.clamp.data,
                &opts,
                WINDOW_SCAN_STEPS,
                warm.as_deref(),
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

/// A number to four significant digits: plain from 0.001 to 9999, else
/// in engineering notation (1.000e-10 prints 100.0e-12, not 0.0000).
pub fn eng(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return match v {
            v if v.is_nan() => "NaN".into(),
            v if v > 0.0 => "inf".into(),
            _ => "-inf".into(),
        };
    }
    // Decimals that leave four significant digits of m.
    let decimals = |m: f64| (3 - m.abs().log10().floor() as i32).max(0) as usize;
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let d = decimals(v);
        let text = format!("{v:.d$}");
        // Rounded up past a power of ten (9.9999 -> 10.000): one digit fewer.
        return match text.parse::<f64>() {
            Ok(r) if r.abs() < 1e4 && decimals(r) < d => format!("{v:.*}", decimals(r)),
            _ => text,
        };
    }
    let mut e = (a.log10().floor() as i32).div_euclid(3) * 3;
    let mut m = v / 10f64.powi(e);
    let mut d = decimals(m);
    if format!("{:.d$}", m.abs()).starts_with("1000") {
        // Rounded up to the next power of a thousand: 1.000 of it.
        e += 3;
        m /= 1000.0;
        d = 3;
    }
    format!("{m:.d$}e{e}")
}

/// "value [lo .. hi]" in `scale` units: an end the data do not bound is
/// `inf` above, and below `-inf` for a signed parameter (else its lower
/// end is 0, a positive parameter's bound).
fn ci(e: Option<&kinetics::Estimate>, scale: f64, signed: bool) -> String {
    match e {
        None => "-".into(),
        Some(e) => {
            let lo = e.ci95.0.map_or(
                if signed {
                    "-inf".to_string()
                } else {
                    "0".to_string()
                },
                |v| eng(v * scale),
            );
            let hi = e.ci95.1.map_or("inf".to_string(), |v| eng(v * scale));
            format!("{} [{lo} .. {hi}]", eng(e.value * scale))
        }
    }
}

/// The lines under a fitted model: its goodness of fit, parameters at a
/// bound, and those weakly identified.
fn print_fit_notes(f: &kinetics::Fit) {
    let pad = " ".repeat(19);
    if let Some(g) = &f.gof {
        let what = if g.method.starts_with("kolmogorov") {
            "KS D"
        } else {
            "chi-square"
        };
        let way = match (g.resamples, g.dof) {
            (Some(n), _) => format!("parametric bootstrap, {n} sets"),
            (None, Some(d)) => format!("{d} dof, asymptotic"),
            (None, None) => "asymptotic, conservative".into(),
        };
        println!(
            "{pad}goodness of fit: {what} {}, p {} ({way}){}",
            eng(g.statistic),
            eng(g.p_value),
            if g.p_value < 0.05 {
                ": rejected at 5 %"
            } else {
                ""
            }
        );
    }
    if !f.at_bound.is_empty() {
        println!(
            "{pad}at the search range's bound: {}",
            f.at_bound.join(", ")
        );
    }
    let mut weak: Vec<(&str, Vec<&str>)> = Vec::new();
    for w in &f.weakly_identified {
        if w.reason.starts_with("at the search") {
            continue;
        }
        match weak.iter_mut().find(|(p, _)| *p == w.parameter) {
            Some((_, r)) => r.push(&w.reason),
            None => weak.push((w.parameter, vec![&w.reason])),
        }
    }
    if !weak.is_empty() {
        let parts: Vec<String> = weak
            .iter()
            .map(|(p, r)| format!("{p} ({})", r.join("; ")))
            .collect();
        println!("{pad}weakly identified: {}", parts.join(", "));
    }
}

/// Unit and scale of a parameter for the table.
fn unit(model: &str, name: &str, kt: f64) -> (&'static str, f64) {
    match name {
        "barrier" => ("kT", 1.0 / kt),
        "m_k" => ("1/um^2", 1e-12),
        n if n.starts_with('x') => ("nm", 1e9),
        _ if model == "adhesion" || name.starts_with('k') => ("1/s", 1.0),
        _ => ("", 1.0),
    }
}

fn print_model(label: &str, m: &kinetics::ModelResult, kt: f64) {
    match m {
        kinetics::ModelResult::LeftOut { reason } => println!("  {label:<17} left out: {reason}"),
        kinetics::ModelResult::Fitted(f) => {
            let parts: Vec<String> = f
                .parameters
                .iter()
                .map(|p| {
                    let (u, scale) = unit(f.model, p.name, kt);
                    let signed = f.model == "two_state" && p.name.starts_with('x');
                    format!("{} {} {u}", p.name, ci(Some(p), scale, signed))
                })
                .collect();
            println!(
                "  {label:<17} {}, lnL {} (density in {}), AIC {}",
                parts.join(", "),
                eng(f.log_likelihood),
                f.density_unit,
                eng(f.aic)
            );
            print_fit_notes(f);
        }
    }
}

/// The window's lower end as a reader wants it: one value or a few.
fn window_text(v: &Value) -> String {
    match v {
        Value::Array(a) => a
            .iter()
            .map(|x| eng(x.as_f64().unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", "),
        x => eng(x.as_f64().unwrap_or(f64::NAN)),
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
    let excluded_from = |part: &str| r.excluded.iter().any(|x| x.part == part);
    if r.dfs.n == 0 && !excluded_from("dfs") {
        println!("rupture-force spectrum: no ramp ruptures");
    } else {
        println!("rupture-force spectrum: {} ramp ruptures", r.dfs.n);
        for (name, m) in [
            ("bell", &r.dfs.bell),
            ("dhs_cusp", &r.dfs.dhs_cusp),
            ("dhs_linear_cubic", &r.dfs.dhs_linear_cubic),
        ] {
            print_model(name, m, kt);
        }
        println!("  best (AIC)        {}", r.dfs.best.unwrap_or("-"));
        match &r.dfs.classic {
            Some(c) => println!(
                "  classic view      {} rate bins, F* = {} pN + {} pN ln(r / 1 N/s): x_beta {} nm, k_off {} 1/s",
                c.bins.len(),
                eng(c.intercept * 1e12),
                eng(c.slope * 1e12),
                eng(c.x_beta * 1e9),
                eng(c.k_off)
            ),
            None => println!(
                "  classic view      left out: {}",
                r.dfs.classic_left_out.as_deref().unwrap_or("-")
            ),
        }
    }
    if r.clamp.n == 0 && !excluded_from("clamp") {
        println!("force-clamp lifetimes: none");
    } else {
        println!(
            "force-clamp lifetimes: {} (window t >= {} s)",
            r.clamp.n,
            if r.clamp.n == 0 {
                "-".to_string()
            } else {
                window_text(&r.clamp.min_lifetime)
            }
        );
        // Each window once, with how many inputs got it and why: a folder
        // of many files stays a few lines.
        let mut said: Vec<(String, String, usize)> = Vec::new();
        for i in inputs {
            let w = window_text(&windows(&i.events));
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
                "  {:>9} pN  n {:>4}  1/k {} s [{} .. {}]",
                eng(b.force * 1e12),
                b.n,
                eng(b.lifetime_mean),
                eng(b.lifetime_ci95[0]),
                eng(b.lifetime_ci95[1])
            );
        }
        for (name, m) in [
            ("slip", &r.clamp.slip),
            ("catch_slip", &r.clamp.catch_slip),
            ("two_state", &r.clamp.two_state),
        ] {
            print_model(name, m, kt);
        }
        println!("  best (AIC)        {}", r.clamp.best.unwrap_or("-"));
        if let Some(scan) = &r.clamp.window_scan {
            print_scan(scan);
        }
    }
    if r.adhesion.n == 0 && !excluded_from("adhesion") {
        println!("adhesion frequency: no contact cycles with a duration");
    } else {
        println!(
            "adhesion frequency: {} cycles, {} bonds",
            r.adhesion.n, r.adhesion.bonds
        );
        for b in &r.adhesion.bins {
            println!(
                "  t_c {:>9} s  n {:>4}  P {:.3} [{:.3} .. {:.3}]",
                eng(b.contact_duration),
                b.n,
                b.frequency,
                b.ci95[0],
                b.ci95[1]
            );
        }
        print_model("fit", &r.adhesion.fit, kt);
    }
    if !r.excluded_counts.is_empty() {
        let parts: Vec<String> = r
            .excluded_counts
            .iter()
            .map(|c| format!("{} {} ({})", c.part, c.events, c.kind))
            .collect();
        println!("excluded: {} (--json lists each)", parts.join(", "));
    }
    for n in &r.notes {
        println!("note: {n}");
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
                            if k.starts_with('x') {
                                format!("{k} {} nm", eng(v * 1e9))
                            } else {
                                format!("{k} {} 1/s", eng(*v))
                            }
                        })
                        .collect();
                    format!("{name} {} AIC {}", p.join(" "), eng(*aic))
                }
            })
            .collect();
        println!(
            "    t_min {} s  n {:>4}  {}  best {}",
            eng(row.min_lifetime),
            row.n,
            parts.join("; "),
            row.best.unwrap_or("-")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::eng;

    #[test]
    fn numbers_print_in_four_digits_plain_or_engineering() {
        let cases = [
            (0.0, "0"),
            (0.4123456, "0.4123"),
            (12.345, "12.35"),
            (-3.0, "-3.000"),
            (1234.5, "1234"),
            (0.001, "0.001000"),
            (1e-10, "100.0e-12"),
            (2.5e-4, "250.0e-6"),
            (6.6e11, "660.0e9"),
            (12345.0, "12.35e3"),
            (-4.2e-9, "-4.200e-9"),
            (9.99999e-7, "1.000e-6"),
            (9.99999, "10.00"),
            (0.099_999_9, "0.1000"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (v, want) in cases {
            assert_eq!(eng(v), want, "{v:e}");
        }
    }
}
