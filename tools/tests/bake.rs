//! End-to-end: a small image set on disk -> `bake` -> file, checked against a brute-force
//! k-NN oracle on the decoded pixels; deterministic; errors for k >= n and disconnection.

use image::{Rgb, RgbImage};
use std::path::Path;
use visual_roadmap::bake::{BakeError, BakeOptions, BuilderChoice, NoProgress, bake};
use visual_roadmap::imageset::{ImageSet, PixelOptions};
use visual_roadmap::knn::{self, ApproxParams};
use visual_roadmap::repr::{MetricSpec, PixelL2, PixelSpec};
use visual_roadmap::roadmap::Roadmap;

/// A 16x12 image with a 3x3 square at (x, y); two views (the second mirrored).
fn write_set(root: &Path, positions: &[(u32, u32)]) {
    for view in ["a", "b"] {
        std::fs::create_dir_all(root.join("images").join(view)).unwrap();
    }
    let mut poses = String::from("image,x,y\n");
    for (i, &(x, y)) in positions.iter().enumerate() {
        let name = format!("{i:03}.png");
        let mut img = RgbImage::from_pixel(16, 12, Rgb([20, 30, 40]));
        for dy in 0..3 {
            for dx in 0..3 {
                img.put_pixel(x + dx, y + dy, Rgb([200, 100 + 10 * dx as u8, 50]));
            }
        }
        img.save(root.join("images/a").join(&name)).unwrap();
        image::imageops::flip_horizontal(&img)
            .save(root.join("images/b").join(&name))
            .unwrap();
        poses.push_str(&format!("{name},{x},{y}\n"));
    }
    std::fs::write(root.join("poses.csv"), poses).unwrap();
}

fn grid() -> Vec<(u32, u32)> {
    let mut p = Vec::new();
    for y in 0..8 {
        for x in 0..12 {
            p.push((x, y));
        }
    }
    // Duplicates: identical images at distance 0 (ties must be deterministic).
    p.push((3, 3));
    p.push((3, 3));
    p
}

fn options(k: usize, metric: &str) -> BakeOptions {
    BakeOptions {
        k,
        edges: Default::default(),
        weights: visual_roadmap::bake::WeightChoice::Image,
        metric: MetricSpec::parse(metric, &PixelSpec::default(), 0).unwrap(),
        builder: BuilderChoice::Exact,
        allow_disconnected: false,
        labels: None,
        masks: visual_roadmap::bake::MaskChoice::Off,
        mask_threshold: 24,
    }
}

#[test]
fn baked_graph_equals_brute_force_union_and_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let set_dir = dir.path().join("set");
    write_set(&set_dir, &grid());
    let set = ImageSet::open(&set_dir).unwrap();
    let (roadmap, report) = bake(&set, &options(6, "pixels"), dir.path(), &NoProgress).unwrap();

    // Oracle: brute force on the decoded pixels, union rule, distance weights.
    let rows = set.load_pixels(&PixelOptions::default(), &|_| {}).unwrap();
    let metric = PixelL2::new(&rows);
    let lists = knn::brute_force(&metric, 6).unwrap();
    let n = set.len();
    let mut want = std::collections::BTreeMap::new();
    for i in 0..n {
        for &j in lists.neighbors(i) {
            let (u, v) = (i.min(j as usize) as u32, i.max(j as usize) as u32);
            want.insert(
                (u, v),
                visual_roadmap::kernels::Metric::distance(&metric, u as usize, v as usize),
            );
        }
    }
    let got: std::collections::BTreeMap<_, _> = roadmap
        .graph()
        .edges()
        .map(|(u, v, w)| ((u, v), w))
        .collect();
    assert_eq!(got, want);
    assert_eq!(report.edges, want.len());
    assert_eq!(roadmap.pose(5), &[5.0, 0.0]);
    assert_eq!(roadmap.image_set_ref(), "set");

    let a = dir.path().join("a.roadmap.ron");
    let b = dir.path().join("b.roadmap.ron");
    roadmap.save(&a).unwrap();
    let set2 = ImageSet::open(&set_dir).unwrap();
    bake(&set2, &options(6, "pixels"), dir.path(), &NoProgress)
        .unwrap()
        .0
        .save(&b)
        .unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let back = Roadmap::load(&a).unwrap();
    assert_eq!(back.graph(), roadmap.graph());
    assert_eq!(
        back.image_set_path().canonicalize().unwrap(),
        set_dir.canonicalize().unwrap()
    );
}

#[test]
fn fast_builder_reports_recall_and_combined_metrics_work() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path(), &grid());
    let set = ImageSet::open(dir.path()).unwrap();
    let mut opts = options(6, "pixels");
    opts.builder = BuilderChoice::Fast {
        params: ApproxParams::default(),
        projection_dims: 32,
        seed: 1,
        measure_recall: true,
        target_recall: None,
    };
    let (_, report) = bake(&set, &opts, dir.path(), &NoProgress).unwrap();
    let recall = report.recall.expect("recall measured");
    assert!(recall.mean >= 0.95, "{recall:?}");

    // Pose-only metric: neighbours are grid neighbours (x, y linear: L2).
    let (r, _) = bake(&set, &options(4, "pose"), dir.path(), &NoProgress).unwrap();
    assert!(r.graph().edge_weight(0, 1).is_some(), "(0,0) -- (1,0)");
    // A combination records one scale per term.
    let (r, _) = bake(
        &set,
        &options(6, "1*pixels + 0.5*pose"),
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    assert_eq!(r.bake_params().metric_scales.len(), 2);
}

#[test]
fn k_too_large_and_disconnected_sets_are_errors_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    write_set(
        dir.path(),
        &[(0, 0), (1, 0), (2, 0), (9, 5), (10, 5), (11, 5)],
    );
    let set = ImageSet::open(dir.path()).unwrap();
    let e = bake(&set, &options(6, "pixels"), dir.path(), &NoProgress).unwrap_err();
    assert!(e.to_string().contains("k = 6"), "{e}");
    // k = 1 with pose metric: two clusters far apart => disconnected.
    let e = bake(&set, &options(1, "pose"), dir.path(), &NoProgress).unwrap_err();
    assert!(matches!(e, BakeError::Disconnected { count: 2, .. }), "{e}");
    assert!(e.to_string().contains("Raise -k"), "{e}");
    let mut o = options(1, "pose");
    o.allow_disconnected = true;
    let (_, report) = bake(&set, &o, dir.path(), &NoProgress).unwrap();
    assert_eq!(report.components, vec![3, 3]);
    let bad = MetricSpec::parse("pose:nope", &PixelSpec::default(), 0).unwrap();
    let e = bake(
        &set,
        &BakeOptions {
            metric: bad,
            ..options(2, "pose")
        },
        dir.path(),
        &NoProgress,
    )
    .unwrap_err();
    assert!(e.to_string().contains("\"nope\""), "{e}");
}
