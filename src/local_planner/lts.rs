//! LTS, interpolation on the local tangent space (thesis "Interpolation on the Local Tangent
//! Space (LTS)"): a linear interpolation on the PCA tangent space of the common neighbourhood
//! of an edge is a weighted sum of its images, so for collision it suffices to superimpose
//! them.
//!
//! Swept image of edge (u, v), per view:
//!
//! ```text
//!   C = N(u) ∩ N(v)            (graph neighbours, u and v themselves excluded)
//!   S = C ∪ {u, v}             when C is not empty
//!   S = N(u) ∪ N(v) ∪ {u, v}   otherwise (the thesis's union fallback, more conservative)
//!   swept = ∪_{q ∈ S} foreground(q)
//! ```
//!
//! N is the graph the planner is given. The thesis removes colliding nodes before local
//! planning, so its neighbourhoods hold free nodes only; with a roadmap graph that still holds
//! colliding nodes, their images are superimposed too (more conservative, never less safe).

use std::sync::Arc;

use super::LocalPlannerError;
use crate::collision::{LocalPlanner, NodeMasks, ObstacleMasks, RleMask};
use crate::graph::{Graph, NodeId};

/// The LTS local planner over a graph and its nodes' foreground masks.
#[derive(Debug, Clone)]
pub struct Lts {
    graph: Arc<Graph>,
    masks: Arc<NodeMasks>,
}

impl Lts {
    /// LTS over `graph` (neighbourhoods) and `masks` (the foreground of every node per view).
    pub fn new(graph: Arc<Graph>, masks: Arc<NodeMasks>) -> Result<Lts, LocalPlannerError> {
        if graph.node_count() != masks.node_count() {
            return Err(LocalPlannerError::GraphSize {
                got: graph.node_count(),
                expected: masks.node_count(),
            });
        }
        Ok(Lts { graph, masks })
    }

    /// The nodes whose images are superimposed for edge (u, v), sorted, u and v included.
    ///
    /// # Complexity
    /// O(deg u + deg v) (merge of two sorted neighbour lists).
    pub fn support(&self, u: NodeId, v: NodeId) -> Vec<NodeId> {
        let (a, b) = (self.graph.neighbor_ids(u), self.graph.neighbor_ids(v));
        let (mut i, mut j) = (0, 0);
        let mut common = Vec::new();
        let mut union = Vec::with_capacity(a.len() + b.len() + 2);
        while i < a.len() || j < b.len() {
            let (x, y) = (a.get(i).copied(), b.get(j).copied());
            match (x, y) {
                (Some(x), Some(y)) if x == y => {
                    if x != u && x != v {
                        common.push(x);
                    }
                    union.push(x);
                    i += 1;
                    j += 1;
                }
                (Some(x), Some(y)) if x < y => {
                    union.push(x);
                    i += 1;
                }
                (Some(x), None) => {
                    union.push(x);
                    i += 1;
                }
                (_, Some(y)) => {
                    union.push(y);
                    j += 1;
                }
                (None, None) => break,
            }
        }
        let mut s = if common.is_empty() { union } else { common };
        s.push(u);
        s.push(v);
        s.sort_unstable();
        s.dedup();
        s
    }

    /// The swept image of edge (u, v), one mask per view (for rendering and inspection;
    /// [`LocalPlanner::edge_is_safe`] tests the members without building it).
    ///
    /// # Complexity
    /// O(|S| · R) for |S| superimposed images of R runs each.
    pub fn swept_region(&self, u: NodeId, v: NodeId) -> Vec<RleMask> {
        let s = self.support(u, v);
        (0..self.masks.view_count())
            .map(|view| {
                let mut acc = self.masks.get(s[0], view).clone();
                for &q in &s[1..] {
                    acc = acc.union(self.masks.get(q, view));
                }
                acc
            })
            .collect()
    }
}

impl LocalPlanner for Lts {
    fn name(&self) -> &str {
        "LTS"
    }

    /// # Complexity
    /// O(deg u + deg v + |S| · R) for the |S| superimposed images (merge walks, early exit).
    fn edge_is_safe(&self, u: NodeId, v: NodeId, obstacle: &ObstacleMasks) -> bool {
        if obstacle.views.is_empty() {
            return true;
        }
        let s = self.support(u, v);
        // The union overlaps the obstacle iff one of its members does; unsafe only if that
        // holds in every view.
        let unsafe_all_views = obstacle
            .views
            .iter()
            .enumerate()
            .all(|(view, o)| s.iter().any(|&q| self.masks.get(q, view).overlaps(o)));
        !unsafe_all_views
    }
}
