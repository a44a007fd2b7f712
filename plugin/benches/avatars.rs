//! Frame time of a headless app with N idle avatars (the plugin's systems plus
//! `MinimalPlugins`' own per-frame work, measured alone as N = 0).

use bevy::prelude::*;
use bevy_visual_roadmap::IdleHeadMotion;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

mod common;

fn app_with(dir: &std::path::Path, avatars: u64) -> App {
    let (mut app, handle) = common::crowd_app(dir);
    for seed in 0..avatars {
        app.world_mut().spawn((
            Transform::default(),
            IdleHeadMotion::new(handle.clone(), seed),
        ));
    }
    // Bind the cursors and warm up.
    common::warm_up(&mut app, 10);
    app
}

fn frames(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    common::write_grid(dir.path());
    let mut group = c.benchmark_group("idle_avatars_frame");
    // CPU-time samples run 150 ms each (common::bench_frame).
    group.sample_size(20);
    for n in [0u64, 1_000, 10_000] {
        group.throughput(Throughput::Elements(n.max(1)));
        common::bench_frame(&mut group, &format!("{n}"), || app_with(dir.path(), n));
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
