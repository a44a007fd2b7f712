//! One module per `roadmap` subcommand: a clap `Args` struct and its `run`.

pub mod bake;
pub mod export;
pub mod inspect;
