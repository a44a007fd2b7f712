//! Exact k-NN by symmetric blocked streaming: each pair is computed once, in tiles.

use std::sync::Mutex;

use rayon::prelude::*;

use super::error::{KnnError, check};
use super::lists::KnnLists;
use super::topk::{TopK, key};
use crate::kernels::Metric;

/// Rows (and columns) per tile handed to [`Metric::block`].
const TILE: usize = 128;

/// The sum of the progress increments [`exact`] reports for `n` items: `n (n - 1) / 2`
/// (pairs).
pub fn exact_progress_total(n: usize) -> u64 {
    (n as u64) * (n as u64).saturating_sub(1) / 2
}

/// Exact k-NN lists, identical to [`brute_force`](super::brute_force).
///
/// The upper triangle of the distance matrix is cut into 128 x 128 tiles; each tile is
/// computed once by [`Metric::block`] and offered to both its rows' and its columns'
/// bounded heaps. Tiles run in parallel (rayon); each worker thread keeps its own heaps
/// (`n x k`), merged at the end. The result is a function of the set of pairs only, so it
/// does not depend on thread count or scheduling. No `n x n` matrix is ever held.
///
/// `progress` is called after each tile with the number of pairs it covered; the
/// increments sum to [`exact_progress_total`]`(n)`.
///
/// # Errors
/// [`KnnError::Empty`], [`KnnError::ZeroK`], [`KnnError::KTooLarge`] (`k >= n`).
///
/// # Complexity
/// O(n^2 d / 2) distance work for d-dimensional items plus O(n^2 log k) heap checks;
/// O(threads * (n k + 128^2)) extra space.
///
/// # Example
/// ```
/// use visual_roadmap::{knn, matrix::U8Rows, repr::PixelL2};
/// let rows = U8Rows::new(4, 2, vec![0, 0, 1, 0, 9, 9, 9, 8]);
/// let m = PixelL2::new(&rows);
/// let lists = knn::exact(&m, 1, &|_| {}).unwrap();
/// assert_eq!(lists, knn::brute_force(&m, 1).unwrap());
/// assert_eq!(lists.neighbors(2), &[3]);
/// ```
pub fn exact<M: Metric + ?Sized>(
    metric: &M,
    k: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<KnnLists, KnnError> {
    let n = metric.len();
    check(n, k)?;
    let nb = n.div_ceil(TILE);
    let tiles: Vec<(usize, usize)> = (0..nb).flat_map(|a| (a..nb).map(move |b| (a, b))).collect();
    let threads = rayon::current_num_threads().max(1);
    let slots: Vec<Mutex<Option<TopK>>> = (0..threads).map(|_| Mutex::new(None)).collect();
    tiles.par_iter().for_each_init(
        || vec![0f32; TILE * TILE],
        |buf, &(bi, bj)| {
            let rows = bi * TILE..((bi + 1) * TILE).min(n);
            let cols = bj * TILE..((bj + 1) * TILE).min(n);
            let (nr, nc) = (rows.len(), cols.len());
            let d = &mut buf[..nr * nc];
            metric.block(rows.clone(), cols.clone(), d);
            let t = rayon::current_thread_index().unwrap_or(0) % threads;
            let mut slot = slots[t].lock().unwrap_or_else(|e| e.into_inner());
            let top = slot.get_or_insert_with(|| TopK::new(n, k));
            let pairs = if bi == bj {
                for a in 0..nr {
                    let i = rows.start + a;
                    let mut bound = top.bound(i);
                    for b in 0..nc {
                        let kk = key(d[a * nc + b], (cols.start + b) as u32);
                        if b != a && kk < bound {
                            top.push(i, kk);
                            bound = top.bound(i);
                        }
                    }
                }
                (nr * (nr - 1) / 2) as u64
            } else {
                for a in 0..nr {
                    let i = rows.start + a;
                    let mut bound = top.bound(i);
                    for b in 0..nc {
                        let kk = key(d[a * nc + b], (cols.start + b) as u32);
                        if kk < bound {
                            top.push(i, kk);
                            bound = top.bound(i);
                        }
                    }
                }
                for b in 0..nc {
                    let j = cols.start + b;
                    let mut bound = top.bound(j);
                    for a in 0..nr {
                        let kk = key(d[a * nc + b], (rows.start + a) as u32);
                        if kk < bound {
                            top.push(j, kk);
                            bound = top.bound(j);
                        }
                    }
                }
                (nr * nc) as u64
            };
            drop(slot);
            progress(pairs);
        },
    );
    let mut merged: Option<TopK> = None;
    for slot in slots {
        let Some(part) = slot.into_inner().unwrap_or_else(|e| e.into_inner()) else {
            continue;
        };
        match merged.as_mut() {
            None => merged = Some(part),
            Some(m) => {
                for i in 0..n {
                    for &kk in part.row(i) {
                        m.push(i, kk);
                    }
                }
            }
        }
    }
    let merged = merged.expect("at least one tile was processed");
    Ok(KnnLists::from_topk(n, k, &merged))
}
