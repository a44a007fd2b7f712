//! Headless flip-book tests: a small labelled roadmap and its image set written to a temporary
//! folder, the atlas written by the tool's own `roadmap atlas` code, loaded through the
//! `AssetServer`. Oracles: the core's `IdleCursor` with the same seed (which node), the tool's
//! layout (which tile) and the set's images (which pixels).

use std::path::Path;
use std::time::Duration;

use bevy::asset::{LoadState, UntypedAssetId};
use bevy::image::{CompressedImageFormats, ImageLoader, TextureAtlasLayout};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    FlipBook, FlipBookAtlas, FlipBookFrame, IdleHeadMotion, RoadmapAsset, VisualRoadmapPlugin,
};
use visual_roadmap::atlas::{AtlasLayout, AtlasOptions, write_atlas};
use visual_roadmap::graph::Graph;
use visual_roadmap::idle::{IdleCursor, Personality};
use visual_roadmap::roadmap::Roadmap;

mod common;

const FRAME: Duration = Duration::from_micros(16_667);

/// Node i's image in the test set: a 4x4 pattern that differs for every name.
fn test_image(name: &str) -> image::RgbImage {
    let k: u32 = name.trim_end_matches(".png").parse().unwrap();
    image::RgbImage::from_fn(4, 4, |x, y| {
        image::Rgb([
            (k & 0xff) as u8,
            (k >> 8) as u8 ^ (x * 60) as u8,
            (y * 50 + x) as u8,
        ])
    })
}

/// Writes the labelled grid roadmap, its one-view image set and the atlas `grid-head.png`
/// (+ `grid-head.atlas.ron`) into `dir`; returns the roadmap and the atlas layout.
fn write_fixture(dir: &Path) -> (Roadmap, AtlasLayout) {
    let r = common::yaw_pitch_grid(41, 21, 3.0, 0.0, true);
    let images = dir.join("set/images/head");
    std::fs::create_dir_all(&images).unwrap();
    for u in 0..r.len() as u32 {
        test_image(r.name(u)).save(images.join(r.name(u))).unwrap();
    }
    let path = dir.join("grid.roadmap.ron");
    r.save(&path).unwrap();
    let r = Roadmap::load(&path).unwrap();
    let (layout, _) = write_atlas(
        &r,
        Some("head"),
        AtlasOptions::default(),
        &dir.join("grid-head.png"),
    )
    .unwrap();
    (r, layout)
}

fn app(dir: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.to_string_lossy().into_owned(),
            ..default()
        },
        bevy::transform::TransformPlugin,
        ImagePlugin::default(),
        VisualRoadmapPlugin::default(),
    ))
    // What bevy_render's texture plugin does (headless: no GPU to ask for formats).
    .register_asset_loader(ImageLoader::new(CompressedImageFormats::empty()))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    app
}

/// Updates until the asset and its dependencies are loaded, or it failed (bounded).
fn wait(app: &mut App, id: UntypedAssetId) -> LoadState {
    for _ in 0..2000 {
        app.update();
        let server = app.world().resource::<AssetServer>();
        let state = server.get_load_state(id).unwrap();
        if matches!(state, LoadState::Failed(_)) || server.is_loaded_with_dependencies(id) {
            return state;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the asset did not load in 2000 frames");
}

fn dt(app: &App) -> f64 {
    app.world().resource::<Time>().delta_secs_f64()
}

#[test]
fn frame_follows_the_cursor_node_and_shows_that_nodes_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let (roadmap, layout) = write_fixture(dir.path());
    let mut app = app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    let rh: Handle<RoadmapAsset> = server.load("grid.roadmap.ron");
    let ah: Handle<FlipBookAtlas> = server.load("grid-head.atlas.ron");
    assert!(matches!(
        wait(&mut app, rh.id().untyped()),
        LoadState::Loaded
    ));
    assert!(matches!(
        wait(&mut app, ah.id().untyped()),
        LoadState::Loaded
    ));
    let model = common::idle_model(app.world(), &rh);
    let seed = 5;
    let avatar = app
        .world_mut()
        .spawn((
            Transform::default(),
            IdleHeadMotion::new(rh.clone(), seed),
            FlipBook::new(ah.clone()),
        ))
        .id();
    // A UI-panel-like entity showing the same avatar.
    let panel = app.world_mut().spawn(FlipBook::of(ah.clone(), avatar)).id();
    let mut oracle = IdleCursor::new(&model, seed, Personality::from_seed(seed));
    let (tw, th) = (layout.tile_width, layout.tile_height);
    let mut nodes_seen = std::collections::BTreeSet::new();
    let mut changes = 0;
    let mut value_changes = 0;
    let mut prev_frame: Option<FlipBookFrame> = None;
    let mut prev_tick = app.world().read_change_tick();
    for tick in 0..600 {
        app.update();
        let want = oracle.advance(&model, dt(&app).min(0.25)).node;
        let frame = app.world().get::<FlipBookFrame>(avatar).unwrap().clone();
        assert_eq!(frame.node, want, "tick {tick}");
        // The tool's layout is the oracle for the tile and its rectangle.
        assert_eq!(layout.names[frame.index], roadmap.name(want), "tick {tick}");
        let (x0, y0) = layout.tile_origin(frame.index);
        assert_eq!(
            frame.rect,
            URect::new(x0, y0, x0 + tw, y0 + th),
            "tick {tick}"
        );
        let atlas = app
            .world()
            .resource::<Assets<FlipBookAtlas>>()
            .get(&ah)
            .unwrap();
        assert_eq!(frame.image, atlas.image);
        assert_eq!(frame.layout, atlas.layout);
        let layouts = app.world().resource::<Assets<TextureAtlasLayout>>();
        assert_eq!(
            frame.texture_atlas().texture_rect(layouts),
            Some(frame.rect)
        );
        assert_eq!(app.world().get::<FlipBookFrame>(panel), Some(&frame));
        // The frame's component is only written when the tile changes.
        let changed = app
            .world()
            .entity(avatar)
            .get_ref::<FlipBookFrame>()
            .unwrap()
            .last_changed()
            .is_newer_than(prev_tick, app.world().read_change_tick());
        if tick > 0 && changed {
            changes += 1;
        }
        if prev_frame.as_ref().is_some_and(|p| *p != frame) {
            value_changes += 1;
        }
        prev_frame = Some(frame.clone());
        prev_tick = app.world().read_change_tick();
        nodes_seen.insert(want);
    }
    assert!(
        nodes_seen.len() >= 10,
        "only {} nodes in 10 s",
        nodes_seen.len()
    );
    assert!(
        value_changes >= 10,
        "{value_changes} tile changes in 600 ticks"
    );
    assert_eq!(
        changes, value_changes,
        "change detection fires exactly when the tile changes"
    );

    // Pixels: the loaded atlas image at the frame's rect is the set's image of the node.
    let frame = app.world().get::<FlipBookFrame>(avatar).unwrap().clone();
    let img = app
        .world()
        .resource::<Assets<Image>>()
        .get(&frame.image)
        .unwrap();
    let data = img.data.as_ref().unwrap();
    let width = img.width();
    let want = test_image(roadmap.name(frame.node));
    for y in 0..th {
        for x in 0..tw {
            let (ax, ay) = (frame.rect.min.x + x, frame.rect.min.y + y);
            let o = ((ay * width + ax) * 4) as usize;
            assert_eq!(&data[o..o + 3], &want.get_pixel(x, y).0, "pixel ({x}, {y})");
        }
    }
}

#[test]
fn tiles_are_matched_by_image_name_not_by_index() {
    let dir = tempfile::tempdir().unwrap();
    let (roadmap, _) = write_fixture(dir.path());
    // Another roadmap over the same set with the nodes in reverse order; its atlas has
    // tile i = image n-1-i.
    let n = roadmap.len();
    let names: Vec<String> = (0..n as u32)
        .rev()
        .map(|u| roadmap.name(u).to_string())
        .collect();
    let reversed = Roadmap::new(
        "set".into(),
        roadmap.bake_params().clone(),
        roadmap.views().to_vec(),
        vec![],
        names,
        None,
        Graph::from_edges(
            n,
            &(0..n as u32 - 1)
                .map(|u| (u, u + 1, 1.0))
                .collect::<Vec<_>>(),
        )
        .unwrap(),
    )
    .unwrap();
    reversed.save(dir.path().join("rev.roadmap.ron")).unwrap();
    let reversed = Roadmap::load(dir.path().join("rev.roadmap.ron")).unwrap();
    let opts = AtlasOptions {
        columns: Some(7),
        padding: 0,
    };
    let (layout, _) =
        write_atlas(&reversed, Some("head"), opts, &dir.path().join("rev.png")).unwrap();
    let mut app = app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    let rh: Handle<RoadmapAsset> = server.load("grid.roadmap.ron");
    // Played first: the grid's own atlas (tile = node); then the reversed one is swapped in
    // under the same handle (AssetEvent::Modified, as a hot reload gives).
    let ah: Handle<FlipBookAtlas> = server.load("grid-head.atlas.ron");
    let rev: Handle<FlipBookAtlas> = server.load("rev.atlas.ron");
    for id in [rh.id().untyped(), ah.id().untyped(), rev.id().untyped()] {
        assert!(matches!(wait(&mut app, id), LoadState::Loaded));
    }
    let avatar = app
        .world_mut()
        .spawn((
            IdleHeadMotion::new(rh.clone(), 3),
            FlipBook::new(ah.clone()),
        ))
        .id();
    let mut nodes = std::collections::BTreeSet::new();
    for tick in 0..240 {
        if tick == 120 {
            let swapped = app
                .world()
                .resource::<Assets<FlipBookAtlas>>()
                .get(&rev)
                .unwrap()
                .clone();
            app.world_mut()
                .resource_mut::<Assets<FlipBookAtlas>>()
                .insert(&ah, swapped)
                .unwrap();
        }
        app.update();
        let f = app.world().get::<FlipBookFrame>(avatar).unwrap();
        nodes.insert(f.node);
        if tick < 120 {
            assert_eq!(f.index, f.node as usize, "tick {tick}");
            continue;
        }
        assert_eq!(f.index, n - 1 - f.node as usize, "tick {tick}");
        assert_eq!(layout.names[f.index], roadmap.name(f.node));
        let (x0, y0) = layout.tile_origin(f.index);
        assert_eq!(f.rect.min, UVec2::new(x0, y0));
    }
    assert!(nodes.len() >= 5, "the avatar barely moved: {nodes:?}");
}

#[test]
fn bad_layout_files_fail_with_the_loaders_error() {
    let dir = tempfile::tempdir().unwrap();
    let (_, layout) = write_fixture(dir.path());
    let text = std::fs::read_to_string(dir.path().join("grid-head.atlas.ron")).unwrap();
    std::fs::write(dir.path().join("cut.atlas.ron"), &text[..text.len() / 2]).unwrap();
    std::fs::write(
        dir.path().join("v9.atlas.ron"),
        text.replace("version: 1", "version: 9"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("small.atlas.ron"),
        text.replace(&format!("rows: {}", layout.rows), "rows: 1"),
    )
    .unwrap();
    let mut app = app(dir.path());
    let server = app.world().resource::<AssetServer>().clone();
    for (file, needle) in [
        ("cut.atlas.ron", "not an atlas layout"),
        ("v9.atlas.ron", "version 9"),
        ("small.atlas.ron", "fewer than the 861 tiles"),
    ] {
        let h: Handle<FlipBookAtlas> = server.load(file);
        match wait(&mut app, h.id().untyped()) {
            LoadState::Failed(e) => {
                let msg = e.to_string();
                assert!(msg.contains(needle) && msg.contains(file), "{file}: {msg}");
            }
            other => panic!("{file}: {other:?}"),
        }
    }
}
