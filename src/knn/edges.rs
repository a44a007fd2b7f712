//! From k-NN lists to roadmap edges: which pairs become edges (union or mutual k-NN, a
//! degree cap, pruning edges long against their ends' neighbourhood scale).
//!
//! The thesis's rule joins `i -- j` when either is among the other's k nearest (the
//! *union*). Under a pixel metric, images that look alike whatever the joints are (the robot
//! edge-on, hidden, out of frame) are among the nearest of many nodes and become hubs wired
//! to everything, and those edges span large motions. The options here remove them; which
//! one a bake uses by default is decided by measurement (`docs/knn.md`, "Edge rules").

use serde::{Deserialize, Serialize};

use super::lists::KnnLists;
use crate::graph::NodeId;

/// Which k-NN pairs become edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EdgeRule {
    /// `i -- j` when `j` is among `i`'s k nearest **or** `i` among `j`'s (the thesis).
    #[default]
    Union,
    /// `i -- j` when each is among the other's k nearest (no node gets more than k edges).
    Mutual,
}

/// How the edges are chosen from the k-NN lists; recorded in the baked roadmap.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeOptions {
    /// Union or mutual k-NN.
    #[serde(default)]
    pub rule: EdgeRule,
    /// At most this many edges per node: edges are taken shortest first (ties by ids) and
    /// one is kept while both its ends have fewer than `cap` edges. `None`: no cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub degree_cap: Option<usize>,
    /// Drop edge `(u, v, w)` when `w > factor * min(scale(u), scale(v))`, `scale(x)` the
    /// median distance of x's k nearest: an edge long against either end's neighbourhood.
    /// `None`: no pruning.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prune_factor: Option<f32>,
    /// After the rule, cap and pruning: re-add union edges, shortest first (ties by ids),
    /// that join two components (Kruskal), so the roadmap has exactly the union graph's
    /// components.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reconnect: bool,
}

impl EdgeOptions {
    /// The measured default of `roadmap bake` (`docs/knn.md`, "Edge rules"): mutual k-NN,
    /// reconnected to the union graph's components. [`EdgeOptions::default`] is the thesis's
    /// union rule.
    pub fn recommended() -> EdgeOptions {
        EdgeOptions {
            rule: EdgeRule::Mutual,
            reconnect: true,
            ..EdgeOptions::default()
        }
    }

    /// The options as the bake's settings name them (`roadmap bake --edges --degree-cap
    /// --prune --no-reconnect`, the plugin's image-set manifest): reconnection is on, unless
    /// `no_reconnect`, whenever the rule, the cap or the pruning can drop a union edge.
    pub fn from_settings(
        rule: EdgeRule,
        degree_cap: Option<usize>,
        prune_factor: Option<f32>,
        no_reconnect: bool,
    ) -> EdgeOptions {
        EdgeOptions {
            rule,
            degree_cap,
            prune_factor,
            reconnect: !no_reconnect
                && (rule != EdgeRule::Union || degree_cap.is_some() || prune_factor.is_some()),
        }
    }

    /// A one-line description (`union`, `mutual, degree cap 20, prune 3x`).
    pub fn describe(&self) -> String {
        let mut s = match self.rule {
            EdgeRule::Union => "union".to_string(),
            EdgeRule::Mutual => "mutual".to_string(),
        };
        if let Some(c) = self.degree_cap {
            s.push_str(&format!(", degree cap {c}"));
        }
        if let Some(f) = self.prune_factor {
            s.push_str(&format!(", prune {f}x"));
        }
        if self.reconnect {
            s.push_str(", reconnected");
        }
        s
    }
}

/// The undirected edges `(u, v, distance)` with `u < v`, sorted by `(u, v)`, that `opts`
/// keeps from `lists`.
///
/// # Complexity
/// O(n k log(n k)) time, O(n k) space.
pub fn select_edges(lists: &KnnLists, opts: &EdgeOptions) -> Vec<(NodeId, NodeId, f32)> {
    let n = lists.len();
    // Directed pairs (min, max, d, from_min, from_max): merged by (min, max).
    let mut pairs: Vec<(NodeId, NodeId, f32, bool)> = Vec::with_capacity(n * lists.k());
    for i in 0..n {
        for (&j, &d) in lists.neighbors(i).iter().zip(lists.distances(i)) {
            if j as usize == i {
                continue;
            }
            let (u, v) = if (i as u32) < j {
                (i as u32, j)
            } else {
                (j, i as u32)
            };
            pairs.push((u, v, d.max(0.0), (i as u32) == u));
        }
    }
    pairs.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
    let mut edges: Vec<(NodeId, NodeId, f32)> = Vec::with_capacity(pairs.len());
    let mut union: Vec<(NodeId, NodeId, f32)> = Vec::new();
    let mut i = 0;
    while i < pairs.len() {
        let (u, v, d, _) = pairs[i];
        let mut from_u = false;
        let mut from_v = false;
        let mut j = i;
        while j < pairs.len() && pairs[j].0 == u && pairs[j].1 == v {
            if pairs[j].3 {
                from_u = true;
            } else {
                from_v = true;
            }
            j += 1;
        }
        let keep = match opts.rule {
            EdgeRule::Union => true,
            EdgeRule::Mutual => from_u && from_v,
        };
        if keep {
            edges.push((u, v, d));
        }
        if opts.reconnect {
            union.push((u, v, d));
        }
        i = j;
    }
    if let Some(f) = opts.prune_factor {
        let scale: Vec<f32> = (0..n)
            .map(|i| {
                let d = lists.distances(i);
                if d.is_empty() {
                    0.0
                } else {
                    d[(d.len() - 1) / 2]
                }
            })
            .collect();
        edges.retain(|&(u, v, w)| w <= f * scale[u as usize].min(scale[v as usize]));
    }
    if let Some(cap) = opts.degree_cap {
        let mut order: Vec<usize> = (0..edges.len()).collect();
        order.sort_by(|&a, &b| {
            let (ea, eb) = (edges[a], edges[b]);
            ea.2.total_cmp(&eb.2).then((ea.0, ea.1).cmp(&(eb.0, eb.1)))
        });
        let mut degree = vec![0usize; n];
        let mut kept = vec![false; edges.len()];
        for e in order {
            let (u, v, _) = edges[e];
            if degree[u as usize] < cap && degree[v as usize] < cap {
                degree[u as usize] += 1;
                degree[v as usize] += 1;
                kept[e] = true;
            }
        }
        let mut k = kept.iter();
        edges.retain(|_| *k.next().unwrap_or(&false));
    }
    if opts.reconnect {
        let mut dsu = Dsu::new(n);
        for &(u, v, _) in &edges {
            dsu.union(u as usize, v as usize);
        }
        union.sort_by(|a, b| a.2.total_cmp(&b.2).then((a.0, a.1).cmp(&(b.0, b.1))));
        let before = edges.len();
        for e in union {
            if dsu.union(e.0 as usize, e.1 as usize) {
                edges.push(e);
            }
        }
        if edges.len() > before {
            edges.sort_by_key(|e| (e.0, e.1));
        }
    }
    edges
}

/// Disjoint sets with path halving and union by size.
struct Dsu {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl Dsu {
    fn new(n: usize) -> Dsu {
        Dsu {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Joins the sets of `a` and `b`; whether they were apart.
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        if self.size[a] < self.size[b] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b] = a;
        self.size[a] += self.size[b];
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0..4 on a line at 0, 1, 2, 10 with k = 1: 3's nearest is 2, but 2's is 1.
    fn line() -> KnnLists {
        KnnLists::from_flat(4, 1, vec![1, 0, 1, 2], vec![1.0, 1.0, 1.0, 8.0])
    }

    #[test]
    fn union_and_mutual() {
        let l = line();
        let u = select_edges(&l, &EdgeOptions::default());
        assert_eq!(u, vec![(0, 1, 1.0), (1, 2, 1.0), (2, 3, 8.0)]);
        let m = select_edges(
            &l,
            &EdgeOptions {
                rule: EdgeRule::Mutual,
                ..Default::default()
            },
        );
        assert_eq!(m, vec![(0, 1, 1.0)]);
        let r = select_edges(
            &l,
            &EdgeOptions {
                rule: EdgeRule::Mutual,
                reconnect: true,
                ..Default::default()
            },
        );
        assert_eq!(r, u, "the union here is a tree: all of it comes back");
    }

    #[test]
    fn prune_and_cap() {
        let l = line();
        let p = select_edges(
            &l,
            &EdgeOptions {
                prune_factor: Some(2.0),
                ..Default::default()
            },
        );
        assert_eq!(p, vec![(0, 1, 1.0), (1, 2, 1.0)]);
        let c = select_edges(
            &l,
            &EdgeOptions {
                degree_cap: Some(1),
                ..Default::default()
            },
        );
        // Shortest first, ties by ids: (0,1) then (1,2) is refused (1 is full), (2,3) kept.
        assert_eq!(c, vec![(0, 1, 1.0), (2, 3, 8.0)]);
    }
}
