//! Representations of configurations and their metrics (thesis Table "metrics").

pub mod hausdorff;
pub mod pose;

pub use hausdorff::{ItpL2, StHausdorff};
pub use pose::{ParamKind, PoseParam};
