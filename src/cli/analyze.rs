//! `bfp analyze` (feature `ros`): a recording's forces re-computed with any
//! tier, or its contact events (`--events`), as a summary, CSV, JSON, a new
//! bag or a figure; several recordings (files or folders of .mcap) spread
//! over the cores (`--jobs`), every event and summary naming its recording.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Serialize;

use crate::plot;
use crate::scene::Params;

/// Arguments of `bfp analyze`.
#[derive(Args)]
pub struct AnalyzeArgs {
    /// Recordings (the node's --record file, or a `ros2 bag record` MCAP with
    /// the input topics), or folders of them (their .mcap files, sorted)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Tier to re-analyse with [default: exact]; with --events, giving it
    /// re-analyses (else the recorded estimates are used)
    #[arg(long, value_name = "linear|table|exact|auto")]
    pub tier: Option<String>,
    /// Scene to use instead of the one stored in the bag
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Write a new bag (same layout) with the re-analysed estimates (one
    /// recording only)
    #[arg(
        short = 'o',
        long = "output",
        value_name = "OUT.mcap",
        conflicts_with = "csv"
    )]
    pub output: Option<PathBuf>,
    /// Write the re-analysed samples (with --events: the events) as CSV;
    /// with several recordings a first column `recording` names each row's
    #[arg(long, value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// Draw force against time and against deflection (with --events: the
    /// force trace with the events marked, and the rupture-force histogram)
    /// into FILE.svg or FILE.png (one recording only)
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Contact events (cycles, bonds, ruptures, loading rates, clamps and
    /// lifetimes): from the recorded force/estimate messages, so they are
    /// the node's live ones exactly, or from a re-analysis when --tier is
    /// given or the bag has no estimates. --csv, --json and --plot then
    /// give the events
    #[arg(long)]
    pub events: bool,
    /// Topic (suffix) of the piezo JointState
    #[arg(long, default_value = "piezo/position")]
    pub piezo_topic: String,
    /// Topic (suffix) of the pipette FluidPressure
    #[arg(long, default_value = "pipette/pressure")]
    pub pressure_topic: String,
    /// Print the summary as JSON (several recordings: an array, each with
    /// its `recording`; with --events the events, each with its `recording`)
    #[arg(long)]
    pub json: bool,
    /// Threads for several recordings (default: all cores); the results do
    /// not depend on it
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

/// Files and folders -> files: a folder gives its files with one of the
/// extensions `exts` (lower case, sorted by name); a file is taken as given.
pub fn expand(inputs: &[PathBuf], exts: &[&str]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.is_file()
                        && f.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
                })
                .collect();
            files.sort();
            if files.is_empty() {
                let list: Vec<String> = exts.iter().map(|e| format!(".{e}")).collect();
                bail!(
                    "{}: no {} files in the folder",
                    p.display(),
                    list.join(", ")
                );
            }
            out.extend(files);
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    Ok(out)
}

/// A rayon pool of `jobs` threads (None: all cores).
pub fn pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    if jobs == Some(0) {
        bail!("--jobs 0: give at least 1 thread");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .context("the thread pool")
}

/// The batch's one progress bar (on stderr, hidden when it is not a
/// terminal or the output is JSON).
pub fn batch_bar(n: usize, what: &str, hidden: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let bar = indicatif::ProgressBar::new(n as u64);
    if hidden || !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} (eta {{eta}})"
        ))
        .expect("a valid template"),
    );
    bar
}

/// A row that names its recording first.
#[derive(Serialize)]
struct Named<'a, T: Serialize> {
    recording: &'a str,
    #[serde(flatten)]
    row: T,
}

/// Re-analyses the recording of `a.inputs` (or, with `--events`, finds its
/// contact events) and prints the summary; several recordings go to
/// `run_batch`.
pub fn run(a: AnalyzeArgs) -> Result<()> {
    use std::io::IsTerminal;

    use crate::record::Bag;
    use crate::tools::analyze::{self, Topics};

    let files = expand(&a.inputs, &["mcap"])?;
    if files.len() > 1 {
        return run_batch(&a, &files);
    }
    let bag = Bag::read(&files[0])?;
    let mut params = analyze::scene_params(&bag, a.params.as_deref())?;
    let tier = a.tier.clone().unwrap_or_else(|| "exact".to_string());
    params
        .set("tier", crate::scene::ParamValue::String(tier.clone()))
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
        plot::analysis::draw(path, &samples)?;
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
fn analyze_events(
    a: &AnalyzeArgs,
    bag: &crate::record::Bag,
    params: &Params,
    topics: &crate::tools::analyze::Topics,
) -> Result<()> {
    use crate::tools::{analyze, analyze_events as events};

    let (report, reanalysis) =
        events::find_events(bag, params, topics, a.tier.is_some(), a.output.is_some())?;
    let samples = reanalysis.map(|(s, _)| s).unwrap_or_default();
    if let Some(path) = &a.output {
        analyze::write_bag(path, bag, params, topics, &samples)?;
    }
    if let Some(path) = &a.csv {
        events::write_csv(path, &report.events, params.events.clamp_min_duration)?;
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
        plot::events::draw(path, &trace, &report)?;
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
            serde_json::to_string_pretty(&events::records(
                &report.events,
                params.events.clamp_min_duration
            ))?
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
fn recorded_trace(
    bag: &crate::record::Bag,
    topics: &crate::tools::analyze::Topics,
) -> Result<Vec<(f64, f64)>> {
    use crate::ros::msgs::{from_cdr, ForceEstimate};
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

/// `bfp analyze IN...` with several recordings: each analysed as one would
/// be, over `--jobs` threads, one progress bar, results in input order.
fn run_batch(a: &AnalyzeArgs, files: &[PathBuf]) -> Result<()> {
    use crate::ros::events::{EventRecord, EVENT_COLUMNS};
    use crate::tools::analyze::Topics;
    use crate::tools::analyze_batch::{self, Request};

    if a.output.is_some() || a.plot.is_some() {
        bail!(
            "-o/--output and --plot take one recording, {} given (run them one recording at a time)",
            files.len()
        );
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if a.csv.is_some() {
        if let Some(n) = names.iter().find(|n| n.contains([',', '\n', '"'])) {
            bail!("{n}: a recording named with a comma, quote or newline cannot be a CSV field");
        }
    }
    let request = Request {
        params: a.params.clone(),
        tier: a.tier.clone(),
        topics: Topics {
            piezo: a.piezo_topic.clone(),
            pressure: a.pressure_topic.clone(),
            ..Topics::default()
        },
        events: a.events,
        keep_samples: a.csv.is_some() && !a.events,
    };
    let pool = pool(a.jobs)?;
    let bar = batch_bar(files.len(), "recordings", a.json);
    let results = pool.install(|| analyze_batch::analyze_all(files, &request, &|| bar.inc(1)));
    bar.finish_and_clear();
    let outcomes = results
        .into_iter()
        .zip(files)
        .map(|(r, f)| r.with_context(|| format!("{}", f.display())))
        .collect::<Result<Vec<_>>>()?;
    if a.events {
        let reports: Vec<_> = outcomes
            .iter()
            .map(|o| {
                (
                    o.events.as_ref().expect("events asked for"),
                    o.params.events.clamp_min_duration,
                )
            })
            .collect();
        if let Some(path) = &a.csv {
            use std::io::Write;
            let io = |e: std::io::Error| anyhow::anyhow!("{}: {e}", path.display());
            let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
            writeln!(w, "recording,{}", EVENT_COLUMNS.join(",")).map_err(io)?;
            for (name, (r, window)) in names.iter().zip(&reports) {
                for e in &r.events {
                    writeln!(w, "{name},{}", EventRecord::of(e, *window).csv_row()).map_err(io)?;
                }
            }
            w.flush().map_err(io)?;
        }
        if a.json {
            let rows: Vec<_> = names
                .iter()
                .zip(&reports)
                .flat_map(|(name, (r, window))| {
                    r.events.iter().map(move |e| Named {
                        recording: name,
                        row: EventRecord::of(e, *window),
                    })
                })
                .collect();
            println!("{}", serde_json::to_string_pretty(&rows)?);
            eprintln!(
                "bfp analyze: {} events from {} recordings",
                rows.len(),
                files.len()
            );
            return Ok(());
        }
        println!(
            "{:>7} {:>6} {:>6} {:>9} {:>7} {:>11} {:>10}  recording",
            "cycles", "bonds", "clamps", "ruptures", "P_a", "median pN", "source"
        );
        let (mut cycles, mut bonds) = (0, 0);
        for (name, (r, _)) in names.iter().zip(&reports) {
            let s = &r.summary;
            cycles += s.cycles;
            bonds += s.bonds;
            println!(
                "{:>7} {:>6} {:>6} {:>9} {:>7.4} {:>11.3} {:>10}  {name}",
                s.cycles,
                s.bonds,
                s.clamps,
                s.ruptures,
                s.adhesion_frequency(),
                s.median_rupture_force() * 1e12,
                match r.source {
                    crate::tools::analyze_events::Source::Recorded => "recorded",
                    crate::tools::analyze_events::Source::Reanalysed => "re-analysis",
                }
            );
        }
        println!(
            "{} recordings, {cycles} cycles, {bonds} bonds (bfp kinetics fits them)",
            files.len()
        );
        return Ok(());
    }
    let summaries: Vec<_> = outcomes
        .iter()
        .map(|o| o.summary.as_ref().expect("a re-analysis"))
        .collect();
    if let Some(path) = &a.csv {
        let blocks: Vec<(&str, &[crate::tools::analyze::Sample])> = names
            .iter()
            .zip(&outcomes)
            .map(|(n, o)| (n.as_str(), o.samples.as_slice()))
            .collect();
        crate::tools::analyze::write_csv_named(path, &blocks)?;
    }
    if a.json {
        let rows: Vec<_> = names
            .iter()
            .zip(&summaries)
            .map(|(name, s)| Named {
                recording: name,
                row: s,
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    let tier = a.tier.as_deref().unwrap_or("exact");
    println!(
        "{:>10} {:>10} {:>9} {:>10} {:>14} {:>9}  recording",
        "samples", "valid", "past max", "compared", "max |d| pN", "time s"
    );
    for (name, s) in names.iter().zip(&summaries) {
        println!(
            "{:>10} {:>10} {:>9} {:>10} {:>14.4} {:>9.3}  {name}",
            s.samples,
            s.valid,
            s.past_force_maximum,
            s.compared,
            s.max_force_difference * 1e12,
            s.seconds
        );
    }
    println!(
        "{} recordings, {} samples, tier {tier}",
        files.len(),
        summaries.iter().map(|s| s.samples).sum::<u64>()
    );
    Ok(())
}
