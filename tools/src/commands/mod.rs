//! One module per `roadmap` subcommand: a clap `Args` struct and its `run`.

pub mod atlas;
pub mod bake;
pub mod body;
pub mod evaluate;
pub mod experiment;
pub mod export;
pub mod inspect;
pub mod manifold;
pub mod office;
pub mod plan;
pub mod reach;
pub mod robots;
