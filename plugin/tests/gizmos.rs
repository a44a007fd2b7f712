//! The robots' forward kinematics ([`TipChain`]) against Bevy's own transform propagation,
//! and (feature `gizmos`) what the debug gizmos draw: gaze rays and robot tip paths.

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    PathFinished, PlanGoal, PlanRequest, RoadmapAsset, RobotJoint, RobotPlayback, RobotState,
    TipChain, VisualRoadmapPlugin,
};
use visual_roadmap::idle::BehaviourConfig;
use visual_roadmap::roadmap::Roadmap;

mod common;

/// 1/64 s: joint values in binary fractions.
const FRAME: Duration = Duration::from_micros(15_625);

fn app(gizmos: bool) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        bevy::transform::TransformPlugin,
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    #[cfg(feature = "gizmos")]
    if gizmos {
        // What `DefaultPlugins` would bring: the gizmo API and the mesh assets its skinned
        // mesh bounds system reads.
        app.init_asset::<bevy::mesh::Mesh>()
            .init_asset::<bevy::mesh::skinning::SkinnedMeshInverseBindposes>()
            .add_plugins(bevy::gizmos::GizmoPlugin);
    }
    #[cfg(not(feature = "gizmos"))]
    let _ = gizmos;
    app.finish();
    app.cleanup();
    app
}

struct Arm {
    robot: Entity,
    tip: Entity,
}

/// A two-joint arm: a moved, turned base; joint 1 (about Z) above it; a fixed link; joint 2
/// (about X) on it; the tip 0.75 out along Z. Roadmap: the 3 x 3 joint grid.
fn spawn_arm(app: &mut App, r: Roadmap) -> Arm {
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(RoadmapAsset::new(r, &BehaviourConfig::default()).unwrap());
    let w = app.world_mut();
    let tip = w.spawn(Transform::from_xyz(0.0, 0.0, 0.75)).id();
    let j2 = w
        .spawn(Transform::from_xyz(0.0, 0.4, 0.0))
        .add_child(tip)
        .id();
    let link = w
        .spawn(Transform::from_xyz(0.0, 1.0, 0.0).with_scale(Vec3::splat(1.5)))
        .add_child(j2)
        .id();
    let j1 = w
        .spawn(Transform::from_xyz(0.0, 0.5, 0.0))
        .add_child(link)
        .id();
    let base = w
        .spawn(Transform::from_xyz(1.0, 0.0, -2.0).with_rotation(Quat::from_rotation_y(0.3)))
        .add_child(j1)
        .id();
    let mut playback = RobotPlayback::new(
        handle,
        0,
        vec![RobotJoint::new(j1, Vec3::Z), RobotJoint::new(j2, Vec3::X)],
    );
    playback.tip = Some(tip);
    playback.joint_speed_deg_per_s = 80.0;
    let robot = w.spawn(playback).id();
    assert!(w.get::<Children>(base).is_some());
    Arm { robot, tip }
}

fn chain(app: &App, arm: &Arm) -> TipChain {
    let w = app.world();
    let robot = w.get::<RobotPlayback>(arm.robot).unwrap();
    TipChain::new(robot, arm.tip, |e| {
        Some((
            *w.get::<Transform>(e)?,
            w.get::<ChildOf>(e).map(|c| c.parent()),
        ))
    })
    .unwrap()
}

fn tip_global(app: &App, arm: &Arm) -> Vec3 {
    app.world()
        .get::<GlobalTransform>(arm.tip)
        .unwrap()
        .translation()
}

fn finished(app: &App) -> bool {
    app.world()
        .resource::<Messages<PathFinished>>()
        .iter_current_update_messages()
        .count()
        > 0
}

#[test]
fn tip_positions_from_forward_kinematics_equal_the_propagated_global_transform() {
    let mut app = app(false);
    let arm = spawn_arm(&mut app, common::joint_grid(3, 0.0, 12));
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: arm.robot,
        goal: PlanGoal::Node(8),
    });
    app.update();
    // The planned path, and the tip's positions along it by forward kinematics, before the
    // robot moves on.
    let (path, planned) = {
        let w = app.world();
        let robot = w.get::<RobotPlayback>(arm.robot).unwrap();
        let state = w.get::<RobotState>(arm.robot).unwrap();
        let assets = w.resource::<Assets<RoadmapAsset>>();
        let r = &assets.get(&robot.roadmap).unwrap().roadmap;
        let points = chain(&app, &arm).planned_path(robot, state, r);
        (state.remaining_path().to_vec(), points)
    };
    assert_eq!(path.len(), 4, "{path:?}");
    assert_eq!(planned.len(), path.len() + 1);
    // Every frame: the tip at the current joint values is where propagation put it.
    let check_now = |app: &App| {
        let w = app.world();
        let robot = w.get::<RobotPlayback>(arm.robot).unwrap();
        let state = w.get::<RobotState>(arm.robot).unwrap();
        let fk = chain(app, &arm).tip_position(robot, state.kinds(), state.joints());
        let got = tip_global(app, &arm);
        assert!((fk - got).length() < 1e-5, "fk {fk} vs propagated {got}");
    };
    check_now(&app);
    // Let the robot reach each waypoint in turn (one-hop goals stop it exactly there) and
    // compare with the positions planned at the start.
    let mut reached = Vec::new();
    for (i, &node) in path.iter().enumerate() {
        app.world_mut().write_message(PlanRequest {
            entity: arm.robot,
            goal: PlanGoal::Node(node),
        });
        let mut done = false;
        for _ in 0..200 {
            app.update();
            check_now(&app);
            if finished(&app) {
                done = true;
                break;
            }
        }
        assert!(done, "waypoint {node} not reached");
        let got = tip_global(&app, &arm);
        assert!(
            (planned[i + 1] - got).length() < 1e-5,
            "waypoint {node}: planned {} vs reached {got}",
            planned[i + 1]
        );
        reached.push(got);
    }
    // The arm really moved: the waypoints' tips are distinct points.
    for pair in reached.windows(2) {
        assert!((pair[0] - pair[1]).length() > 0.1, "{reached:?}");
    }
}

/// Every gizmo vertex drawn this frame: line-list positions and colours, strip positions.
#[cfg(feature = "gizmos")]
fn drawn(app: &App) -> (Vec<Vec3>, Vec<LinearRgba>, Vec<Vec3>) {
    let assets = app.world().resource::<Assets<bevy::gizmos::GizmoAsset>>();
    let (mut list, mut colors, mut strip) = (Vec::new(), Vec::new(), Vec::new());
    for (_, asset) in assets.iter() {
        list.extend(&asset.buffer().list_positions);
        colors.extend(&asset.buffer().list_colors);
        strip.extend(&asset.buffer().strip_positions);
    }
    (list, colors, strip)
}

#[cfg(feature = "gizmos")]
#[test]
fn debug_gizmos_draw_gaze_rays_and_tip_paths_when_switched_on() {
    use bevy_visual_roadmap::{
        IdleHeadMotion, IdleHeadState, VisualRoadmapSettings, category_color,
    };
    let mut app = app(true);
    let arm = spawn_arm(&mut app, common::joint_grid(3, 0.0, 12));
    let office = app.world_mut().resource_mut::<Assets<RoadmapAsset>>().add(
        RoadmapAsset::new(
            common::yaw_pitch_grid(13, 7, 10.0, 0.0, true),
            &BehaviourConfig::default(),
        )
        .unwrap(),
    );
    let head = app
        .world_mut()
        .spawn(Transform::from_xyz(0.0, 1.6, 0.0))
        .id();
    let mut idle = IdleHeadMotion::new(office, 3);
    idle.head = Some(head);
    let avatar = app
        .world_mut()
        .spawn((Transform::from_xyz(2.0, 0.0, 0.0), idle))
        .add_child(head)
        .id();
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: arm.robot,
        goal: PlanGoal::Node(8),
    });
    for _ in 0..5 {
        app.update();
    }
    // Off by default: nothing drawn.
    let (list, _, strip) = drawn(&app);
    assert!(
        list.is_empty() && strip.is_empty(),
        "{} {}",
        list.len(),
        strip.len()
    );

    app.world_mut()
        .resource_mut::<VisualRoadmapSettings>()
        .debug_gizmos = true;
    app.update();
    let (list, colors, strip) = drawn(&app);
    let w = app.world();
    // The gaze ray: from the head along its -Z, 0.5 long, in the category's colour.
    let g = w.get::<GlobalTransform>(head).unwrap();
    let (start, end) = (g.translation(), g.translation() + g.forward() * 0.5);
    let category = w
        .get::<IdleHeadState>(avatar)
        .unwrap()
        .sample()
        .unwrap()
        .category;
    let at = (0..list.len() / 2)
        .find(|&k| list[2 * k].distance(start) < 1e-5 && list[2 * k + 1].distance(end) < 1e-5)
        .expect("gaze ray drawn");
    assert_eq!(colors[2 * at], category_color(category).to_linear());
    // The robot's planned tip path: a linestrip through the forward-kinematics positions.
    let robot = w.get::<RobotPlayback>(arm.robot).unwrap();
    let state = w.get::<RobotState>(arm.robot).unwrap();
    assert!(state.travelling());
    let assets = w.resource::<Assets<RoadmapAsset>>();
    let planned =
        chain(&app, &arm).planned_path(robot, state, &assets.get(&robot.roadmap).unwrap().roadmap);
    assert!(planned.len() >= 2);
    let found = strip
        .windows(planned.len())
        .any(|win| win.iter().zip(&planned).all(|(a, b)| a.distance(*b) < 1e-5));
    assert!(found, "planned {planned:?} not among the strips");
    assert_eq!(category_color(1), category_color(9));
    assert_ne!(category_color(0), category_color(1));
}
