//! Gaussian random projection of pixels (thesis metric "RP L2") and the `f32` L2 metric on
//! projected vectors.

use std::ops::Range;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;
use rayon::prelude::*;
use thiserror::Error;

use crate::kernels::{Kernel, Metric, gemm, simd_f32};
use crate::matrix::{F32Rows, U8Rows};

/// Errors of random projection and of the `f32` metric.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ProjectionError {
    /// A projection with no input or no output dimensions.
    #[error(
        "a random projection needs input and output dimensions >= 1, got {input_dim} -> {output_dim}: pass a positive output dimension"
    )]
    ZeroDim {
        /// Requested input dimension.
        input_dim: usize,
        /// Requested output dimension.
        output_dim: usize,
    },
    /// The rows to project do not have the projection's input dimension.
    #[error(
        "the projection was made for rows of {expected} values but the images have {got}: build it with GaussianProjection::new({got}, ..)"
    )]
    DimMismatch {
        /// The projection's input dimension.
        expected: usize,
        /// The rows' dimension.
        got: usize,
    },
    /// A vector holds NaN or an infinity, which has no distance.
    #[error("row {row}, column {col} holds {value}; L2 needs finite values: fix or drop that row")]
    NonFinite {
        /// Row index.
        row: usize,
        /// Column index.
        col: usize,
        /// The offending value.
        value: f32,
    },
}

/// Rows per matrix-multiply block in [`GaussianProjection::project`].
const PROJECT_BLOCK: usize = 256;

/// A `input_dim x output_dim` matrix of independent N(0, 1/output_dim) entries.
///
/// Projecting `x -> x R` preserves squared L2 distances in expectation:
/// `E ||(x - y) R||^2 = ||x - y||^2`, and by the Johnson-Lindenstrauss lemma all pairwise
/// distances of n points stay within a factor `1 +- eps` with high probability once
/// `output_dim` is about `8 ln(n) / eps^2`. Pixels are scaled to `[0, 1]` first, so projected
/// distances approximate pixel L2 / 255.
///
/// The matrix is drawn row by row (input dimension outer, output inner) from
/// `ChaCha8Rng::seed_from_u64(seed)`, so it is the same for the same seed everywhere. The
/// product uses `matrixmultiply::sgemm`, which picks its kernel at run time: projected values
/// are byte-identical run to run on one machine, and may differ in the last bits between CPUs.
#[derive(Debug, Clone)]
pub struct GaussianProjection {
    input_dim: usize,
    output_dim: usize,
    matrix: Vec<f32>,
}

impl GaussianProjection {
    /// Draws the projection matrix.
    ///
    /// # Complexity
    /// O(input_dim * output_dim) time and space.
    pub fn new(input_dim: usize, output_dim: usize, seed: u64) -> Result<Self, ProjectionError> {
        if input_dim == 0 || output_dim == 0 {
            return Err(ProjectionError::ZeroDim {
                input_dim,
                output_dim,
            });
        }
        let normal = Normal::new(0.0f32, (1.0 / output_dim as f32).sqrt())
            .expect("standard deviation is finite and positive");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let matrix = (0..input_dim * output_dim)
            .map(|_| rng.sample(normal))
            .collect();
        Ok(GaussianProjection {
            input_dim,
            output_dim,
            matrix,
        })
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Output dimension.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// Entry (input `d`, output `m`).
    pub fn entry(&self, d: usize, m: usize) -> f32 {
        self.matrix[d * self.output_dim + m]
    }

    /// Projects every row (pixels / 255) to `output_dim` values.
    ///
    /// Rows are converted to `f32` in blocks of 256 (never the whole set at once) and
    /// multiplied in parallel.
    ///
    /// # Complexity
    /// O(n * input_dim * output_dim) time; O(n * output_dim) output plus
    /// O(threads * 256 * input_dim) scratch.
    pub fn project(&self, rows: &U8Rows) -> Result<F32Rows, ProjectionError> {
        if rows.dim() != self.input_dim {
            return Err(ProjectionError::DimMismatch {
                expected: self.input_dim,
                got: rows.dim(),
            });
        }
        let (d, m) = (self.input_dim, self.output_dim);
        let mut out = vec![0f32; rows.len() * m];
        out.par_chunks_mut(PROJECT_BLOCK * m)
            .enumerate()
            .for_each(|(blk, dst)| {
                let r0 = blk * PROJECT_BLOCK;
                let nr = dst.len() / m;
                let src = rows.rows(r0..r0 + nr);
                let a: Vec<f32> = src.iter().map(|&x| x as f32 * (1.0 / 255.0)).collect();
                gemm::matmul(nr, d, m, &a, &self.matrix, dst);
            });
        Ok(F32Rows::new(rows.len(), m, out))
    }
}

/// L2 distance between `f32` rows (projected vectors), bit-identical on every CPU.
///
/// Element `e` is summed into lane `e % 16` with fused multiply-adds in element order and the
/// 16 lanes are added by a fixed tree, on AVX-512, AVX2 and scalar paths alike; the distance
/// is the `f32` square root of that sum.
#[derive(Debug, Clone)]
pub struct F32L2<'a> {
    rows: &'a F32Rows,
    kernel: Kernel,
}

impl<'a> F32L2<'a> {
    /// The metric over `rows` with the fastest kernel this CPU supports.
    ///
    /// # Errors
    /// [`ProjectionError::NonFinite`] naming the first NaN or infinite value.
    ///
    /// # Complexity
    /// O(n d) time (the finiteness check), O(1) extra space.
    pub fn new(rows: &'a F32Rows) -> Result<F32L2<'a>, ProjectionError> {
        Self::with_kernel(rows, Kernel::detect())
    }

    /// The metric with a chosen kernel; one this CPU lacks falls back to [`Kernel::Scalar`].
    pub fn with_kernel(rows: &'a F32Rows, kernel: Kernel) -> Result<F32L2<'a>, ProjectionError> {
        if let Some(p) = rows.as_slice().iter().position(|x| !x.is_finite()) {
            let dim = rows.dim().max(1);
            return Err(ProjectionError::NonFinite {
                row: p / dim,
                col: p % dim,
                value: rows.as_slice()[p],
            });
        }
        let kernel = if kernel.is_supported() {
            kernel
        } else {
            Kernel::Scalar
        };
        Ok(F32L2 { rows, kernel })
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    fn quads(
        &self,
        nr: usize,
        nc: usize,
        row: impl Fn(usize) -> usize,
        col: impl Fn(usize) -> usize,
        out: &mut [f32],
    ) {
        for a in (0..nr).step_by(4) {
            let ri: [&[f32]; 4] = std::array::from_fn(|t| self.rows.row(row((a + t).min(nr - 1))));
            for b in (0..nc).step_by(4) {
                let cj: [&[f32]; 4] =
                    std::array::from_fn(|t| self.rows.row(col((b + t).min(nc - 1))));
                let q = simd_f32::quad(self.kernel, ri, cj);
                for t in 0..4.min(nr - a) {
                    for u in 0..4.min(nc - b) {
                        out[(a + t) * nc + b + u] = q[t * 4 + u].sqrt();
                    }
                }
            }
        }
    }
}

impl Metric for F32L2<'_> {
    fn len(&self) -> usize {
        self.rows.len()
    }

    fn distance(&self, i: usize, j: usize) -> f32 {
        simd_f32::pair(self.kernel, self.rows.row(i), self.rows.row(j)).sqrt()
    }

    fn block(&self, rows: Range<usize>, cols: Range<usize>, out: &mut [f32]) {
        assert_eq!(
            out.len(),
            rows.len() * cols.len(),
            "block output must hold rows x cols distances"
        );
        let (r0, c0) = (rows.start, cols.start);
        self.quads(rows.len(), cols.len(), |a| r0 + a, |b| c0 + b, out);
    }

    fn block_indexed(&self, rows: &[u32], cols: &[u32], out: &mut [f32]) {
        assert_eq!(
            out.len(),
            rows.len() * cols.len(),
            "block output must hold rows x cols distances"
        );
        self.quads(
            rows.len(),
            cols.len(),
            |a| rows[a] as usize,
            |b| cols[b] as usize,
            out,
        );
    }
}
