//! The office loaded from its images vs from the baked file, and the frames of a game while
//! the image set bakes in the background (a one-shot timing binary, not criterion: one load
//! is the quantity). Figures and commands: `docs/plugin.md`, "Speed".
//!
//! ```text
//! cargo bench --profile dev -p bevy_visual_roadmap --bench imageset_load -- [runs] [avatars]
//! ```
//!
//! (a) `office/office.roadmap.ron` through the `AssetServer`, `runs` times; (b)
//! `office/office.imageset.ron` (read, decoded and baked in the loader's pool), `runs` times,
//! each checked byte for byte against the baked file; (c) a game of `avatars` idle avatars on
//! the baked roadmap, frame times for 2 s alone, then while the image set bakes: the longest
//! frame, the 99th percentile and the median (target: the longest under 16 ms).

use std::path::Path;
use std::time::{Duration, Instant};

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::{IdleHeadMotion, RoadmapAsset, VisualRoadmapPlugin};

const BAKED: &str = "office/office.roadmap.ron";
const IMAGE_SET: &str = "office/office.imageset.ron";

fn app(root: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: root.to_string_lossy().into_owned(),
            ..default()
        },
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        16_667,
    )));
    app.finish();
    app.cleanup();
    app
}

/// Updates until `handle` loads; the wall time from `start` and the frame times.
fn wait(app: &mut App, handle: &Handle<RoadmapAsset>, start: Instant) -> (Duration, Vec<f64>) {
    let mut frames = Vec::new();
    loop {
        let t = Instant::now();
        app.update();
        frames.push(t.elapsed().as_secs_f64() * 1e3);
        match app.world().resource::<AssetServer>().load_state(handle) {
            LoadState::Loaded => return (start.elapsed(), frames),
            LoadState::Failed(e) => panic!("{e}"),
            _ => {}
        }
        // A game's frame pacing (the loader works meanwhile, in its own threads).
        let spent = t.elapsed();
        if spent < Duration::from_micros(16_667) {
            std::thread::sleep(Duration::from_micros(16_667) - spent);
        }
    }
}

fn text(app: &App, handle: &Handle<RoadmapAsset>) -> String {
    app.world()
        .resource::<Assets<RoadmapAsset>>()
        .get(handle)
        .expect("loaded")
        .roadmap
        .to_ron_string()
        .expect("writable")
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn load_avg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let runs: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(3);
    let avatars: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let want = std::fs::read_to_string(root.join(BAKED)).expect("the bundled office roadmap");
    println!(
        "cores: {}, load average before: {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_avg()
    );

    // (a) and (b): one fresh app per run, timed from `load` to `Loaded`.
    for (label, path) in [("baked file", BAKED), ("image set", IMAGE_SET)] {
        let mut times = Vec::new();
        for _ in 0..runs {
            let mut app = app(&root);
            let start = Instant::now();
            let h: Handle<RoadmapAsset> = app.world().resource::<AssetServer>().load(path);
            let (t, _) = wait(&mut app, &h, start);
            times.push(t.as_secs_f64());
            assert!(text(&app, &h) == want, "{path} is not the bundled roadmap");
        }
        let shown: Vec<String> = times.iter().map(|t| format!("{t:.3}")).collect();
        println!(
            "{label:>10} ({path}): median {:.3} s over {runs} runs [{}], same bytes as {BAKED}",
            median(&mut times),
            shown.join(", ")
        );
    }

    // (c) A running game: `avatars` avatars on the baked roadmap, then the image set bakes.
    let mut app = app(&root);
    let baked: Handle<RoadmapAsset> = app.world().resource::<AssetServer>().load(BAKED);
    wait(&mut app, &baked, Instant::now());
    for i in 0..avatars {
        app.world_mut()
            .spawn(IdleHeadMotion::new(baked.clone(), i as u64));
    }
    let mut alone = Vec::new();
    for _ in 0..120 {
        let t = Instant::now();
        app.update();
        alone.push(t.elapsed().as_secs_f64() * 1e3);
        std::thread::sleep(Duration::from_micros(16_667).saturating_sub(t.elapsed()));
    }
    let start = Instant::now();
    let h: Handle<RoadmapAsset> = app.world().resource::<AssetServer>().load(IMAGE_SET);
    let (t, mut during) = wait(&mut app, &h, start);
    let n = during.len();
    println!(
        "game of {avatars} avatars, frames alone: longest {:.2} ms, p99 {:.2} ms, median {:.3} ms",
        percentile(&mut alone, 1.0),
        percentile(&mut alone, 0.99),
        median(&mut alone)
    );
    println!(
        "  while the image set bakes ({t:.2?}, {n} frames): longest {:.2} ms, p99 {:.2} ms, median {:.3} ms",
        percentile(&mut during, 1.0),
        percentile(&mut during, 0.99),
        median(&mut during)
    );
    println!("load average after: {}", load_avg());
}
