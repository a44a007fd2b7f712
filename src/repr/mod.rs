//! Representations of configurations and their metrics (thesis Table "metrics").

pub mod pose;

pub use pose::{ParamKind, PoseParam};
