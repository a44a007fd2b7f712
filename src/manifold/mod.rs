//! Manifold learning on a baked roadmap: Isomap embeddings and the intrinsic dimension of
//! the images (thesis ch. 1 "Manifold Learning", ch. 3 "VCS Discovery through Manifold
//! Learning").
//!
//! The roadmap's own k-NN graph is the neighbourhood graph of Isomap (Tenenbaum, de Silva
//! and Langford 2000): geodesic distances are shortest paths in the roadmap's edge weights
//! (whatever metric it was baked with), classical MDS embeds them, and the **residual
//! variance** `1 - r^2` per dimension (r: Pearson correlation of geodesic against embedded
//! distances) shows how many dimensions the images need ([`elbow`] names the rule).
//!
//! ```text
//! roadmap graph ──► largest component ──► geodesics ──► classical MDS ──► embedding
//!                                  (pruned Dijkstra per    (faer partial       │
//!                                   source, in rounds;     eigensolver)        ▼
//!                                   landmarks above                  residual variance, dof
//!                                   10,000 nodes)
//! ```
//!
//! - [`geodesic`]: all-pairs geodesics (a Dijkstra per source, in rounds, each pruned by
//!   the rows finished in the rounds before), landmark geodesics with a seeded uniform
//!   landmark draw.
//! - [`mds`]: classical MDS of squared distances (largest *algebraic* eigenpairs of the
//!   double-centred matrix, matrix-free) and landmark MDS triangulation.
//! - [`residual`]: residual variance per dimension and the elbow rule.
//! - [`isomap`]: the pipeline on a graph or a roadmap ([`isomap::isomap`]).
//!
//! Exact Isomap keeps an n x n `f32` distance matrix (400 MB at 10,000 nodes); above
//! [`EXACT_LIMIT`] nodes (or on request) landmark Isomap (de Silva and Tenenbaum 2003) keeps
//! m x n.

pub mod geodesic;
pub mod isomap;
mod kernel;
pub mod mds;
pub mod residual;
mod types;

pub use isomap::{isomap, isomap_roadmap};
pub use residual::{ELBOW_FLOOR, ELBOW_TOLERANCE, elbow};
pub use types::{EXACT_LIMIT, Isomap, IsomapParams, Landmarks, ManifoldError, StageTimes};
