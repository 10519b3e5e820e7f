//! The `bfp` subcommands' code (see src/bin/bfp.rs for the dispatch).

pub mod uncertainty;
