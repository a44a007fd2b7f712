//! Geodesic distances on the roadmap graph: shortest paths from every source (exact Isomap)
//! or from landmarks (landmark Isomap: [`from_sources`] of uniformly drawn landmarks;
//! [`maxmin_landmarks`] for a max-min choice): Dijkstra per source, pruned by the rows
//! already finished.

use crate::graph::{Graph, NodeId};
use rayon::prelude::*;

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

/// The Dijkstra frontier: an indexed 4-ary min-heap with decrease-key. Keys are
/// `(distance bits << 32) | node`: distances are non-negative finite `f32`, whose bit
/// patterns order like the values, so one integer comparison orders by distance, then by
/// node id. Each node is in the heap at most once (`pos` maps a node to its slot), so the
/// heap holds the frontier only (no stale entries) and a pop is `n` levels of 4 children
/// shallower than a binary heap's.
#[derive(Debug, Default)]
pub(crate) struct Frontier {
    keys: Vec<u64>,
    /// Slot of each node in `keys`, [`Frontier::ABSENT`] when not in the heap.
    pos: Vec<u32>,
}

impl Frontier {
    const ABSENT: u32 = u32::MAX;

    /// Empties the heap for a graph of `n` nodes.
    fn reset(&mut self, n: usize) {
        for &k in &self.keys {
            self.pos[(k as u32) as usize] = Self::ABSENT;
        }
        self.keys.clear();
        if self.pos.len() != n {
            self.pos.clear();
            self.pos.resize(n, Self::ABSENT);
        }
    }

    /// Inserts `v` with distance `d`, or lowers its key to `d` (never raises it).
    #[inline]
    fn push_or_decrease(&mut self, d: f32, v: NodeId) {
        let key = ((d.to_bits() as u64) << 32) | v as u64;
        let p = self.pos[v as usize];
        let slot = if p == Self::ABSENT {
            self.keys.push(key);
            self.keys.len() - 1
        } else {
            self.keys[p as usize] = key;
            p as usize
        };
        self.sift_up(slot, key);
    }

    #[inline]
    fn sift_up(&mut self, mut i: usize, key: u64) {
        while i > 0 {
            let parent = (i - 1) / 4;
            let pk = self.keys[parent];
            if pk <= key {
                break;
            }
            self.keys[i] = pk;
            self.pos[(pk as u32) as usize] = i as u32;
            i = parent;
        }
        self.keys[i] = key;
        self.pos[(key as u32) as usize] = i as u32;
    }

    /// Removes the smallest key: `(distance, node)`.
    #[inline]
    fn pop(&mut self) -> Option<(f32, NodeId)> {
        let top = *self.keys.first()?;
        self.pos[(top as u32) as usize] = Self::ABSENT;
        let last = self.keys.pop().expect("non-empty");
        let len = self.keys.len();
        if len > 0 {
            // Sift `last` down from the root.
            let mut i = 0;
            loop {
                let c = 4 * i + 1;
                if c >= len {
                    break;
                }
                let end = (c + 4).min(len);
                let mut best = c;
                let mut bk = self.keys[c];
                for j in c + 1..end {
                    let k = self.keys[j];
                    if k < bk {
                        bk = k;
                        best = j;
                    }
                }
                if bk >= last {
                    break;
                }
                self.keys[i] = bk;
                self.pos[(bk as u32) as usize] = i as u32;
                i = best;
            }
            self.keys[i] = last;
            self.pos[(last as u32) as usize] = i as u32;
        }
        Some((f32::from_bits((top >> 32) as u32), top as u32))
    }
}

/// The graph's arcs for Dijkstra: each node's `(neighbour, weight)` pairs side by side
/// (one cache line holds eight arcs; the graph keeps targets and weights in two arrays).
#[derive(Debug)]
pub(crate) struct Adjacency {
    offsets: Vec<usize>,
    arcs: Vec<(NodeId, f32)>,
}

impl Adjacency {
    pub(crate) fn new(graph: &Graph) -> Adjacency {
        let n = graph.node_count();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut arcs = Vec::new();
        offsets.push(0);
        for u in 0..n as NodeId {
            arcs.extend(graph.neighbors(u));
            offsets.push(arcs.len());
        }
        Adjacency { offsets, arcs }
    }

    #[inline]
    fn arcs(&self, u: NodeId) -> &[(NodeId, f32)] {
        &self.arcs[self.offsets[u as usize]..self.offsets[u as usize + 1]]
    }
}

/// Dijkstra from `source` writing every distance into `dist` (infinite when unreachable),
/// reusing `heap`, pruned by the finished rows `done` (`done[u]`: the distances from `u` to
/// every node, when known).
///
/// A settled node `u` with a finished row is not expanded: its row, offset by `d(s, u)`,
/// bounds every node at once (`dist[t] = min(dist[t], d(s, u) + d(u, t))`, one vector pass),
/// and a node whose bound is already below the key it is popped with is skipped (a path at
/// least as short runs through a finished node). The search expands only the nodes whose
/// shortest paths from `source` cross no finished node: a shortest path to `t` either
/// crosses none (the search finds it) or has a first finished node `u`, and its part up to
/// `u` crosses none, so `u` is settled at `d(s, u)` and its row gives `d(s, t)`. Exact up to
/// the `f32` rounding of the other summation order. With no finished rows this is a plain
/// Dijkstra.
///
/// # Complexity
/// O((n' + m') log n' + f n) time for the n' nodes and m' arcs expanded and the f finished
/// nodes settled.
pub(crate) fn dijkstra_into(
    graph: &Adjacency,
    source: NodeId,
    dist: &mut [f32],
    heap: &mut Frontier,
    done: &[Option<&[f32]>],
) {
    dist.fill(f32::INFINITY);
    heap.reset(dist.len());
    dist[source as usize] = 0.0;
    heap.push_or_decrease(0.0, source);
    while let Some((d, u)) = heap.pop() {
        if d > dist[u as usize] {
            continue; // covered by a finished row
        }
        if let Some(Some(row)) = done.get(u as usize) {
            super::kernel::min_plus(dist, d, row);
            continue;
        }
        for &(v, w) in graph.arcs(u) {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                heap.push_or_decrease(nd, v);
            }
        }
    }
}

/// Each round after the first takes `GROWTH_NUM / GROWTH_DEN` times as many sources as
/// are finished before it.
/// (A quarter: the last rounds run with most rows finished, where a search settles fewest
/// finished nodes; office: 0.46 s CPU against 0.50 s for doubling rounds.)
const GROWTH_NUM: usize = 1;
const GROWTH_DEN: usize = 4;

/// Size of the first round of [`all_pairs`]: full Dijkstras (nothing is finished yet).
pub const FIRST_ROUND: usize = 32;

/// Shortest-path distances between all pairs of nodes: row `s` holds the distances from
/// `s`. Rows are symmetrised (`min` of the two directions, equal up to rounding) so the
/// matrix is exactly symmetric.
///
/// The sources run in rounds ([`FIRST_ROUND`], then each round a quarter as many sources
/// as are finished before it), in a fixed pseudo-random order of the nodes, the sources of
/// one round in parallel (in breadth-first order, so a thread's consecutive searches
/// share finished rows in the cache). Each search is pruned by the rows of the rounds before ([`dijkstra_into`]):
/// once a fair share of the rows is finished, a search expands only the few nodes nearer
/// to its source than to any finished node and takes the rest from the rows of the
/// finished nodes around them, one vector pass each. A row depends only on the rounds
/// before it, so the result does not depend on the thread count.
///
/// # Complexity
/// n searches, most of them over a few nodes, plus one O(n) pass per finished node a
/// search settles; n^2 `f32` of memory (finished rows are read in place).
pub fn all_pairs(graph: &Graph) -> DistanceMatrix {
    all_pairs_with(graph, FIRST_ROUND)
}

/// [`all_pairs`] with a first round of `first` sources (at least 1; `first >= n`: one
/// round, every source a plain Dijkstra).
pub fn all_pairs_with(graph: &Graph, first: usize) -> DistanceMatrix {
    let n = graph.node_count();
    let adj = &Adjacency::new(graph);
    let mut data = vec![0f32; n * n];
    if n > 0 {
        let all: Vec<NodeId> = (0..n as NodeId).collect();
        rounds(adj, &all, &spread_order(n), &mut data, n, first);
    }
    let mut m = DistanceMatrix {
        rows: n,
        cols: n,
        data,
    };
    symmetrise(&mut m);
    m
}

/// Fills row `k` of `data` (`n` columns) with the distances from `sources[k]`, in rounds
/// of sources taken in the order `order` (a permutation of `0..sources.len()`): `first`,
/// then a quarter of those finished before each round; each search pruned by the rows of
/// the rounds before.
fn rounds(
    adj: &Adjacency,
    sources: &[NodeId],
    order: &[usize],
    data: &mut [f32],
    n: usize,
    first: usize,
) {
    let rank = bfs_rank(adj);
    let mut pending: Vec<Option<&mut [f32]>> = data.chunks_mut(n).map(Some).collect();
    // done[node]: the finished row of that node, when it is a source of an earlier round.
    let mut done: Vec<Option<&[f32]>> = vec![None; n];
    let mut start = 0;
    let mut size = first.max(1);
    while start < order.len() {
        let end = (start + size).min(order.len());
        let mut batch: Vec<(NodeId, &mut [f32])> = order[start..end]
            .iter()
            .map(|&k| (sources[k], pending[k].take().expect("each source once")))
            .collect();
        // Sources near each other in the graph next to each other (each thread takes a
        // contiguous share): their searches settle many of the same finished nodes, whose
        // rows are then still in the cache.
        batch.sort_unstable_by_key(|(s, _)| rank[*s as usize]);
        let finished = &done;
        batch
            .par_iter_mut()
            .for_each_init(Frontier::default, |heap, (s, row)| {
                dijkstra_into(adj, *s, row, heap, finished)
            });
        for (s, row) in batch {
            done[s as usize] = Some(row);
        }
        start = end;
        // Each round a fixed fraction of the sources finished so far.
        size = (end * GROWTH_NUM / GROWTH_DEN).max(1);
    }
}

/// Each node's position in a breadth-first order of the graph (from node 0, then from the
/// smallest unvisited node): nodes near each other in the graph get near positions.
fn bfs_rank(adj: &Adjacency) -> Vec<u32> {
    let n = adj.offsets.len() - 1;
    let mut rank = vec![u32::MAX; n];
    let mut queue = Vec::with_capacity(n);
    for root in 0..n {
        if rank[root] != u32::MAX {
            continue;
        }
        rank[root] = queue.len() as u32;
        queue.push(root as NodeId);
        let mut head = queue.len() - 1;
        while head < queue.len() {
            let u = queue[head];
            head += 1;
            for &(v, _) in adj.arcs(u) {
                if rank[v as usize] == u32::MAX {
                    rank[v as usize] = queue.len() as u32;
                    queue.push(v);
                }
            }
        }
    }
    rank
}

/// A fixed pseudo-random permutation of `0..n` (a seeded shuffle): the sources of each
/// round of [`all_pairs`] spread evenly over the graph whatever its node order.
fn spread_order(n: usize) -> Vec<usize> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x15_0A_A9);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order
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
/// distances from `sources[i]`. Sources run in rounds as in [`all_pairs`] (each search
/// pruned by the rows of the sources of earlier rounds), each round in parallel (rayon).
///
/// # Complexity
/// `sources.len()` pruned Dijkstra runs, O(sources.len() n) memory.
pub fn from_sources(graph: &Graph, sources: &[NodeId]) -> DistanceMatrix {
    let n = graph.node_count();
    let graph = &Adjacency::new(graph);
    let mut data = vec![0f32; sources.len() * n];
    if n > 0 {
        rounds(
            graph,
            sources,
            &spread_order(sources.len()),
            &mut data,
            n,
            FIRST_ROUND,
        );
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
    let graph = &Adjacency::new(graph);
    let count = count.min(n);
    let mut data = vec![0f32; count * n];
    let mut landmarks = Vec::with_capacity(count);
    let mut nearest = vec![f32::INFINITY; n];
    let mut heap = Frontier::default();
    let mut next = first;
    for l in 0..count {
        landmarks.push(next);
        let row = &mut data[l * n..(l + 1) * n];
        dijkstra_into(graph, next, row, &mut heap, &[]);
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
    fn indexed_heap_dijkstra_matches_the_graph_dijkstra_on_a_random_graph() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 300u32;
        let mut edges = Vec::new();
        for u in 0..n {
            for _ in 0..4 {
                let v = rng.random_range(0..n);
                // Weights over many magnitudes, exact ties and zero weights (duplicate
                // images).
                let w = if rng.random_bool(0.05) {
                    0.0
                } else if rng.random_bool(0.1) {
                    1.0
                } else {
                    rng.random_range(0.0f32..1.0).powi(3) * 1e4
                };
                if u != v {
                    edges.push((u, v, w));
                }
            }
        }
        // Ten isolated nodes beyond n: unreachable, infinite.
        let g = Graph::from_edges(n as usize + 10, &edges).unwrap();
        // One round of plain Dijkstras, the default rounds, rounds from a single source and
        // from a few.
        for first in [usize::MAX, FIRST_ROUND, 1, 3, 40] {
            let d = all_pairs_with(&g, first);
            for s in (0..n + 10).step_by(7) {
                let sp = g.shortest_paths(s, None);
                for t in 0..n + 10 {
                    let (a, b) = (d.get(s as usize, t as usize), sp.distance(t));
                    assert!(
                        a == b || (a - b).abs() <= 1e-5 * b,
                        "first round {first}: {s} -> {t}: {a} vs {b}"
                    );
                    assert_eq!(a, d.get(t as usize, s as usize), "symmetric");
                }
            }
        }
        // Landmark rows (pruned by the rows of earlier landmarks), unsorted, with an
        // unreachable source.
        let sources: Vec<NodeId> = (0..n + 10).rev().step_by(3).collect();
        let d = from_sources(&g, &sources);
        for (i, &s) in sources.iter().enumerate() {
            let sp = g.shortest_paths(s, None);
            for t in 0..n + 10 {
                let (a, b) = (d.get(i, t as usize), sp.distance(t));
                assert!(
                    a == b || (a - b).abs() <= 1e-5 * b,
                    "landmark {s} -> {t}: {a} vs {b}"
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
