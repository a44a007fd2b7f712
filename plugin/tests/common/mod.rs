//! Synthetic roadmaps shared by the plugin's tests and benchmarks (not every user calls every
//! helper).
#![allow(dead_code)]

use std::fs;
use std::path::Path;
use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::{RoadmapAsset, VisualRoadmapPlugin, visual_roadmap};
use image::{Rgb, RgbImage};
use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::idle::IdleModel;
use visual_roadmap::imageset::pose::{PoseParam, pose_distance};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, MaskSource, Roadmap, ViewInfo};
use visual_roadmap::semantics::Labels;

/// A roadmap over `edges` with one square view `view` of `width` pixels, images named
/// `00000.png`, ..., and the given poses (row-major, one row of `params.len()` per node).
pub fn synthetic_roadmap(
    view: &str,
    width: u32,
    k: usize,
    params: Vec<PoseParam>,
    poses: &[f64],
    edges: &[(NodeId, NodeId, f32)],
) -> Roadmap {
    let n = poses.len() / params.len();
    let bake = BakeParams {
        k,
        metric: MetricSpec::Pixels(PixelSpec::default()),
        metric_scales: vec![],
        builder: Builder::Exact,
        allow_disconnected: false,
        edges: Default::default(),
        weights: Default::default(),
    };
    Roadmap::new(
        "set".into(),
        bake,
        vec![ViewInfo {
            name: view.into(),
            width,
            height: width,
        }],
        params,
        (0..n).map(|i| format!("{i:05}.png")).collect(),
        Some(poses),
        Graph::from_edges(n, edges).unwrap(),
    )
    .unwrap()
}

/// A `step`-degree yaw/pitch grid of `ny` x `np` poses (yaw from -60 + `offset`, pitch from
/// -30), 8-neighbour edges weighted by the pose distance, and (when `labelled`) categories by
/// region like the office set: screen, keyboard, mouse, wall, space.
pub fn yaw_pitch_grid(ny: usize, np: usize, step: f64, offset: f64, labelled: bool) -> Roadmap {
    let params = vec![
        PoseParam::from_name("yaw_deg"),
        PoseParam::from_name("pitch_deg"),
    ];
    let mut poses = Vec::new();
    let mut cats = Vec::new();
    for i in 0..ny {
        for j in 0..np {
            let (y, p) = (-60.0 + i as f64 * step, -30.0 + j as f64 * step);
            poses.extend([y + offset, p]);
            cats.push(match (y <= -20.0, y >= 20.0, p <= -5.0) {
                (true, _, _) => 4,
                (_, true, true) => 2,
                (_, true, false) => 3,
                (_, _, true) => 1,
                _ => 0,
            });
        }
    }
    let id = |i: usize, j: usize| (i * np + j) as NodeId;
    let mut edges = Vec::new();
    for i in 0..ny {
        for j in 0..np {
            for (di, dj) in [(1, 0), (0, 1), (1, 1), (1, usize::MAX)] {
                let (a, b) = (i + di, j.wrapping_add(dj));
                if a < ny && b < np {
                    let (u, v) = (id(i, j), id(a, b));
                    let w = pose_distance(
                        &params,
                        &poses[u as usize * 2..][..2],
                        &poses[v as usize * 2..][..2],
                    );
                    edges.push((u, v, w as f32));
                }
            }
        }
    }
    let mut r = synthetic_roadmap("head", 4, 8, params, &poses, &edges);
    if labelled {
        let names = ["screen", "keyboard", "mouse", "wall", "space"]
            .map(String::from)
            .to_vec();
        r.set_semantics(Labels::from_assignment(names, cats).unwrap())
            .unwrap();
    }
    r
}

/// The mask of grid node (x, y) in a `w` x `w` view: a 2 x 2 pixel block at (4x + 1, 4y + 1).
pub fn grid_block(w: u32, x: u32, y: u32) -> RleMask {
    RleMask::from_predicate(w, w, |i| {
        let (px, py) = (i as u32 % w, i as u32 / w);
        (4 * x + 1..4 * x + 3).contains(&px) && (4 * y + 1..4 * y + 3).contains(&py)
    })
}

/// A two-joint robot's `n` x `n` grid roadmap: node (x, y) = `y * n + x` has the pose
/// (`q1_deg`, `q2_deg`) = (20x + `offset`, 20y + `offset`), 4-neighbour edges of weight 20, one
/// `w` x `w` view where the node's mask is [`grid_block`].
pub fn joint_grid(n: u32, offset: f64, w: u32) -> Roadmap {
    let mut edges = Vec::new();
    let mut poses = Vec::new();
    for y in 0..n {
        for x in 0..n {
            poses.extend([20.0 * x as f64 + offset, 20.0 * y as f64 + offset]);
            let id = y * n + x;
            if x + 1 < n {
                edges.push((id, id + 1, 20.0));
            }
            if y + 1 < n {
                edges.push((id, id + n, 20.0));
            }
        }
    }
    let params = vec![
        PoseParam::from_name("q1_deg"),
        PoseParam::from_name("q2_deg"),
    ];
    let mut r = synthetic_roadmap("top", w, 4, params, &poses, &edges);
    let masks = NodeMasks::new(
        vec![(w, w)],
        (0..n * n)
            .map(|u| vec![grid_block(w, u % n, u / n)])
            .collect(),
    )
    .unwrap();
    r.set_masks(masks, vec![MaskSource::Exact], 0).unwrap();
    r
}

/// A finished headless app: `MinimalPlugins`, an `AssetPlugin` on `assets` (Bevy's default
/// folder when `None`) and the plugin, with time advancing `frame` per update.
pub fn headless_app(assets: Option<&Path>, frame: Duration) -> App {
    let asset_plugin = match assets {
        Some(dir) => AssetPlugin {
            file_path: dir.to_string_lossy().into_owned(),
            ..default()
        },
        None => AssetPlugin::default(),
    };
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, asset_plugin, VisualRoadmapPlugin::default()))
        .insert_resource(TimeUpdateStrategy::ManualDuration(frame));
    app.finish();
    app.cleanup();
    app
}

/// The image of view `view` of the grid set at (yaw, pitch) degrees: a bright blob whose place
/// follows the pose on a gradient, so nearby poses look alike.
pub fn grid_image(view: u32, yaw: f64, pitch: f64) -> RgbImage {
    let (cx, cy) = (6.0 + yaw / 10.0, 6.0 - pitch / 10.0 + view as f64);
    RgbImage::from_fn(12, 12, |x, y| {
        let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
        let v = (255.0 * (-d * d / 6.0).exp()) as u8;
        Rgb([v, (x * 9 + view * 40) as u8, (y * 9) as u8])
    })
}

/// The grid set's `exemplars.ron`: three categories along the yaw.
pub const GRID_EXEMPLARS: &str = r#"{"left": ["00000.png", "00006.png", "00011.png"], "middle": ["00027.png", "00022.png"], "right": ["00054.png", "00048.png", "00043.png"]}"#;

/// Writes the grid set into `root`: two views (`a`, `b`) of an 11 x 5 yaw/pitch grid
/// ([`grid_image`]), `poses.csv` and `exemplars.ron` ([`GRID_EXEMPLARS`]).
pub fn write_grid_set(root: &Path) {
    let mut csv = String::from("image,yaw_deg,pitch_deg\n");
    let mut i = 0;
    for yi in 0..11 {
        for pi in 0..5 {
            let (yaw, pitch) = (-50.0 + 10.0 * yi as f64, -20.0 + 10.0 * pi as f64);
            let name = format!("{i:05}.png");
            for (v, view) in ["a", "b"].iter().enumerate() {
                let p = root.join("images").join(view).join(&name);
                fs::create_dir_all(p.parent().unwrap()).unwrap();
                grid_image(v as u32, yaw, pitch).save(&p).unwrap();
            }
            csv.push_str(&format!("{name},{yaw},{pitch}\n"));
            i += 1;
        }
    }
    fs::write(root.join("poses.csv"), csv).unwrap();
    fs::write(root.join("exemplars.ron"), GRID_EXEMPLARS).unwrap();
}

/// The idle model of the loaded roadmap `handle` (panics when it is not loaded or has no
/// semantics).
pub fn idle_model(world: &World, handle: &Handle<RoadmapAsset>) -> IdleModel {
    world
        .resource::<Assets<RoadmapAsset>>()
        .get(handle)
        .expect("the roadmap is loaded")
        .idle
        .clone()
        .expect("the roadmap has semantics")
}
