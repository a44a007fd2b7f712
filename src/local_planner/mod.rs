//! Local planners of the visual roadmap (thesis ch. 4 "Local Planner in VRM"): each builds an
//! image approximating the region the robot sweeps along a roadmap edge and tests it against
//! the obstacle with the multi-view rule (the edge is unsafe only if its swept image overlaps
//! the obstacle in **every** view).
//!
//! | planner | swept image of edge (u, v), per view |
//! |---|---|
//! | [`Lts`]  | union of the foreground masks of u, v and their common neighbours N(u) ∩ N(v); of N(u) ∪ N(v) when there is no common neighbour; with poses ([`Lts::with_poses`]) only the neighbours inside the edge's joint-space ellipse |
//! | [`Itp`]  | masks of u and v plus a thick segment between each pair of corresponding tracked points |
//! | [`Jnst`] | masks of u and v plus, per link, a thick segment from each Shi-Tomasi corner to the nearest corner of the same link in the other image, both ways |
//!
//! All three implement [`crate::collision::LocalPlanner`]; they hold their data in `Arc`s so a
//! long-lived roadmap can own them and a one-off experiment can share them.

pub mod itp;
pub mod jnst;
pub mod lts;
pub mod swept;

pub use itp::Itp;
pub use jnst::Jnst;
pub use lts::Lts;
pub use swept::{SegmentRaster, rasterize_segments};

use thiserror::Error;

/// Default half-width of the segments ITP and JNST draw, in pixels: a pixel is on a segment
/// when its centre lies within this distance of it. 1 px gives a 3-pixel-wide stroke, which
/// is 4-connected at every slope (an obstacle cannot slip between diagonal steps).
pub const DEFAULT_SEGMENT_RADIUS_PX: f32 = 1.0;

/// Errors building a local planner from roadmap data that do not fit together.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum LocalPlannerError {
    /// The feature data (tracked points, corner sets) and the node masks disagree on the
    /// number of nodes.
    #[error(
        "{what} cover {got} nodes but the node masks cover {expected}; bake them from the same image set"
    )]
    NodeCount {
        /// Which data.
        what: &'static str,
        /// Nodes in the feature data.
        got: usize,
        /// Nodes in the masks.
        expected: usize,
    },
    /// The feature data and the node masks disagree on the number of views.
    #[error(
        "{what} have {got} view(s) but the node masks have {expected}; give features for every view"
    )]
    ViewCount {
        /// Which data.
        what: &'static str,
        /// Views in the feature data.
        got: usize,
        /// Views in the masks.
        expected: usize,
    },
    /// The graph and the node masks disagree on the number of nodes.
    #[error("the graph has {got} nodes but the node masks cover {expected}")]
    GraphSize {
        /// Graph nodes.
        got: usize,
        /// Mask nodes.
        expected: usize,
    },
    /// The segment radius is negative or not finite.
    #[error("segment radius {0} px is invalid; give a finite radius >= 0 (default 1)")]
    BadRadius(f32),
}

pub(crate) fn check_radius(r: f32) -> Result<f32, LocalPlannerError> {
    if r.is_finite() && r >= 0.0 {
        Ok(r)
    } else {
        Err(LocalPlannerError::BadRadius(r))
    }
}
