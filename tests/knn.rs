//! k-NN builders and distance kernels against independent oracles (brute force, scalar
//! reference, direct definitions).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::kernels::{Kernel, Metric};
use visual_roadmap::knn::{self, ApproxParams, KnnError, KnnLists};
use visual_roadmap::matrix::{F32Rows, U8Rows};
use visual_roadmap::repr::{F32L2, GaussianProjection, PixelL2, ProjectionError};

fn random_u8(n: usize, dim: usize, seed: u64) -> U8Rows {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    U8Rows::new(n, dim, (0..n * dim).map(|_| rng.random::<u8>()).collect())
}

fn random_f32(n: usize, dim: usize, seed: u64) -> F32Rows {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    F32Rows::new(
        n,
        dim,
        (0..n * dim)
            .map(|_| rng.random::<f32>() * 4.0 - 2.0)
            .collect(),
    )
}

/// Smooth image-like data: a soft coloured disc at a random position on a `side x side` RGB
/// image (a 2-DOF image manifold, like a mobile robot seen from above).
fn blobs(n: usize, side: usize, seed: u64) -> U8Rows {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(n * side * side * 3);
    for _ in 0..n {
        let cx = rng.random::<f32>() * side as f32;
        let cy = rng.random::<f32>() * side as f32;
        for y in 0..side {
            for x in 0..side {
                let r2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
                let v = (-r2 / (2.0 * 16.0)).exp();
                data.push((40.0 + 200.0 * v) as u8);
                data.push((40.0 + 120.0 * v) as u8);
                data.push((200.0 - 150.0 * v) as u8);
            }
        }
    }
    U8Rows::new(n, side * side * 3, data)
}

fn no_progress(_: u64) {}

#[test]
fn exact_equals_brute_force_on_random_pixels_every_kernel() {
    let rows = random_u8(300, 777, 1);
    let oracle = knn::brute_force(&PixelL2::with_kernel(&rows, Kernel::Scalar), 10).unwrap();
    for kernel in Kernel::available() {
        let m = PixelL2::with_kernel(&rows, kernel);
        assert_eq!(m.kernel(), kernel);
        assert_eq!(
            knn::exact(&m, 10, &no_progress).unwrap(),
            oracle,
            "{kernel:?}"
        );
    }
}

#[test]
fn exact_equals_brute_force_with_duplicates() {
    // 260 rows copied from 20 originals: many neighbours at distance exactly 0.
    let base = random_u8(20, 300, 2);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let data: Vec<u8> = (0..260)
        .flat_map(|_| base.row(rng.random_range(0..20)).to_vec())
        .collect();
    let rows = U8Rows::new(260, 300, data);
    let m = PixelL2::new(&rows);
    let oracle = knn::brute_force(&m, 15).unwrap();
    assert_eq!(knn::exact(&m, 15, &no_progress).unwrap(), oracle);
    // Index order among the zero-distance duplicates.
    for i in 0..260 {
        let d = oracle.distances(i);
        let nb = oracle.neighbors(i);
        for t in 1..15 {
            assert!(d[t - 1] < d[t] || (d[t - 1] == d[t] && nb[t - 1] < nb[t]));
        }
    }
}

#[test]
fn exact_equals_brute_force_with_exact_ties() {
    // Binary vectors of length 5: only 6 distinct distances among 200 rows.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let rows = U8Rows::new(
        200,
        5,
        (0..1000).map(|_| rng.random_range(0..2u8)).collect(),
    );
    let m = PixelL2::new(&rows);
    for k in [1, 7, 30] {
        assert_eq!(
            knn::exact(&m, k, &no_progress).unwrap(),
            knn::brute_force(&m, k).unwrap()
        );
    }
}

#[test]
fn exact_k1_and_k_n_minus_1_across_tiles() {
    // n = 150 spans two 128-row tiles.
    let rows = random_u8(150, 70, 5);
    let m = PixelL2::new(&rows);
    for k in [1, 149] {
        assert_eq!(
            knn::exact(&m, k, &no_progress).unwrap(),
            knn::brute_force(&m, k).unwrap()
        );
    }
}

#[test]
fn exact_equals_brute_force_on_f32_every_kernel() {
    let rows = random_f32(270, 131, 6);
    let oracle = knn::brute_force(&F32L2::with_kernel(&rows, Kernel::Scalar).unwrap(), 8).unwrap();
    for kernel in Kernel::available() {
        let m = F32L2::with_kernel(&rows, kernel).unwrap();
        assert_eq!(
            knn::exact(&m, 8, &no_progress).unwrap(),
            oracle,
            "{kernel:?}"
        );
    }
}

#[test]
fn exact_is_independent_of_thread_count_and_reports_progress() {
    let rows = random_u8(400, 64, 7);
    let m = PixelL2::new(&rows);
    let done = AtomicU64::new(0);
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let a = two
        .install(|| knn::exact(&m, 5, &|p| _ = done.fetch_add(p, Ordering::Relaxed)))
        .unwrap();
    assert_eq!(done.load(Ordering::Relaxed), knn::exact_progress_total(400));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one.install(|| knn::exact(&m, 5, &no_progress)).unwrap();
    assert_eq!(a, b);
}

/// Every SIMD pixel kernel gives exactly the scalar integer distance, through `block` and
/// `block_indexed`, for lengths around the 64-byte lanes and the 2,048-byte chunk.
#[test]
fn pixel_kernels_match_scalar_for_many_lengths() {
    let mut lengths = vec![
        1, 2, 15, 16, 17, 31, 32, 33, 63, 64, 65, 127, 129, 2047, 2048, 2049, 3000,
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    lengths.extend((0..6).map(|_| rng.random_range(1..3000)));
    for (t, &dim) in lengths.iter().enumerate() {
        let rows = random_u8(11, dim, 100 + t as u64);
        let scalar = PixelL2::with_kernel(&rows, Kernel::Scalar);
        for kernel in Kernel::available() {
            let m = PixelL2::with_kernel(&rows, kernel);
            let mut out = vec![0f32; 5 * 6];
            m.block(1..6, 5..11, &mut out);
            for a in 0..5 {
                for b in 0..6 {
                    let want = (scalar.squared(1 + a, 5 + b) as f64).sqrt() as f32;
                    assert_eq!(out[a * 6 + b], want, "{kernel:?} dim {dim}");
                }
            }
            let (ri, ci) = ([7u32, 0, 7, 3, 10], [2u32, 9, 0, 0, 4, 7, 1]);
            let mut out = vec![0f32; ri.len() * ci.len()];
            m.block_indexed(&ri, &ci, &mut out);
            for (a, &i) in ri.iter().enumerate() {
                for (b, &j) in ci.iter().enumerate() {
                    assert_eq!(
                        out[a * ci.len() + b],
                        scalar.distance(i as usize, j as usize)
                    );
                }
            }
        }
    }
}

/// All-255 against all-0 rows longer than a chunk: the largest possible products.
#[test]
fn pixel_kernels_exact_on_extreme_values_longer_than_a_chunk() {
    for dim in [2048, 3000] {
        let mut data = vec![255u8; dim * 3];
        data[dim..2 * dim].iter_mut().for_each(|x| *x = 0);
        let rows = U8Rows::new(3, dim, data);
        for kernel in Kernel::available() {
            let m = PixelL2::with_kernel(&rows, kernel);
            let mut out = vec![0f32; 9];
            m.block(0..3, 0..3, &mut out);
            let far = ((dim as u64 * 255 * 255) as f64).sqrt() as f32;
            assert_eq!(
                out,
                vec![0.0, far, 0.0, far, 0.0, far, 0.0, far, 0.0],
                "{kernel:?} dim {dim}"
            );
        }
    }
}

#[test]
fn f32_kernels_bit_identical_to_scalar() {
    for dim in [1, 5, 15, 16, 17, 33, 64, 100, 255, 256, 257, 2000] {
        let rows = random_f32(9, dim, dim as u64);
        let scalar = F32L2::with_kernel(&rows, Kernel::Scalar).unwrap();
        for kernel in Kernel::available() {
            let m = F32L2::with_kernel(&rows, kernel).unwrap();
            let mut out = vec![0f32; 9 * 9];
            m.block(0..9, 0..9, &mut out);
            let mut idx = vec![0f32; 2 * 3];
            m.block_indexed(&[8, 1], &[1, 8, 4], &mut idx);
            for i in 0..9 {
                for j in 0..9 {
                    let want = scalar.distance(i, j);
                    assert_eq!(
                        out[i * 9 + j].to_bits(),
                        want.to_bits(),
                        "{kernel:?} dim {dim}"
                    );
                    assert_eq!(m.distance(i, j).to_bits(), want.to_bits());
                }
            }
            assert_eq!(idx[2], scalar.distance(8, 4));
            assert_eq!(idx[3], scalar.distance(1, 1));
        }
        // Independent oracle: f64 sum of squares, close to the f32 value.
        let want = rows
            .row(2)
            .iter()
            .zip(rows.row(3))
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((scalar.distance(2, 3) as f64 - want).abs() <= 1e-5 * want.max(1.0));
    }
}

#[test]
fn union_graph_matches_direct_definition() {
    let rows = random_u8(90, 20, 9);
    let m = PixelL2::new(&rows);
    let lists = knn::exact(&m, 4, &no_progress).unwrap();
    let g = lists.to_graph();
    let mut want = BTreeMap::new();
    for i in 0..90usize {
        for j in 0..90usize {
            if i != j
                && (lists.neighbors(i).contains(&(j as u32))
                    || lists.neighbors(j).contains(&(i as u32)))
            {
                want.insert((i as u32, j as u32), m.distance(i, j));
            }
        }
    }
    let got: BTreeMap<(u32, u32), f32> = (0..90u32)
        .flat_map(|u| g.neighbors(u).map(move |(v, w)| ((u, v), w)))
        .collect();
    assert_eq!(got, want);
    assert_eq!(g.edge_count(), want.len() / 2);
}

#[test]
fn recall_on_hand_made_lists() {
    let exact = KnnLists::from_flat(3, 2, vec![1, 2, 0, 2, 0, 1], vec![1.0; 6]);
    let approx = KnnLists::from_flat(3, 2, vec![2, 1, 0, 1, 1, 2], vec![1.0; 6]);
    let r = knn::recall(&approx, &exact);
    // Row 0: both (order ignored); row 1: {0, 1} vs {0, 2}: one; row 2: {1, 2} vs {0, 1}: one.
    assert!((r.mean - (1.0 + 0.5 + 0.5) / 3.0).abs() < 1e-12);
    assert_eq!((r.worst, r.worst_item), (0.5, 1));
    let r = knn::recall(&exact, &exact);
    assert_eq!((r.mean, r.worst), (1.0, 1.0));
    let none = KnnLists::from_flat(3, 2, vec![1, 1, 1, 1, 1, 1], vec![1.0; 6]);
    let r = knn::recall(&none, &exact);
    assert_eq!((r.worst, r.worst_item), (0.0, 1));
}

#[test]
fn approximate_recall_on_smooth_images() {
    let rows = blobs(600, 30, 10);
    let m = PixelL2::new(&rows);
    let truth = knn::exact(&m, 10, &no_progress).unwrap();
    let coarse = GaussianProjection::new(rows.dim(), 64, 11)
        .unwrap()
        .project(&rows)
        .unwrap();
    let done = AtomicU64::new(0);
    let params = ApproxParams::default();
    let approx = knn::approximate(&m, &coarse, 10, &params, &|p| {
        _ = done.fetch_add(p, Ordering::Relaxed)
    })
    .unwrap();
    assert_eq!(done.load(Ordering::Relaxed), 1200);
    let r = knn::recall(&approx, &truth);
    assert!(r.mean >= 0.99, "recall {r:?}");
    // Distances are exact and lists sorted by (distance, id).
    for i in 0..600 {
        for (t, (&j, &d)) in approx
            .neighbors(i)
            .iter()
            .zip(approx.distances(i))
            .enumerate()
        {
            assert_eq!(d, m.distance(i, j as usize));
            assert_ne!(j as usize, i);
            if t > 0 {
                let (pj, pd) = (approx.neighbors(i)[t - 1], approx.distances(i)[t - 1]);
                assert!(pd < d || (pd == d && pj < j));
            }
        }
    }
    // Candidates = n - 1 makes it exact.
    let all = ApproxParams {
        candidates: 599,
        ..params
    };
    assert_eq!(
        knn::approximate(&m, &coarse, 10, &all, &no_progress).unwrap(),
        truth
    );
}

#[test]
fn projection_is_deterministic_and_preserves_distances() {
    let rows = random_u8(40, 500, 12);
    let p = GaussianProjection::new(500, 256, 7).unwrap();
    let a = p.project(&rows).unwrap();
    assert_eq!(
        a,
        GaussianProjection::new(500, 256, 7)
            .unwrap()
            .project(&rows)
            .unwrap()
    );
    assert_ne!(
        a,
        GaussianProjection::new(500, 256, 8)
            .unwrap()
            .project(&rows)
            .unwrap()
    );
    // Independent check of one value: x R computed directly.
    let direct: f64 = (0..500)
        .map(|d| rows.row(3)[d] as f64 / 255.0 * p.entry(d, 17) as f64)
        .sum();
    assert!((a.row(3)[17] as f64 - direct).abs() < 1e-4);
    // JL: squared distance ratios average 1 (std of one ratio ~ sqrt(2/256) = 0.09).
    let pm = F32L2::new(&a).unwrap();
    let pix = PixelL2::new(&rows);
    let mut ratios = Vec::new();
    for i in 0..40 {
        for j in i + 1..40 {
            let want = pix.squared(i, j) as f64 / (255.0 * 255.0);
            ratios.push((pm.distance(i, j) as f64).powi(2) / want);
        }
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!((mean - 1.0).abs() < 0.05, "mean ratio {mean}");
    assert!(
        ratios.iter().all(|r| (0.6..1.4).contains(r)),
        "a ratio outside JL tolerance"
    );
}

#[test]
fn errors_name_the_problem() {
    let rows = random_u8(7, 3, 13);
    let m = PixelL2::new(&rows);
    let e = knn::exact(&m, 10, &no_progress).unwrap_err();
    assert_eq!(e, KnnError::KTooLarge { k: 10, n: 7 });
    assert_eq!(
        e.to_string(),
        "k = 10 needs at least 11 images, the set has 7: lower -k or add images"
    );
    assert_eq!(
        knn::brute_force(&m, 7).unwrap_err(),
        KnnError::KTooLarge { k: 7, n: 7 }
    );
    assert_eq!(
        knn::exact(&m, 0, &no_progress).unwrap_err(),
        KnnError::ZeroK
    );
    let empty = U8Rows::new(0, 3, vec![]);
    assert_eq!(
        knn::exact(&PixelL2::new(&empty), 1, &no_progress).unwrap_err(),
        KnnError::Empty
    );
    let coarse = random_f32(6, 4, 1);
    let p = ApproxParams::default();
    let e = knn::approximate(&m, &coarse, 2, &p, &no_progress).unwrap_err();
    assert_eq!(e, KnnError::CoarseMismatch { coarse: 6, n: 7 });
    let mut bad = random_f32(7, 4, 1).into_vec();
    bad[9] = f32::NAN;
    let bad = F32Rows::new(7, 4, bad);
    let e = knn::approximate(&m, &bad, 2, &p, &no_progress).unwrap_err();
    assert!(
        matches!(
            e,
            KnnError::Coarse(ProjectionError::NonFinite { row: 2, col: 1, .. })
        ),
        "{e}"
    );
    let e = knn::approximate(
        &m,
        &coarse_of(7),
        3,
        &ApproxParams {
            candidates: 2,
            group_size: 4,
        },
        &no_progress,
    );
    assert!(matches!(
        e,
        Err(KnnError::BadParam {
            name: "candidates",
            ..
        })
    ));
    assert_eq!(
        GaussianProjection::new(4, 2, 0)
            .unwrap()
            .project(&rows)
            .unwrap_err(),
        ProjectionError::DimMismatch {
            expected: 4,
            got: 3
        }
    );
    assert!(matches!(
        GaussianProjection::new(4, 0, 0),
        Err(ProjectionError::ZeroDim {
            input_dim: 4,
            output_dim: 0
        })
    ));
}

fn coarse_of(n: usize) -> F32Rows {
    random_f32(n, 4, 99)
}
