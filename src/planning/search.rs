//! Shortest paths for planning queries: bidirectional Dijkstra over the free nodes, from a set
//! of seeded start nodes to a set of seeded goal nodes, skipping edges known to be unsafe, with
//! buffers reused between queries (no O(n) clearing per query).
//!
//! Why not A*: an image roadmap has no metric embedding in general (the graph distance between
//! two images is not bounded below by anything cheap we know for every representation), so
//! there is no admissible heuristic; bidirectional Dijkstra needs none and settles about half
//! the nodes of a one-sided search with early exit (measured in `docs/planning.md`).

use crate::graph::{Graph, NodeId, NodeMask};
use std::collections::BinaryHeap;

const NONE: NodeId = NodeId::MAX;

/// Which search a query runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Strategy {
    /// Dijkstra from the start side, stopping once no shorter path to a goal seed can exist.
    Dijkstra,
    /// Dijkstra from both sides, always growing the side with the smaller frontier distance;
    /// stops when the two frontier distances add up to the best meeting found.
    #[default]
    Bidirectional,
}

use crate::graph::MinEntry as Entry;

/// Reusable buffers for [`SearchSpace::search`]: O(n) memory allocated once, reset in O(1) per
/// query by a generation counter.
#[derive(Debug, Clone)]
pub struct SearchSpace {
    generation: u32,
    seen: [Vec<u32>; 2],
    done: [Vec<u32>; 2],
    dist: [Vec<f32>; 2],
    pred: [Vec<NodeId>; 2],
    heap: [BinaryHeap<Entry>; 2],
    /// Nodes settled by the last query (both sides).
    pub settled: usize,
}

/// The result of one search: roadmap nodes from a start seed to a goal seed, and the length
/// including the seeds' offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Nodes from the start seed to the goal seed.
    pub nodes: Vec<NodeId>,
    /// Start offset + edge weights + goal offset, summed in path order.
    pub length: f32,
}

impl SearchSpace {
    /// Buffers for graphs of `n` nodes.
    pub fn new(n: usize) -> SearchSpace {
        SearchSpace {
            generation: 0,
            seen: [vec![0; n], vec![0; n]],
            done: [vec![0; n], vec![0; n]],
            dist: [vec![0.0; n], vec![0.0; n]],
            pred: [vec![NONE; n], vec![NONE; n]],
            heap: [BinaryHeap::new(), BinaryHeap::new()],
            settled: 0,
        }
    }

    fn next_gen(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            for side in 0..2 {
                self.seen[side].fill(0);
                self.done[side].fill(0);
            }
            self.generation = 1;
        }
        self.heap[0].clear();
        self.heap[1].clear();
        self.settled = 0;
    }

    /// Shortest path from any start seed `(node, offset)` to any goal seed over the nodes free
    /// in `free`, never crossing a CSR slot `s` with `unsafe_slot(s)` true. Seeds on blocked
    /// nodes are ignored. `None` when no goal seed is reachable.
    ///
    /// # Complexity
    /// O((n' + m') log n') time for the n' nodes and m' edges explored; O(1) extra space
    /// beyond the buffers.
    pub fn search(
        &mut self,
        graph: &Graph,
        free: &NodeMask,
        start: &[(NodeId, f32)],
        goal: &[(NodeId, f32)],
        unsafe_slot: impl Fn(usize) -> bool,
        strategy: Strategy,
    ) -> Option<Found> {
        assert_eq!(
            self.seen[0].len(),
            graph.node_count(),
            "SearchSpace built for another graph size"
        );
        self.next_gen();
        let g = self.generation;
        let (offsets, targets, weights) = graph.as_csr();
        let mut best = f32::INFINITY;
        let mut meet = NONE;
        for (side, seeds) in [start, goal].into_iter().enumerate() {
            for &(u, d) in seeds {
                let ui = u as usize;
                if ui >= free.len() || !free.is_free(u) {
                    continue;
                }
                if self.seen[side][ui] == g && self.dist[side][ui] <= d {
                    continue;
                }
                self.seen[side][ui] = g;
                self.dist[side][ui] = d;
                self.pred[side][ui] = NONE;
                self.heap[side].push(Entry(d, u));
            }
        }
        for &(u, _) in start {
            let ui = u as usize;
            if ui < free.len() && self.seen[0][ui] == g && self.seen[1][ui] == g {
                let t = self.dist[0][ui] + self.dist[1][ui];
                if t < best || (t == best && u < meet) {
                    best = t;
                    meet = u;
                }
            }
        }
        loop {
            let top = |h: &BinaryHeap<Entry>| h.peek().map_or(f32::INFINITY, |e| e.0);
            let (tf, tb) = (top(&self.heap[0]), top(&self.heap[1]));
            if tf + tb >= best
                || (tf.is_infinite() && (strategy == Strategy::Dijkstra || tb.is_infinite()))
            {
                break;
            }
            let side = match strategy {
                Strategy::Dijkstra => 0,
                Strategy::Bidirectional => usize::from(tb < tf),
            };
            let Some(Entry(du, u)) = self.heap[side].pop() else {
                break;
            };
            let ui = u as usize;
            if self.done[side][ui] == g || du > self.dist[side][ui] {
                continue;
            }
            self.done[side][ui] = g;
            self.settled += 1;
            let other = 1 - side;
            for slot in offsets[ui] as usize..offsets[ui + 1] as usize {
                let v = targets[slot];
                let vi = v as usize;
                if !free.is_free(v) || self.done[side][vi] == g || unsafe_slot(slot) {
                    continue;
                }
                let nd = du + weights[slot];
                if self.seen[side][vi] != g || nd < self.dist[side][vi] {
                    self.seen[side][vi] = g;
                    self.dist[side][vi] = nd;
                    self.pred[side][vi] = u;
                    self.heap[side].push(Entry(nd, v));
                }
                if self.seen[other][vi] == g {
                    let t = self.dist[side][vi] + self.dist[other][vi];
                    if t < best {
                        best = t;
                        meet = v;
                    }
                }
            }
        }
        if meet == NONE {
            return None;
        }
        let mut nodes = vec![meet];
        let mut u = meet;
        while self.pred[0][u as usize] != NONE {
            u = self.pred[0][u as usize];
            nodes.push(u);
        }
        nodes.reverse();
        let mut u = meet;
        while self.pred[1][u as usize] != NONE {
            u = self.pred[1][u as usize];
            nodes.push(u);
        }
        let mut length = self.dist[0][nodes[0] as usize];
        for e in nodes.windows(2) {
            length += graph.edge_weight(e[0], e[1]).unwrap_or(f32::INFINITY);
        }
        length += self.dist[1][*nodes.last().expect("path has a node") as usize];
        Some(Found { nodes, length })
    }
}
