//! Representations of configurations and their metrics (thesis Table "metrics").

pub mod hausdorff;
pub mod pixels;
pub mod pose;
pub mod projection;

pub use hausdorff::{ItpL2, StHausdorff};
pub use pixels::PixelL2;
pub use pose::{ParamKind, PoseParam};
pub use projection::{F32L2, GaussianProjection, ProjectionError};
