//! ITP, the ideal-tracked-points local planner (thesis "Ideal Tracked Points (ITP)"): points
//! fixed on the robot body are known in every pose; the swept image of edge (u, v) joins each
//! pair of corresponding points with a segment.
//!
//! Swept image, per view: foreground(u) ∪ foreground(v) ∪ capsules of radius `radius_px`
//! around `[p_i(u), p_i(v)]` for every tracked point i of that view.

use std::sync::Arc;

use super::swept::SegmentRaster;
use super::{DEFAULT_SEGMENT_RADIUS_PX, LocalPlannerError, check_radius};
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use crate::features::TrackedPoints;
use crate::graph::NodeId;

/// The ITP local planner.
#[derive(Debug, Clone)]
pub struct Itp {
    masks: Arc<NodeMasks>,
    points: Arc<TrackedPoints>,
    radius_px: f32,
}

impl Itp {
    /// ITP over the node masks and tracked points (same nodes, same views in the same order),
    /// drawing segments of half-width `radius_px` ([`DEFAULT_SEGMENT_RADIUS_PX`] if unsure).
    pub fn new(
        masks: Arc<NodeMasks>,
        points: Arc<TrackedPoints>,
        radius_px: f32,
    ) -> Result<Itp, LocalPlannerError> {
        let radius_px = check_radius(radius_px)?;
        if points.node_count() != masks.node_count() {
            return Err(LocalPlannerError::NodeCount {
                what: "tracked points",
                got: points.node_count(),
                expected: masks.node_count(),
            });
        }
        if points.views.len() != masks.view_count() {
            return Err(LocalPlannerError::ViewCount {
                what: "tracked points",
                got: points.views.len(),
                expected: masks.view_count(),
            });
        }
        Ok(Itp {
            masks,
            points,
            radius_px,
        })
    }

    /// ITP with the default segment radius.
    pub fn with_default_radius(
        masks: Arc<NodeMasks>,
        points: Arc<TrackedPoints>,
    ) -> Result<Itp, LocalPlannerError> {
        Itp::new(masks, points, DEFAULT_SEGMENT_RADIUS_PX)
    }

    /// The drawn segments of edge (u, v) in `view`, without the endpoint masks.
    ///
    /// # Complexity
    /// O(P · (|p_u - p_v| + r)²) for P tracked points.
    pub fn segments_mask(&self, u: NodeId, v: NodeId, view: usize) -> RleMask {
        let (w, h) = self.masks.sizes()[view];
        let mut raster = SegmentRaster::new();
        let (a, b) = (
            self.points.view_points(u as usize, view),
            self.points.view_points(v as usize, view),
        );
        for (p, q) in a.iter().zip(b) {
            raster.add(w, h, *p, *q, self.radius_px);
        }
        raster.take_mask(w, h)
    }

    /// The swept image of edge (u, v), one mask per view.
    pub fn swept_region(&self, u: NodeId, v: NodeId) -> Vec<RleMask> {
        super::swept::swept_with_ends(&self.masks, u, v, |view| self.segments_mask(u, v, view))
    }
}

impl LocalPlanner for Itp {
    fn name(&self) -> &str {
        "ITP"
    }

    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool {
        super::swept::segments_edge_is_safe(&self.masks, u, v, obstacle, |view| {
            self.segments_mask(u, v, view)
        })
    }
}
