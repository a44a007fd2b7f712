//! `VisualRoadmapPlugins`: its members alone or disabled. Which systems an app runs is read
//! from Bevy's own record of each system's data access (what the scheduler orders them by):
//! an app without the idle member has no system that reads or writes the avatar components,
//! one without the robot member none that touches the robot components. Robots and avatars
//! then behave exactly as under the whole plugin.

use std::time::Duration;

use bevy::app::Plugins;
use bevy::ecs::component::ComponentId;
use bevy::ecs::system::System;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    IdleHeadMotion, IdleHeadMotionPlugin, IdleHeadState, PathFinished, PlanGoal, PlanRequest,
    RoadmapAsset, RoadmapAssetPlugin, RobotJoint, RobotPlayback, RobotPlaybackPlugin, RobotState,
    VisualObstacle, VisualRoadmapPlugin, VisualRoadmapPlugins, VisualRoadmapSettings,
};
use visual_roadmap::idle::BehaviourConfig;

mod common;

/// 1/64 s: frame times in binary fractions.
const FRAME: Duration = Duration::from_micros(15_625);

/// A finished headless app with `plugins` after `MinimalPlugins` and an `AssetPlugin`.
fn app<M>(plugins: impl Plugins<M>) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default()))
        .add_plugins(plugins)
        .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    app
}

/// How many systems of `app` (before its first update) read or write one of the components
/// `C`: each system's access as `System::initialize` reports it to the scheduler.
fn systems_touching(app: &mut App, components: &[fn(&mut World) -> ComponentId]) -> usize {
    let ids: Vec<ComponentId> = components.iter().map(|f| f(app.world_mut())).collect();
    app.world_mut()
        .resource_scope(|world, mut schedules: Mut<Schedules>| {
            let mut n = 0;
            for (_, schedule) in schedules.iter_mut() {
                let systems = &mut schedule.graph_mut().systems;
                let keys: Vec<_> = systems.iter().map(|(key, _, _)| key).collect();
                for key in keys {
                    let access = systems.get_mut(key).unwrap().initialize(world);
                    let access = access.combined_access();
                    if ids
                        .iter()
                        .any(|&c| access.has_read(c) || access.has_write(c))
                    {
                        n += 1;
                    }
                }
            }
            n
        })
}

fn idle_systems(app: &mut App) -> usize {
    systems_touching(
        app,
        &[
            |w| w.register_component::<IdleHeadMotion>(),
            |w| w.register_component::<IdleHeadState>(),
        ],
    )
}

fn robot_systems(app: &mut App) -> usize {
    systems_touching(
        app,
        &[
            |w| w.register_component::<RobotPlayback>(),
            |w| w.register_component::<RobotState>(),
            |w| w.register_component::<VisualObstacle>(),
        ],
    )
}

fn finished(app: &App) -> usize {
    app.world()
        .resource::<Messages<PathFinished>>()
        .iter_current_update_messages()
        .count()
}

/// A two-joint robot on the 5 x 5 joint grid sent from node 0 to node 24 (poses (0, 0) to
/// (80, 80) degrees); the frame it arrives at (`None`: not within 1000 frames) and its joints'
/// rotations then.
fn run_robot_to_the_far_corner(app: &mut App) -> (Option<usize>, Quat, Quat) {
    let asset =
        RoadmapAsset::new(common::joint_grid(5, 0.0, 20), &BehaviourConfig::default()).unwrap();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(asset);
    let j1 = app.world_mut().spawn(Transform::default()).id();
    let j2 = app.world_mut().spawn(Transform::default()).id();
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(
            handle,
            0,
            vec![RobotJoint::new(j1, Vec3::Z), RobotJoint::new(j2, Vec3::X)],
        ))
        .id();
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(24),
    });
    let mut arrived = None;
    for frame in 0..1000 {
        app.update();
        if finished(app) == 1 {
            arrived = Some(frame);
            break;
        }
    }
    let rotation = |e: Entity| app.world().get::<Transform>(e).unwrap().rotation;
    (arrived, rotation(j1), rotation(j2))
}

/// The rotation a revolute joint about `axis` gets at `deg` degrees.
fn at_deg(axis: Vec3, deg: f64) -> Quat {
    Quat::from_axis_angle(axis, deg.to_radians() as f32)
}

#[test]
fn a_robots_only_app_has_no_idle_systems_and_runs_a_robot_to_its_goal() {
    let mut whole = app(VisualRoadmapPlugin::default());
    let (whole_idle, whole_robot) = (idle_systems(&mut whole), robot_systems(&mut whole));
    assert!(
        whole_idle > 0 && whole_robot > 0,
        "{whole_idle} {whole_robot}"
    );
    let expected = run_robot_to_the_far_corner(&mut whole);
    assert!(
        expected.0.is_some(),
        "the whole plugin's robot did not arrive"
    );
    assert_eq!(expected.1, at_deg(Vec3::Z, 80.0));
    assert_eq!(expected.2, at_deg(Vec3::X, 80.0));

    // The group without the idle member: every other system is there.
    let mut disabled = app(VisualRoadmapPlugins
        .build()
        .disable::<IdleHeadMotionPlugin>());
    // The two members alone: the robot member's systems, as beside the idle member.
    let mut alone = app((RoadmapAssetPlugin::default(), RobotPlaybackPlugin));
    let members_robot = robot_systems(&mut app((
        RoadmapAssetPlugin::default(),
        RobotPlaybackPlugin,
        IdleHeadMotionPlugin,
    )));
    for (name, app, robot) in [
        ("disabled", &mut disabled, whole_robot),
        ("alone", &mut alone, members_robot),
    ] {
        assert_eq!(idle_systems(app), 0, "{name}");
        assert_eq!(robot_systems(app), robot, "{name}");
        assert!(
            !app.world()
                .contains_resource::<Messages<bevy_visual_roadmap::LookAtRequest>>()
        );
        // Same arrival frame, same joint rotations (bit for bit) as under the whole plugin.
        assert_eq!(run_robot_to_the_far_corner(app), expected, "{name}");
    }
}

#[test]
fn an_idle_only_app_has_no_robot_systems_and_moves_the_head_as_the_whole_plugin_does() {
    /// The head rotations of a seed-7 avatar on the labelled yaw/pitch grid over 300 frames.
    fn head_rotations(app: &mut App) -> Vec<Quat> {
        let asset = RoadmapAsset::new(
            common::yaw_pitch_grid(41, 21, 3.0, 0.0, true),
            &BehaviourConfig::default(),
        )
        .unwrap();
        let handle = app
            .world_mut()
            .resource_mut::<Assets<RoadmapAsset>>()
            .add(asset);
        let avatar = app
            .world_mut()
            .spawn((Transform::default(), IdleHeadMotion::new(handle, 7)))
            .id();
        (0..300)
            .map(|_| {
                app.update();
                app.world().get::<Transform>(avatar).unwrap().rotation
            })
            .collect()
    }

    let mut whole = app(VisualRoadmapPlugin::default());
    let whole_idle = idle_systems(&mut whole);
    let expected = head_rotations(&mut whole);
    // The head moves (the oracle is not a still head).
    let distinct = expected.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(distinct > 100, "{distinct} of 300 frames moved");

    let mut disabled = app(VisualRoadmapPlugins
        .build()
        .disable::<RobotPlaybackPlugin>());
    let mut alone = app((RoadmapAssetPlugin::default(), IdleHeadMotionPlugin));
    let members_idle = idle_systems(&mut app((
        RoadmapAssetPlugin::default(),
        RobotPlaybackPlugin,
        IdleHeadMotionPlugin,
    )));
    for (name, app, idle) in [
        ("disabled", &mut disabled, whole_idle),
        ("alone", &mut alone, members_idle),
    ] {
        assert_eq!(robot_systems(app), 0, "{name}");
        assert_eq!(idle_systems(app), idle, "{name}");
        assert!(!app.world().contains_resource::<Messages<PlanRequest>>());
        assert_eq!(head_rotations(app), expected, "{name}");
    }
}

/// The gizmo member picks its systems in `Plugin::finish`: added before the robot member it
/// still draws robot paths (and no gaze rays without the idle member).
#[cfg(feature = "gizmos")]
#[test]
fn the_gizmo_member_draws_what_the_other_members_provide_in_any_order() {
    use bevy_visual_roadmap::DebugGizmosPlugin;
    let mut with_gizmos = app((
        RoadmapAssetPlugin::default(),
        DebugGizmosPlugin,
        RobotPlaybackPlugin,
    ));
    let mut without = app((RoadmapAssetPlugin::default(), RobotPlaybackPlugin));
    assert_eq!(
        robot_systems(&mut with_gizmos),
        robot_systems(&mut without) + 1
    );
    assert_eq!(idle_systems(&mut with_gizmos), 0);
}

#[test]
fn members_configure_the_shared_settings_once_and_keep_a_users_own() {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default()))
        .insert_resource(VisualRoadmapSettings {
            enabled: false,
            ..default()
        })
        .add_plugins((
            RoadmapAssetPlugin::default(),
            RobotPlaybackPlugin,
            IdleHeadMotionPlugin,
        ))
        .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    assert!(!app.world().resource::<VisualRoadmapSettings>().enabled);
    // Frozen: the robot never leaves its start.
    let (arrived, r1, r2) = run_robot_to_the_far_corner(&mut app);
    assert_eq!(arrived, None);
    assert_eq!((r1, r2), (at_deg(Vec3::Z, 0.0), at_deg(Vec3::X, 0.0)));
}

#[test]
#[should_panic(expected = "RobotPlaybackPlugin needs RoadmapAssetPlugin")]
fn the_robot_member_without_the_asset_member_panics_naming_it() {
    let _ = app(RobotPlaybackPlugin);
}

#[test]
#[should_panic(expected = "IdleHeadMotionPlugin needs RoadmapAssetPlugin")]
fn the_idle_member_without_the_asset_member_panics_naming_it() {
    let _ = app(IdleHeadMotionPlugin);
}

#[test]
#[should_panic(expected = "RoadmapAssetPlugin needs bevy's AssetPlugin")]
fn the_asset_member_without_bevys_asset_plugin_panics_naming_it() {
    App::new().add_plugins((MinimalPlugins, RoadmapAssetPlugin::default()));
}

#[test]
#[should_panic(expected = "add either the group (or its members) or VisualRoadmapPlugin")]
fn the_plugin_after_the_group_panics() {
    let _ = app((VisualRoadmapPlugins, VisualRoadmapPlugin::default()));
}

#[test]
#[should_panic(expected = "VisualRoadmapPlugin was already added, and it adds every member")]
fn the_group_after_the_plugin_panics() {
    let _ = app((VisualRoadmapPlugin::default(), VisualRoadmapPlugins));
}

#[test]
#[should_panic(expected = "RoadmapAssetPlugin was already added; the group adds it itself")]
fn the_group_after_one_of_its_members_panics() {
    let _ = app((RoadmapAssetPlugin::default(), VisualRoadmapPlugins));
}

#[test]
#[should_panic(expected = "if you disabled RoadmapAssetPlugin in the group, enable it")]
fn the_group_without_its_asset_member_panics_naming_it() {
    let _ = app(VisualRoadmapPlugins.build().disable::<RoadmapAssetPlugin>());
}
