//! Approximate k-NN: candidates from exact search in a coarse space, exact re-ranking.

use rayon::prelude::*;

use super::error::{KnnError, check};
use super::exact::exact;
use super::lists::KnnLists;
use super::topk::{key, unkey};
use crate::kernels::Metric;
use crate::matrix::F32Rows;
use crate::repr::projection::F32L2;

/// Tuning of [`approximate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ApproxParams {
    /// Candidates per item taken from the coarse space (>= k). Default: 48 (measured: recall@10 >= 0.995 with a 64-dim projection, see docs/knn.md).
    pub candidates: usize,
    /// Items re-ranked together (mutual coarse neighbours sharing one gathered tile).
    /// Default: 16.
    pub group_size: usize,
}

impl Default for ApproxParams {
    fn default() -> Self {
        ApproxParams {
            candidates: 48,
            group_size: 16,
        }
    }
}

/// Approximate k-NN lists.
///
/// 1. Exact [`exact`] search with `k = candidates` under L2 on `coarse` (e.g. a 256-dim
///    [`GaussianProjection`](crate::repr::GaussianProjection) of the pixels).
/// 2. Items are grouped greedily: in index order, each not yet grouped item opens a group
///    and pulls in its not yet grouped coarse neighbours (nearest first) up to
///    `group_size`.
/// 3. Per group, the union U of the members' candidates is gathered and one
///    [`Metric::block_indexed`] tile (members x U) is computed under the full `metric`;
///    each member keeps its `k` nearest in U by `(distance, index)`. Every member is thus
///    re-ranked against a superset of its own candidates, with exact distances.
///
/// The distances returned are exact; a list can only miss a true neighbour that is in no
/// group member's candidate list. Deterministic for the same inputs.
///
/// `progress` is called with `n` after the coarse search and then with each group's size;
/// the increments sum to `2 n`.
///
/// # Errors
/// [`KnnError::Empty`], [`KnnError::ZeroK`], [`KnnError::KTooLarge`],
/// [`KnnError::CoarseMismatch`] (`coarse` rows != items), [`KnnError::Coarse`] (NaN / inf),
/// [`KnnError::BadParam`] (`candidates < k` or `group_size == 0`).
///
/// # Complexity
/// O(n^2 c / 2) coarse work for c-dim coarse vectors, plus O(n |U| d) re-rank work
/// (|U| <= group_size * candidates, in practice a few times `candidates`); O(n * candidates)
/// space.
pub fn approximate<M: Metric + ?Sized>(
    metric: &M,
    coarse: &F32Rows,
    k: usize,
    params: &ApproxParams,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<KnnLists, KnnError> {
    let n = metric.len();
    check(n, k)?;
    if coarse.len() != n {
        return Err(KnnError::CoarseMismatch {
            coarse: coarse.len(),
            n,
        });
    }
    if params.candidates < k {
        return Err(KnnError::BadParam {
            name: "candidates",
            value: params.candidates,
            fix: "use at least k candidates (the default is 48)",
        });
    }
    if params.group_size == 0 {
        return Err(KnnError::BadParam {
            name: "group_size",
            value: 0,
            fix: "use a group size >= 1 (the default is 16)",
        });
    }
    let c = params.candidates.min(n - 1);
    let cm = F32L2::new(coarse)?;
    let t0 = std::time::Instant::now();
    let cand = exact(&cm, c, &|_| {})?;
    let coarse_secs = t0.elapsed().as_secs_f64();
    progress(n as u64);

    let mut grouped = vec![false; n];
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for i in 0..n {
        if grouped[i] {
            continue;
        }
        grouped[i] = true;
        let mut g = vec![i as u32];
        for &j in cand.neighbors(i) {
            if g.len() >= params.group_size {
                break;
            }
            if !grouped[j as usize] {
                grouped[j as usize] = true;
                g.push(j);
            }
        }
        groups.push(g);
    }

    let t1 = std::time::Instant::now();
    let union_total = std::sync::atomic::AtomicU64::new(0);
    let per_group: Vec<Vec<(u32, Vec<u64>)>> = groups
        .par_iter()
        .map_init(Vec::<f32>::new, |buf, g| {
            let mut u: Vec<u32> = g
                .iter()
                .flat_map(|&m| cand.neighbors(m as usize).iter().copied().chain([m]))
                .collect();
            u.sort_unstable();
            u.dedup();
            union_total.fetch_add(
                (g.len() * u.len()) as u64,
                std::sync::atomic::Ordering::Relaxed,
            );
            buf.clear();
            buf.resize(g.len() * u.len(), 0.0);
            metric.block_indexed(g, &u, buf);
            let out = g
                .iter()
                .enumerate()
                .map(|(a, &m)| {
                    let row = &buf[a * u.len()..(a + 1) * u.len()];
                    let mut keys: Vec<u64> = u
                        .iter()
                        .zip(row)
                        .filter(|(j, _)| **j != m)
                        .map(|(&j, &d)| key(d, j))
                        .collect();
                    keys.select_nth_unstable(k - 1);
                    keys.truncate(k);
                    keys.sort_unstable();
                    (m, keys)
                })
                .collect();
            progress(g.len() as u64);
            out
        })
        .collect();

    tracing::debug!(
        coarse_secs,
        rerank_secs = t1.elapsed().as_secs_f64(),
        groups = groups.len(),
        pairs_per_item = union_total.into_inner() as f64 / n as f64,
        "approximate k-NN phases"
    );
    let mut neighbors = vec![0u32; n * k];
    let mut distances = vec![0f32; n * k];
    for (m, keys) in per_group.into_iter().flatten() {
        let m = m as usize;
        for (t, &kk) in keys.iter().enumerate() {
            let (d, j) = unkey(kk);
            neighbors[m * k + t] = j;
            distances[m * k + t] = d;
        }
    }
    Ok(KnnLists::from_flat(n, k, neighbors, distances))
}
