//! `*.imageset.ron` assets: the `ImageSetLoader` bakes, from the files it reads through the
//! `AssetServer`, exactly the roadmap `bake` writes for the same options (the oracle: the
//! core's `bake` on `ImageSet::open` of the same folder, compared byte for byte); broken sets
//! fail with the core's message; `AssetServer::reload` after an exemplar edit learns the
//! labels again; a failed reload keeps the old asset.

use std::fs;
use std::path::Path;
use std::time::Duration;

use bevy::asset::{AssetLoadFailedEvent, LoadState};
use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    BakeStatus, IdleHeadMotion, IdleHeadState, ImageSetBakes, ManifestBake, READING_STAGE,
    RoadmapAsset,
};
use visual_roadmap::bake::{NoProgress, bake};
use visual_roadmap::imageset::ImageSet;

mod common;

/// Two images moved from `left` to `middle`.
const EXEMPLARS_EDITED: &str = r#"{"left": ["00000.png"], "middle": ["00027.png", "00022.png", "00006.png", "00011.png"], "right": ["00054.png", "00048.png", "00043.png"]}"#;

/// A two-view (`a`, `b`) set of an 11 x 5 yaw/pitch grid in `dir/set`, with `poses.csv`,
/// `exemplars.ron`, and the manifest `dir/grid.imageset.ron`.
fn write_set(dir: &Path) {
    let root = dir.join("set");
    common::write_grid_set(&root);
    fs::write(
        dir.join("grid.imageset.ron"),
        r#"(
    folder: "set",
    views: ["a", "b"],
    bake: (k: 6, views: ["a"], label_views: ["a", "b"], label_k: 1, allow_disconnected: true),
)"#,
    )
    .unwrap();
}

/// The oracle: `bake` of the folder on disk with the manifest's options, as the text a
/// `roadmap bake -o <dir>/x.roadmap.ron` writes.
fn disk_bake(dir: &Path) -> String {
    let set = ImageSet::open(dir.join("set")).unwrap();
    let bake_opts = ManifestBake {
        k: 6,
        views: vec!["a".into()],
        label_views: vec!["a".into(), "b".into()],
        label_k: 1,
        allow_disconnected: true,
        ..Default::default()
    };
    let opts = bake_opts.options(&set).unwrap();
    let (roadmap, _) = bake(&set, &opts, &fs::canonicalize(dir).unwrap(), &NoProgress).unwrap();
    roadmap.to_ron_string().unwrap()
}

fn app(dir: &Path) -> App {
    common::headless_app(Some(dir), Duration::from_micros(16_667))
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
    panic!("the image set did not load");
}

fn text_of(app: &App, handle: &Handle<RoadmapAsset>) -> String {
    app.world()
        .resource::<Assets<RoadmapAsset>>()
        .get(handle)
        .unwrap()
        .roadmap
        .to_ron_string()
        .unwrap()
}

#[test]
fn an_image_set_loads_as_the_roadmap_bake_writes() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    let state = settle(&mut app, &handle);
    assert!(matches!(state, LoadState::Loaded), "{state:?}");
    assert_eq!(text_of(&app, &handle), disk_bake(dir.path()));
    let asset = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&handle)
        .unwrap();
    assert_eq!(asset.roadmap.image_set_ref(), "set");
    assert_eq!(
        asset.idle.as_ref().unwrap().categories(),
        ["left", "middle", "right"]
    );
    // Avatars move on it like on a baked file.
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
fn exemplar_hot_reload_relearns_the_labels_and_a_failed_reload_keeps_the_asset() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    assert!(matches!(settle(&mut app, &handle), LoadState::Loaded));
    let avatar = app
        .world_mut()
        .spawn(IdleHeadMotion::new(handle.clone(), 5))
        .id();
    for _ in 0..30 {
        app.update();
    }
    let before = text_of(&app, &handle);
    let category = |app: &App, node: u32| {
        let a = app
            .world()
            .resource::<Assets<RoadmapAsset>>()
            .get(&handle)
            .unwrap();
        a.roadmap
            .semantics()
            .unwrap()
            .category_name(node as usize)
            .to_string()
    };
    assert_eq!(category(&app, 6), "left");

    // Move two exemplars from `left` to `middle` and reload the manifest.
    fs::write(dir.path().join("set/exemplars.ron"), EXEMPLARS_EDITED).unwrap();
    let want = disk_bake(dir.path());
    assert_ne!(want, before, "the edit changes the labels");
    app.world()
        .resource::<AssetServer>()
        .reload("grid.imageset.ron");
    let mut modified = 0;
    for _ in 0..20_000 {
        app.update();
        modified += app
            .world()
            .resource::<Messages<AssetEvent<RoadmapAsset>>>()
            .iter_current_update_messages()
            .filter(|e| matches!(e, AssetEvent::Modified { id } if *id == handle.id()))
            .count();
        if modified > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(modified, 1);
    assert_eq!(
        text_of(&app, &handle),
        want,
        "the reloaded asset is the new bake"
    );
    assert_eq!(category(&app, 6), "middle");
    for _ in 0..5 {
        app.update();
    }
    assert_eq!(
        app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .cursor()
            .stats()
            .rebinds,
        1,
        "the avatar rebound to the new model"
    );

    // A broken image: the reload fails, the last good asset stays in use.
    fs::write(dir.path().join("set/images/b/00003.png"), b"not a png").unwrap();
    app.world()
        .resource::<AssetServer>()
        .reload("grid.imageset.ron");
    let mut failed = false;
    for _ in 0..20_000 {
        app.update();
        if matches!(
            app.world().resource::<AssetServer>().load_state(&handle),
            LoadState::Failed(_)
        ) {
            failed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(failed, "the broken reload fails");
    assert_eq!(text_of(&app, &handle), want, "the old asset is kept");
    for _ in 0..30 {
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

/// The load error's text for a set broken by `breaks`.
fn load_error(breaks: impl Fn(&Path)) -> (String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    breaks(dir.path());
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    match settle(&mut app, &handle) {
        LoadState::Failed(e) => (e.to_string(), dir),
        s => panic!("loaded: {s:?}"),
    }
}

#[test]
fn broken_sets_fail_with_the_cores_message() {
    // A corrupt PNG: the core's message, the set named by its asset path.
    let (e, dir) =
        load_error(|d| fs::write(d.join("set/images/b/00003.png"), b"not a png").unwrap());
    let root = fs::canonicalize(dir.path()).unwrap();
    let disk = ImageSet::open(root.join("set")).unwrap_err().to_string();
    let want = disk.replace(&format!("{}/", root.display()), "");
    assert!(e.contains(&want), "{e}\nwant: {want}");
    // Exemplars naming an image that is not in the set.
    let (e, _) = load_error(|d| {
        fs::write(
            d.join("set/exemplars.ron"),
            r#"{"left": ["00000.png", "99999.png"]}"#,
        )
        .unwrap()
    });
    assert!(
        e.contains(
            "set/exemplars.ron: category `left` lists image `99999.png`, which is not in images/"
        ),
        "{e}"
    );
    // A manifest naming a folder that does not exist.
    let (e, _) = load_error(|d| {
        fs::write(
            d.join("grid.imageset.ron"),
            r#"(folder: "nope", views: ["a"])"#,
        )
        .unwrap()
    });
    assert!(
        e.contains("cannot read nope/poses.csv of the image set `nope`"),
        "{e}"
    );
    // A manifest that is not RON of the manifest type.
    let (e, _) =
        load_error(|d| fs::write(d.join("grid.imageset.ron"), "(folder: \"set\", k: 3)").unwrap());
    assert!(
        e.contains("grid.imageset.ron:1:") && e.contains("fields of ImageSetManifest"),
        "{e}"
    );
    // Bad bake options: the CLI's check, with the manifest's field name.
    let (e, _) = load_error(|d| {
        fs::write(
            d.join("grid.imageset.ron"),
            r#"(views: ["a", "b"], bake: (k: 0))"#,
        )
        .unwrap()
    });
    assert!(
        e.contains("k: 0: every image needs at least one neighbour"),
        "{e}"
    );
    // The app keeps running after all of these (no panic reached here).
}

/// Records the stages a core bake runs, in the order they finish (stages nest: a stage
/// started inside another finishes first).
#[derive(Default)]
struct StageNames {
    open: std::sync::Mutex<Vec<String>>,
    finished: std::sync::Mutex<Vec<String>>,
}

impl visual_roadmap::bake::Progress for StageNames {
    fn start(&self, stage: &str, _: u64) {
        self.open.lock().unwrap().push(stage.to_string());
    }
    fn inc(&self, _: u64) {}
    fn finish(&self) {
        let s = self.open.lock().unwrap().pop().unwrap();
        self.finished.lock().unwrap().push(s);
    }
}

#[test]
fn bake_progress_is_readable_while_it_runs_and_follows_the_cores_stages() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    // The grid set bakes in about a frame, so a load may finish before any frame sees it
    // running: load it in fresh apps until one does (the first almost always does; a
    // status never readable while running fails all of them).
    let mut attempts = Vec::new();
    let (app, handle, seen) = loop {
        let mut app = app(dir.path());
        let handle: Handle<RoadmapAsset> = app
            .world()
            .resource::<AssetServer>()
            .load("grid.imageset.ron");
        let mut seen: Vec<BakeStatus> = Vec::new();
        for _ in 0..20_000 {
            app.update();
            if let Some(s) = app
                .world()
                .resource::<ImageSetBakes>()
                .get("grid.imageset.ron")
            {
                seen.push(s);
            }
            let state = app.world().resource::<AssetServer>().load_state(&handle);
            if matches!(state, LoadState::Loaded | LoadState::Failed(_)) {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(matches!(
            app.world().resource::<AssetServer>().load_state(&handle),
            LoadState::Loaded
        ));
        if seen.iter().any(|s| !s.finished) {
            break (app, handle, seen);
        }
        attempts.push(seen);
        assert!(
            attempts.len() < 20,
            "no frame of 20 loads saw the bake running: {attempts:?}"
        );
    };
    // Readable while it ran: unfinished states, fractions in [0, 1] and never decreasing.
    for w in seen.windows(2) {
        assert!(w[1].fraction >= w[0].fraction, "{:?} -> {:?}", w[0], w[1]);
    }
    for s in &seen {
        assert!((0.0..=1.0).contains(&s.fraction) && (0.0..=1.0).contains(&s.stage_fraction));
    }
    // The end: finished at 1, the stages done being the reading and then exactly the stages
    // the core's bake of the same set on disk runs.
    let names = StageNames::default();
    let set = ImageSet::open(dir.path().join("set")).unwrap();
    let opts = ManifestBake {
        k: 6,
        views: vec!["a".into()],
        label_views: vec!["a".into(), "b".into()],
        label_k: 1,
        allow_disconnected: true,
        ..Default::default()
    }
    .options(&set)
    .unwrap();
    bake(&set, &opts, dir.path(), &names).unwrap();
    let mut want = vec![READING_STAGE.to_string()];
    want.extend(names.finished.into_inner().unwrap());
    let bakes = app.world().resource::<ImageSetBakes>();
    let last = bakes.get("grid.imageset.ron").unwrap();
    assert!(last.finished && last.fraction == 1.0, "{last:?}");
    assert_eq!(last.completed, want);
    assert_eq!(
        last.stages,
        want.len(),
        "the estimate of the stages was right"
    );
    assert_eq!(
        bakes.of(app.world().resource::<AssetServer>(), &handle),
        Some(last)
    );
}

#[test]
fn a_broken_set_fails_its_load_and_the_game_keeps_running() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    // A second, good copy of the set beside the broken one.
    fs::create_dir_all(dir.path().join("good")).unwrap();
    write_set(&dir.path().join("good"));
    fs::write(dir.path().join("set/images/b/00003.png"), b"not a png").unwrap();
    let root = fs::canonicalize(dir.path()).unwrap();
    let cli = ImageSet::open(root.join("set")).unwrap_err().to_string();
    let want = cli.replace(&format!("{}/", root.display()), "");

    let mut app = app(dir.path());
    let good: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("good/grid.imageset.ron");
    assert!(matches!(settle(&mut app, &good), LoadState::Loaded));
    let avatar = app
        .world_mut()
        .spawn(IdleHeadMotion::new(good.clone(), 9))
        .id();
    for _ in 0..10 {
        app.update();
    }
    let broken: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    let mut failures = Vec::new();
    let mut state = LoadState::Loading;
    for _ in 0..20_000 {
        app.update();
        failures.extend(
            app.world()
                .resource::<Messages<AssetLoadFailedEvent<RoadmapAsset>>>()
                .iter_current_update_messages()
                .map(|e| (e.path.to_string(), e.error.to_string())),
        );
        state = app.world().resource::<AssetServer>().load_state(&broken);
        if matches!(state, LoadState::Failed(_)) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let LoadState::Failed(e) = state else {
        panic!("{state:?}")
    };
    assert!(e.to_string().contains(&want), "{e}\nwant: {want}");
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert_eq!(failures[0].0, "grid.imageset.ron");
    assert!(failures[0].1.contains(&want), "{}", failures[0].1);
    let status = app
        .world()
        .resource::<ImageSetBakes>()
        .get("grid.imageset.ron")
        .unwrap();
    assert!(status.finished);
    // The game runs on: the avatar on the good set keeps sampling and shifting gaze.
    let before = app
        .world()
        .get::<IdleHeadState>(avatar)
        .unwrap()
        .cursor()
        .stats();
    for _ in 0..600 {
        app.update();
    }
    let after = app.world().get::<IdleHeadState>(avatar).unwrap();
    assert!(after.sample().is_some());
    assert!(after.cursor().stats().shifts > before.shifts, "{before:?}");
}

#[test]
fn exact_masks_load_as_the_bake_of_the_set_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    // Exact masks for both views: the blob's bright pixels.
    for view in ["a", "b"] {
        let masks = dir.path().join("set/masks").join(view);
        fs::create_dir_all(&masks).unwrap();
        for e in fs::read_dir(dir.path().join("set/images").join(view)).unwrap() {
            let p = e.unwrap().path();
            let img = image::open(&p).unwrap().into_rgb8();
            image::GrayImage::from_fn(12, 12, |x, y| {
                image::Luma([if img.get_pixel(x, y)[0] > 128 { 255 } else { 0 }])
            })
            .save(masks.join(p.file_name().unwrap()))
            .unwrap();
        }
    }
    fs::write(
        dir.path().join("grid.imageset.ron"),
        r#"(
    folder: "set",
    views: ["a", "b"],
    exact_masks: true,
    bake: (k: 6, views: ["a"], label_views: ["a", "b"], label_k: 1, allow_disconnected: true),
)"#,
    )
    .unwrap();
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.imageset.ron");
    let state = settle(&mut app, &handle);
    assert!(matches!(state, LoadState::Loaded), "{state:?}");
    // The oracle reads the masks from disk (`ImageSet::open`); `masks: Auto` stores them.
    let want = disk_bake(dir.path());
    assert_eq!(text_of(&app, &handle), want);
    let asset = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&handle)
        .unwrap();
    assert!(
        asset.roadmap.masks().is_some(),
        "masks: Auto stores the exact masks"
    );
    assert!(
        asset
            .roadmap
            .mask_info()
            .unwrap()
            .0
            .iter()
            .all(|s| *s == visual_roadmap::roadmap::MaskSource::Exact)
    );
    let status = app
        .world()
        .resource::<ImageSetBakes>()
        .get("grid.imageset.ron")
        .unwrap();
    assert_eq!(status.stages, status.completed.len(), "{status:?}");
}
