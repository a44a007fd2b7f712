//! Robots: path playback on a roadmap with moving visual obstacles (thesis ch. 3-4, the
//! core's `DynamicPlanner`, edges checked by a local planner), joint values interpolated
//! between waypoints; revolute joints rotate, prismatic joints translate.
//!
//! - [`joints`]: how joints follow pose columns ([`RobotJoint`], [`JointKind`]) and the tip's
//!   forward kinematics ([`TipChain`]);
//! - [`components`]: the robot's components ([`RobotPlayback`], [`RobotState`],
//!   [`VisualObstacle`]) and messages ([`PlanRequest`] in, [`PathStarted`], [`PathFinished`],
//!   [`PathBlocked`], [`Replanned`], [`Waiting`] out);
//! - `systems`: the Sync / Step / Writeback systems.

mod components;
mod goals;
mod joints;
pub(crate) mod systems;

pub use components::{
    PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest, Replanned, RobotLocalPlanner,
    RobotPlayback, RobotState, VisualObstacle, Waiting,
};
pub use goals::GoalPicker;
pub use joints::{JointKind, RobotJoint, TipChain};
