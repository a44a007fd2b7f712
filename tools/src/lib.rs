//! Library side of the `roadmap` tool: everything the command line runs is a call here, so
//! tests can make it too. The binary (`src/main.rs`) only parses arguments and reports.

pub mod bounds;
pub mod cli;
pub mod commands;
pub mod exit;
pub mod outputs;
pub mod plot;
pub mod progress;
