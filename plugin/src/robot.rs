//! Robots: path playback on a roadmap with moving visual obstacles (thesis ch. 3-4, the
//! core's `DynamicPlanner`), joint angles interpolated between waypoints.

use std::sync::Arc;

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::collision::{ObstacleMasks, RleMask};
use visual_roadmap::planning::PlanError;
use visual_roadmap::planning::dynamic::{DynamicPlanner, StepEvent};
use visual_roadmap::repr::pose::{ParamKind, pose_distance};

use crate::VisualRoadmapSettings;
use crate::loader::RoadmapAsset;

/// A robot played back along planned roadmap paths.
///
/// Joint `i` (an entity and a rotation axis in its parent's frame) follows pose column `i`:
/// `rotation = Quat::from_axis_angle(axis, angle)`, the angle from a `_deg` / `_rad` column (a
/// linear column is read as radians). Between waypoints every joint moves towards the next
/// node's pose at `joint_speed_deg_per_s` (all joints arrive together). The roadmap must have
/// masks (baked with `--masks`).
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
pub struct RobotPlayback {
    /// The baked roadmap (with masks).
    pub roadmap: Handle<RoadmapAsset>,
    /// The node the robot starts at.
    pub start: NodeId,
    /// One `(joint entity, axis)` per pose column; fewer leaves the rest undriven.
    pub joints: Vec<(Entity, Vec3)>,
    /// Speed of the joint that moves most, in degrees per second. Default: `90.0`.
    pub joint_speed_deg_per_s: f32,
}

impl RobotPlayback {
    /// A robot on `roadmap` at node `start` with the given joints, at 90 degrees per second.
    pub fn new(roadmap: Handle<RoadmapAsset>, start: NodeId, joints: Vec<(Entity, Vec3)>) -> Self {
        RobotPlayback {
            roadmap,
            start,
            joints,
            joint_speed_deg_per_s: 90.0,
        }
    }
}

/// An obstacle seen by the roadmap's cameras: one mask per view, in the roadmap's view order
/// and sizes. Changing it moves the obstacle (free space updated incrementally, paths
/// replanned); removing the component removes it. Not reflected (`RleMask` is not `Reflect`).
#[derive(Component, Debug, Clone, PartialEq)]
pub struct VisualObstacle {
    /// Per view, the obstacle's pixels.
    pub views: Vec<RleMask>,
}

/// Where a robot should go.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanGoal {
    /// A node of the roadmap.
    Node(NodeId),
    /// The node of an image, by its file name (e.g. `00042.png`).
    Image(String),
    /// The node whose pose is nearest (roadmap column order and units).
    Pose(Vec<f64>),
}

/// Asks a robot to go to a goal (replaces any current goal).
#[derive(Message, Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// The robot (the entity with [`RobotPlayback`]).
    pub entity: Entity,
    /// The goal.
    pub goal: PlanGoal,
}

/// A robot accepted a goal and starts towards it.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct PathStarted {
    /// The robot.
    pub entity: Entity,
    /// The goal node.
    pub goal: NodeId,
}

/// A robot reached its goal.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct PathFinished {
    /// The robot.
    pub entity: Entity,
    /// The goal node.
    pub goal: NodeId,
}

/// A robot cannot go on (no free path, start in collision, bad goal); it stays where it is
/// until the obstacles change or a new request comes.
#[derive(Message, Debug, Clone, PartialEq, Eq)]
pub struct PathBlocked {
    /// The robot.
    pub entity: Entity,
    /// Why, as the core says it.
    pub reason: String,
}

/// An obstacle change made a robot plan a new path mid-way.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct Replanned {
    /// The robot.
    pub entity: Entity,
}

/// A robot waits in place because its goal is in collision (sent once per wait).
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct Waiting {
    /// The robot.
    pub entity: Entity,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Idle,
    Moving,
    Waiting,
    Blocked,
}

/// The playback state the plugin keeps per robot.
#[derive(Component)]
pub struct RobotState {
    planner: DynamicPlanner,
    asset: AssetId<RoadmapAsset>,
    kinds: Vec<ParamKind>,
    /// Current joint values, in the roadmap's column units.
    joints: Vec<f64>,
    waypoint: Option<NodeId>,
    status: Status,
    planned: bool,
}

impl RobotState {
    /// The node the robot is at, or leaving.
    pub fn node(&self) -> NodeId {
        self.planner.current()
    }

    /// The goal node.
    pub fn goal(&self) -> NodeId {
        self.planner.goal()
    }

    /// The current joint values (roadmap column units), between waypoints while moving.
    pub fn joints(&self) -> &[f64] {
        &self.joints
    }

    /// Whether the robot is travelling towards a goal (moving, waiting or blocked).
    pub fn travelling(&self) -> bool {
        self.status != Status::Idle
    }

    /// The core planner (its path, free space, replan count).
    pub fn planner(&self) -> &DynamicPlanner {
        &self.planner
    }
}

fn turn(kind: ParamKind) -> Option<f64> {
    match kind {
        ParamKind::Degrees => Some(360.0),
        ParamKind::Radians => Some(std::f64::consts::TAU),
        ParamKind::Linear => None,
    }
}

/// `to - from` the short way round for angles.
fn delta(kind: ParamKind, from: f64, to: f64) -> f64 {
    let d = to - from;
    match turn(kind) {
        Some(t) => (d + t / 2.0).rem_euclid(t) - t / 2.0,
        None => d,
    }
}

fn to_radians(kind: ParamKind, v: f64) -> f32 {
    match kind {
        ParamKind::Degrees => v.to_radians() as f32,
        _ => v as f32,
    }
}

/// Sync: builds a planner for each new robot whose roadmap is loaded (with masks).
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
        let Some(masks) = r.masks() else {
            if robot.is_changed() || state.is_some() {
                warn!(
                    "robot {entity}: roadmap {:?} has no masks; bake it with --masks",
                    robot.roadmap.path()
                );
                commands.entity(entity).remove::<RobotState>();
            }
            continue;
        };
        let graph = Arc::new(r.graph().clone());
        let mut planner =
            match DynamicPlanner::new(graph, Arc::clone(masks), None, robot.start, robot.start) {
                Ok(p) => p,
                Err(e) => {
                    warn!("robot {entity}: {e}");
                    continue;
                }
            };
        for (obstacle, o) in &obstacles {
            if let Err(e) =
                planner.set_obstacle(obstacle.index_u32(), ObstacleMasks::new(o.views.clone()))
            {
                warn!("obstacle {obstacle}: {e}");
            }
        }
        commands.entity(entity).insert(RobotState {
            planner,
            asset: id,
            kinds: r.pose_params().iter().map(|p| p.kind).collect(),
            joints: r.pose(robot.start).to_vec(),
            waypoint: None,
            status: Status::Idle,
            planned: false,
        });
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
        let goal = match &req.goal {
            PlanGoal::Node(n) => Ok(*n),
            PlanGoal::Image(name) => r
                .node_named(name)
                .ok_or_else(|| format!("no image named {name:?} in the roadmap")),
            PlanGoal::Pose(pose) if pose.len() == r.pose_params().len() && !r.is_empty() => {
                let d = |u: NodeId| pose_distance(r.pose_params(), r.pose(u), pose);
                Ok((0..r.len() as NodeId)
                    .min_by(|&a, &b| d(a).total_cmp(&d(b)))
                    .unwrap_or(0))
            }
            PlanGoal::Pose(pose) => Err(format!(
                "goal pose has {} values, the roadmap has {} pose columns",
                pose.len(),
                r.pose_params().len()
            )),
        };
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
        let state = &mut *state;
        let speed = robot.joint_speed_deg_per_s.max(0.0) as f64;
        let mut budget = dt;
        // A few edges per frame at most (short edges at high speed).
        for _ in 0..8 {
            if state.status == Status::Idle {
                break;
            }
            if let Some(w) = state.waypoint {
                let target = r.pose(w);
                let ds: Vec<f64> = state
                    .kinds
                    .iter()
                    .enumerate()
                    .map(|(i, &k)| delta(k, state.joints[i], target[i]))
                    .collect();
                // Degrees per second for the joint that moves most (radians converted).
                let span = ds
                    .iter()
                    .zip(&state.kinds)
                    .map(|(d, &k)| {
                        if k == ParamKind::Radians {
                            d.abs().to_degrees()
                        } else {
                            d.abs()
                        }
                    })
                    .fold(0.0, f64::max);
                let need = if speed > 0.0 {
                    span / speed
                } else {
                    f64::INFINITY
                };
                if need > budget {
                    let f = budget / need;
                    for (j, d) in state.joints.iter_mut().zip(&ds) {
                        *j += d * f;
                    }
                    break;
                }
                budget -= need;
                state.joints.copy_from_slice(target);
                state.waypoint = None;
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

/// Writeback: joint rotations.
pub(crate) fn write_joints(
    robots: Query<(&RobotPlayback, &RobotState)>,
    mut transforms: Query<&mut Transform>,
) {
    for (robot, state) in &robots {
        for (i, (joint, axis)) in robot.joints.iter().enumerate().take(state.joints.len()) {
            let Ok(mut t) = transforms.get_mut(*joint) else {
                continue;
            };
            let axis = axis.normalize_or_zero();
            if axis != Vec3::ZERO {
                t.rotation =
                    Quat::from_axis_angle(axis, to_radians(state.kinds[i], state.joints[i]));
            }
        }
    }
}
