//! The pose index against brute force: nearest and k nearest nodes vs the planner's scan
//! (`imageset::pose::nearest_pose`) and a full sort, the all-nodes k-NN lists vs the exact
//! k-NN builder over `PoseMetric` and the graph of a pose-metric bake, on random sets with
//! ties and duplicates, poses at the +-180 seam, mixed angle / linear columns, non-wrapping
//! angles, and the bundled pose tables.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::imageset::pose::nearest_pose;
use visual_roadmap::imageset::pose::{ParamKind, pose_distance};
use visual_roadmap::knn::{self, pose_index::PoseIndex};
use visual_roadmap::repr::PoseMetric;

fn params(names: &[&str]) -> Vec<PoseParam> {
    names.iter().map(|n| PoseParam::from_name(n)).collect()
}

/// A random value for a column: angles anywhere (also outside one turn, some on a coarse
/// grid so distances tie exactly), linear values in a small range.
fn value(rng: &mut ChaCha8Rng, kind: ParamKind, grid: bool) -> f64 {
    let (lo, hi, step) = match kind {
        ParamKind::Degrees => (-180.0, 180.0, 15.0),
        ParamKind::Radians => (-3.2, 3.2, 0.25),
        ParamKind::Linear => (-2.0, 3.0, 0.5),
    };
    if grid {
        let steps = ((hi - lo) / step) as i64;
        lo + step * rng.random_range(0..=steps) as f64
    } else if kind != ParamKind::Linear && rng.random_bool(0.1) {
        // Unnormalised angles and values right at the seam.
        let turn = if kind == ParamKind::Degrees {
            360.0
        } else {
            std::f64::consts::TAU
        };
        let seam = [hi, lo, hi - 1e-9, lo + 1e-9, hi + turn, lo - 2.0 * turn];
        seam[rng.random_range(0..seam.len())]
    } else {
        rng.random_range(lo..hi)
    }
}

/// `n` random poses; some rows are duplicates of earlier rows (exact ties).
fn random_table(rng: &mut ChaCha8Rng, ps: &[PoseParam], n: usize, grid: bool) -> Vec<f64> {
    let d = ps.len();
    let mut poses: Vec<f64> = Vec::with_capacity(n * d);
    for i in 0..n {
        if i > 0 && rng.random_bool(0.05) {
            let j = rng.random_range(0..i);
            let row = poses[j * d..(j + 1) * d].to_vec();
            poses.extend(row);
        } else {
            poses.extend(ps.iter().map(|p| value(rng, p.kind, grid)));
        }
    }
    poses
}

fn random_query(rng: &mut ChaCha8Rng, ps: &[PoseParam], poses: &[f64], grid: bool) -> Vec<f64> {
    let d = ps.len();
    let n = poses.len() / d;
    match rng.random_range(0..3) {
        // A node's own pose (distance 0, duplicates tie).
        0 if n > 0 => {
            let u = rng.random_range(0..n);
            poses[u * d..(u + 1) * d].to_vec()
        }
        _ => ps.iter().map(|p| value(rng, p.kind, grid)).collect(),
    }
}

/// The oracle distance for custom wrap flags, written out per column.
fn flagged_distance(ps: &[PoseParam], wrap: &[bool], a: &[f64], b: &[f64]) -> f64 {
    let mut angular = 0.0;
    let mut linear_sq = 0.0;
    for c in 0..ps.len() {
        let d = if wrap[c] {
            ps[c].delta(a[c], b[c])
        } else {
            b[c] - a[c]
        };
        match ps[c].kind {
            ParamKind::Degrees => angular += d.abs().to_radians(),
            ParamKind::Radians => angular += d.abs(),
            ParamKind::Linear => linear_sq += d * d,
        }
    }
    angular + linear_sq.sqrt()
}

/// Brute force: every node measured (node first, as the scan does), sorted by distance then
/// id, first `k`.
fn brute_k(
    dist: impl Fn(&[f64], &[f64]) -> f64,
    d: usize,
    poses: &[f64],
    q: &[f64],
    k: usize,
) -> Vec<(NodeId, f64)> {
    let mut all: Vec<(NodeId, f64)> = poses
        .chunks_exact(d)
        .enumerate()
        .map(|(u, row)| (u as NodeId, dist(row, q)))
        .collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    all.truncate(k);
    all
}

/// Queries against the scan and brute force, default wrap flags.
fn check_default_wrap(rng: &mut ChaCha8Rng, names: &[&str], n: usize, grid: bool) {
    let ps = params(names);
    let poses = random_table(rng, &ps, n, grid);
    let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
    assert!(index.uses_tree());
    for _ in 0..60 {
        let q = random_query(rng, &ps, &poses, grid);
        assert_eq!(
            index.nearest(&q),
            nearest_pose(&ps, &poses, &q),
            "{names:?} n {n} query {q:?}"
        );
        let k = rng.random_range(1..12);
        let want = brute_k(|a, b| pose_distance(&ps, a, b), ps.len(), &poses, &q, k);
        assert_eq!(index.k_nearest(&q, k), want, "{names:?} n {n} k {k} {q:?}");
    }
}

#[test]
fn nearest_equals_the_scan_on_angle_sets() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for names in [
        &["a_deg"][..],
        &["yaw_deg", "pitch_deg"],
        &["q1_deg", "q2_deg", "q3_deg"],
        &["q1_rad", "q2_rad", "q3_rad", "q4_rad"],
        &["a_deg", "b_rad", "c_deg", "d_deg", "e_rad"],
        &["a_deg", "b_deg", "c_deg", "d_deg", "e_deg", "f_deg"],
    ] {
        for (n, grid) in [
            (1, false),
            (7, true),
            (300, false),
            (2000, false),
            (1500, true),
        ] {
            check_default_wrap(&mut rng, names, n, grid);
        }
    }
}

#[test]
fn nearest_equals_the_scan_on_mixed_and_linear_sets() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for names in [
        &["x"][..],
        &["x", "y"],
        &["yaw_deg", "x"],
        &["yaw_deg", "x", "y"],
        &["q_rad", "x", "y", "z"],
        &["a_deg", "b_deg", "x", "y", "z", "w"],
    ] {
        for (n, grid) in [(5, true), (400, false), (2000, false), (1200, true)] {
            check_default_wrap(&mut rng, names, n, grid);
        }
    }
}

#[test]
fn wide_tables_fall_back_to_the_scan_with_equal_answers() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let ps = params(&["a_deg", "b_deg", "c_deg", "d_deg", "e_deg", "f_deg", "x"]);
    let poses = random_table(&mut rng, &ps, 300, false);
    let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
    assert!(!index.uses_tree());
    for _ in 0..20 {
        let q = random_query(&mut rng, &ps, &poses, false);
        assert_eq!(index.nearest(&q), nearest_pose(&ps, &poses, &q));
        let want = brute_k(|a, b| pose_distance(&ps, a, b), ps.len(), &poses, &q, 5);
        assert_eq!(index.k_nearest(&q, 5), want);
    }
}

#[test]
fn seam_queries_find_nodes_across_plus_minus_180() {
    let ps = params(&["yaw_deg", "pitch_deg"]);
    // Nodes just inside both ends of the yaw range, one in the middle.
    let poses = [179.5, 0.0, -179.0, 0.0, 0.0, 0.0, -180.0, 10.0];
    let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
    for (q, want) in [
        ([180.0, 0.0], 0),
        ([-179.9, 0.0], 0),
        ([-179.2, 0.0], 1),
        ([540.0, 9.0], 3),
        ([-180.0, 9.0], 3),
        ([1.0, 0.0], 2),
    ] {
        assert_eq!(index.nearest(&q).unwrap().0, want, "{q:?}");
        assert_eq!(index.nearest(&q), nearest_pose(&ps, &poses, &q));
    }
}

#[test]
fn ties_go_to_the_smallest_id() {
    let ps = params(&["a_deg", "b_deg"]);
    // Four nodes at the same distance (10 degrees) from the origin, and a duplicate of each.
    let ring = [10.0, 0.0, -10.0, 0.0, 0.0, 10.0, 0.0, -10.0];
    let poses: Vec<f64> = ring.iter().chain(ring.iter()).copied().collect();
    let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
    assert_eq!(index.nearest(&[0.0, 0.0]).unwrap().0, 0);
    let ids: Vec<NodeId> = index
        .k_nearest(&[0.0, 0.0], 8)
        .iter()
        .map(|e| e.0)
        .collect();
    assert_eq!(ids, vec![0, 1, 2, 3, 4, 5, 6, 7]);
    assert_eq!(index.nearest(&[0.0, -10.0]).unwrap(), (3, 0.0));
}

#[test]
fn custom_wrap_flags_match_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let cases: [(&[&str], &[bool]); 5] = [
        (&["a_deg"], &[false]),
        (&["a_deg", "b_deg"], &[true, false]),
        (&["a_deg", "b_rad", "c_deg"], &[false, false, true]),
        (&["a_deg", "x", "y"], &[false, false, false]),
        (&["a_rad", "b_deg", "x"], &[true, false, false]),
    ];
    for (names, wrap) in cases {
        let ps = params(names);
        for (n, grid) in [(6, true), (500, false), (1500, true)] {
            let poses = random_table(&mut rng, &ps, n, grid);
            let index = PoseIndex::new(&ps, wrap, &poses).unwrap();
            assert!(index.uses_tree());
            let dist = |a: &[f64], b: &[f64]| flagged_distance(&ps, wrap, a, b);
            for _ in 0..40 {
                let q = random_query(&mut rng, &ps, &poses, grid);
                let k = rng.random_range(1..9);
                let want = brute_k(dist, ps.len(), &poses, &q, k);
                assert_eq!(index.k_nearest(&q, k), want, "{names:?} {wrap:?} {q:?}");
                assert_eq!(index.nearest(&q), want.first().copied());
                assert_eq!(index.scan_nearest(&q), want.first().copied());
            }
        }
    }
}

/// The index's k-NN lists equal the exact builder's over `PoseMetric` (f32 weights, ties
/// by id), on tables spanning several of the builder's tiles.
fn check_lists(ps: &[PoseParam], poses: &[f64], ks: &[usize]) {
    let index = PoseIndex::with_default_wrap(ps, poses).unwrap();
    let metric = PoseMetric::new(ps.to_vec(), poses.to_vec());
    for &k in ks {
        let want = knn::exact(&metric, k, &|_| {}).unwrap();
        let got = index.knn_lists(k).unwrap();
        for i in 0..want.len() {
            assert_eq!(
                (got.neighbors(i), got.distances(i)),
                (want.neighbors(i), want.distances(i)),
                "node {i}, k {k}"
            );
        }
        assert_eq!(got, want);
    }
}

#[test]
fn knn_lists_equal_the_exact_builder_on_random_tables() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (names, n, grid) in [
        (&["a_deg"][..], 300, true),
        (&["yaw_deg", "pitch_deg"], 700, false),
        (&["q1_deg", "q2_deg", "q3_deg"], 900, false),
        (&["q1_deg", "q2_deg", "q3_deg"], 600, true),
        (&["yaw_deg", "x", "y"], 500, false),
        (&["a_rad", "x"], 400, true),
    ] {
        let ps = params(names);
        let poses = random_table(&mut rng, &ps, n, grid);
        check_lists(&ps, &poses, &[1, 4, 10]);
    }
}

#[test]
fn knn_lists_equal_the_exact_builder_on_dense_four_decimal_poses_at_the_seam() {
    // Poses written with 4 decimals, packed at the yaw seam: many near-equal distances, and
    // b - a and a - b wrap to f64 distances that differ in the last bit.
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let ps = params(&["q1_deg", "q2_deg"]);
    let poses: Vec<f64> = (0..600)
        .flat_map(|_| {
            let v: [f64; 2] = [
                (rng.random_range(-1.0..1.0f64) * 1e4).round() / 1e4 + 179.0,
                (rng.random_range(-1.0..1.0f64) * 1e4).round() / 1e4,
            ];
            v
        })
        .collect();
    check_lists(&ps, &poses, &[3, 10]);
}

#[test]
fn knn_errors_match_the_exact_builder() {
    let ps = params(&["a_deg"]);
    let index = PoseIndex::with_default_wrap(&ps, &[0.0, 1.0, 2.0]).unwrap();
    let metric = PoseMetric::new(ps.clone(), vec![0.0, 1.0, 2.0]);
    for k in [0, 3, 4] {
        assert_eq!(
            index.knn_lists(k).unwrap_err(),
            knn::exact(&metric, k, &|_| {}).unwrap_err()
        );
    }
    assert!(matches!(
        index.knn_lists(3),
        Err(knn::KnnError::KTooLarge { k: 3, n: 3 })
    ));
}

/// `poses.csv` of a bundled set: its columns and values.
fn bundled_poses(path: &str) -> (Vec<PoseParam>, Vec<f64>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').skip(1).collect();
    let values = lines
        .flat_map(|l| {
            l.split(',')
                .skip(1)
                .map(|v| v.trim().parse::<f64>().unwrap())
        })
        .collect();
    (params(&header), values)
}

#[test]
fn bundled_pose_tables_agree_with_the_scan_and_the_exact_builder() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for path in [
        "assets/robots/arm3/poses.csv",
        "assets/office/set/poses.csv",
    ] {
        let (ps, poses) = bundled_poses(path);
        let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
        assert!(index.uses_tree() && index.len() >= 3000, "{path}");
        for _ in 0..200 {
            let q = random_query(&mut rng, &ps, &poses, false);
            assert_eq!(index.nearest(&q), nearest_pose(&ps, &poses, &q), "{path}");
        }
        check_lists(&ps, &poses, &[10]);
    }
}

#[test]
fn far_and_unnormalised_queries_and_k_beyond_n() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let ps = params(&["yaw_deg", "x", "y"]);
    let poses = random_table(&mut rng, &ps, 400, false);
    let index = PoseIndex::with_default_wrap(&ps, &poses).unwrap();
    for q in [
        [1e4, 1e5, -3.0],
        [-7777.7, -1e5, 1e5],
        [359.99, 2.5, -1.75],
        [0.0, 1e9, 0.0],
    ] {
        assert_eq!(index.nearest(&q), nearest_pose(&ps, &poses, &q), "{q:?}");
        let want = brute_k(|a, b| pose_distance(&ps, a, b), 3, &poses, &q, 7);
        assert_eq!(index.k_nearest(&q, 7), want, "{q:?}");
    }
    let small = PoseIndex::with_default_wrap(&ps, &poses[..9]).unwrap();
    let all = small.k_nearest(&[0.0, 0.0, 0.0], 10);
    assert_eq!(all.len(), 3);
    assert_eq!(
        all,
        brute_k(
            |a, b| pose_distance(&ps, a, b),
            3,
            &poses[..9],
            &[0.0; 3],
            3
        )
    );
    // Non-finite queries take the scan (same node, a NaN distance).
    let q = [f64::NAN, 0.0, 0.0];
    let (got, want) = (
        index.nearest(&q).unwrap(),
        nearest_pose(&ps, &poses, &q).unwrap(),
    );
    assert_eq!(got.0, want.0);
    assert!(got.1.is_nan() && want.1.is_nan());
}

#[test]
fn a_pose_metric_bake_of_the_bundled_arm_set_is_the_index_graph() {
    use visual_roadmap::bake::{BakeOptions, BuilderChoice, MaskChoice, NoProgress, bake};
    use visual_roadmap::imageset::ImageSet;
    use visual_roadmap::repr::MetricSpec;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/arm3");
    let set = ImageSet::open(&root).unwrap();
    let opts = BakeOptions {
        edges: Default::default(),
        weights: visual_roadmap::bake::WeightChoice::Image,
        k: 10,
        metric: MetricSpec::Pose { params: Vec::new() },
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        masks: MaskChoice::Off,
        mask_threshold: 0,
        labels: None,
    };
    let (map, _) = bake(&set, &opts, &root, &NoProgress).unwrap();
    let index = PoseIndex::with_default_wrap(map.pose_params(), map.poses().unwrap()).unwrap();
    assert!(index.uses_tree() && index.len() == 3000);
    assert_eq!(&index.knn_lists(10).unwrap().to_graph(), map.graph());
}
