//! Headless robot playback: a 5 x 5 grid roadmap (two joints, 20 degrees a hop) with one
//! camera view where node (x, y) covers a 2 x 2 pixel block; a `VisualObstacle` blocking the
//! goal makes the robot wait, moving it away lets the robot finish.

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest, RoadmapAsset, RobotPlayback,
    RobotState, VisualObstacle, VisualRoadmapPlugin, Waiting,
};
use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::NodeId;
use visual_roadmap::idle::BehaviourConfig;
use visual_roadmap::repr::pose::PoseParam;
use visual_roadmap::roadmap::{MaskSource, Roadmap};

mod common;

const N: u32 = 5;
const W: u32 = 20;

fn block(x: u32, y: u32) -> RleMask {
    RleMask::from_predicate(W, W, |i| {
        let (px, py) = (i as u32 % W, i as u32 / W);
        (4 * x + 1..4 * x + 3).contains(&px) && (4 * y + 1..4 * y + 3).contains(&py)
    })
}

fn grid_robot() -> Roadmap {
    let mut edges = Vec::new();
    let mut poses = Vec::new();
    for y in 0..N {
        for x in 0..N {
            poses.extend([20.0 * x as f64, 20.0 * y as f64]);
            let id = y * N + x;
            if x + 1 < N {
                edges.push((id, id + 1, 20.0));
            }
            if y + 1 < N {
                edges.push((id, id + N, 20.0));
            }
        }
    }
    let params = vec![
        PoseParam::from_name("q1_deg"),
        PoseParam::from_name("q2_deg"),
    ];
    let mut r = common::synthetic_roadmap("top", W, 4, params, &poses, &edges);
    let masks = NodeMasks::new(
        vec![(W, W)],
        (0..N * N).map(|u| vec![block(u % N, u / N)]).collect(),
    )
    .unwrap();
    r.set_masks(masks, vec![MaskSource::Exact], 0).unwrap();
    r
}

fn app_with_robot() -> (App, Entity, Entity) {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        16_667,
    )));
    app.finish();
    app.cleanup();
    let asset = RoadmapAsset::new(grid_robot(), &BehaviourConfig::default()).unwrap();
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
            vec![(j1, Vec3::Z), (j2, Vec3::X)],
        ))
        .id();
    (app, robot, j1)
}

#[test]
fn an_obstacle_moving_onto_the_path_makes_the_robot_replan_around_it() {
    let (mut app, robot, _) = app_with_robot();
    app.update();
    // Along the top row, 0 -> 4.
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(4),
    });
    for _ in 0..5 {
        app.update();
    }
    assert_eq!(
        app.world()
            .get::<RobotState>(robot)
            .unwrap()
            .planner()
            .path(),
        &[1, 2, 3, 4]
    );
    app.world_mut().spawn(VisualObstacle {
        views: vec![block(3, 0)],
    });
    let (mut replanned, mut visited, mut done) = (0, Vec::new(), false);
    for _ in 0..600 {
        app.update();
        replanned += count::<bevy_visual_roadmap::Replanned>(&app);
        visited.push(app.world().get::<RobotState>(robot).unwrap().node());
        if count::<PathFinished>(&app) == 1 {
            done = true;
            break;
        }
    }
    assert!(done && replanned == 1, "done {done}, replanned {replanned}");
    assert!(!visited.contains(&3), "{visited:?}");
    assert_eq!(app.world().get::<RobotState>(robot).unwrap().node(), 4);
}

fn count<M: Message>(app: &App) -> usize {
    app.world()
        .resource::<Messages<M>>()
        .iter_current_update_messages()
        .count()
}

#[test]
fn robot_waits_while_the_goal_is_blocked_then_reaches_it_smoothly() {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        16_667,
    )));
    app.finish();
    app.cleanup();
    let asset = RoadmapAsset::new(grid_robot(), &BehaviourConfig::default()).unwrap();
    assert!(asset.idle.is_none());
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
            vec![(j1, Vec3::Z), (j2, Vec3::X)],
        ))
        .id();
    let goal: NodeId = N * N - 1;
    let obstacle = app
        .world_mut()
        .spawn(VisualObstacle {
            views: vec![block(N - 1, N - 1)],
        })
        .id();
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Image("00024.png".into()),
    });
    let (mut started, mut waiting) = (0, 0);
    for _ in 0..120 {
        app.update();
        started += count::<PathStarted>(&app);
        waiting += count::<Waiting>(&app);
        assert_eq!(
            count::<PathFinished>(&app),
            0,
            "must not finish while the goal is blocked"
        );
    }
    assert_eq!((started, waiting), (1, 1));
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!(
        (state.node(), state.goal(), state.joints()),
        (0, goal, &[0.0, 0.0][..])
    );
    // The obstacle moves to the far corner (node 20): the goal frees.
    app.world_mut()
        .get_mut::<VisualObstacle>(obstacle)
        .unwrap()
        .views = vec![block(0, N - 1)];
    let rot = |app: &App, e| app.world().get::<Transform>(e).unwrap().rotation;
    let (mut prev1, mut prev2) = (rot(&app, j1), rot(&app, j2));
    let mut finished_at = None;
    let mut visited = Vec::new();
    for frame in 0..600 {
        app.update();
        let (r1, r2) = (rot(&app, j1), rot(&app, j2));
        // 90 deg/s for the joint that moves most: at most 1.5 degrees a frame.
        assert!(
            prev1.angle_between(r1) <= 1.5f32.to_radians() + 1e-4,
            "frame {frame}"
        );
        assert!(
            prev2.angle_between(r2) <= 1.5f32.to_radians() + 1e-4,
            "frame {frame}"
        );
        (prev1, prev2) = (r1, r2);
        visited.push(app.world().get::<RobotState>(robot).unwrap().node());
        assert_eq!(count::<PathBlocked>(&app), 0);
        if count::<PathFinished>(&app) == 1 {
            finished_at = Some(frame);
            break;
        }
    }
    // 8 hops of 20 degrees at 90 deg/s: 1.78 s, about 107 frames.
    let frame = finished_at.expect("the robot should reach the goal once it frees");
    assert!((100..=115).contains(&frame), "finished at frame {frame}");
    assert!(
        !visited.contains(&(N * (N - 1))),
        "passed through the obstacle's node"
    );
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!((state.node(), state.joints()), (goal, &[80.0, 80.0][..]));
    assert!(!state.travelling());
    assert!(rot(&app, j1).abs_diff_eq(Quat::from_rotation_z(80f32.to_radians()), 1e-6));
    assert!(rot(&app, j2).abs_diff_eq(Quat::from_rotation_x(80f32.to_radians()), 1e-6));
    // Bad goals are reported, not a panic.
    for bad in [
        PlanGoal::Image("nope.png".into()),
        PlanGoal::Node(99),
        PlanGoal::Pose(vec![1.0]),
    ] {
        app.world_mut().write_message(PlanRequest {
            entity: robot,
            goal: bad,
        });
        app.update();
        assert_eq!(count::<PathBlocked>(&app), 1);
    }
    // A pose goal goes to the nearest node: (1, 39) degrees -> node (0, 2) = 10.
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Pose(vec![1.0, 39.0]),
    });
    let mut done = false;
    for _ in 0..600 {
        app.update();
        if count::<PathFinished>(&app) == 1 {
            done = true;
            break;
        }
    }
    assert!(done);
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!((state.node(), state.joints()), (10, &[0.0, 40.0][..]));
}
