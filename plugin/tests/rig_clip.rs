//! A rig over a real `AnimationClip` (feature `animation`): bevy's `AnimationPlayer` plays a
//! clip on the neck and head (the eyes are not in it, as under a bone mask), the rig runs
//! after `AnimationSystems` in additive mode. The oracle: the clip sampled at the player's
//! own seek time (`AnimationClip::sample_clamped`), composed down the hierarchy.

use std::time::Duration;

use bevy::animation::animation_curves::{AnimatableCurve, AnimatableKeyframeCurve};
use bevy::animation::graph::{AnimationGraph, AnimationGraphHandle, AnimationNodeIndex};
use bevy::animation::{
    AnimatedBy, AnimationClip, AnimationPlayer, AnimationPlugin, AnimationTargetId, animated_field,
};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::{AvatarRig, RigBones, RigGaze, RigMode, RigState, VisualRoadmapPlugin};

const FRAME: Duration = Duration::from_micros(16_667);

fn rest(i: usize) -> Quat {
    [
        Quat::from_euler(EulerRot::XYZ, 0.4, -0.3, 0.2),
        Quat::from_euler(EulerRot::XYZ, -0.6, 0.5, 0.9),
        Quat::from_rotation_y(0.2),
        Quat::from_rotation_y(-0.2),
    ][i]
}

const NAMES: [&str; 4] = ["Neck", "Head", "LeftEye", "RightEye"];

fn qangle_deg(a: Quat, b: Quat) -> f32 {
    let d = a.inverse() * b;
    (2.0 * Vec3::new(d.x, d.y, d.z).length().atan2(d.w.abs())).to_degrees()
}

#[test]
fn additive_over_a_real_clip_keeps_the_clip_and_adds_the_gaze() {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        bevy::transform::TransformPlugin,
        AnimationPlugin,
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();

    // The clip: neck and head sway about their rest (2 s, repeated).
    let mut clip = AnimationClip::default();
    for (i, name) in NAMES.iter().take(2).enumerate() {
        let keys = [0.0f32, 0.5, 1.0, 1.5, 2.0].map(|t| {
            let sway = Quat::from_euler(EulerRot::XYZ, 0.2 * (3.0 * t).sin(), 0.3 * t.sin(), 0.1);
            (t, rest(i) * sway)
        });
        clip.add_curve_to_target(
            AnimationTargetId::from_name(&Name::new(*name)),
            AnimatableCurve::new(
                animated_field!(Transform::rotation),
                AnimatableKeyframeCurve::new(keys).unwrap(),
            ),
        );
    }
    let sampler = clip.clone();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<AnimationClip>>()
        .add(clip);
    let (graph, node): (AnimationGraph, AnimationNodeIndex) = AnimationGraph::from_clip(handle);
    let graph = app
        .world_mut()
        .resource_mut::<Assets<AnimationGraph>>()
        .add(graph);
    let mut player = AnimationPlayer::default();
    player.play(node).repeat();
    let root_at = Transform::from_xyz(1.0, 0.0, -3.0).with_rotation(Quat::from_rotation_y(-0.7));
    let rig = AvatarRig::new(
        RigBones::named("Head")
            .with_neck(Some("Neck"))
            .with_eyes(Some(("LeftEye", "RightEye"))),
    )
    .with_mode(RigMode::Additive)
    .with_gaze(RigGaze::Fixed {
        yaw_deg: -35.0,
        pitch_deg: 18.0,
    });
    let world = app.world_mut();
    let root = world
        .spawn((root_at, rig, player, AnimationGraphHandle(graph)))
        .id();
    let mut bones = Vec::new();
    for (i, name) in NAMES.iter().enumerate() {
        let parent = if i < 2 {
            *bones.last().unwrap_or(&root)
        } else {
            bones[1]
        };
        let e = world
            .spawn((
                Name::new(*name),
                Transform::from_xyz(0.0, 0.1, 0.0).with_rotation(rest(i)),
                AnimationTargetId::from_name(&Name::new(*name)),
                AnimatedBy(root),
                ChildOf(parent),
            ))
            .id();
        bones.push(e);
    }

    let mut worst = [0.0f32; 2];
    let mut turned = 0.0f64;
    let mut checked = 0;
    for frame in 0..180 {
        app.update();
        let world = app.world();
        let t = world
            .get::<AnimationPlayer>(root)
            .unwrap()
            .animation(node)
            .unwrap()
            .seek_time();
        let sample = |i: usize| {
            sampler
                .sample_clamped(
                    animated_field!(Transform::rotation),
                    AnimationTargetId::from_name(&Name::new(NAMES[i])),
                    t,
                )
                .unwrap()
        };
        let clip_head = root_at.rotation * sample(0) * sample(1);
        let pose = *world.get::<RigState>(root).unwrap().pose();
        let gaze = world
            .get::<RigState>(root)
            .unwrap()
            .gaze_rotation(pose.head);
        let rot = |e: Entity| {
            world
                .get::<GlobalTransform>(e)
                .unwrap()
                .to_scale_rotation_translation()
                .1
        };
        let want = root_at.rotation * gaze * root_at.rotation.inverse() * clip_head;
        // The player applies the clip from its second frame on (the graph is prepared on
        // the first): check the frames where the neck (not the rig's) shows the clip.
        let neck = world.get::<Transform>(bones[0]).unwrap().rotation;
        if frame == 0 && qangle_deg(neck, sample(0)) > 1e-3 {
            continue;
        }
        checked += 1;
        worst[0] = worst[0].max(qangle_deg(rot(bones[1]), want));
        // Eyes (not animated): the whole gaze over the clip's head and their rest.
        let e = pose.eyes[0];
        let total = world
            .get::<RigState>(root)
            .unwrap()
            .gaze_rotation([pose.head[0] + e.yaw, pose.head[1] + e.pitch]);
        let want = root_at.rotation * total * root_at.rotation.inverse() * clip_head * rest(2);
        worst[1] = worst[1].max(qangle_deg(rot(bones[2]), want));
        turned = turned.min(pose.head[0]);
    }
    assert!(checked >= 179, "{checked} frames checked");
    assert!(turned < -10.0, "the head turned: {turned}");
    assert!(
        worst[0] < 0.05,
        "head off clip + gaze by {} degrees",
        worst[0]
    );
    assert!(worst[1] < 0.05, "eye off by {} degrees", worst[1]);
}
