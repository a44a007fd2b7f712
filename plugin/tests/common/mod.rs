//! Synthetic roadmaps shared by the plugin's tests and benchmarks (not every user calls every
//! helper).
#![allow(dead_code)]

use bevy_visual_roadmap::visual_roadmap;
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::repr::pose::{PoseParam, pose_distance};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, Roadmap, ViewInfo};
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
