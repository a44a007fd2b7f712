//! Joints: how a joint entity follows its pose column, and the forward kinematics of a
//! robot's tip.

use bevy::prelude::*;
use visual_roadmap::imageset::pose::ParamKind;
use visual_roadmap::roadmap::Roadmap;

use super::components::{RobotPlayback, RobotState};
use crate::to_radians;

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
            t.rotation = Quat::from_axis_angle(axis, to_radians(column, value) as f32);
        }
        t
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
