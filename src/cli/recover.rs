//! `bfp recover` (feature `ros`): a recording cut off by SIGKILL or power
//! loss rewritten into a complete file (summary, footer, rosbag2's
//! description), with a report of what was kept and what was dropped.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::record::{recover, Recovery};

/// Arguments of `bfp recover`.
#[derive(Args)]
pub struct RecoverArgs {
    /// The cut-off recording (only read)
    #[arg(value_name = "IN.mcap")]
    pub input: PathBuf,
    /// The complete file to write (not the input)
    #[arg(value_name = "OUT.mcap")]
    pub output: PathBuf,
    /// Print the report as JSON
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: RecoverArgs) -> Result<()> {
    let report = recover(&args.input, &args.output)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", text(&report));
    }
    Ok(())
}

/// The human report: what was kept, per topic, the time range and what was
/// dropped at the end.
pub fn text(r: &Recovery) -> String {
    let mut out = String::new();
    let torn = if r.partial_chunk_messages > 0 {
        format!(
            " (and {} from the torn chunk at the end)",
            r.partial_chunk_messages
        )
    } else {
        String::new()
    };
    out.push_str(&format!(
        "{} -> {}: {} messages from {} whole chunks{torn}\n",
        r.input.display(),
        r.output.display(),
        r.messages,
        r.chunks
    ));
    match r.log_times {
        Some((first, last)) => out.push_str(&format!(
            "log time {first} .. {last} ns since the epoch ({:.3} s)\n",
            (last - first) as f64 * 1e-9
        )),
        None => out.push_str("no messages\n"),
    }
    if r.finished {
        out.push_str("the input was finished (it had its footer): nothing dropped\n");
    } else {
        out.push_str(&format!(
            "dropped at the end: {} of {} bytes ({})\n",
            r.bytes_dropped,
            r.input_bytes,
            r.stopped.as_deref().unwrap_or("cut off")
        ));
    }
    let metadata = if r.metadata.is_empty() {
        "none".to_string()
    } else {
        r.metadata.join(", ")
    };
    out.push_str(&format!("metadata kept: {metadata}\n"));
    if r.attachments > 0 {
        out.push_str(&format!("attachments kept: {}\n", r.attachments));
    }
    if r.orphan_messages > 0 {
        out.push_str(&format!(
            "left out: {} messages on channels the file never declared\n",
            r.orphan_messages
        ));
    }
    let width = r.per_topic.keys().map(String::len).max().unwrap_or(0);
    for (topic, n) in &r.per_topic {
        out.push_str(&format!("  {topic:<width$}  {n}\n"));
    }
    out
}
