//! Development entry point for `roadmap experiment local-planners` until the lead wires
//! [`roadmap_tools::experiment::LocalPlannersArgs`] into the `roadmap` binary.

use std::process::ExitCode;

use clap::Parser;
use roadmap_tools::experiment::{LocalPlannersArgs, format_report, run_local_planners};

/// The thesis's local-planner table on a generated arm set.
#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: LocalPlannersArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run_local_planners(&cli.args, &|line| eprintln!("{line}")) {
        Ok(r) => {
            print!("{}", format_report(&r));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
