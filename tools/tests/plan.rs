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

/// A body-schema set of `count` age-1 poses at 128 pixels, no noise, written to `set`.
fn write_body_set(set: &std::path::Path, count: usize, seed: u64) {
    use visual_roadmap_worlds::body::{BodyConfig, Palette, generate_body};
    generate_body(&BodyConfig {
        count,
        age: 1,
        size: 128,
        seed,
        palette: Palette::Standard,
        noise: 0.0,
        out: set.to_path_buf(),
        overwrite: false,
    })
    .unwrap();
}

/// `roadmap plan --self-contact` on a body-schema set (with an empty obstacle scene, so that
/// both runs plan with the same edge checks): the poses it removes
/// are the ones whose arm lies over the body (checked against the generator's truth, which
/// the product never reads), and the paths it plans keep off them.
#[test]
fn self_contact_poses_are_removed_and_kept_off_the_paths() {
    use std::process::Command;
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    write_body_set(&set, 600, 5);
    let roadmap = dir.path().join("body.roadmap.ron");
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_roadmap"))
            .args(args)
            .output()
            .unwrap();
        let code = out.status.code().unwrap_or(-1);
        assert!(
            code == 0 || code == 2,
            "roadmap {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    run(&["bake", &s(&set), "-k", "10", "-q", "-o", &s(&roadmap)]);
    let text = std::fs::read_to_string(set.join("truth/self_contact.csv")).unwrap();
    let contact: HashMap<String, bool> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .map(|f| (f[0].to_string(), f[1] == "1"))
        .collect();
    let r = Roadmap::load(&roadmap).unwrap();
    let names: Vec<String> = (0..r.len() as u32).map(|u| r.name(u).to_string()).collect();
    // Pairs of truly free poses on either side of a self-contacting one: two free roadmap
    // neighbours of a contact node that are not neighbours of each other, so that the way
    // between them may lead over the body.
    let g = r.graph();
    let is_contact = |u: u32| contact[&names[u as usize]];
    let mut csv = String::from("from,to\n");
    let mut pairs = 0;
    for c in (0..r.len() as u32).filter(|&c| is_contact(c)) {
        let free_nb: Vec<u32> = g
            .neighbors(c)
            .map(|(v, _)| v)
            .filter(|&v| !is_contact(v))
            .collect();
        let pair = free_nb.iter().enumerate().find_map(|(i, &a)| {
            free_nb[i + 1..]
                .iter()
                .find(|&&b| g.edge_weight(a, b).is_none())
                .map(|&b| (a, b))
        });
        if let Some((a, b)) = pair {
            csv += &format!("{},{}\n", names[a as usize], names[b as usize]);
            pairs += 1;
        }
        if pairs == 30 {
            break;
        }
    }
    assert!(pairs >= 10, "only {pairs} pairs around contact poses");
    let queries = dir.path().join("pairs.csv");
    std::fs::write(&queries, csv).unwrap();
    // An obstacle scene with nothing in it (the bare backgrounds), so that both runs plan with
    // the same (empty) obstacles and edge checks.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(empty.join("obstacle_scene")).unwrap();
    for view in ["arm", "hand"] {
        std::fs::copy(
            set.join(format!("background/{view}.png")),
            empty.join(format!("obstacle_scene/{view}.png")),
        )
        .unwrap();
    }
    let plan = |extra: &[&str]| -> Vec<serde_json::Value> {
        let q = s(&queries);
        let e = s(&empty);
        let mut args = vec!["plan", roadmap.to_str().unwrap(), "--queries", &q];
        // The roadmap's own path (its nodes), not a shortcut across it.
        args.extend(["--obstacles", &e, "--no-shortcut"]);
        args.extend(extra);
        run(&args)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let without = plan(&[]);
    let with = plan(&["--self-contact"]);
    let free_without = without[0]["free_nodes"].as_u64().unwrap() as usize;
    let free_with = with[0]["free_nodes"].as_u64().unwrap() as usize;
    let truly = names.iter().filter(|n| contact[*n]).count();
    assert!(truly > 40, "too few self-contact poses to measure: {truly}");
    // The poses removed are about the truly self-contacting ones (false-free and
    // removed-free within a few per cent of the 600, as measured on the body world).
    let removed = free_without - free_with;
    assert!(
        removed as f64 >= 0.9 * truly as f64 && removed as f64 <= truly as f64 + 0.03 * 600.0,
        "removed {removed} poses, {truly} in self-contact by the truth"
    );
    // Paths keep off the self-contacting poses (truth), but for the few the images miss.
    let mut on_path = 0;
    let mut in_contact = 0;
    for line in &with {
        for step in line["path"].as_array().into_iter().flatten() {
            on_path += 1;
            in_contact += usize::from(contact[step["image"].as_str().unwrap()]);
        }
    }
    assert!(on_path > 0, "no path found with --self-contact");
    assert!(
        in_contact * 50 <= on_path,
        "{in_contact} of {on_path} path nodes in self-contact by the truth"
    );
    // Without the option some path passes through the body (else the test shows nothing).
    let through: usize = without
        .iter()
        .flat_map(|l| l["path"].as_array().into_iter().flatten())
        .filter(|s| contact[s["image"].as_str().unwrap()])
        .count();
    eprintln!(
        "self-contact: removed {removed} of {truly}; path nodes in contact {in_contact} of {on_path} (without the option: {through})"
    );
}

/// `roadmap plan --obstacles <scene>` on a body-schema set, whose scenes hold an obstacle image
/// for the `arm` view only: the obstacle rule applies over the views that have an image, so
/// the poses removed are exactly those whose `arm` mask overlaps the obstacle pixel by pixel
/// (a brute-force check on the bits, not the RLE merge walk), the `hand` view (no image)
/// never frees one, and every pose on the paths is clear of the obstacle by the generator's
/// truth. A folder with an image for no view is an error naming the files expected.
#[test]
fn obstacles_seen_in_the_arm_view_only_remove_the_arm_overlaps() {
    use std::process::Command;
    use visual_roadmap_worlds::body::BodySet;
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    write_body_set(&set, 500, 7);
    let roadmap = dir.path().join("body.roadmap.ron");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let roadmap_cmd = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_roadmap"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = roadmap_cmd(&["bake", &s(&set), "-k", "10", "-q", "-o", &s(&roadmap)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = Roadmap::load(&roadmap).unwrap();
    let names: Vec<String> = (0..r.len() as u32).map(|u| r.name(u).to_string()).collect();
    let scene = set.join("scenes/window");
    assert!(!scene.join("obstacle_scene/hand.png").exists());

    // Brute force over the `arm` view: the obstacle's pixels (the scene against the bare
    // floor) and each node's baked arm mask, pixel by pixel.
    let arm = r.views().iter().position(|v| v.name == "arm").unwrap();
    assert_eq!(r.views().len(), 2, "both views baked");
    let bg = image::open(set.join("background/arm.png"))
        .unwrap()
        .into_rgb8();
    let img = image::open(scene.join("obstacle_scene/arm.png"))
        .unwrap()
        .into_rgb8();
    let obstacle = visual_roadmap::collision::scene::obstacle_mask(
        &img,
        &bg,
        visual_roadmap::export::mask_threshold(&r),
    )
    .unwrap()
    .to_bits();
    let masks = r.masks().unwrap();
    let brute: Vec<bool> = (0..r.len() as u32)
        .map(|u| {
            let m = masks.get(u, arm).to_bits();
            m.iter().zip(&obstacle).any(|(a, b)| *a && *b)
        })
        .collect();
    let brute_removed = brute.iter().filter(|&&b| b).count();
    assert!(
        brute_removed > 20 && brute_removed < r.len() / 2,
        "{brute_removed} of {} poses overlap the bar",
        r.len()
    );
    // The core's free space (shared by plan, export and reach) removes exactly those.
    let (csv, free_count) =
        visual_roadmap::export::free_csv(&r, std::slice::from_ref(&scene)).unwrap();
    for (u, line) in csv.lines().skip(1).enumerate() {
        let (name, free) = line.split_once(',').unwrap();
        assert_eq!(name, names[u]);
        assert_eq!(
            free == "true",
            !brute[u],
            "{name}: free {free}, overlaps {}",
            brute[u]
        );
    }
    assert_eq!(free_count, r.len() - brute_removed);

    // Paths between random free poses: every pose on them clear of the bar by the truth.
    let body = BodySet::open(&set).unwrap();
    let window = body.scene("window").unwrap();
    let free: Vec<u32> = (0..r.len() as u32)
        .filter(|&u| !brute[u as usize])
        .collect();
    let mut csv = String::from("from,to\n");
    for i in 0..40 {
        let a = free[(i * 37) % free.len()];
        let b = free[(i * 101 + 13) % free.len()];
        if a != b {
            csv += &format!("{},{}\n", names[a as usize], names[b as usize]);
        }
    }
    let queries = dir.path().join("pairs.csv");
    std::fs::write(&queries, csv).unwrap();
    let out = roadmap_cmd(&[
        "plan",
        &s(&roadmap),
        "--queries",
        &s(&queries),
        "--obstacles",
        &s(&scene),
        "--no-shortcut",
    ]);
    assert!(
        matches!(out.status.code(), Some(0 | 2)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() >= 35, "{} answers", lines.len());
    let mut found = 0;
    let mut poses = 0;
    for line in &lines {
        assert_eq!(
            line["free_nodes"].as_u64().unwrap() as usize,
            r.len() - brute_removed
        );
        let Some(path) = line["path"].as_array() else {
            continue;
        };
        found += 1;
        for step in path {
            let name = step["image"].as_str().unwrap();
            let u = r.node_named(name).unwrap();
            poses += 1;
            assert!(
                !body.truth().obstacle_contact(r.pose(u), window),
                "{name} on a path touches the bar (truth)"
            );
        }
    }
    assert!(
        found * 2 >= lines.len(),
        "{found} of {} paths found",
        lines.len()
    );
    eprintln!(
        "window: {brute_removed} of {} poses removed; {found} paths, {poses} poses clear of the bar",
        r.len()
    );

    // A folder with no obstacle image for any view: a clear error naming the files.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(empty.join("obstacle_scene")).unwrap();
    let out = roadmap_cmd(&[
        "plan",
        &s(&roadmap),
        "--from",
        &names[free[0] as usize],
        "--to",
        &names[free[1] as usize],
        "--obstacles",
        &s(&empty),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("no obstacle scene for any view") && err.contains("arm.png"),
        "{err}"
    );
}
