//! The pose-projection ("actuator") representation (thesis ch. 5, "actuator manifold"):
//! the joint angles as a vector, wrapping joints as a point on the unit circle
//! `(cos q, sin q)`, limited angles in radians as they are, linear parameters as they are,
//! randomly projected to many dimensions (a Gaussian matrix, seeded) and compared by L2.
//!
//! The features keep the pose metric's local scale: a small turn `dq` (radians) of a
//! wrapping joint moves its `(cos, sin)` point by the chord `2 sin(dq / 2) ~ dq`, the same as
//! a limited joint's radian value, while `179` and `-179` degrees of a wrapping joint are 2
//! degrees apart. The projection preserves squared distances in expectation and, by the
//! Johnson-Lindenstrauss lemma, every pairwise distance within `1 +- eps` with high
//! probability once the dimension is about `8 ln(n) / eps^2`.

use crate::imageset::pose::PoseParam;
use crate::matrix::F32Rows;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;
use rayon::prelude::*;

use super::ProjectionError;

/// Number of feature values of a pose under `params`: 2 per wrapping angle, 1 otherwise.
pub fn feature_dim(params: &[PoseParam]) -> usize {
    params
        .iter()
        .map(|p| if p.is_angle() && p.wraps { 2 } else { 1 })
        .sum()
}

/// The feature vector of one pose (see the module documentation), appended to `out`.
pub fn pose_features(params: &[PoseParam], pose: &[f64], out: &mut Vec<f64>) {
    for (p, &v) in params.iter().zip(pose) {
        if p.is_angle() && p.wraps {
            let r = p.to_radians(v);
            out.extend([r.cos(), r.sin()]);
        } else {
            out.push(p.to_radians(v));
        }
    }
}

/// Projects every pose of `values` (row-major, `params.len()` per pose) to `dims` values:
/// `f(pose) R` with `R` a `feature_dim x dims` matrix of independent N(0, 1/dims) entries
/// drawn row by row from `ChaCha8Rng::seed_from_u64(seed)`. The products are summed in
/// `f64` in a fixed order (the same bytes on every CPU).
///
/// # Errors
/// [`ProjectionError::ZeroDim`] for no parameters or `dims == 0`;
/// [`ProjectionError::NonFinite`] naming the first pose value that is NaN or infinite.
///
/// # Complexity
/// O(n feature_dim dims) time, O(n dims) output.
pub fn project_poses(
    params: &[PoseParam],
    values: &[f64],
    dims: usize,
    seed: u64,
) -> Result<F32Rows, ProjectionError> {
    let fd = feature_dim(params);
    if fd == 0 || dims == 0 {
        return Err(ProjectionError::ZeroDim {
            input_dim: fd,
            output_dim: dims,
        });
    }
    let p = params.len();
    if let Some(at) = values.iter().position(|v| !v.is_finite()) {
        return Err(ProjectionError::NonFinite {
            row: at / p,
            col: at % p,
            value: values[at] as f32,
        });
    }
    let normal = Normal::new(0.0f64, (1.0 / dims as f64).sqrt())
        .expect("standard deviation is finite and positive");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let matrix: Vec<f64> = (0..fd * dims).map(|_| rng.sample(normal)).collect();
    let n = values.len() / p;
    let mut out = vec![0f32; n * dims];
    out.par_chunks_mut(dims).enumerate().for_each(|(i, dst)| {
        let mut f = Vec::with_capacity(fd);
        pose_features(params, &values[i * p..(i + 1) * p], &mut f);
        for (m, o) in dst.iter_mut().enumerate() {
            let mut s = 0f64;
            for (d, &x) in f.iter().enumerate() {
                s += x * matrix[d * dims + m];
            }
            *o = s as f32;
        }
    });
    Ok(F32Rows::new(n, dims, out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imageset::pose::ParamKind;
    use crate::kernels::Metric;
    use crate::repr::F32L2;

    fn joint(name: &str, wraps: bool) -> PoseParam {
        PoseParam {
            name: name.into(),
            kind: ParamKind::Degrees,
            wraps,
            limits: if wraps { None } else { Some([-135.0, 135.0]) },
        }
    }

    fn features(params: &[PoseParam], pose: &[f64]) -> Vec<f64> {
        let mut f = Vec::new();
        pose_features(params, pose, &mut f);
        f
    }

    fn l2(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn distances_stay_within_the_jl_bound_on_random_poses() {
        let params = vec![joint("q1_deg", true), joint("q2_deg", false), {
            let mut p = PoseParam::from_name("x");
            p.limits = Some([-1.0, 1.0]);
            p.wraps = false;
            p
        }];
        let n = 200;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let values: Vec<f64> = (0..n)
            .flat_map(|_| {
                [
                    rng.random_range(-180.0..180.0),
                    rng.random_range(-135.0..135.0),
                    rng.random_range(-1.0..1.0),
                ]
            })
            .collect();
        let dims = 1000;
        let rows = project_poses(&params, &values, dims, 3).unwrap();
        let metric = F32L2::new(&rows).unwrap();
        // JL: ||f R|| / ||f|| within 1 +- eps for eps = sqrt(8 ln n / dims) (0.46 here is
        // loose; a 1000-dim Gaussian projection keeps every pair of 200 within ~0.2).
        let eps = (8.0 * (n as f64).ln() / dims as f64).sqrt();
        let mut worst = 0f64;
        for i in 0..n {
            for j in i + 1..n {
                let exact = l2(
                    &features(&params, &values[i * 3..i * 3 + 3]),
                    &features(&params, &values[j * 3..j * 3 + 3]),
                );
                let got = metric.distance(i, j) as f64;
                let ratio = got / exact;
                worst = worst.max((ratio - 1.0).abs());
                assert!(
                    (1.0 - eps..=1.0 + eps).contains(&ratio),
                    "pair {i},{j}: {got} vs {exact}"
                );
            }
        }
        assert!(worst < 0.25, "worst relative error {worst}");
        // Deterministic: the same seed gives the same bytes, another seed another matrix.
        assert_eq!(project_poses(&params, &values, dims, 3).unwrap(), rows);
        assert_ne!(project_poses(&params, &values, dims, 4).unwrap(), rows);
    }

    #[test]
    fn a_wrapping_joint_is_close_across_the_seam_a_limited_one_is_not() {
        let wrap = [joint("q1_deg", true)];
        let a = features(&wrap, &[179.0]);
        let b = features(&wrap, &[-179.0]);
        let c = features(&wrap, &[177.0]);
        let two_deg = 2f64.to_radians();
        assert!((l2(&a, &b) - 2.0 * (two_deg / 2.0).sin()).abs() < 1e-12);
        assert!((l2(&a, &b) - l2(&a, &c)).abs() < 1e-12);
        let lim = [joint("q1_deg", false)];
        let a = features(&lim, &[134.0]);
        let b = features(&lim, &[-134.0]);
        assert!((l2(&a, &b) - 268f64.to_radians()).abs() < 1e-12);
        // Small turns: chord ~ arc, so wrapping and limited joints share a scale.
        let d = l2(&features(&wrap, &[10.0]), &features(&wrap, &[11.0]));
        let e = l2(&features(&lim, &[10.0]), &features(&lim, &[11.0]));
        assert!((d / e - 1.0).abs() < 1e-4, "{d} vs {e}");
        // Through the projection too.
        let rows = project_poses(&wrap, &[179.0, -179.0, 0.0], 1000, 1).unwrap();
        let m = F32L2::new(&rows).unwrap();
        assert!(m.distance(0, 1) < 0.05 && m.distance(0, 2) > 1.5);
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = [joint("q1_deg", true)];
        assert!(matches!(
            project_poses(&p, &[1.0], 0, 0),
            Err(ProjectionError::ZeroDim { .. })
        ));
        let e = project_poses(&p, &[1.0, f64::NAN], 8, 0).unwrap_err();
        assert!(
            matches!(e, ProjectionError::NonFinite { row: 1, col: 0, .. }),
            "{e}"
        );
    }
}
