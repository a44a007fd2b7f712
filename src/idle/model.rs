//! The shared, read-only idle model built once per roadmap: category sequence, dwell
//! distributions, target pools with their shortest-path trees, and the poses.

use super::config::{BehaviourConfig, Dwell, SequenceModel};
use super::markov::{cumulative, learn_transitions, stationary};
use super::paths::{MAX_DEGREE, PathTrees};
use super::{IdleError, MAX_POSE_PARAMS};
use crate::graph::{Graph, NodeId};
use crate::imageset::pose::{PoseParam, nearest_pose, wrap, wrapped_distance};
use crate::knn::pose_index::PoseIndex;
use crate::semantics::Labels;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// A dwell distribution ready to sample: log-normal `exp(mu + sigma z)` clamped.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DwellDist {
    pub mu: f64,
    pub sigma: f64,
    pub min: f64,
    pub max: f64,
    /// Mean of the clamped distribution, seconds.
    pub mean: f64,
}

impl DwellDist {
    fn new(d: &Dwell) -> DwellDist {
        let s2 = (1.0 + d.cv * d.cv).ln();
        let (mu, sigma) = (d.mean_secs.ln() - s2 / 2.0, s2.sqrt());
        // Mean of the clamped log-normal by trapezoid quadrature over z in [-9, 9].
        let steps = 6000;
        let h = 18.0 / steps as f64;
        let mut mean = 0.0;
        for i in 0..=steps {
            let z = -9.0 + i as f64 * h;
            let w = if i == 0 || i == steps { 0.5 } else { 1.0 };
            let phi = (-z * z / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
            mean += w * h * phi * (mu + sigma * z).exp().clamp(d.min_secs, d.max_secs);
        }
        DwellDist {
            mu,
            sigma,
            min: d.min_secs,
            max: d.max_secs,
            mean,
        }
    }

    #[inline]
    pub fn sample(&self, z: f64) -> f64 {
        (self.mu + self.sigma * z).exp().clamp(self.min, self.max)
    }
}

pub(crate) struct Inner {
    pub graph: Graph,
    pub params: Vec<PoseParam>,
    /// n x p poses, wrapping angles wrapped to [-half turn, half turn) (limited ones as baked).
    pub poses: Option<Vec<f64>>,
    /// The k-d index over `poses` for look-at targets ([`IdleModel::nearest_node`]); `None`
    /// without poses or where the index does not serve (more columns than its tree holds:
    /// then the scan).
    pub index: Option<PoseIndex>,
    pub p: usize,
    pub node_cat: Vec<u16>,
    pub categories: Vec<String>,
    pub first_cdf: Vec<f64>,
    pub next_cdf: Vec<Vec<f64>>,
    pub dwell: Vec<DwellDist>,
    pub pair_scale: Vec<f64>,
    /// Trees of category c are `pool_start[c]..pool_start[c + 1]`.
    pub pool_start: Vec<usize>,
    pub trees: PathTrees,
    pub target_shares: Vec<f64>,
    pub fingerprint: u64,
    pub config: BehaviourConfig,
    pub ignored: Vec<String>,
}

/// The read-only idle model of one roadmap, shared by all its avatars.
///
/// Cloning is cheap (an `Arc`); the model is `Send + Sync`, so one instance serves every
/// avatar on every thread. Build it once per roadmap (hot reload: build a new one and call
/// [`super::IdleCursor::rebind`], or just pass it to `advance`, which rebinds itself).
#[derive(Clone)]
pub struct IdleModel {
    pub(crate) inner: Arc<Inner>,
}

impl std::fmt::Debug for IdleModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IdleModel")
            .field("nodes", &self.inner.graph.node_count())
            .field("categories", &self.inner.categories)
            .field("trees", &self.inner.trees.len())
            .field("fingerprint", &self.inner.fingerprint)
            .finish()
    }
}

struct Fnv(u64);
impl Fnv {
    fn eat(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
}

impl IdleModel {
    /// Builds the model of one roadmap.
    ///
    /// # Arguments
    /// * `graph` - the roadmap's k-NN graph (n nodes).
    /// * `pose_params` - the pose columns (may be empty when `poses` is `None`).
    /// * `poses` - n x p row-major pose values, `p = pose_params.len()` (at most
    ///   [`MAX_POSE_PARAMS`]), or `None` for flip-book-only sets.
    /// * `labels` - one label per node.
    /// * `config` - the behaviour; validated here.
    ///
    /// # Complexity
    /// O(R (n + m) log n) time for the R = categories x `pool_per_category` path trees
    /// (parallel), 2 R n bytes for them.
    pub fn new(
        graph: &Graph,
        pose_params: &[PoseParam],
        poses: Option<&[f64]>,
        labels: &Labels,
        config: &BehaviourConfig,
    ) -> Result<IdleModel, IdleError> {
        config.validate()?;
        let n = graph.node_count();
        if n == 0 {
            return Err(IdleError::EmptyRoadmap);
        }
        if labels.len() != n {
            return Err(IdleError::LabelCount {
                labels: labels.len(),
                nodes: n,
            });
        }
        labels.validate().map_err(IdleError::Labels)?;
        let (_, max_deg) = graph.degree_range();
        if max_deg > MAX_DEGREE {
            return Err(IdleError::DegreeTooLarge {
                degree: max_deg,
                max: MAX_DEGREE,
            });
        }
        let p = if poses.is_some() {
            pose_params.len()
        } else {
            0
        };
        let pose_params = if poses.is_some() { pose_params } else { &[] };
        let poses = match poses {
            None => None,
            Some(v) => {
                if p > MAX_POSE_PARAMS {
                    return Err(IdleError::TooManyPoseParams {
                        count: p,
                        max: MAX_POSE_PARAMS,
                    });
                }
                if p == 0 || v.len() != n * p {
                    return Err(IdleError::PoseCount {
                        values: v.len(),
                        nodes: n,
                        params: p,
                    });
                }
                let mut w = v.to_vec();
                for (i, x) in w.iter_mut().enumerate() {
                    if !x.is_finite() {
                        return Err(IdleError::BadPose {
                            node: i / p,
                            param: pose_params[i % p].name.clone(),
                            value: *x,
                        });
                    }
                    // A wrapping column into [-half turn, half turn); a limited one as it is
                    // (its range may straddle +-180 degrees, e.g. 0..270).
                    let prm = &pose_params[i % p];
                    if prm.wraps {
                        *x = wrap(prm.kind, *x);
                    }
                }
                Some(w)
            }
        };
        let categories = labels.categories().to_vec();
        let nc = categories.len();
        let index_of = |field: &str, name: &str| {
            categories
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| IdleError::UnknownCategory {
                    field: field.to_string(),
                    name: name.to_string(),
                    known: categories.join(", "),
                })
        };

        // Target pools.
        let t = &config.targets;
        let mut roots = Vec::new();
        let mut pool_start = vec![0usize];
        for c in 0..nc {
            let mut eligible = labels.nodes_in(c, t.min_confidence);
            if eligible.is_empty() {
                eligible = labels.nodes_in(c, 0.0);
            }
            let mut rng = ChaCha8Rng::seed_from_u64(
                t.pool_seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let take = t.pool_per_category.min(eligible.len());
            let mut pick: Vec<u32> = rand::seq::index::sample(&mut rng, eligible.len(), take)
                .iter()
                .map(|i| eligible[i])
                .collect();
            pick.sort_unstable();
            roots.extend(pick);
            pool_start.push(roots.len());
        }
        let has_pool: Vec<bool> = (0..nc).map(|c| pool_start[c + 1] > pool_start[c]).collect();

        // Dwell distributions.
        let mut ignored = Vec::new();
        for name in config.dwell.keys() {
            if !categories.contains(name) {
                ignored.push(format!("dwell[{name:?}]"));
            }
        }
        let dwell: Vec<DwellDist> = categories
            .iter()
            .map(|c| DwellDist::new(config.dwell.get(c).unwrap_or(&config.default_dwell)))
            .collect();

        // Category sequence.
        let (first, rows, target_shares) = match &config.sequence {
            SequenceModel::Probabilities { weights } => {
                let mut w = if weights.is_empty() {
                    labels.probabilities()
                } else {
                    let mut w = vec![0.0; nc];
                    for (name, &x) in weights {
                        w[index_of("sequence.weights", name)?] = x;
                    }
                    w
                };
                for c in 0..nc {
                    if !has_pool[c] {
                        w[c] = 0.0;
                    }
                }
                let total: f64 = w.iter().sum();
                if total <= 0.0 {
                    return Err(IdleError::NoTargets);
                }
                let shares: Vec<f64> = w.iter().map(|x| x / total).collect();
                // Visit probabilities q(s) ~ share(s) / mean dwell(s): dwell-time shares = share.
                let q: Vec<f64> = shares.iter().zip(&dwell).map(|(s, d)| s / d.mean).collect();
                let cdf = cumulative(&q);
                (cdf.clone(), vec![cdf; nc], shares)
            }
            SequenceModel::Markov { .. } | SequenceModel::Observed { .. } => {
                let mut m = vec![vec![0.0; nc]; nc];
                match &config.sequence {
                    SequenceModel::Markov { transitions } => {
                        for (from, row) in transitions {
                            let a = index_of("sequence.transitions", from)?;
                            for (to, &x) in row {
                                m[a][index_of(&format!("sequence.transitions[{from:?}]"), to)?] = x;
                            }
                        }
                    }
                    SequenceModel::Observed {
                        sequence,
                        smoothing,
                    } => {
                        let idx: Vec<usize> = sequence
                            .iter()
                            .enumerate()
                            .map(|(i, s)| index_of(&format!("sequence.sequence[{i}]"), s))
                            .collect::<Result<_, _>>()?;
                        m = learn_transitions(nc, &idx, *smoothing);
                    }
                    SequenceModel::Probabilities { .. } => unreachable!("matched above"),
                }
                for row in m.iter_mut() {
                    for (c, x) in row.iter_mut().enumerate() {
                        if !has_pool[c] {
                            *x = 0.0;
                        }
                    }
                    let s: f64 = row.iter().sum();
                    if s > 0.0 {
                        row.iter_mut().for_each(|x| *x /= s);
                    }
                }
                // Every state the chain can enter needs a way out.
                for a in 0..nc {
                    for b in 0..nc {
                        if m[a][b] > 0.0 && m[b].iter().sum::<f64>() <= 0.0 {
                            return Err(IdleError::DeadEndCategory {
                                category: categories[b].clone(),
                            });
                        }
                    }
                }
                let live: Vec<f64> = m
                    .iter()
                    .map(|r| {
                        if r.iter().sum::<f64>() > 0.0 {
                            1.0
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let live_total: f64 = live.iter().sum();
                if live_total <= 0.0 {
                    return Err(IdleError::NoTargets);
                }
                let start: Vec<f64> = live.iter().map(|x| x / live_total).collect();
                let mu = stationary(&m, &start);
                let time: Vec<f64> = mu.iter().zip(&dwell).map(|(u, d)| u * d.mean).collect();
                let tt: f64 = time.iter().sum();
                let shares = time.iter().map(|x| x / tt).collect();
                let rows = m.iter().map(|r| cumulative(r)).collect();
                (cumulative(&mu), rows, shares)
            }
        };

        let mut pair_scale = vec![1.0; nc * nc];
        for (i, ps) in config.pair_speed.iter().enumerate() {
            let a = index_of(&format!("pair_speed[{i}].from"), &ps.from)?;
            let b = index_of(&format!("pair_speed[{i}].to"), &ps.to)?;
            pair_scale[a * nc + b] = ps.speed_scale;
            if ps.both_ways {
                pair_scale[b * nc + a] = ps.speed_scale;
            }
        }

        let trees = PathTrees::build(graph, &roots);

        let mut h = Fnv(0xcbf2_9ce4_8422_2325);
        let (off, tg, wt) = graph.as_csr();
        h.eat(&(n as u64).to_le_bytes());
        off.iter().for_each(|x| h.eat(&x.to_le_bytes()));
        tg.iter().for_each(|x| h.eat(&x.to_le_bytes()));
        wt.iter().for_each(|x| h.eat(&x.to_bits().to_le_bytes()));
        labels
            .node_categories()
            .iter()
            .for_each(|x| h.eat(&x.to_le_bytes()));
        categories.iter().for_each(|c| h.eat(c.as_bytes()));
        pose_params.iter().for_each(|c| h.eat(c.name.as_bytes()));
        if let Some(v) = &poses {
            v.iter().for_each(|x| h.eat(&x.to_bits().to_le_bytes()));
        }
        h.eat(config.to_ron_string().as_bytes());

        // The pose index answers exactly as the scan (same node, smallest id on ties) and is
        // 44-57x faster per query on the 4,500 office poses (docs/knn.md), so look-ats use it.
        let index = poses
            .as_deref()
            .and_then(|v| PoseIndex::with_default_wrap(pose_params, v).ok())
            .filter(PoseIndex::uses_tree);
        Ok(IdleModel {
            inner: Arc::new(Inner {
                graph: graph.clone(),
                params: pose_params.to_vec(),
                poses,
                index,
                p,
                node_cat: labels.node_categories().to_vec(),
                categories,
                first_cdf: first,
                next_cdf: rows,
                dwell,
                pair_scale,
                pool_start,
                trees,
                target_shares,
                fingerprint: h.0,
                config: config.clone(),
                ignored,
            }),
        })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.inner.graph.node_count()
    }

    /// The roadmap graph (a copy owned by the model).
    pub fn graph(&self) -> &Graph {
        &self.inner.graph
    }

    /// Category names.
    pub fn categories(&self) -> &[String] {
        &self.inner.categories
    }

    /// Category index of a node.
    pub fn category_of(&self, node: NodeId) -> usize {
        self.inner.node_cat[node as usize] as usize
    }

    /// The pose columns.
    pub fn pose_params(&self) -> &[PoseParam] {
        &self.inner.params
    }

    /// Whether the model has poses (smooth pose output).
    pub fn has_poses(&self) -> bool {
        self.inner.poses.is_some()
    }

    /// The pose of `node` (angles wrapped to [-half turn, half turn)), if the set has poses.
    pub fn pose(&self, node: NodeId) -> Option<&[f64]> {
        let p = self.inner.p;
        self.inner
            .poses
            .as_ref()
            .map(|v| &v[node as usize * p..node as usize * p + p])
    }

    /// The share of dwell time each category should get (aligned with
    /// [`IdleModel::categories`]): the weights (or P) in `Probabilities` mode, the
    /// stationary distribution weighted by mean dwell in Markov modes.
    pub fn target_shares(&self) -> &[f64] {
        &self.inner.target_shares
    }

    /// The config the model was built with.
    pub fn config(&self) -> &BehaviourConfig {
        &self.inner.config
    }

    /// Config entries naming categories this roadmap lacks (ignored), e.g. `dwell["pen"]`.
    pub fn ignored_names(&self) -> &[String] {
        &self.inner.ignored
    }

    /// Mean dwell time of each category, seconds (clamping included).
    pub fn mean_dwell_secs(&self) -> Vec<f64> {
        self.inner.dwell.iter().map(|d| d.mean).collect()
    }

    /// The target pool of category `c`: nodes that gaze shifts go to.
    pub fn targets_of(&self, c: usize) -> Vec<NodeId> {
        let i = &self.inner;
        (i.pool_start[c]..i.pool_start[c + 1])
            .map(|t| i.trees.root(t))
            .collect()
    }

    /// The path trees (for inspection and tests).
    pub fn path_trees(&self) -> &PathTrees {
        &self.inner.trees
    }

    /// Bytes held by the model (graph, poses, trees), shared by all avatars.
    pub fn memory_bytes(&self) -> usize {
        let i = &self.inner;
        let (o, t, w) = i.graph.as_csr();
        o.len() * 4
            + t.len() * 4
            + w.len() * 4
            + i.poses.as_ref().map_or(0, |v| v.len() * 8)
            + i.node_cat.len() * 2
            + i.trees.memory_bytes()
    }

    /// A content hash of graph, labels, poses and config: equal for models built from equal
    /// inputs, so a rebuilt identical model does not disturb cursors.
    pub fn fingerprint(&self) -> u64 {
        self.inner.fingerprint
    }

    /// The node whose pose is nearest `pose` (pose metric), smallest id on ties; `None`
    /// without poses or for a pose of the wrong length.
    ///
    /// # Complexity
    /// A k-d tree query ([`PoseIndex`]) for up to [`crate::knn::pose_index::MAX_TREE_COLUMNS`]
    /// pose columns, else O(n p) ([`nearest_pose`]); both give the same node.
    pub fn nearest_node(&self, pose: &[f64]) -> Option<NodeId> {
        let i = &self.inner;
        let v = i.poses.as_ref()?;
        if pose.len() != i.p {
            return None;
        }
        let hit = match &i.index {
            Some(index) => index.nearest(pose),
            None => nearest_pose(&i.params, v, pose),
        };
        Some(hit.map_or(0, |(u, _)| u))
    }
}

impl Inner {
    #[inline]
    pub fn pose(&self, u: NodeId) -> &[f64] {
        let v = self.poses.as_deref().unwrap_or(&[]);
        let a = u as usize * self.p;
        &v[a.min(v.len())..(a + self.p).min(v.len())]
    }

    /// Length of the edge u -- v in the amplitude unit (pose metric, or 1 per hop).
    #[inline]
    pub fn hop_len(&self, u: NodeId, v: NodeId) -> f64 {
        if u == v {
            0.0
        } else if self.poses.is_some() {
            wrapped_distance(&self.params, self.pose(u), self.pose(v))
        } else {
            1.0
        }
    }
}
