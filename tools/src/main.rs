//! `roadmap`: bake visual roadmaps from image sets, generate synthetic worlds, inspect and
//! export. A thin shell: every command is a library call in `roadmap_tools`.

use clap::{Parser, Subcommand};
use roadmap_tools::commands::{bake, export, inspect};
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;

/// Visual roadmaps: motion planned on graphs of images.
#[derive(Debug, Parser)]
#[command(name = "roadmap", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Bake a k-NN visual roadmap from an image set.
    Bake(bake::BakeArgs),
    /// Print the summary of a baked roadmap.
    Inspect(inspect::InspectArgs),
    /// Export a baked roadmap's edges (and more) as CSV.
    Export(export::ExportArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_env("ROADMAP_LOG").unwrap_or_else(|_| EnvFilter::new("warn")))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Bake(a) => bake::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Export(a) => export::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
