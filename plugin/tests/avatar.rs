//! Headless plugin tests: `MinimalPlugins` + `AssetPlugin` + manual time steps on a small
//! baked yaw/pitch roadmap written to a temporary folder. The oracle is the core's own
//! `IdleCursor` driven with the same seed and the same frame times.

use std::path::Path;
use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    CrowdHidden, CrowdLod, CrowdLodFocus, GazeShifted, GazeTarget, IdleHeadMotion, IdleHeadState,
    LookAtRequest, NoIdleModel, RoadmapAsset, TargetUnreachable, VisualRoadmapPlugin,
    gaze_angles_towards,
};
use visual_roadmap::idle::{BehaviourConfig, IdleCursor, Personality};
use visual_roadmap::roadmap::Roadmap;

mod common;

const FRAME: Duration = Duration::from_micros(16_667);

/// A 3-degree yaw/pitch grid (yaw -60..60 + `offset`, pitch -30..30), 8-neighbour edges
/// weighted by the pose distance, labelled by region like the office set.
fn grid_roadmap(offset: f64) -> Roadmap {
    grid(offset, true)
}

/// The grid, with or without semantics.
fn grid(offset: f64, labelled: bool) -> Roadmap {
    common::yaw_pitch_grid(41, 21, 3.0, offset, labelled)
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
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    app
}

/// Updates until the handle's load finishes (bounded); returns the final state.
fn wait_loaded(app: &mut App, handle: &Handle<RoadmapAsset>) -> LoadState {
    for _ in 0..2000 {
        app.update();
        let state = app.world().resource::<AssetServer>().load_state(handle);
        if matches!(state, LoadState::Loaded | LoadState::Failed(_)) {
            return state;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the roadmap did not load in 2000 frames");
}

/// An app with `grid.roadmap.ron` loaded.
fn loaded_app(dir: &tempfile::TempDir) -> (App, Handle<RoadmapAsset>) {
    grid_roadmap(0.0)
        .save(dir.path().join("grid.roadmap.ron"))
        .unwrap();
    let mut app = app(dir.path());
    let handle = app
        .world()
        .resource::<AssetServer>()
        .load("grid.roadmap.ron");
    assert!(matches!(wait_loaded(&mut app, &handle), LoadState::Loaded));
    (app, handle)
}

/// The rotation the plugin's convention gives for a sample pose (yaw, pitch degrees).
fn expected(rest: Quat, pose: &[f64]) -> Quat {
    let lim = 90f32.to_radians();
    let (y, p) = (
        (pose[0].to_radians() as f32).clamp(-lim, lim),
        (pose[1].to_radians() as f32).clamp(-lim, lim),
    );
    rest * Quat::from_euler(EulerRot::YXZ, y, p, 0.0)
}

fn dt(app: &App) -> f64 {
    app.world().resource::<Time>().delta_secs_f64()
}

#[test]
fn head_rotation_follows_the_core_cursor_exactly_and_is_continuous() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let model = common::idle_model(app.world(), &handle);
    let rest = Quat::from_rotation_y(0.3);
    let head = app.world_mut().spawn(Transform::default()).id();
    let mut motion = IdleHeadMotion::new(handle.clone(), 42);
    motion.head = Some(head);
    motion.rest = rest;
    let avatar = app.world_mut().spawn((Transform::default(), motion)).id();
    let mut oracle = IdleCursor::new(&model, 42, Personality::from_seed(42));
    let mut prev: Option<Quat> = None;
    let mut shifts = 0;
    let mut categories_seen = std::collections::BTreeSet::new();
    for frame in 0..900 {
        app.update();
        let s = oracle.advance(&model, dt(&app).min(0.25));
        let want = expected(rest, s.pose.unwrap().as_slice());
        let got = app.world().get::<Transform>(head).unwrap().rotation;
        assert!(
            got.abs_diff_eq(want, 1e-6),
            "frame {frame}: {got:?} vs {want:?}"
        );
        // The avatar's own transform is untouched (the head is another entity).
        assert_eq!(
            app.world().get::<Transform>(avatar).unwrap().rotation,
            Quat::IDENTITY
        );
        let state = app.world().get::<IdleHeadState>(avatar).unwrap();
        assert_eq!(state.sample().unwrap().node, s.node);
        categories_seen.insert(s.category);
        if let Some(p) = prev {
            // Peak shift speed 4 rad/s (default config) => under 0.07 rad a frame; a jump
            // between grid nodes would be at least one 3-degree hop at once.
            assert!(
                p.angle_between(got) < 0.08,
                "frame {frame}: jump of {} rad",
                p.angle_between(got)
            );
        }
        prev = Some(got);
        shifts += app
            .world()
            .resource::<Messages<GazeShifted>>()
            .iter_current_update_messages()
            .count();
    }
    assert!(
        shifts >= 3,
        "15 s of idling should shift the gaze several times, got {shifts}"
    );
    assert!(categories_seen.len() >= 2);
}

#[test]
fn two_seeds_move_differently_and_same_seed_alike() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let a = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 1)))
        .id();
    let b = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 2)))
        .id();
    let c = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 1)))
        .id();
    let mut differ = 0;
    for _ in 0..600 {
        app.update();
        let r = |e| app.world().get::<Transform>(e).unwrap().rotation;
        if r(a).angle_between(r(b)) > 1e-3 {
            differ += 1;
        }
        assert_eq!(r(a), r(c));
    }
    assert!(
        differ > 500,
        "seeds 1 and 2 differ in only {differ} of 600 frames"
    );
}

#[test]
fn hot_reload_mid_motion_rebinds_without_a_jump() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let avatar = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 9)))
        .id();
    let rot = |app: &App| app.world().get::<Transform>(avatar).unwrap().rotation;
    // The first frame moves the head from the spawn rotation to the cursor's start pose.
    app.update();
    let mut prev = rot(&app);
    let mut moved_after = 0.0f32;
    for frame in 0..600 {
        if frame == 200 {
            // A re-baked roadmap (every yaw 1.5 degrees off): AssetEvent::Modified.
            let new = RoadmapAsset::new(grid_roadmap(1.5), &BehaviourConfig::default()).unwrap();
            app.world_mut()
                .resource_mut::<Assets<RoadmapAsset>>()
                .insert(&handle, new)
                .unwrap();
        }
        app.update();
        let now = rot(&app);
        assert!(
            prev.angle_between(now) < 0.08,
            "frame {frame}: jump of {} rad",
            prev.angle_between(now)
        );
        if frame > 200 {
            moved_after += prev.angle_between(now);
        }
        prev = now;
    }
    let state = app.world().get::<IdleHeadState>(avatar).unwrap();
    assert_eq!(state.cursor().stats().rebinds, 1);
    assert!(
        moved_after > 0.1,
        "the avatar should keep idling after the reload ({moved_after} rad)"
    );
    // The pose now lies on the new grid (yaw = 1.5 + 3k degrees) or between two of its nodes.
    let node = state.sample().unwrap().node;
    let assets = app.world().resource::<Assets<RoadmapAsset>>();
    let yaw = assets.get(&handle).unwrap().roadmap.pose(node)[0];
    assert!(
        ((yaw - 1.5) / 3.0 - ((yaw - 1.5) / 3.0).round()).abs() < 1e-9,
        "node yaw {yaw}"
    );
}

#[test]
fn look_at_turns_holds_and_resumes_and_bad_targets_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let avatar = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 5)))
        .id();
    for _ in 0..30 {
        app.update();
    }
    app.world_mut().write_message(LookAtRequest {
        entity: avatar,
        target: GazeTarget::Pose(vec![-45.0, 21.0]),
        hold_secs: 3.0,
    });
    for _ in 0..150 {
        app.update();
    }
    let state = app.world().get::<IdleHeadState>(avatar).unwrap();
    let s = *state.sample().unwrap();
    assert!(s.looking_at);
    let pose = s.pose.unwrap();
    // Holding on the node nearest (-45, 21), with fixational micro-moves of at most one
    // 3-degree grid hop.
    let v = pose.as_slice();
    assert!(
        (v[0] + 45.0).abs() <= 3.0 + 1e-6 && (v[1] - 21.0).abs() <= 3.0 + 1e-6,
        "{pose:?}"
    );
    let got = app.world().get::<Transform>(avatar).unwrap().rotation;
    assert!(got.abs_diff_eq(expected(Quat::IDENTITY, v), 1e-6));
    for _ in 0..240 {
        app.update();
    }
    assert!(
        !app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .sample()
            .unwrap()
            .looking_at,
        "resumes idling after the hold"
    );
    // A node that does not exist, and a pose of the wrong length: reported, never a panic.
    for target in [GazeTarget::Node(1_000_000), GazeTarget::Pose(vec![1.0])] {
        app.world_mut().write_message(LookAtRequest {
            entity: avatar,
            target,
            hold_secs: 1.0,
        });
        app.update();
        let msgs: Vec<_> = app
            .world()
            .resource::<Messages<TargetUnreachable>>()
            .iter_current_update_messages()
            .copied()
            .collect();
        assert_eq!(msgs, vec![TargetUnreachable { entity: avatar }]);
    }
}

#[test]
fn gaze_angles_follow_the_axis_convention() {
    let eye = Vec3::new(1.0, 2.0, 3.0);
    // Straight ahead is -Z; left is -X; up is +Y.
    let (y, p) = gaze_angles_towards(eye, Quat::IDENTITY, eye + Vec3::NEG_Z).unwrap();
    assert!(y.abs() < 1e-6 && p.abs() < 1e-6);
    let (y, p) =
        gaze_angles_towards(eye, Quat::IDENTITY, eye + Vec3::new(-1.0, 0.0, -1.0)).unwrap();
    assert!((y - std::f32::consts::FRAC_PI_4).abs() < 1e-6 && p.abs() < 1e-6);
    let (y, p) = gaze_angles_towards(eye, Quat::IDENTITY, eye + Vec3::new(0.0, 1.0, -1.0)).unwrap();
    assert!(y.abs() < 1e-6 && (p - std::f32::consts::FRAC_PI_4).abs() < 1e-6);
    // Round trip: the rotation built from the angles points -Z at the target.
    let frame = Quat::from_rotation_y(0.7) * Quat::from_rotation_x(-0.2);
    let target = eye + Vec3::new(0.3, -0.4, -2.0);
    let (y, p) = gaze_angles_towards(eye, frame, target).unwrap();
    let fwd = frame * Quat::from_euler(EulerRot::YXZ, y, p, 0.0) * Vec3::NEG_Z;
    assert!(fwd.abs_diff_eq((target - eye).normalize(), 1e-5), "{fwd:?}");
    assert!(gaze_angles_towards(eye, Quat::IDENTITY, eye).is_none());
}

#[test]
fn a_corrupt_roadmap_file_gives_the_loaders_error() {
    let dir = tempfile::tempdir().unwrap();
    let good = grid_roadmap(0.0).to_ron_string().unwrap();
    std::fs::write(dir.path().join("cut.roadmap.ron"), &good[..good.len() / 2]).unwrap();
    std::fs::write(
        dir.path().join("binary.roadmap.ron"),
        [0xff, 0xfe, 0x00, 0x12],
    )
    .unwrap();
    let mut app = app(dir.path());
    for (name, want) in [
        ("cut.roadmap.ron", "not a valid baked roadmap"),
        ("binary.roadmap.ron", "not UTF-8 text"),
    ] {
        let handle: Handle<RoadmapAsset> = app.world().resource::<AssetServer>().load(name);
        match wait_loaded(&mut app, &handle) {
            LoadState::Failed(e) => {
                let msg = e.to_string();
                assert!(msg.contains(want) && msg.contains(name), "{name}: {msg}");
            }
            other => panic!("{name}: {other:?}"),
        }
        // An avatar on the failed roadmap just does not move.
        let avatar = app
            .world_mut()
            .spawn((Transform::default(), IdleHeadMotion::new(handle, 3)))
            .id();
        app.update();
        assert!(app.world().get::<IdleHeadState>(avatar).is_none());
    }
}

#[test]
fn a_roadmap_without_semantics_loads_but_gives_no_idle_motion() {
    let dir = tempfile::tempdir().unwrap();
    grid(0.0, false)
        .save(dir.path().join("plain.roadmap.ron"))
        .unwrap();
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("plain.roadmap.ron");
    let avatar = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 3)))
        .id();
    assert!(matches!(wait_loaded(&mut app, &handle), LoadState::Loaded));
    for _ in 0..5 {
        app.update();
    }
    let asset = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&handle)
        .unwrap();
    assert!(asset.idle.is_none());
    assert_eq!(asset.roadmap.len(), 41 * 21);
    assert!(app.world().get::<NoIdleModel>(avatar).is_some());
    assert!(app.world().get::<IdleHeadState>(avatar).is_none());
    assert_eq!(
        app.world().get::<Transform>(avatar).unwrap().rotation,
        Quat::IDENTITY
    );
}

#[test]
fn look_at_a_world_point_and_an_entity_turns_the_head_towards_them() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    // Avatar at (0, 0, 5) facing -Z; the head a child 1.6 m up.
    let head = app
        .world_mut()
        .spawn(Transform::from_xyz(0.0, 1.6, 0.0))
        .id();
    let mut motion = IdleHeadMotion::new(handle.clone(), 11);
    motion.head = Some(head);
    let avatar = app
        .world_mut()
        .spawn((Transform::from_xyz(0.0, 0.0, 5.0), motion))
        .add_child(head)
        .id();
    let target = app
        .world_mut()
        .spawn(Transform::from_xyz(-3.0, 2.6, 2.0))
        .id();
    for _ in 0..20 {
        app.update();
    }
    // Seen from the eye (0, 1.6, 5): dx = -3, dy = 1, dz = -3 -> yaw 45 deg left, pitch 13.3 up.
    let want_pitch = 1f64.atan2(18f64.sqrt()).to_degrees();
    for target in [
        GazeTarget::Entity(target),
        GazeTarget::Point(Vec3::new(-3.0, 2.6, 2.0)),
    ] {
        app.world_mut().write_message(LookAtRequest {
            entity: avatar,
            target,
            hold_secs: 4.0,
        });
        for _ in 0..150 {
            app.update();
        }
        let s = *app
            .world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .sample()
            .unwrap();
        assert!(s.looking_at);
        let v = s.pose.unwrap();
        let v = v.as_slice();
        assert!(
            (v[0] - 45.0).abs() <= 3.0 + 1e-6 && (v[1] - want_pitch).abs() <= 3.0 + 1e-6,
            "{v:?}"
        );
        // The head's world forward points within a grid hop of the target.
        let g = app.world().get::<GlobalTransform>(head).unwrap();
        let fwd = g.rotation() * Vec3::NEG_Z;
        let to = (Vec3::new(-3.0, 2.6, 2.0) - g.translation()).normalize();
        assert!(
            fwd.angle_between(to) < 4.5f32.to_radians(),
            "{fwd:?} vs {to:?}"
        );
    }
}

#[test]
fn components_and_settings_are_registered_for_reflection() {
    use bevy::ecs::reflect::{ReflectComponent, ReflectResource};
    use bevy_visual_roadmap::{GazeAxis, VisualRoadmapSettings};
    use std::any::TypeId;
    let dir = tempfile::tempdir().unwrap();
    let app = app(dir.path());
    let registry = app.world().resource::<AppTypeRegistry>().read();
    let has = |t: TypeId| registry.get(t).is_some();
    assert!(has(TypeId::of::<GazeAxis>()));
    let motion = registry.get(TypeId::of::<IdleHeadMotion>()).unwrap();
    assert!(motion.data::<ReflectComponent>().is_some());
    let settings = registry.get(TypeId::of::<VisualRoadmapSettings>()).unwrap();
    assert!(settings.data::<ReflectResource>().is_some());
    use bevy_visual_roadmap::{JointKind, RobotJoint, RobotLocalPlanner, RobotPlayback};
    for t in [
        TypeId::of::<RobotJoint>(),
        TypeId::of::<JointKind>(),
        TypeId::of::<RobotLocalPlanner>(),
    ] {
        assert!(has(t));
    }
    let robot = registry.get(TypeId::of::<RobotPlayback>()).unwrap();
    assert!(robot.data::<ReflectComponent>().is_some());
    let s = app.world().resource::<VisualRoadmapSettings>();
    assert_eq!(
        (s.enabled, s.time_scale, s.max_step_secs),
        (true, 1.0, 0.25)
    );
    assert_eq!((s.debug_gizmos, s.gizmo_length), (false, 0.5));
}

#[test]
fn settings_freeze_and_scale_time() {
    use bevy_visual_roadmap::VisualRoadmapSettings;
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let model = common::idle_model(app.world(), &handle);
    let avatar = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle, 21)))
        .id();
    app.world_mut()
        .resource_mut::<VisualRoadmapSettings>()
        .time_scale = 0.5;
    let mut oracle = IdleCursor::new(&model, 21, Personality::from_seed(21));
    for frame in 0..300 {
        app.update();
        let s = oracle.advance(&model, dt(&app) * 0.5);
        let got = app.world().get::<Transform>(avatar).unwrap().rotation;
        assert!(
            got.abs_diff_eq(expected(Quat::IDENTITY, s.pose.unwrap().as_slice()), 1e-6),
            "frame {frame}"
        );
    }
    app.world_mut()
        .resource_mut::<VisualRoadmapSettings>()
        .enabled = false;
    let frozen = app.world().get::<Transform>(avatar).unwrap().rotation;
    for _ in 0..60 {
        app.update();
        assert_eq!(
            app.world().get::<Transform>(avatar).unwrap().rotation,
            frozen
        );
    }
}

#[test]
fn a_real_reload_through_the_asset_server_rebinds_avatars() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let avatar = app
        .world_mut()
        .spawn((Transform::default(), IdleHeadMotion::new(handle.clone(), 4)))
        .id();
    let rot = |app: &App| app.world().get::<Transform>(avatar).unwrap().rotation;
    app.update();
    for _ in 0..100 {
        app.update();
    }
    // Re-bake on disk (every yaw 1.5 degrees off) and reload by path.
    grid_roadmap(1.5)
        .save(dir.path().join("grid.roadmap.ron"))
        .unwrap();
    app.world()
        .resource::<AssetServer>()
        .reload("grid.roadmap.ron");
    let rebinds = |app: &App| {
        app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .cursor()
            .stats()
            .rebinds
    };
    let mut prev = rot(&app);
    for _ in 0..2000 {
        app.update();
        let now = rot(&app);
        assert!(prev.angle_between(now) < 0.08, "jump");
        prev = now;
        if rebinds(&app) > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(rebinds(&app), 1, "the file reload should reach the avatar");
    for _ in 0..60 {
        app.update();
        let now = rot(&app);
        assert!(prev.angle_between(now) < 0.08, "jump after the reload");
        prev = now;
    }
    let state = app.world().get::<IdleHeadState>(avatar).unwrap();
    let node = state.sample().unwrap().node;
    let assets = app.world().resource::<Assets<RoadmapAsset>>();
    let yaw = assets.get(&handle).unwrap().roadmap.pose(node)[0];
    assert!(
        ((yaw - 1.5) / 3.0 - ((yaw - 1.5) / 3.0).round()).abs() < 1e-9,
        "node yaw {yaw}"
    );
}

#[test]
fn far_avatars_step_their_idle_motion_less_often_on_the_same_motion() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, handle) = loaded_app(&dir);
    let model = common::idle_model(app.world(), &handle);
    app.world_mut()
        .spawn((Transform::from_xyz(0.0, 1.6, 0.0), CrowdLodFocus));
    let spawn = |app: &mut App, x: f32| {
        app.world_mut()
            .spawn((
                Transform::from_xyz(x, 0.0, 0.0),
                IdleHeadMotion::new(handle.clone(), 7),
            ))
            .id()
    };
    let (near, far, hidden) = (
        spawn(&mut app, 1.0),
        spawn(&mut app, 200.0),
        spawn(&mut app, 0.5),
    );
    app.world_mut().entity_mut(hidden).insert(CrowdHidden);
    let lod = app.world().resource::<CrowdLod>().clone();
    // The oracle: the core cursor stepped every frame.
    let mut oracle = IdleCursor::new(&model, 7, Personality::from_seed(7));
    let rotation = |app: &App, e: Entity| app.world().get::<Transform>(e).unwrap().rotation;
    let state = |app: &App, e: Entity| app.world().get::<IdleHeadState>(e).unwrap().clone();
    let (mut updates, mut moved_while_skipped) = (0, 0);
    let mut prev_far = None;
    for frame in 0..480 {
        app.update();
        let s = oracle.advance(&model, dt(&app).min(0.25));
        let want = expected(Quat::IDENTITY, s.pose.unwrap().as_slice());
        assert!(
            rotation(&app, near).abs_diff_eq(want, 1e-6),
            "frame {frame}"
        );
        let (n, f, h) = (state(&app, near), state(&app, far), state(&app, hidden));
        assert_eq!(n.period(), 1);
        assert!(n.updated());
        if frame > 2 {
            assert_eq!(f.period(), lod.max_period);
        }
        // Out of view: the longest period though it stands at the focus.
        assert_eq!(h.period(), lod.max_period);
        let got = rotation(&app, far);
        if f.updated() {
            updates += 1;
            // The skipped frames' time went into the step: the pose the every-frame
            // cursor has now, not a late one.
            assert!(
                got.abs_diff_eq(want, 1e-5),
                "frame {frame}: {got:?} vs {want:?}"
            );
            assert_eq!(f.sample().unwrap().node, s.node, "frame {frame}");
        } else if let Some(p) = prev_far {
            // A skipped frame leaves the head where the last step put it.
            assert_eq!(got, p, "frame {frame}");
            if !got.abs_diff_eq(want, 1e-6) {
                moved_while_skipped += 1;
            }
        }
        prev_far = Some(got);
    }
    // 480 frames at period 8 (the first frames at full rate, before the first transform
    // propagation places the avatar).
    assert!(
        (58..=66).contains(&updates),
        "{updates} updates in 480 frames"
    );
    // The motion went on meanwhile (the test would pass on a frozen head otherwise).
    assert!(moved_while_skipped > 20, "{moved_while_skipped}");
}
