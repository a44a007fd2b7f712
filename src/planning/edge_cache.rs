//! Local-planner results per roadmap edge for one obstacle configuration (Lazy PRM's memory
//! of the edges it has checked), shared by the static planner, the stepping planner and path
//! shortcutting.

use crate::graph::{Graph, NodeId};

const UNKNOWN: u8 = 0;
const SAFE: u8 = 1;
const UNSAFE: u8 = 2;

/// Local-planner results per undirected edge `(u, v)` (`u < v` and `v < u` are the same
/// entry), valid for one obstacle configuration: clear it when obstacles change.
///
/// Stored densely, one byte per CSR slot (both directions of an edge), so the search tests
/// "known unsafe" in O(1) per relaxation instead of a hash lookup.
#[derive(Debug, Clone)]
pub struct EdgeCache {
    state: Vec<u8>,
    known: usize,
}

impl EdgeCache {
    /// An empty cache for `graph`.
    pub fn new(graph: &Graph) -> EdgeCache {
        EdgeCache {
            state: vec![UNKNOWN; graph.as_csr().1.len()],
            known: 0,
        }
    }

    fn slot(graph: &Graph, u: NodeId, v: NodeId) -> Option<usize> {
        let (offsets, _, _) = graph.as_csr();
        let i = graph.neighbor_ids(u).binary_search(&v).ok()?;
        Some(offsets[u as usize] as usize + i)
    }

    /// The cached result for edge `u -- v`: `Some(safe)`, or `None` when unchecked or not an
    /// edge. O(log degree).
    pub fn get(&self, graph: &Graph, u: NodeId, v: NodeId) -> Option<bool> {
        match self.state[Self::slot(graph, u, v)?] {
            SAFE => Some(true),
            UNSAFE => Some(false),
            _ => None,
        }
    }

    /// Records the result for edge `u -- v` (both directions); ignored when not an edge.
    pub fn set(&mut self, graph: &Graph, u: NodeId, v: NodeId, safe: bool) {
        let (Some(a), Some(b)) = (Self::slot(graph, u, v), Self::slot(graph, v, u)) else {
            return;
        };
        if self.state[a] == UNKNOWN {
            self.known += 1;
        }
        let s = if safe { SAFE } else { UNSAFE };
        self.state[a] = s;
        self.state[b] = s;
    }

    /// Whether CSR slot `slot` is known to be unsafe.
    #[inline]
    pub fn slot_is_unsafe(&self, slot: usize) -> bool {
        self.state[slot] == UNSAFE
    }

    /// Number of edges with a cached result.
    pub fn known(&self) -> usize {
        self.known
    }

    /// Forgets every result (obstacles changed). O(m).
    pub fn clear(&mut self) {
        self.state.fill(UNKNOWN);
        self.known = 0;
    }
}
