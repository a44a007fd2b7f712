//! `roadmap`: bake visual roadmaps from image sets, generate synthetic worlds, inspect and
//! export. A thin shell: the command line is `visual_roadmap_tools::cli`.

use clap::Parser;
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;
use visual_roadmap_tools::cli::{Cli, run};

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_env("ROADMAP_LOG").unwrap_or_else(|_| EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = run(&cli);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
