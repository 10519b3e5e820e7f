//! `bfp analyze` (feature `ros`): a recording's forces re-computed with any
//! tier, or its contact events (`--events`), as a summary, CSV, JSON, a new
//! bag or a figure.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use crate::plot;
use crate::scene::Params;

/// Arguments of `bfp analyze`.
#[derive(Args)]
pub struct AnalyzeArgs {
    /// The recording: the node's --record file, or a `ros2 bag record` MCAP with the input topics
    pub input: PathBuf,
    /// Tier to re-analyse with [default: exact]; with --events, giving it
    /// re-analyses (else the recorded estimates are used)
    #[arg(long, value_name = "linear|table|exact|auto")]
    pub tier: Option<String>,
    /// Scene to use instead of the one stored in the bag
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Write a new bag (same layout) with the re-analysed estimates
    #[arg(
        short = 'o',
        long = "output",
        value_name = "OUT.mcap",
        conflicts_with = "csv"
    )]
    pub output: Option<PathBuf>,
    /// Write the re-analysed samples (with --events: the events) as CSV
    #[arg(long, value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// Draw force against time and against deflection (with --events: the
    /// force trace with the events marked, and the rupture-force histogram)
    /// into FILE.svg or FILE.png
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
    /// Print the summary as JSON
    #[arg(long)]
    pub json: bool,
}

/// Re-analyses the recording `a.input` (or, with `--events`, finds its
/// contact events) and prints the summary.
pub fn run(a: AnalyzeArgs) -> Result<()> {
    use std::io::IsTerminal;

    use crate::record::Bag;
    use crate::tools::analyze::{self, Topics};

    let bag = Bag::read(&a.input)?;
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
