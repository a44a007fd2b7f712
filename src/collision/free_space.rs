//! The free-space mask of a roadmap against static obstacles (thesis "Static Obstacle
//! Avoidance"): nodes whose robot masks collide under the multi-view rule are removed, without
//! rebuilding the graph.

use super::{CollisionError, NodeMasks, ObstacleMasks};
use crate::graph::{NodeId, NodeMask};
use rayon::prelude::*;

/// Nodes per rayon task: a few microseconds of merge walks each, so scheduling stays cheap.
const CHUNK: usize = 512;

/// Which nodes are free of every obstacle. Node `u` is blocked when, for some obstacle, its
/// masks overlap that obstacle's masks in **every** view (the multi-view rule, applied to each
/// obstacle on its own: a node seen clear of obstacle A in view 1 and clear of obstacle B in
/// view 0 is free, since each view proves freedom from one obstacle).
///
/// # Arguments
/// * `nodes` - per-node per-view robot masks.
/// * `obstacles` - each obstacle's per-view masks, views in the roadmap's order.
///
/// # Errors
/// [`CollisionError::ViewCount`] / [`CollisionError::ViewSize`] when an obstacle does not match
/// the roadmap's views.
///
/// # Complexity
/// O(n * V * K * (log r + r')) time over `threads`, n nodes, V views, K obstacles, r' the runs
/// inside the common span of a node mask and an obstacle mask; O(n) space.
pub fn free_space(
    nodes: &NodeMasks,
    obstacles: &[ObstacleMasks],
) -> Result<NodeMask, CollisionError> {
    for o in obstacles {
        o.check_against(nodes.sizes())?;
    }
    let n = nodes.node_count();
    let mut free = vec![true; n];
    if nodes.view_count() > 0 && !obstacles.is_empty() {
        free.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (k, f) in chunk.iter_mut().enumerate() {
                    let u = (c * CHUNK + k) as NodeId;
                    let robot = nodes.node(u);
                    *f = !obstacles.iter().any(|o| o.collides(robot));
                }
            });
    }
    Ok(NodeMask::from_flags(free))
}

/// Per-node degree of penetration into one obstacle under the multi-view rule: the smallest
/// per-view count of overlapping pixels (0 exactly for nodes free of it).
///
/// # Errors
/// As [`free_space`].
///
/// # Complexity
/// O(n * V * (r + r_o)) time, O(n) space.
pub fn penetration_depths(
    nodes: &NodeMasks,
    obstacle: &ObstacleMasks,
) -> Result<Vec<u64>, CollisionError> {
    obstacle.check_against(nodes.sizes())?;
    let n = nodes.node_count() as NodeId;
    Ok((0..n)
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(|u| obstacle.penetration(nodes.node(u)))
        .collect())
}
