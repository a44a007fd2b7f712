//! `roadmap`: bake visual roadmaps from image sets, generate synthetic worlds, inspect and
//! export. A thin shell: the command line is `visual_roadmap_tools::cli`, the exit codes
//! `visual_roadmap_tools::exit` (0 ok, 1 bad input or usage, 2 no path / not reachable).

use clap::Parser;
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;
use visual_roadmap_tools::cli::{Cli, run};
use visual_roadmap_tools::exit;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_env("ROADMAP_LOG").unwrap_or_else(|_| EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout, usage errors to stderr.
            let _ = e.print();
            return ExitCode::from(exit::clap_code(&e));
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::from(exit::OK),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit::code_of(&e))
        }
    }
}
