//! Shipping builds (feature `asset_processor`): Bevy's asset processor turns a
//! `*.imageset.ron` whose set lives in a separate asset source into the baked roadmap. The
//! oracle is the core's `bake` of `ImageSet::open` on the same folder with the options the
//! `roadmap bake` flags give (written out here, not through the manifest's conversion), saved
//! as `roadmap bake -o` saves it; the shipped (processed) folder holds the roadmap and its
//! meta, none of the set's files.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use bevy::asset::io::AssetSourceBuilder;
use bevy::asset::processor::{AssetProcessor, FileTransactionLogFactory};
use bevy::asset::{AssetMetaCheck, AssetMode, LoadState};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{IdleHeadMotion, IdleHeadState, RoadmapAsset, VisualRoadmapPlugin};
use visual_roadmap::bake::{
    BakeOptions, BuilderChoice, LabelMethod, LabelOptions, MaskChoice, NoProgress, WeightChoice,
    bake,
};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::knn::{EdgeOptions, EdgeRule};
use visual_roadmap::repr::{MetricSpec, PixelSpec};

mod common;

/// The game's layout under `dir`: `assets/grid.imageset.ron` (the manifest, shipped
/// processed) naming `imagesets://grid/set`, the two-view 11 x 5 yaw/pitch set under
/// `imagesets/grid/set` (never shipped).
fn write_game(dir: &Path) {
    let root = dir.join("imagesets/grid/set");
    common::write_grid_set(&root);
    fs::create_dir_all(dir.join("assets")).unwrap();
    fs::write(
        dir.join("assets/grid.imageset.ron"),
        r#"(
    folder: "imagesets://grid/set",
    views: ["a", "b"],
    bake: (k: 6, views: ["a"], label_views: ["a", "b"], label_k: 1, allow_disconnected: true),
)"#,
    )
    .unwrap();
}

/// The oracle: what `roadmap bake imagesets/grid/set --views a --label-views a,b -k 6
/// --label-k 1 --allow-disconnected -o imagesets/grid.roadmap.ron` writes (the set recorded
/// as `grid/set`, relative to the output's folder).
fn cli_bake(dir: &Path) -> Vec<u8> {
    let set = ImageSet::open(dir.join("imagesets/grid/set")).unwrap();
    let pixels = |views: &[&str]| PixelSpec {
        views: views.iter().map(|v| v.to_string()).collect(),
        grayscale: false,
        downscale: 1,
    };
    let opts = BakeOptions {
        k: 6,
        metric: MetricSpec::Pixels(pixels(&["a"])),
        builder: BuilderChoice::Exact,
        allow_disconnected: true,
        masks: MaskChoice::Auto,
        mask_threshold: visual_roadmap::collision::DEFAULT_THRESHOLD,
        labels: Some(LabelOptions {
            k: 1,
            metric: Some(MetricSpec::Pixels(pixels(&["a", "b"]))),
            method: LabelMethod::Votes,
        }),
        edges: EdgeOptions::from_settings(EdgeRule::Mutual, None, None, false),
        weights: WeightChoice::Auto,
    };
    let out = dir.join("imagesets/grid.roadmap.ron");
    let (roadmap, _) = bake(
        &set,
        &opts,
        &fs::canonicalize(dir.join("imagesets")).unwrap(),
        &NoProgress,
    )
    .unwrap();
    roadmap.save(&out).unwrap();
    let bytes = fs::read(&out).unwrap();
    fs::remove_file(&out).unwrap();
    bytes
}

/// A headless app in `AssetMode::Processed` running the asset processor: the default source
/// `dir/assets` processed into `dir/imported_assets/Default`, the `imagesets` source
/// `dir/imagesets` processed into `dir/imported_imagesets`, the processor's log in
/// `dir/imported_assets/log`.
fn processed_app(dir: &Path) -> App {
    let abs = |p: &str| dir.join(p).to_string_lossy().into_owned();
    let mut app = App::new();
    app.register_asset_source(
        "imagesets",
        AssetSourceBuilder::platform_default(&abs("imagesets"), Some(&abs("imported_imagesets"))),
    );
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: abs("assets"),
            processed_file_path: abs("imported_assets/Default"),
            mode: AssetMode::Processed,
            meta_check: AssetMetaCheck::Always,
            ..default()
        },
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        16_667,
    )));
    app.world()
        .resource::<AssetProcessor>()
        .data()
        .set_log_factory(Box::new(FileTransactionLogFactory {
            file_path: dir.join("imported_assets/log"),
        }))
        .unwrap();
    app.finish();
    app.cleanup();
    app
}

/// Every file under `dir`, relative to it.
fn files_under(dir: &Path) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out
}

/// Updates until the load of `handle` settles; its final state.
fn settle(app: &mut App, handle: &Handle<RoadmapAsset>) -> LoadState {
    for _ in 0..20_000 {
        app.update();
        let state = app.world().resource::<AssetServer>().load_state(handle);
        if matches!(state, LoadState::Loaded | LoadState::Failed(_)) {
            return state;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the processed image set did not load");
}

#[test]
fn the_processed_image_set_is_the_roadmap_bake_writes_and_ships_without_its_images() {
    let dir = tempfile::tempdir().unwrap();
    let dir = fs::canonicalize(dir.path()).unwrap();
    write_game(&dir);
    let want = cli_bake(&dir);

    let mut app = processed_app(&dir);
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    let state = settle(&mut app, &handle);
    assert!(matches!(state, LoadState::Loaded), "{state:?}");

    // The processed file is the bake's bytes, under the manifest's own path; its meta hands it
    // to the baked-roadmap loader.
    let shipped = dir.join("imported_assets/Default");
    let got = fs::read(shipped.join("grid.imageset.ron")).unwrap();
    assert!(
        got == want,
        "processed output differs from the bake:\n{}\n---\n{}",
        String::from_utf8_lossy(&got[..got.len().min(400)]),
        String::from_utf8_lossy(&want[..want.len().min(400)])
    );
    let meta = fs::read_to_string(shipped.join("grid.imageset.ron.meta")).unwrap();
    assert!(meta.contains("RoadmapLoader"), "{meta}");
    // The game's asset is that roadmap (loaded, not baked: same text, same categories).
    let asset = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&handle)
        .unwrap();
    assert_eq!(asset.roadmap.to_ron_string().unwrap().as_bytes(), &want[..]);
    assert_eq!(asset.roadmap.image_set_ref(), "grid/set");
    assert_eq!(
        asset.idle.as_ref().unwrap().categories(),
        ["left", "middle", "right"]
    );

    // What ships: the roadmap and its meta, nothing of the set.
    let want_files: BTreeSet<PathBuf> = ["grid.imageset.ron", "grid.imageset.ron.meta"]
        .iter()
        .map(PathBuf::from)
        .collect();
    assert_eq!(files_under(&shipped), want_files);
    // The set's files went to the image source's own processed folder (which does not ship):
    // 55 images x 2 views, poses.csv and exemplars.ron, each with its meta.
    let imported = files_under(&dir.join("imported_imagesets"));
    let pngs = imported
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .count();
    assert_eq!(pngs, 110, "{imported:?}");
    assert!(imported.contains(Path::new("grid/set/poses.csv")));

    // Avatars move on the shipped roadmap.
    let avatar = app
        .world_mut()
        .spawn(IdleHeadMotion::new(handle.clone(), 3))
        .id();
    for _ in 0..60 {
        app.update();
    }
    assert!(
        app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .sample()
            .is_some()
    );
}

#[test]
fn the_shipped_game_loads_the_processed_roadmap_without_the_set() {
    let dir = tempfile::tempdir().unwrap();
    let dir = fs::canonicalize(dir.path()).unwrap();
    write_game(&dir);
    let want = cli_bake(&dir);
    {
        let mut app = processed_app(&dir);
        let h: Handle<RoadmapAsset> = app
            .world()
            .resource::<AssetServer>()
            .load("grid.imageset.ron");
        assert!(matches!(settle(&mut app, &h), LoadState::Loaded));
    }
    // The shipped game: the processed folder alone (no image set, no image source, no
    // processor), in `AssetMode::Processed`. It cannot bake; it loads the baked roadmap.
    fs::remove_dir_all(dir.join("imagesets")).unwrap();
    fs::remove_dir_all(dir.join("imported_imagesets")).unwrap();
    let mut app = App::new();
    let abs = |p: &str| dir.join(p).to_string_lossy().into_owned();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: abs("assets"),
            processed_file_path: abs("imported_assets/Default"),
            mode: AssetMode::Processed,
            use_asset_processor_override: Some(false),
            ..default()
        },
        VisualRoadmapPlugin::default(),
    ));
    app.finish();
    app.cleanup();
    let h: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    assert!(matches!(settle(&mut app, &h), LoadState::Loaded));
    let asset = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&h)
        .unwrap();
    assert_eq!(asset.roadmap.to_ron_string().unwrap().as_bytes(), &want[..]);
}
