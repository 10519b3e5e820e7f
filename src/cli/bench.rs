//! `bfp bench`: the cost and error of every tier on the standard scenes, as
//! a table, JSON or a figure; `--recorder` (feature `ros`) measures the
//! MCAP recorder instead; `--batch N` (feature `ros`) times `bfp analyze`
//! over N recordings on 1 and on 2 threads.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::bench::{self, BenchRow};
use crate::plot;

/// Arguments of `bfp bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Samples per sweep
    #[arg(long, default_value_t = 2000)]
    pub samples: usize,
    /// Print the rows as a JSON array
    #[arg(long)]
    pub json: bool,
    /// Draw error against cost into FILE.svg or FILE.png
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Measure the MCAP recorder instead: throughput, file size, re-analysis time
    #[cfg(feature = "ros")]
    #[arg(long)]
    pub recorder: bool,
    /// Time `bfp analyze --events --tier exact` over N synthetic recordings
    /// (written to the temp folder, removed after) with --jobs 1 and
    /// --jobs 2, and check that both give the same results
    #[cfg(feature = "ros")]
    #[arg(long, value_name = "N")]
    pub batch: Option<usize>,
    /// Contact cycles per recording of --batch (about 1 s, 1000 samples each)
    #[cfg(feature = "ros")]
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub cycles: usize,
}

/// Runs the tier bench (or, with `--recorder`, the recorder bench) and
/// prints its rows.
pub fn run(args: BenchArgs) -> Result<()> {
    #[cfg(feature = "ros")]
    if args.recorder {
        return recorder(&args);
    }
    #[cfg(feature = "ros")]
    if let Some(n) = args.batch {
        return batch(n, args.cycles, args.json);
    }
    let BenchArgs {
        samples,
        json,
        plot,
        ..
    } = args;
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
        plot::bench::draw(path, &rows)?;
        eprintln!("bfp: wrote {}", path.display());
    }
    Ok(())
}

/// `bfp bench --recorder`: throughput, file size and re-analysis time of
/// the MCAP recorder.
#[cfg(feature = "ros")]
fn recorder(args: &BenchArgs) -> Result<()> {
    let (samples, json) = (args.samples, args.json);
    let report =
        crate::tools::recorder_bench::run(&std::env::temp_dir(), (samples as u64).max(100) * 50)?;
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
    Ok(())
}

/// `bfp bench --batch N`: the batch re-analysis on 1 and on 2 threads.
#[cfg(feature = "ros")]
fn batch(recordings: usize, cycles: usize, json: bool) -> Result<()> {
    if recordings < 2 || cycles == 0 {
        anyhow::bail!("--batch needs at least 2 recordings and --cycles at least 1");
    }
    if !json {
        eprintln!(
            "bfp bench: {recordings} recordings of {cycles} cycles, bfp analyze --events --tier exact on 1 and on 2 threads"
        );
    }
    let r = crate::tools::analyze_batch::bench(&std::env::temp_dir(), recordings, cycles)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("recordings                  {:>12}", r.recordings);
        println!("samples (exact tier)        {:>12}", r.samples);
        println!("events                      {:>12}", r.events);
        println!("cores                       {:>12}", r.cores);
        println!("--jobs 1                    {:>12.3} s", r.seconds_jobs_1);
        println!("--jobs 2                    {:>12.3} s", r.seconds_jobs_2);
        println!("speed-up                    {:>12.2}", r.speedup);
        println!(
            "cores used (CPU / wall)     {:>7.2}, {:.2}",
            r.cores_used_jobs_1, r.cores_used_jobs_2
        );
        println!("identical results           {:>12}", r.identical);
    }
    if !r.identical {
        anyhow::bail!("--jobs 1 and --jobs 2 gave different results");
    }
    Ok(())
}

fn print_bench(rows: &[BenchRow]) {
    println!(
        "| {:<20} | {:<10} | {:<26} | {:>12} | {:>13} | {:>13} | {:>10} | {:>11} | {:>11} |",
        "scene",
        "tier",
        "setting",
        "ns/sample",
        "max rel err",
        "median rel",
        "build ms",
        "err/bound",
        "cross-check"
    );
    println!(
        "|{:-<22}|{:-<12}|{:-<28}|{:->14}|{:->15}|{:->15}|{:->12}|{:->13}|{:->13}|",
        "", "", "", "", "", "", "", "", ""
    );
    for r in rows {
        // The shooting carries no bound here: it is the check.
        let over = if r.max_error_over_bound.is_nan() {
            "-".to_string()
        } else {
            format!("{:.3}", r.max_error_over_bound)
        };
        let check = r
            .cross_check
            .map(|c| format!("{c:.2e}"))
            .unwrap_or_else(|| "-".into());
        println!(
            "| {:<20} | {:<10} | {:<26} | {:>12.1} | {:>13.2e} | {:>13.2e} | {:>10.2} | {:>11} | {:>11} |",
            r.scene,
            r.tier,
            r.setting,
            r.ns_per_sample,
            r.max_rel_error,
            r.median_rel_error,
            r.build_us / 1e3,
            over,
            check
        );
    }
}
