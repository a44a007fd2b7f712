//! Dijkstra's shortest paths on a [`Graph`], restricted to the free nodes of a [`NodeMask`].

use super::{Graph, NodeId, NodeMask};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A path through the roadmap: its nodes from source to target and its total weight.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Nodes from source to target, both included.
    pub nodes: Vec<NodeId>,
    /// Sum of the edge weights along the path.
    pub length: f32,
}

/// Distances and predecessors from one source (the result of a Dijkstra run).
#[derive(Debug, Clone)]
pub struct ShortestPaths {
    source: NodeId,
    dist: Vec<f32>,
    pred: Vec<NodeId>,
}

const NONE: NodeId = NodeId::MAX;

/// A `BinaryHeap` entry that pops the smallest `(distance, node)` first: equal distances
/// settle the smaller id first, so every Dijkstra of the crate is deterministic when several
/// paths are equally short.
#[derive(PartialEq, Debug, Clone, Copy)]
pub(crate) struct MinEntry(pub f32, pub NodeId);
use MinEntry as Entry;
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl ShortestPaths {
    /// Runs Dijkstra from `source`; with `stop_at`, stops once that node is settled.
    ///
    /// # Complexity
    /// O((n + m) log n) time, O(n) space.
    pub fn compute(
        graph: &Graph,
        source: NodeId,
        mask: Option<&NodeMask>,
        stop_at: Option<NodeId>,
    ) -> ShortestPaths {
        let n = graph.node_count();
        let mut dist = vec![f32::INFINITY; n];
        let mut pred = vec![NONE; n];
        let free = |u: NodeId| mask.is_none_or(|m| m.is_free(u));
        let mut settled = vec![false; n];
        let mut heap = BinaryHeap::new();
        if free(source) {
            dist[source as usize] = 0.0;
            heap.push(Entry(0.0, source));
        }
        while let Some(Entry(d, u)) = heap.pop() {
            if settled[u as usize] {
                continue;
            }
            settled[u as usize] = true;
            if Some(u) == stop_at {
                break;
            }
            for (v, w) in graph.neighbors(u) {
                if settled[v as usize] || !free(v) {
                    continue;
                }
                let nd = d + w;
                let old = dist[v as usize];
                // Ties keep the smaller predecessor id: deterministic whatever the heap order.
                // (Only unsettled nodes change, so predecessor chains stay acyclic.)
                if nd < old || (nd == old && u < pred[v as usize]) {
                    if nd < old {
                        heap.push(Entry(nd, v));
                    }
                    dist[v as usize] = nd;
                    pred[v as usize] = u;
                }
            }
        }
        ShortestPaths { source, dist, pred }
    }

    /// The source node.
    pub fn source(&self) -> NodeId {
        self.source
    }

    /// Distance to `u` (infinite when unreachable).
    pub fn distance(&self, u: NodeId) -> f32 {
        self.dist[u as usize]
    }

    /// All distances, indexed by node.
    pub fn distances(&self) -> &[f32] {
        &self.dist
    }

    /// The path from the source to `target`, or `None` when unreachable.
    pub fn path_to(&self, target: NodeId) -> Option<Path> {
        let length = *self.dist.get(target as usize)?;
        if !length.is_finite() {
            return None;
        }
        let mut nodes = vec![target];
        let mut u = target;
        while u != self.source {
            u = self.pred[u as usize];
            nodes.push(u);
        }
        nodes.reverse();
        Some(Path { nodes, length })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Oracle: Bellman-Ford style relaxation until nothing changes.
    fn relax_all(
        n: usize,
        edges: &[(NodeId, NodeId, f32)],
        s: NodeId,
        blocked: &[bool],
    ) -> Vec<f32> {
        let mut d = vec![f32::INFINITY; n];
        if blocked[s as usize] {
            return d;
        }
        d[s as usize] = 0.0;
        loop {
            let mut changed = false;
            for &(u, v, w) in edges {
                if blocked[u as usize] || blocked[v as usize] {
                    continue;
                }
                for (a, b) in [(u, v), (v, u)] {
                    if d[a as usize] + w < d[b as usize] {
                        d[b as usize] = d[a as usize] + w;
                        changed = true;
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    #[test]
    fn matches_relaxation_oracle_on_random_masked_graphs() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..30 {
            let n = rng.random_range(2..60);
            let m = rng.random_range(0..n * 3);
            let edges: Vec<_> = (0..m)
                .filter_map(|_| {
                    let (u, v) = (rng.random_range(0..n as u32), rng.random_range(0..n as u32));
                    // Integer weights: sums are exact, so distances compare exactly.
                    (u != v).then(|| (u, v, rng.random_range(0..10) as f32))
                })
                .collect();
            let g = Graph::from_edges(n, &edges).unwrap();
            let blocked: Vec<bool> = (0..n).map(|_| rng.random_bool(0.2)).collect();
            let mask = NodeMask::from_flags(blocked.iter().map(|b| !b).collect());
            let s = rng.random_range(0..n as u32);
            let want = relax_all(n, &edges, s, &blocked);
            let got = g.shortest_paths(s, Some(&mask));
            assert_eq!(got.distances(), &want[..]);
            for t in 0..n as u32 {
                match g.shortest_path(s, t, Some(&mask)) {
                    None => assert!(!want[t as usize].is_finite()),
                    Some(p) => {
                        assert_eq!(p.length, want[t as usize]);
                        assert_eq!((p.nodes[0], *p.nodes.last().unwrap()), (s, t));
                        let sum: f32 = p
                            .nodes
                            .windows(2)
                            .map(|e| g.edge_weight(e[0], e[1]).unwrap())
                            .sum();
                        assert_eq!(sum, p.length);
                        assert!(p.nodes.iter().all(|&u| mask.is_free(u)));
                    }
                }
            }
        }
    }

    #[test]
    fn masked_ends_have_no_path() {
        let g = Graph::from_edges(3, &[(0, 1, 1.0), (1, 2, 1.0)]).unwrap();
        let mut mask = NodeMask::all_free(3);
        assert_eq!(
            g.shortest_path(0, 2, Some(&mask)).unwrap().nodes,
            vec![0, 1, 2]
        );
        mask.set(1, false);
        assert!(g.shortest_path(0, 2, Some(&mask)).is_none());
        mask.set(1, true);
        mask.set(2, false);
        assert!(g.shortest_path(0, 2, Some(&mask)).is_none());
    }
}
