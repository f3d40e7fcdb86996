//! The subcommands of the `cost-tables` binary; `main` keeps the argument parsing.

pub mod bench;
pub mod build;
pub mod inspect;
pub mod plan;
