//! Head limits against the roadmap's own range of motion, on the bundled office roadmap
//! (`assets/office/office.roadmap.ron`: yaw -110..110, pitch -60..40 degrees). The oracle is
//! the roadmap itself: the written angles must equal the sample's pose (no clamping), and a
//! look-at beyond the range must say so.

use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::{
    GazeAxis, GazeTarget, IdleHeadMotion, IdleHeadState, LookAtRequest, LookAtStarted,
    RoadmapAsset, VisualRoadmapPlugin,
};

const FRAME: Duration = Duration::from_micros(16_667);

fn office_app() -> (App, Handle<RoadmapAsset>) {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: concat!(env!("CARGO_MANIFEST_DIR"), "/../assets").into(),
            ..default()
        },
        bevy::transform::TransformPlugin,
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    let handle = app
        .world()
        .resource::<AssetServer>()
        .load("office/office.roadmap.ron");
    for _ in 0..20_000 {
        app.update();
        match app.world().resource::<AssetServer>().load_state(&handle) {
            LoadState::Loaded => return (app, handle),
            LoadState::Failed(e) => panic!("the office roadmap did not load: {e}"),
            _ => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    panic!("the office roadmap did not load");
}

/// The yaw and pitch (degrees) of the head's written rotation (rest = identity).
fn written_deg(rotation: Quat) -> (f64, f64) {
    let (yaw, pitch, _) = rotation.to_euler(EulerRot::YXZ);
    ((yaw as f64).to_degrees(), (pitch as f64).to_degrees())
}

#[test]
fn no_frame_is_clamped_on_the_office_set_by_default() {
    let (mut app, handle) = office_app();
    let avatars: Vec<Entity> = (0..12)
        .map(|seed| {
            app.world_mut()
                .spawn(IdleHeadMotion::new(handle.clone(), seed))
                .id()
        })
        .collect();
    let (mut frames, mut beyond_90) = (0usize, 0usize);
    let (mut min_yaw, mut max_yaw) = (f64::INFINITY, f64::NEG_INFINITY);
    // 60 s of idling, 12 avatars: 43,200 avatar-frames.
    for frame in 0..3600 {
        app.update();
        for &a in &avatars {
            let state = app.world().get::<IdleHeadState>(a).unwrap();
            let pose = state.sample().unwrap().pose.unwrap();
            let v = pose.as_slice();
            let (yaw, pitch) = written_deg(app.world().get::<Transform>(a).unwrap().rotation);
            assert!(
                !state.clamped(),
                "frame {frame}: avatar {a} clamped at {v:?}"
            );
            assert!(
                (yaw - v[0]).abs() < 1e-3 && (pitch - v[1]).abs() < 1e-3,
                "frame {frame}: written ({yaw}, {pitch}) but the image shows {v:?}"
            );
            frames += 1;
            beyond_90 += (v[0].abs() > 90.0) as usize;
            min_yaw = min_yaw.min(v[0]);
            max_yaw = max_yaw.max(v[0]);
        }
    }
    // The old +-90 default would have cut these frames.
    assert!(
        beyond_90 > 0,
        "no frame beyond 90 degrees of yaw in {frames} (range seen {min_yaw}..{max_yaw})"
    );
    eprintln!(
        "{frames} avatar-frames, {beyond_90} with |yaw| > 90 ({:.1} %), yaw {min_yaw:.1}..{max_yaw:.1}, none clamped",
        100.0 * beyond_90 as f64 / frames as f64
    );
}

#[test]
fn limits_narrower_than_the_range_clamp_and_say_so() {
    let (mut app, handle) = office_app();
    let mut motion = IdleHeadMotion::new(handle.clone(), 3);
    motion.yaw = GazeAxis::new("yaw_deg").with_limits(-20.0, 20.0);
    let a = app.world_mut().spawn(motion).id();
    let mut clamped = 0;
    for _ in 0..1800 {
        app.update();
        let state = app.world().get::<IdleHeadState>(a).unwrap();
        let v = state.sample().unwrap().pose.unwrap().as_slice().to_vec();
        let (yaw, _) = written_deg(app.world().get::<Transform>(a).unwrap().rotation);
        assert!(yaw.abs() <= 20.0 + 1e-3, "written yaw {yaw}");
        assert_eq!(state.clamped(), v[0].abs() > 20.0 + 1e-3, "pose {v:?}");
        clamped += state.clamped() as usize;
    }
    assert!(clamped > 0, "30 s of office idling never left +-20 degrees");
}

#[test]
fn a_look_at_straight_behind_is_reported_clamped() {
    let (mut app, handle) = office_app();
    let a = app
        .world_mut()
        .spawn((
            Transform::default(),
            IdleHeadMotion::new(handle.clone(), 11),
        ))
        .id();
    for _ in 0..10 {
        app.update();
    }
    let started = |app: &App| -> Vec<LookAtStarted> {
        app.world()
            .resource::<Messages<LookAtStarted>>()
            .iter_current_update_messages()
            .copied()
            .collect()
    };
    // In front, slightly left and up: within the range, not clamped.
    app.world_mut().write_message(LookAtRequest {
        entity: a,
        target: GazeTarget::Point(Vec3::new(-1.0, 0.3, -3.0)),
        hold_secs: 2.0,
    });
    app.update();
    let msgs = started(&app);
    assert_eq!(msgs.len(), 1);
    assert!(!msgs[0].clamped);
    // Straight behind (+Z; the head looks along -Z): beyond the yaw range of +-110.
    app.world_mut().write_message(LookAtRequest {
        entity: a,
        target: GazeTarget::Point(Vec3::new(-0.1, 0.0, 3.0)),
        hold_secs: 2.0,
    });
    app.update();
    let msgs = started(&app);
    assert_eq!(msgs.len(), 1, "{msgs:?}");
    assert!(msgs[0].clamped, "{msgs:?}");
    // The avatar turns as far as the roadmap goes: to the left edge of the range (the
    // target is slightly to the left, so the clamped yaw is +110).
    let assets = app.world().resource::<Assets<RoadmapAsset>>();
    let yaw = assets.get(&handle).unwrap().roadmap.pose(msgs[0].node)[0];
    assert!(yaw > 100.0, "looked at node {} (yaw {yaw})", msgs[0].node);
    // A pose beyond the range is flagged too.
    app.world_mut().write_message(LookAtRequest {
        entity: a,
        target: GazeTarget::Pose(vec![0.0, -80.0]),
        hold_secs: 1.0,
    });
    app.update();
    let msgs = started(&app);
    assert!(msgs.len() == 1 && msgs[0].clamped, "{msgs:?}");
}
