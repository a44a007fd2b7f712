//! A recall target for the approximate builder: [`approximate_to_recall`] checks the
//! approximate lists against exact neighbours on a sample of nodes and widens the candidate
//! lists until the one-sided 95 % Wilson lower confidence bound of the recall reaches the
//! target.

use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::approx::{ApproxParams, approximate};
use super::error::{KnnError, check};
use super::lists::KnnLists;
use super::topk::{key, unkey};
use crate::kernels::Metric;
use crate::matrix::F32Rows;

/// Default recall target of `roadmap bake --fast` (`--fast-recall`).
pub const DEFAULT_TARGET_RECALL: f64 = 0.995;

/// Default number of sampled nodes the recall is checked on (all nodes when fewer).
pub const DEFAULT_RECALL_SAMPLE: usize = 1000;

/// The normal quantile of a one-sided 95 % bound.
const Z95: f64 = 1.644_853_626_951_472_2;

/// What [`approximate_to_recall`] aims for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecallTarget {
    /// The recall@k the lower confidence bound must reach, in `(0, 1)`.
    /// Default: [`DEFAULT_TARGET_RECALL`].
    pub target: f64,
    /// Nodes sampled for the check (all when the set has fewer). Default:
    /// [`DEFAULT_RECALL_SAMPLE`].
    pub sample: usize,
    /// Seed of the sample (fixed by default: bakes are deterministic). Default: 0.
    pub seed: u64,
}

impl Default for RecallTarget {
    fn default() -> Self {
        RecallTarget {
            target: DEFAULT_TARGET_RECALL,
            sample: DEFAULT_RECALL_SAMPLE,
            seed: 0,
        }
    }
}

/// The recall measured on the sample, for the bake's report.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledRecall {
    /// The target the bound was held to.
    pub target: f64,
    /// The sampled nodes, ascending.
    pub sample: Vec<u32>,
    /// Recall@k on the sample: exact neighbours found over `sample.len() * k`.
    pub recall: f64,
    /// One-sided 95 % Wilson lower confidence bound of the recall (the `sample.len() * k`
    /// neighbour slots counted as trials).
    pub lower_bound: f64,
    /// Candidates per node of the accepted lists (the start value, doubled per widening).
    pub candidates: usize,
    /// Approximate builds run (1 when the first met the target).
    pub rounds: usize,
    /// Whether the candidates reached `n - 1`, where the approximate lists are the exact
    /// ones whatever the bound says.
    pub exhaustive: bool,
}

impl SampledRecall {
    /// Whether the bound reached the target (or the lists are exact by construction).
    pub fn met(&self) -> bool {
        self.exhaustive || self.lower_bound >= self.target
    }
}

/// One-sided lower confidence bound (Wilson score, normal quantile `z`) of a proportion
/// with `successes` of `trials`; 0 for no trials.
pub fn wilson_lower_bound(successes: u64, trials: u64, z: f64) -> f64 {
    if trials == 0 {
        return 0.0;
    }
    let t = trials as f64;
    let p = successes as f64 / t;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * t);
    let spread = z * (p * (1.0 - p) / t + z2 / (4.0 * t * t)).sqrt();
    ((centre - spread) / (1.0 + z2 / t)).clamp(0.0, 1.0)
}

/// [`wilson_lower_bound`] at one-sided 95 % (`z = 1.6449`).
pub fn wilson_lower_bound_95(successes: u64, trials: u64) -> f64 {
    wilson_lower_bound(successes, trials, Z95)
}

/// The exact `k` nearest neighbours (by `(distance, index)`, the builders' order, self
/// excluded) of each node of `nodes`, under `metric`'s `block_indexed` distances.
///
/// # Complexity
/// O(|nodes| n d) distance work, in blocks of 16 rows; O(16 n) space per thread.
pub fn exact_neighbors_of<M: Metric + ?Sized>(
    metric: &M,
    nodes: &[u32],
    k: usize,
) -> Result<Vec<Vec<u32>>, KnnError> {
    let n = metric.len();
    check(n, k)?;
    let all: Vec<u32> = (0..n as u32).collect();
    let per_block: Vec<Vec<Vec<u32>>> = nodes
        .par_chunks(16)
        .map(|rows| {
            let mut buf = vec![0f32; rows.len() * n];
            metric.block_indexed(rows, &all, &mut buf);
            rows.iter()
                .enumerate()
                .map(|(a, &i)| {
                    let mut keys: Vec<u64> = buf[a * n..(a + 1) * n]
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j as u32 != i)
                        .map(|(j, &d)| key(d, j as u32))
                        .collect();
                    keys.select_nth_unstable(k - 1);
                    keys.truncate(k);
                    keys.sort_unstable();
                    keys.into_iter().map(|kk| unkey(kk).1).collect()
                })
                .collect()
        })
        .collect();
    Ok(per_block.into_iter().flatten().collect())
}

/// Hits of `lists` against the exact neighbour ids `truth` of `nodes`: the number of each
/// node's exact neighbours its list holds, summed.
fn hits(lists: &KnnLists, nodes: &[u32], truth: &[Vec<u32>]) -> u64 {
    nodes
        .iter()
        .zip(truth)
        .map(|(&i, t)| {
            let list = lists.neighbors(i as usize);
            t.iter().filter(|j| list.contains(j)).count() as u64
        })
        .sum()
}

/// [`approximate`] held to a recall target: the lists are built with `params`, their
/// recall@k is measured on `target.sample` nodes drawn without replacement (all when fewer)
/// against their exact neighbours ([`exact_neighbors_of`]), and while the one-sided 95 %
/// Wilson lower bound of that recall is below `target.target` the candidates are doubled
/// (up to `n - 1`, where the lists are exact) and the lists rebuilt.
///
/// Deterministic for the same inputs (the sample from `target.seed`).
///
/// # Errors
/// Those of [`approximate`], and [`KnnError::BadParam`] for a target outside `(0, 1)` or a
/// sample of 0.
///
/// # Complexity
/// One [`approximate`] per round (at most log2(n / candidates) + 1 rounds) plus
/// O(s n d) for the s sampled nodes' exact neighbours, computed once.
pub fn approximate_to_recall<M: Metric + ?Sized>(
    metric: &M,
    coarse: &F32Rows,
    k: usize,
    params: &ApproxParams,
    target: &RecallTarget,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(KnnLists, SampledRecall), KnnError> {
    let n = metric.len();
    check(n, k)?;
    if !(target.target > 0.0 && target.target < 1.0) {
        return Err(KnnError::BadRecallTarget {
            value: target.target,
        });
    }
    if target.sample == 0 {
        return Err(KnnError::BadParam {
            name: "recall sample",
            value: 0,
            fix: "sample at least one node (the default is 1000)",
        });
    }
    let s = target.sample.min(n);
    let mut rng = ChaCha8Rng::seed_from_u64(target.seed);
    let mut nodes: Vec<u32> = sample(&mut rng, n, s)
        .into_iter()
        .map(|i| i as u32)
        .collect();
    nodes.sort_unstable();
    let truth = exact_neighbors_of(metric, &nodes, k)?;
    let trials = (s * k) as u64;
    let mut p = *params;
    let mut rounds = 0;
    loop {
        rounds += 1;
        let lists = approximate(metric, coarse, k, &p, progress)?;
        let h = hits(&lists, &nodes, &truth);
        let lower = wilson_lower_bound_95(h, trials);
        let exhaustive = p.candidates >= n - 1;
        if lower >= target.target || exhaustive {
            let report = SampledRecall {
                target: target.target,
                sample: nodes,
                recall: h as f64 / trials as f64,
                lower_bound: lower,
                candidates: p.candidates.min(n - 1),
                rounds,
                exhaustive,
            };
            return Ok((lists, report));
        }
        p.candidates = (p.candidates * 2).min(n - 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::knn::brute_force;
    use crate::matrix::U8Rows;
    use crate::repr::{GaussianProjection, PixelL2};
    use rand::Rng;

    /// Soft discs at random places on a 12 x 12 grey image: a 2-D image manifold.
    fn discs(n: usize, seed: u64) -> U8Rows {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let side = 12;
        let mut data = Vec::with_capacity(n * side * side);
        for _ in 0..n {
            let (cx, cy) = (rng.random::<f32>() * 12.0, rng.random::<f32>() * 12.0);
            for y in 0..side {
                for x in 0..side {
                    let r2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
                    data.push((30.0 + 200.0 * (-r2 / 8.0).exp()) as u8);
                }
            }
        }
        U8Rows::new(n, side * side, data)
    }

    /// The one-sided Wilson bound by its definition: the p0 below the estimate at which
    /// the score statistic (p - p0) / sqrt(p0 (1 - p0) / t) equals z (bisection).
    fn wilson_by_bisection(s: u64, t: u64, z: f64) -> f64 {
        let p = s as f64 / t as f64;
        let (mut lo, mut hi) = (0.0f64, p);
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            let score = (p - m) / (m * (1.0 - m) / t as f64).sqrt();
            if score > z { lo = m } else { hi = m }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn wilson_bound_matches_its_definition() {
        for &(s, t) in &[
            (95u64, 100u64),
            (9962, 10_000),
            (1, 3),
            (500, 1000),
            (9999, 10_000),
        ] {
            let a = wilson_lower_bound_95(s, t);
            let b = wilson_by_bisection(s, t, Z95);
            assert!((a - b).abs() < 1e-9, "{s}/{t}: {a} vs {b}");
        }
        // All successes: 1 / (1 + z^2 / t).
        let t = 10_000;
        assert!((wilson_lower_bound_95(t, t) - 1.0 / (1.0 + Z95 * Z95 / t as f64)).abs() < 1e-12);
        assert_eq!(wilson_lower_bound_95(0, 0), 0.0);
    }

    #[test]
    fn the_reported_recall_is_the_brute_force_recall_of_the_sample_and_meets_the_target() {
        let rows = discs(1500, 5);
        let m = PixelL2::new(&rows);
        // A 4-dim projection is a poor candidate space: the first lists miss neighbours, so
        // the candidates must widen.
        let coarse = GaussianProjection::new(144, 4, 1)
            .unwrap()
            .project(&rows)
            .unwrap();
        let k = 10;
        let params = ApproxParams {
            candidates: 12,
            group_size: 16,
        };
        let first = approximate(&m, &coarse, k, &params, &|_| {}).unwrap();
        let target = RecallTarget::default();
        let (lists, rep) =
            approximate_to_recall(&m, &coarse, k, &params, &target, &|_| {}).unwrap();
        let oracle = brute_force(&m, k).unwrap();
        assert_eq!(rep.sample.len(), 1000);
        assert!(rep.sample.windows(2).all(|w| w[0] < w[1]));
        let brute_hits = |l: &KnnLists| -> usize {
            rep.sample
                .iter()
                .map(|&i| {
                    let t = oracle.neighbors(i as usize);
                    l.neighbors(i as usize)
                        .iter()
                        .filter(|j| t.contains(j))
                        .count()
                })
                .sum()
        };
        let brute = brute_hits(&lists) as f64 / (1000 * k) as f64;
        assert_eq!(rep.recall, brute);
        assert!(rep.lower_bound >= target.target, "{rep:?}");
        assert!(rep.met() && !rep.exhaustive);
        assert!(rep.lower_bound <= rep.recall);
        // It had to widen: the first lists fall short of the target on the same sample.
        let first_lb = wilson_lower_bound_95(brute_hits(&first) as u64, (1000 * k) as u64);
        assert!(
            first_lb < target.target,
            "first lists already at {first_lb}"
        );
        assert!(
            rep.rounds > 1 && rep.candidates > params.candidates,
            "{rep:?}"
        );
        // The accepted lists are what `approximate` gives with the reported candidates.
        let again = approximate(
            &m,
            &coarse,
            k,
            &ApproxParams {
                candidates: rep.candidates,
                ..params
            },
            &|_| {},
        )
        .unwrap();
        assert_eq!(again, lists);
        // Deterministic.
        let (l2, r2) = approximate_to_recall(&m, &coarse, k, &params, &target, &|_| {}).unwrap();
        assert_eq!((l2, r2), (lists, rep));
    }

    #[test]
    fn small_sets_check_every_node_and_bad_targets_are_errors() {
        let rows = discs(200, 6);
        let m = PixelL2::new(&rows);
        let coarse = GaussianProjection::new(144, 8, 1)
            .unwrap()
            .project(&rows)
            .unwrap();
        let (_, rep) = approximate_to_recall(
            &m,
            &coarse,
            5,
            &ApproxParams::default(),
            &RecallTarget::default(),
            &|_| {},
        )
        .unwrap();
        assert_eq!(rep.sample, (0..200).collect::<Vec<u32>>());
        for bad in [0.0, 1.0, -0.5, f64::NAN] {
            let t = RecallTarget {
                target: bad,
                ..Default::default()
            };
            let e = approximate_to_recall(&m, &coarse, 5, &ApproxParams::default(), &t, &|_| {})
                .unwrap_err();
            assert!(matches!(e, KnnError::BadRecallTarget { .. }), "{e}");
        }
    }
}
