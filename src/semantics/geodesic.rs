//! Labels by geodesic distance on the roadmap (beyond the thesis): each image takes the
//! category of its nearest exemplar along the k-NN graph, the manifold distance the roadmap
//! approximates, instead of straight-line distance in pixel space.

use super::labels::{Labels, SemanticsError};
use crate::graph::{Graph, NodeId};

/// Labels every node with the category whose nearest exemplar is closest by shortest-path
/// distance on `graph` (one multi-source Dijkstra per category). Exemplars keep their own
/// category. Confidence = `1 - d_best / d_second` (0 for a tie, 1 for an exemplar or a node
/// that reaches only one category); ties go to the category listed first. Nodes that reach
/// no exemplar (another component) take the first category with confidence 0.
///
/// # Errors
/// As [`super::learn_labels`]: a category without exemplars, a node in two categories, a
/// node index out of range.
///
/// # Complexity
/// O(C (n + m) log n) time for C categories, n nodes and m edges; O(C n) space.
pub fn geodesic_labels(
    graph: &Graph,
    exemplars: &[(String, Vec<usize>)],
) -> Result<Labels, SemanticsError> {
    let n = graph.node_count();
    let (owner, _) = super::labels::exemplar_owners(exemplars, n)?;
    let dist: Vec<Vec<f32>> = exemplars
        .iter()
        .map(|(_, nodes)| multi_source(graph, nodes.iter().map(|&u| u as NodeId)))
        .collect();
    let mut category = Vec::with_capacity(n);
    let mut confidence = Vec::with_capacity(n);
    for u in 0..n {
        if let Some(c) = owner[u] {
            category.push(c);
            confidence.push(1.0);
            continue;
        }
        let (mut best, mut second) = ((0u16, f32::INFINITY), f32::INFINITY);
        for (c, d) in dist.iter().enumerate() {
            let d = d[u];
            if d < best.1 {
                second = best.1;
                best = (c as u16, d);
            } else if d < second {
                second = d;
            }
        }
        category.push(best.0);
        confidence.push(if !best.1.is_finite() {
            0.0
        } else if !second.is_finite() {
            1.0
        } else if second > 0.0 {
            1.0 - best.1 / second
        } else {
            0.0
        });
    }
    Labels::from_parts(
        exemplars.iter().map(|(s, _)| s.clone()).collect(),
        category,
        confidence,
        owner.iter().map(Option::is_some).collect(),
        0,
    )
}

fn multi_source(graph: &Graph, sources: impl Iterator<Item = NodeId>) -> Vec<f32> {
    use crate::graph::MinEntry;
    use std::collections::BinaryHeap;
    let mut dist = vec![f32::INFINITY; graph.node_count()];
    let mut heap = BinaryHeap::new();
    for s in sources {
        dist[s as usize] = 0.0;
        heap.push(MinEntry(0.0, s));
    }
    while let Some(MinEntry(d, u)) = heap.pop() {
        if d > dist[u as usize] {
            continue;
        }
        for (v, w) in graph.neighbors(u) {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                heap.push(MinEntry(nd, v));
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_exemplar_along_the_graph_not_across_it() {
        // A path 0-1-2-3-4-5 plus a short chord 0--5 of weight 10: node 4 is 1 from exemplar
        // 5 ("b") and 4 from exemplar 0 ("a") along the path.
        let g = Graph::from_edges(
            6,
            &[
                (0, 1, 1.0),
                (1, 2, 1.0),
                (2, 3, 1.0),
                (3, 4, 1.0),
                (4, 5, 1.0),
                (0, 5, 10.0),
            ],
        )
        .unwrap();
        let ex = vec![("a".to_string(), vec![0]), ("b".to_string(), vec![5])];
        let l = geodesic_labels(&g, &ex).unwrap();
        let names: Vec<&str> = (0..6).map(|u| l.category_name(u)).collect();
        assert_eq!(names, ["a", "a", "a", "b", "b", "b"]);
        assert_eq!(l.confidence(1), 1.0 - 1.0 / 4.0);
        assert_eq!(l.confidence(0), 1.0);
        assert!(matches!(
            geodesic_labels(&g, &[("a".into(), vec![])]),
            Err(SemanticsError::EmptyCategory { .. })
        ));
        assert!(matches!(
            geodesic_labels(&g, &[("a".into(), vec![0]), ("b".into(), vec![0])]),
            Err(SemanticsError::NodeInTwoCategories { node: 0, .. })
        ));
        assert!(matches!(
            geodesic_labels(&g, &[("a".into(), vec![9])]),
            Err(SemanticsError::NodeOutOfRange { node: 9, n: 6, .. })
        ));
    }
}
