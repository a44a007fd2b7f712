//! Robots: path playback on a roadmap with moving visual obstacles (thesis ch. 3-4, the
//! core's `DynamicPlanner`, edges checked by a local planner), joint values interpolated
//! between waypoints; revolute joints rotate, prismatic joints translate.

use std::sync::Arc;

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::collision::{LocalPlanner, ObstacleMasks, RleMask};
use visual_roadmap::imageset::pose::{ParamKind, pose_distance};
use visual_roadmap::local_planner::Lts;
use visual_roadmap::planning::PlanError;
use visual_roadmap::planning::dynamic::{DynamicPlanner, StepEvent};
use visual_roadmap::roadmap::Roadmap;

use crate::VisualRoadmapSettings;
use crate::loader::RoadmapAsset;

/// How a joint moves with its pose column.
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JointKind {
    /// From the column's [`ParamKind`]: an angle column (`_deg`, `_rad`) is revolute, any
    /// other column prismatic. Default.
    #[default]
    FromColumn,
    /// `Transform.rotation = Quat::from_axis_angle(axis, angle)`; the angle from a `_deg` /
    /// `_rad` column (a linear column is read as radians). The translation is not touched.
    Revolute,
    /// `Transform.translation = origin + axis * value`, the value in the column's units (a
    /// mobile base's `x` / `y` in metres, say); an angle column's number is used as is. The
    /// rotation is not touched.
    Prismatic,
}

/// One driven joint: the entity whose `Transform` follows one pose column.
#[derive(Reflect, Debug, Clone, Copy, PartialEq)]
pub struct RobotJoint {
    /// The joint's entity (a link of the robot's hierarchy).
    pub entity: Entity,
    /// Rotation axis (revolute) or direction of travel (prismatic), in the parent's frame;
    /// normalised when written (a zero axis leaves the joint undriven).
    pub axis: Vec3,
    /// Revolute, prismatic, or from the column's kind. Default: [`JointKind::FromColumn`].
    pub kind: JointKind,
    /// Prismatic joints only: the translation at value 0, in the parent's frame. Default:
    /// `Vec3::ZERO`.
    pub origin: Vec3,
}

impl RobotJoint {
    /// A joint whose kind follows its column (angles rotate, linear columns translate).
    pub fn new(entity: Entity, axis: Vec3) -> RobotJoint {
        RobotJoint {
            entity,
            axis,
            kind: JointKind::FromColumn,
            origin: Vec3::ZERO,
        }
    }

    /// A revolute joint rotating about `axis`.
    pub fn revolute(entity: Entity, axis: Vec3) -> RobotJoint {
        RobotJoint {
            kind: JointKind::Revolute,
            ..RobotJoint::new(entity, axis)
        }
    }

    /// A prismatic joint sliding along `axis` from `origin`.
    pub fn prismatic(entity: Entity, axis: Vec3, origin: Vec3) -> RobotJoint {
        RobotJoint {
            kind: JointKind::Prismatic,
            origin,
            ..RobotJoint::new(entity, axis)
        }
    }

    /// Whether this joint translates for a column of kind `column`.
    pub fn is_prismatic(&self, column: ParamKind) -> bool {
        match self.kind {
            JointKind::FromColumn => column == ParamKind::Linear,
            JointKind::Revolute => false,
            JointKind::Prismatic => true,
        }
    }

    /// This joint's local transform for the column value `value` (of kind `column`), starting
    /// from the entity's current `base` transform: only the rotation (revolute) or the
    /// translation (prismatic) is replaced.
    pub fn local_transform(&self, base: Transform, column: ParamKind, value: f64) -> Transform {
        let axis = self.axis.normalize_or_zero();
        if axis == Vec3::ZERO {
            return base;
        }
        let mut t = base;
        if self.is_prismatic(column) {
            t.translation = self.origin + axis * value as f32;
        } else {
            t.rotation = Quat::from_axis_angle(axis, to_radians(column, value));
        }
        t
    }
}

/// Which local planner checks a robot's edges against the obstacles (thesis ch. 4 "Local
/// Planner in VRM"). ITP and JNST need the image set's tracked points / link corners, which a
/// baked roadmap does not carry, so the plugin offers LTS (the roadmap's masks suffice).
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RobotLocalPlanner {
    /// No edge check: only the nodes are tested (an edge between two free nodes may sweep
    /// through an obstacle).
    None,
    /// LTS: an edge is unsafe when the union of the masks of its endpoints and their common
    /// neighbours (all their neighbours when there is none) overlaps the obstacles in every
    /// view. Default.
    #[default]
    Lts,
}

/// A robot played back along planned roadmap paths.
///
/// Joint `i` ([`RobotJoint`]: an entity, an axis in its parent's frame, a kind) follows pose
/// column `i`: revolute joints get `rotation = Quat::from_axis_angle(axis, angle)`, prismatic
/// joints `translation = origin + axis * value`. Between waypoints every column moves
/// towards the next node's pose, angles the short way round (wrapping), linear columns
/// linearly; the column that needs longest (angles at `joint_speed_deg_per_s`, linear
/// columns at `linear_speed_per_s`) sets the time and all arrive together. The roadmap must
/// have masks (baked with `--masks`).
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
pub struct RobotPlayback {
    /// The baked roadmap (with masks).
    pub roadmap: Handle<RoadmapAsset>,
    /// The node the robot starts at.
    pub start: NodeId,
    /// One joint per pose column, in column order; fewer leaves the rest undriven.
    pub joints: Vec<RobotJoint>,
    /// Speed of the angle column that moves most, in degrees per second. Default: `90.0`.
    pub joint_speed_deg_per_s: f32,
    /// Speed of the linear column that moves most, in the column's units (e.g. metres) per
    /// second. Default: `1.0`.
    pub linear_speed_per_s: f32,
    /// The local planner checking edges. Default: [`RobotLocalPlanner::Lts`].
    pub local_planner: RobotLocalPlanner,
    /// The entity whose planned path the debug gizmos draw (a descendant of the joints, e.g.
    /// the gripper). Default: `None` (no path drawn).
    pub tip: Option<Entity>,
}

impl RobotPlayback {
    /// A robot on `roadmap` at node `start` with the given joints, at 90 degrees and 1 unit
    /// per second, edges checked by LTS, no tip.
    pub fn new(roadmap: Handle<RoadmapAsset>, start: NodeId, joints: Vec<RobotJoint>) -> Self {
        RobotPlayback {
            roadmap,
            start,
            joints,
            joint_speed_deg_per_s: 90.0,
            linear_speed_per_s: 1.0,
            local_planner: RobotLocalPlanner::Lts,
            tip: None,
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
    /// Gliding to the planner's current node after a hot reload, no goal.
    Settling,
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
    /// Node count of the roadmap the planner was built on (a mismatch skips the robot until
    /// the reload is handled).
    nodes: usize,
    /// Current joint values, in the roadmap's column units.
    joints: Vec<f64>,
    waypoint: Option<NodeId>,
    status: Status,
    planned: bool,
}

impl RobotState {
    /// The node the robot is at, or heading for (the planner's current node).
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

    /// The kind of each pose column (joint values' units and wrapping).
    pub fn kinds(&self) -> &[ParamKind] {
        &self.kinds
    }

    /// Whether the robot is travelling towards a goal (moving, waiting or blocked).
    pub fn travelling(&self) -> bool {
        !matches!(self.status, Status::Idle | Status::Settling)
    }

    /// The nodes still ahead while travelling: the node being approached (or left from) and
    /// the rest of the planned path to the goal; empty when not travelling or no path is
    /// known.
    pub fn remaining_path(&self) -> &[NodeId] {
        if self.travelling() {
            self.planner.path()
        } else {
            &[]
        }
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
        RobotLocalPlanner::Lts => Some(Arc::new(
            Lts::new(Arc::clone(&graph), Arc::clone(masks)).map_err(|e| e.to_string())?,
        )),
    };
    let mut planner = DynamicPlanner::new(graph, Arc::clone(masks), local, start, start)
        .map_err(|e| e.to_string())?;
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
    let d = |u: NodeId| pose_distance(r.pose_params(), r.pose(u), joints);
    (0..r.len() as NodeId).min_by(|&a, &b| d(a).total_cmp(&d(b)))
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

/// The time joint values `from` need to reach `to` (kinds `kinds`): the longest over the
/// columns of the angle (degrees) over `deg_per_s` and the linear distance over
/// `linear_per_s`; also the per-column deltas.
fn travel(
    kinds: &[ParamKind],
    from: &[f64],
    to: &[f64],
    deg_per_s: f64,
    linear_per_s: f64,
) -> (f64, Vec<f64>) {
    let ds: Vec<f64> = kinds
        .iter()
        .enumerate()
        .map(|(i, &k)| delta(k, from[i], to[i]))
        .collect();
    let mut need: f64 = 0.0;
    for (d, &k) in ds.iter().zip(kinds) {
        let (amount, speed) = match k {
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
                let (need, ds) =
                    travel(&state.kinds, &state.joints, target, deg_per_s, linear_per_s);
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

/// The kinematic chain from a robot's hierarchy root down to a tip entity: the local
/// `Transform` of every link on the way, with the joint (index into
/// [`RobotPlayback::joints`]) that drives it, if any. [`TipChain::tip_position`] composes the
/// links for any joint values (forward kinematics), the same way transform propagation
/// composes `GlobalTransform`s (`parent.mul_transform(child)`), so at a reached pose it equals
/// the tip's propagated `GlobalTransform`.
#[derive(Debug, Clone, PartialEq)]
pub struct TipChain {
    /// Root first, the tip last.
    links: Vec<(Transform, Option<usize>)>,
}

impl TipChain {
    /// The chain above `tip`; `link(entity)` gives an entity's `Transform` and parent (a
    /// `Query<(&Transform, Option<&ChildOf>)>` in a system). `None` when an entity on the way
    /// has no `Transform`, or the hierarchy loops (more than 4096 links).
    ///
    /// # Complexity
    /// O(depth x joints).
    pub fn new(
        robot: &RobotPlayback,
        tip: Entity,
        mut link: impl FnMut(Entity) -> Option<(Transform, Option<Entity>)>,
    ) -> Option<TipChain> {
        let mut links = Vec::new();
        let mut at = Some(tip);
        while let Some(e) = at {
            if links.len() > 4096 {
                return None;
            }
            let (t, parent) = link(e)?;
            let joint = robot.joints.iter().position(|j| j.entity == e);
            links.push((t, joint));
            at = parent;
        }
        links.reverse();
        Some(TipChain { links })
    }

    /// The tip's world position with the chain's joints at `values` (one per pose column, of
    /// kinds `kinds`); links that are no joint (or beyond `values`) keep their transform.
    pub fn tip_position(&self, robot: &RobotPlayback, kinds: &[ParamKind], values: &[f64]) -> Vec3 {
        let mut global: Option<GlobalTransform> = None;
        for &(t, joint) in &self.links {
            let local = match joint.and_then(|i| Some((robot.joints.get(i)?, i))) {
                Some((j, i)) if i < values.len() && i < kinds.len() => {
                    j.local_transform(t, kinds[i], values[i])
                }
                _ => t,
            };
            global = Some(match global {
                None => GlobalTransform::from(local),
                Some(g) => g.mul_transform(local),
            });
        }
        global.map_or(Vec3::ZERO, |g| g.translation())
    }

    /// The tip's world positions along a robot's remaining path: where it is now, then at
    /// each node still ahead (empty when the robot is not travelling).
    pub fn planned_path(
        &self,
        robot: &RobotPlayback,
        state: &RobotState,
        r: &Roadmap,
    ) -> Vec<Vec3> {
        let path = state.remaining_path();
        if path.is_empty() || r.pose_params().len() != state.kinds.len() {
            return Vec::new();
        }
        std::iter::once(self.tip_position(robot, &state.kinds, &state.joints))
            .chain(
                path.iter()
                    .filter(|&&u| (u as usize) < r.len())
                    .map(|&u| self.tip_position(robot, &state.kinds, r.pose(u))),
            )
            .collect()
    }
}
