//! Precomputed shortest-path trees rooted at gaze-target nodes: a gaze shift to a pooled
//! target becomes a table walk (`next_hop`) instead of a Dijkstra run.
//!
//! ```text
//!  tree t (root r):  slot[t][u] = position of u's next hop towards r in u's neighbour list
//!        u ──> next_hop(t, u) ──> ... ──> r          (ROOT at r, NONE if unreachable)
//! ```

use crate::graph::{Graph, NodeId};
use rayon::prelude::*;
use std::collections::BinaryHeap;

const NONE: u16 = u16::MAX;
const ROOT: u16 = u16::MAX - 1;
/// Largest node degree the trees can index.
pub const MAX_DEGREE: usize = (u16::MAX - 2) as usize;

/// Shortest-path trees towards a set of root nodes, 2 bytes per node per root.
#[derive(Debug, Clone)]
pub struct PathTrees {
    n: usize,
    roots: Vec<NodeId>,
    slot: Vec<u16>,
}

use crate::graph::MinEntry as Entry;

/// Dijkstra from `root`, returning each node's predecessor (its next hop towards `root`).
fn tree_from(graph: &Graph, root: NodeId) -> Vec<NodeId> {
    let n = graph.node_count();
    let mut dist = vec![f32::INFINITY; n];
    let mut pred = vec![NodeId::MAX; n];
    let mut settled = vec![false; n];
    let mut heap = BinaryHeap::new();
    dist[root as usize] = 0.0;
    heap.push(Entry(0.0, root));
    while let Some(Entry(d, u)) = heap.pop() {
        if settled[u as usize] {
            continue;
        }
        settled[u as usize] = true;
        for (v, w) in graph.neighbors(u) {
            if settled[v as usize] {
                continue;
            }
            let nd = d + w;
            let old = dist[v as usize];
            if nd < old || (nd == old && u < pred[v as usize]) {
                if nd < old {
                    heap.push(Entry(nd, v));
                }
                dist[v as usize] = nd;
                pred[v as usize] = u;
            }
        }
    }
    pred
}

impl PathTrees {
    /// Builds one tree per root (in parallel).
    ///
    /// # Complexity
    /// O(R (n + m) log n) time for R roots, n nodes and m edges; 2 R n bytes.
    ///
    /// # Panics
    /// Never on a valid graph; nodes of degree above 65,533 (`MAX_DEGREE`) must be rejected
    /// by the caller (the model does).
    pub fn build(graph: &Graph, roots: &[NodeId]) -> PathTrees {
        let n = graph.node_count();
        let mut slot = vec![NONE; roots.len() * n];
        slot.par_chunks_mut(n.max(1))
            .zip(roots.par_iter())
            .for_each(|(row, &r)| {
                let pred = tree_from(graph, r);
                for u in 0..n {
                    row[u] = if u as NodeId == r {
                        ROOT
                    } else if pred[u] == NodeId::MAX {
                        NONE
                    } else {
                        graph
                            .neighbor_ids(u as NodeId)
                            .binary_search(&pred[u])
                            .map_or(NONE, |i| i as u16)
                    };
                }
            });
        PathTrees {
            n,
            roots: roots.to_vec(),
            slot,
        }
    }

    /// Number of trees.
    pub fn len(&self) -> usize {
        self.roots.len()
    }

    /// Whether there is no tree.
    pub fn is_empty(&self) -> bool {
        self.roots.is_empty()
    }

    /// The root (target node) of tree `t`.
    #[inline]
    pub fn root(&self, t: usize) -> NodeId {
        self.roots[t]
    }

    /// Whether `u` reaches the root of tree `t`.
    #[inline]
    pub fn reaches(&self, t: usize, u: NodeId) -> bool {
        self.slot[t * self.n + u as usize] != NONE
    }

    /// The next node after `u` on the shortest path to the root of tree `t`; `None` at the
    /// root or when `u` cannot reach it.
    #[inline]
    pub fn next_hop(&self, graph: &Graph, t: usize, u: NodeId) -> Option<NodeId> {
        match self.slot[t * self.n + u as usize] {
            NONE | ROOT => None,
            s => Some(graph.neighbor_ids(u)[s as usize]),
        }
    }

    /// The whole path from `u` to the root of tree `t` (both included), `None` when
    /// unreachable. Allocates; playback walks `next_hop` instead.
    pub fn path(&self, graph: &Graph, t: usize, u: NodeId) -> Option<Vec<NodeId>> {
        if !self.reaches(t, u) {
            return None;
        }
        let mut p = vec![u];
        let mut x = u;
        while let Some(y) = self.next_hop(graph, t, x) {
            p.push(y);
            x = y;
        }
        Some(p)
    }

    /// Bytes of the tables.
    pub fn memory_bytes(&self) -> usize {
        self.slot.len() * 2 + self.roots.len() * 4
    }
}
