//! Headless robot playback: a 5 x 5 grid roadmap (two joints, 20 degrees a hop) with one
//! camera view where node (x, y) covers a 2 x 2 pixel block; a `VisualObstacle` blocking the
//! goal makes the robot wait, moving it away lets the robot finish.

use std::time::Duration;

use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest, RoadmapAsset, RobotJoint,
    RobotLocalPlanner, RobotPlayback, RobotState, VisualObstacle, Waiting,
};
use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::NodeId;
use visual_roadmap::idle::BehaviourConfig;
use visual_roadmap::imageset::pose::PoseParam;
use visual_roadmap::roadmap::{MaskSource, Roadmap};

mod common;

const N: u32 = 5;
const W: u32 = 20;

fn block(x: u32, y: u32) -> RleMask {
    common::grid_block(W, x, y)
}

fn grid_robot() -> Roadmap {
    grid(N, 0.0)
}

fn grid(n: u32, offset: f64) -> Roadmap {
    common::joint_grid(n, offset, W)
}

fn app_with_robot() -> (App, Entity, Entity) {
    let mut app = common::headless_app(None, Duration::from_micros(16_667));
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
            vec![RobotJoint::new(j1, Vec3::Z), RobotJoint::new(j2, Vec3::X)],
        ))
        .id();
    (app, robot, j1)
}

#[test]
fn an_obstacle_moving_onto_the_path_makes_the_robot_replan_around_it() {
    let (mut app, robot, _) = app_with_robot();
    // Nodes only: on this 4-neighbour grid LTS falls back to N(u) ∪ N(v), which would also
    // close every edge into the goal next to the obstacle (LTS is tested on its own below).
    app.world_mut()
        .get_mut::<RobotPlayback>(robot)
        .unwrap()
        .local_planner = RobotLocalPlanner::None;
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
    let mut app = common::headless_app(None, Duration::from_micros(16_667));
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
            vec![RobotJoint::new(j1, Vec3::Z), RobotJoint::new(j2, Vec3::X)],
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

/// Whether LTS rejects edge (u, v) against `obstacle`: the support is the common neighbours
/// (or, when there are none, the union of both neighbourhoods) plus u and v; with
/// `restricted`, only the neighbours w with d(u, w) + d(w, v) <= 2 d(u, v) in joint space
/// (theta-G: the L1 sum of the joint differences) stay, as the core builds LTS for a
/// roadmap with poses; without it, the thesis's support.
fn lts_rejects(r: &Roadmap, obstacle: &RleMask, u: NodeId, v: NodeId, restricted: bool) -> bool {
    let g = r.graph();
    let poses = r.poses().unwrap();
    let d = |a: NodeId, b: NodeId| {
        (0..2)
            .map(|j| (poses[2 * a as usize + j] - poses[2 * b as usize + j]).abs())
            .sum::<f64>()
    };
    let nu: Vec<NodeId> = g.neighbor_ids(u).to_vec();
    let nv: Vec<NodeId> = g.neighbor_ids(v).to_vec();
    let common: Vec<NodeId> = nu
        .iter()
        .copied()
        .filter(|x| nv.contains(x) && *x != u && *x != v)
        .collect();
    let mut support: Vec<NodeId> = if common.is_empty() {
        nu.iter().chain(&nv).copied().collect()
    } else {
        common
    };
    if restricted {
        support.retain(|&w| d(u, w) + d(w, v) <= 2.0 * d(u, v));
    }
    support.extend([u, v]);
    let masks = r.masks().unwrap();
    support.iter().any(|&q| {
        let m = masks.get(q, 0);
        (0..W * W).any(|i| m.get(i % W, i / W) && obstacle.get(i % W, i / W))
    })
}

/// Hop counts of a plain Dijkstra from `s` over the free nodes and the allowed edges
/// (every edge weighs 20 here).
fn dijkstra(r: &Roadmap, s: NodeId, allowed: &dyn Fn(NodeId, NodeId) -> bool) -> Vec<f64> {
    let n = r.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[s as usize] = 0.0;
    for _ in 0..n {
        let Some(u) = (0..n)
            .filter(|&u| !done[u] && dist[u].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        else {
            break;
        };
        done[u] = true;
        for &v in r.graph().neighbor_ids(u as NodeId) {
            let w = r.graph().edge_weight(u as NodeId, v).unwrap() as f64;
            if allowed(u as NodeId, v) && dist[u] + w < dist[v as usize] {
                dist[v as usize] = dist[u] + w;
            }
        }
    }
    dist
}

/// Runs a robot from `start` to `goal` with one obstacle; the edges it travelled.
fn travel(
    local: RobotLocalPlanner,
    obstacle: &RleMask,
    start: NodeId,
    goal: NodeId,
) -> Vec<(NodeId, NodeId)> {
    let (mut app, robot, _) = app_with_robot();
    {
        let mut playback = app.world_mut().get_mut::<RobotPlayback>(robot).unwrap();
        playback.local_planner = local;
        playback.start = start;
        playback.joint_speed_deg_per_s = 600.0;
    }
    app.world_mut().spawn(VisualObstacle {
        views: vec![obstacle.clone()],
    });
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(goal),
    });
    let mut nodes = vec![start];
    for _ in 0..600 {
        app.update();
        let node = app.world().get::<RobotState>(robot).unwrap().node();
        if *nodes.last().unwrap() != node {
            nodes.push(node);
        }
        if count::<PathFinished>(&app) == 1 {
            return nodes.windows(2).map(|w| (w[0], w[1])).collect();
        }
        assert_eq!(count::<PathBlocked>(&app), 0);
    }
    panic!("the robot did not arrive ({nodes:?})");
}

#[test]
fn robots_check_edges_with_lts_on_joint_space_supports() {
    let r = grid_robot();
    // The obstacle covers the centre node (2, 2) only: every other node stays free. On this
    // 4-neighbour grid no edge has a common neighbour, so the thesis's LTS falls back to
    // N(u) ∪ N(v), which holds the centre for every edge next to it, and closes the ring
    // round it; the block moving between two neighbouring cells never meets the centre, and
    // the joint-space support (the neighbours within each edge's ellipse) keeps those edges.
    let obstacle = block(2, 2);
    let blocked = |u: NodeId| {
        let m = r.masks().unwrap().get(u, 0);
        (0..W * W).any(|i| m.get(i % W, i / W) && obstacle.get(i % W, i / W))
    };
    assert_eq!((0..N * N).filter(|&u| blocked(u)).collect::<Vec<_>>(), [12]);
    let (start, goal) = (10, 14);
    let nodes_only = |u: NodeId, v: NodeId| !blocked(u) && !blocked(v);
    let thesis =
        |u: NodeId, v: NodeId| nodes_only(u, v) && !lts_rejects(&r, &obstacle, u, v, false);
    let joint = |u: NodeId, v: NodeId| nodes_only(u, v) && !lts_rejects(&r, &obstacle, u, v, true);
    let hops =
        |allowed: &dyn Fn(NodeId, NodeId) -> bool| dijkstra(&r, start, allowed)[goal as usize];
    // Around the centre: 6 hops with node checks, 8 with the thesis's support, 6 with the
    // joint-space one.
    assert_eq!(
        (hops(&nodes_only), hops(&thesis), hops(&joint)),
        (120.0, 160.0, 120.0)
    );

    let path = travel(RobotLocalPlanner::Lts, &obstacle, start, goal);
    assert_eq!(path.len() as f64 * 20.0, hops(&joint), "{path:?}");
    for &(u, v) in &path {
        assert!(
            joint(u, v),
            "edge {u}-{v} crosses the obstacle's swept area: {path:?}"
        );
    }
    assert!(path.iter().any(|&(u, v)| !thesis(u, v)), "{path:?}");
    // A support that holds the obstacle rejects the edge: the centre's own edges.
    for v in [7, 11, 13, 17] {
        assert!(lts_rejects(&r, &obstacle, 12, v, true));
    }
    // Without the local planner the robot takes the same 6 hops (both endpoints free).
    let path = travel(RobotLocalPlanner::None, &obstacle, start, goal);
    assert_eq!(path.len() as f64 * 20.0, hops(&nodes_only), "{path:?}");
}

/// A mobile base on a line: 5 nodes, columns `x` (linear, metres: 0, 0.5, .., 2) and
/// `heading_deg` (150, 170, -170, -150, -130: crossing +-180), a chain of edges.
fn mobile_base() -> Roadmap {
    let poses: Vec<f64> = (0..5)
        .flat_map(|i| {
            let h = 150.0 + 20.0 * i as f64;
            [0.5 * i as f64, if h > 180.0 { h - 360.0 } else { h }]
        })
        .collect();
    let edges: Vec<(NodeId, NodeId, f32)> = (0..4).map(|i| (i, i + 1, 1.0)).collect();
    let params = vec![
        PoseParam::from_name("x"),
        PoseParam::from_name("heading_deg"),
    ];
    let mut r = common::synthetic_roadmap("top", W, 2, params, &poses, &edges);
    let masks = NodeMasks::new(vec![(W, W)], (0..5).map(|u| vec![block(u, 0)]).collect()).unwrap();
    r.set_masks(masks, vec![MaskSource::Exact], 0).unwrap();
    r
}

#[test]
fn linear_columns_translate_linearly_and_angles_wrap() {
    let mut app = common::headless_app(None, Duration::from_micros(15_625));
    let asset = RoadmapAsset::new(mobile_base(), &BehaviourConfig::default()).unwrap();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(asset);
    let origin = Vec3::new(0.0, 0.25, 1.0);
    let base = app.world_mut().spawn(Transform::default()).id();
    let turret = app
        .world_mut()
        .spawn(Transform::from_xyz(0.0, 1.0, 0.0))
        .id();
    // The base's kind is inferred (linear column -> prismatic), the turret's explicit.
    let mut joints = vec![
        RobotJoint::new(base, Vec3::X),
        RobotJoint::revolute(turret, Vec3::Y),
    ];
    joints[0].origin = origin;
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(handle, 0, joints))
        .id();
    app.update();
    let tf = |app: &App, e| *app.world().get::<Transform>(e).unwrap();
    assert_eq!(tf(&app, base).translation, origin);
    assert!(
        tf(&app, turret)
            .rotation
            .abs_diff_eq(Quat::from_rotation_y(150f32.to_radians()), 1e-6)
    );
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(4),
    });
    let (mut prev_x, mut prev_h) = (0.0f64, 150.0f64);
    let mut finished_at = None;
    for frame in 0..400 {
        app.update();
        let state = app.world().get::<RobotState>(robot).unwrap();
        let (x, h) = (state.joints()[0], state.joints()[1]);
        // x moves forward linearly at 1 m/s at most (1/64 m a frame), no wrap.
        assert!(
            (0.0..=1.0 / 64.0 + 1e-12).contains(&(x - prev_x)),
            "frame {frame}: x {prev_x} -> {x}"
        );
        // The heading goes the short way through 180 at most 90 deg/s.
        let dh = (h - prev_h + 180.0).rem_euclid(360.0) - 180.0;
        assert!(
            (0.0..=90.0 / 64.0 + 1e-9).contains(&dh),
            "frame {frame}: heading {prev_h} -> {h}"
        );
        (prev_x, prev_h) = (x, h);
        // The transforms follow the joint values: translation along the axis from the
        // origin, the turret's translation untouched.
        let b = tf(&app, base);
        assert!((b.translation - (origin + Vec3::X * x as f32)).length() < 1e-6);
        assert_eq!(b.rotation, Quat::IDENTITY);
        let t = tf(&app, turret);
        assert_eq!(t.translation, Vec3::new(0.0, 1.0, 0.0));
        assert!(
            t.rotation
                .abs_diff_eq(Quat::from_rotation_y((h as f32).to_radians()), 1e-5)
        );
        if count::<PathFinished>(&app) == 1 {
            finished_at = Some(frame);
            break;
        }
    }
    // Each hop: 0.5 m at 1 m/s (0.5 s) outlasts 20 degrees at 90 deg/s (0.22 s): 4 hops =
    // 2 s = 128 frames of 1/64 s (the arrival is seen one step later).
    let frame = finished_at.expect("the base should arrive");
    assert!((127..=129).contains(&frame), "finished at frame {frame}");
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!(state.joints(), &[2.0, -130.0][..]);
    assert_eq!(tf(&app, base).translation, origin + Vec3::X * 2.0);
}

/// Frames until `PathFinished` (bounded), checking every frame that no joint moves more than
/// the joint speed allows (90 deg/s at 60 Hz: 1.5 degrees); `on_frame` sees each frame.
fn run_smoothly(app: &mut App, robot: Entity, mut on_frame: impl FnMut(&mut App, usize)) -> usize {
    let joints = |app: &App| {
        app.world()
            .get::<RobotState>(robot)
            .unwrap()
            .joints()
            .to_vec()
    };
    let mut prev = joints(app);
    for frame in 0..1000 {
        on_frame(app, frame);
        app.update();
        let now = joints(app);
        if now.len() == prev.len() {
            for (a, b) in prev.iter().zip(&now) {
                assert!(
                    (a - b).abs() <= 1.5001,
                    "frame {frame}: jump {prev:?} -> {now:?}"
                );
            }
        }
        prev = now;
        if count::<PathFinished>(app) == 1 {
            return frame;
        }
    }
    panic!("the robot did not finish");
}

fn replace_roadmap(app: &mut App, robot: Entity, r: Roadmap) {
    let handle = app
        .world()
        .get::<RobotPlayback>(robot)
        .unwrap()
        .roadmap
        .clone();
    let asset = RoadmapAsset::new(r, &BehaviourConfig::default()).unwrap();
    app.world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .insert(&handle, asset)
        .unwrap();
}

#[test]
fn hot_reload_rebuilds_the_robot_planner_without_a_jump() {
    let (mut app, robot, _) = app_with_robot();
    // An obstacle on node (2, 0) stays through the reloads.
    app.world_mut().spawn(VisualObstacle {
        views: vec![block(2, 0)],
    });
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(24),
    });
    let mut replanned = 0;
    let mut visited = Vec::new();
    run_smoothly(&mut app, robot, |app, frame| {
        if frame == 30 {
            // A re-bake with every pose 5 degrees off, mid-edge.
            replace_roadmap(app, robot, grid(N, 5.0));
        }
        replanned += count::<bevy_visual_roadmap::Replanned>(app);
        if let Some(s) = app.world().get::<RobotState>(robot) {
            visited.push(s.node());
        }
    });
    replanned += count::<bevy_visual_roadmap::Replanned>(&app);
    assert_eq!(replanned, 1, "one re-request at the reload");
    assert!(!visited.contains(&2), "the obstacle was kept: {visited:?}");
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!((state.node(), state.joints()), (24, &[85.0, 85.0][..]));

    // Travelling to node 20 when a 3 x 3 re-bake arrives: the goal is gone -> PathBlocked,
    // the robot glides to the nearest node of the new grid and stops there.
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(20),
    });
    for _ in 0..20 {
        app.update();
    }
    let before = app
        .world()
        .get::<RobotState>(robot)
        .unwrap()
        .joints()
        .to_vec();
    replace_roadmap(&mut app, robot, grid(3, 0.0));
    app.update();
    assert_eq!(count::<PathBlocked>(&app), 1);
    let reason = app
        .world()
        .resource::<Messages<PathBlocked>>()
        .iter_current_update_messages()
        .next()
        .unwrap()
        .reason
        .clone();
    assert!(
        reason.contains("reloaded") && reason.contains("20"),
        "{reason}"
    );
    for _ in 0..200 {
        let prev = app
            .world()
            .get::<RobotState>(robot)
            .unwrap()
            .joints()
            .to_vec();
        app.update();
        let now = app
            .world()
            .get::<RobotState>(robot)
            .unwrap()
            .joints()
            .to_vec();
        assert!(prev.iter().zip(&now).all(|(a, b)| (a - b).abs() <= 1.5001));
    }
    let state = app.world().get::<RobotState>(robot).unwrap();
    // Nearest node of the 3 x 3 grid (poses 0, 20, 40) to where it was.
    let nearest = |v: f64| (v / 20.0).round().clamp(0.0, 2.0);
    let node = (nearest(before[1]) * 3.0 + nearest(before[0])) as NodeId;
    assert!(!state.travelling());
    assert_eq!(state.node(), node, "from {before:?}");
    assert_eq!(
        state.joints(),
        &[20.0 * (node % 3) as f64, 20.0 * (node / 3) as f64][..]
    );
}

#[test]
fn a_real_reload_through_the_asset_server_reaches_the_robot() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.roadmap.ron");
    grid_robot().save(&path).unwrap();
    let mut app = common::headless_app(Some(dir.path()), Duration::from_micros(16_667));
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("robot.roadmap.ron");
    let j1 = app.world_mut().spawn(Transform::default()).id();
    let j2 = app.world_mut().spawn(Transform::default()).id();
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(
            handle.clone(),
            0,
            vec![RobotJoint::new(j1, Vec3::Z), RobotJoint::new(j2, Vec3::X)],
        ))
        .id();
    for _ in 0..2000 {
        app.update();
        if app.world().get::<RobotState>(robot).is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(app.world().get::<RobotState>(robot).is_some(), "not loaded");
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(24),
    });
    for _ in 0..30 {
        app.update();
    }
    // Re-bake on disk (poses 5 degrees off), then reload by path.
    grid(N, 5.0).save(&path).unwrap();
    app.world()
        .resource::<AssetServer>()
        .reload("robot.roadmap.ron");
    let mut replanned = 0;
    for _ in 0..2000 {
        app.update();
        replanned += count::<bevy_visual_roadmap::Replanned>(&app);
        if replanned > 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(replanned, 1, "the reload should reach the robot");
    let pose0 = app
        .world()
        .resource::<Assets<RoadmapAsset>>()
        .get(&handle)
        .unwrap()
        .roadmap
        .pose(0)
        .to_vec();
    assert_eq!(pose0, [5.0, 5.0]);
    run_smoothly(&mut app, robot, |_, _| {});
    let state = app.world().get::<RobotState>(robot).unwrap();
    assert_eq!((state.node(), state.joints()), (24, &[85.0, 85.0][..]));
}

/// A turntable: nodes at base yaw 160 and -160 degrees, one edge, the base limited to
/// -165..165 (`wraps` false) or wrapping; each node its own pixel block.
fn turntable(wraps: bool) -> Roadmap {
    let mut p = PoseParam::from_name("base_deg");
    p.wraps = wraps;
    p.limits = (!wraps).then_some([-165.0, 165.0]);
    let mut r = common::synthetic_roadmap("top", W, 1, vec![p], &[160.0, -160.0], &[(0, 1, 1.0)]);
    let masks = NodeMasks::new(vec![(W, W)], (0..2).map(|u| vec![block(u, 0)]).collect()).unwrap();
    r.set_masks(masks, vec![MaskSource::Exact], 0).unwrap();
    r
}

/// The base's value at every frame of the move from node 0 (160) to node 1 (-160).
fn turntable_run(wraps: bool) -> Vec<f64> {
    let mut app = common::headless_app(None, Duration::from_micros(15_625));
    let asset = RoadmapAsset::new(turntable(wraps), &BehaviourConfig::default()).unwrap();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(asset);
    let base = app.world_mut().spawn(Transform::default()).id();
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(
            handle,
            0,
            vec![RobotJoint::revolute(base, Vec3::Y)],
        ))
        .id();
    app.update();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::Node(1),
    });
    let mut values = vec![app.world().get::<RobotState>(robot).unwrap().joints()[0]];
    for _ in 0..1000 {
        app.update();
        let v = app.world().get::<RobotState>(robot).unwrap().joints()[0];
        values.push(v);
        // The written rotation follows the value.
        let t = *app.world().get::<Transform>(base).unwrap();
        assert!(
            t.rotation
                .abs_diff_eq(Quat::from_rotation_y((v as f32).to_radians()), 1e-5)
        );
        if count::<PathFinished>(&app) == 1 {
            return values;
        }
    }
    panic!("the turntable did not arrive");
}

#[test]
fn a_limited_joint_moves_through_zero_not_through_its_limit() {
    let v = turntable_run(false);
    assert_eq!((v[0], *v.last().unwrap()), (160.0, -160.0));
    // Every frame inside the range, moving down at <= 90 deg/s (1.40625 degrees a frame).
    for w in v.windows(2) {
        assert!((-160.0..=160.0).contains(&w[1]), "frame at {}", w[1]);
        let d = w[1] - w[0];
        assert!(
            (-90.0 / 64.0 - 1e-9..=0.0).contains(&d),
            "{} -> {}",
            w[0],
            w[1]
        );
    }
    assert!(v.iter().any(|x| x.abs() < 1.5), "never near 0: {v:?}");
    // 320 degrees at 90 deg/s: 3.56 s, 228 frames of 1/64 s.
    assert!((227..=231).contains(&v.len()), "{} frames", v.len());
}

#[test]
fn a_wrapping_joint_still_takes_the_short_way_through_180() {
    let v = turntable_run(true);
    assert_eq!((v[0], *v.last().unwrap()), (160.0, -160.0));
    for w in v.windows(2) {
        assert!(w[1].abs() >= 160.0 && w[1] < 180.0, "frame at {}", w[1]);
    }
    // 40 degrees at 90 deg/s: 0.44 s, about 29 frames.
    assert!((28..=32).contains(&v.len()), "{} frames", v.len());
}
