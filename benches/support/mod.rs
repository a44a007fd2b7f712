//! What several benches share.

use rand::Rng;
use visual_roadmap::{NodeId, NodeMask};

/// `count` random (start, goal) pairs of free nodes among `n`, drawn from `rng`.
pub fn free_pairs(
    rng: &mut impl Rng,
    n: usize,
    free: &NodeMask,
    count: usize,
) -> Vec<(NodeId, NodeId)> {
    (0..count)
        .map(|_| {
            loop {
                let (s, t) = (
                    rng.random_range(0..n as NodeId),
                    rng.random_range(0..n as NodeId),
                );
                if free.is_free(s) && free.is_free(t) {
                    break (s, t);
                }
            }
        })
        .collect()
}
