//! Geodesic distances on the roadmap graph: shortest paths from every source (exact Isomap)
//! or from landmarks (landmark Isomap: [`from_sources`] of uniformly drawn landmarks;
//! [`maxmin_landmarks`] for a max-min choice), one Dijkstra per source.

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

/// Where [`dijkstra_into`] stops: `None` for a full search; else the hub index of every
/// node (`u32::MAX` for a non-hub) and the list that receives each settled hub (its hub
/// index and distance), which is not expanded.
pub(crate) type Stop<'a> = Option<(&'a [u32], &'a mut Vec<(NodeId, f32)>)>;

/// Dijkstra from `source` writing every distance into `dist` (infinite when unreachable,
/// or beyond the hubs with a [`Stop`]), reusing `heap`.
///
/// # Complexity
/// O((n + m) log n) time.
pub(crate) fn dijkstra_into(
    graph: &Adjacency,
    source: NodeId,
    dist: &mut [f32],
    heap: &mut Frontier,
    stop: Stop<'_>,
) {
    dist.fill(f32::INFINITY);
    heap.reset(dist.len());
    dist[source as usize] = 0.0;
    heap.push_or_decrease(0.0, source);
    let mut stop = stop;
    while let Some((d, u)) = heap.pop() {
        if let Some((hub_index, terminals)) = &mut stop
            && hub_index[u as usize] != u32::MAX
        {
            terminals.push((hub_index[u as usize], d));
            continue; // a terminal: its own row covers what lies beyond it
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

/// Largest cluster of [`all_pairs`]'s partition.
pub const CLUSTER_CAP: usize = 16;

/// Shortest-path distances between all pairs of nodes: row `s` holds the distances from
/// `s`. Rows are symmetrised (`min` of the two directions, equal up to rounding) so the
/// matrix is exactly symmetric.
///
/// The nodes are split into *hubs* and small *clusters* of at most [`CLUSTER_CAP`] nodes
/// with no edge between two clusters ([`all_pairs_with`]). Each hub's row is one full
/// Dijkstra (in parallel); a cluster node's row is a Dijkstra that stops at hubs (it
/// settles its own cluster and the hubs around it, the *terminals*), then
/// `d(s, t) = min(d_cluster(s, t), min_u d(s, u) + d(u, t))` over its terminals `u`: a
/// shortest path either stays in the cluster or leaves it through a first hub, and its
/// part up to that hub is inside the cluster. The min over terminal rows is a streaming
/// pass, far cheaper than a Dijkstra's heap work.
///
/// # Complexity
/// O(h (n + m) log n + (n - h) t n) time for h hubs and t terminals per cluster, n^2 `f32`
/// of memory (the hubs' rows are read in place).
pub fn all_pairs(graph: &Graph) -> DistanceMatrix {
    all_pairs_with(graph, CLUSTER_CAP)
}

/// [`all_pairs`] with clusters of at most `cap` nodes (0: every node a hub, one full
/// Dijkstra per source). The partition is greedy in node order: a node joins the cluster
/// of its already placed neighbours when they are all in one cluster with room, starts a
/// cluster when none of them is in one, and is a hub otherwise.
pub fn all_pairs_with(graph: &Graph, cap: usize) -> DistanceMatrix {
    let n = graph.node_count();
    let adj = &Adjacency::new(graph);
    let hubs = partition(adj, cap);
    let mut hub_index = vec![u32::MAX; n];
    for (i, &h) in hubs.iter().enumerate() {
        hub_index[h as usize] = i as u32;
    }
    let mut data = vec![0f32; n * n];
    if n > 0 {
        // The rows of the one matrix, split into the hubs' and the cluster nodes' (disjoint
        // borrows): the hubs' are written first, then only read.
        let mut hub_rows: Vec<&mut [f32]> = Vec::with_capacity(hubs.len());
        let mut cluster_rows: Vec<(NodeId, &mut [f32])> = Vec::with_capacity(n - hubs.len());
        for (s, row) in data.chunks_mut(n).enumerate() {
            if hub_index[s] == u32::MAX {
                cluster_rows.push((s as NodeId, row));
            } else {
                hub_rows.push(row);
            }
        }
        hub_rows
            .par_iter_mut()
            .zip(hubs.par_iter())
            .for_each_init(Frontier::default, |heap, (row, &h)| {
                dijkstra_into(adj, h, row, heap, None)
            });
        let hub_rows: Vec<&[f32]> = hub_rows.into_iter().map(|r| &*r).collect();
        cluster_rows.par_iter_mut().for_each_init(
            || (Frontier::default(), Vec::new()),
            |(heap, terminals), (s, row)| {
                terminals.clear();
                dijkstra_into(adj, *s, row, heap, Some((&hub_index, &mut *terminals)));
                for &(h, du) in terminals.iter() {
                    for (r, &q) in row.iter_mut().zip(hub_rows[h as usize]) {
                        *r = r.min(du + q);
                    }
                }
            },
        );
    }
    let mut m = DistanceMatrix {
        rows: n,
        cols: n,
        data,
    };
    symmetrise(&mut m);
    m
}

/// How many of the graph's nodes are hubs (full Dijkstra rows) in [`all_pairs_with`]'s
/// partition with clusters of at most `cap` nodes.
pub fn hub_count(graph: &Graph, cap: usize) -> usize {
    partition(&Adjacency::new(graph), cap).len()
}

/// The hubs, ascending: the other nodes form clusters of at most `cap` nodes, and no edge
/// joins two different clusters.
fn partition(adj: &Adjacency, cap: usize) -> Vec<NodeId> {
    const UNPLACED: u32 = u32::MAX - 1;
    const HUB: u32 = u32::MAX;
    let n = adj.offsets.len() - 1;
    let mut cluster = vec![UNPLACED; n];
    let mut sizes: Vec<usize> = Vec::new();
    let mut hubs = Vec::new();
    for v in 0..n {
        let mut found = UNPLACED;
        let mut join = cap > 0;
        for &(u, _) in adj.arcs(v as NodeId) {
            let c = cluster[u as usize];
            if c == UNPLACED || c == HUB {
                continue;
            }
            if found == UNPLACED {
                found = c;
            } else if found != c {
                join = false;
                break;
            }
        }
        if join && found == UNPLACED {
            cluster[v] = sizes.len() as u32;
            sizes.push(1);
        } else if join && sizes[found as usize] < cap {
            cluster[v] = found;
            sizes[found as usize] += 1;
        } else {
            cluster[v] = HUB;
            hubs.push(v as NodeId);
        }
    }
    hubs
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
    let graph = &Adjacency::new(graph);
    let mut data = vec![0f32; sources.len() * n];
    if n > 0 {
        data.par_chunks_mut(n)
            .zip(sources.par_iter())
            .for_each_init(Frontier::default, |heap, (row, &s)| {
                dijkstra_into(graph, s, row, heap, None)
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
        dijkstra_into(graph, next, row, &mut heap, None);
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
        // Every node a hub (plain Dijkstra), the default clusters, single nodes, large ones.
        for cap in [0, CLUSTER_CAP, 1, 3, 40] {
            let d = all_pairs_with(&g, cap);
            assert!(cap > 0 || hub_count(&g, cap) == g.node_count());
            for s in (0..n + 10).step_by(7) {
                let sp = g.shortest_paths(s, None);
                for t in 0..n + 10 {
                    let (a, b) = (d.get(s as usize, t as usize), sp.distance(t));
                    assert!(
                        a == b || (a - b).abs() <= 1e-5 * b,
                        "cap {cap}: {s} -> {t}: {a} vs {b}"
                    );
                    assert_eq!(a, d.get(t as usize, s as usize), "symmetric");
                }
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
