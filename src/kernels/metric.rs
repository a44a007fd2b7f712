//! The [`Metric`] trait: what a k-NN builder needs from a representation.

use std::ops::Range;

/// A distance between the `len()` items (nodes) of a representation.
///
/// Builders call [`Metric::block`] on tiles of rows x columns; implementations make it fast
/// (blocked, SIMD). Every method must return exactly the same value for the same pair
/// however it is called (`block` vs `distance`, any tiling, any thread), so graphs are
/// deterministic and testable against brute force.
pub trait Metric: Sync {
    /// Number of items.
    fn len(&self) -> usize;

    /// Whether there are no items.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Distance between items `i` and `j`: finite, >= 0, symmetric, 0 when `i == j`.
    fn distance(&self, i: usize, j: usize) -> f32;

    /// Distances between every row in `rows` and every column in `cols`, written row-major
    /// into `out` (`out.len() == rows.len() * cols.len()`).
    fn block(&self, rows: Range<usize>, cols: Range<usize>, out: &mut [f32]) {
        let w = cols.len();
        for (a, i) in rows.enumerate() {
            for (b, j) in cols.clone().enumerate() {
                out[a * w + b] = self.distance(i, j);
            }
        }
    }

    /// Distances between every item in `rows` and every item in `cols` (index lists, not
    /// ranges), written row-major into `out` (`out.len() == rows.len() * cols.len()`).
    /// The approximate builder re-ranks candidate sets with it.
    fn block_indexed(&self, rows: &[u32], cols: &[u32], out: &mut [f32]) {
        let w = cols.len();
        for (a, &i) in rows.iter().enumerate() {
            for (b, &j) in cols.iter().enumerate() {
                out[a * w + b] = self.distance(i as usize, j as usize);
            }
        }
    }
}
