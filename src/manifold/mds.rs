//! Classical MDS (Torgerson): the top eigenpairs of the double-centred matrix
//! `B = -1/2 J D∘D J` of a distance matrix, matrix-free, and landmark MDS (de Silva and
//! Tenenbaum 2003).
//!
//! `B` is never formed: [`CentredGram`] applies it to a vector in one pass over the upper
//! triangle of the `f32` distances (`J x`, then `(D∘D) (J x)` in parallel row blocks, then
//! `J` again). faer's Krylov-Schur solver
//! [`faer::matrix_free::eigen::partial_self_adjoint_eigen`] returns the eigenpairs of largest
//! *magnitude*, but a double-centred geodesic matrix (not Euclidean) has large negative
//! eigenvalues; [`top_eigenpairs`] shifts `B` by a bound on its spectral radius
//! ([`spectral_bound`]: then every eigenvalue is >= 0 and the largest-magnitude ones are
//! the largest algebraic ones) and asks for a few more pairs than it needs. Its tolerance
//! is relative to that bound (an absolute one would ask for more digits than `f64` holds
//! when the eigenvalues are 1e11, as for pixel distances, and cost 85 products instead of
//! faer's minimum of 64 on the office roadmap).

use super::geodesic::DistanceMatrix;
use super::kernel;
use super::types::ManifoldError;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::LinOp;
use faer::matrix_free::eigen::{
    PartialEigenParams, partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch,
};
use faer::{Col, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `B + shift I` with `B = -1/2 J (D∘D) J` for a square distance matrix `D`, as a faer
/// linear operator.
#[derive(Debug)]
pub struct CentredGram<'a> {
    d: &'a DistanceMatrix,
    shift: f64,
    products: AtomicUsize,
}

impl<'a> CentredGram<'a> {
    /// The operator of a square distance matrix, with `shift` added to its diagonal.
    pub fn new(d: &'a DistanceMatrix, shift: f64) -> CentredGram<'a> {
        assert_eq!(d.rows, d.cols, "a square distance matrix");
        CentredGram {
            d,
            shift,
            products: AtomicUsize::new(0),
        }
    }

    /// How many vectors the operator has been applied to so far.
    pub fn products(&self) -> usize {
        self.products.load(Ordering::Relaxed)
    }

    /// `y = (B + shift I) x`.
    ///
    /// One pass over the upper triangle of `D` (the matrix is symmetric): each entry
    /// `q = d_ij^2` adds `q x_j` to `y_i` and `q x_i` to `y_j`, half the memory traffic of a
    /// full pass. The rows are cut into [`SPLITS`] blocks of equal triangle area, summed in
    /// parallel into one accumulator each and added in block order, so the result does not
    /// depend on the thread count or scheduling.
    pub fn apply_vec(&self, x: &[f64], y: &mut [f64]) {
        self.products.fetch_add(1, Ordering::Relaxed);
        let n = self.d.rows;
        let mean = x.iter().sum::<f64>() / n as f64;
        let xc: Vec<f64> = x.iter().map(|v| v - mean).collect();
        squared_product(self.d, &xc, y);
        let ymean = y.iter().sum::<f64>() / n as f64;
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = -0.5 * (*yi - ymean) + self.shift * xi;
        }
    }
}

/// `y = (D∘D) x` for a symmetric distance matrix `D` with a zero diagonal, from its strict
/// upper triangle: each entry `q = d_ij^2` adds `q x_j` to `y_i` and `q x_i` to `y_j`. The
/// rows are cut into [`SPLITS`] blocks of equal triangle area, summed in parallel into one
/// accumulator each and added in block order (deterministic). The rows of a block go
/// through the AVX2/FMA kernel of [`kernel::upper_rows`] (eight rows at a time).
fn squared_product(d: &DistanceMatrix, x: &[f64], y: &mut [f64]) {
    let n = d.rows;
    let bounds = triangle_splits(n);
    let parts: Vec<Vec<f64>> = bounds
        .par_windows(2)
        .map(|w| kernel::upper_rows(&d.data, x, w[0]..w[1]))
        .collect();
    y.fill(0.0);
    for p in &parts {
        for (yi, v) in y.iter_mut().zip(p) {
            *yi += v;
        }
    }
}

/// Number of row blocks of a symmetric product (fixed: deterministic sums).
const SPLITS: usize = 16;

/// Row boundaries `0 = b_0 <= .. <= b_SPLITS = n` cutting the strict upper triangle of an
/// `n x n` matrix into blocks of about equal area.
fn triangle_splits(n: usize) -> Vec<usize> {
    let total = n as f64 * (n as f64 - 1.0) / 2.0;
    let mut b = vec![0usize];
    // Rows 0..r hold r (n - 1) - r (r - 1) / 2 entries: invert for each area fraction.
    for k in 1..SPLITS {
        let target = total * k as f64 / SPLITS as f64;
        let nf = n as f64;
        let a = nf - 0.5;
        let r = a - (a * a - 2.0 * target).max(0.0).sqrt();
        b.push((r.round() as usize).clamp(*b.last().unwrap(), n));
    }
    b.push(n);
    b
}

impl LinOp<f64> for CentredGram<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.d.rows
    }
    fn ncols(&self) -> usize {
        self.d.rows
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _s: &mut MemStack) {
        let mut out = out;
        let n = self.d.rows;
        let mut x = vec![0f64; n];
        let mut y = vec![0f64; n];
        for c in 0..rhs.ncols() {
            for (i, xi) in x.iter_mut().enumerate() {
                *xi = rhs[(i, c)];
            }
            self.apply_vec(&x, &mut y);
            for (i, yi) in y.iter().enumerate() {
                out[(i, c)] = *yi;
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s); // real symmetric
    }
}

/// Eigenpairs: `values[i]` with the unit eigenvector `vectors[i * n..(i + 1) * n]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Eigenpairs {
    /// Eigenvalues, descending.
    pub values: Vec<f64>,
    /// Row-major `values.len() x n` eigenvectors (one per row).
    pub vectors: Vec<f64>,
    /// Size n of the matrix.
    pub n: usize,
    /// Products of the operator with a vector the iterative solver took (0 for the dense
    /// solver).
    pub products: usize,
}

/// Below this size the dense solver is used (Krylov-Schur needs a subspace larger than the
/// pairs it keeps).
const DENSE_BELOW: usize = 64;

/// The `count` largest *algebraic* eigenpairs of `B = -1/2 J (D∘D) J`.
///
/// # Errors
/// [`ManifoldError::Eigensolver`] when the Krylov-Schur solver does not converge.
pub fn top_eigenpairs(d: &DistanceMatrix, count: usize) -> Result<Eigenpairs, ManifoldError> {
    top_eigenpairs_with(d, count, &SolverParams::default())
}

/// Settings of the iterative eigensolve (for experiments and tests; [`top_eigenpairs`]
/// uses the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverParams {
    /// Convergence tolerance on a Ritz pair's residual norm, relative to the spectral bound
    /// used as the shift.
    pub tolerance: f64,
    /// Extra pairs asked for beyond the wanted ones.
    pub extra: usize,
    /// Minimum and maximum Krylov subspace dimensions (0: faer's defaults).
    pub min_dim: usize,
    /// See `min_dim`.
    pub max_dim: usize,
    /// Shift by [`spectral_bound`] (else no shift: faer then returns the largest-magnitude
    /// pairs, which may be negative ones).
    pub shift: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            tolerance: 1e-10,
            extra: 6,
            min_dim: 0,
            max_dim: 0,
            shift: true,
        }
    }
}

/// [`top_eigenpairs`] with explicit solver settings.
///
/// # Errors
/// [`ManifoldError::Eigensolver`] when the Krylov-Schur solver does not converge.
pub fn top_eigenpairs_with(
    d: &DistanceMatrix,
    count: usize,
    sp: &SolverParams,
) -> Result<Eigenpairs, ManifoldError> {
    let n = d.rows;
    let count = count.min(n);
    if n < DENSE_BELOW {
        return Ok(dense_top(d, count));
    }
    // Shift by a bound on the spectral radius: B + rho I is positive
    // semi-definite, so its largest-magnitude eigenpairs are B's largest algebraic ones and
    // a few more than `count` suffice (the Krylov subspace is the same for any shift).
    let rho = spectral_bound(d);
    let shift = if sp.shift { rho } else { 0.0 };
    let ask = (count + sp.extra).min(n - 1);
    let op = CentredGram::new(d, shift);
    let (vals, vecs) = largest_magnitude(&op, ask, sp, sp.tolerance * rho)?;
    let mut order: Vec<usize> = (0..vals.len()).collect();
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let mut e = select(&vals, &vecs, &order[..count], n, shift);
    e.products = op.products();
    Ok(e)
}

/// An upper bound on the spectral radius of `B = -1/2 J (D∘D) J`: half the largest row
/// sum of `D∘D` (`||B|| <= ||J|| ||D∘D|| ||J|| / 2` with `||J|| = 1`, and the spectral
/// radius of a non-negative matrix is at most its largest row sum), from one product
/// `(D∘D) 1`. The shift of the solver's operator and the scale of its tolerance.
pub fn spectral_bound(d: &DistanceMatrix) -> f64 {
    let n = d.rows;
    let ones = vec![1f64; n];
    let mut sums = vec![0f64; n];
    squared_product(d, &ones, &mut sums);
    0.5 * sums.iter().fold(0f64, |m, &v| m.max(v))
}

fn select(vals: &[f64], vecs: &Mat<f64>, order: &[usize], n: usize, shift: f64) -> Eigenpairs {
    let mut vectors = Vec::with_capacity(order.len() * n);
    for &c in order {
        // Sign convention: the largest-magnitude entry of each vector is positive, so the
        // embedding is the same whatever sign the solver returns.
        let col: Vec<f64> = (0..n).map(|i| vecs[(i, c)]).collect();
        let big = col
            .iter()
            .fold(0f64, |m, &v| if v.abs() > m.abs() { v } else { m });
        let s = if big < 0.0 { -1.0 } else { 1.0 };
        vectors.extend(col.iter().map(|v| v * s));
    }
    Eigenpairs {
        values: order.iter().map(|&c| vals[c] - shift).collect(),
        vectors,
        n,
        products: 0,
    }
}

fn largest_magnitude(
    op: &CentredGram<'_>,
    count: usize,
    sp: &SolverParams,
    tol: f64,
) -> Result<(Vec<f64>, Mat<f64>), ManifoldError> {
    let n = op.nrows();
    let par = Par::rayon(0);
    let params = PartialEigenParams {
        min_dim: sp.min_dim,
        max_dim: sp.max_dim,
        ..PartialEigenParams::default()
    };
    let mut buf = MemBuffer::new(partial_self_adjoint_eigen_scratch(op, count, par, params));
    // A fixed pseudo-random start vector (deterministic; never the constant vector, which
    // double centring maps to zero).
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut v0 = Col::<f64>::zeros(n);
    for i in 0..n {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        v0[i] = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
    }
    let norm = v0.norm_l2();
    v0 /= norm;
    let mut vecs = Mat::<f64>::zeros(n, count);
    let mut vals = vec![0f64; count];
    let info = partial_self_adjoint_eigen(
        vecs.as_mut(),
        &mut vals,
        op,
        v0.as_ref(),
        tol,
        par,
        MemStack::new(&mut buf),
        params,
    );
    if info.n_converged_eigen < count {
        return Err(ManifoldError::Eigensolver {
            converged: info.n_converged_eigen,
            wanted: count,
            n,
        });
    }
    Ok((vals, vecs))
}

/// The dense matrix `B = -1/2 J (D∘D) J` (for small n and for tests).
pub fn dense_centred_gram(d: &DistanceMatrix) -> Mat<f64> {
    let n = d.rows;
    let sq = |i: usize, j: usize| {
        let v = d.get(i, j) as f64;
        v * v
    };
    let row_mean: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| sq(i, j)).sum::<f64>() / n as f64)
        .collect();
    let all_mean = row_mean.iter().sum::<f64>() / n as f64;
    Mat::from_fn(n, n, |i, j| {
        -0.5 * (sq(i, j) - row_mean[i] - row_mean[j] + all_mean)
    })
}

fn dense_top(d: &DistanceMatrix, count: usize) -> Eigenpairs {
    let n = d.rows;
    let b = dense_centred_gram(d);
    let evd = b
        .self_adjoint_eigen(faer::Side::Lower)
        .expect("the dense symmetric eigensolver converges on a finite matrix");
    let s = evd.S().column_vector();
    let vals: Vec<f64> = (0..n).map(|i| s[i]).collect();
    let vecs = evd.U().to_owned();
    let order: Vec<usize> = (0..n).rev().take(count).collect(); // ascending -> descending
    select(&vals, &vecs, &order, n, 0.0)
}

/// Classical MDS coordinates from eigenpairs: row-major `n x dims`, coordinate k of node i
/// = `sqrt(max(lambda_k, 0)) v_k[i]`.
pub fn coordinates(e: &Eigenpairs, dims: usize) -> Vec<f64> {
    let n = e.n;
    let mut y = vec![0f64; n * dims];
    for k in 0..dims.min(e.values.len()) {
        let s = e.values[k].max(0.0).sqrt();
        for i in 0..n {
            y[i * dims + k] = s * e.vectors[k * n + i];
        }
    }
    y
}

/// Landmark MDS triangulation (de Silva and Tenenbaum 2003): embeds every node from its
/// distances to the landmarks. `landmark_eig` are the eigenpairs of the landmarks' own
/// double-centred matrix, `to_nodes` the `m x n` landmark-to-node distances, `landmark_sq`
/// the `m x m` landmark distances. Returns row-major `n x dims` coordinates; dimensions
/// with a non-positive eigenvalue are 0.
pub fn triangulate(
    landmark_eig: &Eigenpairs,
    landmark_d: &DistanceMatrix,
    to_nodes: &DistanceMatrix,
    dims: usize,
) -> Vec<f64> {
    let m = landmark_d.rows;
    let n = to_nodes.cols;
    // Mean squared distance from each landmark to the landmarks (delta_mu).
    let mean: Vec<f64> = (0..m)
        .map(|l| {
            landmark_d
                .row(l)
                .iter()
                .map(|&v| (v as f64) * (v as f64))
                .sum::<f64>()
                / m as f64
        })
        .collect();
    // Pseudo-inverse rows v_k / sqrt(lambda_k).
    let kmax = dims.min(landmark_eig.values.len());
    let pinv: Vec<Vec<f64>> = (0..kmax)
        .map(|k| {
            let lam = landmark_eig.values[k];
            if lam > 0.0 {
                let s = lam.sqrt();
                (0..m)
                    .map(|l| landmark_eig.vectors[k * m + l] / s)
                    .collect()
            } else {
                vec![0.0; m]
            }
        })
        .collect();
    let mut y = vec![0f64; n * dims];
    // Blocks of nodes in parallel; each block walks the landmark rows contiguously.
    const BLOCK: usize = 256;
    y.par_chunks_mut(BLOCK * dims)
        .enumerate()
        .for_each(|(b, out)| {
            let j0 = b * BLOCK;
            let len = out.len() / dims;
            for l in 0..m {
                let row = &to_nodes.row(l)[j0..j0 + len];
                for (jj, &d) in row.iter().enumerate() {
                    let d = d as f64;
                    let delta = d * d - mean[l];
                    for (k, p) in pinv.iter().enumerate() {
                        out[jj * dims + k] += -0.5 * p[l] * delta;
                    }
                }
            }
        });
    y
}
