//! The robot systems: planners bound and rebuilt (Sync), goals and playback (Step), joint
//! transforms written (Writeback).

use std::sync::Arc;

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::collision::{LocalPlanner, ObstacleMasks};
use visual_roadmap::imageset::pose::nearest_pose;
use visual_roadmap::imageset::pose::{ParamKind, PoseParam};
use visual_roadmap::planning::dynamic::{DynamicPlanner, StepEvent};
use visual_roadmap::planning::{PlanError, nearest_free_node};
use visual_roadmap::roadmap::EdgeWeights;
use visual_roadmap::roadmap::Roadmap;

use super::components::{
    PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest, Replanned, RobotLocalPlanner,
    RobotPlayback, RobotState, Status, VisualObstacle, Waiting,
};
use crate::VisualRoadmapSettings;
use crate::loader::RoadmapAsset;

/// A planner for `robot` on roadmap `r`, at `start`, with every current obstacle.
fn build_planner(
    robot: &RobotPlayback,
    r: &Roadmap,
    start: NodeId,
    obstacles: &Query<(Entity, &VisualObstacle)>,
) -> Result<DynamicPlanner, String> {
    let Some(masks) = r.masks() else {
        return Err(format!(
            "roadmap {:?} has no masks; bake it with --masks",
            robot.roadmap.path()
        ));
    };
    let graph = Arc::new(r.graph().clone());
    let local: Option<Arc<dyn LocalPlanner + Send>> = match robot.local_planner {
        RobotLocalPlanner::None => None,
        // LTS as the core builds it for a roadmap: supports restricted to each edge's
        // joint-space neighbourhood when the roadmap has poses.
        RobotLocalPlanner::Lts => Some(Arc::new(
            visual_roadmap::export::lts(r, Arc::clone(&graph)).map_err(|e| e.to_string())?,
        )),
    };
    let mut planner = DynamicPlanner::new(graph, Arc::clone(masks), local, start, start)
        .map_err(|e| e.to_string())?;
    // Shortcuts may then use checked joint-space segments, which playback interpolates.
    if let Some(poses) = r.poses()
        && !r.pose_params().is_empty()
    {
        planner = planner
            .with_poses(
                r.pose_params(),
                poses,
                r.bake_params().weights == EdgeWeights::Motion,
            )
            .map_err(|e| e.to_string())?;
    }
    for (obstacle, o) in obstacles {
        if let Err(e) =
            planner.set_obstacle(obstacle.index_u32(), ObstacleMasks::new(o.views.clone()))
        {
            warn!("obstacle {obstacle}: {e}");
        }
    }
    Ok(planner)
}

/// Sync: builds a planner for each new (or changed) robot whose roadmap is loaded (with
/// masks).
pub(crate) fn bind_robots(
    mut commands: Commands,
    assets: Res<Assets<RoadmapAsset>>,
    robots: Query<(Entity, Ref<RobotPlayback>, Option<&RobotState>)>,
    obstacles: Query<(Entity, &VisualObstacle)>,
) {
    for (entity, robot, state) in &robots {
        let id = robot.roadmap.id();
        if state.is_some_and(|s| s.asset == id) && !robot.is_changed() {
            continue;
        }
        let Some(asset) = assets.get(id) else {
            continue;
        };
        let r = &asset.roadmap;
        match build_planner(&robot, r, robot.start, &obstacles) {
            Ok(planner) => {
                commands.entity(entity).insert(RobotState {
                    planner,
                    asset: id,
                    kinds: r.pose_params().iter().map(|p| p.kind).collect(),
                    params: r.pose_params().to_vec(),
                    nodes: r.len(),
                    joints: r.pose(robot.start).to_vec(),
                    waypoint: None,
                    status: Status::Idle,
                    planned: false,
                });
            }
            Err(e) => {
                if robot.is_changed() || state.is_some() {
                    warn!("robot {entity}: {e}");
                    commands.entity(entity).remove::<RobotState>();
                }
            }
        }
    }
}

/// The node of `r` nearest the pose `joints` (by the pose metric); `None` when the column
/// counts differ or the roadmap is empty.
fn nearest_node(r: &Roadmap, joints: &[f64]) -> Option<NodeId> {
    if joints.len() != r.pose_params().len() || r.is_empty() {
        return None;
    }
    // No pose columns: every node is as near; the first.
    let poses = r.poses().unwrap_or(&[]);
    Some(nearest_pose(r.pose_params(), poses, joints).map_or(0, |(u, _)| u))
}

/// Sync: hot reload. On `AssetEvent::Modified` of a robot's roadmap its planner is rebuilt
/// on the new roadmap (same local planner, every current obstacle), restarted at the node
/// nearest its current joint values; the joints glide there from where they are (no jump)
/// and a travelling robot re-requests its goal (`Replanned`), or gets `PathBlocked` when the
/// goal is no longer a node of the new roadmap.
pub(crate) fn rebuild_on_reload(
    mut commands: Commands,
    mut events: MessageReader<AssetEvent<RoadmapAsset>>,
    assets: Res<Assets<RoadmapAsset>>,
    mut robots: Query<(Entity, &RobotPlayback, &mut RobotState)>,
    obstacles: Query<(Entity, &VisualObstacle)>,
    mut replanned: MessageWriter<Replanned>,
    mut blocked: MessageWriter<PathBlocked>,
) {
    for event in events.read() {
        let AssetEvent::Modified { id } = *event else {
            continue;
        };
        let Some(asset) = assets.get(id) else {
            continue;
        };
        let r = &asset.roadmap;
        for (entity, robot, mut state) in &mut robots {
            if state.asset != id {
                continue;
            }
            let kinds: Vec<ParamKind> = r.pose_params().iter().map(|p| p.kind).collect();
            let joints = if kinds.len() == state.joints.len() {
                state.joints.clone()
            } else {
                warn!(
                    "robot {entity}: the reloaded roadmap has {} pose columns (was {}); the \
                     joints restart at the start node's pose",
                    kinds.len(),
                    state.joints.len()
                );
                Vec::new()
            };
            let start = nearest_node(r, &joints).unwrap_or(if (robot.start as usize) < r.len() {
                robot.start
            } else {
                0
            });
            let mut planner = match build_planner(robot, r, start, &obstacles) {
                Ok(p) => p,
                Err(e) => {
                    warn!("robot {entity}: after reload: {e}");
                    commands.entity(entity).remove::<RobotState>();
                    continue;
                }
            };
            let joints = if joints.is_empty() {
                r.pose(start).to_vec()
            } else {
                joints
            };
            let (was_travelling, goal) = (state.travelling(), state.planner.goal());
            let mut status = Status::Settling;
            if was_travelling {
                match planner.set_goal(goal) {
                    Ok(()) => {
                        status = Status::Moving;
                        replanned.write(Replanned { entity });
                    }
                    Err(e) => {
                        blocked.write(PathBlocked {
                            entity,
                            reason: format!("after the roadmap was reloaded: {e}"),
                        });
                    }
                }
            }
            *state = RobotState {
                planner,
                asset: id,
                kinds,
                params: r.pose_params().to_vec(),
                nodes: r.len(),
                joints,
                waypoint: Some(start),
                status,
                // The reload's re-request was reported above; the planner's first replan
                // from there is part of it.
                planned: false,
            };
        }
    }
}

/// Sync: obstacle changes and removals -> every robot's incremental free-space update.
pub(crate) fn sync_obstacles(
    changed: Query<(Entity, &VisualObstacle), Changed<VisualObstacle>>,
    mut removed: RemovedComponents<VisualObstacle>,
    mut robots: Query<(Entity, &mut RobotState)>,
) {
    let gone: Vec<Entity> = removed.read().collect();
    if changed.is_empty() && gone.is_empty() {
        return;
    }
    for (robot, mut state) in &mut robots {
        for (obstacle, o) in &changed {
            if let Err(e) = state
                .planner
                .set_obstacle(obstacle.index_u32(), ObstacleMasks::new(o.views.clone()))
            {
                warn!("obstacle {obstacle} for robot {robot}: {e}");
            }
        }
        for obstacle in &gone {
            state.planner.remove_obstacle(obstacle.index_u32());
        }
    }
}

/// Step: [`PlanRequest`]s -> goals.
pub(crate) fn apply_plan_requests(
    mut requests: MessageReader<PlanRequest>,
    assets: Res<Assets<RoadmapAsset>>,
    mut robots: Query<&mut RobotState>,
    mut started: MessageWriter<PathStarted>,
    mut blocked: MessageWriter<PathBlocked>,
) {
    for req in requests.read() {
        let Ok(mut state) = robots.get_mut(req.entity) else {
            warn!(
                "plan request for entity {} which has no loaded RobotPlayback",
                req.entity
            );
            continue;
        };
        let Some(asset) = assets.get(state.asset) else {
            continue;
        };
        let r = &asset.roadmap;
        let (inner, nearest_free) = match &req.goal {
            PlanGoal::NearestFree(g) => (g.as_ref(), true),
            g => (g, false),
        };
        let goal = match inner {
            PlanGoal::NearestFree(_) => Err("PlanGoal::NearestFree inside NearestFree".into()),
            PlanGoal::Node(n) => Ok(*n),
            PlanGoal::Image(name) => r
                .node_named(name)
                .ok_or_else(|| format!("no image named {name:?} in the roadmap")),
            PlanGoal::Pose(pose) => nearest_node(r, pose).ok_or_else(|| {
                format!(
                    "goal pose has {} values, the roadmap has {} pose columns",
                    pose.len(),
                    r.pose_params().len()
                )
            }),
        };
        let goal = goal.and_then(|g| {
            if !nearest_free || g as usize >= r.len() {
                return Ok(g);
            }
            let poses = r.poses().map(|p| (r.pose_params(), p));
            nearest_free_node(r.graph(), state.planner.free(), poses, g)
                .ok_or_else(|| format!("node {g} is in collision and no node is free"))
        });
        match goal.and_then(|g| {
            state
                .planner
                .set_goal(g)
                .map(|()| g)
                .map_err(|e: PlanError| e.to_string())
        }) {
            Ok(goal) => {
                state.status = Status::Moving;
                state.planned = false;
                started.write(PathStarted {
                    entity: req.entity,
                    goal,
                });
            }
            Err(reason) => {
                blocked.write(PathBlocked {
                    entity: req.entity,
                    reason,
                });
            }
        }
    }
}

/// What stepping one robot reported.
#[derive(SystemParam)]
pub(crate) struct RobotMessages<'w> {
    finished: MessageWriter<'w, PathFinished>,
    blocked: MessageWriter<'w, PathBlocked>,
    replanned: MessageWriter<'w, Replanned>,
    waiting: MessageWriter<'w, Waiting>,
}

/// The time joint values `from` need to reach `to` (columns `params`): the longest over the
/// columns of the angle (degrees) over `deg_per_s` and the linear distance over
/// `linear_per_s`; also the per-column deltas ([`PoseParam::delta`]: the short way round for
/// a wrapping column, straight for a limited one, so never through a joint limit).
fn travel(
    params: &[PoseParam],
    from: &[f64],
    to: &[f64],
    deg_per_s: f64,
    linear_per_s: f64,
) -> (f64, Vec<f64>) {
    let ds: Vec<f64> = params
        .iter()
        .enumerate()
        .map(|(i, p)| p.delta(from[i], to[i]))
        .collect();
    let mut need: f64 = 0.0;
    for (d, p) in ds.iter().zip(params) {
        let (amount, speed) = match p.kind {
            ParamKind::Degrees => (d.abs(), deg_per_s),
            ParamKind::Radians => (d.abs().to_degrees(), deg_per_s),
            ParamKind::Linear => (d.abs(), linear_per_s),
        };
        if amount > 0.0 {
            need = need.max(if speed > 0.0 {
                amount / speed
            } else {
                f64::INFINITY
            });
        }
    }
    (need, ds)
}

/// Step: joints move towards the next waypoint; at a waypoint the planner steps.
pub(crate) fn step_robots(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    assets: Res<Assets<RoadmapAsset>>,
    mut robots: Query<(Entity, &RobotPlayback, &mut RobotState)>,
    mut out: RobotMessages,
) {
    let Some(dt) = settings.frame_dt(time.delta_secs_f64()) else {
        return;
    };
    for (entity, robot, mut state) in &mut robots {
        let Some(asset) = assets.get(state.asset) else {
            continue;
        };
        let r = &asset.roadmap;
        if r.len() != state.nodes || r.pose_params().len() != state.joints.len() {
            // The asset changed and its reload event is still to come.
            continue;
        }
        let state = &mut *state;
        let deg_per_s = robot.joint_speed_deg_per_s.max(0.0) as f64;
        let linear_per_s = robot.linear_speed_per_s.max(0.0) as f64;
        let mut budget = dt;
        // A few edges per frame at most (short edges at high speed).
        for _ in 0..8 {
            if state.status == Status::Idle {
                break;
            }
            if let Some(w) = state.waypoint {
                let target = r.pose(w);
                let (need, ds) = travel(
                    &state.params,
                    &state.joints,
                    target,
                    deg_per_s,
                    linear_per_s,
                );
                if need > budget {
                    let f = budget / need;
                    for ((j, d), p) in state.joints.iter_mut().zip(&ds).zip(&state.params) {
                        // Back into range: a wrapping column wraps, a limited one stays
                        // within its limits (it moves straight between in-range nodes).
                        *j = p.normalize(*j + d * f);
                    }
                    break;
                }
                budget -= need;
                state.joints.copy_from_slice(target);
                state.waypoint = None;
            }
            if state.status == Status::Settling {
                state.status = Status::Idle;
                break;
            }
            match state.planner.step() {
                StepEvent::Moved { to, .. } => {
                    state.status = Status::Moving;
                    state.waypoint = Some(to);
                }
                StepEvent::Replanned => {
                    if state.planned {
                        out.replanned.write(Replanned { entity });
                    }
                    state.planned = true;
                    state.status = Status::Moving;
                }
                StepEvent::Arrived => {
                    state.status = Status::Idle;
                    out.finished.write(PathFinished {
                        entity,
                        goal: state.planner.goal(),
                    });
                    break;
                }
                StepEvent::Waiting(_) => {
                    if state.status != Status::Waiting {
                        out.waiting.write(Waiting { entity });
                    }
                    state.status = Status::Waiting;
                    break;
                }
                StepEvent::Blocked(e) => {
                    if state.status != Status::Blocked {
                        out.blocked.write(PathBlocked {
                            entity,
                            reason: e.to_string(),
                        });
                    }
                    state.status = Status::Blocked;
                    break;
                }
                other => {
                    warn!("robot {entity}: unexpected planner event {other:?}");
                    break;
                }
            }
        }
    }
}

/// Writeback: joint rotations (revolute) and translations (prismatic).
pub(crate) fn write_joints(
    robots: Query<(&RobotPlayback, &RobotState)>,
    mut transforms: Query<&mut Transform>,
) {
    for (robot, state) in &robots {
        for (i, joint) in robot.joints.iter().enumerate().take(state.joints.len()) {
            let Ok(mut t) = transforms.get_mut(joint.entity) else {
                continue;
            };
            let new = joint.local_transform(*t, state.kinds[i], state.joints[i]);
            // Only write on change (keeps `Changed<Transform>` quiet for idle robots).
            t.set_if_neq(new);
        }
    }
}
