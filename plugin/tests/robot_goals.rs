//! The office's arm, headless: the bundled arm3 roadmap, a static box and a cart that slides
//! back and forth across the workspace as in `virtual_office` (masks rasterised by the top
//! camera's model: 64 px over [-1, 1]^2, 4 x 4 sub-samples, any sub-sample inside sets a pixel,
//! grown by the core's obstacle margin). The arm must reach goals, wait when it must and go
//! on: at least 3 goals in 60 simulated seconds.

use std::path::Path;
use std::time::Duration;

use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap;
use bevy_visual_roadmap::{
    PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest, Replanned, RoadmapAsset,
    RobotJoint, RobotPlayback, RobotState, VisualObstacle, Waiting,
};
use visual_roadmap::collision::RleMask;
use visual_roadmap::collision::scene::grow_obstacle;
use visual_roadmap::idle::BehaviourConfig;
use visual_roadmap::roadmap::Roadmap;

mod common;

/// A box `(cx, cy, hx, hy, angle_deg)` in workspace units, as the top camera sees it.
fn box_mask(b: (f64, f64, f64, f64, f64)) -> RleMask {
    let (cx, cy, hx, hy, a) = b;
    let (s, c) = a.to_radians().sin_cos();
    let size = 64u32;
    let bits: Vec<bool> = (0..size * size)
        .map(|i| {
            let (px, py) = ((i % size) as f64, (i / size) as f64);
            (0..16).any(|k| {
                let (sx, sy) = ((k % 4) as f64 + 0.5, (k / 4) as f64 + 0.5);
                let x = (px + sx / 4.0) / 32.0 - 1.0;
                let y = 1.0 - (py + sy / 4.0) / 32.0;
                let (dx, dy) = (x - cx, y - cy);
                let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
                u.abs() <= hx && v.abs() <= hy
            })
        })
        .collect();
    grow_obstacle(&RleMask::from_bits(size, size, &bits))
}

/// The cart's workspace y at time `t` (the office's track and period).
fn cart_y(t: f64) -> f64 {
    let phase = (t / 18.0).fract();
    let s = 0.5 - 0.5 * (phase * std::f64::consts::TAU).cos();
    -0.75 + 1.5 * s
}

#[test]
fn the_office_arm_reaches_goals_around_the_moving_cart() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let roadmap = Roadmap::load(root.join("robots/arm3.roadmap.ron")).unwrap();
    let mut app = common::headless_app(None, Duration::from_micros(16_667));
    let asset = RoadmapAsset::new(roadmap.clone(), &BehaviourConfig::default()).unwrap();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(asset);
    let joints: Vec<RobotJoint> = (0..3)
        .map(|_| RobotJoint::revolute(app.world_mut().spawn(Transform::default()).id(), Vec3::Y))
        .collect();
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(handle, 0, joints))
        .id();
    app.world_mut().spawn(VisualObstacle {
        views: vec![box_mask((0.55, 0.45, 0.12, 0.08, 20.0))],
    });
    let cart = app
        .world_mut()
        .spawn(VisualObstacle {
            views: vec![box_mask((-0.6, cart_y(0.0), 0.11, 0.09, 0.0))],
        })
        .id();
    app.update();
    let mut picker = bevy_visual_roadmap::GoalPicker::new(7);
    let (mut finished, mut replans, mut waits, mut blocked) = (0, 0, 0, 0);
    let mut want_goal = true;
    let mut next_in: Option<f64> = None;
    let dt = 1.0 / 60.0;
    let mut log = Vec::new();
    let (mut last_node, mut last_free_of_node) = (None, None);
    for frame in 0..3600 {
        let t = frame as f64 * dt;
        let views = vec![box_mask((-0.6, cart_y(t), 0.11, 0.09, 0.0))];
        let mut ob = app.world_mut().get_mut::<VisualObstacle>(cart).unwrap();
        if ob.views != views {
            ob.views = views;
        }
        if let Some(n) = next_in.as_mut() {
            *n -= dt;
            if *n <= 0.0 {
                next_in = None;
                want_goal = true;
            }
        }
        if want_goal {
            let state = app.world().get::<RobotState>(robot).unwrap();
            if let Some(goal) = picker.pick(state, &roadmap) {
                want_goal = false;
                app.world_mut().write_message(PlanRequest {
                    entity: robot,
                    goal: PlanGoal::Node(goal),
                });
            }
        }
        app.update();
        let w = app.world_mut();
        for m in w.resource_mut::<Messages<PathStarted>>().drain() {
            log.push(format!("{t:.2} started {}", m.goal));
        }
        for m in w.resource_mut::<Messages<PathFinished>>().drain() {
            finished += 1;
            log.push(format!("{t:.2} finished {}", m.goal));
            next_in = Some(1.5);
        }
        for m in w.resource_mut::<Messages<PathBlocked>>().drain() {
            blocked += 1;
            log.push(format!("{t:.2} blocked {}", m.reason));
            next_in = Some(3.0);
        }
        for _ in w.resource_mut::<Messages<Replanned>>().drain() {
            replans += 1;
        }
        for _ in w.resource_mut::<Messages<Waiting>>().drain() {
            waits += 1;
            log.push(format!("{t:.2} waiting"));
        }
        // Never steps onto a node the obstacles cover: a node it moved to was free when it
        // got there (an obstacle may come onto the robot later; it then leaves).
        let state = app.world().get::<RobotState>(robot).unwrap();
        let node = state.node();
        if Some(node) != last_node {
            assert!(
                state.planner().free().is_free(node) || last_free_of_node == Some((node, true)),
                "{t:.2}: moved onto blocked node {node}"
            );
        }
        last_node = Some(node);
        last_free_of_node = Some((node, state.planner().free().is_free(node)));
    }
    eprintln!("{}", log.join("\n"));
    eprintln!("finished {finished}, replans {replans}, waits {waits}, blocked {blocked}");
    assert!(finished >= 3, "{finished} goals in 60 s");
    // The way ahead is kept while the cart's moves do not touch it: a replan per change would
    // be one every few frames.
    assert!(replans < 60, "{replans} replans");
}

#[test]
fn a_nearest_free_goal_request_goes_to_the_nearest_free_node_of_a_covered_goal() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let roadmap = Roadmap::load(root.join("robots/arm3.roadmap.ron")).unwrap();
    let mut app = common::headless_app(None, Duration::from_micros(16_667));
    let asset = RoadmapAsset::new(roadmap.clone(), &BehaviourConfig::default()).unwrap();
    let handle = app
        .world_mut()
        .resource_mut::<Assets<RoadmapAsset>>()
        .add(asset);
    let robot = app
        .world_mut()
        .spawn(RobotPlayback::new(handle, 0, vec![]))
        .id();
    // A box over part of the workspace; pick a covered goal.
    app.world_mut().spawn(VisualObstacle {
        views: vec![box_mask((0.45, -0.3, 0.2, 0.2, 0.0))],
    });
    app.update();
    app.update();
    let free = app
        .world()
        .get::<RobotState>(robot)
        .unwrap()
        .planner()
        .free()
        .clone();
    let covered = (0..roadmap.len() as u32)
        .find(|&u| !free.is_free(u))
        .unwrap();
    // Oracle: brute-force nearest free node by the pose metric.
    let want = (0..roadmap.len() as u32)
        .filter(|&v| free.is_free(v))
        .min_by(|&a, &b| {
            let d = |v: u32| {
                visual_roadmap::imageset::pose::pose_distance(
                    roadmap.pose_params(),
                    roadmap.pose(v),
                    roadmap.pose(covered),
                )
            };
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        })
        .unwrap();
    app.world_mut().write_message(PlanRequest {
        entity: robot,
        goal: PlanGoal::NearestFree(Box::new(PlanGoal::Node(covered))),
    });
    app.update();
    let started: Vec<PathStarted> = app
        .world_mut()
        .resource_mut::<Messages<PathStarted>>()
        .drain()
        .collect();
    assert_eq!(started.len(), 1);
    assert_eq!(started[0].goal, want);
    assert_eq!(app.world().get::<RobotState>(robot).unwrap().goal(), want);
}
