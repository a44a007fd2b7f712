//! The eigensolve's inner loop: rows of the strict upper triangle of a symmetric `f32`
//! distance matrix `D` applied to a vector as `(D∘D) x`, in `f64`.
//!
//! Each entry `q = d_ij^2` (exact in `f64`: a 24-bit mantissa squared) adds `q x_j` to
//! `y_i` and `q x_i` to `y_j`. Rows are taken [`ROWS`] (8) at a time, so every load and
//! store of `x_j` and `y_j` serves eight entries, and the columns four at a time in `f64`
//! lanes: with AVX2 and FMA (`pulp`'s `V3`, chosen at run time) one chunk of 4 columns x 8
//! rows is 8 `f32` loads, 8 widenings, 8 squares and 16 fused multiply-adds (office, 65
//! products: 0.37 s CPU with 8 rows, 0.44 s with 4, 0.41 s with 16). Without them a portable
//! loop does the same sums in the same order with a separate multiply and add, so its
//! results may differ from the vector path's in the last bits (relative 1e-16 per sum).
//!
//! No `unsafe`: `pulp`'s safe wrappers of the intrinsics, and plain slices.

use pulp::{f32x4, f64x4};

/// Rows processed together.
pub(super) const ROWS: usize = 8;

/// Rows `rows` of the strict upper triangle of the symmetric `n x n` matrix `data`
/// (row-major) applied to `x`: returns the length-`n` vector of their contributions,
/// `acc[i] = sum_{j > i} q_ij x_j` for `i` in `rows` plus `acc[j] += q_ij x_i` for every
/// `j > i`.
///
/// # Panics
/// If `data` is not `n x n` with `n = x.len()`, or `rows` runs past `n`.
pub(super) fn upper_rows(data: &[f32], x: &[f64], rows: std::ops::Range<usize>) -> Vec<f64> {
    let n = x.len();
    assert_eq!(data.len(), n * n, "an n x n matrix");
    assert!(rows.end <= n, "rows within the matrix");
    let mut acc = vec![0f64; n];
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = pulp::x86::V3::try_new() {
        simd.vectorize(Upper {
            simd,
            data,
            x,
            rows,
            acc: &mut acc,
        });
        return acc;
    }
    upper_portable(data, x, rows, &mut acc);
    acc
}

#[cfg(target_arch = "x86_64")]
struct Upper<'a> {
    simd: pulp::x86::V3,
    data: &'a [f32],
    x: &'a [f64],
    rows: std::ops::Range<usize>,
    acc: &'a mut [f64],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Upper<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let Upper {
            simd,
            data,
            x,
            rows,
            acc,
        } = self;
        let mut i = rows.start;
        while i + ROWS <= rows.end {
            let (r, xi, mut s, j0, body) = block(data, x, i, acc);
            let (xc, xt) = pulp::as_arrays::<4, f64>(&x[j0..]);
            let (ac, at) = pulp::as_arrays_mut::<4, f64>(&mut acc[j0..]);
            let rc: [&[[f32; 4]]; ROWS] =
                std::array::from_fn(|k| pulp::as_arrays::<4, f32>(&r[k][j0..]).0);
            let xs: [f64x4; ROWS] = std::array::from_fn(|k| simd.splat_f64x4(xi[k]));
            let mut sv = [simd.splat_f64x4(0.0); ROWS];
            for (c, (xj, aj)) in xc.iter().zip(ac.iter_mut()).enumerate() {
                let xj: f64x4 = pulp::cast(*xj);
                let mut a: f64x4 = pulp::cast(*aj);
                for k in 0..ROWS {
                    let d = simd.convert_f32x4_to_f64x4(pulp::cast::<[f32; 4], f32x4>(rc[k][c]));
                    let q = simd.mul_f64x4(d, d);
                    sv[k] = simd.mul_add_f64x4(q, xj, sv[k]);
                    a = simd.mul_add_f64x4(q, xs[k], a);
                }
                *aj = pulp::cast(a);
            }
            for (t, (xj, aj)) in xt.iter().zip(at.iter_mut()).enumerate() {
                let j = j0 + body + t;
                let mut a = *aj;
                for k in 0..ROWS {
                    let d = r[k][j] as f64;
                    let q = d * d;
                    s[k] = q.mul_add(*xj, s[k]);
                    a = q.mul_add(xi[k], a);
                }
                *aj = a;
            }
            for k in 0..ROWS {
                let v: [f64; 4] = pulp::cast(sv[k]);
                acc[i + k] += ((v[0] + v[1]) + (v[2] + v[3])) + s[k];
            }
            i += ROWS;
        }
        last_rows(data, x, i..rows.end, acc);
    }
}

/// The block of `ROWS` rows at `i`, as both paths start it: the rows, their entries of `x`,
/// each row's partial sum over the entries among the rows ([`corner`], its column
/// contributions added into `acc`), the first column after the block, and how many columns
/// from there fill whole chunks of 4.
#[inline(always)]
fn block<'d>(
    data: &'d [f32],
    x: &[f64],
    i: usize,
    acc: &mut [f64],
) -> ([&'d [f32]; ROWS], [f64; ROWS], [f64; ROWS], usize, usize) {
    let n = x.len();
    let r: [&[f32]; ROWS] = std::array::from_fn(|k| &data[(i + k) * n..(i + k + 1) * n]);
    let xi = std::array::from_fn(|k| x[i + k]);
    let s = corner(&r, x, i, acc);
    let j0 = i + ROWS;
    (r, xi, s, j0, (n - j0) / 4 * 4)
}

/// The entries among `ROWS` rows starting at `i` (columns `i + 1 .. i + ROWS`): added into
/// `acc` for the columns; returns each row's partial sum.
#[inline(always)]
fn corner(r: &[&[f32]; ROWS], x: &[f64], i: usize, acc: &mut [f64]) -> [f64; ROWS] {
    let mut s = [0f64; ROWS];
    for a in 0..ROWS {
        for b in a + 1..ROWS {
            let d = r[a][i + b] as f64;
            let q = d * d;
            s[a] += q * x[i + b];
            acc[i + b] += q * x[i + a];
        }
    }
    s
}

/// Rows one at a time (the last `< ROWS` rows of a block), scalar.
#[inline(always)]
fn last_rows(data: &[f32], x: &[f64], rows: std::ops::Range<usize>, acc: &mut [f64]) {
    let n = x.len();
    for i in rows {
        let row = &data[i * n..(i + 1) * n];
        let mut s = 0f64;
        for j in i + 1..n {
            let d = row[j] as f64;
            let q = d * d;
            s += q * x[j];
            acc[j] += q * x[i];
        }
        acc[i] += s;
    }
}

/// The portable path: the sums of the vector path (4 lanes per row, the same order), with
/// a separate multiply and add.
fn upper_portable(data: &[f32], x: &[f64], rows: std::ops::Range<usize>, acc: &mut [f64]) {
    let n = x.len();
    let mut i = rows.start;
    while i + ROWS <= rows.end {
        let (r, xi, mut s, j0, body) = block(data, x, i, acc);
        let mut sv = [[0f64; 4]; ROWS];
        for c in (j0..j0 + body).step_by(4) {
            for (l, j) in (c..c + 4).enumerate() {
                let mut a = acc[j];
                for k in 0..ROWS {
                    let d = r[k][j] as f64;
                    let q = d * d;
                    sv[k][l] += q * x[j];
                    a += q * xi[k];
                }
                acc[j] = a;
            }
        }
        for j in j0 + body..n {
            let mut a = acc[j];
            for k in 0..ROWS {
                let d = r[k][j] as f64;
                let q = d * d;
                s[k] += q * x[j];
                a += q * xi[k];
            }
            acc[j] = a;
        }
        for k in 0..ROWS {
            let v = sv[k];
            acc[i + k] += ((v[0] + v[1]) + (v[2] + v[3])) + s[k];
        }
        i += ROWS;
    }
    last_rows(data, x, i..rows.end, acc);
}

/// `dist[t] = min(dist[t], d + row[t])` for every `t` (the geodesic stage's pass over a
/// finished row): 8 lanes of `f32` with AVX2, every entry stored (a conditional store is a
/// masked store, which is slow on some CPUs). A sum and a minimum round the same on every
/// path.
///
/// # Panics
/// If `dist` and `row` differ in length.
pub(super) fn min_plus(dist: &mut [f32], d: f32, row: &[f32]) {
    assert_eq!(dist.len(), row.len(), "a row of the same length");
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = pulp::x86::V3::try_new() {
        simd.vectorize(MinPlus { simd, dist, d, row });
        return;
    }
    for (x, &r) in dist.iter_mut().zip(row) {
        *x = x.min(d + r);
    }
}

#[cfg(target_arch = "x86_64")]
struct MinPlus<'a> {
    simd: pulp::x86::V3,
    dist: &'a mut [f32],
    d: f32,
    row: &'a [f32],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for MinPlus<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let MinPlus { simd, dist, d, row } = self;
        let (dc, dt) = pulp::as_arrays_mut::<8, f32>(dist);
        let (rc, rt) = pulp::as_arrays::<8, f32>(row);
        let dv = simd.splat_f32x8(d);
        for (x, r) in dc.iter_mut().zip(rc) {
            let v = simd.add_f32x8(dv, pulp::cast(*r));
            *x = pulp::cast(simd.min_f32x8(v, pulp::cast(*x)));
        }
        for (x, &r) in dt.iter_mut().zip(rt) {
            *x = x.min(d + r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The oracle: the full symmetric product, entry by entry.
    fn dense(data: &[f32], x: &[f64], rows: std::ops::Range<usize>) -> Vec<f64> {
        let n = x.len();
        let mut y = vec![0f64; n];
        for i in rows {
            for j in i + 1..n {
                let q = (data[i * n + j] as f64).powi(2);
                y[i] += q * x[j];
                y[j] += q * x[i];
            }
        }
        y
    }

    #[test]
    fn upper_rows_match_the_entrywise_product() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in [1usize, 2, 5, 8, 13, 37, 64] {
            let mut data = vec![0f32; n * n];
            for i in 0..n {
                for j in i + 1..n {
                    let v = rng.random_range(0.0f32..1e5);
                    data[i * n + j] = v;
                    data[j * n + i] = v;
                }
            }
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            for rows in [0..n, 0..n / 2, n / 3..n, n / 2..n / 2 + 1] {
                let want = dense(&data, &x, rows.clone());
                let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                let got = upper_rows(&data, &x, rows.clone());
                let mut port = vec![0f64; n];
                upper_portable(&data, &x, rows.clone(), &mut port);
                for j in 0..n {
                    assert!(
                        (got[j] - want[j]).abs() <= 1e-12 * scale,
                        "n {n} {rows:?} {j}"
                    );
                    assert!(
                        (port[j] - want[j]).abs() <= 1e-12 * scale,
                        "n {n} {rows:?} {j}"
                    );
                }
            }
        }
    }
}
