//! Frame time of a headless app with N idle avatars (the plugin's systems plus
//! `MinimalPlugins`' own per-frame work, measured alone as N = 0).

use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{IdleHeadMotion, RoadmapAsset};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use visual_roadmap::roadmap::Roadmap;

#[path = "../tests/common/mod.rs"]
mod common;

/// A 2-degree yaw/pitch grid (yaw -60..60, pitch -30..30) labelled like the office set.
fn grid_roadmap() -> Roadmap {
    common::yaw_pitch_grid(61, 31, 2.0, 0.0, true)
}

fn app_with(dir: &std::path::Path, avatars: u64) -> App {
    let mut app = common::headless_app(Some(dir), Duration::from_micros(16_667));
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
