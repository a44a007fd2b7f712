//! Frame time of a headless app with 10,000 rigged avatars (a root, hips, neck, head and two
//! eyes each: the neck and head share the head's turn, the eyes take the rest), with and
//! without the crowd LOD (which thins both the idle motion's and the rigs' steps), beside
//! the same avatars without skeletons. The avatars stand on a
//! 100 x 100 grid 2 m apart; the LOD's focus (the camera) stands at the grid's centre, so
//! most of the crowd is far (the plugin's systems plus `MinimalPlugins`' own per-frame work;
//! no transform propagation, as in `avatars.rs`).

use std::sync::Arc;

use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap::eye_head::EyeHeadConfig;
use bevy_visual_roadmap::{AvatarRig, CrowdLod, CrowdLodFocus, IdleHeadMotion, RigBones, RigGaze};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

mod common;

const AVATARS: u32 = 10_000;

#[derive(Clone, Copy, PartialEq)]
enum Crowd {
    /// Idle motion on the avatars' own rotation, no skeleton.
    IdleOnly,
    /// Skeletons with a fixed gaze (the rig's own cost).
    RigFixed,
    /// Skeletons driven by the idle motion.
    IdleRig,
}

fn app_with(dir: &std::path::Path, crowd: Crowd, lod: bool) -> App {
    let (mut app, handle) = common::crowd_app(dir);
    app.world_mut().resource_mut::<CrowdLod>().enabled = lod;
    let focus = Transform::from_xyz(100.0, 1.6, 100.0);
    app.world_mut()
        .spawn((focus, GlobalTransform::from(focus), CrowdLodFocus));
    let config = Arc::new(EyeHeadConfig::default());
    let bones = RigBones::default().with_spine(None);
    let world = app.world_mut();
    for i in 0..AVATARS {
        let at = Transform::from_xyz((i % 100) as f32 * 2.0, 0.0, (i / 100) as f32 * 2.0);
        let mut root = world.spawn((at, GlobalTransform::from(at)));
        if crowd != Crowd::RigFixed {
            root.insert(IdleHeadMotion::new(handle.clone(), i as u64));
        }
        let root = root.id();
        if crowd == Crowd::IdleOnly {
            continue;
        }
        let mut rig = AvatarRig::new(bones.clone()).with_config(config.clone());
        if crowd == Crowd::RigFixed {
            let t = i as f32;
            rig = rig.with_gaze(RigGaze::Fixed {
                yaw_deg: 60.0 * (0.37 * t).sin(),
                pitch_deg: 20.0 * (0.11 * t).cos(),
            });
        }
        world.entity_mut(root).insert(rig);
        let bone = |world: &mut World, name: &str, parent: Entity, rot: Quat, y: f32| {
            world
                .spawn((
                    Name::new(name.to_string()),
                    Transform::from_xyz(0.0, y, 0.0).with_rotation(rot),
                    ChildOf(parent),
                ))
                .id()
        };
        let hips = bone(world, "Hips", root, Quat::from_rotation_x(0.1), 1.0);
        let neck = bone(world, "Neck", hips, Quat::from_rotation_z(0.2), 0.5);
        let head = bone(world, "Head", neck, Quat::from_rotation_x(-0.3), 0.1);
        bone(world, "LeftEye", head, Quat::from_rotation_y(0.1), 0.08);
        bone(world, "RightEye", head, Quat::from_rotation_y(-0.1), 0.08);
    }
    // Bind the cursors and rigs, warm up.
    common::warm_up(&mut app, 20);
    app
}

fn frames(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    common::write_grid(dir.path());
    let mut group = c.benchmark_group("rigged_avatars_frame");
    group.throughput(Throughput::Elements(AVATARS as u64));
    // CPU-time samples run 150 ms each (common::bench_frame).
    group.sample_size(20);
    for (name, crowd, lod) in [
        ("idle_only", Crowd::IdleOnly, false),
        ("idle_only_lod", Crowd::IdleOnly, true),
        ("rig_fixed_gaze", Crowd::RigFixed, false),
        ("rig_fixed_gaze_lod", Crowd::RigFixed, true),
        ("idle_rig", Crowd::IdleRig, false),
        ("idle_rig_lod", Crowd::IdleRig, true),
    ] {
        let name = format!("{AVATARS}_{name}");
        common::bench_frame(&mut group, &name, || app_with(dir.path(), crowd, lod));
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
