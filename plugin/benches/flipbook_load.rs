//! Flip-book image loading, measured (a one-shot timing binary, not criterion: one load of
//! thousands of files is the quantity): (a) one `Handle<Image>` per roadmap node loaded
//! through the `AssetServer` from the image set the roadmap names, (b) one atlas written by
//! `roadmap atlas`, (c) lazy: one image on demand. Figures and commands: `docs/flipbook.md`.
//!
//! ```text
//! cargo bench --profile dev -p bevy_visual_roadmap --bench flipbook_load -- \
//!     <asset root> <roadmap.ron under root> <view> <layout.atlas.ron under root>
//! ```

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bevy::asset::{LoadState, UntypedAssetId};
use bevy::image::{CompressedImageFormats, ImageLoader};
use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap::roadmap::Roadmap;
use bevy_visual_roadmap::{FlipBookAtlas, VisualRoadmapPlugin};

fn app(root: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: root.to_string_lossy().into_owned(),
            ..default()
        },
        ImagePlugin::default(),
        VisualRoadmapPlugin::default(),
    ))
    // What bevy_render's texture plugin does; headless there is no GPU to ask for formats.
    .register_asset_loader(ImageLoader::new(CompressedImageFormats::empty()));
    app.finish();
    app.cleanup();
    app
}

/// Resident memory of this process in bytes (Linux `/proc/self/statm`).
fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    pages * 4096
}

fn image_bytes(app: &App) -> (usize, u64) {
    let images = app.world().resource::<Assets<Image>>();
    let mut n = 0;
    let mut bytes = 0u64;
    for (_, img) in images.iter() {
        if let Some(d) = &img.data {
            // Skip the two 1x1 defaults ImagePlugin inserts.
            if d.len() > 16 {
                n += 1;
                bytes += d.len() as u64;
            }
        }
    }
    (n, bytes)
}

/// Updates until every id is loaded (with dependencies); returns (elapsed, frames).
fn wait_all(app: &mut App, ids: &[UntypedAssetId], start: Instant) -> (Duration, u32) {
    let mut frames = 0;
    let mut pending: Vec<UntypedAssetId> = ids.to_vec();
    loop {
        app.update();
        frames += 1;
        let server = app.world().resource::<AssetServer>();
        pending.retain(|id| {
            if let Some(LoadState::Failed(e)) = server.get_load_state(*id) {
                panic!("load failed: {e}");
            }
            !server.is_loaded_with_dependencies(*id)
        });
        if pending.is_empty() {
            return (start.elapsed(), frames);
        }
    }
}

fn disk(paths: &[PathBuf]) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    paths.iter().fold((0, 0), |(len, blocks), p| {
        let m = std::fs::metadata(p).unwrap();
        (len + m.len(), blocks + m.blocks() * 512)
    })
}

const MIB: f64 = 1024.0 * 1024.0;

/// With no arguments: a pose-free chain roadmap over each bundled set (only the node names
/// and the image-set path matter here) and its atlas, under `target/flipbook-bench/`.
fn bundled() -> Vec<[String; 4]> {
    use bevy_visual_roadmap::visual_roadmap::graph::Graph;
    use bevy_visual_roadmap::visual_roadmap::imageset::ImageSet;
    use bevy_visual_roadmap::visual_roadmap::repr::{MetricSpec, PixelSpec};
    use bevy_visual_roadmap::visual_roadmap::roadmap::{
        BakeParams, Builder, ViewInfo, relative_path,
    };
    use visual_roadmap::atlas::{AtlasOptions, write_atlas};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = std::fs::canonicalize(root).unwrap();
    let out = root.join("target/flipbook-bench");
    std::fs::create_dir_all(&out).unwrap();
    let mut runs = Vec::new();
    for (name, set_rel, view) in [
        ("office", "assets/office/set", "gaze"),
        ("arm3", "assets/robots/arm3", "top"),
    ] {
        let set = ImageSet::open(root.join(set_rel)).unwrap();
        let n = set.len();
        let views = set.views().iter().map(ViewInfo::from).collect();
        let edges: Vec<_> = (0..n as u32 - 1).map(|u| (u, u + 1, 1.0)).collect();
        let bake = BakeParams {
            k: 1,
            metric: MetricSpec::Pixels(PixelSpec::default()),
            metric_scales: vec![],
            builder: Builder::Exact,
            allow_disconnected: false,
            edges: Default::default(),
            weights: Default::default(),
        };
        let roadmap = Roadmap::new(
            relative_path(&root.join(set_rel), &out),
            bake,
            views,
            vec![],
            set.names().to_vec(),
            None,
            Graph::from_edges(n, &edges).unwrap(),
        )
        .unwrap();
        let file = out.join(format!("{name}.roadmap.ron"));
        roadmap.save(&file).unwrap();
        let roadmap = Roadmap::load(&file).unwrap();
        let png = out.join(format!("{name}-{view}.png"));
        let start = Instant::now();
        write_atlas(&roadmap, Some(view), AtlasOptions::default(), &png).unwrap();
        println!(
            "{name}: atlas written in {:.0} ms",
            start.elapsed().as_secs_f64() * 1e3
        );
        runs.push([
            root.to_string_lossy().into_owned(),
            format!("target/flipbook-bench/{name}.roadmap.ron"),
            view.to_string(),
            format!("target/flipbook-bench/{name}-{view}.atlas.ron"),
        ]);
    }
    runs
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let runs = match &args[..] {
        [] => bundled(),
        [a, b, c, d] => vec![[a.clone(), b.clone(), c.clone(), d.clone()]],
        _ => {
            eprintln!(
                "usage: flipbook_load [<asset root> <roadmap.ron under root> <view> <layout.atlas.ron under root>]"
            );
            std::process::exit(2);
        }
    };
    for [root, roadmap_rel, view, atlas_rel] in &runs {
        measure(root, roadmap_rel, view, atlas_rel);
    }
}

fn measure(root: &str, roadmap_rel: &str, view: &str, atlas_rel: &str) {
    let root = std::fs::canonicalize(root).unwrap();
    let roadmap = Roadmap::load(root.join(roadmap_rel)).unwrap();
    let set = std::fs::canonicalize(roadmap.image_set_path()).unwrap();
    let set_rel = set
        .strip_prefix(&root)
        .expect("the image set must lie under the asset root");
    let rels: Vec<PathBuf> = (0..roadmap.len() as u32)
        .map(|u| set_rel.join("images").join(view).join(roadmap.name(u)))
        .collect();
    let abs: Vec<PathBuf> = rels.iter().map(|r| root.join(r)).collect();
    let (len, blocks) = disk(&abs);
    println!(
        "{} nodes, view `{view}`: files {:.2} MiB ({:.2} MiB in blocks)",
        roadmap.len(),
        len as f64 / MIB,
        blocks as f64 / MIB
    );
    for run in 0..3 {
        // (a) one handle per node.
        let mut a = app(&root);
        let rss0 = rss_bytes();
        let start = Instant::now();
        let handles: Vec<Handle<Image>> = {
            let server = a.world().resource::<AssetServer>();
            rels.iter().map(|p| server.load(p.clone())).collect()
        };
        let ids: Vec<UntypedAssetId> = handles.iter().map(|h| h.id().untyped()).collect();
        let (t, frames) = wait_all(&mut a, &ids, start);
        let (n, bytes) = image_bytes(&a);
        println!(
            "run {run} (a) per-node images: {n} images loaded in {:.0} ms ({frames} frames), \
             pixel data {:.2} MiB, process RSS +{:.1} MiB",
            t.as_secs_f64() * 1e3,
            bytes as f64 / MIB,
            (rss_bytes().saturating_sub(rss0)) as f64 / MIB
        );
        drop(handles);
        drop(a);

        // (b) one atlas.
        let mut b = app(&root);
        let rss0 = rss_bytes();
        let start = Instant::now();
        let handle: Handle<FlipBookAtlas> = b
            .world()
            .resource::<AssetServer>()
            .load(atlas_rel.to_string());
        let (t, frames) = wait_all(&mut b, &[handle.id().untyped()], start);
        let (n, bytes) = image_bytes(&b);
        let atlas = b
            .world()
            .resource::<Assets<FlipBookAtlas>>()
            .get(&handle)
            .unwrap();
        let png = {
            let server = b.world().resource::<AssetServer>();
            root.join(server.get_path(atlas.image.id()).unwrap().path())
        };
        let (alen, _) = disk(&[png, root.join(atlas_rel)]);
        println!(
            "run {run} (b) atlas: {n} image {}x{} loaded in {:.0} ms ({frames} frames), \
             pixel data {:.2} MiB, process RSS +{:.1} MiB, files (png + layout) {:.2} MiB",
            atlas.size.x,
            atlas.size.y,
            t.as_secs_f64() * 1e3,
            bytes as f64 / MIB,
            (rss_bytes().saturating_sub(rss0)) as f64 / MIB,
            alen as f64 / MIB
        );
        drop(handle);
        drop(b);
    }

    // (c) lazy: 50 nodes, one at a time, as a panel showing one avatar would.
    let mut c = app(&root);
    let mut total = Duration::ZERO;
    let mut frames_total = 0;
    let picks = 50.min(rels.len());
    for k in 0..picks {
        let p = rels[k * rels.len() / picks].clone();
        let start = Instant::now();
        let h: Handle<Image> = c.world().resource::<AssetServer>().load(p);
        let (t, frames) = wait_all(&mut c, &[h.id().untyped()], start);
        total += t;
        frames_total += frames;
    }
    println!(
        "(c) lazy: one image on demand: {:.2} ms and {:.1} frames on average ({picks} loads)",
        total.as_secs_f64() * 1e3 / picks as f64,
        frames_total as f64 / picks as f64
    );
}
