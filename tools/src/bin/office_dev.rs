//! Temporary entry point for `roadmap generate office` until the lead wires it into `roadmap`.
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: roadmap_tools::worlds::office::GenerateOfficeArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match roadmap_tools::worlds::office::run(&cli.args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
