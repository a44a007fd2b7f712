//! Connected components of a (masked) [`Graph`].

use super::{Graph, NodeId, NodeMask};

/// The connected components of the free nodes of a graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Components {
    /// Component index per node (`u32::MAX` for masked-out nodes). Components are numbered
    /// by decreasing size, ties by smallest member id.
    pub label: Vec<u32>,
    /// Size of each component, largest first.
    pub sizes: Vec<usize>,
}

impl Components {
    /// Labels the components by breadth-first search. O(n + m) time.
    pub fn compute(graph: &Graph, mask: Option<&NodeMask>) -> Components {
        let n = graph.node_count();
        let free = |u: NodeId| mask.is_none_or(|m| m.is_free(u));
        let mut raw = vec![u32::MAX; n];
        let mut sizes = Vec::new();
        let mut queue = Vec::new();
        for s in 0..n as NodeId {
            if raw[s as usize] != u32::MAX || !free(s) {
                continue;
            }
            let c = sizes.len() as u32;
            raw[s as usize] = c;
            queue.clear();
            queue.push(s);
            let mut head = 0;
            while head < queue.len() {
                let u = queue[head];
                head += 1;
                for &v in graph.neighbor_ids(u) {
                    if raw[v as usize] == u32::MAX && free(v) {
                        raw[v as usize] = c;
                        queue.push(v);
                    }
                }
            }
            sizes.push(queue.len());
        }
        // Renumber largest first (stable: discovery order = smallest member id breaks ties).
        let mut order: Vec<usize> = (0..sizes.len()).collect();
        order.sort_by(|&a, &b| sizes[b].cmp(&sizes[a]).then(a.cmp(&b)));
        let mut rank = vec![0u32; sizes.len()];
        for (r, &c) in order.iter().enumerate() {
            rank[c] = r as u32;
        }
        let label = raw
            .iter()
            .map(|&c| if c == u32::MAX { c } else { rank[c as usize] })
            .collect();
        let sizes = order.iter().map(|&c| sizes[c]).collect();
        Components { label, sizes }
    }

    /// Number of components.
    pub fn count(&self) -> usize {
        self.sizes.len()
    }

    /// Whether all free nodes form one component.
    pub fn is_connected(&self) -> bool {
        self.sizes.len() <= 1
    }

    /// Whether `u` and `v` are in the same component (both free).
    pub fn same(&self, u: NodeId, v: NodeId) -> bool {
        let (a, b) = (self.label[u as usize], self.label[v as usize]);
        a != u32::MAX && a == b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_largest_first_and_respects_mask() {
        let g = Graph::from_edges(6, &[(0, 1, 1.0), (2, 3, 1.0), (3, 4, 1.0)]).unwrap();
        let c = g.components(None);
        assert_eq!(c.sizes, vec![3, 2, 1]);
        assert_eq!(c.label, vec![1, 1, 0, 0, 0, 2]);
        assert!(c.same(2, 4) && !c.same(0, 2));
        let mut mask = NodeMask::all_free(6);
        mask.set(3, false);
        let c = g.components(Some(&mask));
        assert_eq!(c.sizes, vec![2, 1, 1, 1]);
        assert_eq!(c.label[3], u32::MAX);
        assert!(!c.same(2, 4));
    }
}
