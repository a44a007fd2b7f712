//! Skeletal rigs: the avatar's gaze carried by the bones of a skeleton (spine, neck, head,
//! eyes), through the core's eye-head coordination ([`visual_roadmap::eye_head`]), layered
//! over animation clips, with a distance LOD for crowds.
//!
//! Each frame a rigged avatar's gaze (its [`IdleHeadState`](crate::IdleHeadState)'s written yaw and pitch, or a
//! fixed direction) goes through [`EyeHead::step`]: the eyes take the gaze first, the head
//! follows, its turn shared by the chain's bones (spine -> neck -> head), the eyes
//! counter-rotating (VOR) and the lids following the eyes' pitch. The rotations are made
//! about the avatar's own up and left-right axes (its [`AvatarRig::forward`] and
//! [`AvatarRig::up`]), conjugated into every bone's frame, so any rest pose (non-identity
//! bone rotations, Mixamo's +Z forward, a 0.01 rig scale) gives the same world motion.

use std::sync::Arc;

use bevy::ecs::entity::EntityHashSet;
use bevy::prelude::*;
use visual_roadmap::eye_head::{EyeHead, EyeHeadConfig, EyeHeadPose};

use crate::VisualRoadmapSettings;
use crate::avatar::IdleGaze;
use crate::lod::{CrowdHidden, CrowdLodFrame, LodSchedule};

/// The bone names of a skeleton (the `Name`s of the entities under the avatar, as a glTF
/// scene spawns them). `head` is required; `None` leaves a bone out (its chain share goes to
/// the others).
#[derive(Reflect, Debug, Clone, PartialEq)]
pub struct RigBones {
    /// The head bone, e.g. `Head`, `mixamorig:Head`, `J_Bip_C_Head`.
    pub head: String,
    /// The neck bone.
    pub neck: Option<String>,
    /// The (upper) spine bone that takes the lowest share of the head's turn.
    pub spine: Option<String>,
    /// The avatar's left eye.
    pub left_eye: Option<String>,
    /// The avatar's right eye.
    pub right_eye: Option<String>,
}

impl Default for RigBones {
    /// `Head`, `Neck`, `Spine`, `LeftEye`, `RightEye` (the humanoid names of Blender and
    /// Unity exports).
    fn default() -> RigBones {
        RigBones {
            head: "Head".into(),
            neck: Some("Neck".into()),
            spine: Some("Spine".into()),
            left_eye: Some("LeftEye".into()),
            right_eye: Some("RightEye".into()),
        }
    }
}

impl RigBones {
    /// Only a head bone named `head` (no neck, spine or eyes).
    pub fn named(head: impl Into<String>) -> RigBones {
        RigBones {
            head: head.into(),
            neck: None,
            spine: None,
            left_eye: None,
            right_eye: None,
        }
    }

    /// Mixamo's names: `mixamorig:Head`, `mixamorig:Neck`, `mixamorig:Spine2`,
    /// `mixamorig:LeftEye`, `mixamorig:RightEye`.
    pub fn mixamo() -> RigBones {
        RigBones {
            head: "mixamorig:Head".into(),
            neck: Some("mixamorig:Neck".into()),
            spine: Some("mixamorig:Spine2".into()),
            left_eye: Some("mixamorig:LeftEye".into()),
            right_eye: Some("mixamorig:RightEye".into()),
        }
    }

    /// VRoid / VRM node names: `J_Bip_C_Head`, `J_Bip_C_Neck`, `J_Bip_C_UpperChest`,
    /// `J_Adj_L_FaceEye`, `J_Adj_R_FaceEye`.
    pub fn vrm() -> RigBones {
        RigBones {
            head: "J_Bip_C_Head".into(),
            neck: Some("J_Bip_C_Neck".into()),
            spine: Some("J_Bip_C_UpperChest".into()),
            left_eye: Some("J_Adj_L_FaceEye".into()),
            right_eye: Some("J_Adj_R_FaceEye".into()),
        }
    }

    /// The neck bone's name (`None`: no neck).
    pub fn with_neck(mut self, name: Option<&str>) -> RigBones {
        self.neck = name.map(String::from);
        self
    }

    /// The spine bone's name (`None`: no spine).
    pub fn with_spine(mut self, name: Option<&str>) -> RigBones {
        self.spine = name.map(String::from);
        self
    }

    /// The eye bones' names (left, right; `None`: no eyes).
    pub fn with_eyes(mut self, eyes: Option<(&str, &str)>) -> RigBones {
        self.left_eye = eyes.map(|e| e.0.to_string());
        self.right_eye = eyes.map(|e| e.1.to_string());
        self
    }

    /// The bone name of a chain role (`head`, `neck`, `spine`); `None` for another role.
    fn role(&self, role: &str) -> Option<Option<&str>> {
        match role {
            "head" => Some(Some(self.head.as_str())),
            "neck" => Some(self.neck.as_deref()),
            "spine" => Some(self.spine.as_deref()),
            _ => None,
        }
    }
}

/// How the gaze combines with what the bones already hold (an animation clip's pose).
#[derive(Reflect, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum RigMode {
    /// The bones take their rest rotation turned by the gaze; a clip's motion of these bones
    /// is replaced (blended by the [`RigWeight`]).
    #[default]
    Override,
    /// The gaze turns the bones from where the clip put them this frame: the clip's motion
    /// is kept and the gaze added on top (scaled by the [`RigWeight`]).
    Additive,
}

/// Where a rig's gaze comes from.
#[derive(Reflect, Debug, Clone, Copy, Default, PartialEq)]
pub enum RigGaze {
    /// The avatar's idle motion: the written yaw and pitch of its [`IdleHeadState`](crate::IdleHeadState) (the
    /// rig waits until the roadmap is loaded).
    #[default]
    Idle,
    /// A fixed direction relative to the body, degrees (yaw positive to the avatar's left,
    /// pitch up): the game's own look-at, or a test's command.
    Fixed {
        /// Left-right, degrees.
        yaw_deg: f32,
        /// Up-down, degrees.
        pitch_deg: f32,
    },
}

/// A skeleton whose bones carry the avatar's gaze: put it on the avatar's root (the entity
/// with [`IdleHeadMotion`](crate::IdleHeadMotion), whose own rotation the idle motion then
/// leaves alone), above the bones. The bones are found by `Name` among its descendants
/// (retried every frame until the head is there, e.g. while a glTF scene spawns), and their
/// rest rotations are captured then. Changing its bones, axes or config rebinds (bones back
/// to rest first); the gaze, mode and distance change freely.
///
/// ```
/// use bevy_visual_roadmap::{AvatarRig, RigBones, RigMode};
///
/// // A Mixamo character (faces +Z), layered over its clips.
/// let rig = AvatarRig::new(RigBones::mixamo())
///     .with_forward(bevy::math::Vec3::Z)
///     .with_mode(RigMode::Additive);
/// assert_eq!(rig.bones.head, "mixamorig:Head");
/// ```
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
#[require(Transform, RigWeight)]
pub struct AvatarRig {
    /// The bones' names.
    pub bones: RigBones,
    /// Where the avatar looks at yaw = pitch = 0, in the avatar root's frame. Default
    /// `-Z` (Bevy's forward); glTF, Mixamo and VRM 1.0 characters face `+Z`.
    pub forward: Vec3,
    /// The avatar's up, in its root's frame (yaw turns about it). Default `+Y`.
    pub up: Vec3,
    /// Override or additive over the clip. Default: override.
    pub mode: RigMode,
    /// Where the gaze comes from. Default: the idle motion.
    pub gaze: RigGaze,
    /// Distance to what the avatar looks at, metres (vergence); `None` for far away.
    pub distance_m: Option<f32>,
    /// Eye-head settings (limits, propensity, timing, the chain's shares; its chain names
    /// are roles, `spine`, `neck`, `head`, or bone names). Shared between avatars.
    #[reflect(ignore)]
    pub config: Arc<EyeHeadConfig>,
}

impl AvatarRig {
    /// A rig on `bones`, forward -Z, up +Y, override mode, the idle gaze, default settings.
    pub fn new(bones: RigBones) -> AvatarRig {
        AvatarRig {
            bones,
            forward: Vec3::NEG_Z,
            up: Vec3::Y,
            mode: RigMode::Override,
            gaze: RigGaze::Idle,
            distance_m: None,
            config: Arc::new(EyeHeadConfig::default()),
        }
    }

    /// Another forward axis (in the root's frame), e.g. `Vec3::Z` for Mixamo / glTF.
    pub fn with_forward(mut self, forward: Vec3) -> AvatarRig {
        self.forward = forward;
        self
    }

    /// Another up axis (in the root's frame).
    pub fn with_up(mut self, up: Vec3) -> AvatarRig {
        self.up = up;
        self
    }

    /// Override or additive.
    pub fn with_mode(mut self, mode: RigMode) -> AvatarRig {
        self.mode = mode;
        self
    }

    /// Another gaze source.
    pub fn with_gaze(mut self, gaze: RigGaze) -> AvatarRig {
        self.gaze = gaze;
        self
    }

    /// Other eye-head settings (validated when the rig binds).
    pub fn with_config(mut self, config: impl Into<Arc<EyeHeadConfig>>) -> AvatarRig {
        self.config = config.into();
        self
    }
}

impl Default for AvatarRig {
    fn default() -> AvatarRig {
        AvatarRig::new(RigBones::default())
    }
}

/// The rig's global weight (0..1 over all its bones), fading towards `target` at `per_sec`
/// (weight units per second): fade out while a clip needs the head, back in after. At 0 the
/// bones keep the clip's (or the rest) pose.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component)]
pub struct RigWeight {
    /// The weight to fade to, 0..=1.
    pub target: f32,
    /// Fade speed, weight per second (4: a full fade in 0.25 s; infinite: at once).
    pub per_sec: f32,
}

impl Default for RigWeight {
    fn default() -> RigWeight {
        RigWeight {
            target: 1.0,
            per_sec: 4.0,
        }
    }
}

/// The upper lids of a rigged avatar, written with its bones: for blend shapes (VRM's
/// `lookDown` / `lookUp`, a lid bone).
#[derive(Component, Reflect, Debug, Clone, Copy, Default, PartialEq)]
#[reflect(Component)]
pub struct RigLids {
    /// Each upper lid's pitch, degrees (left, right; negative down), following the eyes.
    pub pitch_deg: [f32; 2],
    /// How far the lids are lowered, 0..=1 (the lid pitch over the eyes' down limit).
    pub down: f32,
    /// How far the lids are raised, 0..=1 (over the eyes' up limit).
    pub up: f32,
}

/// A bone the rig names but the avatar's hierarchy does not have (sent once per binding; a
/// message and an entity event on the avatar). Without the head the rig does not bind
/// (`required`); without another bone it binds without it, its chain share going to the
/// others.
#[derive(Message, EntityEvent, Debug, Clone, PartialEq, Eq)]
pub struct RigBoneMissing {
    /// The avatar (the entity with [`AvatarRig`]).
    pub entity: Entity,
    /// The bone's role: `head`, `neck`, `spine`, `left eye`, `right eye`, or `chain` for a
    /// chain link named by a bone name.
    pub role: String,
    /// The name looked for.
    pub name: String,
    /// Whether the rig cannot work without it.
    pub required: bool,
    /// Some of the names that are there (to spot the naming scheme).
    pub found: Vec<String>,
}

impl std::fmt::Display for RigBoneMissing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "avatar {}: no bone named `{}` ({}) under it",
            self.entity, self.name, self.role
        )?;
        if self.found.is_empty() {
            write!(f, "; it has no named descendants")?;
        } else {
            write!(f, "; names there: {}", self.found.join(", "))?;
        }
        if self.required {
            write!(f, "; the rig does not bind")?;
        } else {
            write!(f, "; the rig binds without it")?;
        }
        write!(
            f,
            " (set AvatarRig::bones: RigBones::mixamo(), RigBones::vrm(), RigBones::named(..), or None for a bone the skeleton lacks)"
        )
    }
}

/// One bound bone: everything a rig step reads of it but its `Transform`, inline in the
/// [`RigState`] (no pointer to follow per step).
#[derive(Debug, Clone, Copy)]
struct Bone {
    entity: Entity,
    /// The entities between the previous bone of the chain (or the root) and this one, top
    /// down, as a range of [`RigState::path`]: their current rotations are part of this
    /// bone's frame.
    between: [u16; 2],
    /// Whether `written` holds a rotation the rig wrote.
    has_written: bool,
    /// Its share of the head's turn (chain bones; normalised), 0 for eyes.
    share: f64,
    /// Its local rotation at bind time.
    rest: Quat,
    /// The rotation the rig wrote last (to tell a clip's new pose from our own).
    written: Quat,
    /// The pose under the rig: the clip's rotation, or the rest when nothing animates it.
    base: Quat,
    /// The last gaze rotation in the bone's frame (applied again on LOD-skipped frames).
    delta: Quat,
}

impl Bone {
    fn new(entity: Entity, rest: Quat, between: [u16; 2], share: f64) -> Bone {
        Bone {
            entity,
            between,
            has_written: false,
            share,
            rest,
            written: Quat::IDENTITY,
            base: rest,
            delta: Quat::IDENTITY,
        }
    }

    /// Whether the rig wrote `current` last.
    fn wrote(&self, current: Quat) -> bool {
        self.has_written && self.written == current
    }
}

impl Default for Bone {
    fn default() -> Bone {
        Bone::new(Entity::PLACEHOLDER, Quat::IDENTITY, [0, 0], 0.0)
    }
}

/// Bones a rig holds inline: spine, neck, head and two eyes (a longer chain goes to the heap).
const INLINE_BONES: usize = 5;

/// Entities between the root and the bones a rig holds inline (e.g. an armature node, the
/// hips and two spine bones above a Mixamo chain).
const INLINE_PATH: usize = 6;

/// A list of up to `N` items held inline (fixed-size storage in the record itself), or on the
/// heap past `N`.
#[derive(Debug, Clone)]
// The inline variant is the large one on purpose: the items live in the record itself.
#[allow(clippy::large_enum_variant)]
enum Inline<T: Copy + Default, const N: usize> {
    /// `len` items at the start of `items`.
    Few { len: u8, items: [T; N] },
    /// More than `N`.
    Many(Vec<T>),
}

impl<T: Copy + Default, const N: usize> Inline<T, N> {
    fn from_slice(v: &[T]) -> Inline<T, N> {
        if v.len() <= N {
            let mut items = [T::default(); N];
            items[..v.len()].copy_from_slice(v);
            Inline::Few {
                len: v.len() as u8,
                items,
            }
        } else {
            Inline::Many(v.to_vec())
        }
    }

    fn as_slice(&self) -> &[T] {
        match self {
            Inline::Few { len, items } => &items[..*len as usize],
            Inline::Many(v) => v,
        }
    }

    fn as_mut_slice(&mut self) -> &mut [T] {
        match self {
            Inline::Few { len, items } => &mut items[..*len as usize],
            Inline::Many(v) => v,
        }
    }
}

/// An entity that fills the unused inline slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PathEntity(Entity);

impl Default for PathEntity {
    fn default() -> PathEntity {
        PathEntity(Entity::PLACEHOLDER)
    }
}

/// A role name and what a bone is looked up by.
struct Wanted<'a> {
    role: &'a str,
    name: &'a str,
    required: bool,
}

/// What a binding depends on: another value rebinds.
#[derive(Debug, Clone)]
struct BindKey {
    bones: RigBones,
    forward: Vec3,
    up: Vec3,
    config: Arc<EyeHeadConfig>,
}

impl BindKey {
    fn of(rig: &AvatarRig) -> BindKey {
        BindKey {
            bones: rig.bones.clone(),
            forward: rig.forward,
            up: rig.up,
            config: rig.config.clone(),
        }
    }

    fn matches(&self, rig: &AvatarRig) -> bool {
        self.bones == rig.bones
            && self.forward == rig.forward
            && self.up == rig.up
            && Arc::ptr_eq(&self.config, &rig.config)
    }
}

/// A bound rig's state (inserted when the bones are found): the core's [`EyeHead`], the
/// bones, the frame's pose. What a step reads is in this one record: the bones (entity, rest,
/// share, the rotations written) and the entities between them inline, not behind pointers.
#[derive(Component, Debug, Clone)]
#[repr(C)]
pub struct RigState {
    eye_head: EyeHead,
    pose: EyeHeadPose,
    up: Vec3,
    right: Vec3,
    weight: f32,
    /// Whether the rig has stepped since it bound (the weight starts at its target).
    started: bool,
    /// Whether the rig stepped this frame.
    updated: bool,
    /// How many of `bones` are the chain's (from the body up); the eyes found follow.
    chain_len: u8,
    /// Which eyes were found (left, right).
    has_eyes: [bool; 2],
    /// How many of `path` are above the chain (the root's descendants down to the first chain
    /// bone, top down); each bone's `between` range follows.
    above: u16,
    /// The LOD period (a copy of the slot's, written when it changes).
    period: u32,
    bones: Inline<Bone, INLINE_BONES>,
    path: Inline<PathEntity, INLINE_PATH>,
    forward: Vec3,
    key: BindKey,
}

/// The crowd LOD's per-avatar fields, the only ones the every-frame pass reads of an avatar
/// not due this frame (apart from the [`RigState`], whose fields and bones are read only on
/// update frames).
#[derive(Component, Debug, Clone, Copy, Default)]
pub(crate) struct RigLodSlot {
    /// When the rig steps next and last stepped.
    schedule: LodSchedule,
    /// Whether the rig stepped last frame (its [`RigState::updated`] is cleared this one).
    updated: bool,
    /// Whether something else (a clip) wrote a bone since the rig last did: skipped frames
    /// put the last gaze back over the clip's pose.
    animated: bool,
}

impl RigState {
    /// This frame's eye-head pose (degrees: gaze, head, eyes, lids, body yaw) as the core
    /// computed it, before the weight.
    pub fn pose(&self) -> &EyeHeadPose {
        &self.pose
    }

    /// The current weight (fading towards [`RigWeight::target`]).
    pub fn weight(&self) -> f32 {
        self.weight
    }

    /// The LOD's update period of this avatar (1: every frame).
    pub fn period(&self) -> u32 {
        self.period
    }

    /// Whether the rig stepped this frame (false on a LOD-skipped frame).
    pub fn updated(&self) -> bool {
        self.updated
    }

    /// The chain's bones from the body up (entity, share of the head's turn).
    pub fn chain(&self) -> impl Iterator<Item = (Entity, f64)> + '_ {
        self.bones.as_slice()[..self.chain_len as usize]
            .iter()
            .map(|b| (b.entity, b.share))
    }

    /// The eye bones found (left, right).
    pub fn eyes(&self) -> [Option<Entity>; 2] {
        let mut eyes = self.bones.as_slice()[self.chain_len as usize..].iter();
        self.has_eyes
            .map(|found| found.then(|| eyes.next().map(|b| b.entity)).flatten())
    }

    /// The body frame's rotation for `[yaw, pitch]` degrees: yaw about the avatar's up,
    /// positive left, pitch about its right axis, positive up (in the root's frame).
    pub fn gaze_rotation(&self, angles_deg: [f64; 2]) -> Quat {
        body_rotation(self.up, self.right, angles_deg)
    }

    /// The avatar's forward and up (orthonormalised) in the root's frame.
    pub fn axes(&self) -> (Vec3, Vec3) {
        (self.forward, self.up)
    }
}

fn body_rotation(up: Vec3, right: Vec3, a: [f64; 2]) -> Quat {
    Quat::from_axis_angle(up, (a[0] as f32).to_radians())
        * Quat::from_axis_angle(right, (a[1] as f32).to_radians())
}

/// Orthonormal (forward, up, right) from the rig's axes, or why not.
fn axes(rig: &AvatarRig) -> Result<(Vec3, Vec3, Vec3), String> {
    let f = rig.forward.normalize_or_zero();
    let right = f.cross(rig.up).normalize_or_zero();
    if f == Vec3::ZERO || right == Vec3::ZERO || !right.is_finite() {
        return Err(format!(
            "AvatarRig forward {} and up {} must be non-zero and not parallel",
            rig.forward, rig.up
        ));
    }
    Ok((f, right.cross(f), right))
}

/// What `bind_rigs` reads of the hierarchy.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct Hierarchy<'w, 's> {
    children: Query<'w, 's, &'static Children>,
    parents: Query<'w, 's, &'static ChildOf>,
    names: Query<'w, 's, &'static Name>,
}

impl Hierarchy<'_, '_> {
    /// The first descendant of `root` (breadth first) named `name`.
    fn find(&self, root: Entity, name: &str) -> Option<Entity> {
        self.children
            .iter_descendants(root)
            .find(|e| self.names.get(*e).is_ok_and(|n| n.as_str() == name))
    }

    /// Up to 12 names of `root`'s descendants.
    fn some_names(&self, root: Entity) -> Vec<String> {
        self.children
            .iter_descendants(root)
            .filter_map(|e| self.names.get(e).ok().map(|n| n.as_str().to_string()))
            .take(12)
            .collect()
    }

    /// The entities strictly between `top` and `bone` (top down), or `None` when `top` is
    /// not an ancestor of `bone`.
    fn between(&self, top: Entity, bone: Entity) -> Option<Vec<Entity>> {
        let mut path = Vec::new();
        for a in self.parents.iter_ancestors(bone) {
            if a == top {
                path.reverse();
                return Some(path);
            }
            path.push(a);
        }
        None
    }
}

/// What the bind system writes.
#[derive(bevy::ecs::system::SystemParam)]
pub(crate) struct BindOutcomes<'w, 's> {
    commands: Commands<'w, 's>,
    missing: MessageWriter<'w, RigBoneMissing>,
    /// Avatars already warned about (until their rig changes).
    warned: Local<'s, EntityHashSet>,
}

impl BindOutcomes<'_, '_> {
    fn missing(&mut self, ev: RigBoneMissing) {
        warn!("{ev}");
        self.missing.write(ev.clone());
        self.commands.trigger(ev);
    }
}

/// Sync: binds new and changed rigs (bones by name, rest rotations), retrying unbound ones
/// every frame; reports missing bones once.
pub(crate) fn bind_rigs(
    rigs: Query<(Entity, Ref<AvatarRig>, Option<&RigState>)>,
    hierarchy: Hierarchy,
    mut transforms: Query<&mut Transform>,
    mut out: BindOutcomes,
) {
    for (root, rig, state) in &rigs {
        if state.is_some() && !rig.is_changed() {
            continue;
        }
        // The gaze, mode and distance change freely; bones, axes or settings rebind.
        if state.is_some_and(|s| s.key.matches(&rig)) {
            continue;
        }
        if rig.is_changed() {
            out.warned.remove(&root);
            // Back to rest before the rest is captured again.
            if let Some(state) = state {
                for b in state.bones.as_slice() {
                    if let Ok(mut t) = transforms.get_mut(b.entity) {
                        t.rotation = b.rest;
                    }
                }
            }
        }
        match bind(root, &rig, &hierarchy, &transforms) {
            Ok((state, missing)) => {
                let warn = out.warned.insert(root);
                if warn {
                    for m in missing {
                        out.missing(m);
                    }
                }
                out.commands.entity(root).insert((
                    state,
                    RigLids::default(),
                    RigLodSlot::default(),
                ));
            }
            Err(problem) => {
                if state.is_some() {
                    out.commands.entity(root).remove::<(RigState, RigLodSlot)>();
                }
                if out.warned.insert(root) {
                    match problem {
                        BindProblem::Missing(m) => out.missing(m),
                        BindProblem::Invalid(text) => warn!("avatar {root}: {text}"),
                        BindProblem::NotYet => {
                            out.warned.remove(&root);
                        }
                    }
                }
            }
        }
    }
}

/// Why a rig did not bind.
enum BindProblem {
    /// The hierarchy is not there yet (no named descendants): retried quietly.
    NotYet,
    /// The head (or every chain bone) is missing.
    Missing(RigBoneMissing),
    /// Settings or hierarchy that cannot work (the text says why and what to do).
    Invalid(String),
}

fn bind(
    root: Entity,
    rig: &AvatarRig,
    h: &Hierarchy,
    transforms: &Query<&mut Transform>,
) -> Result<(RigState, Vec<RigBoneMissing>), BindProblem> {
    let (forward, up, right) = axes(rig).map_err(BindProblem::Invalid)?;
    rig.config
        .validate()
        .map_err(|e| BindProblem::Invalid(format!("AvatarRig config: {e}")))?;
    let found = h.some_names(root);
    if found.is_empty() {
        return Err(BindProblem::NotYet);
    }
    let missing = |role: &str, name: &str, required: bool| RigBoneMissing {
        entity: root,
        role: role.to_string(),
        name: name.to_string(),
        required,
        found: found.clone(),
    };
    let Some(head) = h.find(root, &rig.bones.head) else {
        return Err(BindProblem::Missing(missing("head", &rig.bones.head, true)));
    };
    let mut problems = Vec::new();
    // The chain's links: roles mapped to the rig's names, other names as bone names.
    let mut links: Vec<(Entity, f64)> = Vec::new();
    for link in &rig.config.chain {
        let wanted = match rig.bones.role(&link.name) {
            Some(None) => continue,
            Some(Some(name)) => Wanted {
                role: &link.name,
                name,
                required: false,
            },
            None => Wanted {
                role: "chain",
                name: &link.name,
                required: false,
            },
        };
        match h.find(root, wanted.name) {
            Some(e) if !links.iter().any(|l| l.0 == e) => links.push((e, link.weight)),
            Some(_) => {}
            None => problems.push(missing(wanted.role, wanted.name, wanted.required)),
        }
    }
    if links.iter().map(|l| l.1).sum::<f64>() <= 0.0 {
        // No chain bone carries the head's turn: the head carries all of it.
        links = vec![(head, 1.0)];
    }
    // From the body up: order by depth, then each below the previous.
    let depth = |e: Entity| h.parents.iter_ancestors(e).count();
    links.sort_by_key(|l| depth(l.0));
    let total: f64 = links.iter().map(|l| l.1).sum();
    // The bones (the chain from the body up, then the eyes found) and the entities between
    // them, one path: the entities above the chain first (the first chain bone's between),
    // then each later bone's own between as a range of it.
    let mut bones: Vec<Bone> = Vec::with_capacity(links.len() + 2);
    let mut path: Vec<PathEntity> = Vec::new();
    let push_between = |path: &mut Vec<PathEntity>, between: Vec<Entity>| {
        let start = path.len();
        path.extend(between.into_iter().map(PathEntity));
        match (u16::try_from(start), u16::try_from(path.len())) {
            (Ok(a), Ok(b)) => Ok([a, b]),
            _ => Err(BindProblem::Invalid(format!(
                "the rig's bones lie {} entities below the avatar; a rig spans at most {} \
                 (bind it on an entity nearer the bones)",
                path.len(),
                u16::MAX
            ))),
        }
    };
    let mut top = root;
    for (e, w) in links {
        let between = h.between(top, e).ok_or_else(|| {
            BindProblem::Invalid(format!(
                "the rig's chain bones must each be below the previous one (spine -> neck -> \
                 head): {} is not below {}; fix AvatarRig::bones or the config's chain",
                name_of(h, e),
                name_of(h, top)
            ))
        })?;
        let range = push_between(&mut path, between)?;
        // The first chain bone's between is the path above the chain.
        let range = if bones.is_empty() {
            [range[1], range[1]]
        } else {
            range
        };
        let rest = transforms.get(e).map_or(Quat::IDENTITY, |t| t.rotation);
        bones.push(Bone::new(e, rest, range, w / total));
        top = e;
    }
    let above = bones.first().map_or(0, |b| b.between[0]);
    let chain_len = u8::try_from(bones.len()).map_err(|_| {
        BindProblem::Invalid(format!(
            "the rig's chain has {} bones; at most {} (fix the config's chain)",
            bones.len(),
            u8::MAX
        ))
    })?;
    let last = top;
    let mut has_eyes = [false, false];
    for (i, (role, name)) in [
        ("left eye", rig.bones.left_eye.as_deref()),
        ("right eye", rig.bones.right_eye.as_deref()),
    ]
    .into_iter()
    .enumerate()
    {
        let Some(name) = name else { continue };
        let Some(e) = h.find(root, name) else {
            problems.push(missing(role, name, false));
            continue;
        };
        let Some(between) = h.between(last, e) else {
            return Err(BindProblem::Invalid(format!(
                "the {role} `{name}` is not below the head bone {}: eyes turn with the head; \
                 fix AvatarRig::bones",
                name_of(h, last)
            )));
        };
        let range = push_between(&mut path, between)?;
        let rest = transforms.get(e).map_or(Quat::IDENTITY, |t| t.rotation);
        bones.push(Bone::new(e, rest, range, 0.0));
        has_eyes[i] = true;
    }
    Ok((
        RigState {
            eye_head: EyeHead::new(),
            pose: EyeHeadPose::default(),
            up,
            right,
            weight: 0.0,
            started: false,
            updated: false,
            chain_len,
            has_eyes,
            above,
            period: 1,
            bones: Inline::from_slice(&bones),
            path: Inline::from_slice(&path),
            forward,
            key: BindKey::of(rig),
        },
        problems,
    ))
}

fn name_of(h: &Hierarchy, e: Entity) -> String {
    h.names
        .get(e)
        .map_or_else(|_| format!("entity {e}"), |n| format!("`{}`", n.as_str()))
}

/// What `drive_rigs` reads per avatar: the LOD's slot on every frame, the rest (position
/// and mark included) only when the avatar is due (the items are fetched lazily).
type RigItem = (
    Entity,
    &'static mut RigLodSlot,
    Option<&'static GlobalTransform>,
    Has<CrowdHidden>,
    &'static AvatarRig,
    &'static RigWeight,
    &'static mut RigState,
    &'static mut RigLids,
    Option<&'static IdleGaze>,
);

/// Rig: steps every bound rig (or every few frames under the LOD) and writes its bones'
/// rotations and lids. Runs after bevy's `AnimationSystems` (the clips' poses of this
/// frame) and after the idle motion's `Writeback` (this frame's idle gaze, in its small
/// [`IdleGaze`] component), before transform propagation. An avatar not due this frame
/// costs the pass a read of its [`RigLodSlot`]; its position, rig state, idle gaze and bones
/// are left alone (unless a clip animates them: then the last gaze goes back over the clip's
/// pose).
#[allow(clippy::too_many_arguments)]
pub(crate) fn drive_rigs(
    time: Res<Time>,
    settings: Res<VisualRoadmapSettings>,
    lod: Res<CrowdLodFrame>,
    mut rigs: Query<RigItem>,
    mut transforms: Query<&mut Transform>,
    mut commands: Commands,
) {
    if settings.frame_dt(time.delta_secs_f64()).is_none() {
        return;
    }
    for (root, mut slot, global, hidden, rig, weight, mut state, mut lids, idle) in &mut rigs {
        let gaze = if lod.is_due(&slot.schedule) {
            match rig.gaze {
                RigGaze::Fixed { yaw_deg, pitch_deg } => Some([yaw_deg as f64, pitch_deg as f64]),
                RigGaze::Idle => idle.and_then(|g| g.0).map(|[y, p]| [y as f64, p as f64]),
            }
        } else {
            None
        };
        if gaze.is_none() && !slot.updated && !slot.animated {
            // Not due, and nothing to undo or put back: read only.
            continue;
        }
        let slot = &mut *slot;
        let stepped_before = slot.updated;
        slot.updated = gaze.is_some();
        let ok = match gaze {
            Some(gaze) => {
                let step = lod.take_step(&mut slot.schedule, root, global, hidden);
                if slot.schedule.period != state.period {
                    state.period = slot.schedule.period;
                }
                let state = &mut *state;
                state.updated = true;
                step_rig(rig, weight, state, gaze, step, &mut lids, &mut transforms)
                    .map(|animated| slot.animated = animated)
            }
            None => {
                if stepped_before {
                    state.updated = false;
                }
                if slot.animated {
                    reapply(rig.mode, &mut state, &mut transforms)
                        .map(|animated| slot.animated |= animated)
                } else {
                    Some(())
                }
            }
        };
        if ok.is_none() {
            // A bone is gone (despawned): bind again.
            commands.entity(root).remove::<(RigState, RigLodSlot)>();
        }
    }
}

/// The pose under the rig for a bone: the clip's new rotation if something rewrote it since
/// the rig did, else the one remembered.
fn base_of(b: &mut Bone, current: Quat, animated: &mut bool) -> Quat {
    if !b.wrote(current) {
        if b.has_written {
            *animated = true;
        }
        b.base = current;
    }
    b.base
}

/// One rig step: the core's eye-head step, then every bone. Whether a clip wrote a bone
/// since the rig did; `None` when a bone is gone.
fn step_rig(
    rig: &AvatarRig,
    weight: &RigWeight,
    state: &mut RigState,
    gaze: [f64; 2],
    dt: f64,
    lids: &mut RigLids,
    transforms: &mut Query<&mut Transform>,
) -> Option<bool> {
    let cfg = &*rig.config;
    let pose = state
        .eye_head
        .step(cfg, gaze, rig.distance_m.map(f64::from), dt);
    state.pose = pose;
    // The weight fades towards its target.
    let target = weight.target.clamp(0.0, 1.0);
    if !state.started {
        state.started = true;
        state.weight = target;
    }
    let max = if weight.per_sec.is_finite() {
        weight.per_sec.max(0.0) * dt as f32
    } else {
        f32::INFINITY
    };
    state.weight += (target - state.weight).clamp(-max, max);
    let w = state.weight;
    lids.pitch_deg = [pose.lids[0] as f32, pose.lids[1] as f32];
    let mean = (pose.lids[0] + pose.lids[1]) / 2.0;
    lids.down = ((-mean / cfg.eyes.down_deg).clamp(0.0, 1.0) as f32) * w;
    lids.up = ((mean / cfg.eyes.up_deg).clamp(0.0, 1.0) as f32) * w;
    // Additive: the gaze scaled by the weight; override: blended with the base.
    let scale = match rig.mode {
        RigMode::Additive => w as f64,
        RigMode::Override => 1.0,
    };
    let (up, right) = (state.up, state.right);
    let rot = |a: [f64; 2]| body_rotation(up, right, [a[0] * scale, a[1] * scale]);
    let path = state.path.as_slice();
    let (chain, eyes) = state
        .bones
        .as_mut_slice()
        .split_at_mut(state.chain_len as usize);
    // The frame above the chain: the root's descendants down to the first chain bone.
    let mut frame = Quat::IDENTITY;
    for e in &path[..state.above as usize] {
        frame *= transforms.get(e.0).ok()?.rotation;
    }
    let mut animated = false;
    let mut cum = [0.0f64; 2];
    let mut before = Quat::IDENTITY;
    for b in chain {
        cum = [
            cum[0] + pose.head[0] * b.share,
            cum[1] + pose.head[1] * b.share,
        ];
        let upto = rot(cum);
        let turn = before.inverse() * upto;
        before = upto;
        turn_bone(
            rig.mode,
            w,
            b,
            path,
            &mut frame,
            turn,
            transforms,
            &mut animated,
        )?;
    }
    // Eyes: the whole gaze of each eye (head + eye angles) in the body frame, beyond what
    // the head carries.
    let mut eyes = eyes.iter_mut();
    for (i, found) in state.has_eyes.into_iter().enumerate() {
        if !found {
            continue;
        }
        let Some(b) = eyes.next() else {
            continue;
        };
        let e = pose.eyes[i];
        let turn = before.inverse() * rot([pose.head[0] + e.yaw, pose.head[1] + e.pitch]);
        let mut f = frame;
        turn_bone(
            rig.mode,
            w,
            b,
            path,
            &mut f,
            turn,
            transforms,
            &mut animated,
        )?;
    }
    Some(animated)
}

/// Writes bone `b` turned by `turn` (root-relative): `frame` (root-relative, down to the bone's
/// parent in the chain) is carried through the bones between (`b`'s range of `path`) and the
/// bone's own local rotation without the gaze, the turn expressed in that frame, and the
/// result written over the clip's rotation (or the rest pose). `None` when a bone is gone.
#[allow(clippy::too_many_arguments)]
fn turn_bone(
    mode: RigMode,
    w: f32,
    b: &mut Bone,
    path: &[PathEntity],
    frame: &mut Quat,
    turn: Quat,
    transforms: &mut Query<&mut Transform>,
    animated: &mut bool,
) -> Option<()> {
    for e in &path[b.between[0] as usize..b.between[1] as usize] {
        *frame *= transforms.get(e.0).ok()?.rotation;
    }
    let mut t = transforms.get_mut(b.entity).ok()?;
    let base = base_of(b, t.rotation, animated);
    let local = match mode {
        RigMode::Override => b.rest,
        RigMode::Additive => base,
    };
    *frame *= local;
    b.delta = (frame.inverse() * turn * *frame).normalize();
    let out = finish(mode, base, local * b.delta, w);
    if t.rotation != out {
        t.rotation = out;
    }
    b.written = out;
    b.has_written = true;
    Some(())
}

/// The written rotation: additive is `base * delta` (the weight is in the angles); override
/// blends from the base to `target` by the weight.
fn finish(mode: RigMode, base: Quat, target: Quat, w: f32) -> Quat {
    match mode {
        RigMode::Additive => target,
        RigMode::Override if w >= 1.0 => target,
        RigMode::Override => base.slerp(target, w.max(0.0)),
    }
}

/// A LOD-skipped frame of an animated rig: the clip rewrote the bones, so the last gaze
/// rotations go on top again (override: the last target again). Whether a clip wrote a
/// bone; `None` when a bone is gone.
fn reapply(
    mode: RigMode,
    state: &mut RigState,
    transforms: &mut Query<&mut Transform>,
) -> Option<bool> {
    let w = state.weight;
    let mut animated = false;
    for b in state.bones.as_mut_slice() {
        let mut t = transforms.get_mut(b.entity).ok()?;
        if b.wrote(t.rotation) {
            continue;
        }
        let base = base_of(b, t.rotation, &mut animated);
        let local = match mode {
            RigMode::Override => b.rest,
            RigMode::Additive => base,
        };
        let out = finish(mode, base, local * b.delta, w);
        t.rotation = out;
        b.written = out;
        b.has_written = true;
    }
    Some(animated)
}
