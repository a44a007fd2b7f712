//! Avatars: idle head motion from a roadmap's idle model, look-at interruptions, messages.

use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::idle::{IdleCursor, IdleModel, LookAt, Personality, Phase, Sample};
use visual_roadmap::imageset::pose::{ParamKind, PoseParam};

use crate::VisualRoadmapSettings;
use crate::loader::RoadmapAsset;

/// Which pose parameter drives one head angle, with its sign and limits.
#[derive(Reflect, Debug, Clone, PartialEq)]
pub struct GazeAxis {
    /// The roadmap's pose column, e.g. `yaw_deg` (unit from the suffix: `_deg`, `_rad`;
    /// a linear column is taken as radians).
    pub param: String,
    /// +1 or -1: multiplies the column's value (use -1 when the set's convention is mirrored).
    /// Default: `1.0`.
    pub sign: f32,
    /// Smallest angle written, in degrees (after `sign`). Default: `-90.0`.
    pub min_deg: f32,
    /// Largest angle written, in degrees (after `sign`). Default: `90.0`.
    pub max_deg: f32,
}

impl GazeAxis {
    /// An axis on column `param`, sign +1, limits +-90 degrees.
    pub fn new(param: impl Into<String>) -> GazeAxis {
        GazeAxis {
            param: param.into(),
            sign: 1.0,
            min_deg: -90.0,
            max_deg: 90.0,
        }
    }

    /// The written angle in radians for a column value, clamped to the limits.
    fn radians(&self, kind: ParamKind, value: f64) -> f32 {
        let rad = crate::to_radians(kind, value) as f32 * self.sign;
        let (lo, hi) = (self.min_deg.to_radians(), self.max_deg.to_radians());
        if lo <= hi { rad.clamp(lo, hi) } else { rad }
    }

    /// The column value that gives `rad` (the inverse of `radians`, without limits).
    fn column_value(&self, kind: ParamKind, rad: f32) -> f64 {
        let sign = if self.sign == 0.0 { 1.0 } else { self.sign };
        let v = (rad / sign) as f64;
        match kind {
            ParamKind::Degrees => v.to_degrees(),
            _ => v,
        }
    }
}

/// Idle "working at a desk" head motion on an avatar (thesis ch. 6).
///
/// The head entity's `Transform.rotation` is set each frame to
/// `rest * Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0)`: yaw about +Y (positive turns
/// the -Z forward towards -X, i.e. left), pitch about +X (positive looks up), both from the
/// roadmap's pose columns (the office set's `yaw_deg`, `pitch_deg`). A missing column counts
/// as 0. Changing the component restarts the cursor.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
pub struct IdleHeadMotion {
    /// The baked roadmap (must have semantics, i.e. baked with labels).
    pub roadmap: Handle<RoadmapAsset>,
    /// The avatar's seed: same seed, roadmap, personality and frame times => same motion.
    pub seed: u64,
    /// Speed / dwell / amplitude scales. Default: `Personality::from_seed(seed)`.
    #[reflect(ignore)]
    pub personality: Personality,
    /// The entity whose rotation is written. Default: `None` (this entity).
    pub head: Option<Entity>,
    /// Rotation of the head at yaw = pitch = 0 (the model's rest orientation). Default:
    /// identity.
    pub rest: Quat,
    /// Yaw column and limits. Default: `yaw_deg`, +-90 degrees.
    pub yaw: GazeAxis,
    /// Pitch column and limits. Default: `pitch_deg`, +-90 degrees.
    pub pitch: GazeAxis,
}

impl IdleHeadMotion {
    /// Idle motion on `roadmap` with `seed`, the seed's personality and the office axes.
    pub fn new(roadmap: Handle<RoadmapAsset>, seed: u64) -> IdleHeadMotion {
        IdleHeadMotion {
            roadmap,
            seed,
            personality: Personality::from_seed(seed),
            head: None,
            rest: Quat::IDENTITY,
            yaw: GazeAxis::new("yaw_deg"),
            pitch: GazeAxis::new("pitch_deg"),
        }
    }
}

/// The playback state the plugin keeps per avatar (inserted once the roadmap is loaded).
#[derive(Component, Debug, Clone)]
pub struct IdleHeadState {
    cursor: IdleCursor,
    asset: AssetId<RoadmapAsset>,
    /// Fingerprint of the model the cursor is on (a reload to an identical model is a no-op).
    fingerprint: u64,
    yaw: Option<(usize, ParamKind)>,
    pitch: Option<(usize, ParamKind)>,
    sample: Option<Sample>,
    category: u16,
}

impl IdleHeadState {
    /// The core cursor (its stats, personality).
    pub fn cursor(&self) -> &IdleCursor {
        &self.cursor
    }

    /// This frame's sample (`None` before the first step).
    pub fn sample(&self) -> Option<&Sample> {
        self.sample.as_ref()
    }

    /// The head angles `(yaw, pitch)` in radians written this frame, limits applied.
    pub fn angles(&self, motion: &IdleHeadMotion) -> (f32, f32) {
        let Some(pose) = self.sample.as_ref().and_then(|s| s.pose) else {
            return (0.0, 0.0);
        };
        let v = pose.as_slice();
        let ang = |ax: &GazeAxis, col: Option<(usize, ParamKind)>| match col {
            Some((i, kind)) if i < v.len() => ax.radians(kind, v[i]),
            _ => 0.0,
        };
        (ang(&motion.yaw, self.yaw), ang(&motion.pitch, self.pitch))
    }

    /// The rotation written to the head this frame.
    pub fn rotation(&self, motion: &IdleHeadMotion) -> Quat {
        let (yaw, pitch) = self.angles(motion);
        motion.rest * Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0)
    }
}

fn column(params: &[PoseParam], name: &str) -> Option<(usize, ParamKind)> {
    params
        .iter()
        .position(|p| p.name == name)
        .map(|i| (i, params[i].kind))
}

/// Marks an avatar whose roadmap loaded without semantics (warned once; removed when the
/// component changes to a roadmap that has them).
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct NoIdleModel;

/// What to look at.
#[derive(Debug, Clone, PartialEq)]
pub enum GazeTarget {
    /// A pose in the roadmap's column order.
    Pose(Vec<f64>),
    /// A node of the roadmap.
    Node(NodeId),
    /// A world-space point (needs the head's `GlobalTransform`).
    Point(Vec3),
    /// An entity's world position (needs its and the head's `GlobalTransform`).
    Entity(Entity),
}

/// Interrupts an avatar's idling: turn to the target, hold for `hold_secs`, then resume.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct LookAtRequest {
    /// The avatar (the entity with [`IdleHeadMotion`]).
    pub entity: Entity,
    /// What to look at.
    pub target: GazeTarget,
    /// How long to hold the gaze there, in seconds (>= 0).
    pub hold_secs: f64,
}

/// An avatar's gaze moved to another category (sent when a shift starts).
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct GazeShifted {
    /// The avatar.
    pub entity: Entity,
    /// Category index before (into `IdleModel::categories`).
    pub from: u16,
    /// Category index shifted to.
    pub to: u16,
}

/// A look-at request could not be followed (target unreachable on the roadmap, or invalid:
/// the reason is logged); the avatar goes on idling.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetUnreachable {
    /// The avatar.
    pub entity: Entity,
}

/// The idle model of a loaded asset, or why there is none.
fn model_of(assets: &Assets<RoadmapAsset>, id: AssetId<RoadmapAsset>) -> Option<&IdleModel> {
    assets.get(id)?.idle.as_ref()
}

/// What `bind_cursors` reads of an avatar.
type AvatarBinding = (
    Entity,
    Ref<'static, IdleHeadMotion>,
    Option<&'static IdleHeadState>,
    Has<NoIdleModel>,
);

/// Sync: builds a cursor for each new or changed [`IdleHeadMotion`] whose roadmap is loaded.
pub(crate) fn bind_cursors(
    mut commands: Commands,
    assets: Res<Assets<RoadmapAsset>>,
    avatars: Query<AvatarBinding>,
) {
    for (entity, motion, state, no_model) in &avatars {
        let id = motion.roadmap.id();
        let bound = state.is_some_and(|s| s.asset == id) || no_model;
        if bound && !motion.is_changed() {
            continue;
        }
        let Some(asset) = assets.get(id) else {
            continue;
        };
        let Some(model) = asset.idle.as_ref() else {
            warn!(
                "entity {entity}: roadmap {:?} has no semantics, so no idle motion; bake it with --label-views",
                motion.roadmap.path()
            );
            commands
                .entity(entity)
                .remove::<IdleHeadState>()
                .insert(NoIdleModel);
            continue;
        };
        commands.entity(entity).remove::<NoIdleModel>();
        let params = model.pose_params();
        commands.entity(entity).insert(IdleHeadState {
            cursor: IdleCursor::new(model, motion.seed, motion.personality),
            asset: id,
            fingerprint: model.fingerprint(),
            yaw: column(params, &motion.yaw.param),
            pitch: column(params, &motion.pitch.param),
            sample: None,
            category: u16::MAX,
        });
    }
}

/// Sync: on hot reload (`AssetEvent::Modified`) cursors rebind to the new model, continuing
/// from the node nearest their pose (a short settling shift, no jump).
pub(crate) fn rebind_on_reload(
    mut events: MessageReader<AssetEvent<RoadmapAsset>>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<(&IdleHeadMotion, &mut IdleHeadState)>,
) {
    for event in events.read() {
        let AssetEvent::Modified { id } = *event else {
            continue;
        };
        let Some(model) = model_of(&assets, id) else {
            continue;
        };
        for (motion, mut state) in &mut avatars {
            if state.asset != id {
                continue;
            }
            let params = model.pose_params();
            state.yaw = column(params, &motion.yaw.param);
            state.pitch = column(params, &motion.pitch.param);
            // `advance` may already have rebound (the asset changed before its event).
            if state.fingerprint != model.fingerprint() {
                state.cursor.rebind(model);
                state.fingerprint = model.fingerprint();
            }
        }
    }
}

/// Yaw and pitch in radians (the plugin's convention: forward -Z, yaw about +Y positive
/// left, pitch about +X positive up) that point the head at `point`, seen from `eye` in a
/// frame whose world rotation is `frame`.
pub fn gaze_angles_towards(eye: Vec3, frame: Quat, point: Vec3) -> Option<(f32, f32)> {
    let d = frame.inverse() * (point - eye);
    if !d.is_finite() || d.length_squared() < 1e-12 {
        return None;
    }
    let yaw = (-d.x).atan2(-d.z);
    let pitch = d.y.atan2((d.x * d.x + d.z * d.z).sqrt());
    Some((yaw, pitch))
}

/// Step: applies [`LookAtRequest`]s through the cursor's `look_at_*`.
pub(crate) fn apply_look_at(
    mut requests: MessageReader<LookAtRequest>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<(&IdleHeadMotion, &mut IdleHeadState)>,
    globals: Query<(&GlobalTransform, Option<&Transform>)>,
    mut unreachable: MessageWriter<TargetUnreachable>,
) {
    for req in requests.read() {
        let Ok((motion, mut state)) = avatars.get_mut(req.entity) else {
            warn!(
                "look-at request for entity {} which has no loaded IdleHeadMotion",
                req.entity
            );
            continue;
        };
        let Some(model) = model_of(&assets, state.asset) else {
            continue;
        };
        let head = motion.head.unwrap_or(req.entity);
        let point = match &req.target {
            GazeTarget::Point(p) => Some(*p),
            GazeTarget::Entity(e) => globals.get(*e).ok().map(|(g, _)| g.translation()),
            _ => None,
        };
        let result = match &req.target {
            GazeTarget::Node(node) => state.cursor.look_at_node(model, *node, req.hold_secs),
            GazeTarget::Pose(pose) => state.cursor.look_at_pose(model, pose, req.hold_secs),
            GazeTarget::Point(_) | GazeTarget::Entity(_) => {
                let angles = match (point, globals.get(head)) {
                    (Some(p), Ok((g, local))) => {
                        let (_, world_rot, eye) = g.to_scale_rotation_translation();
                        // The frame the rest rotation lives in: the head's parent.
                        let parent =
                            world_rot * local.map_or(Quat::IDENTITY, |t| t.rotation).inverse();
                        gaze_angles_towards(eye, parent * motion.rest, p)
                    }
                    _ => None,
                };
                match angles {
                    Some((yaw, pitch)) => {
                        let mut pose: Vec<f64> = state
                            .sample
                            .and_then(|s| s.pose)
                            .map(|p| p.as_slice().to_vec())
                            .unwrap_or_else(|| vec![0.0; model.pose_params().len()]);
                        if let Some((i, kind)) = state.yaw.filter(|(i, _)| *i < pose.len()) {
                            pose[i] = motion.yaw.column_value(kind, yaw);
                        }
                        if let Some((i, kind)) = state.pitch.filter(|(i, _)| *i < pose.len()) {
                            pose[i] = motion.pitch.column_value(kind, pitch);
                        }
                        state.cursor.look_at_pose(model, &pose, req.hold_secs)
                    }
                    None => {
                        warn!(
                            "look-at for entity {}: the target or the head {head} has no GlobalTransform (or they coincide)",
                            req.entity
                        );
                        unreachable.write(TargetUnreachable { entity: req.entity });
                        continue;
                    }
                }
            }
        };
        match result {
            Ok(LookAt::Started { .. }) => {}
            Ok(LookAt::Unreachable { .. }) => {
                unreachable.write(TargetUnreachable { entity: req.entity });
            }
            Err(e) => {
                warn!("look-at request for entity {}: {e}", req.entity);
                unreachable.write(TargetUnreachable { entity: req.entity });
            }
        }
    }
}

/// Step: advances every cursor by the frame time and reports gaze shifts.
pub(crate) fn advance_cursors(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<(Entity, &mut IdleHeadState)>,
    mut shifted: MessageWriter<GazeShifted>,
) {
    let Some(dt) = settings.frame_dt(time.delta_secs_f64()) else {
        return;
    };
    for (entity, mut state) in &mut avatars {
        let Some(model) = model_of(&assets, state.asset) else {
            continue;
        };
        let state = &mut *state;
        let sample = state.cursor.advance(model, dt);
        state.fingerprint = model.fingerprint();
        if state.category != u16::MAX
            && sample.category != state.category
            && sample.phase == Phase::Shifting
        {
            shifted.write(GazeShifted {
                entity,
                from: state.category,
                to: sample.category,
            });
        }
        if state.category == u16::MAX || sample.category != state.category {
            state.category = sample.category;
        }
        state.sample = Some(sample);
    }
}

/// Writeback: head rotations from this frame's samples.
pub(crate) fn write_head_rotation(
    avatars: Query<(Entity, &IdleHeadMotion, &IdleHeadState)>,
    mut transforms: Query<&mut Transform>,
) {
    for (entity, motion, state) in &avatars {
        if state.sample.is_none() {
            continue;
        }
        let head = motion.head.unwrap_or(entity);
        if let Ok(mut t) = transforms.get_mut(head) {
            t.rotation = state.rotation(motion);
        }
    }
}
