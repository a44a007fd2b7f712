//! Errors of the k-NN builders.

use thiserror::Error;

use crate::repr::projection::ProjectionError;

/// Why a k-NN graph cannot be built.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum KnnError {
    /// There are no items.
    #[error("the image set is empty: a k-NN graph needs at least 2 images")]
    Empty,
    /// `k` is 0.
    #[error("k = 0 gives a graph without edges: use k >= 1 (the thesis uses k = 10)")]
    ZeroK,
    /// Fewer than `k + 1` items.
    #[error("k = {k} needs at least {} images, the set has {n}: lower -k or add images", k + 1)]
    KTooLarge {
        /// Requested neighbours per item.
        k: usize,
        /// Items available.
        n: usize,
    },
    /// The coarse vectors of the approximate builder do not match the items.
    #[error(
        "the coarse (projected) vectors have {coarse} rows but the metric has {n} items: project the same images"
    )]
    CoarseMismatch {
        /// Coarse rows.
        coarse: usize,
        /// Metric items.
        n: usize,
    },
    /// The coarse vectors hold a non-finite value.
    #[error("coarse vectors: {0}")]
    Coarse(#[from] ProjectionError),
    /// An approximate-search parameter is out of range.
    #[error("approximate k-NN parameter {name} = {value} is invalid: {fix}")]
    BadParam {
        /// Parameter name.
        name: &'static str,
        /// Given value.
        value: usize,
        /// How to fix it.
        fix: &'static str,
    },
    /// The recall target of the approximate builder is not in `(0, 1)`.
    #[error(
        "recall target {value} is invalid: give a value between 0 and 1 (exclusive), e.g. 0.995"
    )]
    BadRecallTarget {
        /// Given value.
        value: f64,
    },
}

/// Checks `n` items can have `k` neighbours each.
pub(crate) fn check(n: usize, k: usize) -> Result<(), KnnError> {
    if n == 0 {
        return Err(KnnError::Empty);
    }
    if k == 0 {
        return Err(KnnError::ZeroK);
    }
    if k >= n {
        return Err(KnnError::KTooLarge { k, n });
    }
    Ok(())
}
