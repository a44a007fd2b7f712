//! Frame time of a headless app with N idle avatars (the plugin's systems plus
//! `MinimalPlugins`' own per-frame work, measured alone as N = 0).

use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{IdleHeadMotion, RoadmapAsset, VisualRoadmapPlugin};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::repr::pose::{PoseParam, pose_distance};
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, Roadmap, ViewInfo};
use visual_roadmap::semantics::Labels;

/// A 2-degree yaw/pitch grid (yaw -60..60, pitch -30..30) labelled like the office set.
fn grid_roadmap() -> Roadmap {
    let params = vec![
        PoseParam::from_name("yaw_deg"),
        PoseParam::from_name("pitch_deg"),
    ];
    let (ny, np, step) = (61usize, 31usize, 2.0);
    let mut poses = Vec::new();
    let mut cats = Vec::new();
    for i in 0..ny {
        for j in 0..np {
            let (y, p) = (-60.0 + i as f64 * step, -30.0 + j as f64 * step);
            poses.extend([y, p]);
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
    let n = ny * np;
    let bake = BakeParams {
        k: 8,
        metric: MetricSpec::Pixels(PixelSpec::default()),
        metric_scales: vec![],
        builder: Builder::Exact,
        allow_disconnected: false,
    };
    let mut r = Roadmap::new(
        "set".into(),
        bake,
        vec![ViewInfo {
            name: "head".into(),
            width: 4,
            height: 4,
        }],
        params,
        (0..n).map(|i| format!("{i:05}.png")).collect(),
        Some(&poses),
        Graph::from_edges(n, &edges).unwrap(),
    )
    .unwrap();
    let names = ["screen", "keyboard", "mouse", "wall", "space"]
        .map(String::from)
        .to_vec();
    r.set_semantics(Labels::from_assignment(names, cats).unwrap())
        .unwrap();
    r
}

fn app_with(dir: &std::path::Path, avatars: u64) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.to_string_lossy().into_owned(),
            ..default()
        },
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        16_667,
    )));
    app.finish();
    app.cleanup();
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.roadmap.ron");
    for _ in 0..10_000 {
        app.update();
        if matches!(
            app.world().resource::<AssetServer>().load_state(&handle),
            LoadState::Loaded
        ) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    for seed in 0..avatars {
        app.world_mut().spawn((
            Transform::default(),
            IdleHeadMotion::new(handle.clone(), seed),
        ));
    }
    // Bind the cursors and warm up.
    for _ in 0..10 {
        app.update();
    }
    app
}

fn frames(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    grid_roadmap()
        .save(dir.path().join("grid.roadmap.ron"))
        .unwrap();
    let mut group = c.benchmark_group("idle_avatars_frame");
    for n in [0u64, 1_000, 10_000] {
        let mut app = app_with(dir.path(), n);
        group.throughput(Throughput::Elements(n.max(1)));
        group.bench_function(format!("{n}"), |b| b.iter(|| app.update()));
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
