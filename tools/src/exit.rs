//! The `roadmap` tool's exit codes, one meaning each (docs/reliability.md):
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success (also `--help`, `--version`) |
//! | 1 | bad input or usage: a file, an option value, an endpoint that cannot be used; any other error |
//! | 2 | the query is well formed but has no answer: no collision-free path, start or goal blocked, not reachable |
//! | 130 | interrupted by SIGINT / SIGTERM: temporaries removed, no output written |
//! | 101 | a panic: a bug, never expected from any input (please report it) |
//!
//! A batch of queries exits 0 when every query is answered, 1 when any query is malformed
//! (nothing is planned then), else 2 when at least one has no path.
//!
//! Library code never calls `std::process::exit`: a command returns an error and
//! [`code_of`] maps it; `src/main.rs` is the only place that exits.

use visual_roadmap::planning::PlanError;

/// Success.
pub const OK: u8 = 0;
/// Bad input or usage (and every error that is not [`NOT_REACHABLE`]).
pub const BAD_INPUT: u8 = 1;
/// A well-formed query without an answer (no path, endpoint blocked, not reachable).
pub const NOT_REACHABLE: u8 = 2;

/// Interrupted by SIGINT / SIGTERM (128 + 2, the shell's convention): the temporaries were
/// removed and no output was written.
pub const CANCELLED: u8 = 130;

/// The error a command returns when its query is well formed but has no answer; exits with
/// [`NOT_REACHABLE`].
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NotReachable(pub String);

/// Whether a planner error means "no answer" rather than "bad query".
pub fn plan_error_is_not_reachable(e: &PlanError) -> bool {
    matches!(
        e,
        PlanError::StartInCollision { .. }
            | PlanError::GoalInCollision { .. }
            | PlanError::NoFreePath { .. }
            | PlanError::NotConnected { .. }
    )
}

/// The exit code of a command's error: [`CANCELLED`] after a signal, [`NOT_REACHABLE`] when its chain holds a
/// [`NotReachable`] (or a planner error of that kind), else [`BAD_INPUT`].
pub fn code_of(err: &anyhow::Error) -> u8 {
    if visual_roadmap::io::cancel_requested() {
        return CANCELLED;
    }
    let unreachable = err.chain().any(|c| {
        c.is::<NotReachable>()
            || c.downcast_ref::<PlanError>()
                .is_some_and(plan_error_is_not_reachable)
    });
    if unreachable {
        NOT_REACHABLE
    } else {
        BAD_INPUT
    }
}

/// The exit code of a command-line parse failure: [`OK`] for `--help` / `--version`,
/// [`BAD_INPUT`] for every usage error (clap's own default is 2, which here means "no path").
pub fn clap_code(e: &clap::Error) -> u8 {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => OK,
        _ => BAD_INPUT,
    }
}
