//! `bfp play` (feature `ros`): a recording republished at its recorded pace
//! by [`crate::tools::play`], with `/clock` on request.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{anyhow, Result};
use clap::Args;

use crate::tools::play::{self, PlayOptions, Recording};

/// Arguments of `bfp play`.
#[derive(Args)]
pub struct PlayArgs {
    /// Recordings (MCAP, the node's --record or ros2 bag record's); their
    /// messages are merged by log time
    #[arg(required = true, value_name = "REC.mcap")]
    pub inputs: Vec<PathBuf>,
    /// Publish /clock (rosgraph_msgs/msg/Clock, best effort, keep last 1)
    /// in the recording's time at HZ, and before each message its log time
    #[arg(long, value_name = "HZ", num_args = 0..=1, default_missing_value = "40")]
    pub clock: Option<f64>,
    /// Playback speed: 2 plays twice as fast
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub rate: f64,
    /// Play only these topics (names as recorded, e.g. /piezo/position)
    #[arg(long, value_name = "TOPIC", num_args = 1..)]
    pub topics: Vec<String>,
    /// Start again at the end, forever (the clock jumps back at each pass)
    #[arg(long = "loop")]
    pub looping: bool,
    /// Seconds to wait before the first message (after --wait-for-subscribers)
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub delay: f64,
    /// Before the first message, wait until every played topic has at least
    /// N matched subscribers (/clock not counted); 0 = start at once
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub wait_for_subscribers: usize,
}

/// Reads the recordings, plays them and prints the messages sent per topic.
pub fn run(a: PlayArgs) -> Result<()> {
    use crate::ros::args;
    play::check_rate(a.rate).map_err(|e| anyhow!(e))?;
    if let Some(hz) = a.clock {
        play::check_clock_hz(hz).map_err(|e| anyhow!(e))?;
    }
    if !(a.delay >= 0.0 && a.delay.is_finite()) {
        return Err(anyhow!("--delay {}: must be >= 0 s", a.delay));
    }
    let env = args::ros_env(|k| std::env::var(k).ok()).map_err(|e| anyhow!("{e}"))?;
    let rec = Recording::load(&a.inputs, &a.topics, a.clock.is_some()).map_err(|e| anyhow!(e))?;
    let options = PlayOptions {
        rate: a.rate,
        clock_hz: a.clock,
        looping: a.looping,
        delay: Duration::from_secs_f64(a.delay),
        wait_for_subscribers: a.wait_for_subscribers,
    };
    let terminal = std::io::stderr().is_terminal();
    if terminal {
        let first = rec.messages.first().map(|m| m.log_time).unwrap_or(0);
        let last = rec.messages.last().map(|m| m.log_time).unwrap_or(0);
        eprintln!(
            "bfp play: {} messages over {:.1} s of recording on {} topics at rate {}{}",
            rec.messages.len(),
            (last - first) as f64 * 1e-9,
            rec.topics.len(),
            a.rate,
            match a.clock {
                Some(hz) => format!(", /clock at {hz} Hz"),
                None => String::new(),
            }
        );
        for t in &rec.topics {
            eprintln!("  {} ({}; {})", t.name, t.type_name, t.qos.describe());
        }
    }
    let bar = indicatif::ProgressBar::new(rec.messages.len() as u64);
    if terminal {
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} messages (eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let report = play::run(&rec, &options, &env, &bar).map_err(|e| anyhow!(e))?;
    bar.finish_and_clear();
    println!("{}", report.line());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        play: PlayArgs,
    }

    fn parse(args: &[&str]) -> PlayArgs {
        Cli::try_parse_from(std::iter::once("bfp-play").chain(args.iter().copied()))
            .unwrap()
            .play
    }

    #[test]
    fn clock_takes_an_optional_rate_and_the_default_is_ros2_bag_plays() {
        let a = parse(&["a.mcap", "b.mcap", "--clock"]);
        assert_eq!(a.clock, Some(play::DEFAULT_CLOCK_HZ));
        assert_eq!(a.inputs.len(), 2);
        assert_eq!(parse(&["a.mcap", "--clock", "100"]).clock, Some(100.0));
        assert_eq!(parse(&["--clock=10", "a.mcap"]).clock, Some(10.0));
        assert_eq!(parse(&["a.mcap"]).clock, None);
        let a = parse(&["a.mcap", "--topics", "/x", "/y", "--loop", "--rate", "-1"]);
        assert_eq!(a.topics, ["/x", "/y"]);
        assert!(a.looping);
        assert_eq!(a.rate, -1.0);
    }
}
