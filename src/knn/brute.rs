//! The brute-force oracle: every pair, sorted.

use super::error::{KnnError, check};
use super::lists::KnnLists;
use crate::kernels::Metric;

/// Brute-force k-NN: for each `i`, all `j != i` sorted by `(distance, j)` (distance by
/// `f32::total_cmp`), first `k`. Simple on purpose: the oracle the fast builders are
/// tested against. Uses only [`Metric::distance`].
///
/// # Errors
/// [`KnnError::Empty`], [`KnnError::ZeroK`], [`KnnError::KTooLarge`] (`k >= n`).
///
/// # Complexity
/// O(n^2 (d + log n)) time for d-dimensional items, O(n) scratch plus O(n k) output.
///
/// # Example
/// ```
/// use visual_roadmap::{knn, matrix::U8Rows, repr::PixelL2};
/// let rows = U8Rows::new(3, 1, vec![0, 10, 3]);
/// let lists = knn::brute_force(&PixelL2::new(&rows), 1).unwrap();
/// assert_eq!(lists.neighbors(0), &[2]);
/// ```
pub fn brute_force<M: Metric + ?Sized>(metric: &M, k: usize) -> Result<KnnLists, KnnError> {
    let n = metric.len();
    check(n, k)?;
    let mut neighbors = Vec::with_capacity(n * k);
    let mut distances = Vec::with_capacity(n * k);
    for i in 0..n {
        let mut all: Vec<(f32, u32)> = (0..n)
            .filter(|&j| j != i)
            .map(|j| (metric.distance(i, j), j as u32))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d, j) in &all[..k] {
            neighbors.push(j);
            distances.push(d);
        }
    }
    Ok(KnnLists::from_flat(n, k, neighbors, distances))
}
