//! [`petgraph`] on a roadmap: `&Graph` implements petgraph's visit traits, so
//! petgraph's algorithms run on a baked roadmap as it is, with no copy.
//!
//! | trait | on a [`Graph`] |
//! |---|---|
//! | `GraphBase` | `NodeId` = [`NodeId`] (`u32`), `EdgeId` = [`EdgeId`] (the two ends, smaller first) |
//! | `Data` | no node weights (`()`), `f32` edge weights |
//! | `GraphProp` | undirected |
//! | `IntoNeighbors`, `IntoEdges` | the CSR neighbour list of a node, by id; edges start at that node |
//! | `IntoEdgeReferences` | each undirected edge once, `source < target`, sorted |
//! | `IntoNodeIdentifiers`, `NodeIndexable`, `NodeCompactIndexable`, `NodeCount` | nodes `0..n` |
//! | `Visitable` | a bit set per node ([`VisitedNodes`]) |
//!
//! A [`NodeMask`] is a petgraph node filter, so `NodeFiltered(&graph, &mask)` is the roadmap
//! with the blocked nodes removed:
//!
//! ```
//! use petgraph::algo::{astar, connected_components, dijkstra};
//! use petgraph::visit::{EdgeRef, NodeFiltered};
//! use visual_roadmap::graph::{Graph, NodeMask};
//!
//! //  0 --1-- 1 --1-- 2
//! //   \______4______/      3 (alone)
//! let g = Graph::from_edges(4, &[(0, 1, 1.0), (1, 2, 1.0), (0, 2, 4.0)]).unwrap();
//! assert_eq!(connected_components(&g), 2);
//! let dist = dijkstra(&g, 0, None, |e| *e.weight());
//! assert_eq!(dist[&2], 2.0);
//!
//! // Node 1 blocked by an obstacle: the way round costs 4.
//! let mut mask = NodeMask::all_free(4);
//! mask.set(1, false);
//! let free = NodeFiltered(&g, &mask);
//! let (cost, path) = astar(&free, 0, |u| u == 2, |e| *e.weight(), |_| 0.0).unwrap();
//! assert_eq!((cost, path), (4.0, vec![0, 2]));
//! assert_eq!(g.shortest_path(0, 2, Some(&mask)).unwrap().length, cost);
//! ```
//!
//! The product's own searches ([`Graph::shortest_path`], [`Graph::components`]) stay: they
//! break ties by node id and need no hashing (petgraph's `dijkstra` returns a `HashMap`);
//! `docs/graph.md` has the two Dijkstras side by side.

use super::{Graph, NodeId, NodeMask};
use ::petgraph::Undirected;
use ::petgraph::visit::{
    self, FilterNode, GraphBase, GraphProp, IntoEdgeReferences, IntoEdges, IntoNeighbors,
    IntoNodeIdentifiers, NodeCompactIndexable, NodeCount, NodeIndexable, VisitMap, Visitable,
};
use std::iter::FusedIterator;
use std::ops::Range;

/// An undirected edge's identity in petgraph terms: its two ends, the smaller id first. The
/// same edge seen from either end has the same id.
pub type EdgeId = (NodeId, NodeId);

/// One edge as petgraph sees it: from `source` to `target` with its weight. Edges from
/// [`IntoEdges::edges`]`(u)` have `source == u`; edges from
/// [`IntoEdgeReferences::edge_references`] have `source < target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeReference<'a> {
    source: NodeId,
    target: NodeId,
    weight: &'a f32,
}

impl visit::EdgeRef for EdgeReference<'_> {
    type NodeId = NodeId;
    type EdgeId = EdgeId;
    type Weight = f32;

    fn source(&self) -> NodeId {
        self.source
    }

    fn target(&self) -> NodeId {
        self.target
    }

    fn weight(&self) -> &f32 {
        self.weight
    }

    fn id(&self) -> EdgeId {
        (self.source.min(self.target), self.source.max(self.target))
    }
}

/// The neighbour ids of a node (petgraph's `IntoNeighbors`).
#[derive(Debug, Clone)]
pub struct Neighbors<'a>(std::iter::Copied<std::slice::Iter<'a, NodeId>>);

impl Iterator for Neighbors<'_> {
    type Item = NodeId;

    #[inline]
    fn next(&mut self) -> Option<NodeId> {
        self.0.next()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.0.size_hint()
    }
}

impl ExactSizeIterator for Neighbors<'_> {}
impl FusedIterator for Neighbors<'_> {}

/// The edges at a node, that node as their source (petgraph's `IntoEdges`).
#[derive(Debug, Clone)]
pub struct Edges<'a> {
    source: NodeId,
    targets: &'a [NodeId],
    weights: &'a [f32],
    at: usize,
}

impl<'a> Iterator for Edges<'a> {
    type Item = EdgeReference<'a>;

    #[inline]
    fn next(&mut self) -> Option<EdgeReference<'a>> {
        let target = *self.targets.get(self.at)?;
        let weight = &self.weights[self.at];
        self.at += 1;
        Some(EdgeReference {
            source: self.source,
            target,
            weight,
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.targets.len() - self.at;
        (left, Some(left))
    }
}

impl ExactSizeIterator for Edges<'_> {}
impl FusedIterator for Edges<'_> {}

/// Every undirected edge once, `source < target`, in `(source, target)` order (petgraph's
/// `IntoEdgeReferences`).
#[derive(Debug, Clone)]
pub struct EdgeReferences<'a> {
    graph: &'a Graph,
    /// The node whose list is being walked.
    node: NodeId,
    /// The next CSR slot.
    slot: usize,
}

impl<'a> Iterator for EdgeReferences<'a> {
    type Item = EdgeReference<'a>;

    fn next(&mut self) -> Option<EdgeReference<'a>> {
        let g = self.graph;
        let n = g.node_count() as NodeId;
        while self.node < n {
            let end = g.offsets[self.node as usize + 1] as usize;
            while self.slot < end {
                let s = self.slot;
                self.slot += 1;
                // Each edge is stored in both lists; the lower end's copy stands for it.
                if g.targets[s] > self.node {
                    return Some(EdgeReference {
                        source: self.node,
                        target: g.targets[s],
                        weight: &g.weights[s],
                    });
                }
            }
            self.node += 1;
        }
        None
    }
}

impl FusedIterator for EdgeReferences<'_> {}

/// The node ids `0..n` (petgraph's `IntoNodeIdentifiers`).
#[derive(Debug, Clone)]
pub struct NodeIdentifiers(Range<NodeId>);

impl Iterator for NodeIdentifiers {
    type Item = NodeId;

    #[inline]
    fn next(&mut self) -> Option<NodeId> {
        self.0.next()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.0.size_hint()
    }
}

impl ExactSizeIterator for NodeIdentifiers {}
impl FusedIterator for NodeIdentifiers {}

/// Which nodes a petgraph traversal has visited: one bit per node (petgraph's `Visitable`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VisitedNodes {
    words: Vec<u64>,
}

impl VisitedNodes {
    fn new(n: usize) -> VisitedNodes {
        VisitedNodes {
            words: vec![0; n.div_ceil(64)],
        }
    }

    fn reset(&mut self, n: usize) {
        self.words.clear();
        self.words.resize(n.div_ceil(64), 0);
    }
}

impl VisitMap<NodeId> for VisitedNodes {
    #[inline]
    fn visit(&mut self, u: NodeId) -> bool {
        let (w, b) = (u as usize / 64, 1u64 << (u % 64));
        let first = self.words[w] & b == 0;
        self.words[w] |= b;
        first
    }

    #[inline]
    fn is_visited(&self, u: &NodeId) -> bool {
        self.words[*u as usize / 64] & (1u64 << (u % 64)) != 0
    }

    #[inline]
    fn unvisit(&mut self, u: NodeId) -> bool {
        let (w, b) = (u as usize / 64, 1u64 << (u % 64));
        let was = self.words[w] & b != 0;
        self.words[w] &= !b;
        was
    }
}

impl GraphBase for Graph {
    type EdgeId = EdgeId;
    type NodeId = NodeId;
}

impl visit::Data for Graph {
    type NodeWeight = ();
    type EdgeWeight = f32;
}

impl GraphProp for Graph {
    type EdgeType = Undirected;
}

impl NodeIndexable for Graph {
    fn node_bound(&self) -> usize {
        Graph::node_count(self)
    }

    fn to_index(&self, u: NodeId) -> usize {
        u as usize
    }

    fn from_index(&self, i: usize) -> NodeId {
        i as NodeId
    }
}

impl NodeCount for Graph {
    fn node_count(&self) -> usize {
        Graph::node_count(self)
    }
}

impl NodeCompactIndexable for Graph {}

impl Visitable for Graph {
    type Map = VisitedNodes;

    fn visit_map(&self) -> VisitedNodes {
        VisitedNodes::new(Graph::node_count(self))
    }

    fn reset_map(&self, map: &mut VisitedNodes) {
        map.reset(Graph::node_count(self));
    }
}

impl<'a> IntoNeighbors for &'a Graph {
    type Neighbors = Neighbors<'a>;

    fn neighbors(self, u: NodeId) -> Neighbors<'a> {
        Neighbors(self.neighbor_ids(u).iter().copied())
    }
}

impl<'a> IntoEdgeReferences for &'a Graph {
    type EdgeRef = EdgeReference<'a>;
    type EdgeReferences = EdgeReferences<'a>;

    fn edge_references(self) -> EdgeReferences<'a> {
        EdgeReferences {
            graph: self,
            node: 0,
            slot: 0,
        }
    }
}

impl<'a> IntoEdges for &'a Graph {
    type Edges = Edges<'a>;

    fn edges(self, u: NodeId) -> Edges<'a> {
        let (a, b) = (
            self.offsets[u as usize] as usize,
            self.offsets[u as usize + 1] as usize,
        );
        Edges {
            source: u,
            targets: &self.targets[a..b],
            weights: &self.weights[a..b],
            at: 0,
        }
    }
}

impl IntoNodeIdentifiers for &Graph {
    type NodeIdentifiers = NodeIdentifiers;

    fn node_identifiers(self) -> NodeIdentifiers {
        NodeIdentifiers(0..Graph::node_count(self) as NodeId)
    }
}

/// A mask keeps its free nodes: `NodeFiltered(&graph, &mask)`.
impl FilterNode<NodeId> for NodeMask {
    #[inline]
    fn include_node(&self, u: NodeId) -> bool {
        self.is_free(u)
    }
}

/// A mask keeps its free nodes: `NodeFiltered(&graph, &mask)`.
impl FilterNode<NodeId> for &NodeMask {
    #[inline]
    fn include_node(&self, u: NodeId) -> bool {
        self.is_free(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::petgraph::visit::EdgeRef;

    #[test]
    fn edge_references_are_the_graphs_edges_once() {
        let g =
            Graph::from_edges(5, &[(2, 0, 1.0), (0, 1, 2.0), (1, 0, 1.5), (3, 2, 0.0)]).unwrap();
        let got: Vec<_> = g
            .edge_references()
            .map(|e| (e.source(), e.target(), *e.weight()))
            .collect();
        assert_eq!(got, g.edges().collect::<Vec<_>>());
        let at2: Vec<_> = IntoEdges::edges(&g, 2)
            .map(|e| (e.source(), e.target(), e.id()))
            .collect();
        assert_eq!(at2, vec![(2, 0, (0, 2)), (2, 3, (2, 3))]);
        assert_eq!(IntoNeighbors::neighbors(&g, 4).count(), 0);
        assert_eq!(
            g.node_identifiers().collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4]
        );
    }

    #[test]
    fn visit_map_marks_first_visits() {
        let g = Graph::from_edges(130, &[]).unwrap();
        let mut m = g.visit_map();
        assert!(m.visit(129) && !m.visit(129) && m.is_visited(&129));
        assert!(!m.is_visited(&64));
        assert!(m.unvisit(129) && !m.unvisit(129));
        m.visit(3);
        g.reset_map(&mut m);
        assert!(!m.is_visited(&3));
    }
}
