//! Parameters, results and errors of the manifold module.

use crate::graph::NodeId;
use std::time::Duration;
use thiserror::Error;

/// Above this many nodes (in the embedded component) [`Landmarks::Auto`] switches from
/// exact Isomap (n x n distances) to landmark Isomap.
pub const EXACT_LIMIT: usize = 10_000;

/// Landmarks chosen automatically above [`EXACT_LIMIT`] nodes.
pub const AUTO_LANDMARKS: usize = 1_000;

/// Exact or landmark Isomap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landmarks {
    /// Exact up to [`EXACT_LIMIT`] nodes, 1,000 random landmarks above.
    Auto,
    /// Always exact (all-pairs geodesics).
    Exact,
    /// Landmark Isomap with this many landmarks (drawn uniformly, seeded).
    Count(usize),
}

/// What to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsomapParams {
    /// Largest embedding dimension D: the embedding and the residual variances are computed
    /// for d = 1..=D.
    pub max_dims: usize,
    /// Exact or landmark mode.
    pub landmarks: Landmarks,
    /// Seed of the landmark draw (landmark mode only).
    pub seed: u64,
}

impl Default for IsomapParams {
    fn default() -> Self {
        IsomapParams {
            max_dims: 6,
            landmarks: Landmarks::Auto,
            seed: 0,
        }
    }
}

/// Wall-clock time per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Largest component and its subgraph.
    pub component: Duration,
    /// Shortest paths (all sources, or the landmarks).
    pub geodesics: Duration,
    /// Double centring and the partial eigensolve (and triangulation in landmark mode).
    pub eigensolve: Duration,
    /// Residual variances.
    pub residual: Duration,
    /// Products of the eigensolver's operator with a vector (passes over the distances; 0
    /// when the dense solver ran).
    pub operator_products: usize,
}

/// An Isomap embedding of a roadmap's largest component.
#[derive(Debug, Clone, PartialEq)]
pub struct Isomap {
    /// The embedded nodes (ids in the input graph, ascending): its largest component.
    pub nodes: Vec<NodeId>,
    /// Number of nodes of the input graph.
    pub total_nodes: usize,
    /// Number of connected components of the input graph.
    pub components: usize,
    /// The dimension D of [`Isomap::embedding`].
    pub dims: usize,
    /// Row-major `nodes.len() x dims` coordinates; the first d columns are the
    /// d-dimensional embedding.
    pub embedding: Vec<f64>,
    /// The D largest algebraic eigenvalues of the double-centred matrix, descending.
    pub eigenvalues: Vec<f64>,
    /// Residual variance `1 - r^2` for d = 1..=D (index 0 = d 1).
    pub residual_variance: Vec<f64>,
    /// The intrinsic dimension estimate ([`super::elbow`] of the residual variances).
    pub dof: usize,
    /// The landmarks (ids in the input graph, ascending), `None` in exact mode.
    pub landmarks: Option<Vec<NodeId>>,
    /// Time per stage.
    pub times: StageTimes,
}

impl Isomap {
    /// Coordinates of the `i`-th embedded node (`nodes[i]`).
    pub fn point(&self, i: usize) -> &[f64] {
        &self.embedding[i * self.dims..(i + 1) * self.dims]
    }

    /// Number of embedded nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether nothing was embedded (never true for a successful run).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// Why an embedding could not be computed.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ManifoldError {
    /// The largest component is too small to embed.
    #[error(
        "the largest connected component has {component} of {total} nodes; Isomap needs at least 3 connected nodes (bake a roadmap of more images)"
    )]
    TooFewNodes {
        /// Nodes in the largest component.
        component: usize,
        /// Nodes in the graph.
        total: usize,
    },
    /// `max_dims` out of range.
    #[error(
        "max dims {max_dims} is out of range: it must be 1..={limit} (the embedded component has {nodes} nodes; at most nodes - 1 dimensions)"
    )]
    MaxDims {
        /// The value asked for.
        max_dims: usize,
        /// The largest allowed value.
        limit: usize,
        /// Nodes in the embedded component.
        nodes: usize,
    },
    /// A landmark count out of range.
    #[error(
        "{landmarks} landmarks is out of range: landmark Isomap needs more landmarks than dimensions ({min}..={nodes} for {nodes} nodes and max dims {max_dims})"
    )]
    LandmarkCount {
        /// The value asked for.
        landmarks: usize,
        /// The smallest allowed value (max_dims + 1).
        min: usize,
        /// Nodes in the embedded component.
        nodes: usize,
        /// Max dims asked for.
        max_dims: usize,
    },
    /// The eigensolver did not converge.
    #[error(
        "the eigensolver converged on {converged} of {wanted} eigenpairs of a {n} x {n} matrix"
    )]
    Eigensolver {
        /// Converged pairs.
        converged: usize,
        /// Wanted pairs.
        wanted: usize,
        /// Matrix size.
        n: usize,
    },
}
