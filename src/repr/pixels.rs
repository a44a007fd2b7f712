//! Raw-pixel L2 distance (thesis metric "Img L2"): exact integer squared L2 on `u8` rows.

use std::ops::Range;

use crate::kernels::simd_u8::{self, Idx, Prepared};
use crate::kernels::{Kernel, Metric};
use crate::matrix::U8Rows;

/// L2 distance between flattened `u8` images.
///
/// The squared distance is computed exactly in integers (`u64`), then returned as
/// `(sq as f64).sqrt() as f32`, so every kernel, tiling and CPU gives the same value for the
/// same pair: duplicates are exactly 0 and ties are exact, and graphs are identical
/// everywhere.
///
/// [`Metric::block`] runs the SIMD tiles ([`Kernel`]: AVX-512 VNNI `vpdpbusd`, AVX-512BW or
/// AVX2 `vpmaddwd`, scalar), using `||a||^2 + ||b||^2 - 2 a.b` with precomputed row norms.
///
/// # Example
/// ```
/// use visual_roadmap::{kernels::Metric, matrix::U8Rows, repr::PixelL2};
/// let rows = U8Rows::new(2, 3, vec![0, 0, 0, 3, 4, 0]);
/// assert_eq!(PixelL2::new(&rows).distance(0, 1), 5.0);
/// ```
#[derive(Debug, Clone)]
pub struct PixelL2<'a> {
    rows: &'a U8Rows,
    norms: Vec<u64>,
    sums: Vec<u64>,
    kernel: Kernel,
}

impl<'a> PixelL2<'a> {
    /// The metric over `rows`, with the fastest kernel this CPU supports.
    ///
    /// # Complexity
    /// O(n d) time (row norms), O(n) extra space.
    pub fn new(rows: &'a U8Rows) -> PixelL2<'a> {
        Self::with_kernel(rows, Kernel::detect())
    }

    /// The metric with a chosen kernel (tests and benchmarks compare them); a kernel this
    /// CPU lacks falls back to [`Kernel::Scalar`].
    pub fn with_kernel(rows: &'a U8Rows, kernel: Kernel) -> PixelL2<'a> {
        let (norms, sums) = simd_u8::norms_and_sums(rows);
        let kernel = if kernel.is_supported() {
            kernel
        } else {
            Kernel::Scalar
        };
        PixelL2 {
            rows,
            norms,
            sums,
            kernel,
        }
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The exact squared distance between rows `i` and `j` (scalar reference).
    pub fn squared(&self, i: usize, j: usize) -> u64 {
        simd_u8::sq_l2_scalar(self.rows.row(i), self.rows.row(j))
    }

    fn prepared(&self) -> Prepared<'_> {
        Prepared {
            data: self.rows,
            norms: &self.norms,
            sums: &self.sums,
        }
    }
}

impl Metric for PixelL2<'_> {
    fn len(&self) -> usize {
        self.rows.len()
    }

    fn distance(&self, i: usize, j: usize) -> f32 {
        (self.squared(i, j) as f64).sqrt() as f32
    }

    fn block(&self, rows: Range<usize>, cols: Range<usize>, out: &mut [f32]) {
        simd_u8::block_dist(
            self.kernel,
            &self.prepared(),
            Idx::range(rows),
            Idx::range(cols),
            out,
        );
    }

    fn block_indexed(&self, rows: &[u32], cols: &[u32], out: &mut [f32]) {
        simd_u8::block_dist(
            self.kernel,
            &self.prepared(),
            Idx::List(rows),
            Idx::List(cols),
            out,
        );
    }
}
