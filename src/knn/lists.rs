//! k-NN lists (each item's k nearest, nearest first), the union graph and recall.

use crate::graph::{Graph, NodeId};

use super::topk::{TopK, unkey};

/// For each of `n` items, its `k` nearest other items, ordered by `(distance, index)`.
#[derive(Debug, Clone, PartialEq)]
pub struct KnnLists {
    n: usize,
    k: usize,
    neighbors: Vec<u32>,
    distances: Vec<f32>,
}

impl KnnLists {
    /// Wraps flat lists (`n * k` each, row `i` at `i*k..(i+1)*k`).
    ///
    /// # Panics
    /// If the lengths are not `n * k` (a programming error).
    pub fn from_flat(n: usize, k: usize, neighbors: Vec<u32>, distances: Vec<f32>) -> KnnLists {
        assert_eq!(neighbors.len(), n * k, "neighbors must hold n * k ids");
        assert_eq!(distances.len(), n * k, "distances must hold n * k values");
        KnnLists {
            n,
            k,
            neighbors,
            distances,
        }
    }

    /// Sorts each row of `top` (which must be full) into lists.
    pub(crate) fn from_topk(n: usize, k: usize, top: &TopK) -> KnnLists {
        let mut neighbors = Vec::with_capacity(n * k);
        let mut distances = Vec::with_capacity(n * k);
        let mut row = Vec::with_capacity(k);
        for i in 0..n {
            row.clear();
            row.extend_from_slice(top.row(i));
            row.sort_unstable();
            debug_assert_eq!(row.len(), k);
            for &key in &row {
                let (d, j) = unkey(key);
                neighbors.push(j);
                distances.push(d);
            }
        }
        KnnLists {
            n,
            k,
            neighbors,
            distances,
        }
    }

    /// Neighbours per item.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no items.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Item `i`'s neighbours, nearest first.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[i * self.k..(i + 1) * self.k]
    }

    /// Distances to item `i`'s neighbours, ascending.
    pub fn distances(&self, i: usize) -> &[f32] {
        &self.distances[i * self.k..(i + 1) * self.k]
    }

    /// All neighbour ids, flat (`n * k`).
    pub fn neighbors_flat(&self) -> &[u32] {
        &self.neighbors
    }

    /// The k-NN graph of the thesis: edge `i -- j` iff `j` is in `knn(i)` or `i` is in
    /// `knn(j)`, weighted by the distance.
    ///
    /// # Complexity
    /// O(n k log(n k)) time, O(n k) space.
    pub fn to_graph(&self) -> Graph {
        let mut edges: Vec<(NodeId, NodeId, f32)> = Vec::with_capacity(self.n * self.k);
        for i in 0..self.n {
            for (&j, &d) in self.neighbors(i).iter().zip(self.distances(i)) {
                if (j as usize) != i {
                    edges.push((i as NodeId, j, d.max(0.0)));
                }
            }
        }
        Graph::from_edges(self.n, &edges).expect("k-NN ids are in range, distances finite and >= 0")
    }
}

/// How many exact neighbours an approximate graph found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recall {
    /// Mean over items of `|approx(i) ∩ exact(i)| / k` (recall@k).
    pub mean: f64,
    /// The lowest per-item recall.
    pub worst: f64,
    /// An item with the lowest recall (the smallest index among them).
    pub worst_item: usize,
}

/// Recall@k of `approx` against `exact` (same n and k): the fraction of each item's exact
/// neighbour ids that the approximate list holds, averaged, and the worst item.
///
/// # Panics
/// If the two lists differ in `n` or `k` (a programming error).
///
/// # Complexity
/// O(n k log k) time, O(k) space.
pub fn recall(approx: &KnnLists, exact: &KnnLists) -> Recall {
    assert_eq!(
        (approx.len(), approx.k()),
        (exact.len(), exact.k()),
        "recall needs lists of equal n and k"
    );
    let k = exact.k();
    let mut sum = 0.0;
    let mut worst = (f64::INFINITY, 0usize);
    let mut truth: Vec<u32> = Vec::with_capacity(k);
    for i in 0..exact.len() {
        truth.clear();
        truth.extend_from_slice(exact.neighbors(i));
        truth.sort_unstable();
        let hits = approx
            .neighbors(i)
            .iter()
            .filter(|j| truth.binary_search(j).is_ok())
            .count();
        let r = hits as f64 / k as f64;
        sum += r;
        if r < worst.0 {
            worst = (r, i);
        }
    }
    let n = exact.len();
    if n == 0 {
        return Recall {
            mean: 1.0,
            worst: 1.0,
            worst_item: 0,
        };
    }
    Recall {
        mean: sum / n as f64,
        worst: worst.0,
        worst_item: worst.1,
    }
}
