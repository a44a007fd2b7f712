//! The roadmap graph: an undirected weighted graph in compressed sparse row (CSR) form, with
//! node masking (free space) and shortest paths.
//!
//! A CSR of our own instead of `petgraph::Graph`: every algorithm of the product walks
//! neighbour lists of a graph that never changes after baking, and a CSR keeps each list
//! contiguous (one cache line for k = 10 neighbours) and the whole graph in three flat arrays
//! that serialise as they are. Obstacles never edit the graph; they mask nodes
//! ([`NodeMask`]).
//!
//! ```text
//!   node:      0       1         2
//!   offsets: [0,      2,        5,     6]
//!   targets: [1, 2,   0, 2, 3,  0, ..]
//!   weights: [w01,w02, w10,w12,w13, w20, ..]
//! ```

mod components;
mod dijkstra;
pub mod petgraph;

pub use components::Components;
pub(crate) use dijkstra::MinEntry;
pub use dijkstra::{Path, ShortestPaths};

use thiserror::Error;

/// Index of a node (one image / configuration) in a roadmap.
pub type NodeId = u32;

/// Errors building a [`Graph`] from an edge list.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum GraphError {
    /// An edge names a node that does not exist.
    #[error(
        "edge {index} ({u} -- {v}) names node {bad}, but the graph has only {n} nodes (valid: 0..{n})"
    )]
    NodeOutOfRange {
        /// Index of the edge in the input.
        index: usize,
        /// Its first endpoint.
        u: NodeId,
        /// Its second endpoint.
        v: NodeId,
        /// The endpoint that does not exist.
        bad: NodeId,
        /// Number of nodes.
        n: usize,
    },
    /// An edge has a negative, infinite or NaN weight.
    #[error("edge {index} ({u} -- {v}) has weight {weight}; weights must be finite and >= 0")]
    BadWeight {
        /// Index of the edge in the input.
        index: usize,
        /// Its first endpoint.
        u: NodeId,
        /// Its second endpoint.
        v: NodeId,
        /// The invalid weight.
        weight: f32,
    },
    /// An edge joins a node to itself.
    #[error("edge {index} joins node {u} to itself; self-loops are not allowed")]
    SelfLoop {
        /// Index of the edge in the input.
        index: usize,
        /// The node it joins to itself.
        u: NodeId,
    },
}

/// An undirected graph with `f32` edge weights in CSR form.
///
/// Each undirected edge `u -- v` is stored twice (in `u`'s and in `v`'s list); neighbour
/// lists are sorted by node id, so iteration order (and everything built on it) is
/// deterministic.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    offsets: Vec<u32>,
    targets: Vec<NodeId>,
    weights: Vec<f32>,
}

impl Graph {
    /// Builds a graph on `n` nodes from undirected edges `(u, v, weight)`.
    ///
    /// Duplicate edges (in either direction) are merged, keeping the smallest weight.
    ///
    /// # Complexity
    /// O(n + m) time (plus O(d log d) for each neighbour list of d entries not already in
    /// order) and O(n + m) space for m edges.
    pub fn from_edges(n: usize, edges: &[(NodeId, NodeId, f32)]) -> Result<Graph, GraphError> {
        // Counting placement (O(n + m)), then each neighbour list sorted by (target, weight)
        // unless already in order (as a baked roadmap's sorted edges leave them) and
        // deduplicated keeping the smallest weight: the same CSR as sorting all directed
        // pairs, without the O(m log m) sort.
        let mut offsets = vec![0u32; n + 1];
        for (index, &(u, v, weight)) in edges.iter().enumerate() {
            for bad in [u, v] {
                if bad as usize >= n {
                    return Err(GraphError::NodeOutOfRange {
                        index,
                        u,
                        v,
                        bad,
                        n,
                    });
                }
            }
            if u == v {
                return Err(GraphError::SelfLoop { index, u });
            }
            if !(weight.is_finite() && weight >= 0.0) {
                return Err(GraphError::BadWeight {
                    index,
                    u,
                    v,
                    weight,
                });
            }
            offsets[u as usize + 1] += 1;
            offsets[v as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let total = offsets[n] as usize;
        let mut targets: Vec<NodeId> = vec![0; total];
        let mut weights: Vec<f32> = vec![0.0; total];
        let mut next: Vec<u32> = offsets[..n].to_vec();
        for &(u, v, w) in edges {
            for (a, b) in [(u, v), (v, u)] {
                let at = next[a as usize] as usize;
                targets[at] = b;
                weights[at] = w;
                next[a as usize] += 1;
            }
        }
        let in_order = |t: &[NodeId], w: &[f32]| {
            (1..t.len()).all(|i| t[i - 1] < t[i] || (t[i - 1] == t[i] && w[i - 1] <= w[i]))
        };
        let mut scratch: Vec<(NodeId, f32)> = Vec::new();
        let mut write = 0usize;
        let mut read_start = 0usize;
        for u in 0..n {
            let read_end = offsets[u + 1] as usize;
            if !in_order(
                &targets[read_start..read_end],
                &weights[read_start..read_end],
            ) {
                scratch.clear();
                scratch.extend(
                    targets[read_start..read_end]
                        .iter()
                        .copied()
                        .zip(weights[read_start..read_end].iter().copied()),
                );
                scratch.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
                for (i, &(t, w)) in scratch.iter().enumerate() {
                    targets[read_start + i] = t;
                    weights[read_start + i] = w;
                }
            }
            let list_start = write;
            offsets[u] = write as u32;
            for i in read_start..read_end {
                if write > list_start && targets[write - 1] == targets[i] {
                    continue;
                }
                targets[write] = targets[i];
                weights[write] = weights[i];
                write += 1;
            }
            read_start = read_end;
        }
        offsets[n] = write as u32;
        targets.truncate(write);
        weights.truncate(write);
        Ok(Graph {
            offsets,
            targets,
            weights,
        })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.targets.len() / 2
    }

    /// The neighbours of `u` (sorted by id) and the weights of the edges to them.
    #[inline]
    pub fn neighbors(&self, u: NodeId) -> impl ExactSizeIterator<Item = (NodeId, f32)> + '_ {
        let (a, b) = (
            self.offsets[u as usize] as usize,
            self.offsets[u as usize + 1] as usize,
        );
        self.targets[a..b]
            .iter()
            .copied()
            .zip(self.weights[a..b].iter().copied())
    }

    /// The neighbour ids of `u`, sorted.
    #[inline]
    pub fn neighbor_ids(&self, u: NodeId) -> &[NodeId] {
        &self.targets[self.offsets[u as usize] as usize..self.offsets[u as usize + 1] as usize]
    }

    /// Degree of `u`.
    pub fn degree(&self, u: NodeId) -> usize {
        (self.offsets[u as usize + 1] - self.offsets[u as usize]) as usize
    }

    /// Weight of the edge `u -- v`, if there is one. O(log degree).
    pub fn edge_weight(&self, u: NodeId, v: NodeId) -> Option<f32> {
        let a = self.offsets[u as usize] as usize;
        let ids = self.neighbor_ids(u);
        ids.binary_search(&v).ok().map(|i| self.weights[a + i])
    }

    /// Every undirected edge once, as `(u, v, weight)` with `u < v`, sorted.
    pub fn edges(&self) -> impl Iterator<Item = (NodeId, NodeId, f32)> + '_ {
        (0..self.node_count() as NodeId).flat_map(move |u| {
            self.neighbors(u)
                .filter(move |&(v, _)| u < v)
                .map(move |(v, w)| (u, v, w))
        })
    }

    /// Smallest and largest degree (0, 0 for an empty graph).
    pub fn degree_range(&self) -> (usize, usize) {
        let degs = (0..self.node_count() as NodeId).map(|u| self.degree(u));
        let min = degs.clone().min().unwrap_or(0);
        (min, degs.max().unwrap_or(0))
    }

    /// Connected components of the nodes allowed by `mask` (all nodes when `None`).
    pub fn components(&self, mask: Option<&NodeMask>) -> Components {
        Components::compute(self, mask)
    }

    /// Dijkstra from `source` over the nodes allowed by `mask`.
    pub fn shortest_paths(&self, source: NodeId, mask: Option<&NodeMask>) -> ShortestPaths {
        ShortestPaths::compute(self, source, mask, None)
    }

    /// Shortest path from `source` to `target` over nodes allowed by `mask`, stopping as soon
    /// as `target` is settled. `None` when unreachable or when either end is masked out.
    ///
    /// # Complexity
    /// O((n + m) log n) time in the worst case, O(n) auxiliary space.
    pub fn shortest_path(
        &self,
        source: NodeId,
        target: NodeId,
        mask: Option<&NodeMask>,
    ) -> Option<Path> {
        if let Some(m) = mask
            && (!m.is_free(source) || !m.is_free(target))
        {
            return None;
        }
        ShortestPaths::compute(self, source, mask, Some(target)).path_to(target)
    }

    /// The raw CSR arrays `(offsets, targets, weights)`.
    pub fn as_csr(&self) -> (&[u32], &[NodeId], &[f32]) {
        (&self.offsets, &self.targets, &self.weights)
    }
}

/// Which nodes are usable (free). Obstacles remove nodes by clearing their bit; the graph
/// itself never changes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeMask {
    free: Vec<bool>,
}

impl NodeMask {
    /// All `n` nodes free.
    pub fn all_free(n: usize) -> NodeMask {
        NodeMask {
            free: vec![true; n],
        }
    }

    /// From one flag per node (`true` = free).
    pub fn from_flags(free: Vec<bool>) -> NodeMask {
        NodeMask { free }
    }

    /// Whether node `u` is free.
    #[inline]
    pub fn is_free(&self, u: NodeId) -> bool {
        self.free[u as usize]
    }

    /// Marks node `u` free or blocked.
    pub fn set(&mut self, u: NodeId, free: bool) {
        self.free[u as usize] = free;
    }

    /// Number of nodes covered.
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// Whether the mask covers no node.
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// Number of free nodes.
    pub fn free_count(&self) -> usize {
        self.free.iter().filter(|&&f| f).count()
    }

    /// The per-node flags.
    pub fn flags(&self) -> &[bool] {
        &self.free
    }

    /// Node-wise AND: free only where both are free (several obstacles at once).
    pub fn intersect(&mut self, other: &NodeMask) {
        for (a, b) in self.free.iter_mut().zip(&other.free) {
            *a &= *b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CSR by the definition: every directed pair sorted by (u, v, weight), the first
    /// of each (u, v) kept.
    fn reference(n: usize, edges: &[(NodeId, NodeId, f32)]) -> (Vec<u32>, Vec<NodeId>, Vec<f32>) {
        let mut d: Vec<(NodeId, NodeId, f32)> = edges
            .iter()
            .flat_map(|&(u, v, w)| [(u, v, w), (v, u, w)])
            .collect();
        d.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
        d.dedup_by(|l, f| l.0 == f.0 && l.1 == f.1);
        let mut off = vec![0u32; n + 1];
        for e in &d {
            off[e.0 as usize + 1] += 1;
        }
        for i in 0..n {
            off[i + 1] += off[i];
        }
        (
            off,
            d.iter().map(|e| e.1).collect(),
            d.iter().map(|e| e.2).collect(),
        )
    }

    #[test]
    fn from_edges_equals_the_sorted_definition_on_shuffled_duplicated_edges() {
        let mut x = 12345u64;
        let mut rnd = |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % m
        };
        for n in [2usize, 7, 60, 500] {
            let mut edges = Vec::new();
            for _ in 0..n * 6 {
                let (u, v) = (rnd(n as u64) as NodeId, rnd(n as u64) as NodeId);
                if u != v {
                    edges.push((u, v, rnd(5) as f32 * 0.5));
                }
            }
            // Duplicates in both directions, other weights.
            let dups: Vec<_> = edges
                .iter()
                .step_by(3)
                .map(|&(u, v, w)| (v, u, w + 0.25))
                .collect();
            edges.extend(dups);
            let g = Graph::from_edges(n, &edges).unwrap();
            let (o, t, w) = reference(n, &edges);
            assert_eq!(g.as_csr(), (&o[..], &t[..], &w[..]), "n = {n}");
            // Sorted u < v input (a baked roadmap's) gives the same.
            let mut sorted: Vec<_> = g.edges().collect();
            sorted.sort_by_key(|a| (a.0, a.1));
            assert_eq!(Graph::from_edges(n, &sorted).unwrap(), g);
        }
    }

    #[test]
    fn builds_symmetric_sorted_lists_and_merges_duplicates() {
        let g =
            Graph::from_edges(4, &[(2, 0, 1.0), (0, 1, 2.0), (1, 0, 1.5), (3, 2, 0.0)]).unwrap();
        assert_eq!(g.node_count(), 4);
        assert_eq!(g.edge_count(), 3);
        assert_eq!(g.neighbors(0).collect::<Vec<_>>(), vec![(1, 1.5), (2, 1.0)]);
        assert_eq!(g.edge_weight(1, 0), Some(1.5));
        assert_eq!(g.edge_weight(3, 0), None);
        assert_eq!(
            g.edges().collect::<Vec<_>>(),
            vec![(0, 1, 1.5), (0, 2, 1.0), (2, 3, 0.0)]
        );
        assert_eq!(g.degree_range(), (1, 2));
    }

    #[test]
    fn rejects_bad_edges_with_the_offending_value() {
        assert_eq!(
            Graph::from_edges(2, &[(0, 5, 1.0)]),
            Err(GraphError::NodeOutOfRange {
                index: 0,
                u: 0,
                v: 5,
                bad: 5,
                n: 2
            })
        );
        assert!(matches!(
            Graph::from_edges(2, &[(0, 1, f32::NAN)]),
            Err(GraphError::BadWeight { .. })
        ));
        assert!(matches!(
            Graph::from_edges(2, &[(0, 1, -1.0)]),
            Err(GraphError::BadWeight { .. })
        ));
        assert_eq!(
            Graph::from_edges(2, &[(1, 1, 1.0)]),
            Err(GraphError::SelfLoop { index: 0, u: 1 })
        );
    }
}
