//! The crowd benches' shared set-up: the plugin's headless test app (`MinimalPlugins`,
//! `AssetPlugin`, the plugin; fixed 60 Hz frames; no transform propagation) with a 2-degree
//! yaw/pitch grid roadmap (yaw -60..60, pitch -30..30, labelled like the office set) loaded.
#![allow(dead_code)]

use std::path::Path;
use std::time::{Duration, Instant};

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy_visual_roadmap::RoadmapAsset;
use criterion::BenchmarkGroup;
use criterion::measurement::WallTime;

#[path = "../../tests/common/mod.rs"]
mod fixtures;

/// The benches' frame time.
pub const FRAME: Duration = Duration::from_micros(16_667);

/// The grid roadmap's file name under the benches' asset folder.
const GRID: &str = "grid.roadmap.ron";

/// Writes the grid roadmap into `dir` (the asset folder of [`crowd_app`]).
pub fn write_grid(dir: &Path) {
    fixtures::yaw_pitch_grid(61, 31, 2.0, 0.0, true)
        .save(dir.join(GRID))
        .expect("the grid roadmap is written");
}

/// A headless app on the asset folder `dir` (see [`write_grid`]), updated until the grid
/// roadmap is loaded; the roadmap's handle.
pub fn crowd_app(dir: &Path) -> (App, Handle<RoadmapAsset>) {
    let mut app = fixtures::headless_app(Some(dir), FRAME);
    let handle: Handle<RoadmapAsset> = app.world().resource::<AssetServer>().load(GRID);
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
    (app, handle)
}

/// Runs `frames` frames (binds the avatars' cursors and rigs, warms the caches).
pub fn warm_up(app: &mut App, frames: usize) {
    for _ in 0..frames {
        app.update();
    }
}

/// Benches `app()`'s frame (`App::update`), the app built once and only when the case is
/// selected (a filter on the command line skips the others' set-up).
///
/// The clock is the process's CPU time (the sum over its threads, Linux's
/// `/proc/self/task/*/schedstat`): on a machine shared with other builds the wall clock
/// counts the waits for a core as frame time. The kernel updates that sum at its scheduler
/// ticks, so each sample runs whole batches for at least [`CPU_WINDOW`] and is scaled to the
/// batch criterion asked for. `BENCH_CLOCK=wall` (or no `/proc`) times the wall clock
/// instead: that is the frame's latency when bevy's `multi_threaded` spreads a system over
/// threads (their CPU time adds up).
pub fn bench_frame(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    mut app: impl FnMut() -> App,
) {
    let wall = std::env::var("BENCH_CLOCK").is_ok_and(|c| c == "wall");
    let mut built: Option<App> = None;
    group.bench_function(name, |b| {
        let app = built.get_or_insert_with(&mut app);
        b.iter_custom(|iters| {
            let start = Instant::now();
            let Some(cpu) = process_cpu_time().filter(|_| !wall) else {
                for _ in 0..iters {
                    app.update();
                }
                return start.elapsed();
            };
            let mut frames = 0u64;
            while frames < iters || start.elapsed() < CPU_WINDOW {
                app.update();
                frames += 1;
            }
            let used = process_cpu_time().map_or(Duration::ZERO, |t| t.saturating_sub(cpu));
            used.mul_f64(iters as f64 / frames as f64)
        })
    });
}

/// The shortest stretch one CPU-time sample runs (the kernel's CPU-time sum moves at its
/// scheduler ticks, a few milliseconds apart).
pub const CPU_WINDOW: Duration = Duration::from_millis(150);

/// The CPU time of this process so far (all its threads; Linux), `None` where `/proc` does
/// not give it.
pub fn process_cpu_time() -> Option<Duration> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(Duration::from_nanos(ns))
}
