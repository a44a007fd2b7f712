//! Image features of robot images used by the ST-H / ITP metrics and the JNST / ITP local
//! planners: Shi-Tomasi corners, per-link segmentation by `links.ron` colour, and tracked
//! points read from `points/<view>.csv`.

pub mod links;
pub mod points;
pub mod shi_tomasi;

pub use links::{LinkCornerSets, LinkPalette, LinkSpec, LinksError};
pub use points::{PointsError, TrackedPoints};
pub use shi_tomasi::{Corner, ShiTomasiError, ShiTomasiParams, good_features_to_track};

/// A point in image coordinates: `[x, y]` in pixels, origin at the top-left pixel's centre
/// (column, row).
pub type Point = [f32; 2];
