//! `roadmap plan` / `export --free` on a generated robot world, checked against the world's
//! exact ground truth (truth/ is read only by this test, never by the product).

use std::collections::HashMap;
use visual_roadmap::bake::{BakeOptions, BuilderChoice, MaskChoice, NoProgress, bake};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::planning::{Endpoint, Planner};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap_tools::commands::plan;
use visual_roadmap_worlds::robots::{GenerateConfig, RobotKind, generate};

fn baked(kind: RobotKind, n: usize, seed: u64) -> (tempfile::TempDir, Roadmap) {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    generate(&GenerateConfig {
        kind,
        count: n,
        size: 48,
        seed,
        out: set.clone(),
        overwrite: false,
    })
    .unwrap();
    let opts = BakeOptions {
        edges: Default::default(),
        weights: visual_roadmap::bake::WeightChoice::Image,
        k: 10,
        metric: MetricSpec::parse("pixels", &PixelSpec::default(), 0).unwrap(),
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        labels: None,
        masks: MaskChoice::Auto,
        mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
    };
    let (r, _) = bake(
        &ImageSet::open(&set).unwrap(),
        &opts,
        dir.path(),
        &NoProgress,
    )
    .unwrap();
    let path = dir.path().join("r.roadmap.ron");
    r.save(&path).unwrap();
    (dir, Roadmap::load(&path).unwrap())
}

fn truth_overlap(set: &std::path::Path, scene: &str) -> HashMap<String, bool> {
    let text =
        std::fs::read_to_string(set.join(format!("truth/scenes/{scene}/collisions.csv"))).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "image_overlap").unwrap();
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .map(|f| (f[0].to_string(), f[col] == "1"))
        .collect()
}

#[test]
fn no_node_marked_free_overlaps_the_exact_obstacle() {
    for (kind, scene) in [
        (RobotKind::Arm3, "boxes"),
        (RobotKind::Arm3, "narrow"),
        (RobotKind::Spatial3, "occluder"),
    ] {
        let (dir, r) = baked(kind, 300, 5);
        assert!(r.masks().is_some(), "robot sets are baked with masks");
        let set = dir.path().join("set");
        let (csv, free_count) =
            visual_roadmap::export::free_csv(&r, &[set.join("scenes").join(scene)]).unwrap();
        let truth = truth_overlap(&set, scene);
        let mut agree = 0;
        for line in csv.lines().skip(1) {
            let (name, free) = line.split_once(',').unwrap();
            let overlaps = truth[name];
            assert!(
                !(free == "true" && overlaps),
                "{kind:?}/{scene}: {name} is marked free but overlaps the obstacle in every view"
            );
            agree += ((free == "true") != overlaps) as usize;
        }
        assert!(free_count > 0);
        // Conservative, but not absurdly: most free nodes are recognised as free.
        assert!(
            agree as f64 >= 0.85 * r.len() as f64,
            "{kind:?}/{scene}: agreement {agree}/{}",
            r.len()
        );
    }
}

#[test]
fn planned_paths_use_free_nodes_and_roadmap_edges() {
    let (dir, r) = baked(RobotKind::Arm2, 400, 9);
    let set = dir.path().join("set");
    let bgs = visual_roadmap::export::backgrounds(&r).unwrap();
    let (obs, _) = visual_roadmap::export::obstacles(&set.join("scenes/boxes"), &r, &bgs).unwrap();
    let mut planner = Planner::new(r.graph())
        .with_node_masks(r.masks().unwrap())
        .unwrap()
        .with_poses(r.pose_params(), r.poses().unwrap());
    planner.set_obstacles(vec![obs.clone()]).unwrap();
    let free = planner.free().clone();
    let truth = truth_overlap(&set, "boxes");
    let ends: Vec<u32> = (0..r.len() as u32).filter(|&u| free.is_free(u)).collect();
    let (a, b) = (ends[0], *ends.last().unwrap());
    let by_name = plan::endpoint(r.name(a), &r, &bgs).unwrap();
    assert_eq!(by_name, Endpoint::Node(a));
    assert_eq!(
        plan::endpoint(&b.to_string(), &r, &bgs).unwrap(),
        Endpoint::Node(b)
    );
    match planner.plan(&Endpoint::Node(a), &Endpoint::Node(b)) {
        Ok(p) => {
            assert_eq!((p.nodes[0], *p.nodes.last().unwrap()), (a, b));
            for w in p.nodes.windows(2) {
                assert!(
                    r.graph().edge_weight(w[0], w[1]).is_some(),
                    "consecutive path nodes share an edge"
                );
            }
            for &u in &p.nodes {
                assert!(
                    free.is_free(u) && !truth[r.name(u)],
                    "path node {u} collides"
                );
            }
            let shortest = r.graph().shortest_path(a, b, Some(&free)).unwrap();
            assert!(
                (p.length - shortest.length).abs() <= 1e-3 * shortest.length,
                "{} vs {}",
                p.length,
                shortest.length
            );
        }
        Err(e) => {
            // Only acceptable if the oracle agrees there is no free path.
            assert!(
                r.graph().shortest_path(a, b, Some(&free)).is_none(),
                "planner failed ({e}) but a free path exists"
            );
        }
    }
    // A pose endpoint resolves to the nearest node by pose.
    let pose = r.pose(7).to_vec();
    let text = format!(
        "pose:{}",
        pose.iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",")
    );
    assert_eq!(
        plan::endpoint(&text, &r, &bgs).unwrap(),
        Endpoint::Pose(pose)
    );
    assert!(plan::endpoint("no-such.png", &r, &bgs).is_err());
    assert!(
        plan::endpoint("999999", &r, &bgs)
            .unwrap_err()
            .to_string()
            .contains("does not exist")
    );
    // An image file is linked by its pixel distance to every node: 0 to its own node, and
    // the plain L2 between the two decoded images to another.
    let file = |u: u32| set.join("images/top").join(r.name(u));
    let Endpoint::Image(ie) = plan::endpoint(file(a).to_str().unwrap(), &r, &bgs).unwrap() else {
        panic!("an image file is an image endpoint");
    };
    assert_eq!(ie.distances.len(), r.len());
    assert_eq!(ie.distances[a as usize], 0.0);
    let img = |u: u32| image::open(file(u)).unwrap().to_rgb8().into_raw();
    let want = img(a)
        .iter()
        .zip(img(b))
        .map(|(&x, y)| f64::from(x.abs_diff(y)).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        (f64::from(ie.distances[b as usize]) - want).abs() <= 1e-4 * want.max(1.0),
        "{} vs {want}",
        ie.distances[b as usize]
    );
}

#[test]
fn thesis_metrics_bake_from_a_generated_set() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    generate(&GenerateConfig {
        kind: RobotKind::Arm3,
        count: 120,
        size: 48,
        seed: 2,
        out: set.clone(),
        overwrite: false,
    })
    .unwrap();
    let set = ImageSet::open(&set).unwrap();
    for (text, spec) in [
        ("itp", MetricSpec::TrackedPoints),
        ("st-h", MetricSpec::CornerHausdorff),
    ] {
        let metric = MetricSpec::parse(text, &PixelSpec::default(), 0).unwrap();
        assert_eq!(metric, spec);
        let opts = BakeOptions {
            edges: Default::default(),
            weights: visual_roadmap::bake::WeightChoice::Image,
            k: 8,
            metric,
            builder: BuilderChoice::Exact,
            allow_disconnected: true,
            labels: None,
            masks: MaskChoice::Off,
            mask_threshold: 24,
        };
        let (r, report) = bake(&set, &opts, dir.path(), &NoProgress).unwrap();
        assert_eq!(report.nodes, 120);
        assert!(
            r.graph().degree_range().0 >= 8,
            "{text}: every node keeps its k neighbours"
        );
    }
}
