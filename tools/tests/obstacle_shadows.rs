//! `--obstacle-shadows remove|keep` on `roadmap plan` and `roadmap export --free`, on a set
//! with a shadowed floor whose truth is known by construction: a one-view set of a small red
//! robot square at every cell of a grid over a grey floor, and an obstacle scene holding a
//! blue box and, apart from it, a cast shadow (the floor dimmed by one ratio). `remove` takes
//! the shadow out of the obstacle, so exactly the nodes whose square meets the box are
//! removed; `keep` counts the shadow as obstacle and removes those that meet the box or the
//! shadow.

use std::path::Path;
use std::process::Command;

use image::{Rgb, RgbImage};
use visual_roadmap::io::{write_atomic, write_png_atomic};

const W: u32 = 40;
const H: u32 = 40;
const FLOOR: [u8; 3] = [150, 140, 130];
/// The robot: a 4x4 square with its corner at each grid cell.
const SIDE: u32 = 4;
const STEP: u32 = 3;

fn in_rect(x: u32, y: u32, r: (u32, u32, u32, u32)) -> bool {
    (r.0..r.2).contains(&x) && (r.1..r.3).contains(&y)
}

const BOX: (u32, u32, u32, u32) = (4, 4, 12, 14);
const SHADOW: (u32, u32, u32, u32) = (20, 18, 34, 30);

/// Robot corners: every grid cell whose square fits in the image.
fn corners() -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for y in (1..H - SIDE - 1).step_by(STEP as usize) {
        for x in (1..W - SIDE - 1).step_by(STEP as usize) {
            out.push((x, y));
        }
    }
    out
}

fn meets(c: (u32, u32), r: (u32, u32, u32, u32)) -> bool {
    (c.0..c.0 + SIDE).any(|x| (c.1..c.1 + SIDE).any(|y| in_rect(x, y, r)))
}

/// Writes `img` as a PNG at `path`, making its folder.
fn put(path: &Path, img: &RgbImage) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    write_png_atomic(path, img).unwrap();
}

fn make_set(set: &Path) {
    let floor = RgbImage::from_pixel(W, H, Rgb(FLOOR));
    put(&set.join("background/top.png"), &floor);
    let mut poses = String::from("image,x,y\n");
    for (i, &(cx, cy)) in corners().iter().enumerate() {
        let img = RgbImage::from_fn(W, H, |x, y| {
            if in_rect(x, y, (cx, cy, cx + SIDE, cy + SIDE)) {
                Rgb([220, 30, 30])
            } else {
                Rgb(FLOOR)
            }
        });
        let name = format!("{i:04}.png");
        put(&set.join("images/top").join(&name), &img);
        poses.push_str(&format!("{name},{cx},{cy}\n"));
    }
    write_atomic(&set.join("poses.csv"), poses.as_bytes()).unwrap();
    let scene = RgbImage::from_fn(W, H, |x, y| {
        if in_rect(x, y, BOX) {
            Rgb([30, 40, 200])
        } else if in_rect(x, y, SHADOW) {
            Rgb(FLOOR.map(|c| (f32::from(c) * 0.6).round() as u8))
        } else {
            Rgb(FLOOR)
        }
    });
    put(&set.join("scenes/shadowed/obstacle_scene/top.png"), &scene);
}

fn roadmap(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_roadmap"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "roadmap {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `image,free` of `roadmap export --free` under the shadow policy (`None`: the default).
fn free_nodes(dir: &Path, rm: &str, scene: &str, policy: Option<&str>) -> Vec<bool> {
    let csv = dir.join(format!("free-{}.csv", policy.unwrap_or("default")));
    let mut args = vec![
        "export",
        rm,
        "--free",
        csv.to_str().unwrap(),
        "--obstacles",
        scene,
    ];
    if let Some(p) = policy {
        args.extend(["--obstacle-shadows", p]);
    }
    roadmap(&args);
    std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.ends_with(",true"))
        .collect()
}

#[test]
fn keep_removes_the_shadowed_nodes_that_remove_leaves_free() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    make_set(&set);
    let rm = dir.path().join("s.roadmap.ron");
    let (set_s, rm_s) = (set.to_str().unwrap(), rm.to_str().unwrap());
    roadmap(&[
        "bake",
        set_s,
        "-k",
        "6",
        "--allow-disconnected",
        "-q",
        "-o",
        rm_s,
    ]);
    let scene = set.join("scenes/shadowed");
    let scene_s = scene.to_str().unwrap();
    let remove = free_nodes(dir.path(), rm_s, scene_s, Some("remove"));
    let keep = free_nodes(dir.path(), rm_s, scene_s, Some("keep"));
    let default = free_nodes(dir.path(), rm_s, scene_s, None);
    // The truth by construction (one view: a node collides iff its square meets the obstacle).
    let cs = corners();
    assert_eq!(remove.len(), cs.len());
    let want_remove: Vec<bool> = cs.iter().map(|&c| !meets(c, BOX)).collect();
    let want_keep: Vec<bool> = cs
        .iter()
        .map(|&c| !meets(c, BOX) && !meets(c, SHADOW))
        .collect();
    assert_eq!(remove, want_remove, "remove: exactly the box's nodes");
    assert_eq!(keep, want_keep, "keep: the box's and the shadow's nodes");
    assert_eq!(default, remove, "the default is remove");
    let count = |v: &[bool]| v.iter().filter(|&&f| !f).count();
    assert!(
        count(&keep) > count(&remove),
        "keep removes {} nodes, remove {}",
        count(&keep),
        count(&remove)
    );
    // `plan` applies the same policy: its free-node count and the path's nodes.
    // Start and goal free under both policies.
    let a = want_keep.iter().position(|&f| f).unwrap();
    let b = want_keep.iter().rposition(|&f| f).unwrap();
    for (policy, want) in [("remove", &want_remove), ("keep", &want_keep)] {
        let out = roadmap(&[
            "plan",
            rm_s,
            "--obstacles",
            scene_s,
            "--from",
            &a.to_string(),
            "--to",
            &b.to_string(),
            "--obstacle-shadows",
            policy,
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let free = want.iter().filter(|&&f| f).count();
        assert_eq!(v["free_nodes"], free, "{policy}: {out}");
        assert_eq!(v["found"], true, "{policy}: {out}");
        for step in v["path"].as_array().unwrap() {
            let u = step["node"].as_u64().unwrap() as usize;
            assert!(want[u], "{policy}: path node {u} meets the obstacle");
        }
    }
}
