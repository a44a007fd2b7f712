//! Joint limits and wrap flags as data: `joints.ron` and its errors, the inference without
//! it, and their use by the pose metric, the pose index, the baked roadmap (stored, version
//! 2) and the motion-length edge weights; the edge rules against brute force.

use std::fs;
use std::path::Path;

use image::{Rgb, RgbImage};
use visual_roadmap::bake::{
    BakeOptions, BuilderChoice, MaskChoice, NoProgress, WeightChoice, bake,
};
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::pose::pose_distance;
use visual_roadmap::imageset::{ImageSet, ImageSetError, PoseParam};
use visual_roadmap::knn::pose_index::PoseIndex;
use visual_roadmap::knn::{self, EdgeOptions, EdgeRule, brute_force};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{EdgeWeights, FORMAT_VERSION, Roadmap};

fn write(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().unwrap()).unwrap();
    fs::write(path, text).unwrap();
}

/// A flat set of `poses.len()` 6x4 images whose pixels follow the first pose value, with
/// `poses.csv` from `header` and the rows.
fn set_with_poses(header: &str, poses: &[Vec<f64>]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    fs::create_dir_all(dir.path().join("images")).unwrap();
    let mut csv = format!("image,{header}\n");
    for (i, row) in poses.iter().enumerate() {
        let v = ((row[0] + 400.0) as u32 * 7 % 251) as u8;
        RgbImage::from_fn(6, 4, |x, y| Rgb([v, (x * 40) as u8 ^ v, (y * 60) as u8]))
            .save(dir.path().join(format!("images/{i:05}.png")))
            .unwrap();
        csv.push_str(&format!("{i:05}.png"));
        for v in row {
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    write(&dir.path().join("poses.csv"), &csv);
    dir
}

fn open_err(root: &Path) -> ImageSetError {
    match ImageSet::open(root) {
        Ok(_) => panic!("expected an error opening {}", root.display()),
        Err(e) => e,
    }
}

fn rows(cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
    (0..cols[0].len())
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect()
}

#[test]
fn inferred_wrap_needs_samples_near_both_ends() {
    // a: reaches -177 and 178 (within 5 degrees of both ends): wraps.
    // b: -150..150: limited to the samples' range. x: linear, limited.
    // r: radians within 0.08 of -pi and pi: wraps.
    let a = vec![-177.0, -90.0, 0.0, 90.0, 178.0];
    let b = vec![-150.0, -20.0, 0.0, 20.0, 150.0];
    let x = vec![0.5, 1.0, 1.5, 2.0, 2.5];
    let r = vec![-3.1, -1.0, 0.0, 1.0, 3.07];
    let dir = set_with_poses("a_deg,b_deg,x,r_rad", &rows(&[a, b, x, r]));
    let set = ImageSet::open(dir.path()).unwrap();
    let p = set.poses().unwrap().params();
    assert!(p[0].wraps && p[0].limits.is_none());
    assert!(!p[1].wraps);
    assert_eq!(p[1].limits, Some([-150.0, 150.0]));
    assert!(!p[2].wraps);
    assert_eq!(p[2].limits, Some([0.5, 2.5]));
    assert!(p[3].wraps);
    // A limited joint goes straight, never round through 180: 150 -> -150 is -300.
    assert_eq!(p[1].delta(150.0, -150.0), -300.0);
    assert_eq!(p[0].delta(170.0, -170.0), 20.0);
    // Interpolation half way stays within the limits.
    assert_eq!(p[1].interpolate(150.0, -150.0, 0.5), 0.0);
    assert_eq!(p[0].interpolate(170.0, -170.0, 0.5), -180.0);
    // Just short of the tolerance: 175.9 - (-174) < 350.
    let dir = set_with_poses("a_deg", &rows(&[vec![-174.0, 0.0, 175.9]]));
    let set = ImageSet::open(dir.path()).unwrap();
    assert!(!set.poses().unwrap().params()[0].wraps);
}

#[test]
fn joints_ron_overrides_inference() {
    let a = vec![-177.0, 0.0, 178.0];
    let b = vec![-10.0, 0.0, 10.0];
    let dir = set_with_poses("a_deg,b_deg", &rows(&[a, b]));
    write(
        &dir.path().join("joints.ron"),
        "// limits\n{\"a_deg\": (min: -179, max: 179), \"b_deg\": (wraps: true)}",
    );
    let set = ImageSet::open(dir.path()).unwrap();
    let p = set.poses().unwrap().params();
    assert!(!p[0].wraps);
    assert_eq!(p[0].limits, Some([-179.0, 179.0]));
    assert!(p[1].wraps && p[1].limits.is_none());
    // The pose metric follows: a non-wrapping joint measures the long way.
    let d = pose_distance(p, &[-177.0, 0.0], &[178.0, 0.0]);
    assert!((d - 355f64.to_radians()).abs() < 1e-12);
    // `wraps: false` alone: limits from the samples.
    write(
        &dir.path().join("joints.ron"),
        "{\"b_deg\": (wraps: false)}",
    );
    let set = ImageSet::open(dir.path()).unwrap();
    let p = set.poses().unwrap().params();
    assert!(p[0].wraps, "a_deg is still inferred");
    assert_eq!(p[1].limits, Some([-10.0, 10.0]));
}

#[test]
fn joints_ron_errors_name_file_column_and_fix() {
    let cases: &[(&str, &[&str])] = &[
        (
            "{\"c_deg\": (wraps: true)}",
            &["joints.ron", "`c_deg`", "a_deg, x"],
        ),
        (
            "{\"a_deg\": (min: -10)}",
            &["`a_deg`", "both `min` and `max`"],
        ),
        ("{\"a_deg\": (min: 10, max: 10)}", &["`a_deg`", "min < max"]),
        (
            "{\"a_deg\": (min: -200, max: 200)}",
            &["full turn", "wraps: true"],
        ),
        ("{\"x\": (wraps: true)}", &["`x`", "only angle columns"]),
        (
            "{\"a_deg\": (min: -90, max: 90, wraps: true)}",
            &["no limits"],
        ),
        (
            "{\"a_deg\": (wraps: true), \"a_deg\": (wraps: true)}",
            &["twice"],
        ),
        (
            "{\"a_deg\": (wrap: true)}",
            &["joints.ron:1:", "to fix this"],
        ),
        (
            "{\"a_deg\": (min: -5, max: 5)}",
            &["poses.csv line 4", "`a_deg`", "10", "-5..5", "widen"],
        ),
    ];
    for (text, parts) in cases {
        let dir = set_with_poses(
            "a_deg,x",
            &rows(&[vec![0.0, 5.0, 10.0], vec![1.0, 2.0, 3.0]]),
        );
        write(&dir.path().join("joints.ron"), text);
        let msg = open_err(dir.path()).to_string();
        for p in *parts {
            assert!(
                msg.contains(p),
                "{text}: message {msg:?} should contain {p:?}"
            );
        }
    }
}

#[test]
fn pose_index_takes_the_columns_own_flags() {
    // A limited joint: the index's nearest equals a brute-force scan of pose_distance.
    let params = [
        PoseParam {
            wraps: false,
            limits: Some([-170.0, 170.0]),
            ..PoseParam::from_name("q1_deg")
        },
        PoseParam::from_name("q2_deg"),
    ];
    let mut poses = Vec::new();
    for i in 0..300 {
        let t = i as f64;
        poses.push(((t * 37.0) % 340.0) - 170.0);
        poses.push(((t * 53.0) % 360.0) - 180.0);
    }
    let index = PoseIndex::with_default_wrap(&params, &poses).unwrap();
    assert_eq!(index.wrap(), &[false, true]);
    for q in [[169.0, 0.0], [-169.0, 179.0], [0.0, -179.0], [165.0, 90.0]] {
        let got = index.nearest(&q).unwrap();
        let want = poses
            .chunks(2)
            .enumerate()
            .map(|(u, r)| (u as u32, pose_distance(&params, r, &q)))
            .fold(
                (u32::MAX, f64::INFINITY),
                |a, b| if b.1 < a.1 { b } else { a },
            );
        assert_eq!(got.0, want.0, "query {q:?}");
    }
}

fn opts(metric: &str, weights: WeightChoice, edges: EdgeOptions) -> BakeOptions {
    BakeOptions {
        k: 3,
        metric: MetricSpec::parse(metric, &PixelSpec::default(), 0).unwrap(),
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        labels: None,
        masks: MaskChoice::Off,
        mask_threshold: 24,
        edges,
        weights,
    }
}

#[test]
fn roadmap_stores_limits_and_motion_weights() {
    let q1: Vec<f64> = (0..20).map(|i| -160.0 + 16.0 * i as f64).collect();
    let q2: Vec<f64> = (0..20).map(|i| (i as f64 * 71.0) % 360.0 - 180.0).collect();
    let dir = set_with_poses("q1_deg,q2_deg", &rows(&[q1, q2]));
    write(
        &dir.path().join("joints.ron"),
        "{\"q1_deg\": (min: -165, max: 165)}",
    );
    let set = ImageSet::open(dir.path()).unwrap();
    let (r, _) = bake(
        &set,
        &opts("pixels", WeightChoice::Auto, EdgeOptions::default()),
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    assert_eq!(r.bake_params().weights, EdgeWeights::Motion);
    let file = dir.path().join("a.roadmap.ron");
    r.save(&file).unwrap();
    let text = fs::read_to_string(&file).unwrap();
    assert!(text.contains(&format!("version: {FORMAT_VERSION}")) && FORMAT_VERSION == 2);
    let back = Roadmap::load(&file).unwrap();
    let p = back.pose_params();
    assert_eq!(p[0].limits, Some([-165.0, 165.0]));
    assert!(!p[0].wraps && p[1].wraps);
    // Every weight is the motion length between the two poses (independent oracle: the
    // pose rows as read from poses.csv, the distance summed here).
    let poses = set.poses().unwrap();
    for (u, v, w) in back.graph().edges() {
        let (a, b) = (poses.row(u as usize), poses.row(v as usize));
        let d1 = (b[0] - a[0]).abs().to_radians();
        let t = (b[1] - a[1]).rem_euclid(360.0);
        let d2 = t.min(360.0 - t).to_radians();
        assert!(
            (w as f64 - (d1 + d2)).abs() < 1e-5,
            "edge {u}-{v}: {w} vs {}",
            d1 + d2
        );
    }
    // Image weights on request: the pixel distance of the union k-NN graph.
    let (ri, _) = bake(
        &set,
        &opts("pixels", WeightChoice::Image, EdgeOptions::default()),
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    assert_eq!(ri.bake_params().weights, EdgeWeights::Image);
    let same_edges: Vec<_> = ri.graph().edges().map(|e| (e.0, e.1)).collect();
    let motion_edges: Vec<_> = back.graph().edges().map(|e| (e.0, e.1)).collect();
    assert_eq!(same_edges, motion_edges);
}

#[test]
fn motion_weights_need_poses() {
    let dir = set_with_poses("q1_deg", &rows(&[vec![0.0, 1.0, 2.0, 3.0, 4.0]]));
    fs::remove_file(dir.path().join("poses.csv")).unwrap();
    let set = ImageSet::open(dir.path()).unwrap();
    let e = bake(
        &set,
        &opts("pixels", WeightChoice::Motion, EdgeOptions::default()),
        dir.path(),
        &NoProgress,
    )
    .unwrap_err();
    assert!(e.to_string().contains("poses.csv"), "{e}");
    let (r, _) = bake(
        &set,
        &opts("pixels", WeightChoice::Auto, EdgeOptions::default()),
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    assert_eq!(r.bake_params().weights, EdgeWeights::Image);
}

/// Brute-force oracle: 1-D points, every rule from its definition.
#[test]
fn edge_rules_match_their_definitions() {
    use visual_roadmap::kernels::Metric;
    struct Line(Vec<f32>);
    impl Metric for Line {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn distance(&self, i: usize, j: usize) -> f32 {
            (self.0[i] - self.0[j]).abs()
        }
    }
    // Clustered points with a far outlier and an even spread.
    let mut xs: Vec<f32> = (0..40)
        .map(|i| ((i * 17 % 23) as f32) * 0.37 + (i / 10) as f32 * 9.0)
        .collect();
    xs.push(100.0);
    let m = Line(xs.clone());
    let k = 4;
    let lists = knn::exact(&m, k, &|_| {}).unwrap();
    let brute = brute_force(&m, k).unwrap();
    assert_eq!(lists, brute);
    let n = xs.len();
    let in_list = |i: usize, j: usize| brute.neighbors(i).contains(&(j as u32));
    let median = |i: usize| brute.distances(i)[(k - 1) / 2];
    for (rule, cap, prune) in [
        (EdgeRule::Union, None, None),
        (EdgeRule::Mutual, None, None),
        (EdgeRule::Union, None, Some(2.0f32)),
        (EdgeRule::Mutual, None, Some(1.5)),
        (EdgeRule::Union, Some(5usize), None),
    ] {
        let o = EdgeOptions {
            rule,
            degree_cap: cap,
            prune_factor: prune,
            reconnect: false,
        };
        let got = knn::select_edges(&lists, &o);
        let mut want = Vec::new();
        for u in 0..n {
            for v in u + 1..n {
                let linked = match rule {
                    EdgeRule::Union => in_list(u, v) || in_list(v, u),
                    EdgeRule::Mutual => in_list(u, v) && in_list(v, u),
                };
                let d = m.distance(u, v);
                let short = prune.is_none_or(|f| d <= f * median(u).min(median(v)));
                if linked && short {
                    want.push((u as u32, v as u32, d));
                }
            }
        }
        if let Some(c) = cap {
            // Greedy by (weight, ids) with both ends below the cap.
            let mut order = want.clone();
            order.sort_by(|a, b| a.2.total_cmp(&b.2).then((a.0, a.1).cmp(&(b.0, b.1))));
            let mut deg = vec![0; n];
            let mut kept = Vec::new();
            for e in order {
                if deg[e.0 as usize] < c && deg[e.1 as usize] < c {
                    deg[e.0 as usize] += 1;
                    deg[e.1 as usize] += 1;
                    kept.push(e);
                }
            }
            kept.sort_by_key(|e| (e.0, e.1));
            want = kept;
            let g = Graph::from_edges(n, &got).unwrap();
            assert!(g.degree_range().1 <= c);
        }
        assert_eq!(got, want, "{o:?}");
        if rule == EdgeRule::Mutual {
            let g = Graph::from_edges(n, &got).unwrap();
            assert!(g.degree_range().1 <= k);
        }
        // Reconnected: a superset of the filtered edges inside the union, with the union's
        // components, adding exactly one edge per component joined.
        let union = knn::select_edges(&lists, &EdgeOptions::default());
        let re = knn::select_edges(
            &lists,
            &EdgeOptions {
                reconnect: true,
                ..o
            },
        );
        assert!(got.iter().all(|e| re.contains(e)));
        assert!(re.iter().all(|e| union.contains(e)));
        let comps =
            |e: &[(u32, u32, f32)]| Graph::from_edges(n, e).unwrap().components(None).count();
        assert_eq!(comps(&re), comps(&union));
        assert_eq!(re.len() - got.len(), comps(&got) - comps(&union));
    }
}
