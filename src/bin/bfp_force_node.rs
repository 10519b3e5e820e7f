//! `bfp_force_node`: the ROS 2 node. Argument parsing and wiring only; see
//! `bfp_force::ros::node` for what it does and `--help` for how to run it.

use std::io::IsTerminal;
use std::process::ExitCode;

use bfp_force::ros::args::{self, Command, Names};
use bfp_force::ros::node::{self, NodeConfig};
use bfp_force::ros::params;
use bfp_force::ros::pipeline::Pipeline;
use bfp_force::tools::demo::{Demo, DemoConfig};

/// Exit code of a command-line, environment or parameter error.
const USAGE_EXIT: u8 = 2;

fn fail(code: u8, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("bfp_force_node: {msg}");
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let parsed = match args::parse(std::env::args_os().skip(1)) {
        Ok(Command::Run(a)) => a,
        Ok(Command::Help) => {
            print!("{}", args::USAGE);
            return ExitCode::SUCCESS;
        }
        Ok(Command::Version) => {
            println!("bfp_force_node {}", env!("CARGO_PKG_VERSION"));
            return ExitCode::SUCCESS;
        }
        Err(e) => return fail(USAGE_EXIT, format!("{e} (see --help)")),
    };

    let level = parsed.log_level.as_deref().unwrap_or("info");
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(args::log_filter(level)));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .init();

    let env = match args::ros_env(|k| std::env::var(k).ok()) {
        Ok(e) => e,
        Err(e) => return fail(USAGE_EXIT, e),
    };
    for w in &env.warnings {
        tracing::warn!("{w}");
    }
    let names = match Names::new(&parsed) {
        Ok(n) => n,
        Err(e) => return fail(USAGE_EXIT, e),
    };
    let loaded = match params::load(
        &parsed.params_files,
        &parsed.overrides,
        parsed.record.as_deref(),
        &names,
    ) {
        Ok(l) => l,
        Err(e) => return fail(USAGE_EXIT, e),
    };
    let config = match NodeConfig::new(names, env, loaded, parsed.enclave.as_deref()) {
        Ok(c) => c,
        Err(e) => return fail(USAGE_EXIT, e),
    };
    // With autostart a bad scene is refused before any DDS is opened (exit
    // 2, as without a lifecycle); without it, configure judges it.
    let pipeline = if config.autostart {
        match Pipeline::new(&config.params) {
            Ok(p) => Some(p),
            Err(e) => return fail(USAGE_EXIT, format!("the model refused the parameters: {e}")),
        }
    } else {
        None
    };

    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("bfp-tokio")
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => return fail(1, format!("cannot start the async runtime: {e}")),
    };
    let demo = parsed.demo.then(|| DemoConfig {
        env: config.env.clone(),
        namespace: config.names.namespace.clone(),
        topics: config.topics.clone(),
        params: config.params.clone(),
        security: config.security.clone(),
    });
    let result = runtime.block_on(async {
        // The demo instrument publishes into the node's inputs from a DDS
        // participant of its own; the node's signal handling ends both.
        let demo = match demo.map(Demo::start).transpose() {
            Ok(d) => d,
            Err(e) => return Err(node::NodeError::Setup(e)),
        };
        let result = node::run(config, pipeline).await;
        if let Some(d) = demo {
            d.stop().await;
        }
        result
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ node::NodeError::Usage(_)) => fail(USAGE_EXIT, e),
        Err(e) => fail(1, e),
    }
}
