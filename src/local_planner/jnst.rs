//! JNST, joins of nearest Shi-Tomasi features link-wise (thesis "Joins of Nearest Shi-Tomasi
//! features (JNST)"): without point correspondences, each corner of a link in u is joined to
//! the nearest corner of the same link in v, and the same from v to u.
//!
//! Swept image, per view: foreground(u) ∪ foreground(v) ∪ capsules of radius `radius_px`
//! around every join. A link with corners in only one of the two images has no joins (there is
//! nothing to join to); its motion is then only covered by the two foregrounds.

use std::sync::Arc;

use super::swept::SegmentRaster;
use super::{DEFAULT_SEGMENT_RADIUS_PX, LocalPlannerError, check_radius};
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use crate::features::{LinkCornerSets, Point};
use crate::graph::NodeId;

/// The JNST local planner.
#[derive(Debug, Clone)]
pub struct Jnst {
    masks: Arc<NodeMasks>,
    corners: Arc<LinkCornerSets>,
    radius_px: f32,
}

/// The nearest point of `to` to `p` (first one on ties). `to` must be non-empty.
#[inline]
fn nearest(p: Point, to: &[Point]) -> Point {
    let mut best = to[0];
    let mut bd = f32::INFINITY;
    for &q in to {
        let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        if d < bd {
            bd = d;
            best = q;
        }
    }
    best
}

/// The JNST joins of two corner sets: each point of `a` to its nearest in `b`, then each
/// point of `b` to its nearest in `a`. Empty when either set is empty.
///
/// # Complexity
/// O(|a|·|b|).
pub fn nearest_joins(a: &[Point], b: &[Point]) -> Vec<(Point, Point)> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(a.len() + b.len());
    out.extend(a.iter().map(|&p| (p, nearest(p, b))));
    out.extend(b.iter().map(|&q| (nearest(q, a), q)));
    out
}

impl Jnst {
    /// JNST over the node masks and per-link corner sets (same nodes, same views in order),
    /// drawing joins of half-width `radius_px` ([`DEFAULT_SEGMENT_RADIUS_PX`] if unsure).
    pub fn new(
        masks: Arc<NodeMasks>,
        corners: Arc<LinkCornerSets>,
        radius_px: f32,
    ) -> Result<Jnst, LocalPlannerError> {
        let radius_px = check_radius(radius_px)?;
        if corners.node_count() != masks.node_count() {
            return Err(LocalPlannerError::NodeCount {
                what: "corner sets",
                got: corners.node_count(),
                expected: masks.node_count(),
            });
        }
        if corners.views.len() != masks.view_count() {
            return Err(LocalPlannerError::ViewCount {
                what: "corner sets",
                got: corners.views.len(),
                expected: masks.view_count(),
            });
        }
        Ok(Jnst {
            masks,
            corners,
            radius_px,
        })
    }

    /// JNST with the default segment radius.
    pub fn with_default_radius(
        masks: Arc<NodeMasks>,
        corners: Arc<LinkCornerSets>,
    ) -> Result<Jnst, LocalPlannerError> {
        Jnst::new(masks, corners, DEFAULT_SEGMENT_RADIUS_PX)
    }

    /// The drawn joins of edge (u, v) in `view`, without the endpoint masks.
    ///
    /// # Complexity
    /// O(Σ_links |A|·|B| + drawn area).
    pub fn segments_mask(&self, u: NodeId, v: NodeId, view: usize) -> RleMask {
        let (w, h) = self.masks.sizes()[view];
        let mut raster = SegmentRaster::new();
        for link in 0..self.corners.links.len() {
            let a = self.corners.set(u as usize, view, link);
            let b = self.corners.set(v as usize, view, link);
            for (p, q) in nearest_joins(a, b) {
                raster.add(w, h, p, q, self.radius_px);
            }
        }
        raster.take_mask(w, h)
    }

    /// The swept image of edge (u, v), one mask per view.
    pub fn swept_region(&self, u: NodeId, v: NodeId) -> Vec<RleMask> {
        super::swept::swept_with_ends(&self.masks, u, v, |view| self.segments_mask(u, v, view))
    }
}

impl LocalPlanner for Jnst {
    fn name(&self) -> &str {
        "JNST"
    }

    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool {
        super::swept::segments_edge_is_safe(&self.masks, u, v, obstacle, |view| {
            self.segments_mask(u, v, view)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_go_both_ways_to_the_nearest() {
        let a = [[0.0, 0.0], [10.0, 0.0]];
        let b = [[1.0, 0.0]];
        let j = nearest_joins(&a, &b);
        assert_eq!(
            j,
            vec![
                ([0.0, 0.0], [1.0, 0.0]),
                ([10.0, 0.0], [1.0, 0.0]),
                ([0.0, 0.0], [1.0, 0.0])
            ]
        );
        assert!(nearest_joins(&a, &[]).is_empty());
    }
}
