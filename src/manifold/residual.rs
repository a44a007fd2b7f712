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

/// Sums of one row's pairs: count, Σx, Σx², then per dimension Σy, Σy², Σxy.
fn row_sums(
    d_row: &[f32],
    yi: &[f64],
    y: &[f64],
    dims: usize,
    cols: impl Iterator<Item = usize>,
) -> Vec<f64> {
    let mut acc = vec![0f64; 3 + 3 * dims];
    let mut e2 = vec![0f64; dims];
    for j in cols {
        let x = d_row[j] as f64;
        let yj = &y[j * dims..(j + 1) * dims];
        let mut s = 0f64;
        for k in 0..dims {
            let t = yi[k] - yj[k];
            s += t * t;
            e2[k] = s;
        }
        acc[0] += 1.0;
        acc[1] += x;
        acc[2] += x * x;
        for k in 0..dims {
            let e = e2[k].sqrt();
            acc[3 + 3 * k] += e;
            acc[4 + 3 * k] += e * e;
            acc[5 + 3 * k] += x * e;
        }
    }
    acc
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
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| row_sums(d.row(i), &y[i * dims..(i + 1) * dims], y, dims, i + 1..n))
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
    let rows: Vec<Vec<f64>> = (0..to_nodes.rows)
        .into_par_iter()
        .map(|l| {
            let me = landmarks[l];
            row_sums(
                to_nodes.row(l),
                &y[me * dims..(me + 1) * dims],
                y,
                dims,
                (0..n).filter(move |&j| j != me),
            )
        })
        .collect();
    finish(rows, dims)
}

#[cfg(test)]
mod tests {
    use super::*;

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
