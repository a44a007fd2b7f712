//! The robot's components and messages.

use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::collision::RleMask;
use visual_roadmap::imageset::pose::{ParamKind, PoseParam};
use visual_roadmap::planning::dynamic::DynamicPlanner;

use super::joints::RobotJoint;
use crate::loader::RoadmapAsset;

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
    /// The inner goal, or, when its node is in collision now, the nearest free node (by the
    /// pose metric when the roadmap has poses, else by graph distance; the core's
    /// `nearest_free_node`, as `roadmap plan --nearest-free-goal`). Without it a goal in
    /// collision makes the robot wait until it frees.
    NearestFree(Box<PlanGoal>),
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
pub(crate) enum Status {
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
    pub(crate) planner: DynamicPlanner,
    pub(crate) asset: AssetId<RoadmapAsset>,
    pub(crate) kinds: Vec<ParamKind>,
    /// The roadmap's pose columns (limits, wrap): playback interpolates along
    /// [`PoseParam::delta`], the short way round only for a wrapping column.
    pub(crate) params: Vec<PoseParam>,
    /// Node count of the roadmap the planner was built on (a mismatch skips the robot until
    /// the reload is handled).
    pub(crate) nodes: usize,
    /// Current joint values, in the roadmap's column units.
    pub(crate) joints: Vec<f64>,
    pub(crate) waypoint: Option<NodeId>,
    pub(crate) status: Status,
    pub(crate) planned: bool,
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

    /// The roadmap's pose columns the joints follow (kind, joint limits, whether each wraps).
    pub fn pose_params(&self) -> &[PoseParam] {
        &self.params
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
