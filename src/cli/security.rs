//! `bfp security` (feature `security`): SROS2 keystores and enclaves for
//! the node and its clients ([`crate::tools::keystore`]).

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};

/// Arguments of `bfp security`.
#[derive(Args)]
pub struct SecurityArgs {
    #[command(subcommand)]
    pub command: SecurityCommand,
}

/// The `bfp security` subcommands.
#[derive(Subcommand)]
pub enum SecurityCommand {
    /// Make a keystore as `ros2 security create_keystore` does: a CA
    /// (EC P-256, SHA-256) and the signed governance (no unauthenticated
    /// participants; discovery and topics encrypted)
    CreateKeystore {
        /// The keystore's folder (created)
        dir: PathBuf,
    },
    /// Make an enclave as `ros2 security create_enclave` does: its
    /// certificate CN=/NAME, key, and signed permissions
    CreateEnclave {
        /// The keystore (made by create-keystore)
        dir: PathBuf,
        /// The enclave's name: /NAME or /NS/NAME (a node's default: its fully qualified name)
        name: String,
        /// An sros2 policy (profiles with topics, services, actions ALLOW or DENY); default: everything allowed
        #[arg(long, value_name = "POLICY.xml")]
        policy: Option<PathBuf>,
    },
}

#[cfg(feature = "security")]
pub fn run(a: SecurityArgs) -> Result<()> {
    use crate::tools::keystore;
    let made = match a.command {
        SecurityCommand::CreateKeystore { dir } => keystore::create_keystore(&dir),
        SecurityCommand::CreateEnclave { dir, name, policy } => {
            keystore::create_enclave(&dir, &name, policy.as_deref())
        }
    }
    .map_err(|e| anyhow::anyhow!(e))?;
    println!("{}: {}", made.dir.display(), made.files.join(", "));
    Ok(())
}

#[cfg(not(feature = "security"))]
pub fn run(_a: SecurityArgs) -> Result<()> {
    anyhow::bail!(
        "bfp security needs DDS-Security: rebuild with `cargo build --release --features security`"
    )
}
