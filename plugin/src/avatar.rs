//! Avatars: idle head motion from a roadmap's idle model, look-at interruptions, messages.

use bevy::prelude::*;
use visual_roadmap::NodeId;
use visual_roadmap::idle::{IdleCursor, IdleError, IdleModel, LookAt, Personality, Phase, Sample};
use visual_roadmap::imageset::pose::{ParamKind, PoseParam};

use crate::VisualRoadmapSettings;
use crate::loader::RoadmapAsset;
use crate::lod::{CrowdHidden, CrowdLodFrame, LodSchedule};

/// Which pose parameter drives one head angle, with its sign and limits.
#[derive(Reflect, Debug, Clone, PartialEq)]
pub struct GazeAxis {
    /// The roadmap's pose column, e.g. `yaw_deg` (unit from the suffix: `_deg`, `_rad`;
    /// a linear column is taken as radians).
    pub param: String,
    /// +1 or -1: multiplies the column's value (use -1 when the set's convention is mirrored).
    /// Default: `1.0`.
    pub sign: f32,
    /// Smallest angle written, in degrees (after `sign`). Default: `None`, the roadmap's own
    /// range (the column's limits, else the smallest value of its nodes; none for a
    /// wrapping column), so the written angle always matches the image shown.
    pub min_deg: Option<f32>,
    /// Largest angle written, in degrees (after `sign`). Default: `None`, the roadmap's own
    /// range.
    pub max_deg: Option<f32>,
}

impl GazeAxis {
    /// An axis on column `param`, sign +1, limited to the roadmap's own range.
    pub fn new(param: impl Into<String>) -> GazeAxis {
        GazeAxis {
            param: param.into(),
            sign: 1.0,
            min_deg: None,
            max_deg: None,
        }
    }

    /// The axis with another sign (+1 or -1).
    pub fn with_sign(mut self, sign: f32) -> GazeAxis {
        self.sign = sign;
        self
    }

    /// The axis limited to `min_deg..=max_deg` (degrees, after `sign`): narrower than the
    /// roadmap's range, the written angle stops at the limit while the image goes on
    /// ([`IdleHeadState::clamped`]).
    pub fn with_limits(mut self, min_deg: f32, max_deg: f32) -> GazeAxis {
        self.min_deg = Some(min_deg);
        self.max_deg = Some(max_deg);
        self
    }

    /// The written angle in radians for a column value, clamped to the limits (`range`:
    /// the roadmap's own, in written radians), and whether the limits changed it.
    fn radians(&self, kind: ParamKind, value: f64, range: Option<(f32, f32)>) -> (f32, bool) {
        let rad = crate::to_radians(kind, value) as f32 * self.sign;
        let (lo, hi) = self.limits(range);
        if lo <= hi {
            let c = rad.clamp(lo, hi);
            (c, (c - rad).abs() > CLAMP_TOLERANCE_RAD)
        } else {
            (rad, false)
        }
    }

    /// The limits in written radians: the set ones, else the roadmap's `range`, else none.
    fn limits(&self, range: Option<(f32, f32)>) -> (f32, f32) {
        let (rlo, rhi) = range.unwrap_or((f32::NEG_INFINITY, f32::INFINITY));
        (
            self.min_deg.map_or(rlo, f32::to_radians),
            self.max_deg.map_or(rhi, f32::to_radians),
        )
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

/// How far (radians) a limit may cut an angle before the frame counts as clamped: rounding
/// of the eased interpolation between two nodes at the range's edge is not clamping.
const CLAMP_TOLERANCE_RAD: f32 = 1e-5;

/// An avatar's bound pose column: index, kind, and the roadmap's range of its written angle
/// in radians (`None` for a wrapping or unknown column).
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisColumn {
    index: usize,
    kind: ParamKind,
    range: Option<(f32, f32)>,
    /// The axis's sign and limits (written radians) when it was bound: the per-frame pass
    /// reads them here, beside the cursor, instead of from the avatar's `IdleHeadMotion`
    /// (a change to which rebinds).
    sign: f32,
    limits: (f32, f32),
}

impl AxisColumn {
    /// [`GazeAxis::radians`] with the sign and limits bound here.
    fn radians(&self, value: f64) -> (f32, bool) {
        let rad = crate::to_radians(self.kind, value) as f32 * self.sign;
        let (lo, hi) = self.limits;
        if lo <= hi {
            let c = rad.clamp(lo, hi);
            (c, (c - rad).abs() > CLAMP_TOLERANCE_RAD)
        } else {
            (rad, false)
        }
    }
}

/// The column of `axis` in the roadmap, with the range of its written angle: the column's
/// limits, else the span of its node values; none for a wrapping column.
fn axis_column(params: &[PoseParam], poses: Option<&[f64]>, axis: &GazeAxis) -> Option<AxisColumn> {
    let index = params.iter().position(|p| p.name == axis.param)?;
    let param = &params[index];
    let kind = param.kind;
    let span = if param.wraps {
        None
    } else if let Some([lo, hi]) = param.limits {
        Some((lo, hi))
    } else {
        poses.filter(|_| !params.is_empty()).and_then(|v| {
            let col = v.iter().skip(index).step_by(params.len()).copied();
            col.fold(None, |acc: Option<(f64, f64)>, x| {
                Some(acc.map_or((x, x), |(a, b)| (a.min(x), b.max(x))))
            })
        })
    };
    let range = span.map(|(lo, hi)| {
        let (a, b) = (
            crate::to_radians(kind, lo) as f32 * axis.sign,
            crate::to_radians(kind, hi) as f32 * axis.sign,
        );
        (a.min(b), a.max(b))
    });
    Some(AxisColumn {
        index,
        kind,
        range,
        sign: axis.sign,
        limits: axis.limits(range),
    })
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
#[require(Transform)]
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
    /// Yaw column and limits. Default: `yaw_deg`, the roadmap's own range.
    pub yaw: GazeAxis,
    /// Pitch column and limits. Default: `pitch_deg`, the roadmap's own range.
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

    /// The motion written to another entity's rotation (the head, a child of the avatar).
    pub fn with_head(mut self, head: Entity) -> IdleHeadMotion {
        self.head = Some(head);
        self
    }

    /// The head's rotation at yaw = pitch = 0.
    pub fn with_rest(mut self, rest: Quat) -> IdleHeadMotion {
        self.rest = rest;
        self
    }

    /// Another personality (speed, dwell, amplitude scales) than the seed's.
    pub fn with_personality(mut self, personality: Personality) -> IdleHeadMotion {
        self.personality = personality;
        self
    }

    /// Another yaw axis (column, sign, limits).
    pub fn with_yaw(mut self, yaw: GazeAxis) -> IdleHeadMotion {
        self.yaw = yaw;
        self
    }

    /// Another pitch axis (column, sign, limits).
    pub fn with_pitch(mut self, pitch: GazeAxis) -> IdleHeadMotion {
        self.pitch = pitch;
        self
    }
}

/// The playback state the plugin keeps per avatar (inserted once the roadmap is loaded).
///
/// For inspectors it mirrors what the avatar does this frame (reflected, read-only: the
/// plugin overwrites it every frame): the node shown, the category's name, the written yaw
/// and pitch in degrees, whether a limit cut them, whether a look-at is under way and
/// whether its target lies beyond the range of motion. The core cursor is not reflected.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component, Debug)]
#[reflect(from_reflect = false)]
pub struct IdleHeadState {
    node: NodeId,
    category_name: String,
    yaw_deg: f32,
    pitch_deg: f32,
    clamped: bool,
    looking_at: bool,
    look_at_clamped: bool,
    /// The crowd LOD's update period (frames; 1: every frame).
    period: u32,
    /// Whether the cursor stepped this frame (false on a frame the crowd LOD skipped).
    updated: bool,
    #[reflect(ignore)]
    cursor: IdleCursor,
    #[reflect(ignore)]
    asset: AssetId<RoadmapAsset>,
    /// Fingerprint of the model the cursor is on (a reload to an identical model is a no-op).
    #[reflect(ignore)]
    fingerprint: u64,
    #[reflect(ignore)]
    yaw: Option<AxisColumn>,
    #[reflect(ignore)]
    pitch: Option<AxisColumn>,
    #[reflect(ignore)]
    sample: Option<Sample>,
    #[reflect(ignore)]
    category: u16,
    #[reflect(ignore)]
    tracking: Option<Tracking>,
}

/// This frame's written yaw and pitch (degrees) of an avatar, `None` before its first step:
/// the one per-frame field of the idle motion a rig reads ([`crate::AvatarRig`]), in a small
/// component of its own (written beside [`IdleHeadState`] while that is hot), so the rig pass
/// reads 12 bytes of its due avatars instead of their playback state.
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct IdleGaze(pub(crate) Option<[f32; 2]>);

/// The crowd LOD's per-avatar fields of the idle motion, the only ones the every-frame pass
/// reads of an avatar not due this frame, and the head rotation last written (the
/// writeback's, so a skipped frame costs no trigonometry).
#[derive(Component, Debug, Clone, Copy)]
pub(crate) struct IdleLodSlot {
    /// When the cursor steps next and last stepped.
    schedule: LodSchedule,
    /// Whether the cursor stepped this frame.
    stepped: bool,
    /// Whether something else (a clip) wrote the head since the writeback did: skipped
    /// frames put the last rotation back.
    animated: bool,
    /// The head rotation last written, `None` before the first.
    written: Option<Quat>,
    /// The last step's head angles (yaw, pitch; radians, the limits applied), for the
    /// writeback.
    angles: (f32, f32),
}

impl Default for IdleLodSlot {
    fn default() -> IdleLodSlot {
        IdleLodSlot {
            schedule: LodSchedule::default(),
            stepped: false,
            animated: false,
            written: None,
            angles: (0.0, 0.0),
        }
    }
}

/// What a [`LookAtTarget`] avatar remembers between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tracking {
    /// The entity tracked.
    target: Entity,
    /// The target's unclamped written angles last frame.
    prev: Option<(f32, f32)>,
    /// Their rate, radians per second (smoothed).
    rate: (f32, f32),
    /// The node the current aim goes to.
    goal: Option<NodeId>,
}

impl IdleHeadState {
    /// The crowd LOD's update period of this avatar (frames; 1: every frame; see
    /// [`CrowdLod`](crate::CrowdLod)).
    pub fn period(&self) -> u32 {
        self.period
    }

    /// Whether the cursor stepped this frame (false on a frame the crowd LOD skipped: the
    /// state, its sample and the head keep the last step's).
    pub fn updated(&self) -> bool {
        self.updated
    }

    /// The core cursor (its stats, personality).
    pub fn cursor(&self) -> &IdleCursor {
        &self.cursor
    }

    /// This frame's sample (`None` before the first step).
    pub fn sample(&self) -> Option<&Sample> {
        self.sample.as_ref()
    }

    /// The node shown this frame (its image is the one to display).
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// The name of the category looked at (or shifted to) this frame, e.g. `screen`
    /// (`""` before the first step).
    pub fn category_name(&self) -> &str {
        &self.category_name
    }

    /// The category's index (into `IdleModel::categories()`), `None` before the first step.
    pub fn category(&self) -> Option<u16> {
        (self.category != u16::MAX).then_some(self.category)
    }

    /// The written yaw and pitch this frame, in degrees.
    pub fn angles_deg(&self) -> (f32, f32) {
        (self.yaw_deg, self.pitch_deg)
    }

    /// Whether a look-at (a request or a [`LookAtTarget`]) is under way: turning to it or
    /// holding on it.
    pub fn looking_at(&self) -> bool {
        self.looking_at
    }

    /// Whether the current look-at's target lies beyond the roadmap's range of motion (the
    /// avatar turned as far as it goes).
    pub fn look_at_clamped(&self) -> bool {
        self.look_at_clamped
    }

    /// Whether this frame's written angles were cut by the axes' limits (only when
    /// [`GazeAxis::with_limits`] set limits narrower than the roadmap's range: by default
    /// the head follows every image).
    pub fn clamped(&self) -> bool {
        self.clamped
    }

    /// The head angles `(yaw, pitch)` in radians written this frame, limits applied.
    pub fn angles(&self, motion: &IdleHeadMotion) -> (f32, f32) {
        let (yaw, pitch, _) = self.limited_angles(motion);
        (yaw, pitch)
    }

    /// The angles and whether a limit cut either, with the axes' sign and limits as bound
    /// (what `limited_angles` gives for the motion the cursor was bound to, without reading
    /// it: the per-frame pass).
    fn bound_angles(&self) -> (f32, f32, bool) {
        let Some(pose) = self.sample.as_ref().and_then(|s| s.pose) else {
            return (0.0, 0.0, false);
        };
        let v = pose.as_slice();
        let ang = |col: Option<AxisColumn>| match col {
            Some(c) if c.index < v.len() => c.radians(v[c.index]),
            _ => (0.0, false),
        };
        let (yaw, cy) = ang(self.yaw);
        let (pitch, cp) = ang(self.pitch);
        (yaw, pitch, cy || cp)
    }

    /// The angles and whether a limit cut either.
    fn limited_angles(&self, motion: &IdleHeadMotion) -> (f32, f32, bool) {
        let Some(pose) = self.sample.as_ref().and_then(|s| s.pose) else {
            return (0.0, 0.0, false);
        };
        let v = pose.as_slice();
        let ang = |ax: &GazeAxis, col: Option<AxisColumn>| match col {
            Some(c) if c.index < v.len() => ax.radians(c.kind, v[c.index], c.range),
            _ => (0.0, false),
        };
        let (yaw, cy) = ang(&motion.yaw, self.yaw);
        let (pitch, cp) = ang(&motion.pitch, self.pitch);
        (yaw, pitch, cy || cp)
    }

    /// The rotation written to the head this frame.
    pub fn rotation(&self, motion: &IdleHeadMotion) -> Quat {
        let (yaw, pitch) = self.angles(motion);
        motion.rest * Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0)
    }

    /// The axes' columns on `asset`'s roadmap.
    fn bind_axes(&mut self, motion: &IdleHeadMotion, asset: &RoadmapAsset) {
        let (params, poses) = (asset.roadmap.pose_params(), asset.roadmap.poses());
        self.yaw = axis_column(params, poses, &motion.yaw);
        self.pitch = axis_column(params, poses, &motion.pitch);
    }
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

/// An avatar's gaze moved to another category (sent when a shift starts). A message, and an
/// entity event on the avatar for observers (`.observe(|ev: On<GazeShifted>| ..)`).
#[derive(Message, EntityEvent, Debug, Clone, PartialEq, Eq)]
pub struct GazeShifted {
    /// The avatar.
    pub entity: Entity,
    /// Category index before (into `IdleModel::categories`).
    pub from: u16,
    /// Category index shifted to.
    pub to: u16,
    /// The name of category `from`, e.g. `screen`.
    pub from_name: String,
    /// The name of category `to`.
    pub to_name: String,
}

/// An avatar's roadmap is loaded and its idle motion bound (sent once per binding: on spawn
/// once the asset loads, and when the component changes). Look-at requests sent before it
/// were queued and apply now. A message, and an entity event on the avatar.
#[derive(Message, EntityEvent, Debug, Clone, Copy, PartialEq, Eq)]
pub struct AvatarReady {
    /// The avatar.
    pub entity: Entity,
}

/// A look-at request was followed: the avatar turns towards `node` and holds there. A
/// message, and an entity event on the avatar.
#[derive(Message, EntityEvent, Debug, Clone, Copy, PartialEq, Eq)]
pub struct LookAtStarted {
    /// The avatar.
    pub entity: Entity,
    /// The node looked at (nearest the target).
    pub node: NodeId,
    /// The target lies beyond the roadmap's range of motion (e.g. straight behind): the
    /// avatar turns as far as the roadmap goes, towards the node nearest the target.
    pub clamped: bool,
}

/// A look-at request could not be followed (target unreachable on the roadmap, or invalid:
/// the reason is logged); the avatar goes on idling. A message, and an entity event on the
/// avatar.
#[derive(Message, EntityEvent, Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetUnreachable {
    /// The avatar.
    pub entity: Entity,
}

/// Tracks an entity: the avatar keeps looking at `.0`'s world position, re-aiming with the
/// idle motion's eased shifts (each aimed where the target will be when it ends), and turns
/// as far as the roadmap goes when the target moves beyond the range of motion. Remove the
/// component to resume idling. Needs the target's and the head's `GlobalTransform`.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Eq)]
#[reflect(Component, Debug)]
pub struct LookAtTarget(pub Entity);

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

/// The avatars `bind_cursors` looks at: not bound yet, changed, or changed earlier to a
/// roadmap still loading (a bound, unchanged avatar is not visited: a crowd's frame does not
/// read every avatar's state to find none to bind).
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct BindCandidates<'w, 's> {
    unbound: Query<'w, 's, Entity, (With<IdleHeadMotion>, Without<IdleHeadState>)>,
    changed: Query<'w, 's, Entity, (With<IdleHeadState>, Changed<IdleHeadMotion>)>,
    /// Bound avatars whose motion changed to a roadmap not loaded yet (they idle on the old
    /// one meanwhile).
    waiting: Local<'s, Vec<Entity>>,
    /// This frame's candidates (reused).
    list: Local<'s, Vec<Entity>>,
}

/// Sync: builds a cursor for each new or changed [`IdleHeadMotion`] whose roadmap is loaded.
pub(crate) fn bind_cursors(
    mut commands: Commands,
    assets: Res<Assets<RoadmapAsset>>,
    avatars: Query<AvatarBinding>,
    mut candidates: BindCandidates,
    mut ready: MessageWriter<AvatarReady>,
) {
    let c = &mut candidates;
    let mut list = std::mem::take(&mut *c.list);
    list.clear();
    list.extend(c.unbound.iter());
    list.extend(c.changed.iter());
    let (changed, unbound) = (&c.changed, &c.unbound);
    list.extend(
        c.waiting
            .drain(..)
            .filter(|e| !changed.contains(*e) && !unbound.contains(*e)),
    );
    for &entity in &list {
        let Ok((entity, motion, state, no_model)) = avatars.get(entity) else {
            continue;
        };
        let id = motion.roadmap.id();
        let bound = state.is_some_and(|s| s.asset == id) || no_model;
        if bound && !motion.is_changed() {
            continue;
        }
        let Some(asset) = assets.get(id) else {
            if state.is_some() {
                c.waiting.push(entity);
            }
            continue;
        };
        let Some(model) = asset.idle.as_ref() else {
            warn!(
                "entity {entity}: roadmap {:?} has no semantics, so no idle motion; bake it with --label-views",
                motion.roadmap.path()
            );
            commands
                .entity(entity)
                .remove::<(IdleHeadState, IdleGaze, IdleLodSlot)>()
                .insert(NoIdleModel);
            continue;
        };
        commands.entity(entity).remove::<NoIdleModel>();
        let mut state = IdleHeadState {
            node: 0,
            category_name: String::new(),
            yaw_deg: 0.0,
            pitch_deg: 0.0,
            clamped: false,
            looking_at: false,
            look_at_clamped: false,
            period: 1,
            updated: false,
            cursor: IdleCursor::new(model, motion.seed, motion.personality),
            asset: id,
            fingerprint: model.fingerprint(),
            yaw: None,
            pitch: None,
            sample: None,
            category: u16::MAX,
            tracking: None,
        };
        state.bind_axes(&motion, asset);
        commands
            .entity(entity)
            .insert((state, IdleGaze(None), IdleLodSlot::default()));
        ready.write(AvatarReady { entity });
        commands.trigger(AvatarReady { entity });
    }
    *c.list = list;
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
        let Some(asset) = assets.get(id) else {
            continue;
        };
        let Some(model) = asset.idle.as_ref() else {
            continue;
        };
        for (motion, mut state) in &mut avatars {
            if state.asset != id {
                continue;
            }
            state.bind_axes(motion, asset);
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

/// Why a look-at could not start (logged by the caller).
enum LookAtFailure {
    /// The target has no world position, or the head none (or they coincide).
    NoTransform,
    /// The core refused the request (bad node, pose length, hold).
    Core(IdleError),
}

/// The head's look-at frame: `(eye, frame rotation)` of `head` (its parent's world rotation
/// times `rest`), from the propagated transforms.
fn head_frame(
    motion: &IdleHeadMotion,
    head: Entity,
    globals: &Query<(&GlobalTransform, Option<&Transform>)>,
) -> Option<(Vec3, Quat)> {
    let (g, local) = globals.get(head).ok()?;
    let (_, world_rot, eye) = g.to_scale_rotation_translation();
    // The frame the rest rotation lives in: the head's parent.
    let parent = world_rot * local.map_or(Quat::IDENTITY, |t| t.rotation).inverse();
    Some((eye, parent * motion.rest))
}

/// The written angles `(yaw, pitch)` (radians) towards a world point, clamped to the axes'
/// limits, and whether the limits cut them (the point lies beyond the range of motion).
fn angles_towards(
    motion: &IdleHeadMotion,
    state: &IdleHeadState,
    frame: (Vec3, Quat),
    point: Vec3,
) -> Option<(f32, f32, bool)> {
    let (yaw, pitch) = gaze_angles_towards(frame.0, frame.1, point)?;
    let cut = |ax: &GazeAxis, col: Option<AxisColumn>, a: f32| {
        let (lo, hi) = ax.limits(col.and_then(|c| c.range));
        if lo <= hi {
            let c = a.clamp(lo, hi);
            (c, (c - a).abs() > CLAMP_TOLERANCE_RAD)
        } else {
            (a, false)
        }
    };
    let (y, cy) = cut(&motion.yaw, state.yaw, yaw);
    let (p, cp) = cut(&motion.pitch, state.pitch, pitch);
    Some((y, p, cy || cp))
}

/// The pose (roadmap column order) with the axes' columns set to `(yaw, pitch)` (written
/// radians), the other columns from the current sample.
fn pose_with_angles(
    motion: &IdleHeadMotion,
    state: &IdleHeadState,
    model: &IdleModel,
    yaw: f32,
    pitch: f32,
) -> Vec<f64> {
    let mut pose: Vec<f64> = state
        .sample
        .and_then(|s| s.pose)
        .map(|p| p.as_slice().to_vec())
        .unwrap_or_else(|| vec![0.0; model.pose_params().len()]);
    if let Some(c) = state.yaw.filter(|c| c.index < pose.len()) {
        pose[c.index] = motion.yaw.column_value(c.kind, yaw);
    }
    if let Some(c) = state.pitch.filter(|c| c.index < pose.len()) {
        pose[c.index] = motion.pitch.column_value(c.kind, pitch);
    }
    pose
}

/// Whether a pose's axis columns lie beyond the axes' limits.
fn pose_beyond_limits(motion: &IdleHeadMotion, state: &IdleHeadState, pose: &[f64]) -> bool {
    let beyond = |ax: &GazeAxis, col: Option<AxisColumn>| match col {
        Some(c) if c.index < pose.len() => ax.radians(c.kind, pose[c.index], c.range).1,
        _ => false,
    };
    beyond(&motion.yaw, state.yaw) || beyond(&motion.pitch, state.pitch)
}

/// Starts a look-at on the avatar's cursor; `(outcome, clamped)`.
fn start_look_at(
    avatar: Entity,
    motion: &IdleHeadMotion,
    state: &mut IdleHeadState,
    model: &IdleModel,
    target: &GazeTarget,
    hold_secs: f64,
    globals: &Query<(&GlobalTransform, Option<&Transform>)>,
) -> Result<(LookAt, bool), LookAtFailure> {
    let head = motion.head.unwrap_or(avatar);
    let (result, clamped) = match target {
        GazeTarget::Node(node) => (state.cursor.look_at_node(model, *node, hold_secs), false),
        GazeTarget::Pose(pose) => {
            let clamped = pose_beyond_limits(motion, state, pose);
            (state.cursor.look_at_pose(model, pose, hold_secs), clamped)
        }
        GazeTarget::Point(_) | GazeTarget::Entity(_) => {
            let point = match target {
                GazeTarget::Point(p) => Some(*p),
                GazeTarget::Entity(e) => globals.get(*e).ok().map(|(g, _)| g.translation()),
                _ => None,
            };
            let angles = point
                .zip(head_frame(motion, head, globals))
                .and_then(|(p, f)| angles_towards(motion, state, f, p));
            let Some((yaw, pitch, clamped)) = angles else {
                return Err(LookAtFailure::NoTransform);
            };
            let pose = pose_with_angles(motion, state, model, yaw, pitch);
            (state.cursor.look_at_pose(model, &pose, hold_secs), clamped)
        }
    };
    result.map(|r| (r, clamped)).map_err(LookAtFailure::Core)
}

/// What `apply_look_at` writes.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct LookAtOutcomes<'w, 's> {
    commands: Commands<'w, 's>,
    started: MessageWriter<'w, LookAtStarted>,
    unreachable: MessageWriter<'w, TargetUnreachable>,
}

impl LookAtOutcomes<'_, '_> {
    fn started(&mut self, ev: LookAtStarted) {
        self.started.write(ev);
        self.commands.trigger(ev);
    }

    fn unreachable(&mut self, entity: Entity) {
        let ev = TargetUnreachable { entity };
        self.unreachable.write(ev);
        self.commands.trigger(ev);
    }
}

/// Step: applies [`LookAtRequest`]s through the cursor's `look_at_*`; [`LookAtStarted`]
/// (with `clamped` for a target beyond the range of motion) or [`TargetUnreachable`].
/// Requests for an avatar whose roadmap is still loading are queued (the latest per avatar)
/// and applied once it is bound ([`AvatarReady`]).
pub(crate) fn apply_look_at(
    mut requests: MessageReader<LookAtRequest>,
    mut queued: Local<Vec<LookAtRequest>>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<(&IdleHeadMotion, &mut IdleHeadState)>,
    waiting: Query<Has<NoIdleModel>, With<IdleHeadMotion>>,
    globals: Query<(&GlobalTransform, Option<&Transform>)>,
    mut out: LookAtOutcomes,
) {
    let earlier = std::mem::take(&mut *queued);
    for req in earlier.into_iter().chain(requests.read().cloned()) {
        let entity = req.entity;
        let Ok((motion, mut state)) = avatars.get_mut(entity) else {
            match waiting.get(entity) {
                Ok(false) => {
                    // Still loading: keep the latest request of each avatar.
                    queued.retain(|q| q.entity != entity);
                    queued.push(req);
                }
                Ok(true) => {
                    warn!("look-at request for entity {entity}, whose roadmap has no idle model");
                    out.unreachable(entity);
                }
                Err(_) => warn!("look-at request for entity {entity}, which has no IdleHeadMotion"),
            }
            continue;
        };
        let Some(model) = model_of(&assets, state.asset) else {
            queued.retain(|q| q.entity != entity);
            queued.push(req);
            continue;
        };
        match start_look_at(
            entity,
            motion,
            &mut state,
            model,
            &req.target,
            req.hold_secs,
            &globals,
        ) {
            Ok((LookAt::Started { node }, clamped)) => {
                state.look_at_clamped = clamped;
                out.started(LookAtStarted {
                    entity,
                    node,
                    clamped,
                });
            }
            Ok((LookAt::Unreachable { .. }, _)) => out.unreachable(entity),
            Err(LookAtFailure::NoTransform) => {
                warn!(
                    "look-at for entity {entity}: the target or the head has no GlobalTransform (or they coincide)"
                );
                out.unreachable(entity);
            }
            Err(LookAtFailure::Core(e)) => {
                warn!("look-at request for entity {entity}: {e}");
                out.unreachable(entity);
            }
        }
    }
}

/// A hold long enough to last while a [`LookAtTarget`] is on (re-aims renew it).
const TRACKING_HOLD_SECS: f64 = 1e6;

/// Step: [`LookAtTarget`] avatars re-aim at their target. A new aim starts when the current
/// shift has ended (the avatar holds on its node), aimed where the target will be when the
/// new shift ends (its angular rate times the shift's duration, from the behaviour's shift
/// timing), and only when that is another node. The first aim sends [`LookAtStarted`].
pub(crate) fn track_targets(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<(Entity, &IdleHeadMotion, &LookAtTarget, &mut IdleHeadState)>,
    globals: Query<(&GlobalTransform, Option<&Transform>)>,
    mut out: LookAtOutcomes,
) {
    let dt = settings.frame_dt(time.delta_secs_f64()).unwrap_or(0.0) as f32;
    for (entity, motion, target, mut state) in &mut avatars {
        let Some(model) = model_of(&assets, state.asset) else {
            continue;
        };
        let state = &mut *state;
        let head = motion.head.unwrap_or(entity);
        let point = globals.get(target.0).ok().map(|(g, _)| g.translation());
        let Some((frame, point)) = head_frame(motion, head, &globals).zip(point) else {
            continue;
        };
        let Some(raw) = gaze_angles_towards(frame.0, frame.1, point) else {
            continue;
        };
        let mut tracking = match state.tracking {
            Some(t) if t.target == target.0 => t,
            _ => Tracking {
                target: target.0,
                prev: None,
                rate: (0.0, 0.0),
                goal: None,
            },
        };
        if let Some(prev) = tracking.prev.filter(|_| dt > 0.0) {
            let r = ((raw.0 - prev.0) / dt, (raw.1 - prev.1) / dt);
            // Light smoothing: frame-time jitter does not swing the aim.
            tracking.rate = (0.5 * (tracking.rate.0 + r.0), 0.5 * (tracking.rate.1 + r.1));
        }
        tracking.prev = Some(raw);
        let first = tracking.goal.is_none();
        let sample = state.sample;
        let shift_done = sample.is_none_or(|s| !s.looking_at || s.phase == Phase::Dwelling);
        if !(first || shift_done) {
            state.tracking = Some(tracking);
            continue;
        }
        // Lead the target by the duration of the shift that reaches it (fixed point of
        // duration(amplitude(lead))).
        let shift = &model.config().shift;
        let speed = motion.personality.speed_scale.max(1e-3) as f64;
        let (cy, cp) = state.angles(motion);
        let mut lead = 0.0f32;
        for _ in 0..4 {
            let (y, p) = (
                raw.0 + tracking.rate.0 * lead,
                raw.1 + tracking.rate.1 * lead,
            );
            let amplitude = ((y - cy).abs() + (p - cp).abs()) as f64;
            lead = ((shift.base_secs + shift.secs_per_rad * amplitude) / speed) as f32;
        }
        let aim = frame.1 * {
            // The predicted direction, back into a world point for `angles_towards`.
            let (y, p) = (
                raw.0 + tracking.rate.0 * lead,
                raw.1 + tracking.rate.1 * lead,
            );
            Quat::from_euler(EulerRot::YXZ, y, p, 0.0) * Vec3::NEG_Z
        };
        let Some((yaw, pitch, clamped)) = angles_towards(motion, state, frame, frame.0 + aim)
        else {
            continue;
        };
        let pose = pose_with_angles(motion, state, model, yaw, pitch);
        let Some(node) = model.nearest_node(&pose) else {
            continue;
        };
        let holding_there =
            !first && sample.is_some_and(|s| s.looking_at) && tracking.goal == Some(node);
        if holding_there {
            state.tracking = Some(tracking);
            continue;
        }
        match state.cursor.look_at_node(model, node, TRACKING_HOLD_SECS) {
            Ok(LookAt::Started { node }) => {
                tracking.goal = Some(node);
                state.look_at_clamped = clamped;
                if first {
                    out.started(LookAtStarted {
                        entity,
                        node,
                        clamped,
                    });
                }
            }
            Ok(LookAt::Unreachable { node }) => {
                if first {
                    out.unreachable(entity);
                }
                tracking.goal = Some(node);
            }
            Err(e) => warn!("tracking look-at for entity {entity}: {e}"),
        }
        state.tracking = Some(tracking);
    }
}

/// Step: an avatar whose [`LookAtTarget`] was removed resumes idling (a zero hold on where
/// it looks).
pub(crate) fn end_tracking(
    mut removed: RemovedComponents<LookAtTarget>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<&mut IdleHeadState, Without<LookAtTarget>>,
) {
    for entity in removed.read() {
        let Ok(mut state) = avatars.get_mut(entity) else {
            continue;
        };
        if state.tracking.take().is_none() {
            continue;
        }
        let Some(model) = model_of(&assets, state.asset) else {
            continue;
        };
        let node = state.sample.map_or(0, |s| s.node);
        if let Err(e) = state.cursor.look_at_node(model, node, 0.0) {
            warn!("ending the look-at of entity {entity}: {e}");
        }
        state.look_at_clamped = false;
    }
}

/// What `advance_cursors` reads per avatar: the LOD's slot on every frame, the rest
/// (position and mark included) only when the avatar is due (fetched lazily).
type IdleItem = (
    Entity,
    &'static mut IdleLodSlot,
    Option<&'static GlobalTransform>,
    Has<CrowdHidden>,
    &'static mut IdleHeadState,
    Option<&'static mut IdleGaze>,
);

/// Step: advances every cursor by the frame time (or every few frames by the time since,
/// under the crowd LOD), mirrors the frame into the state and reports gaze shifts
/// ([`GazeShifted`], message and entity event).
pub(crate) fn advance_cursors(
    mut commands: Commands,
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    lod: Res<CrowdLodFrame>,
    assets: Res<Assets<RoadmapAsset>>,
    mut avatars: Query<IdleItem, With<IdleHeadMotion>>,
    mut shifted: MessageWriter<GazeShifted>,
) {
    if settings.frame_dt(time.delta_secs_f64()).is_none() {
        return;
    }
    for (entity, mut slot, global, hidden, mut state, gaze) in &mut avatars {
        if !lod.is_due(&slot.schedule) {
            // Read only, but for the frame after a step.
            if slot.stepped {
                slot.stepped = false;
                state.updated = false;
            }
            continue;
        }
        let Some(model) = model_of(&assets, state.asset) else {
            continue;
        };
        let slot = &mut *slot;
        let step = lod.take_step(&mut slot.schedule, entity, global, hidden);
        if slot.schedule.period != state.period {
            state.period = slot.schedule.period;
        }
        slot.stepped = true;
        let state = &mut *state;
        state.updated = true;
        let sample = state.cursor.advance(model, step);
        state.fingerprint = model.fingerprint();
        let names = model.categories();
        let name = |c: u16| names.get(c as usize).cloned().unwrap_or_default();
        if state.category != u16::MAX
            && sample.category != state.category
            && sample.phase == Phase::Shifting
        {
            let ev = GazeShifted {
                entity,
                from: state.category,
                to: sample.category,
                from_name: name(state.category),
                to_name: name(sample.category),
            };
            shifted.write(ev.clone());
            commands.trigger(ev);
        }
        if state.category == u16::MAX || sample.category != state.category {
            state.category = sample.category;
            state.category_name = name(sample.category);
        }
        state.sample = Some(sample);
        let (yaw, pitch, clamped) = state.bound_angles();
        slot.angles = (yaw, pitch);
        state.node = sample.node;
        state.yaw_deg = yaw.to_degrees();
        state.pitch_deg = pitch.to_degrees();
        state.clamped = clamped;
        state.looking_at = sample.looking_at;
        if !sample.looking_at {
            state.look_at_clamped = false;
        }
        if let Some(mut gaze) = gaze {
            gaze.0 = Some([state.yaw_deg, state.pitch_deg]);
        }
    }
}

/// Writeback: head rotations from this frame's samples (not on rigged avatars: their
/// bones carry the gaze, `crate::rig`). On a frame the crowd LOD skipped, the head keeps
/// the last rotation (put back only where something else, a clip, wrote it since).
pub(crate) fn write_head_rotation(
    mut avatars: Query<(Entity, &IdleHeadMotion, &mut IdleLodSlot), Without<crate::rig::AvatarRig>>,
    mut transforms: Query<&mut Transform>,
) {
    for (entity, motion, mut slot) in &mut avatars {
        if !slot.stepped && !slot.animated {
            continue;
        }
        let head = motion.head.unwrap_or(entity);
        let Ok(mut t) = transforms.get_mut(head) else {
            continue;
        };
        let slot = &mut *slot;
        if slot.stepped {
            if slot.written.is_some_and(|w| w != t.rotation) {
                slot.animated = true;
            }
            // `state.rotation(motion)`, from the angles the step bound (no second pass
            // over the axes' limits).
            let (yaw, pitch) = slot.angles;
            let rotation = motion.rest * Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0.0);
            t.rotation = rotation;
            slot.written = Some(rotation);
        } else if let Some(w) = slot.written
            && t.rotation != w
        {
            t.rotation = w;
        }
    }
}
