//! Obstacles by image overlap (thesis ch. 3 "Collision Detection in VCS", ch. 4 "Static
//! Obstacle Avoidance" and "Fast Collision Detection using RLE"): foreground masks as interval
//! run-length masks, the multi-view collision rule, free-space masks over the roadmap, and the
//! [`LocalPlanner`] interface that checks edges.
//!
//! ```text
//!  robot image ─┐ foreground                  ┌─> RleMask per node per view (NodeMasks, baked)
//!  background  ─┴───────────> binary mask ──> │
//!  obstacle scene ──────────> binary mask ──> └─> RleMask per view (ObstacleMasks)
//!                                                      │ merge walk, every view
//!                                                      v
//!                                              free-space NodeMask
//! ```

pub mod foreground;
pub mod free_space;
pub mod node_masks;
pub mod rle;
pub mod scene;
pub mod self_contact;
pub mod tracker;

pub use foreground::{DEFAULT_THRESHOLD, MeanBackground, foreground_mask, mask_from_image};
pub use free_space::{free_space, penetration_depths};
pub use node_masks::NodeMasks;
pub use rle::RleMask;
pub use self_contact::{BodyMark, BodyModel, Contact, SelfContactOptions};
pub use tracker::{FreeSpaceTracker, ObstacleId, Update};

use crate::graph::NodeId;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the collision module.
#[derive(Debug, Error, PartialEq, Eq, Clone)]
#[non_exhaustive]
pub enum CollisionError {
    /// A run of an RLE mask is empty, out of order, touching or overlapping the previous one,
    /// or outside the image.
    #[error(
        "run {index} [{start}, {end}) of a {width}x{height} RLE mask is invalid: runs must be non-empty, \
         sorted, separated by at least one background pixel and end at most at width*height; \
         the mask data is corrupt, re-bake the roadmap"
    )]
    BadRun {
        /// Index of the run in the mask.
        index: usize,
        /// Its first pixel (row-major index).
        start: u32,
        /// One past its last pixel.
        end: u32,
        /// Mask width in pixels.
        width: u32,
        /// Mask height in pixels.
        height: u32,
    },
    /// An image has 2^32 pixels or more.
    #[error("a {width}x{height} image has too many pixels for an RLE mask (at most 2^32 - 1)")]
    MaskTooLarge {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
    },
    /// An obstacle has a different number of views from the roadmap.
    #[error(
        "the obstacle has {got} view(s) but the roadmap has {expected}; give one obstacle_scene/<view>.png \
         per roadmap view"
    )]
    ViewCount {
        /// Views of the roadmap.
        expected: usize,
        /// Views of the obstacle.
        got: usize,
    },
    /// An obstacle mask of one view has a different size from the roadmap's images of that view.
    #[error(
        "view {view}: the obstacle mask is {got_w}x{got_h} but the roadmap's images are {want_w}x{want_h}; \
         render the obstacle scene at the roadmap's image size"
    )]
    ViewSize {
        /// The view's index.
        view: usize,
        /// Width of the roadmap's images of the view.
        want_w: u32,
        /// Their height.
        want_h: u32,
        /// Width of the obstacle mask.
        got_w: u32,
        /// Its height.
        got_h: u32,
    },
    /// An image differs in size from its background (or from the other images of its view).
    #[error(
        "an image is {width}x{height} but its background is {bg_width}x{bg_height}; all images of a view \
         and background/<view>.png must have the same size"
    )]
    ImageSize {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// Background (or reference) width.
        bg_width: u32,
        /// Background (or reference) height.
        bg_height: u32,
    },
    /// Node masks given per node do not match the views.
    #[error(
        "node {node} has {got} mask(s) but the roadmap has {expected} view(s); every node needs one mask per view"
    )]
    NodeViewCount {
        /// The node.
        node: usize,
        /// Views of the roadmap.
        expected: usize,
        /// Masks given for the node.
        got: usize,
    },
    /// A compact node-mask blob is truncated or corrupt.
    #[error("node-mask data is corrupt at byte {offset}: {reason}; re-bake the roadmap")]
    CorruptBytes {
        /// Byte offset where decoding failed.
        offset: usize,
        /// What was wrong there.
        reason: &'static str,
    },
}

/// Per-view masks of one obstacle (or of the union of several); views in the roadmap's view
/// order.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObstacleMasks {
    /// One mask per view.
    pub views: Vec<RleMask>,
    /// Per view, whether it has no obstacle image ([`ObstacleMasks::from_seen`]: its mask is
    /// the whole image standing in for "not seen"). Empty when every view sees the obstacle.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    unseen: Vec<bool>,
}

impl ObstacleMasks {
    /// Wraps per-view masks.
    pub fn new(views: Vec<RleMask>) -> ObstacleMasks {
        ObstacleMasks {
            views,
            unseen: Vec::new(),
        }
    }

    /// An obstacle seen in only some views: `views[v]` is view `v`'s mask, `None` for a view
    /// without an obstacle image. Such a view does not see the obstacle: its mask is the
    /// whole image ([`RleMask::full`]), so every robot seen in it overlaps it there, and the
    /// multi-view rule ([`ObstacleMasks::collides`], the local planners' swept images, the
    /// [`FreeSpaceTracker`]) is decided by the views that see the obstacle: a view without an
    /// obstacle image never hides a collision seen in another view. `sizes` gives each view's
    /// `(width, height)`.
    ///
    /// # Panics
    /// If `views` and `sizes` differ in length (a programming error).
    pub fn from_seen(views: Vec<Option<RleMask>>, sizes: &[(u32, u32)]) -> ObstacleMasks {
        assert_eq!(views.len(), sizes.len(), "one size per view");
        let mut unseen: Vec<bool> = views.iter().map(Option::is_none).collect();
        if !unseen.contains(&true) {
            unseen.clear();
        }
        ObstacleMasks {
            views: views
                .into_iter()
                .zip(sizes)
                .map(|(m, &(w, h))| m.unwrap_or_else(|| RleMask::full(w, h)))
                .collect(),
            unseen,
        }
    }

    /// Whether view `view` sees the obstacle (it had an obstacle image): `false` for a view
    /// [`ObstacleMasks::from_seen`] filled in, or out of range.
    pub fn sees(&self, view: usize) -> bool {
        view < self.views.len() && !self.unseen.get(view).copied().unwrap_or(false)
    }

    /// An obstacle with nothing in any view, for views of the given `(width, height)`.
    pub fn empty(sizes: &[(u32, u32)]) -> ObstacleMasks {
        ObstacleMasks {
            views: sizes.iter().map(|&(w, h)| RleMask::empty(w, h)).collect(),
            unseen: Vec::new(),
        }
    }

    /// Number of views.
    pub fn view_count(&self) -> usize {
        self.views.len()
    }

    /// Checks that this obstacle has one mask per view of the given sizes.
    pub fn check_against(&self, sizes: &[(u32, u32)]) -> Result<(), CollisionError> {
        if self.views.len() != sizes.len() {
            return Err(CollisionError::ViewCount {
                expected: sizes.len(),
                got: self.views.len(),
            });
        }
        for (view, (m, &(want_w, want_h))) in self.views.iter().zip(sizes).enumerate() {
            if (m.width(), m.height()) != (want_w, want_h) {
                return Err(CollisionError::ViewSize {
                    view,
                    want_w,
                    want_h,
                    got_w: m.width(),
                    got_h: m.height(),
                });
            }
        }
        Ok(())
    }

    /// The view-wise union of several obstacles (all with the same views and sizes), `None`
    /// when `obstacles` is empty.
    pub fn union_all<'a>(
        obstacles: impl IntoIterator<Item = &'a ObstacleMasks>,
    ) -> Option<ObstacleMasks> {
        let mut it = obstacles.into_iter();
        let mut acc = it.next()?.clone();
        for o in it {
            for (a, b) in acc.views.iter_mut().zip(&o.views) {
                *a = a.union(b);
            }
            // A view is unseen in the union only where no obstacle has an image for it.
            if !acc.unseen.is_empty() {
                let n = acc.views.len();
                acc.unseen = (0..n).map(|v| !acc.sees(v) && !o.sees(v)).collect();
                if !acc.unseen.contains(&true) {
                    acc.unseen.clear();
                }
            }
        }
        Some(acc)
    }

    /// The multi-view rule: a configuration whose per-view robot masks are `robot` collides
    /// only if it overlaps the obstacle in **every** view (free if free in at least one).
    /// A view without an obstacle image ([`ObstacleMasks::from_seen`]) is covered wholly, so
    /// it is overlapped wherever the robot shows in it and the views that see the obstacle
    /// decide. An obstacle with no views never collides.
    #[inline]
    pub fn collides(&self, robot: &[RleMask]) -> bool {
        !self.views.is_empty() && self.views.iter().zip(robot).all(|(o, r)| r.overlaps(o))
    }

    /// This obstacle with the pixels of `robot` (one mask per view) taken out: where a robot
    /// known to be there overlaps the obstacle's image, the overlap is the images' error, not
    /// a collision (the planner checks a start's links against this).
    /// A view that does not see the obstacle stays unseen.
    pub fn without(&self, robot: &[RleMask]) -> ObstacleMasks {
        ObstacleMasks {
            views: self
                .views
                .iter()
                .zip(robot)
                .enumerate()
                .map(|(v, (o, r))| {
                    if self.sees(v) {
                        o.difference(r)
                    } else {
                        o.clone()
                    }
                })
                .collect(),
            unseen: self.unseen.clone(),
        }
    }

    /// This obstacle with the pixels of `robot` grown by `slack_px` (Chebyshev distance) taken
    /// out: [`ObstacleMasks::without`] for the links of a start the image test rejects, where
    /// the robot moving away from where it stands shifts its silhouette by a few pixels along
    /// the same overlap (`slack_px` 0 is [`ObstacleMasks::without`]).
    pub fn without_near(&self, robot: &[RleMask], slack_px: u32) -> ObstacleMasks {
        if slack_px == 0 {
            return self.without(robot);
        }
        let grown: Vec<RleMask> = robot.iter().map(|r| scene::dilate(r, slack_px)).collect();
        self.without(&grown)
    }

    /// Overlapping pixels per view between the obstacle and `robot`.
    pub fn overlap_per_view(&self, robot: &[RleMask]) -> Vec<u64> {
        self.views
            .iter()
            .zip(robot)
            .map(|(o, r)| r.penetration(o))
            .collect()
    }

    /// Degree of penetration under the multi-view rule: the smallest per-view overlap in
    /// pixels over the views that see the obstacle (0 exactly when
    /// [`ObstacleMasks::collides`] is false).
    pub fn penetration(&self, robot: &[RleMask]) -> u64 {
        if !self.collides(robot) {
            return 0;
        }
        self.views
            .iter()
            .zip(robot)
            .enumerate()
            .filter(|(v, _)| self.sees(*v))
            .map(|(_, (o, r))| r.penetration(o))
            .min()
            .unwrap_or(0)
    }
}

/// A local planner (thesis "Local Planner in VRM"): decides whether the motion along a roadmap
/// edge between two free nodes is collision-free, typically by building an image of the swept
/// region and testing it against the obstacle.
///
/// Implementations must be deterministic and symmetric (`edge_is_safe(u, v, o) ==
/// edge_is_safe(v, u, o)`); the planner caches results per edge and calls them from several
/// threads.
pub trait LocalPlanner: Sync {
    /// Short name for reports (`"LTS"`, `"ITP"`, `"JNST"`).
    fn name(&self) -> &str;

    /// Whether the motion `u -> v` is safe against `obstacle` (the union of all obstacles, one
    /// mask per view; the multi-view rule applies to the swept images).
    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool;

    /// Whether the motion from a query image that is not in the roadmap (its per-view
    /// foreground `image`) to node `v` is safe, or `None` when this planner cannot judge an
    /// image it has no features for. On `None` the planner falls back to the superimposed
    /// image (union of both masks per view) under the multi-view rule.
    fn image_edge_is_safe(
        &self,
        image: &[RleMask],
        v: NodeId,
        obstacle: &ObstacleMasks,
    ) -> Option<bool> {
        let _ = (image, v, obstacle);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A 4x1 mask with the given pixels set.
    fn px(bits: &[u32]) -> RleMask {
        RleMask::from_predicate(4, 1, |i| bits.contains(&(i as u32)))
    }

    #[test]
    fn an_obstacle_seen_in_one_view_decides_by_that_view_alone() {
        let sizes = [(4, 1), (4, 1)];
        // Seen in view 0 (pixel 1), no image for view 1.
        let o = ObstacleMasks::from_seen(vec![Some(px(&[1])), None], &sizes);
        assert!(o.sees(0) && !o.sees(1) && !o.sees(2));
        // Robots: over the obstacle in view 0 (wherever they are in view 1), and beside it.
        let over = vec![px(&[1, 2]), px(&[3])];
        let beside = vec![px(&[2]), px(&[1])];
        assert!(o.collides(&over));
        assert!(!o.collides(&beside));
        assert_eq!(o.penetration(&over), 1);
        assert_eq!(o.penetration(&beside), 0);
        // Brute force over view 0 alone, for every robot of one pixel per view.
        let nodes: Vec<Vec<RleMask>> = (0..4)
            .flat_map(|a| (0..4).map(move |b| vec![px(&[a]), px(&[b])]))
            .collect();
        let masks = Arc::new(NodeMasks::new(sizes.to_vec(), nodes.clone()).unwrap());
        let free = free_space(&masks, std::slice::from_ref(&o)).unwrap();
        let mut tracker = FreeSpaceTracker::new(Arc::clone(&masks));
        tracker.set_obstacle(1, o.clone()).unwrap();
        for (u, n) in nodes.iter().enumerate() {
            let want = !n[0].get(1, 0);
            assert_eq!(free.is_free(u as NodeId), want, "node {u}");
            assert_eq!(
                tracker.free().is_free(u as NodeId),
                want,
                "tracker, node {u}"
            );
        }
        // Taking a start's pixels out keeps the unseen view unseen.
        let w = o.without(&over);
        assert!(!w.sees(1) && w.views[0].is_empty());
        // An obstacle image that covers the whole view is seen, not "no image": its
        // penetration counts there and a start's pixels come out of it.
        let full = ObstacleMasks::new(vec![RleMask::full(4, 1), RleMask::full(4, 1)]);
        assert!(full.sees(0) && full.sees(1));
        assert_eq!(full.penetration(&over), 1);
        assert_eq!(full.without(&over).views[1], px(&[0, 1, 2]));
        // The union keeps a view unseen only where no obstacle has an image for it.
        let u = ObstacleMasks::union_all([&o, &full]).unwrap();
        assert!(u.sees(0) && u.sees(1));
        let u = ObstacleMasks::union_all([&o, &o]).unwrap();
        assert!(u.sees(0) && !u.sees(1));
        // With the obstacle seen in both views, view 1 can prove freedom again.
        let both = ObstacleMasks::from_seen(vec![Some(px(&[1])), Some(px(&[0]))], &sizes);
        assert!(!both.collides(&over));
    }
}
