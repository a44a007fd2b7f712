//! Skeletal rigs on a skeleton generated in code (root -> Armature -> Hips -> Spine -> Neck
//! -> Head -> LeftEye / RightEye, every rest rotation non-identity), headless
//! (`MinimalPlugins` + `TransformPlugin`, manual frame times). The oracles: the rotations
//! composed from the generated rest pose (the head's and eyes' world forward), the core's
//! `EyeHead` (the pose the bones must show), a stand-in clip computed independently.

use std::f32::consts::FRAC_PI_2;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap::eye_head::{EyeHeadConfig, OutOfReach};
use bevy_visual_roadmap::{
    AvatarRig, CrowdHidden, CrowdLod, CrowdLodFocus, IdleHeadMotion, RigBoneMissing, RigBones,
    RigGaze, RigMode, RigState, RigWeight, RoadmapAsset, VisualRoadmapPlugin,
};

mod common;

const FRAME: Duration = Duration::from_micros(16_667);

fn app(assets: Option<&std::path::Path>) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: assets.map_or("assets".into(), |d| d.to_string_lossy().into_owned()),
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

/// The generated skeleton's bones: name, local rest rotation, translation (metres at scale 1).
fn skeleton() -> Vec<(&'static str, Quat, Vec3)> {
    let e = |x: f32, y: f32, z: f32| Quat::from_euler(EulerRot::XYZ, x, y, z);
    vec![
        ("Hips", e(1.2, 0.3, -0.4), Vec3::new(0.0, 1.0, 0.0)),
        ("Spine", e(-0.5, 0.7, 0.2), Vec3::new(0.0, 0.1, 0.0)),
        ("Neck", e(0.3, -0.9, 0.6), Vec3::new(0.0, 0.4, 0.02)),
        ("Head", e(-0.8, 0.2, -1.1), Vec3::new(0.0, 0.1, 0.0)),
        ("LeftEye", e(0.4, 1.3, 0.1), Vec3::new(0.03, 0.08, 0.09)),
        ("RightEye", e(-0.2, -1.0, 0.7), Vec3::new(-0.03, 0.08, 0.09)),
    ]
}

/// The rig's armature node: rotated as Blender exports (Z up -> Y up) and scaled `scale`.
fn armature_rotation() -> Quat {
    Quat::from_rotation_x(-FRAC_PI_2) * Quat::from_rotation_z(0.3)
}

/// The root's placement in the world.
fn root_transform(x: f32) -> Transform {
    Transform::from_xyz(x, 0.0, -2.0).with_rotation(Quat::from_rotation_y(0.5))
}

/// Spawns the skeleton under a new root with `rig`; the armature scaled `scale` (bone
/// translations in its units: 1/scale). Returns the root and the bones by name.
fn spawn_rig(app: &mut App, rig: AvatarRig, scale: f32, x: f32) -> (Entity, Vec<Entity>) {
    let world = app.world_mut();
    let root = world.spawn((root_transform(x), rig)).id();
    let armature = world
        .spawn((
            Name::new("Armature"),
            Transform::from_rotation(armature_rotation()).with_scale(Vec3::splat(scale)),
            ChildOf(root),
        ))
        .id();
    let mut bones = Vec::new();
    let mut parent = armature;
    for (name, rot, pos) in skeleton() {
        let p = if name.ends_with("Eye") {
            bones[3]
        } else {
            parent
        };
        let e = world
            .spawn((
                Name::new(name),
                Transform::from_translation(pos / scale).with_rotation(rot),
                ChildOf(p),
            ))
            .id();
        bones.push(e);
        parent = e;
    }
    (root, bones)
}

/// Bone index `i`'s rest rotation relative to the root (armature and the bones above it).
fn rest_in_root(i: usize) -> Quat {
    let sk = skeleton();
    let path: Vec<usize> = if i >= 4 {
        vec![0, 1, 2, 3, i]
    } else {
        (0..=i).collect()
    };
    path.iter()
        .fold(armature_rotation(), |acc, &j| acc * sk[j].1)
}

/// The body frame's rotation for `[yaw, pitch]` degrees, for forward `f` and up +Y.
fn body(f: Vec3, a: [f64; 2]) -> Quat {
    let right = f.cross(Vec3::Y).normalize();
    Quat::from_axis_angle(Vec3::Y, (a[0] as f32).to_radians())
        * Quat::from_axis_angle(right, (a[1] as f32).to_radians())
}

fn world_rotation(app: &App, e: Entity) -> Quat {
    app.world()
        .get::<GlobalTransform>(e)
        .unwrap()
        .to_scale_rotation_translation()
        .1
}

/// Bone `i`'s world forward: its world rotation applied to the body's forward in its rest
/// frame (the oracle's own, from the generated rest pose).
fn bone_forward(app: &App, bones: &[Entity], i: usize, f: Vec3) -> Vec3 {
    world_rotation(app, bones[i]) * (rest_in_root(i).inverse() * f)
}

/// The angle between two directions, degrees (`atan2`: precise near 0, where f32 `acos`
/// cannot resolve below 0.03 degrees).
fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// The angle between two rotations, degrees (precise near 0).
fn qangle_deg(a: Quat, b: Quat) -> f32 {
    let d = a.inverse() * b;
    (2.0 * Vec3::new(d.x, d.y, d.z).length().atan2(d.w.abs())).to_degrees()
}

/// `[yaw, pitch]` degrees of direction `d` (world) in the root's body frame.
fn yaw_pitch(d: Vec3, f: Vec3, root: Quat) -> [f64; 2] {
    let d = root.inverse() * d.normalize();
    let right = f.cross(Vec3::Y).normalize();
    let (x, y, z) = (d.dot(-right), d.y, d.dot(f));
    [
        x.atan2(z).to_degrees() as f64,
        y.atan2((x * x + z * z).sqrt()).to_degrees() as f64,
    ]
}

fn state(app: &App, root: Entity) -> &RigState {
    app.world().get::<RigState>(root).expect("the rig is bound")
}

fn fixed(yaw_deg: f32, pitch_deg: f32) -> RigGaze {
    RigGaze::Fixed { yaw_deg, pitch_deg }
}

#[test]
fn override_puts_head_neck_and_eyes_on_the_pose() {
    for (f, scale) in [(Vec3::NEG_Z, 1.0), (Vec3::Z, 1.0), (Vec3::NEG_Z, 0.01)] {
        let mut app = app(None);
        let rig = AvatarRig::default()
            .with_forward(f)
            .with_gaze(fixed(40.0, 20.0));
        let (root, bones) = spawn_rig(&mut app, rig, scale, 0.0);
        let root_rot = root_transform(0.0).rotation;
        let mut worst = 0.0f32;
        for _ in 0..150 {
            app.update();
            let pose = *state(&app, root).pose();
            // Every frame: the head on the core's head angles, the neck on the spine's and
            // neck's shares (0.1 + 0.35 of 0.1 + 0.35 + 0.55), each eye on head + eye.
            let head = bone_forward(&app, &bones, 3, f);
            worst = worst.max(angle_deg(head, root_rot * body(f, pose.head) * f));
            let neck = bone_forward(&app, &bones, 2, f);
            let share = [pose.head[0] * 0.45, pose.head[1] * 0.45];
            worst = worst.max(angle_deg(neck, root_rot * body(f, share) * f));
            for (k, i) in [(0, 4), (1, 5)] {
                let e = pose.eyes[k];
                let gaze = [pose.head[0] + e.yaw, pose.head[1] + e.pitch];
                let eye = bone_forward(&app, &bones, i, f);
                worst = worst.max(angle_deg(eye, root_rot * body(f, gaze) * f));
            }
        }
        assert!(
            worst < 0.01,
            "forward {f}, scale {scale}: {worst} degrees off"
        );
        // Settled: the head made Stahl's share (0.7 of 40 - 15 yaw, 0.5 of 20 - 12 pitch),
        // the eyes the rest: both eyes look along the commanded gaze.
        let head = bone_forward(&app, &bones, 3, f);
        let want = root_rot * body(f, [17.5, 4.0]) * f;
        assert!(angle_deg(head, want) < 0.5, "{}", angle_deg(head, want));
        for i in [4, 5] {
            let eye = bone_forward(&app, &bones, i, f);
            let want = root_rot * body(f, [40.0, 20.0]) * f;
            assert!(
                angle_deg(eye, want) < 0.5,
                "eye {i}: {}",
                angle_deg(eye, want)
            );
        }
        let s = state(&app, root);
        assert_eq!(s.chain().count(), 3);
        assert_eq!(s.eyes(), [Some(bones[4]), Some(bones[5])]);
    }
}

#[test]
fn small_shifts_are_made_by_the_eyes_large_ones_by_the_head_too() {
    let f = Vec3::NEG_Z;
    let root_rot = root_transform(0.0).rotation;
    for (gaze, head_want) in [(10.0f32, 0.0f64), (14.0, 0.0), (30.0, 10.5), (45.0, 21.0)] {
        let mut app = app(None);
        let rig = AvatarRig::default().with_gaze(fixed(gaze, 0.0));
        let (root, bones) = spawn_rig(&mut app, rig, 1.0, 0.0);
        let mut head_max = 0.0f64;
        for _ in 0..120 {
            app.update();
            let head = yaw_pitch(bone_forward(&app, &bones, 3, f), f, root_rot);
            head_max = head_max.max(head[0].abs());
        }
        let head = yaw_pitch(bone_forward(&app, &bones, 3, f), f, root_rot);
        let eye = yaw_pitch(bone_forward(&app, &bones, 4, f), f, root_rot);
        assert!(
            (head[0] - head_want).abs() < 0.5,
            "gaze {gaze}: head {head:?}, want {head_want}"
        );
        assert!(
            (eye[0] - gaze as f64).abs() < 0.5,
            "gaze {gaze}: eye {eye:?}"
        );
        if head_want == 0.0 {
            // Eyes only: the head never moved.
            assert!(head_max < 0.05, "gaze {gaze}: head moved {head_max}");
        }
        assert!(state(&app, root).pose().head[0] - head_want < 0.05);
    }
}

/// The stand-in clip: bone `i`'s rotation at time `t` (breathing / swaying about the rest);
/// the eyes are not animated (a bone mask).
fn clip(i: usize, t: f32) -> Quat {
    let rest = skeleton()[i].1;
    let k = i as f32 + 1.0;
    rest * Quat::from_euler(
        EulerRot::XYZ,
        0.08 * (1.3 * t + k).sin(),
        0.12 * (0.7 * t * k).sin(),
        0.05 * (2.1 * t).cos(),
    )
}

#[derive(Resource)]
struct Clip(Vec<Entity>);

fn play_clip(time: Res<Time>, clip_bones: Res<Clip>, mut q: Query<&mut Transform>) {
    let t = time.elapsed_secs();
    for (i, e) in clip_bones.0.iter().enumerate().take(4) {
        q.get_mut(*e).unwrap().rotation = clip(i, t);
    }
}

/// The clip-only world rotation of bone `i` at time `t` (root, armature, the clip's bones).
fn clip_world(i: usize, t: f32) -> Quat {
    let path: Vec<usize> = if i >= 4 {
        vec![0, 1, 2, 3, i]
    } else {
        (0..=i).collect()
    };
    let sk = skeleton();
    path.iter().fold(
        root_transform(0.0).rotation * armature_rotation(),
        |acc, &j| acc * if j < 4 { clip(j, t) } else { sk[j].1 },
    )
}

#[test]
fn additive_keeps_the_clip_and_adds_the_gaze() {
    let mut app = app(None);
    let rig = AvatarRig::default()
        .with_mode(RigMode::Additive)
        .with_gaze(fixed(-50.0, -25.0));
    let (root, bones) = spawn_rig(&mut app, rig, 0.01, 0.0);
    app.insert_resource(Clip(bones.clone()))
        .add_systems(Update, play_clip);
    let root_rot = root_transform(0.0).rotation;
    let mut worst = 0.0f32;
    let mut worst_eye = 0.0f32;
    for frame in 0..240 {
        app.update();
        let t = app.world().resource::<Time>().elapsed_secs();
        let pose = *state(&app, root).pose();
        // Head: (with the rig) = (the gaze in the world) * (clip only).
        let diff = world_rotation(&app, bones[3]) * clip_world(3, t).inverse();
        let gaze = root_rot * body(Vec3::NEG_Z, pose.head) * root_rot.inverse();
        worst = worst.max(qangle_deg(diff, gaze));
        // Eyes: the whole gaze over the clip's head.
        for (k, i) in [(0, 4), (1, 5)] {
            let e = pose.eyes[k];
            let total = [pose.head[0] + e.yaw, pose.head[1] + e.pitch];
            let want = root_rot * body(Vec3::NEG_Z, total) * root_rot.inverse() * clip_world(i, t);
            worst_eye = worst_eye.max(qangle_deg(world_rotation(&app, bones[i]), want));
        }
        if frame == 120 {
            assert!(pose.head[0] < -20.0, "the head turned: {:?}", pose.head);
        }
    }
    assert!(worst < 0.02, "head off the clip + gaze by {worst} degrees");
    assert!(worst_eye < 0.02, "eyes off by {worst_eye} degrees");

    // Fade out at 2 per second: half way after 0.25 s, the clip alone after 0.5 s.
    app.world_mut().entity_mut(root).insert(RigWeight {
        target: 0.0,
        per_sec: 2.0,
    });
    for _ in 0..15 {
        app.update();
    }
    let w = state(&app, root).weight();
    assert!((w - 0.5).abs() < 0.01, "weight {w}");
    for _ in 0..16 {
        app.update();
    }
    assert_eq!(state(&app, root).weight(), 0.0);
    let t = app.world().resource::<Time>().elapsed_secs();
    for (i, bone) in bones.iter().enumerate() {
        let off = qangle_deg(world_rotation(&app, *bone), clip_world(i, t));
        assert!(
            off < 0.02,
            "bone {i} is {off} degrees off the clip at weight 0"
        );
    }
}

#[test]
fn override_fades_to_the_rest_pose_and_back() {
    let mut app = app(None);
    let rig = AvatarRig::default().with_gaze(fixed(40.0, 0.0));
    let (root, bones) = spawn_rig(&mut app, rig, 1.0, 0.0);
    for _ in 0..60 {
        app.update();
    }
    app.world_mut().entity_mut(root).insert(RigWeight {
        target: 0.0,
        per_sec: f32::INFINITY,
    });
    app.update();
    let root_rot = root_transform(0.0).rotation;
    for (i, bone) in bones.iter().enumerate() {
        let rest = root_rot * rest_in_root(i);
        let off = qangle_deg(world_rotation(&app, *bone), rest);
        assert!(
            off < 0.01,
            "bone {i}: {off} degrees off the rest at weight 0"
        );
    }
    app.world_mut()
        .entity_mut(root)
        .insert(RigWeight::default());
    for _ in 0..30 {
        app.update();
    }
    let head = yaw_pitch(
        bone_forward(&app, &bones, 3, Vec3::NEG_Z),
        Vec3::NEG_Z,
        root_rot,
    );
    assert!((head[0] - 17.5).abs() < 0.5, "{head:?}");
}

#[test]
fn a_rig_at_scale_001_moves_like_one_at_scale_1() {
    let mut app = app(None);
    let (a, bones_a) = spawn_rig(&mut app, AvatarRig::default(), 1.0, 0.0);
    let (b, bones_b) = spawn_rig(&mut app, AvatarRig::default(), 0.01, 0.0);
    let mut worst = 0.0f32;
    for frame in 0..600 {
        // A gaze wandering over the whole range, beyond it at times.
        let t = frame as f32 / 60.0;
        let gaze = fixed(110.0 * (0.7 * t).sin(), 50.0 * (1.1 * t).cos());
        for e in [a, b] {
            app.world_mut().get_mut::<AvatarRig>(e).unwrap().gaze = gaze;
        }
        app.update();
        for (x, y) in bones_a.iter().zip(&bones_b) {
            let off = qangle_deg(world_rotation(&app, *x), world_rotation(&app, *y));
            worst = worst.max(off);
        }
    }
    assert!(worst < 0.01, "{worst} degrees apart");
    assert_eq!(state(&app, a).pose(), state(&app, b).pose());
}

#[test]
fn limits_hold_over_a_long_idle_run() {
    let dir = tempfile::tempdir().unwrap();
    // Yaw -150..150, pitch -30..30: beyond what eyes and head reach to the sides.
    common::yaw_pitch_grid(51, 11, 6.0, -90.0, true)
        .save(dir.path().join("wide.roadmap.ron"))
        .unwrap();
    let mut app = app(Some(dir.path()));
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("wide.roadmap.ron");
    for _ in 0..2000 {
        app.update();
        if matches!(
            app.world().resource::<AssetServer>().load_state(&handle),
            LoadState::Loaded
        ) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let f = Vec3::NEG_Z;
    let root_rot = root_transform(0.0).rotation;
    let mut avatars = Vec::new();
    for (seed, policy) in [
        (1, OutOfReach::Clamp),
        (2, OutOfReach::Drop),
        (3, OutOfReach::Clamp),
    ] {
        let cfg = EyeHeadConfig {
            out_of_reach: policy,
            ..Default::default()
        };
        let rig = AvatarRig::default().with_config(cfg);
        let (root, bones) = spawn_rig(&mut app, rig, 1.0, 0.0);
        app.world_mut()
            .entity_mut(root)
            .insert(IdleHeadMotion::new(handle.clone(), seed));
        avatars.push((root, bones));
    }
    let cfg = EyeHeadConfig::default();
    let tol = 0.05;
    let mut widest = [0.0f64; 2];
    for _ in 0..60 * 60 {
        app.update();
        for (root, bones) in &avatars {
            // The root keeps its own rotation: the idle motion leaves rigged avatars alone.
            let r = app.world().get::<Transform>(*root).unwrap().rotation;
            assert!(qangle_deg(r, root_rot) < 1e-4);
            let head = yaw_pitch(bone_forward(&app, bones, 3, f), f, root_rot);
            widest[0] = widest[0].max(head[0].abs());
            widest[1] = widest[1].max(head[1].abs());
            assert!(head[0] <= cfg.head.left_deg + tol && -head[0] <= cfg.head.right_deg + tol);
            assert!(head[1] <= cfg.head.up_deg + tol && -head[1] <= cfg.head.down_deg + tol);
            for (i, left) in [(4, true), (5, false)] {
                let gaze = yaw_pitch(bone_forward(&app, bones, i, f), f, root_rot);
                let (yaw, pitch) = (gaze[0] - head[0], gaze[1] - head[1]);
                // Outwards is to the left for the left eye.
                let (outer, inner) = if left { (yaw, -yaw) } else { (-yaw, yaw) };
                assert!(outer <= cfg.eyes.outer_deg + tol, "eye {i} out {outer}");
                assert!(inner <= cfg.eyes.inner_deg + tol, "eye {i} in {inner}");
                assert!(pitch <= cfg.eyes.up_deg + tol && -pitch <= cfg.eyes.down_deg + tol);
            }
        }
    }
    // The run went near the limits (the idle gaze reaches 150 degrees to the side).
    assert!(widest[0] > 60.0, "{widest:?}");
}

#[test]
fn a_missing_bone_is_reported_once_with_the_names_there() {
    let mut app = app(None);
    let seen = Arc::new(Mutex::new(Vec::<String>::new()));
    let (root, _) = spawn_rig(&mut app, AvatarRig::new(RigBones::mixamo()), 1.0, 0.0);
    let s = seen.clone();
    app.world_mut()
        .entity_mut(root)
        .observe(move |ev: On<RigBoneMissing>| s.lock().unwrap().push(ev.to_string()));
    let mut messages = Vec::new();
    let mut cursor = app
        .world()
        .resource::<Messages<RigBoneMissing>>()
        .get_cursor();
    for _ in 0..10 {
        app.update();
        let m = app.world().resource::<Messages<RigBoneMissing>>();
        messages.extend(cursor.read(m).cloned());
    }
    let seen = seen.lock().unwrap().clone();
    assert_eq!(seen.len(), 1, "{seen:?}");
    let text = &seen[0];
    assert!(
        text.contains("no bone named `mixamorig:Head` (head)"),
        "{text}"
    );
    assert!(
        text.contains("names there: Armature, Hips, Spine"),
        "{text}"
    );
    assert!(text.contains("RigBones::mixamo()"), "{text}");
    assert!(text.contains("does not bind"), "{text}");
    assert_eq!(messages.len(), 1);
    assert!(messages[0].required);
    assert!(app.world().get::<RigState>(root).is_none());

    // An optional bone missing: the rig binds without it, once reported.
    let bones = RigBones::default().with_eyes(Some(("LeftEye", "Eye.R")));
    app.world_mut().get_mut::<AvatarRig>(root).unwrap().bones = bones;
    let mut missing = Vec::new();
    let mut cursor = app
        .world()
        .resource::<Messages<RigBoneMissing>>()
        .get_cursor_current();
    for _ in 0..10 {
        app.update();
        let m = app.world().resource::<Messages<RigBoneMissing>>();
        missing.extend(cursor.read(m).cloned());
    }
    assert_eq!(missing.len(), 1, "{missing:?}");
    assert_eq!(missing[0].name, "Eye.R");
    assert!(!missing[0].required);
    assert_eq!(missing[0].role, "right eye");
    let s = state(&app, root);
    assert!(s.eyes()[0].is_some() && s.eyes()[1].is_none());
}

#[test]
fn far_avatars_update_less_often_on_the_same_motion() {
    let mut app = app(None);
    app.world_mut()
        .spawn((Transform::from_xyz(0.0, 1.6, 0.0), CrowdLodFocus));
    let near = spawn_rig(
        &mut app,
        AvatarRig::default().with_gaze(fixed(50.0, -20.0)),
        1.0,
        0.0,
    )
    .0;
    let far = spawn_rig(
        &mut app,
        AvatarRig::default().with_gaze(fixed(50.0, -20.0)),
        1.0,
        200.0,
    )
    .0;
    let hidden = spawn_rig(
        &mut app,
        AvatarRig::default().with_gaze(fixed(50.0, -20.0)),
        1.0,
        0.5,
    )
    .0;
    app.world_mut().entity_mut(hidden).insert(CrowdHidden);
    let lod = app.world().resource::<CrowdLod>().clone();
    let mut updates = 0;
    for frame in 0..240 {
        app.update();
        let (n, f) = (state(&app, near), state(&app, far));
        assert_eq!(n.period(), 1);
        if frame > 2 {
            assert_eq!(f.period(), lod.max_period);
        }
        // Out of view: the longest period though it stands at the focus.
        assert_eq!(state(&app, hidden).period(), lod.max_period);
        if f.updated() {
            updates += 1;
            // The skipped frames' time went into the step: the same pose as the near one.
            for a in 0..2 {
                assert!((f.pose().head[a] - n.pose().head[a]).abs() < 1e-6);
                assert!((f.pose().eyes[0].yaw - n.pose().eyes[0].yaw).abs() < 1e-6);
            }
        }
    }
    assert!(
        (28..=34).contains(&updates),
        "{updates} updates in 240 frames"
    );
    assert_eq!(lod.period(5.0), 1);
    assert_eq!(lod.period(15.0), 2);
    assert_eq!(lod.period(1e4), 8);
}
