//! Development entry point for the robot worlds until the lead wires the same `Args` structs
//! into the `roadmap` binary (`roadmap generate robot`, `roadmap truth edge-check|path-check`).

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use roadmap_tools::worlds::robots::cli;

/// Robot worlds: generate sets, check edges and paths against the ground truth.
#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Generate a robot image set (= `roadmap generate robot`).
    Robot(cli::GenerateRobotArgs),
    /// Gold-standard edge check (= `roadmap truth edge-check`).
    EdgeCheck(cli::EdgeCheckArgs),
    /// Path check (= `roadmap truth path-check`).
    PathCheck(cli::PathCheckArgs),
    /// Contact sheet PNG of a set.
    Sheet(cli::ContactSheetArgs),
}

fn main() -> ExitCode {
    let r = match Cli::parse().cmd {
        Cmd::Robot(a) => cli::run_generate(&a),
        Cmd::EdgeCheck(a) => cli::run_edge_check(&a),
        Cmd::PathCheck(a) => cli::run_path_check(&a),
        Cmd::Sheet(a) => cli::run_contact_sheet(&a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
