//! The Isomap pipeline: largest component, geodesics, classical (or landmark) MDS,
//! residual variances and the dimension estimate.

use super::geodesic::{self, DistanceMatrix};
use super::mds;
use super::residual;
use super::types::{
    AUTO_LANDMARKS, EXACT_LIMIT, Isomap, IsomapParams, Landmarks, ManifoldError, StageTimes,
};
use crate::graph::{Graph, NodeId};
use crate::roadmap::Roadmap;
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// Isomap of a baked roadmap's graph: geodesics in the roadmap's own edge weights.
///
/// # Errors
/// As [`isomap`].
pub fn isomap_roadmap(roadmap: &Roadmap, params: &IsomapParams) -> Result<Isomap, ManifoldError> {
    isomap(roadmap.graph(), params)
}

/// Isomap of the largest connected component of `graph` (ties: the one with the smallest
/// node id): embedding in `params.max_dims` dimensions, residual variances for each d and
/// the elbow estimate. Exact below [`EXACT_LIMIT`] nodes with [`Landmarks::Auto`],
/// landmark Isomap above.
///
/// # Errors
/// [`ManifoldError::TooFewNodes`] (a component of fewer than 3 nodes),
/// [`ManifoldError::MaxDims`] (0, or not below the component's size),
/// [`ManifoldError::LandmarkCount`], [`ManifoldError::Eigensolver`].
pub fn isomap(graph: &Graph, params: &IsomapParams) -> Result<Isomap, ManifoldError> {
    let mut times = StageTimes::default();
    let t = Instant::now();
    let total = graph.node_count();
    let comps = graph.components(None);
    let nodes: Vec<NodeId> = (0..total as NodeId)
        .filter(|&u| comps.label[u as usize] == 0)
        .collect();
    let nc = nodes.len();
    if nc < 3 {
        return Err(ManifoldError::TooFewNodes {
            component: nc,
            total,
        });
    }
    let dims = params.max_dims;
    if dims == 0 || dims >= nc {
        return Err(ManifoldError::MaxDims {
            max_dims: dims,
            limit: nc - 1,
            nodes: nc,
        });
    }
    let sub = if nc == total {
        graph.clone()
    } else {
        let mut index = vec![u32::MAX; total];
        for (i, &u) in nodes.iter().enumerate() {
            index[u as usize] = i as u32;
        }
        let edges: Vec<(NodeId, NodeId, f32)> = graph
            .edges()
            .filter(|&(u, _, _)| index[u as usize] != u32::MAX)
            .map(|(u, v, w)| (index[u as usize], index[v as usize], w))
            .collect();
        Graph::from_edges(nc, &edges).expect("a subgraph of a valid graph is valid")
    };
    times.component = t.elapsed();

    let landmark_count = match params.landmarks {
        Landmarks::Exact => None,
        Landmarks::Auto if nc <= EXACT_LIMIT => None,
        Landmarks::Auto => Some(AUTO_LANDMARKS.min(nc)),
        Landmarks::Count(m) => {
            if m <= dims || m > nc {
                return Err(ManifoldError::LandmarkCount {
                    landmarks: m,
                    min: dims + 1,
                    nodes: nc,
                    max_dims: dims,
                });
            }
            Some(m)
        }
    };

    let (embedding, eigenvalues, residual_variance, landmarks) = match landmark_count {
        None => {
            let t = Instant::now();
            let d = geodesic::all_pairs(&sub);
            times.geodesics = t.elapsed();
            let t = Instant::now();
            let eig = mds::top_eigenpairs(&d, dims)?;
            let y = mds::coordinates(&eig, dims);
            times.eigensolve = t.elapsed();
            times.operator_products = eig.products;
            let t = Instant::now();
            let rv = residual::exact(&d, &y, dims);
            times.residual = t.elapsed();
            (y, eig.values, rv, None)
        }
        Some(m) => {
            let t = Instant::now();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed);
            // Landmarks drawn uniformly without replacement: a sample of the nodes, so the
            // landmark MDS sees the set's own distribution (max-min landmarks lie on the
            // rim and tilt the first axes: rv(1) of the office 0.58 against 0.45 exact) and
            // the landmark x all pairs are an unbiased sample of all pairs.
            let lm = sample_nodes(nc, m, &mut rng);
            let to_nodes = geodesic::from_sources(&sub, &lm);
            times.geodesics = t.elapsed();
            let t = Instant::now();
            let mut ld = DistanceMatrix {
                rows: m,
                cols: m,
                data: vec![0.0; m * m],
            };
            for a in 0..m {
                for b in 0..m {
                    let v = to_nodes
                        .get(a, lm[b] as usize)
                        .min(to_nodes.get(b, lm[a] as usize));
                    ld.data[a * m + b] = v;
                }
            }
            let eig = mds::top_eigenpairs(&ld, dims)?;
            let y = mds::triangulate(&eig, &ld, &to_nodes, dims);
            times.eigensolve = t.elapsed();
            times.operator_products = eig.products;
            let t = Instant::now();
            let lm_idx: Vec<usize> = lm.iter().map(|&u| u as usize).collect();
            let rv = residual::landmark(&to_nodes, &lm_idx, &y, dims);
            times.residual = t.elapsed();
            let original = lm.iter().map(|&u| nodes[u as usize]).collect();
            (y, eig.values, rv, Some(original))
        }
    };
    let dof = residual::elbow(&residual_variance);
    Ok(Isomap {
        nodes,
        total_nodes: total,
        components: comps.count(),
        dims,
        embedding,
        eigenvalues,
        residual_variance,
        dof,
        landmarks,
        times,
    })
}

/// `count` distinct nodes of `0..n` (all of them when `count >= n`), drawn from `rng`
/// (a partial Fisher-Yates shuffle), ascending.
fn sample_nodes(n: usize, count: usize, rng: &mut impl Rng) -> Vec<NodeId> {
    let mut all: Vec<NodeId> = (0..n as NodeId).collect();
    let count = count.min(n);
    for i in 0..count {
        let j = rng.random_range(i..n);
        all.swap(i, j);
    }
    all.truncate(count);
    all.sort_unstable();
    all
}
