//! Library side of the `roadmap` tool: everything the command line runs is a call here, so
//! tests can make it too.

pub mod experiment;
pub mod worlds;
