//! Geodesic distances on the roadmap graph: shortest paths from every source (exact Isomap)
//! or from landmarks (landmark Isomap: [`from_sources`] of uniformly drawn landmarks;
//! [`maxmin_landmarks`] for a max-min choice), one Dijkstra per source.

use crate::graph::{Graph, NodeId};
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A dense row-major `rows x cols` matrix of `f32` distances.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    /// Number of rows (sources).
    pub rows: usize,
    /// Number of columns (nodes).
    pub cols: usize,
    /// Row-major data.
    pub data: Vec<f32>,
}

impl DistanceMatrix {
    /// Row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Entry `(i, j)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[i * self.cols + j]
    }
}

/// A heap of the Dijkstra frontier: `(distance bits << 32) | node`, min first. Distances are
/// non-negative finite `f32`, whose bit patterns order like the values, so one integer
/// comparison orders by distance, then by node id.
pub(crate) type Frontier = BinaryHeap<Reverse<u64>>;

#[inline]
fn key(d: f32, v: NodeId) -> Reverse<u64> {
    Reverse(((d.to_bits() as u64) << 32) | v as u64)
}

/// Dijkstra from `source` writing every distance into `dist` (infinite when unreachable),
/// reusing `heap` (a binary heap with lazy deletion: stale entries are skipped on pop).
///
/// # Complexity
/// O((n + m) log n) time.
pub(crate) fn dijkstra_into(graph: &Graph, source: NodeId, dist: &mut [f32], heap: &mut Frontier) {
    dist.fill(f32::INFINITY);
    heap.clear();
    dist[source as usize] = 0.0;
    heap.push(key(0.0, source));
    while let Some(Reverse(k)) = heap.pop() {
        let d = f32::from_bits((k >> 32) as u32);
        let u = k as u32;
        if d > dist[u as usize] {
            continue; // stale entry
        }
        for (v, w) in graph.neighbors(u) {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                heap.push(key(nd, v));
            }
        }
    }
}

/// Shortest-path distances between all pairs of nodes: row `s` holds the distances from
/// `s`. Sources run in parallel (rayon); rows are symmetrised (`min` of the two directions,
/// equal up to rounding) so the matrix is exactly symmetric.
///
/// # Complexity
/// O(n (n + m) log n) time, n^2 `f32` of memory.
pub fn all_pairs(graph: &Graph) -> DistanceMatrix {
    let n = graph.node_count();
    let mut data = vec![0f32; n * n];
    if n > 0 {
        data.par_chunks_mut(n)
            .enumerate()
            .for_each_init(BinaryHeap::new, |heap, (s, row)| {
                dijkstra_into(graph, s as NodeId, row, heap)
            });
    }
    let mut m = DistanceMatrix {
        rows: n,
        cols: n,
        data,
    };
    symmetrise(&mut m);
    m
}

/// `d_ij = d_ji = min(d_ij, d_ji)`, in 64 x 64 tiles (a row-by-row pass strides through
/// the columns and misses the cache at every entry).
fn symmetrise(m: &mut DistanceMatrix) {
    const T: usize = 64;
    let n = m.rows;
    for bi in (0..n).step_by(T) {
        for bj in (bi..n).step_by(T) {
            for i in bi..(bi + T).min(n) {
                for j in bj.max(i + 1)..(bj + T).min(n) {
                    let v = m.data[i * n + j].min(m.data[j * n + i]);
                    m.data[i * n + j] = v;
                    m.data[j * n + i] = v;
                }
            }
        }
    }
}

/// Shortest-path distances from each of `sources` to every node: row `i` holds the
/// distances from `sources[i]`. Sources run in parallel (rayon).
///
/// # Complexity
/// `sources.len()` Dijkstra runs, O(sources.len() n) memory.
pub fn from_sources(graph: &Graph, sources: &[NodeId]) -> DistanceMatrix {
    let n = graph.node_count();
    let mut data = vec![0f32; sources.len() * n];
    if n > 0 {
        data.par_chunks_mut(n)
            .zip(sources.par_iter())
            .for_each_init(BinaryHeap::new, |heap, (row, &s)| {
                dijkstra_into(graph, s, row, heap)
            });
    }
    DistanceMatrix {
        rows: sources.len(),
        cols: n,
        data,
    }
}

/// Landmark geodesics: `count` landmarks chosen by max-min (the first is `first`, each next
/// one is the node farthest from all landmarks chosen so far, ties to the smallest id) and
/// the `count x n` matrix of their distances to every node. The graph must be connected.
///
/// # Complexity
/// `count` Dijkstra runs, O(count n) memory.
pub fn maxmin_landmarks(
    graph: &Graph,
    count: usize,
    first: NodeId,
) -> (Vec<NodeId>, DistanceMatrix) {
    let n = graph.node_count();
    let count = count.min(n);
    let mut data = vec![0f32; count * n];
    let mut landmarks = Vec::with_capacity(count);
    let mut nearest = vec![f32::INFINITY; n];
    let mut heap = BinaryHeap::new();
    let mut next = first;
    for l in 0..count {
        landmarks.push(next);
        let row = &mut data[l * n..(l + 1) * n];
        dijkstra_into(graph, next, row, &mut heap);
        let mut best = (f32::NEG_INFINITY, 0u32);
        for (j, (near, &d)) in nearest.iter_mut().zip(row.iter()).enumerate() {
            *near = near.min(d);
            if *near > best.0 {
                best = (*near, j as NodeId);
            }
        }
        next = best.1;
    }
    (
        landmarks,
        DistanceMatrix {
            rows: count,
            cols: n,
            data,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_pairs_matches_the_graph_dijkstra() {
        let g = Graph::from_edges(
            5,
            &[
                (0, 1, 1.0),
                (1, 2, 2.0),
                (0, 2, 4.0),
                (2, 3, 1.0),
                (3, 4, 0.5),
            ],
        )
        .unwrap();
        let d = all_pairs(&g);
        for s in 0..5u32 {
            let sp = g.shortest_paths(s, None);
            for t in 0..5 {
                assert_eq!(d.get(s as usize, t), sp.distance(t as u32));
            }
        }
    }

    #[test]
    fn integer_keyed_dijkstra_matches_the_graph_dijkstra_on_a_random_graph() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 300u32;
        let mut edges = Vec::new();
        for u in 0..n {
            for _ in 0..4 {
                let v = rng.random_range(0..n);
                // Weights over many magnitudes  and some exact ties.
                let w = if rng.random_bool(0.1) {
                    1.0
                } else {
                    rng.random_range(0.0f32..1.0).powi(3) * 1e4
                };
                if u != v {
                    edges.push((u, v, w));
                }
            }
        }
        let g = Graph::from_edges(n as usize, &edges).unwrap();
        let d = all_pairs(&g);
        for s in (0..n).step_by(7) {
            let sp = g.shortest_paths(s, None);
            for t in 0..n {
                let (a, b) = (d.get(s as usize, t as usize), sp.distance(t));
                assert!(
                    a == b || (a - b).abs() <= 1e-5 * b,
                    "{s} -> {t}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn maxmin_picks_the_far_ends_of_a_path() {
        let edges: Vec<_> = (0..9u32).map(|i| (i, i + 1, 1.0)).collect();
        let g = Graph::from_edges(10, &edges).unwrap();
        let (l, d) = maxmin_landmarks(&g, 3, 4);
        assert_eq!(l, vec![4, 9, 0]);
        assert_eq!(d.get(1, 0), 9.0);
    }
}
