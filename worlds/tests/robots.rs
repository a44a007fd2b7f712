//! Robot worlds: analytic ground-truth cases, pixel-by-pixel mask oracles, interpolation,
//! edge and path checks, determinism and the bundled asset's exact regeneration.

use std::collections::BTreeMap;
use std::path::Path;

use visual_roadmap_worlds::robots::geom2::Shape2;
use visual_roadmap_worlds::robots::world::{Obstacle, Scene};
use visual_roadmap_worlds::robots::{
    CheckMode, GenerateConfig, Renderer, RobotError, RobotKind, TruthSet, World, generate,
};

fn scene(name: &str, obstacles: Vec<Obstacle>) -> Scene {
    Scene {
        name: name.into(),
        description: String::new(),
        obstacles,
    }
}

fn planar_box(cx: f64, cy: f64, hx: f64, hy: f64) -> Obstacle {
    Obstacle::Planar(Shape2::Box {
        center: [cx, cy],
        half: [hx, hy],
        angle_deg: 0.0,
    })
}

/// arm2 with two test scenes: a box the stretched-out arm along +x certainly touches, and
/// one it certainly misses.
fn arm2_with_test_scenes() -> Renderer {
    let mut w = World::standard(RobotKind::Arm2, 100, 1, 0);
    w.scenes = vec![
        scene("touch", vec![planar_box(0.6, 0.0, 0.05, 0.05)]),
        scene("miss", vec![planar_box(0.0, 0.7, 0.1, 0.1)]),
        // The arm ends at x = 0.85 with a 0.05 cap: 0.9 exactly; a box starting at 0.95 is
        // 0.05 (2.5 px) away.
        scene("near", vec![planar_box(1.0, 0.0, 0.05, 0.3)]),
    ];
    Renderer::new(&w)
}

#[test]
fn analytic_planar_link_touches_box_or_not() {
    let r = arm2_with_test_scenes();
    let straight = [0.0, 0.0];
    assert!(r.collides_geometric(&straight, 0));
    assert!(r.collides_image(&straight, 0));
    assert!(!r.collides_geometric(&straight, 1));
    assert!(!r.collides_image(&straight, 1));
    assert!(!r.collides_geometric(&straight, 2));
    assert!(!r.collides_image(&straight, 2));
    // Pointing up (+y), the arm reaches y = 0.9 and hits the "miss" box (0.6..0.8).
    let up = [90.0, 0.0];
    assert!(r.collides_geometric(&up, 1));
    assert!(r.collides_image(&up, 1));
    assert!(!r.collides_geometric(&up, 0));
}

#[test]
fn mask_matches_pixel_by_pixel_oracle() {
    // Oracle: for every pixel, sample the 4x4 grid directly against the workspace capsules.
    let w = World::standard(RobotKind::Arm3, 48, 1, 0);
    let r = Renderer::new(&w);
    let q = [33.3, -121.0, 77.7];
    let shapes = w.planar_shapes(&q);
    let out = r.render(&q, 0);
    let mut set = 0;
    for py in 0..48u32 {
        for px in 0..48u32 {
            let mut hit = false;
            for j in 0..4 {
                for i in 0..4 {
                    let u = px as f64 + (i as f64 + 0.5) / 4.0;
                    let v = py as f64 + (j as f64 + 0.5) / 4.0;
                    // Pixel -> workspace: 48 px span [-1, 1].
                    let p = [u / 24.0 - 1.0, 1.0 - v / 24.0];
                    hit |= shapes.iter().any(|s| s.sdf(p) <= 1e-9);
                }
            }
            let m = out.mask.get_pixel(px, py)[0];
            assert_eq!(m == 255, hit, "pixel ({px},{py})");
            set += hit as usize;
            // Background pixels are exactly the background image.
            if !hit {
                assert_eq!(
                    out.image.get_pixel(px, py),
                    r.background(0).get_pixel(px, py)
                );
            }
        }
    }
    assert!(set > 30, "the arm covers pixels ({set})");
    // Fully covered interior pixels carry the link colour exactly.
    let c = w.links()[0].1;
    let p = r.world_to_pixel([
        0.1 * 33.3f64.to_radians().cos(),
        0.1 * 33.3f64.to_radians().sin(),
    ]);
    let px = out.image.get_pixel(p[0] as u32, p[1] as u32);
    assert_eq!((px[0], px[1], px[2]), c);
}

#[test]
fn image_overlap_equals_mask_and_oracle() {
    // The fast overlap test against a pixel-by-pixel AND of the rendered masks.
    for kind in [RobotKind::Mobile, RobotKind::Arm3, RobotKind::Spatial3] {
        let w = World::standard(kind, 40, 60, 5);
        let r = Renderer::new(&w);
        for i in 0..60 {
            let q = visual_roadmap_worlds::robots::generate::sample_pose(&w, i);
            for sc in 0..w.scenes.len() {
                for v in 0..w.view_names().len() {
                    let mask = r.render(&q, v).mask;
                    let obst = &r.scenes()[sc].masks[v];
                    let oracle = mask.as_raw().iter().zip(obst).any(|(&m, &o)| m > 0 && o);
                    assert_eq!(
                        r.overlaps_in_view(&q, sc, v),
                        oracle,
                        "{kind:?} {i} scene {sc} view {v}"
                    );
                }
            }
        }
    }
}

#[test]
fn spatial_analytic_and_occluder() {
    let mut w = World::standard(RobotKind::Spatial3, 64, 1, 0);
    // Arm pointing along +x: shoulder at z 0.4, upper arm horizontal to x 0.5, forearm to
    // x 0.95. A box at x 0.7..0.8 around the arm's height touches; one behind the base (-x)
    // misses.
    let touch = Obstacle::Box3 {
        min: [0.7, -0.1, 0.0],
        max: [0.8, 0.1, 0.45],
    };
    let miss = Obstacle::Box3 {
        min: [-0.8, -0.1, 0.0],
        max: [-0.7, 0.1, 0.45],
    };
    w.scenes.push(scene("touch", vec![touch]));
    w.scenes.push(scene("miss", vec![miss]));
    let r = Renderer::new(&w);
    let (touch, miss) = (w.scenes.len() - 2, w.scenes.len() - 1);
    let q = [0.0, 0.0, 0.0];
    assert!(r.collides_geometric(&q, touch));
    assert!(r.collides_image(&q, touch));
    assert!(!r.collides_geometric(&q, miss));
    // Raising the shoulder to 45 degrees lifts the whole arm clear of the box top (0.45).
    let q_up = [0.0, 45.0, 0.0];
    assert!(!r.collides_geometric(&q_up, touch));
    // The occluder never collides, overlaps in cam0 for many poses and never in cam1, so the
    // all-views image test never fires.
    let occ = w.scene_index("occluder").unwrap();
    let mut cam0 = 0;
    for i in 0..80 {
        let q = visual_roadmap_worlds::robots::generate::sample_pose(
            &World {
                seed: 9,
                ..w.clone()
            },
            i,
        );
        assert!(!r.collides_geometric(&q, occ));
        assert!(
            !r.overlaps_in_view(&q, occ, 1),
            "pose {i} overlaps the occluder in cam1"
        );
        assert!(!r.collides_image(&q, occ));
        cam0 += r.overlaps_in_view(&q, occ, 0) as usize;
    }
    assert!(
        cam0 > 40,
        "the occluder hides the arm in cam0 in most poses ({cam0}/80)"
    );
}

#[test]
fn interpolation_wraps_or_stays_within_limits() {
    let arm2 = World::standard(RobotKind::Arm2, 32, 1, 0);
    let steps = arm2.interpolate(&[170.0, 0.0], &[-170.0, 0.5]);
    assert_eq!(steps.len(), 21); // 20 degrees the short way, 1 degree steps
    assert!(
        steps
            .iter()
            .all(|q| q[0] >= 170.0 - 1e-9 || q[0] <= -170.0 + 1e-9)
    );
    assert_eq!(steps[20], vec![-170.0, 0.5]);
    let scara = World::standard(RobotKind::Scara, 32, 1, 0);
    let steps = scara.interpolate(&[120.0, 0.0], &[-120.0, 0.0]);
    assert_eq!(steps.len(), 241); // linear through 0, never across the +-125 limit
    assert!(steps.iter().all(|q| q[0].abs() <= 120.0 + 1e-9));
    for w in steps.windows(2) {
        assert!((w[1][0] - w[0][0]).abs() <= 1.0 + 1e-9);
    }
    let mobile = World::standard(RobotKind::Mobile, 32, 1, 0);
    assert_eq!(mobile.interpolate(&[0.0, 0.0], &[0.3, -0.1]).len(), 31);
}

fn make_set(kind: RobotKind, n: usize, size: u32, seed: u64, out: &Path) {
    generate(&GenerateConfig {
        kind,
        count: n,
        size,
        seed,
        out: out.to_path_buf(),
        overwrite: true,
    })
    .unwrap();
}

#[test]
fn edge_check_analytic() {
    // A scara-like arm moving q1 from +100 to -100 must sweep through 0 (+x), where a box
    // waits; arm2 moving 100 -> -100 goes the short way round through 180 (-x) and misses.
    let dir = tempfile::tempdir().unwrap();
    for (kind, expect_safe) in [(RobotKind::Scara, false), (RobotKind::Arm2, true)] {
        let out = dir.path().join(kind.name());
        make_set(kind, 4, 48, 0, &out);
        let set = TruthSet::open(&out).unwrap();
        let mut w = set.world().clone();
        w.scenes = vec![scene("wall", vec![planar_box(0.6, 0.0, 0.05, 0.05)])];
        let r = Renderer::new(&w);
        let a = [100.0, 0.0];
        let b = [-100.0, 0.0];
        for q in [a, b] {
            assert!(!r.collides_geometric(&q, 0));
        }
        let steps = w.interpolate(&a, &b);
        let hit = steps.iter().any(|q| r.collides_geometric(q, 0));
        assert_eq!(!hit, expect_safe, "{kind:?}");
        let hit_img = steps.iter().any(|q| r.collides_image(q, 0));
        assert_eq!(!hit_img, expect_safe, "{kind:?} image");
    }
}

#[test]
fn set_layout_truth_and_checkers() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("arm3");
    make_set(RobotKind::Arm3, 40, 48, 11, &out);
    for f in [
        "images/top/00000.png",
        "masks/top/00039.png",
        "background/top.png",
        "obstacle_scene/top.png",
        "scenes/boxes/obstacle_scene/top.png",
        "scenes/narrow/obstacle_scene/top.png",
        "truth/scenes/narrow/collisions.csv",
        "truth/scenes/boxes/obstacle_mask/top.png",
        "truth/summary.csv",
        "points/top.csv",
        "world.ron",
        "links.ron",
        "poses.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let poses = std::fs::read_to_string(out.join("poses.csv")).unwrap();
    assert!(poses.starts_with("image,q1_deg,q2_deg,q3_deg\n00000.png,"));
    assert_eq!(poses.lines().count(), 41);
    let points = std::fs::read_to_string(out.join("points/top.csv")).unwrap();
    assert_eq!(points.lines().count(), 1 + 40 * 3 * 5);
    // The truth columns agree with fresh tests on the opened set.
    let set = TruthSet::open(&out).unwrap();
    let csv = std::fs::read_to_string(out.join("truth/scenes/narrow/collisions.csv")).unwrap();
    let sc = set.scene(Some("narrow")).unwrap();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let q = set.pose(f[0]).unwrap();
        assert_eq!(
            f[1] == "1",
            set.collides(q, sc, CheckMode::Geometric),
            "{line}"
        );
        assert_eq!(f[2] == "1", set.collides(q, sc, CheckMode::Image), "{line}");
    }
    // Edge check of a pose with itself is its own collision test; a path of free poses
    // with colliding edges is reported.
    let free: Vec<String> = csv
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("0"))
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    let v = set
        .edge_check_names(&free[0], &free[0], sc, CheckMode::Geometric)
        .unwrap();
    assert!(v.safe());
    let verdict = set.path_check(&free, sc, CheckMode::Geometric).unwrap();
    assert!(verdict.colliding_nodes.is_empty());
    assert_eq!(verdict.edges, free.len() - 1);
    // Oracle for the edges: an independent interpolation (shortest turn via atan2) at 0.25
    // degree steps. It contains every 1-degree pose, so each edge the checker calls bad is
    // bad here too, at the same place; safe edges may rarely graze between 1-degree steps.
    let dense = |a: &[f64], b: &[f64]| -> Vec<Vec<f64>> {
        let d: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(x, y)| {
                let r = (y - x).to_radians();
                r.sin().atan2(r.cos()).to_degrees()
            })
            .collect();
        let n = 4 * d
            .iter()
            .map(|v| v.abs().ceil() as usize)
            .max()
            .unwrap()
            .max(1);
        (0..=n)
            .map(|i| {
                a.iter()
                    .zip(&d)
                    .map(|(x, dv)| x + dv * i as f64 / n as f64)
                    .collect()
            })
            .collect()
    };
    let (mut bad, mut grazes) = (0, 0);
    for w2 in free.windows(2) {
        let (a, b) = (set.pose(&w2[0]).unwrap(), set.pose(&w2[1]).unwrap());
        let v = set.edge_check(a, b, sc, CheckMode::Geometric);
        let brute = dense(a, b)
            .iter()
            .any(|q| set.collides(q, sc, CheckMode::Geometric));
        if let Some((i, q)) = &v.first_collision {
            assert!(brute, "{w2:?}");
            assert!(set.collides(q, sc, CheckMode::Geometric));
            let steps = set.world().interpolate(a, b);
            assert!(
                steps[..*i]
                    .iter()
                    .all(|q| !set.collides(q, sc, CheckMode::Geometric))
            );
            bad += 1;
        } else {
            grazes += brute as usize;
        }
    }
    assert_eq!(bad, verdict.bad_edges.len());
    assert!(
        bad > 0,
        "random free poses of the narrow scene are joined through obstacles"
    );
    assert!(
        grazes * 10 <= bad,
        "1-degree steps miss few collisions ({grazes} of {bad})"
    );
    // Path files: lines or JSON.
    let p = dir.path().join("path.txt");
    std::fs::write(&p, format!("# a path\n{}\n\n{}\n", free[0], free[1])).unwrap();
    assert_eq!(
        visual_roadmap_worlds::robots::truth::read_path_file(&p).unwrap(),
        free[..2].to_vec()
    );
    std::fs::write(&p, format!("[\"{}\", \"{}\"]", free[0], free[1])).unwrap();
    assert_eq!(
        visual_roadmap_worlds::robots::truth::read_path_file(&p).unwrap(),
        free[..2].to_vec()
    );
    // Errors name what is wrong.
    let e = set.pose("nope.png").unwrap_err();
    assert!(matches!(e, RobotError::UnknownImage { .. }) && e.to_string().contains("nope.png"));
    assert!(matches!(
        set.scene(Some("moon")),
        Err(RobotError::UnknownScene { .. })
    ));
    // A hand-edited world.ron whose body lost a link no longer matches its three joints.
    let ron_path = out.join("world.ron");
    let good = std::fs::read_to_string(&ron_path).unwrap();
    let cut = good
        .rfind("(\n                name: \"link3\"")
        .expect("link3 entry");
    let end = cut + good[cut..].find("\n            ),").unwrap() + 15;
    std::fs::write(&ron_path, format!("{}{}", &good[..cut], &good[end..])).unwrap();
    let e = TruthSet::open(&out).unwrap_err().to_string();
    assert!(
        e.contains("world.ron") && e.contains("needs 2 joints"),
        "{e}"
    );
    std::fs::write(&ron_path, &good).unwrap();
    assert!(TruthSet::open(&out).is_ok());
    std::fs::write(
        out.join("poses.csv"),
        "image,q1_deg,q2_deg,q3_deg\n00000.png,1,x,3\n",
    )
    .unwrap();
    let e = TruthSet::open(&out).unwrap_err().to_string();
    assert!(e.contains("poses.csv:2") && e.contains("`x`"), "{e}");
}

#[test]
fn bad_parameters_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = |count, size| GenerateConfig {
        kind: RobotKind::Arm2,
        count,
        size,
        seed: 0,
        out: dir.path().join("x"),
        overwrite: false,
    };
    assert!(matches!(
        generate(&cfg(0, 64)),
        Err(RobotError::BadParam { .. })
    ));
    assert!(matches!(
        generate(&cfg(3, 8)),
        Err(RobotError::BadParam { .. })
    ));
    assert!(!dir.path().join("x").exists());
    generate(&cfg(2, 16)).unwrap();
    // A second run refuses to overwrite.
    assert!(matches!(generate(&cfg(2, 16)), Err(RobotError::Write(_))));
}

fn read_tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn generation_is_deterministic_across_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    let mut trees = Vec::new();
    for (k, threads) in [1usize, 3].into_iter().enumerate() {
        let out = dir.path().join(format!("s{k}"));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| make_set(RobotKind::Spatial3, 12, 32, 4, &out));
        trees.push(read_tree(&out));
    }
    assert_eq!(trees[0].len(), trees[1].len());
    for (name, bytes) in &trees[0] {
        assert!(trees[1].get(name) == Some(bytes), "{name} differs");
    }
}

#[test]
fn bundled_arm3_assets_regenerate_byte_for_byte() {
    // assets/robots/README.md: the exact command and seed.
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/robots/arm3");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("arm3");
    make_set(RobotKind::Arm3, 3000, 64, 1, &out);
    let (a, b) = (read_tree(&assets), read_tree(&out));
    assert_eq!(a.len(), b.len(), "file count");
    for (name, bytes) in &b {
        assert!(
            a.get(name) == Some(bytes),
            "{name} differs from the bundled asset"
        );
    }
}

#[test]
fn tracked_points_lie_on_the_rendered_robot() {
    // Points and images share one pixel frame: every link's middle point falls on a mask
    // pixel; planar links chain (tip of link k = joint of link k+1) from the image centre.
    for kind in [
        RobotKind::Arm3,
        RobotKind::Scara,
        RobotKind::Mobile,
        RobotKind::Spatial3,
    ] {
        let w = World::standard(kind, 64, 30, 2);
        let r = Renderer::new(&w);
        for i in 0..30 {
            let q = visual_roadmap_worlds::robots::generate::sample_pose(&w, i);
            for v in 0..w.view_names().len() {
                let pts = r.tracked_points(&q, v);
                let mask = r.render(&q, v).mask;
                for link in &pts {
                    let p = if kind == RobotKind::Mobile {
                        link[0]
                    } else {
                        link[1]
                    };
                    let (x, y) = (p[0].floor() as u32, p[1].floor() as u32);
                    assert_eq!(
                        mask.get_pixel(x, y)[0],
                        255,
                        "{kind:?} pose {i} view {v} {p:?}"
                    );
                }
                if matches!(kind, RobotKind::Arm3 | RobotKind::Scara) {
                    assert!(
                        (pts[0][0][0] - 32.0).abs() < 1e-9 && (pts[0][0][1] - 32.0).abs() < 1e-9
                    );
                    for k in 1..pts.len() {
                        let (a, b) = (pts[k - 1][2], pts[k][0]);
                        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
                    }
                }
            }
        }
    }
}

/// A game's obstacle, moved in its scene, gives the masks the generator's camera model
/// renders: pixels whose centre lies inside the box are set, pixels farther than half a pixel
/// diagonal from it are clear (analytic), and moving the box by a whole number of pixels
/// shifts the mask by exactly that many pixels.
#[test]
fn obstacle_masks_follow_the_obstacle_position() {
    let world = World::standard(RobotKind::Arm3, 64, 10, 1);
    let r = Renderer::new(&world);
    let half_extent = 1.0; // arm3's top camera: the square [-1, 1]^2 fills 64 px
    let px_per_unit = 64.0 / (2.0 * half_extent);
    let make = |cx: f64| Shape2::Box {
        center: [cx, 0.3],
        half: [0.15, 0.1],
        angle_deg: 25.0,
    };
    let masks = r.obstacle_masks(&[Obstacle::Planar(make(0.4))]);
    assert_eq!(masks.len(), 1);
    let m = &masks[0];
    let (mut inside, mut outside) = (0, 0);
    for py in 0..64usize {
        for px in 0..64usize {
            let p = [
                (px as f64 + 0.5) / px_per_unit - half_extent,
                half_extent - (py as f64 + 0.5) / px_per_unit,
            ];
            let d = make(0.4).sdf(p) * px_per_unit;
            if d < 0.0 {
                assert!(
                    m[py * 64 + px],
                    "pixel ({px}, {py}) has its centre in the box"
                );
                inside += 1;
            } else if d > std::f64::consts::SQRT_2 / 2.0 + 1e-9 {
                assert!(!m[py * 64 + px], "pixel ({px}, {py}) is clear of the box");
                outside += 1;
            }
        }
    }
    assert!(
        inside > 50 && outside > 3000,
        "{inside} inside, {outside} outside"
    );
    // 8 px to the right = 0.25 units.
    let moved = &r.obstacle_masks(&[Obstacle::Planar(make(0.4 + 8.0 / px_per_unit))])[0];
    for py in 0..64usize {
        for px in 8..64usize {
            assert_eq!(
                moved[py * 64 + px],
                m[py * 64 + px - 8],
                "pixel ({px}, {py})"
            );
        }
    }
    // No obstacle, no mask; the bundled scene's masks are what the scene renders.
    assert!(r.obstacle_masks(&[]).iter().all(|v| v.iter().all(|&b| !b)));
    for (scene, prepared) in world.scenes.iter().zip(r.scenes()) {
        assert_eq!(r.obstacle_masks(&scene.obstacles), prepared.masks);
    }
}
