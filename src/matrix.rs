//! Dense row-major matrices of feature vectors: one row per node (image / configuration).
//!
//! Pixels are kept as `u8` (a 20,000-image 100x100 RGB set is 600 MB, not 4.8 GB as `f64`);
//! derived representations (random projections) as `f32`.

/// `n` rows of `dim` bytes each, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct U8Rows {
    n: usize,
    dim: usize,
    data: Vec<u8>,
}

/// `n` rows of `dim` `f32`s each, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct F32Rows {
    n: usize,
    dim: usize,
    data: Vec<f32>,
}

macro_rules! rows_impl {
    ($t:ident, $e:ty) => {
        impl $t {
            /// Wraps `data` (length `n * dim`) as `n` rows of `dim`.
            ///
            /// # Panics
            /// If `data.len() != n * dim` (a programming error, not a user-data one).
            pub fn new(n: usize, dim: usize, data: Vec<$e>) -> Self {
                assert_eq!(data.len(), n * dim, "matrix data length must be n * dim");
                Self { n, dim, data }
            }
            /// Number of rows.
            #[inline]
            pub fn len(&self) -> usize {
                self.n
            }
            /// Whether there are no rows.
            pub fn is_empty(&self) -> bool {
                self.n == 0
            }
            /// Length of each row.
            #[inline]
            pub fn dim(&self) -> usize {
                self.dim
            }
            /// Row `i`.
            #[inline]
            pub fn row(&self, i: usize) -> &[$e] {
                &self.data[i * self.dim..(i + 1) * self.dim]
            }
            /// All rows, flat.
            pub fn as_slice(&self) -> &[$e] {
                &self.data
            }
            /// Rows `range`, flat.
            pub fn rows(&self, range: std::ops::Range<usize>) -> &[$e] {
                &self.data[range.start * self.dim..range.end * self.dim]
            }
            /// The flat data.
            pub fn into_vec(self) -> Vec<$e> {
                self.data
            }
        }
    };
}
rows_impl!(U8Rows, u8);
rows_impl!(F32Rows, f32);
