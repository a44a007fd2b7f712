//! The manifold module against independent oracles: faer's dense symmetric eigensolver,
//! MDS of points on a known plane, a Swiss roll with known geodesics, a circle that needs
//! two dimensions, landmark against exact Isomap, a disconnected graph and bad input.
#![cfg(feature = "manifold")]

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::manifold::geodesic::{self, DistanceMatrix};
use visual_roadmap::manifold::{self, IsomapParams, Landmarks, ManifoldError, mds};

/// Brute-force symmetric k-NN graph of points (Euclidean weights).
fn knn_graph(points: &[Vec<f64>], k: usize) -> Graph {
    let n = points.len();
    let mut edges = Vec::new();
    for i in 0..n {
        let mut d: Vec<(f64, usize)> = (0..n)
            .filter(|&j| j != i)
            .map(|j| (euclid(&points[i], &points[j]), j))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(w, j) in d.iter().take(k) {
            edges.push((i as NodeId, j as NodeId, w as f32));
        }
    }
    Graph::from_edges(n, &edges).unwrap()
}

fn euclid(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn distance_matrix(points: &[Vec<f64>]) -> DistanceMatrix {
    let n = points.len();
    let mut data = vec![0f32; n * n];
    for i in 0..n {
        for j in 0..n {
            data[i * n + j] = euclid(&points[i], &points[j]) as f32;
        }
    }
    DistanceMatrix {
        rows: n,
        cols: n,
        data,
    }
}

/// Procrustes correlation (rotation, reflection and scale allowed) between two `n x d`
/// row-major point sets: sum of singular values of the centred cross-covariance over the
/// product of the norms. 1 = identical up to a similarity transform.
fn procrustes(a: &[f64], b: &[f64], d: usize) -> f64 {
    let n = a.len() / d;
    let centre = |x: &[f64]| {
        let mut m = vec![0f64; d];
        for i in 0..n {
            for k in 0..d {
                m[k] += x[i * d + k] / n as f64;
            }
        }
        Mat::from_fn(n, d, |i, k| x[i * d + k] - m[k])
    };
    let (ca, cb) = (centre(a), centre(b));
    let cross = ca.transpose() * &cb;
    let s = cross.singular_values().unwrap();
    s.iter().sum::<f64>() / (ca.norm_l2() * cb.norm_l2())
}

/// The oracle: B = -1/2 J D² J built entry by entry, all eigenpairs by faer's dense solver.
fn dense_oracle(d: &DistanceMatrix) -> (Vec<f64>, Mat<f64>) {
    let n = d.rows;
    let sq = Mat::from_fn(n, n, |i, j| (d.get(i, j) as f64).powi(2));
    let j = Mat::from_fn(n, n, |a, b| if a == b { 1.0 } else { 0.0 } - 1.0 / n as f64);
    let b = (&j * &sq * &j) * faer::Scale(-0.5);
    let evd = b.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let vals: Vec<f64> = (0..n).rev().map(|i| evd.S().column_vector()[i]).collect();
    let vecs = Mat::from_fn(n, n, |r, c| evd.U()[(r, n - 1 - c)]);
    (vals, vecs)
}

fn check_against_dense(d: &DistanceMatrix, count: usize) {
    let n = d.rows;
    let got = mds::top_eigenpairs(d, count).unwrap();
    let (vals, vecs) = dense_oracle(d);
    let scale = vals[0].abs().max(vals[n - 1].abs());
    for k in 0..count {
        assert!(
            (got.values[k] - vals[k]).abs() < 1e-7 * scale,
            "eigenvalue {k}: {} vs dense {}",
            got.values[k],
            vals[k]
        );
        // Eigenvectors agree up to sign where the eigenvalue is simple.
        let gap = (vals[k] - vals[k + 1]).abs().min(if k > 0 {
            (vals[k - 1] - vals[k]).abs()
        } else {
            f64::INFINITY
        });
        if gap > 1e-3 * scale {
            let dot: f64 = (0..n).map(|i| got.vectors[k * n + i] * vecs[(i, k)]).sum();
            assert!(
                (dot.abs() - 1.0).abs() < 1e-6,
                "eigenvector {k}: |dot| = {}",
                dot.abs()
            );
        }
    }
}

#[test]
fn partial_eigensolver_matches_a_full_dense_decomposition() {
    // Geodesics of a k-NN graph of 3-D points: non-Euclidean, with negative eigenvalues.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pts: Vec<Vec<f64>> = (0..300)
        .map(|_| (0..3).map(|_| rng.random::<f64>()).collect())
        .collect();
    let d = geodesic::all_pairs(&knn_graph(&pts, 6));
    check_against_dense(&d, 6);
}

#[test]
fn largest_algebraic_pairs_of_a_non_euclidean_ring() {
    // Geodesics of a ring graph: the double-centred matrix has a negative eigenvalue for
    // every even Fourier mode, as large as a quarter of the top one; only the odd modes
    // may come back.
    let n = 201u32;
    let edges: Vec<_> = (0..n).map(|i| (i, (i + 1) % n, 1.0)).collect();
    let d = geodesic::all_pairs(&Graph::from_edges(n as usize, &edges).unwrap());
    let (vals, _) = dense_oracle(&d);
    assert!(
        vals[n as usize - 1] < -0.2 * vals[0],
        "the test needs a strongly negative spectrum"
    );
    check_against_dense(&d, 6);
    let got = mds::top_eigenpairs(&d, 6).unwrap();
    assert!(got.values.iter().all(|&v| v > 0.0), "{:?}", got.values);
}

#[test]
fn mds_recovers_points_on_a_known_plane() {
    // 2-D points (a 3 x 1 rectangle) placed on a tilted plane in 5-D.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let u = [0.6, 0.0, 0.8, 0.0, 0.0];
    let v = [0.0, 1.0 / 2f64.sqrt(), 0.0, 1.0 / 2f64.sqrt(), 0.0];
    let plane: Vec<(f64, f64)> = (0..150)
        .map(|_| (3.0 * rng.random::<f64>(), rng.random::<f64>()))
        .collect();
    let pts: Vec<Vec<f64>> = plane
        .iter()
        .map(|&(a, b)| (0..5).map(|k| 1.0 + a * u[k] + b * v[k]).collect())
        .collect();
    let d = distance_matrix(&pts);
    let e = mds::top_eigenpairs(&d, 3).unwrap();
    assert!(e.values[2].abs() < 1e-4 * e.values[0], "{:?}", e.values);
    let y = mds::coordinates(&e, 2);
    // The embedding reproduces every distance of the plane.
    for i in 0..150 {
        for j in 0..150 {
            let truth =
                ((plane[i].0 - plane[j].0).powi(2) + (plane[i].1 - plane[j].1).powi(2)).sqrt();
            let got = euclid(&y[i * 2..i * 2 + 2], &y[j * 2..j * 2 + 2]);
            assert!((got - truth).abs() < 1e-4, "pair {i} {j}: {got} vs {truth}");
        }
    }
    // Isomap on the complete graph (geodesics = straight lines): two dimensions.
    let mut edges = Vec::new();
    for i in 0..150u32 {
        for j in i + 1..150 {
            edges.push((i, j, d.get(i as usize, j as usize)));
        }
    }
    let g = Graph::from_edges(150, &edges).unwrap();
    let iso = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 4,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        iso.residual_variance[0] > 0.02,
        "{:?}",
        iso.residual_variance
    );
    assert!(
        iso.residual_variance[1] < 1e-6,
        "{:?}",
        iso.residual_variance
    );
    assert_eq!(iso.dof, 2);
    let truth: Vec<f64> = plane.iter().flat_map(|&(a, b)| [a, b]).collect();
    let emb2: Vec<f64> = (0..150).flat_map(|i| iso.point(i)[..2].to_vec()).collect();
    assert!(procrustes(&truth, &emb2, 2) > 0.99999);
}

/// A Swiss roll: (t, h) with t in [1.5 pi, 4.5 pi], points (t cos t, h, t sin t). Its
/// intrinsic coordinates are (arc length s(t), h), s(t) = (t sqrt(1+t^2) + asinh t) / 2.
fn swiss_roll(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let arc = |t: f64| 0.5 * (t * (1.0 + t * t).sqrt() + t.asinh());
    let mut pts = Vec::new();
    let mut intrinsic = Vec::new();
    for _ in 0..n {
        let t = 1.5 * std::f64::consts::PI * (1.0 + 2.0 * rng.random::<f64>());
        let h = 21.0 * rng.random::<f64>();
        pts.push(vec![t * t.cos(), h, t * t.sin()]);
        intrinsic.extend([arc(t), h]);
    }
    (pts, intrinsic)
}

#[test]
fn swiss_roll_geodesics_and_embedding() {
    let n = 1200;
    let (pts, truth) = swiss_roll(n, 3);
    let g = knn_graph(&pts, 10);
    assert!(g.components(None).is_connected());
    // Graph geodesics approach the true ones (the unrolled plane's straight lines) from
    // above; far pairs agree within a few per cent.
    let d = geodesic::all_pairs(&g);
    let (mut rel, mut count) = (0f64, 0usize);
    for i in (0..n).step_by(7) {
        for j in (0..n).step_by(5) {
            let t = euclid(&truth[i * 2..i * 2 + 2], &truth[j * 2..j * 2 + 2]);
            if t > 10.0 {
                let got = d.get(i, j) as f64;
                assert!(got > 0.99 * t, "pair {i} {j}: graph {got} < true {t}");
                rel += (got - t) / t;
                count += 1;
            }
        }
    }
    assert!(
        rel / (count as f64) < 0.06,
        "mean relative excess {}",
        rel / count as f64
    );

    let iso = manifold::isomap(&g, &IsomapParams::default()).unwrap();
    assert_eq!(iso.dof, 2, "{:?}", iso.residual_variance);
    assert!(
        iso.residual_variance[1] < 0.02,
        "{:?}",
        iso.residual_variance
    );
    let emb2: Vec<f64> = (0..n).flat_map(|i| iso.point(i)[..2].to_vec()).collect();
    let p = procrustes(&truth, &emb2, 2);
    assert!(
        p > 0.99,
        "Procrustes correlation with the unrolled roll: {p}"
    );
}

#[test]
fn a_circle_needs_two_dimensions() {
    let n = 400;
    let pts: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            vec![a.cos(), a.sin()]
        })
        .collect();
    let g = knn_graph(&pts, 4);
    let iso = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 4,
            ..Default::default()
        },
    )
    .unwrap();
    let rv = &iso.residual_variance;
    assert!(rv[0] > 0.2, "one dimension cannot hold a circle: {rv:?}");
    assert!(rv[1] < 0.05, "{rv:?}");
    assert_eq!(iso.dof, 2);
    // The 2-D embedding is a circle: every point at the same radius.
    let radii: Vec<f64> = (0..n)
        .map(|i| euclid(&iso.point(i)[..2], &[0.0, 0.0]))
        .collect();
    let mean = radii.iter().sum::<f64>() / n as f64;
    assert!(radii.iter().all(|r| (r - mean).abs() < 0.02 * mean));
}

#[test]
fn landmark_isomap_agrees_with_exact() {
    let n = 2000;
    let (pts, truth) = swiss_roll(n, 5);
    let g = knn_graph(&pts, 10);
    let exact = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 4,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(exact.landmarks.is_none());
    let lm = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 4,
            landmarks: Landmarks::Count(150),
            seed: 9,
        },
    )
    .unwrap();
    let chosen = lm.landmarks.as_ref().unwrap();
    assert_eq!(chosen.len(), 150);
    let mut unique = chosen.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), 150);
    for (a, b) in exact.residual_variance.iter().zip(&lm.residual_variance) {
        assert!(
            (a - b).abs() < 0.02,
            "exact {:?} landmark {:?}",
            exact.residual_variance,
            lm.residual_variance
        );
    }
    assert_eq!(lm.dof, exact.dof);
    let e2: Vec<f64> = (0..n).flat_map(|i| exact.point(i)[..2].to_vec()).collect();
    let l2: Vec<f64> = (0..n).flat_map(|i| lm.point(i)[..2].to_vec()).collect();
    assert!(procrustes(&e2, &l2, 2) > 0.99);
    assert!(procrustes(&truth, &l2, 2) > 0.99);
    // Deterministic: same seed, same result.
    let again = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 4,
            landmarks: Landmarks::Count(150),
            seed: 9,
        },
    )
    .unwrap();
    assert_eq!(Isomap_eq(&again), Isomap_eq(&lm));
}

#[allow(non_snake_case)]
fn Isomap_eq(i: &manifold::Isomap) -> manifold::Isomap {
    let mut c = i.clone();
    c.times = Default::default();
    c
}

#[test]
fn embeds_the_largest_component_and_reports_it() {
    // A ring of 60 nodes and a separate path of 5.
    let mut edges: Vec<(NodeId, NodeId, f32)> = (0..60).map(|i| (i, (i + 1) % 60, 1.0)).collect();
    edges.extend((60..64).map(|i| (i, i + 1, 1.0)));
    let g = Graph::from_edges(65, &edges).unwrap();
    let iso = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 3,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(iso.nodes, (0..60).collect::<Vec<_>>());
    assert_eq!(iso.components, 2);
    assert_eq!(iso.total_nodes, 65);
    assert_eq!(iso.dof, 2);
}

#[test]
fn bad_input_is_a_typed_error() {
    let g = Graph::from_edges(2, &[(0, 1, 1.0)]).unwrap();
    assert_eq!(
        manifold::isomap(&g, &IsomapParams::default()),
        Err(ManifoldError::TooFewNodes {
            component: 2,
            total: 2
        })
    );
    let edges: Vec<_> = (0..9u32).map(|i| (i, i + 1, 1.0)).collect();
    let g = Graph::from_edges(10, &edges).unwrap();
    for bad in [0, 10, 50] {
        let e = manifold::isomap(
            &g,
            &IsomapParams {
                max_dims: bad,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(
            e,
            ManifoldError::MaxDims {
                max_dims: bad,
                limit: 9,
                nodes: 10
            }
        );
        assert!(e.to_string().contains("1..=9"), "{e}");
    }
    let e = manifold::isomap(
        &g,
        &IsomapParams {
            max_dims: 3,
            landmarks: Landmarks::Count(3),
            seed: 0,
        },
    )
    .unwrap_err();
    assert!(matches!(e, ManifoldError::LandmarkCount { .. }), "{e}");
}
