//! Start and goal endpoints (thesis "Start and Goal States"): a roadmap node, a new image (its
//! foreground masks and its distances to every node, linked to its k nearest free images
//! through the local planner), or pose parameters (nearest node by pose distance).

use crate::collision::RleMask;
use crate::graph::NodeId;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Where a plan starts or ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Endpoint {
    /// A roadmap node (an image of the set).
    Node(NodeId),
    /// An image that is not in the roadmap.
    Image(ImageEndpoint),
    /// Pose parameters, in `poses.csv` column order and units; resolved to the nearest node
    /// by the pose metric ([`pose_distance`](crate::imageset::pose::pose_distance)).
    Pose(Vec<f64>),
}

/// A query image: what the planner needs to know of it, computed by the caller with the
/// roadmap's representation (so planning never reaches back into image decoding or
/// features).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageEndpoint {
    /// Its robot foreground, one mask per view (tested against obstacles; the local planner's
    /// fallback superimposes it on a neighbour's masks).
    pub masks: Vec<RleMask>,
    /// Its distance to every roadmap node under the roadmap's metric (the thesis's O(n)
    /// distance computations for adding a node).
    pub distances: Vec<f32>,
}

impl ImageEndpoint {
    /// Builds the endpoint, computing the distance to each of the `n` nodes with `distance`
    /// (in parallel).
    pub fn from_distance_fn(
        masks: Vec<RleMask>,
        n: usize,
        distance: impl Fn(NodeId) -> f32 + Sync,
    ) -> ImageEndpoint {
        let distances = (0..n as NodeId).into_par_iter().map(&distance).collect();
        ImageEndpoint { masks, distances }
    }
}

/// The `k` nodes with the smallest `distances` among those with `eligible(u)`, nearest first
/// (ties by id). Non-finite distances are skipped.
///
/// # Complexity
/// O(n log k) time.
pub fn k_nearest(
    distances: &[f32],
    k: usize,
    eligible: impl Fn(NodeId) -> bool,
) -> Vec<(NodeId, f32)> {
    let mut best: Vec<(NodeId, f32)> = Vec::with_capacity(k + 1);
    if k == 0 {
        return best;
    }
    for (u, &d) in distances.iter().enumerate() {
        let u = u as NodeId;
        if !d.is_finite() || !eligible(u) {
            continue;
        }
        if best.len() == k && d >= best[k - 1].1 {
            continue;
        }
        let at = best.partition_point(|&(_, b)| b <= d);
        best.insert(at, (u, d));
        best.truncate(k);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_nearest_matches_a_sort() {
        let d = [5.0, 1.0, f32::NAN, 3.0, 1.0, 0.5, 9.0];
        let got = k_nearest(&d, 3, |u| u != 5);
        assert_eq!(got, vec![(1, 1.0), (4, 1.0), (3, 3.0)]);
        assert!(k_nearest(&d, 0, |_| true).is_empty());
    }
}
