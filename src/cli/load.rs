//! `bfp load` (feature `ros`): drives a running node with the load generator
//! of [`crate::tools::load`] and prints the round-trip latency.

use anyhow::Result;
use clap::Args;

/// Arguments of `bfp load`.
#[derive(Args)]
pub struct LoadArgs {
    /// The node's namespace
    #[arg(long, default_value = "/")]
    pub namespace: String,
    /// Piezo samples per second
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// How long to publish (s)
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Mean suction published on pipette/pressure (Pa)
    #[arg(long, default_value_t = 245.16625)]
    pub pressure: f64,
    /// Standard deviation of the pressure's Gaussian noise (Pa)
    #[arg(long, default_value_t = 0.0)]
    pub pressure_noise: f64,
    /// Peak of the piezo triangle wave (m; negative pushes with piezo_sign +1)
    #[arg(long, default_value_t = -2e-7, allow_hyphen_values = true)]
    pub amplitude: f64,
    /// Print one JSON object (sent, received, valid, rate_hz, p50_ms, p99_ms, max_ms, and the node's hop breakdown as `node`)
    #[arg(long)]
    pub json: bool,
    /// DDS-Security enclave (with ROS_SECURITY_ENABLE=true; default /bfp_load; ROS_SECURITY_ENCLAVE_OVERRIDE wins)
    #[arg(long, value_name = "/NAME")]
    pub enclave: Option<String>,
}

/// Publishes piezo samples and pressure at the node for `--seconds`, then
/// prints what came back.
pub fn run(a: LoadArgs) -> Result<()> {
    use crate::ros::args;
    use crate::tools::load;
    let env = args::ros_env(|k| std::env::var(k).ok()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let report = load::run(
        &load::LoadOptions {
            namespace: a.namespace.clone(),
            rate_hz: a.rate,
            seconds: a.seconds,
            pressure: a.pressure,
            pressure_noise: a.pressure_noise,
            amplitude: a.amplitude,
            enclave: a.enclave.clone(),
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
        match &report.node {
            Some(h) => {
                let f = |x: &load::Hop| format!("{:.0}/{:.0}/{:.0}", x.p50_us, x.p99_us, x.max_us);
                println!(
                    "node (us p50/p99/max, median of {} 1 s periods): queue {}, compute {}, publish {}, in the node {}; \
                     remainder (transport both ways + receive) p50 {:.3} ms, p99 {:.3} ms",
                    h.periods,
                    f(&h.queue),
                    f(&h.compute),
                    f(&h.publish),
                    f(&h.node),
                    h.remainder_p50_ms,
                    h.remainder_p99_ms
                );
            }
            None => println!("node: no hop breakdown on /diagnostics (an older node?)"),
        }
    }
    Ok(())
}
