//! Tests of `roadmap generate office`: analytic ground truth, pixel checks, determinism and
//! the bundled set's exact regeneration.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use visual_roadmap_worlds::office::raycast::{Rot3, Vec3};
use visual_roadmap_worlds::office::sampling::{direction_deg, sample_poses};
use visual_roadmap_worlds::office::scene::{GazeComponent, Shape};
use visual_roadmap_worlds::office::{
    Category, DEFAULT_SCENE_RON, HeadPose, OfficeConfig, OfficeError, OfficeRenderer, OfficeScene,
    SceneError, generate_office, office_truth,
};

fn scene() -> OfficeScene {
    OfficeScene::from_ron(DEFAULT_SCENE_RON, "bundled").expect("bundled scene parses")
}

/// The eye point at a pose (independent of the renderer: head centre + rotated offset).
fn eye(s: &OfficeScene, pose: HeadPose) -> Vec3 {
    Vec3::from_array(s.head_center)
        + Rot3::head(pose.yaw_deg, pose.pitch_deg).apply(Vec3::from_array(s.gaze_camera.eye_offset))
}

/// The pose whose centre ray (from the eye, which moves with the head) passes through
/// `target`: fixed-point iteration, the eye offset being small.
fn aim(s: &OfficeScene, target: [f32; 3]) -> HeadPose {
    let mut pose = HeadPose {
        yaw_deg: 0.0,
        pitch_deg: 0.0,
    };
    for _ in 0..50 {
        let e = eye(s, pose);
        let (y, p) = direction_deg([e.x, e.y, e.z], target);
        pose = HeadPose {
            yaw_deg: y as f32,
            pitch_deg: p as f32,
        };
    }
    pose
}

fn center_of(s: &OfficeScene, name: &str) -> [f32; 3] {
    s.object(name)
        .unwrap_or_else(|| panic!("scene has {name}"))
        .shape
        .center()
}

fn label(s: &OfficeScene, pose: HeadPose) -> (Category, String) {
    let r = OfficeRenderer::new(s);
    let t = r.gaze_target(pose);
    (
        t.category,
        t.object
            .map_or("(none)".into(), |i| s.objects[i].name.clone()),
    )
}

#[test]
fn looking_at_the_screen_centre_hits_the_screen() {
    let s = scene();
    let pose = aim(&s, center_of(&s, "screen_display"));
    // The screen is straight ahead and a little below the eyes.
    assert!(pose.yaw_deg.abs() < 1e-3, "{pose:?}");
    assert!((-10.0..0.0).contains(&pose.pitch_deg), "{pose:?}");
    assert_eq!(label(&s, pose), (Category::Screen, "screen_display".into()));
    // The display glows (unshaded): the four centre pixels are exactly its colour.
    let img = OfficeRenderer::new(&s).render_gaze(pose);
    let (w, h) = (img.width() / 2, img.height() / 2);
    let want = s.object("screen_display").unwrap().color;
    for (x, y) in [(w - 1, h - 1), (w, h - 1), (w - 1, h), (w, h)] {
        assert_eq!(img.get_pixel(x, y).0, want, "pixel ({x}, {y})");
    }
}

#[test]
fn aiming_at_each_object_labels_it() {
    let s = scene();
    for (name, cat) in [
        ("keyboard", Category::Keyboard),
        ("mouse", Category::Mouse),
        ("pen", Category::Pen),
        ("window", Category::Space),
        ("poster", Category::Wall),
        ("door", Category::Wall),
    ] {
        let mut c = center_of(&s, name);
        if let Some(Shape::Cuboid { half_size, .. }) = s.object(name).map(|o| &o.shape) {
            // aim at the visible top face for flat things on the desk
            if half_size[1] < 0.02 {
                c[1] += half_size[1];
            }
        }
        let pose = aim(&s, c);
        assert_eq!(
            label(&s, pose),
            (cat, name.to_string()),
            "aiming at {name}: {pose:?}"
        );
    }
}

/// Straight down at yaw 0: an independent 2-D (y, z) oracle from the desk geometry decides
/// between the desk's front edge / top and the floor.
#[test]
fn looking_down_hits_desk_or_floor_as_the_geometry_says() {
    let s = scene();
    let Some(Shape::Cuboid {
        center: dc,
        half_size: dh,
        yaw_deg: 0.0,
    }) = s.object("desk_top").map(|o| o.shape.clone())
    else {
        panic!("desk_top is an unturned box")
    };
    let Some(Shape::Cuboid {
        center: kc,
        half_size: kh,
        yaw_deg: 0.0,
    }) = s.object("keyboard").map(|o| o.shape.clone())
    else {
        panic!("keyboard is an unturned box")
    };
    // Entry into an axis-aligned rectangle in the (y, z) plane, for the ray at `pitch`.
    let oracle = |pitch: f32| -> Category {
        let pose = HeadPose {
            yaw_deg: 0.0,
            pitch_deg: pitch,
        };
        let e = eye(&s, pose);
        let d = Rot3::head(0.0, pitch).apply(Vec3::new(0.0, 0.0, -1.0));
        let rect = |c: [f32; 3], h: [f32; 3]| -> Option<f32> {
            let ty = [(c[1] + h[1] - e.y) / d.y, (c[1] - h[1] - e.y) / d.y];
            let tz = [(c[2] + h[2] - e.z) / d.z, (c[2] - h[2] - e.z) / d.z];
            let t0 = ty[0].min(ty[1]).max(tz[0].min(tz[1]));
            let t1 = ty[0].max(ty[1]).min(tz[0].max(tz[1]));
            (t0 <= t1 && t0 > 0.0).then_some(t0)
        };
        match (rect(dc, dh), rect(kc, kh)) {
            (desk, Some(tk)) if desk.is_none_or(|td| tk < td) => Category::Keyboard,
            (Some(_), _) => Category::Desk,
            (None, _) => Category::Floor,
        }
    };
    let mut seen = BTreeMap::new();
    for tenth in 0..=300 {
        let pitch = -60.0 + tenth as f32 * 0.1; // -60 .. -30
        let want = oracle(pitch);
        // Rays within 0.02 degrees of an edge may go either way by float rounding.
        if oracle(pitch - 0.02) == want && oracle(pitch + 0.02) == want {
            let got = label(
                &s,
                HeadPose {
                    yaw_deg: 0.0,
                    pitch_deg: pitch,
                },
            )
            .0;
            assert_eq!(got, want, "pitch {pitch}");
        }
        *seen.entry(want).or_insert(0) += 1;
    }
    // The sweep really crosses floor (under the desk's front edge), desk and keyboard.
    assert_eq!(
        seen.keys().copied().collect::<Vec<_>>(),
        [Category::Keyboard, Category::Floor, Category::Desk]
    );
}

#[test]
fn looking_up_hits_front_wall_or_ceiling_by_the_planes() {
    let s = scene();
    let front_z = center_of(&s, "wall_front")[2] + 0.025;
    let ceiling_y = center_of(&s, "ceiling")[1] - 0.025;
    for pitch in [10.0f32, 25.0, 40.0] {
        let pose = HeadPose {
            yaw_deg: -20.0,
            pitch_deg: pitch,
        };
        let e = eye(&s, pose);
        let d = Rot3::head(pose.yaw_deg, pitch).apply(Vec3::new(0.0, 0.0, -1.0));
        let t_wall = (front_z - e.z) / d.z;
        let t_ceil = (ceiling_y - e.y) / d.y;
        let want = if t_wall < t_ceil {
            "wall_front"
        } else {
            "ceiling"
        };
        let hit = e + d * t_wall.min(t_ceil);
        // not on the poster or the screen
        assert!(hit.x < 0.6, "{hit:?}");
        assert_eq!(
            label(&s, pose),
            (Category::Wall, want.to_string()),
            "pitch {pitch}"
        );
    }
}

#[test]
fn head_view_shows_the_head_on_the_plain_background() {
    let s = scene();
    let r = OfficeRenderer::new(&s);
    let bg = s.head_camera.background;
    assert!(r.head_background().pixels().all(|p| p.0 == bg));
    let a = r.render_head(HeadPose {
        yaw_deg: 0.0,
        pitch_deg: 0.0,
    });
    let b = r.render_head(HeadPose {
        yaw_deg: 60.0,
        pitch_deg: 20.0,
    });
    // The camera looks at the head centre: the centre is head, the corners background.
    let (w, h) = (a.width(), a.height());
    for img in [&a, &b] {
        assert_ne!(img.get_pixel(w / 2, h / 2).0, bg);
        for (x, y) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
            assert_eq!(img.get_pixel(x, y).0, bg);
        }
    }
    let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(
        differing > (w * h / 10) as usize,
        "a turned head looks different ({differing} px)"
    );
}

#[test]
fn poses_stay_in_range_and_do_not_depend_on_n() {
    let s = scene();
    let a = sample_poses(&s, 50, 7);
    let b = sample_poses(&s, 500, 7);
    assert_eq!(a[..], b[..50]);
    assert_ne!(sample_poses(&s, 50, 8), a);
    let [y0, y1] = s.pose_sampling.yaw_range_deg;
    let [p0, p1] = s.pose_sampling.pitch_range_deg;
    assert!(
        b.iter()
            .all(|p| (y0..=y1).contains(&p.yaw_deg) && (p0..=p1).contains(&p.pitch_deg))
    );
    // Densest around the screen: more than a third within 15 degrees of its direction.
    let (sy, sp) = direction_deg(s.head_center, center_of(&s, "screen_display"));
    let near = b
        .iter()
        .filter(|p| (p.yaw_deg as f64 - sy).abs() < 15.0 && (p.pitch_deg as f64 - sp).abs() < 15.0)
        .count();
    assert!(near * 3 > b.len(), "{near} of {}", b.len());
}

#[test]
fn too_few_true_images_draw_extra_poses_for_the_rare_categories() {
    let s = scene();
    let cfg = OfficeConfig {
        n: 20,
        seed: 1,
        exemplars: 7,
        overwrite: false,
    };
    // 20 images cannot hold 7 exemplars of every category: extra poses that look at the
    // short ones are appended (and said so in `extra`).
    let truth = office_truth(&s, &cfg).unwrap();
    let added: usize = truth.extra.iter().map(|e| e.1).sum();
    assert!(added > 0);
    assert_eq!(truth.poses.len(), 20 + added);
    for (c, idx) in &truth.exemplars {
        assert_eq!(idx.len(), 7, "{c:?}");
    }
    let cfg = OfficeConfig { n: 0, ..cfg };
    assert!(matches!(
        office_truth(&s, &cfg),
        Err(OfficeError::Config(_))
    ));
}

#[test]
fn bad_scene_files_are_rejected_with_the_reason() {
    let e = OfficeScene::from_ron("OfficeScene(head_center: (0.0, 1.2))", "x.ron").unwrap_err();
    assert!(
        matches!(e, SceneError::Parse { .. }) && e.to_string().starts_with("x.ron:"),
        "{e}"
    );
    let dup = DEFAULT_SCENE_RON.replace("name: \"door\"", "name: \"poster\"");
    let e = OfficeScene::from_ron(&dup, "dup.ron").unwrap_err();
    assert!(e.to_string().contains("\"poster\" is used twice"), "{e}");
    let bad = DEFAULT_SCENE_RON.replace("target: \"keyboard\"", "target: \"keybord\"");
    let e = OfficeScene::from_ron(&bad, "t.ron").unwrap_err();
    assert!(
        e.to_string()
            .contains("\"keybord\" is not the name of any object"),
        "{e}"
    );
    let bad = DEFAULT_SCENE_RON.replace("fov_deg: 55.0", "fov_deg: 0.0");
    assert!(OfficeScene::from_ron(&bad, "f.ron").is_err());
}

fn read_tree(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// A small scene variant in which every category is looked at often enough for 2 exemplars
/// out of 80 images (the window gets its own mixture component).
fn small_scene() -> OfficeScene {
    let mut s = scene();
    s.pose_sampling.components.push(GazeComponent::Around {
        target: "window".into(),
        weight: 0.1,
        sigma_deg: [3.0, 3.0],
    });
    s
}

#[test]
fn small_set_is_byte_identical_across_runs_and_thread_counts_and_consistent() {
    let s = small_scene();
    let dir = tempfile::tempdir().unwrap();
    let cfg = OfficeConfig {
        n: 80,
        seed: 42,
        exemplars: 2,
        overwrite: false,
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (a, truth) = one
        .install(|| generate_office(&s, "scene text", &cfg, &dir.path().join("a")))
        .unwrap();
    let four = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let (b, _) = four
        .install(|| generate_office(&s, "scene text", &cfg, &dir.path().join("b")))
        .unwrap();
    let (ta, tb) = (read_tree(&a), read_tree(&b));
    assert_eq!(
        ta.len(),
        80 * 2 + 6,
        "{:?}",
        ta.keys()
            .filter(|k| !k.starts_with("images"))
            .collect::<Vec<_>>()
    );
    assert!(ta == tb, "the two runs differ");

    // labels.csv agrees with the renderer, probabilities.csv with labels.csv, exemplars are
    // truly of their category.
    let labels = String::from_utf8(ta[Path::new("truth/labels.csv")].clone()).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let r = OfficeRenderer::new(&s);
    let mut by_name = BTreeMap::new();
    for (i, line) in labels.lines().skip(1).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], format!("{i:05}.png"));
        assert_eq!(f[1], r.gaze_target(truth.poses[i]).category.as_str());
        *counts.entry(f[1].to_string()).or_default() += 1;
        by_name.insert(f[0].to_string(), f[1].to_string());
    }
    let probs = String::from_utf8(ta[Path::new("truth/probabilities.csv")].clone()).unwrap();
    assert!(probs.starts_with("category,share\n"));
    let mut total = 0.0;
    for line in probs.lines().skip(1) {
        let (c, v) = line.split_once(',').unwrap();
        let v: f64 = v.parse().unwrap();
        let want = *counts.get(c).unwrap_or(&0) as f64 / 80.0;
        assert!((v - want).abs() < 1e-6, "{c}: {v} vs {want}");
        total += v;
    }
    assert!((total - 1.0).abs() < 1e-5);
    let ex: BTreeMap<String, Vec<String>> =
        ron::from_str(std::str::from_utf8(&ta[Path::new("exemplars.ron")]).unwrap()).unwrap();
    assert_eq!(ex.len(), 8, "{ex:?}");
    for (c, names) in &ex {
        assert_eq!(names.len(), 2);
        for n in names {
            assert_eq!(&by_name[n], c, "exemplar {n} of {c}");
        }
    }
    let poses = String::from_utf8(ta[Path::new("poses.csv")].clone()).unwrap();
    assert!(poses.starts_with("image,yaw_deg,pitch_deg\n00000.png,"));
    assert_eq!(ta[Path::new("world.ron")], b"scene text");
}

/// The bundled set `assets/office/set/` regenerates exactly (command in assets/office/README.md).
#[test]
fn bundled_set_regenerates_exactly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/office");
    let bundled = root.join("set");
    assert!(bundled.is_dir(), "missing {}", bundled.display());
    let text = std::fs::read_to_string(root.join("scene.ron")).unwrap();
    let s = OfficeScene::from_ron(&text, "assets/office/scene.ron").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cfg = OfficeConfig {
        n: 4500,
        seed: 2018,
        exemplars: 7,
        overwrite: false,
    };
    let (fresh, _) = generate_office(&s, &text, &cfg, &dir.path().join("set")).unwrap();
    let (want, got) = (read_tree(&bundled), read_tree(&fresh));
    assert_eq!(want.len(), got.len());
    for (k, v) in &want {
        assert!(
            got.get(k) == Some(v),
            "{} differs from a fresh run",
            k.display()
        );
    }
}

/// Pixel-by-pixel oracle: aim at the window (emissive, so unshaded) and project it with the
/// documented pinhole model (vertical fov, x right, y down, pixel corners at integers):
/// pixels whose four corner rays all land inside the window rectangle are exactly the window
/// colour, pixels whose corners all land outside it are not.
#[test]
fn gaze_pixels_match_the_projected_window() {
    let s = scene();
    let win = s.object("window").unwrap();
    let Shape::Cuboid {
        center: c,
        half_size: h,
        yaw_deg: 0.0,
    } = win.shape
    else {
        panic!()
    };
    let face_x = c[0] + h[0];
    // Off-centre pose so the window is not symmetric in the image.
    let mut pose = aim(&s, c);
    pose.yaw_deg -= 6.0;
    pose.pitch_deg += 4.0;
    let img = OfficeRenderer::new(&s).render_gaze(pose);
    let g = &s.gaze_camera;
    let r = Rot3::head(pose.yaw_deg, pose.pitch_deg);
    let (right, up, fwd) = (
        r.apply(Vec3::new(1.0, 0.0, 0.0)),
        r.apply(Vec3::new(0.0, 1.0, 0.0)),
        r.apply(Vec3::new(0.0, 0.0, -1.0)),
    );
    let e = eye(&s, pose);
    let th = (g.fov_deg.to_radians() / 2.0).tan();
    let inside = |px: f32, py: f32| {
        let u = (2.0 * px / g.width as f32 - 1.0) * th;
        let v = (1.0 - 2.0 * py / g.height as f32) * th;
        let d = fwd + right * u + up * v;
        let t = (face_x - e.x) / d.x;
        let p = e + d * t;
        t > 0.0 && (p.y - c[1]).abs() < h[1] && (p.z - c[2]).abs() < h[2]
    };
    let (mut n_in, mut n_out) = (0, 0);
    for y in 0..g.height {
        for x in 0..g.width {
            let corners = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(dx, dy)| inside((x + dx) as f32, (y + dy) as f32));
            let px = img.get_pixel(x, y).0;
            if corners.iter().all(|&b| b) {
                assert_eq!(px, win.color, "pixel ({x}, {y}) inside the window");
                n_in += 1;
            } else if corners.iter().all(|&b| !b) {
                assert_ne!(px, win.color, "pixel ({x}, {y}) outside the window");
                n_out += 1;
            }
        }
    }
    assert!(n_in > 50 && n_out > 500, "{n_in} inside, {n_out} outside");
}

#[test]
fn unambiguous_means_the_central_rays_agree() {
    let s = scene();
    let r = OfficeRenderer::new(&s);
    assert!(r.gaze_unambiguous(aim(&s, center_of(&s, "screen_display"))));
    // Aimed at the middle of the bezel's top edge: half the central rays see the wall.
    let Shape::Cuboid {
        center: c,
        half_size: h,
        ..
    } = s.object("screen_bezel").unwrap().shape
    else {
        panic!()
    };
    let edge = aim(&s, [c[0], c[1] + h[1], c[2] + h[2]]);
    let above = r.gaze_target(HeadPose {
        pitch_deg: edge.pitch_deg + 1.0,
        ..edge
    });
    let below = r.gaze_target(HeadPose {
        pitch_deg: edge.pitch_deg - 1.0,
        ..edge
    });
    assert_eq!(
        (above.category, below.category),
        (Category::Wall, Category::Screen)
    );
    assert!(!r.gaze_unambiguous(edge));
}
