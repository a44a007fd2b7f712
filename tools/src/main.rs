//! `roadmap`: bake visual roadmaps from image sets, generate synthetic worlds, inspect and
//! export. A thin shell: the command line is `visual_roadmap_tools::cli`, the exit codes
//! `visual_roadmap_tools::exit` (0 ok, 1 bad input or usage, 2 no path / not reachable).

use clap::Parser;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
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
    install_signal_handler();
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

/// SIGINT / SIGTERM (and SIGHUP): set the core's cancel flag. A running image-set writer then
/// stops after the images being written and removes its partial folder (the command exits
/// 130); with none running, or on a second signal, the registered temporaries are removed and
/// the process exits 130 at once.
fn install_signal_handler() {
    static SIGNALS: AtomicUsize = AtomicUsize::new(0);
    let installed = ctrlc::set_handler(|| {
        let n = SIGNALS.fetch_add(1, Ordering::SeqCst);
        visual_roadmap::io::request_cancel();
        if n == 0 && visual_roadmap::io::cooperative_writers() > 0 {
            eprintln!(
                "interrupted: stopping after the images being written and removing the partial \
                 set (interrupt again to stop now)"
            );
            return;
        }
        let removed = visual_roadmap::io::remove_temporaries_for_exit();
        eprintln!("interrupted: {removed} temporary file(s) removed, nothing else was written");
        std::process::exit(exit::CANCELLED.into());
    });
    if let Err(e) = installed {
        tracing::warn!("no signal handler ({e}): an interrupted run may leave temporaries");
    }
}
