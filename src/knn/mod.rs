//! k-nearest-neighbour search and the k-NN graph (thesis ch. 4 "Visual Roadmap" and
//! Algorithm "Constructing k-NN Graph", ch. 6).
//!
//! - [`brute_force`]: the oracle, every pair sorted.
//! - [`exact`]: blocked, symmetric, parallel; the same lists as [`brute_force`].
//! - [`approximate`]: candidates from exact search in a cheap coarse space (a random
//!   projection), then exact re-ranking under the full metric;
//!   [`approximate_to_recall`] holds it to a recall target checked on sampled nodes.
//!
//! Every builder orders neighbours by `(distance, index)` (distance by `f32::total_cmp`), so
//! ties, duplicates and results are deterministic.

mod approx;
mod brute;
mod edges;
mod error;
mod exact;
mod lists;
pub mod pose_index;
mod target;
mod topk;

pub use approx::{ApproxParams, approximate};
pub use brute::brute_force;
pub use edges::{EdgeOptions, EdgeRule, select_edges};
pub use error::KnnError;
pub use exact::{exact, exact_progress_total};
pub use lists::{KnnLists, Recall, recall};
pub use target::{
    DEFAULT_RECALL_SAMPLE, DEFAULT_TARGET_RECALL, RecallTarget, SampledRecall,
    approximate_to_recall, exact_neighbors_of, wilson_lower_bound, wilson_lower_bound_95,
};
