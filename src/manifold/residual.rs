//! Residual variance of an embedding (Tenenbaum et al. 2000) and the elbow rule that reads
//! the intrinsic dimension off it.

use super::geodesic::DistanceMatrix;
use rayon::prelude::*;

/// The relative tolerance of [`elbow`]: further dimensions that together lower the
/// residual variance by less than this fraction of the 1-D residual variance are not
/// counted.
pub const ELBOW_TOLERANCE: f64 = 0.1;

/// The absolute floor of [`elbow`]'s tolerance: gains below this residual variance are
/// noise whatever the curve's scale.
pub const ELBOW_FLOOR: f64 = 0.005;

/// The intrinsic dimension read off residual variances `rv` (index 0 = d 1): the smallest
/// d such that no larger dimension lowers the residual variance by the tolerance or more,
/// i.e. `rv[d] - min(rv[d'] : d' > d) < max(ELBOW_FLOOR, ELBOW_TOLERANCE * rv[1])`.
/// `rv.len()` when even the last dimension still helps (then the true dimension may be
/// higher), 0 for an empty curve.
pub fn elbow(rv: &[f64]) -> usize {
    let Some(&first) = rv.first() else {
        return 0;
    };
    let tol = ELBOW_FLOOR.max(ELBOW_TOLERANCE * first);
    for d in 0..rv.len() {
        let rest = rv[d + 1..].iter().fold(f64::INFINITY, |m, &v| m.min(v));
        if rest == f64::INFINITY || rv[d] - rest < tol {
            return d + 1;
        }
    }
    rv.len()
}

/// Lanes of the partial sums in [`RowSums`].
const LANES: usize = 8;

/// The embedding transposed: `dims x n`, coordinate k of node j at `k * n + j`, so the
/// columns of one row's pairs are read contiguously.
fn transpose(y: &[f64], n: usize, dims: usize) -> Vec<f64> {
    let mut t = vec![0f64; n * dims];
    for j in 0..n {
        for k in 0..dims {
            t[k * n + j] = y[j * dims + k];
        }
    }
    t
}

/// Sums of one row's pairs with the columns `cols` (ranges of node ids): count, Σx, Σx²,
/// then per dimension Σy, Σy², Σxy (x: the row's distances, y: embedded distances in the
/// first d coordinates). Run through [`pulp::Arch::dispatch`]: the 8-lane loops (inlined)
/// are compiled for the CPU's vector width; the lanes are summed in a fixed order, so the
/// result does not depend on the CPU or the thread count.
struct RowSums<'a> {
    d_row: &'a [f32],
    i: usize,
    yt: &'a [f64],
    n: usize,
    dims: usize,
    cols: [std::ops::Range<usize>; 2],
}

impl pulp::WithSimd for RowSums<'_> {
    type Output = Vec<f64>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vec<f64> {
        let RowSums {
            d_row,
            i,
            yt,
            n,
            dims,
            cols,
        } = self;
        let yi: Vec<f64> = (0..dims).map(|k| yt[k * n + i]).collect();
        let mut count = 0usize;
        let mut sx = [0f64; LANES];
        let mut sxx = [0f64; LANES];
        // Per dimension: Σy, Σy², Σxy, lane by lane.
        let mut sk = vec![[[0f64; LANES]; 3]; dims];
        let mut tail = vec![0f64; 3 + 3 * dims];
        for range in cols {
            count += range.len();
            let mut j = range.start;
            while j + LANES <= range.end {
                let x: [f64; LANES] = std::array::from_fn(|l| d_row[j + l] as f64);
                for l in 0..LANES {
                    sx[l] += x[l];
                    sxx[l] += x[l] * x[l];
                }
                let mut s2 = [0f64; LANES];
                for (k, acc) in sk.iter_mut().enumerate() {
                    let yk = &yt[k * n + j..k * n + j + LANES];
                    for l in 0..LANES {
                        let t = yi[k] - yk[l];
                        s2[l] += t * t;
                        let e = s2[l].sqrt();
                        acc[0][l] += e;
                        acc[1][l] += e * e;
                        acc[2][l] += x[l] * e;
                    }
                }
                j += LANES;
            }
            for j in j..range.end {
                let x = d_row[j] as f64;
                tail[1] += x;
                tail[2] += x * x;
                let mut s2 = 0f64;
                for k in 0..dims {
                    let t = yi[k] - yt[k * n + j];
                    s2 += t * t;
                    let e = s2.sqrt();
                    tail[3 + 3 * k] += e;
                    tail[4 + 3 * k] += e * e;
                    tail[5 + 3 * k] += x * e;
                }
            }
        }
        let lanes = |v: &[f64; LANES]| v.iter().sum::<f64>();
        let mut acc = vec![0f64; 3 + 3 * dims];
        acc[0] = count as f64;
        acc[1] = lanes(&sx) + tail[1];
        acc[2] = lanes(&sxx) + tail[2];
        for (k, a) in sk.iter().enumerate() {
            for m in 0..3 {
                acc[3 + 3 * k + m] = lanes(&a[m]) + tail[3 + 3 * k + m];
            }
        }
        acc
    }
}

fn finish(rows: Vec<Vec<f64>>, dims: usize) -> Vec<f64> {
    let mut t = vec![0f64; 3 + 3 * dims];
    for r in &rows {
        for (a, b) in t.iter_mut().zip(r) {
            *a += b;
        }
    }
    let n = t[0];
    let (sx, sxx) = (t[1], t[2]);
    (0..dims)
        .map(|k| {
            let (sy, syy, sxy) = (t[3 + 3 * k], t[4 + 3 * k], t[5 + 3 * k]);
            let cov = sxy - sx * sy / n;
            let vx = sxx - sx * sx / n;
            let vy = syy - sy * sy / n;
            if vx <= 0.0 || vy <= 0.0 {
                1.0
            } else {
                let r = cov / (vx * vy).sqrt();
                (1.0 - r * r).clamp(0.0, 1.0)
            }
        })
        .collect()
}

/// Residual variance `1 - r^2` for d = 1..=dims over all pairs i < j of a square distance
/// matrix `d` against the embedding `y` (row-major `n x dims`). Deterministic: rows are
/// summed in order.
pub fn exact(d: &DistanceMatrix, y: &[f64], dims: usize) -> Vec<f64> {
    let n = d.rows;
    let yt = transpose(y, n, dims);
    let arch = pulp::Arch::new();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| {
            arch.dispatch(RowSums {
                d_row: d.row(i),
                i,
                yt: &yt,
                n,
                dims,
                cols: [i + 1..n, n..n],
            })
        })
        .collect();
    finish(rows, dims)
}

/// Residual variance over landmark x node pairs (landmark mode): row l of `to_nodes` holds
/// the distances of the landmark at node `landmarks[l]` to every node; its pair with
/// itself is skipped.
pub fn landmark(
    to_nodes: &DistanceMatrix,
    landmarks: &[usize],
    y: &[f64],
    dims: usize,
) -> Vec<f64> {
    let n = to_nodes.cols;
    let yt = transpose(y, n, dims);
    let arch = pulp::Arch::new();
    let rows: Vec<Vec<f64>> = (0..to_nodes.rows)
        .into_par_iter()
        .map(|l| {
            let me = landmarks[l];
            arch.dispatch(RowSums {
                d_row: to_nodes.row(l),
                i: me,
                yt: &yt,
                n,
                dims,
                cols: [0..me, me + 1..n],
            })
        })
        .collect();
    finish(rows, dims)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The oracle: Pearson's r over the listed pairs, two-pass (means first), embedded
    /// distances recomputed per pair.
    fn pearson_rv(
        pairs: &[(usize, usize)],
        d: &DistanceMatrix,
        y: &[f64],
        dims: usize,
    ) -> Vec<f64> {
        (1..=dims)
            .map(|dd| {
                let xs: Vec<f64> = pairs.iter().map(|&(r, j)| d.get(r, j) as f64).collect();
                let es: Vec<f64> = pairs
                    .iter()
                    .map(|&(r, j)| {
                        let (a, b) = (&y[r * dims..], &y[j * dims..]);
                        (0..dd).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
                    })
                    .collect();
                let m = xs.len() as f64;
                let (mx, me) = (xs.iter().sum::<f64>() / m, es.iter().sum::<f64>() / m);
                let cov: f64 = xs.iter().zip(&es).map(|(x, e)| (x - mx) * (e - me)).sum();
                let vx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
                let ve: f64 = es.iter().map(|e| (e - me).powi(2)).sum();
                let r = cov / (vx * ve).sqrt();
                1.0 - r * r
            })
            .collect()
    }

    #[test]
    fn residual_variances_match_a_two_pass_pearson_oracle() {
        // n not a multiple of the 8 lanes; distances of noisy 3-D points.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (n, dims) = (101, 4);
        let pts: Vec<[f64; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.random()))
            .collect();
        let mut data = vec![0f32; n * n];
        for i in 0..n {
            for j in 0..n {
                let e: f64 = (0..3).map(|k| (pts[i][k] - pts[j][k]).powi(2)).sum();
                data[i * n + j] = if i == j {
                    0.0
                } else {
                    (e.sqrt() + 0.05 * (i + j) as f64 % 0.1) as f32
                };
            }
        }
        let d = DistanceMatrix {
            rows: n,
            cols: n,
            data,
        };
        let y: Vec<f64> = (0..n * dims)
            .map(|i| {
                pts[i / dims].get(i % dims).copied().unwrap_or(0.0) + rng.random::<f64>() * 0.1
            })
            .collect();
        let pairs: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
        let want = pearson_rv(&pairs, &d, &y, dims);
        let got = exact(&d, &y, dims);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-9, "{got:?} vs {want:?}");
        }
        // Landmark mode: rows of three landmarks, each against every other node.
        let lm = [0usize, 37, 100];
        let to_nodes = DistanceMatrix {
            rows: 3,
            cols: n,
            data: lm.iter().flat_map(|&l| d.row(l).to_vec()).collect(),
        };
        // Landmark l's row holds d(lm[l], j): the oracle's pairs are (lm[l], j), j != lm[l].
        let lpairs: Vec<(usize, usize)> = lm
            .iter()
            .flat_map(|&l| (0..n).filter(move |&j| j != l).map(move |j| (l, j)))
            .collect();
        let lwant = pearson_rv(&lpairs, &d, &y, dims);
        let lgot = landmark(&to_nodes, &lm, &y, dims);
        for (g, w) in lgot.iter().zip(&lwant) {
            assert!((g - w).abs() < 1e-9, "{lgot:?} vs {lwant:?}");
        }
    }

    #[test]
    fn elbow_rule() {
        assert_eq!(elbow(&[0.5, 0.04, 0.03, 0.02]), 2);
        assert_eq!(elbow(&[0.016, 0.0004, 0.0004]), 2); // a long strip: small but clear
        assert_eq!(elbow(&[0.004, 0.0, 0.0]), 1); // below the floor
        assert_eq!(elbow(&[0.6, 0.3, 0.1, 0.0]), 4);
        assert_eq!(elbow(&[0.6, 0.3, 0.1, 0.06]), 3);
        assert_eq!(elbow(&[]), 0);
    }
}
