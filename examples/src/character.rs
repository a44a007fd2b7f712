//! A small rigged humanoid generated in code: one skinned mesh (legs, torso, shoulders, neck,
//! head, upper and lower arms, hands; low-poly capsules, cylinders and ellipsoids welded at
//! the joints by blended skin weights) on a skeleton named as Mixamo names its bones
//! (`mixamorig:Hips`, `Spine`, `Spine1`, `Spine2`, `Neck`, `Head`, `LeftEye`, `RightEye`,
//! `LeftShoulder`, `LeftArm`, `LeftForeArm`, `LeftHand`, the right side likewise), eyes
//! (sclera and pupil parented to the eye bones), upper lids, and an idle clip (breathing on
//! the spine, typing on the forearms and hands) played in a loop by bevy's
//! `AnimationPlayer` through an `AnimationGraph`.
//!
//! The character's own frame faces +Z with +X on its left, as a Mixamo export does; its
//! `Armature` entity is turned half a turn under the avatar's root (a desk frame, where the
//! avatar looks along -Z), so the rig's forward there is `-Z`. Every bone's rest rotation is
//! the identity: the bind pose is the seated typing pose itself.
//!
//! [`ArmPose`] drives the right arm (shoulder, elbow, wrist) about the desk's vertical axis,
//! over the clip, for a reach planner; the rest of the time the arm shows the clip.

use bevy::animation::animation_curves::{AnimatableCurve, AnimatableKeyframeCurve};
use bevy::animation::graph::{AnimationGraph, AnimationGraphHandle, AnimationNodeIndex};
use bevy::animation::{
    AnimatedBy, AnimationClip, AnimationPlayer, AnimationTargetId, animated_field,
};
use bevy::camera::visibility::DynamicSkinnedMeshBounds;
use bevy::mesh::VertexAttributeValues;
use bevy::mesh::skinning::{SkinnedMesh, SkinnedMeshInverseBindposes};
use bevy::prelude::*;
use bevy_visual_roadmap::{RigLids, VisualRoadmapSystems};
use visual_roadmap_worlds::office::scene::{HeadPart, Shape};

use crate::office::SharedAssets;

/// The prefix of every bone name (Mixamo's).
pub const PREFIX: &str = "mixamorig:";

/// The bones: name without [`PREFIX`], parent index. Parents come before children.
pub const BONES: [(&str, Option<usize>); 16] = [
    ("Hips", None),
    ("Spine", Some(HIPS)),
    ("Spine1", Some(SPINE)),
    ("Spine2", Some(SPINE1)),
    ("Neck", Some(SPINE2)),
    ("Head", Some(NECK)),
    ("LeftEye", Some(HEAD)),
    ("RightEye", Some(HEAD)),
    ("LeftShoulder", Some(SPINE2)),
    ("LeftArm", Some(LEFT_SHOULDER)),
    ("LeftForeArm", Some(LEFT_ARM)),
    ("LeftHand", Some(LEFT_FORE_ARM)),
    ("RightShoulder", Some(SPINE2)),
    ("RightArm", Some(RIGHT_SHOULDER)),
    ("RightForeArm", Some(RIGHT_ARM)),
    ("RightHand", Some(RIGHT_FORE_ARM)),
];

/// Index of `mixamorig:Hips` in [`BONES`] (and in [`Humanoid::joints`]).
pub const HIPS: usize = 0;
/// Index of `mixamorig:Spine`.
pub const SPINE: usize = 1;
/// Index of `mixamorig:Spine1`.
pub const SPINE1: usize = 2;
/// Index of `mixamorig:Spine2` (the rig's spine bone).
pub const SPINE2: usize = 3;
/// Index of `mixamorig:Neck`.
pub const NECK: usize = 4;
/// Index of `mixamorig:Head`.
pub const HEAD: usize = 5;
/// Index of `mixamorig:LeftEye`.
pub const LEFT_EYE: usize = 6;
/// Index of `mixamorig:RightEye`.
pub const RIGHT_EYE: usize = 7;
/// Index of `mixamorig:LeftShoulder`.
pub const LEFT_SHOULDER: usize = 8;
/// Index of `mixamorig:LeftArm` (the shoulder joint).
pub const LEFT_ARM: usize = 9;
/// Index of `mixamorig:LeftForeArm` (the elbow).
pub const LEFT_FORE_ARM: usize = 10;
/// Index of `mixamorig:LeftHand` (the wrist).
pub const LEFT_HAND: usize = 11;
/// Index of `mixamorig:RightShoulder`.
pub const RIGHT_SHOULDER: usize = 12;
/// Index of `mixamorig:RightArm` (the shoulder joint).
pub const RIGHT_ARM: usize = 13;
/// Index of `mixamorig:RightForeArm` (the elbow).
pub const RIGHT_FORE_ARM: usize = 14;
/// Index of `mixamorig:RightHand` (the wrist).
pub const RIGHT_HAND: usize = 15;

/// The bones the idle clip animates (the rig owns neck, head and eyes; the clip leaves them).
pub const CLIP_BONES: [usize; 6] = [
    SPINE1,
    SPINE2,
    LEFT_FORE_ARM,
    LEFT_HAND,
    RIGHT_FORE_ARM,
    RIGHT_HAND,
];

/// Length of the idle clip, seconds (one breath; the typing frequencies fit it whole, so it
/// loops seamlessly).
pub const CLIP_SECS: f32 = 4.0;
/// Keyframes per second of the idle clip.
const KEYS_PER_SEC: f32 = 30.0;

/// The head's centre in the character's frame (the scene's head parts are around it).
pub const HEAD_CENTER: Vec3 = Vec3::new(0.0, 1.2, 0.0);

/// A bone's full name, e.g. `mixamorig:Head`.
pub fn bone_name(index: usize) -> String {
    format!("{PREFIX}{}", BONES[index].0)
}

/// The index in [`BONES`] of a full bone name (`mixamorig:RightForeArm`).
pub fn bone_index(name: &str) -> Option<usize> {
    let short = name.strip_prefix(PREFIX)?;
    BONES.iter().position(|b| b.0 == short)
}

/// The names from the hips down to `index` (the path an [`AnimationTargetId`] is made of).
fn bone_path(index: usize) -> Vec<Name> {
    let mut path = vec![index];
    while let Some(p) = BONES[*path.last().unwrap_or(&HIPS)].1 {
        path.push(p);
    }
    path.into_iter()
        .rev()
        .map(|i| Name::new(bone_name(i)))
        .collect()
}

/// The animation target id of a bone (its name path from the hips, as glTF importers make
/// them).
pub fn target_id(index: usize) -> AnimationTargetId {
    AnimationTargetId::from_names(bone_path(index).iter())
}

/// A point given in the scene's head-local coordinates (origin the head centre, face -Z) in
/// the character's frame (face +Z).
pub fn head_to_character(p: Vec3) -> Vec3 {
    HEAD_CENTER + Vec3::new(-p.x, p.y, -p.z)
}

/// The bind pose: every bone's position in the character's frame (metres; rotations are the
/// identity).
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Bone positions in the character's frame, indexed as [`BONES`].
    pub positions: [Vec3; 16],
}

impl Skeleton {
    /// The seated typing pose, with the eye bones at `eyes` (left, right; the character's
    /// frame).
    pub fn new(eyes: [Vec3; 2]) -> Skeleton {
        let mut p = [Vec3::ZERO; 16];
        p[HIPS] = Vec3::new(0.0, 0.56, -0.1);
        p[SPINE] = Vec3::new(0.0, 0.66, -0.1);
        p[SPINE1] = Vec3::new(0.0, 0.78, -0.095);
        p[SPINE2] = Vec3::new(0.0, 0.9, -0.085);
        p[NECK] = Vec3::new(0.0, 1.04, -0.05);
        p[HEAD] = Vec3::new(0.0, 1.11, -0.025);
        p[LEFT_EYE] = eyes[0];
        p[RIGHT_EYE] = eyes[1];
        // Left side (+X); the right side mirrors it.
        let side = [
            (LEFT_SHOULDER, Vec3::new(0.05, 1.0, -0.07)),
            (LEFT_ARM, Vec3::new(0.17, 0.99, -0.07)),
            (LEFT_FORE_ARM, Vec3::new(0.2, 0.79, 0.1)),
            (LEFT_HAND, Vec3::new(0.12, 0.8, 0.38)),
        ];
        for (i, v) in side {
            p[i] = v;
            p[i + (RIGHT_SHOULDER - LEFT_SHOULDER)] = Vec3::new(-v.x, v.y, v.z);
        }
        Skeleton { positions: p }
    }

    /// The pose with the eyes where the scene's head parts `left_eye` / `right_eye` are
    /// (defaults when the scene has none).
    pub fn for_head(parts: &[HeadPart]) -> Skeleton {
        let eye = |name: &str, x: f32| {
            parts
                .iter()
                .find(|p| p.name == name)
                .map_or(Vec3::new(x, 0.018, -0.078), |p| {
                    Vec3::from(p.shape.center())
                })
        };
        Skeleton::new([
            head_to_character(eye("left_eye", -0.03)),
            head_to_character(eye("right_eye", 0.03)),
        ])
    }

    /// Bone `index`'s translation relative to its parent (its local `Transform`).
    pub fn local_translation(&self, index: usize) -> Vec3 {
        match BONES[index].1 {
            Some(parent) => self.positions[index] - self.positions[parent],
            None => self.positions[index],
        }
    }

    /// The inverse bind matrices, indexed as [`BONES`] (the joints of the skinned mesh).
    pub fn inverse_bindposes(&self) -> Vec<Mat4> {
        self.positions
            .iter()
            .map(|p| Mat4::from_translation(-*p))
            .collect()
    }
}

/// Weights of a vertex at `s` along a part's axis: `bones[i]` up to `cuts[i]`, blended
/// linearly with `bones[i + 1]` over `blend` either side of each cut (cuts increasing, at
/// least `2 * blend` apart). Returns joint indices and weights (summing to 1).
pub fn blend_weights(bones: &[usize], cuts: &[f32], blend: f32, s: f32) -> ([u16; 4], [f32; 4]) {
    let single = |b: usize| ([b as u16, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]);
    for (i, &c) in cuts.iter().enumerate() {
        if s < c - blend {
            return single(bones[i]);
        }
        if s <= c + blend {
            let t = if blend > 0.0 {
                ((s - (c - blend)) / (2.0 * blend)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return (
                [bones[i] as u16, bones[i + 1] as u16, 0, 0],
                [1.0 - t, t, 0.0, 0.0],
            );
        }
    }
    single(bones[cuts.len().min(bones.len() - 1)])
}

/// One piece of the body: its mesh in the character's frame and how it is skinned.
struct Part {
    mesh: Mesh,
    /// Weights are a function of the position along `axis` from `origin`.
    origin: Vec3,
    axis: Vec3,
    bones: Vec<usize>,
    cuts: Vec<f32>,
    blend: f32,
    color: [u8; 3],
}

/// A capsule of `radius` from `a` to `b`.
fn capsule(a: Vec3, b: Vec3, radius: f32) -> Mesh {
    let d = b - a;
    Capsule3d::new(radius, d.length())
        .mesh()
        .rings(4)
        .latitudes(8)
        .longitudes(12)
        .build()
        .transformed_by(
            Transform::from_translation((a + b) / 2.0)
                .with_rotation(Quat::from_rotation_arc(Vec3::Y, d.normalize())),
        )
}

/// An ellipsoid of `radii` at `center`, its axes turned by `rotation`.
fn ellipsoid(center: Vec3, radii: Vec3, rotation: Quat) -> Mesh {
    Sphere::new(1.0)
        .mesh()
        .uv(16, 10)
        .transformed_by(Transform {
            translation: center,
            rotation,
            scale: radii,
        })
}

/// A limb from joint `a` (bone `parent` above it, `bone` from it) to joint `b` (bone
/// `child` beyond): welded at both joints.
fn limb(
    s: &Skeleton,
    parent: usize,
    bone: usize,
    child: usize,
    radius: f32,
    color: [u8; 3],
) -> Part {
    let (a, b) = (s.positions[bone], s.positions[child]);
    Part {
        mesh: capsule(a, b, radius),
        origin: a,
        axis: (b - a).normalize(),
        bones: vec![parent, bone, child],
        cuts: vec![0.0, (b - a).length()],
        blend: 0.03,
        color,
    }
}

/// A part carried by one bone.
fn rigid(mesh: Mesh, bone: usize, color: [u8; 3]) -> Part {
    Part {
        mesh,
        origin: Vec3::ZERO,
        axis: Vec3::Y,
        bones: vec![bone],
        cuts: Vec::new(),
        blend: 0.0,
        color,
    }
}

/// Colours of the body (sRGB): skin, neck, trousers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyColors {
    /// Shirt (torso, shoulders, upper arms).
    pub shirt: [u8; 3],
    /// Face and hands.
    pub skin: [u8; 3],
    /// Neck (a shade darker, as the scene's head has it).
    pub neck: [u8; 3],
    /// Legs.
    pub trousers: [u8; 3],
}

impl BodyColors {
    /// `shirt` with the scene head's `skin` and `neck` colours (defaults when missing).
    pub fn new(shirt: [u8; 3], head: &[HeadPart]) -> BodyColors {
        let color = |name: &str, default: [u8; 3]| {
            head.iter()
                .find(|p| p.name == name)
                .map_or(default, |p| p.color)
        };
        BodyColors {
            shirt,
            skin: color("skin", [232, 186, 150]),
            neck: color("neck", [222, 176, 140]),
            trousers: [50, 55, 80],
        }
    }
}

/// The body's skinned mesh (joints indexed as [`BONES`], vertex colours from `colors`), in
/// the character's frame. The head's skin is the scene's `skin` ellipsoid when `head` has
/// one.
pub fn body_mesh(s: &Skeleton, head: &[HeadPart], colors: BodyColors) -> Mesh {
    let p = &s.positions;
    let mut parts = Vec::new();
    // Legs, seated: thighs forward, shins down (carried by the hips).
    for x in [0.09f32, -0.09] {
        let hip = Vec3::new(x, 0.55, -0.1);
        let knee = Vec3::new(x * 1.1, 0.55, 0.3);
        let ankle = Vec3::new(x * 1.1, 0.09, 0.33);
        parts.push(rigid(capsule(hip, knee, 0.075), HIPS, colors.trousers));
        parts.push(rigid(capsule(knee, ankle, 0.055), HIPS, colors.trousers));
        parts.push(rigid(
            ellipsoid(
                ankle + Vec3::new(0.0, -0.04, 0.06),
                Vec3::new(0.045, 0.03, 0.11),
                Quat::IDENTITY,
            ),
            HIPS,
            [35, 35, 38],
        ));
    }
    // Torso: an elliptic cylinder bending along the spine.
    let (bottom, top) = (0.5f32, 1.03f32);
    parts.push(Part {
        mesh: Cylinder::new(1.0, top - bottom)
            .mesh()
            .resolution(16)
            .segments(10)
            .build()
            .transformed_by(
                Transform::from_xyz(0.0, (bottom + top) / 2.0, -0.09)
                    .with_scale(Vec3::new(0.16, 1.0, 0.105)),
            ),
        origin: Vec3::ZERO,
        axis: Vec3::Y,
        bones: vec![HIPS, SPINE, SPINE1, SPINE2],
        cuts: vec![
            (p[SPINE].y + p[HIPS].y) / 2.0 + 0.01,
            (p[SPINE1].y + p[SPINE].y) / 2.0 + 0.01,
            (p[SPINE2].y + p[SPINE1].y) / 2.0,
        ],
        blend: 0.04,
        color: colors.shirt,
    });
    // Shoulders: across the top of the chest, welded to the shoulder bones.
    parts.push(Part {
        mesh: capsule(
            p[RIGHT_ARM] + Vec3::new(0.0, -0.01, 0.0),
            p[LEFT_ARM] + Vec3::new(0.0, -0.01, 0.0),
            0.06,
        ),
        origin: Vec3::ZERO,
        axis: Vec3::X,
        bones: vec![RIGHT_SHOULDER, SPINE2, LEFT_SHOULDER],
        cuts: vec![-0.09, 0.09],
        blend: 0.03,
        color: colors.shirt,
    });
    // Neck: from the chest into the head.
    parts.push(Part {
        mesh: Cylinder::new(0.042, 0.18)
            .mesh()
            .resolution(12)
            .segments(6)
            .build()
            .transformed_by(Transform::from_xyz(0.0, 1.06, -0.03)),
        origin: Vec3::ZERO,
        axis: Vec3::Y,
        bones: vec![SPINE2, NECK, HEAD],
        cuts: vec![1.0, 1.1],
        blend: 0.03,
        color: colors.neck,
    });
    // Head: the scene's skin ellipsoid, carried by the head bone.
    let (center, radii) = head
        .iter()
        .find(|h| h.name == "skin")
        .and_then(|h| match h.shape {
            Shape::Ellipsoid { center, radii } => {
                Some((head_to_character(Vec3::from(center)), Vec3::from(radii)))
            }
            _ => None,
        })
        .unwrap_or((HEAD_CENTER, Vec3::new(0.078, 0.105, 0.092)));
    parts.push(rigid(
        ellipsoid(center, radii, Quat::IDENTITY),
        HEAD,
        colors.skin,
    ));
    // Arms and hands, both sides.
    for (shoulder, arm, fore, hand) in [
        (LEFT_SHOULDER, LEFT_ARM, LEFT_FORE_ARM, LEFT_HAND),
        (RIGHT_SHOULDER, RIGHT_ARM, RIGHT_FORE_ARM, RIGHT_HAND),
    ] {
        parts.push(limb(s, shoulder, arm, fore, 0.045, colors.shirt));
        parts.push(limb(s, arm, fore, hand, 0.036, colors.skin));
        let dir = (p[hand] - p[fore]).normalize();
        parts.push(Part {
            mesh: ellipsoid(
                p[hand] + dir * 0.06,
                Vec3::new(0.042, 0.017, 0.07),
                Quat::from_rotation_arc(Vec3::Z, dir),
            ),
            origin: p[hand],
            axis: dir,
            bones: vec![fore, hand],
            cuts: vec![0.0],
            blend: 0.02,
            color: colors.skin,
        });
    }
    let mut body: Option<Mesh> = None;
    for part in parts {
        let mesh = skin(part);
        match body.as_mut() {
            None => body = Some(mesh),
            Some(b) => {
                if let Err(e) = b.merge(&mesh) {
                    // The parts are generated with the same attributes: not reachable.
                    error!("character mesh: {e}");
                }
            }
        }
    }
    body.unwrap_or_else(|| Mesh::from(Sphere::new(0.1)))
}

/// A part's mesh with its joint indices, weights and vertex colour.
fn skin(part: Part) -> Mesh {
    let positions: Vec<Vec3> = match part.mesh.attribute(Mesh::ATTRIBUTE_POSITION) {
        Some(VertexAttributeValues::Float32x3(v)) => v.iter().map(|p| Vec3::from(*p)).collect(),
        _ => Vec::new(),
    };
    let (mut joints, mut weights) = (Vec::new(), Vec::new());
    for v in &positions {
        let (j, w) = blend_weights(
            &part.bones,
            &part.cuts,
            part.blend,
            (*v - part.origin).dot(part.axis),
        );
        joints.push(j);
        weights.push(w);
    }
    let c = Color::srgb_u8(part.color[0], part.color[1], part.color[2])
        .to_linear()
        .to_f32_array();
    part.mesh
        .with_inserted_attribute(
            Mesh::ATTRIBUTE_JOINT_INDEX,
            VertexAttributeValues::Uint16x4(joints),
        )
        .with_inserted_attribute(Mesh::ATTRIBUTE_JOINT_WEIGHT, weights)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, vec![c; positions.len()])
}

/// Breathing (0 exhaled .. 1 inhaled) at `t` seconds.
fn breath(t: f32) -> f32 {
    0.5 - 0.5 * (std::f32::consts::TAU * t / CLIP_SECS).cos()
}

/// The idle clip's rotation of clip bone `bone` at `t` seconds (bones rest at the identity).
pub fn clip_rotation(bone: usize, t: f32) -> Quat {
    let wave = |hz: f32, phase: f32| (std::f32::consts::TAU * hz * t + phase).sin();
    let deg = f32::to_radians;
    match bone {
        // Breathing: the chest lifts and leans back a little.
        SPINE1 => Quat::from_rotation_x(-deg(1.2) * breath(t)),
        SPINE2 => Quat::from_rotation_x(-deg(1.8) * breath(t)),
        // Typing: forearms bob, hands tap (frequencies in whole cycles per clip).
        LEFT_FORE_ARM => {
            Quat::from_rotation_x(deg(2.5) * wave(2.0, 0.0))
                * Quat::from_rotation_y(deg(1.5) * wave(1.25, 0.4))
        }
        RIGHT_FORE_ARM => {
            Quat::from_rotation_x(deg(2.5) * wave(2.0, 1.9))
                * Quat::from_rotation_y(deg(1.5) * wave(1.25, 2.6))
        }
        LEFT_HAND => Quat::from_rotation_x(deg(7.0) * wave(3.0, 0.8)),
        RIGHT_HAND => Quat::from_rotation_x(deg(7.0) * wave(3.0, 2.9)),
        _ => Quat::IDENTITY,
    }
}

/// The idle clip: [`clip_rotation`] of every [`CLIP_BONES`] bone, keyed 30 times a second
/// over [`CLIP_SECS`] (its last key equals its first: it loops without a seam).
pub fn idle_clip() -> AnimationClip {
    let mut clip = AnimationClip::default();
    let n = (CLIP_SECS * KEYS_PER_SEC).round() as usize;
    for bone in CLIP_BONES {
        let keys = (0..=n).map(|k| {
            let t = k as f32 / KEYS_PER_SEC;
            (t, clip_rotation(bone, t))
        });
        match AnimatableKeyframeCurve::new(keys) {
            Ok(curve) => clip.add_curve_to_target(
                target_id(bone),
                AnimatableCurve::new(animated_field!(Transform::rotation), curve),
            ),
            // Two or more keys at increasing times: not reachable.
            Err(e) => error!("idle clip of {}: {e:?}", bone_name(bone)),
        }
    }
    clip
}

/// What every character shares: the bind pose, its inverse bind matrices, the body's
/// material, the idle clip's graph.
#[derive(Debug, Clone)]
pub struct CharacterAssets {
    /// The bind pose.
    pub skeleton: Skeleton,
    /// Inverse bind matrices of [`CharacterAssets::skeleton`].
    pub inverse_bindposes: Handle<SkinnedMeshInverseBindposes>,
    /// White, shaded: the body's vertex colours show through.
    pub material: Handle<StandardMaterial>,
    /// The idle clip's graph and its node.
    pub graph: Handle<AnimationGraph>,
    /// The clip's node in [`CharacterAssets::graph`].
    pub clip: AnimationNodeIndex,
}

impl CharacterAssets {
    /// Builds the shared assets for characters with `skeleton`.
    pub fn new(
        skeleton: Skeleton,
        bindposes: &mut Assets<SkinnedMeshInverseBindposes>,
        materials: &mut Assets<StandardMaterial>,
        clips: &mut Assets<AnimationClip>,
        graphs: &mut Assets<AnimationGraph>,
    ) -> CharacterAssets {
        let inverse_bindposes = bindposes.add(SkinnedMeshInverseBindposes::from(
            skeleton.inverse_bindposes(),
        ));
        let material = materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.85,
            ..default()
        });
        let (graph, clip) = AnimationGraph::from_clip(clips.add(idle_clip()));
        CharacterAssets {
            skeleton,
            inverse_bindposes,
            material,
            graph: graphs.add(graph),
            clip,
        }
    }
}

/// A spawned character's entities: put on the avatar's root.
#[derive(Component, Debug, Clone)]
pub struct Humanoid {
    /// The `Armature` (the character's frame; carries the `AnimationPlayer`).
    pub armature: Entity,
    /// The bones, indexed as [`BONES`].
    pub joints: Vec<Entity>,
    /// The face's frame (child of the head bone at the head's centre, looking along its -Z):
    /// the head the idle motion's gizmos and glances use.
    pub face: Entity,
    /// The upper lids' pivots (left, right), children of the head bone at the eyes' centres.
    pub lids: [Entity; 2],
}

impl Humanoid {
    /// The bone of a full name (`mixamorig:RightForeArm`).
    pub fn bone(&self, name: &str) -> Option<Entity> {
        bone_index(name).and_then(|i| self.joints.get(i).copied())
    }
}

/// The right arm's pose over the clip: `Some([shoulder, elbow, wrist])` radians about the
/// desk's vertical axis (+Y of the avatar's root; positive counter-clockwise seen from
/// above, towards the avatar's left), each joint relative to the bone above it, 0 the bind
/// pose (the forearm towards the keyboard); `None` (default) the clip's pose. Put it on the
/// avatar's root beside [`Humanoid`].
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub struct ArmPose {
    /// The right arm's joint angles, or `None` for the clip's pose.
    pub right: Option<[f32; 3]>,
    /// Whether the bones hold a pose written by [`ArmPose`] (to put them back on clear).
    applied: bool,
}

impl ArmPose {
    /// Drives the right arm: shoulder (`mixamorig:RightArm`), elbow (`RightForeArm`) and
    /// wrist (`RightHand`) turned about the desk's vertical axis, radians.
    pub fn set_arm_pose(&mut self, shoulder: f32, elbow: f32, wrist: f32) {
        self.right = Some([shoulder, elbow, wrist]);
    }

    /// Back to the clip's pose.
    pub fn clear(&mut self) {
        self.right = None;
    }
}

/// Spawns the skeleton (bones, face frame, lid pivots; no meshes) of a character whose head
/// centre is at `head_center` in `root`'s frame, turned to look along `root`'s -Z. Every bone
/// carries its `Name`, its [`AnimationTargetId`] and `AnimatedBy` the armature.
pub fn spawn_skeleton(
    commands: &mut Commands,
    root: Entity,
    skeleton: &Skeleton,
    head_center: Vec3,
) -> Humanoid {
    let armature = commands
        .spawn((
            Name::new("Armature"),
            Transform::from_translation(head_center - HEAD_CENTER)
                .with_rotation(Quat::from_rotation_y(std::f32::consts::PI)),
            Visibility::default(),
            ChildOf(root),
        ))
        .id();
    let mut joints: Vec<Entity> = Vec::with_capacity(BONES.len());
    for (i, (_, parent)) in BONES.iter().enumerate() {
        let parent = parent.map_or(armature, |p| joints[p]);
        joints.push(
            commands
                .spawn((
                    Name::new(bone_name(i)),
                    Transform::from_translation(skeleton.local_translation(i)),
                    Visibility::default(),
                    target_id(i),
                    AnimatedBy(armature),
                    ChildOf(parent),
                ))
                .id(),
        );
    }
    let head = joints[HEAD];
    let face = commands
        .spawn((
            Name::new("face"),
            Transform::from_translation(HEAD_CENTER - skeleton.positions[HEAD])
                .with_rotation(Quat::from_rotation_y(std::f32::consts::PI)),
            Visibility::default(),
            ChildOf(head),
        ))
        .id();
    let lids = [LEFT_EYE, RIGHT_EYE].map(|eye| {
        commands
            .spawn((
                Name::new(if eye == LEFT_EYE {
                    "LeftLid"
                } else {
                    "RightLid"
                }),
                Transform::from_translation(skeleton.positions[eye] - skeleton.positions[HEAD]),
                Visibility::default(),
                ChildOf(head),
            ))
            .id()
    });
    let humanoid = Humanoid {
        armature,
        joints,
        face,
        lids,
    };
    commands
        .entity(root)
        .insert((humanoid.clone(), ArmPose::default()));
    humanoid
}

/// Spawns a whole character under `root` (a desk frame): the skeleton ([`spawn_skeleton`]),
/// the skinned body in `colors`, the scene's head parts (hair, ears, nose, mouth on the
/// face; sclera and pupils on the eye bones; `neck` and `skin` are in the body), upper lids,
/// and the idle clip looping, its speed and phase from `seed`.
#[allow(clippy::too_many_arguments)]
pub fn spawn_character(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    shared: &mut SharedAssets,
    assets: &CharacterAssets,
    root: Entity,
    head: &[HeadPart],
    head_center: Vec3,
    colors: BodyColors,
    seed: u64,
) -> Humanoid {
    let h = spawn_skeleton(commands, root, &assets.skeleton, head_center);
    let s = &assets.skeleton;
    // The body.
    let mut body = body_mesh(s, head, colors);
    if let Err(e) = body.generate_skinned_mesh_bounds() {
        warn!("character body: no skinned bounds ({e:?}); culled by its bind pose");
    }
    commands.spawn((
        Name::new("Body"),
        Mesh3d(meshes.add(body)),
        MeshMaterial3d(assets.material.clone()),
        SkinnedMesh {
            inverse_bindposes: assets.inverse_bindposes.clone(),
            joints: h.joints.clone(),
        },
        DynamicSkinnedMeshBounds,
        Transform::default(),
        ChildOf(h.armature),
    ));
    // The head's parts: on the face, or on an eye bone.
    for part in head {
        let eye = match part.name.as_str() {
            "skin" | "neck" => continue,
            "left_eye" | "left_pupil" => Some(LEFT_EYE),
            "right_eye" | "right_pupil" => Some(RIGHT_EYE),
            _ => None,
        };
        let (mesh, mut transform) = shared.mesh(meshes, &part.shape);
        let material = shared.material(materials, part.color, false);
        let parent = match eye {
            Some(e) => {
                // In the eye bone's frame (the character's axes, face +Z).
                transform.translation = head_to_character(transform.translation) - s.positions[e];
                transform.rotation =
                    Quat::from_rotation_y(std::f32::consts::PI) * transform.rotation;
                h.joints[e]
            }
            None => h.face,
        };
        commands.spawn((
            Name::new(part.name.clone()),
            Mesh3d(mesh),
            MeshMaterial3d(material),
            transform,
            ChildOf(parent),
        ));
    }
    // Upper lids: a skin-coloured cap over each eye's top, turned with the lid's pitch.
    let eye_radius = head
        .iter()
        .find(|p| p.name == "left_eye")
        .and_then(|p| match p.shape {
            Shape::Ellipsoid { radii, .. } => Some(radii[0]),
            _ => None,
        })
        .unwrap_or(0.013);
    let lid_mesh = shared.mesh_with(meshes, "lid cap", || lid_cap_mesh(LID_RIM_DEG));
    let lid_material = shared.material(materials, colors.skin, false);
    for lid in h.lids {
        commands.spawn((
            Name::new("lid"),
            Mesh3d(lid_mesh.clone()),
            MeshMaterial3d(lid_material.clone()),
            // A thin shell just outside the eyeball, pivoting about the eye's centre.
            Transform::from_scale(Vec3::splat(1.08 * eye_radius)),
            ChildOf(lid),
        ));
    }
    // The clip, each avatar at its own phase and pace.
    let u = |k: u64| {
        let x = seed.wrapping_add(k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        ((x >> 40) as f32) / (1u64 << 24) as f32
    };
    let mut player = AnimationPlayer::default();
    player
        .play(assets.clip)
        .repeat()
        .set_speed(0.85 + 0.3 * u(1))
        .seek_to(CLIP_SECS * u(2));
    commands
        .entity(h.armature)
        .insert((player, AnimationGraphHandle(assets.graph.clone())));
    h
}

/// The characters' systems: the right arm's [`ArmPose`] and the lids from the rig's
/// [`RigLids`], after the rig and the clip, before transform propagation.
#[derive(Debug, Clone, Copy, Default)]
pub struct CharacterPlugin;

impl Plugin for CharacterPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(
            PostUpdate,
            (apply_arm_pose, apply_lids)
                .after(VisualRoadmapSystems::Rig)
                .after(bevy::app::AnimationSystems)
                .before(bevy::transform::TransformSystems::Propagate),
        );
    }
}

/// Writes the right arm's bones from [`ArmPose`]: bone k's local rotation is the desk's
/// vertical turn by its angle, seen in the frame the bone's parent has now (so the chain
/// turns as a planar arm about vertical joints wherever the spine leans).
pub fn apply_arm_pose(
    mut avatars: Query<(&Humanoid, &mut ArmPose)>,
    mut transforms: Query<&mut Transform>,
) {
    for (h, mut pose) in &mut avatars {
        let chain = [RIGHT_ARM, RIGHT_FORE_ARM, RIGHT_HAND];
        let Some(angles) = pose.right else {
            if pose.applied {
                // The shoulder is not in the clip: back to its bind pose.
                if let Ok(mut t) = transforms.get_mut(h.joints[RIGHT_ARM]) {
                    t.rotation = Quat::IDENTITY;
                }
                pose.applied = false;
            }
            continue;
        };
        // The parent's rotation relative to the root: armature, hips ... right shoulder.
        let mut frame = Quat::IDENTITY;
        let mut above = vec![h.armature];
        let mut p = BONES[RIGHT_ARM].1;
        let mut path = Vec::new();
        while let Some(i) = p {
            path.push(h.joints[i]);
            p = BONES[i].1;
        }
        above.extend(path.into_iter().rev());
        for e in above {
            if let Ok(t) = transforms.get(e) {
                frame *= t.rotation;
            }
        }
        for (k, bone) in chain.into_iter().enumerate() {
            let Ok(mut t) = transforms.get_mut(h.joints[bone]) else {
                continue;
            };
            let turn = frame.inverse() * Quat::from_rotation_y(angles[k]) * frame;
            t.rotation = turn.normalize();
            frame *= t.rotation;
        }
        pose.applied = true;
    }
}

/// Latitude (degrees above the eye's equator) of the upper lid's rim at rest: the lid covers
/// the top of the iris, as a relaxed upper lid does.
const LID_RIM_DEG: f32 = 22.0;

/// A unit spherical cap around +Y, from the pole down to latitude `rim_deg`: the upper lid
/// as a shell over the eyeball (a whole sphere above the eye reads as a bulge).
fn lid_cap_mesh(rim_deg: f32) -> Mesh {
    use bevy::asset::RenderAssetUsages;
    use bevy::mesh::{Indices, PrimitiveTopology};
    let (rings, segments) = (8u32, 24u32);
    let polar_max = (90.0 - rim_deg).to_radians();
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for r in 0..=rings {
        let polar = polar_max * r as f32 / rings as f32;
        for k in 0..=segments {
            let az = std::f32::consts::TAU * k as f32 / segments as f32;
            positions.push([polar.sin() * az.cos(), polar.cos(), polar.sin() * az.sin()]);
            uvs.push([k as f32 / segments as f32, r as f32 / rings as f32]);
        }
    }
    let mut indices = Vec::new();
    let row = segments + 1;
    for r in 0..rings {
        for k in 0..segments {
            let (a, b) = (r * row + k, (r + 1) * row + k);
            // Counter-clockwise seen from outside.
            indices.extend_from_slice(&[a, a + 1, b, a + 1, b + 1, b]);
        }
    }
    let normals = positions.clone();
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
    .with_inserted_attribute(Mesh::ATTRIBUTE_UV_0, uvs)
    .with_inserted_indices(Indices::U32(indices))
}

/// Turns the lid pivots by the rig's lid pitch (negative: down).
pub fn apply_lids(avatars: Query<(&Humanoid, &RigLids)>, mut transforms: Query<&mut Transform>) {
    for (h, lids) in &avatars {
        for (i, lid) in h.lids.iter().enumerate() {
            if let Ok(mut t) = transforms.get_mut(*lid) {
                let r = Quat::from_rotation_x(-lids.pitch_deg[i].to_radians());
                if t.rotation != r {
                    t.rotation = r;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy::time::TimeUpdateStrategy;
    use bevy_visual_roadmap::{AvatarRig, AvatarRigPlugin, RigBones, RigGaze, RigMode, RigState};
    use std::time::Duration;

    /// The angle between two rotations, radians (atan2: exact near zero, unlike acos).
    fn qangle(a: Quat, b: Quat) -> f32 {
        let d = a.inverse() * b;
        2.0 * Vec3::new(d.x, d.y, d.z).length().atan2(d.w.abs())
    }

    fn scene_head() -> Vec<HeadPart> {
        crate::office::load_scene(&crate::assets_root().join("office/scene.ron"))
            .unwrap()
            .head
    }

    #[test]
    fn bones_are_named_as_the_mixamo_preset_names_them() {
        let preset = RigBones::mixamo();
        let names: Vec<String> = (0..BONES.len()).map(bone_name).collect();
        for wanted in [
            Some(preset.head.clone()),
            preset.neck.clone(),
            preset.spine.clone(),
            preset.left_eye.clone(),
            preset.right_eye.clone(),
        ] {
            let wanted = wanted.unwrap();
            assert!(names.contains(&wanted), "{wanted} not in {names:?}");
        }
        for (i, n) in names.iter().enumerate() {
            assert_eq!(bone_index(n), Some(i));
            if let Some(p) = BONES[i].1 {
                assert!(p < i, "parents come first");
            }
        }
    }

    #[test]
    fn skin_weights_sum_to_one_and_joints_are_in_range() {
        let head = scene_head();
        let s = Skeleton::for_head(&head);
        let mesh = body_mesh(&s, &head, BodyColors::new([52, 101, 164], &head));
        let n = mesh.count_vertices();
        assert!(n > 500, "{n} vertices");
        let Some(VertexAttributeValues::Uint16x4(joints)) =
            mesh.attribute(Mesh::ATTRIBUTE_JOINT_INDEX)
        else {
            panic!("no joint indices")
        };
        let Some(VertexAttributeValues::Float32x4(weights)) =
            mesh.attribute(Mesh::ATTRIBUTE_JOINT_WEIGHT)
        else {
            panic!("no joint weights")
        };
        assert_eq!((joints.len(), weights.len()), (n, n));
        let mut used = [false; 16];
        for (j, w) in joints.iter().zip(weights) {
            let sum: f32 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-6, "weights {w:?} sum to {sum}");
            for (ji, wi) in j.iter().zip(w) {
                assert!((*ji as usize) < BONES.len(), "joint {ji}");
                assert!(*wi >= 0.0);
                if *wi > 0.0 {
                    used[*ji as usize] = true;
                }
            }
        }
        // Every bone but the eyes (their meshes are rigid children) moves skin.
        for (i, u) in used.iter().enumerate() {
            assert_eq!(*u, i != LEFT_EYE && i != RIGHT_EYE, "{}", bone_name(i));
        }
        assert_eq!(s.inverse_bindposes().len(), BONES.len());
        // The bind pose maps each joint to the origin of its inverse bind matrix.
        for (i, m) in s.inverse_bindposes().iter().enumerate() {
            assert!(m.transform_point3(s.positions[i]).length() < 1e-6);
        }
    }

    #[test]
    fn welded_weights_blend_across_the_joints() {
        let bones = [1, 2, 3];
        let cuts = [0.0, 1.0];
        assert_eq!(
            blend_weights(&bones, &cuts, 0.1, -0.5),
            ([1, 0, 0, 0], [1.0, 0.0, 0.0, 0.0])
        );
        assert_eq!(
            blend_weights(&bones, &cuts, 0.1, 0.0).1,
            [0.5, 0.5, 0.0, 0.0]
        );
        assert_eq!(blend_weights(&bones, &cuts, 0.1, 0.5).0[0], 2);
        let (j, w) = blend_weights(&bones, &cuts, 0.1, 1.05);
        assert_eq!(&j[..2], &[2, 3]);
        assert!((w[1] - 0.75).abs() < 1e-6);
        assert_eq!(blend_weights(&bones, &cuts, 0.1, 3.0).0[0], 3);
    }

    #[test]
    fn the_clip_targets_existing_bones_and_loops() {
        let clip = idle_clip();
        let ids: Vec<AnimationTargetId> = (0..BONES.len()).map(target_id).collect();
        assert_eq!(clip.curves().len(), CLIP_BONES.len());
        for id in clip.curves().keys() {
            let bone = ids.iter().position(|i| i == id);
            assert!(bone.is_some_and(|b| CLIP_BONES.contains(&b)), "{id:?}");
        }
        // The rig's bones are left to the rig.
        for b in [NECK, HEAD, LEFT_EYE, RIGHT_EYE] {
            assert!(clip.curves_for_target(target_id(b)).is_none());
        }
        assert!((clip.duration() - CLIP_SECS).abs() < 1e-6);
        for b in CLIP_BONES {
            let at = |t| {
                clip.sample_clamped(animated_field!(Transform::rotation), target_id(b), t)
                    .unwrap()
            };
            assert!(qangle(at(0.0), at(CLIP_SECS)) < 1e-5, "{}", bone_name(b));
            // Keys reproduce the clip's function, and it moves.
            let key = 39.0 / KEYS_PER_SEC;
            assert!(qangle(at(key), clip_rotation(b, key)) < 1e-4);
            let moved = (0..40)
                .map(|k| qangle(at(k as f32 * 0.1), Quat::IDENTITY))
                .fold(0.0f32, f32::max);
            assert!(moved > 0.015, "{} moves {moved} rad", bone_name(b));
        }
    }

    fn headless() -> App {
        let mut app = App::new();
        app.add_plugins((
            MinimalPlugins,
            bevy::transform::TransformPlugin,
            AvatarRigPlugin,
            CharacterPlugin,
        ))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 30.0,
        )));
        app
    }

    fn spawn(app: &mut App, desk: Transform, rig: Option<AvatarRig>) -> (Entity, Humanoid) {
        let head = scene_head();
        let skeleton = Skeleton::for_head(&head);
        let world = app.world_mut();
        let root = world.spawn((desk, Visibility::default())).id();
        if let Some(rig) = rig {
            world.entity_mut(root).insert(rig);
        }
        let h = {
            let mut commands = world.commands();
            spawn_skeleton(&mut commands, root, &skeleton, Vec3::new(0.0, 1.2, 0.0))
        };
        world.flush();
        (root, h)
    }

    /// Gaze direction in the desk frame (the scene's convention: -Z at yaw 0, yaw left).
    fn gaze_dir(yaw_deg: f32, pitch_deg: f32) -> Vec3 {
        let (y, p) = (yaw_deg.to_radians(), pitch_deg.to_radians());
        Vec3::new(-p.cos() * y.sin(), p.sin(), -p.cos() * y.cos())
    }

    #[test]
    fn the_mixamo_rig_binds_every_bone_and_turns_head_and_eyes() {
        let mut app = headless();
        let desk = Transform::from_xyz(2.0, 0.0, -1.0).with_rotation(Quat::from_rotation_y(2.5));
        let (yaw, pitch) = (40.0f32, -12.0f32);
        let rig = AvatarRig::new(RigBones::mixamo())
            .with_mode(RigMode::Additive)
            .with_gaze(RigGaze::Fixed {
                yaw_deg: yaw,
                pitch_deg: pitch,
            });
        let (root, h) = spawn(&mut app, desk, Some(rig));
        for _ in 0..120 {
            app.update();
        }
        let world = app.world();
        let state = world.get::<RigState>(root).expect("the rig bound");
        let chain: Vec<Entity> = state.chain().map(|c| c.0).collect();
        assert_eq!(
            chain,
            vec![h.joints[SPINE2], h.joints[NECK], h.joints[HEAD]]
        );
        assert_eq!(
            state.eyes(),
            [Some(h.joints[LEFT_EYE]), Some(h.joints[RIGHT_EYE])]
        );
        let pose = *state.pose();
        let global = |e: Entity| world.get::<GlobalTransform>(e).unwrap().compute_transform();
        // The eyes (face +Z in the character's frame) look where the gaze is, 4 s on.
        let want = desk.rotation * gaze_dir(yaw, pitch);
        for eye in [LEFT_EYE, RIGHT_EYE] {
            let fwd = global(h.joints[eye]).rotation * Vec3::Z;
            let off = fwd.angle_between(want).to_degrees();
            assert!(
                off < 0.5,
                "{} off the gaze by {off} degrees",
                bone_name(eye)
            );
        }
        // The face frame (looks along its -Z) is where the core put the head.
        let face = global(h.face).rotation * Vec3::NEG_Z;
        let head = desk.rotation * gaze_dir(pose.head[0] as f32, pose.head[1] as f32);
        assert!(face.angle_between(head).to_degrees() < 0.5);
        assert!(pose.head[0] > 5.0, "the head turned: {:?}", pose.head);
    }

    #[test]
    fn the_arm_pose_turns_the_right_arm_about_the_desk_vertical() {
        let mut app = headless();
        let desk = Transform::from_xyz(-1.0, 0.0, 3.0).with_rotation(Quat::from_rotation_y(3.1));
        let (root, h) = spawn(&mut app, desk, None);
        app.update();
        let world = app.world();
        let global =
            |w: &World, e: Entity| w.get::<GlobalTransform>(e).unwrap().compute_transform();
        let chain = [RIGHT_ARM, RIGHT_FORE_ARM, RIGHT_HAND];
        let rest: Vec<Transform> = chain.iter().map(|b| global(world, h.joints[*b])).collect();
        let angles = [0.3f32, -0.5, 0.25];
        app.world_mut()
            .get_mut::<ArmPose>(root)
            .unwrap()
            .set_arm_pose(angles[0], angles[1], angles[2]);
        app.update();
        let world = app.world();
        let up = desk.rotation * Vec3::Y;
        let mut sum = 0.0;
        for (k, b) in chain.iter().enumerate() {
            sum += angles[k];
            let turn = Quat::from_axis_angle(up, sum);
            let got = global(world, h.joints[*b]).rotation;
            let off = qangle(got, turn * rest[k].rotation);
            assert!(off < 1e-4, "{}: {off} rad", bone_name(*b));
        }
        // A planar arm about vertical joints: the shoulder stays, the upper arm turns by
        // the shoulder's angle, the forearm by shoulder + elbow.
        let at = |k: usize| global(world, h.joints[chain[k]]).translation;
        let turn = |a: f32| Quat::from_axis_angle(up, a);
        assert!((at(0) - rest[0].translation).length() < 1e-5);
        let elbow =
            rest[0].translation + turn(angles[0]) * (rest[1].translation - rest[0].translation);
        let wrist =
            elbow + turn(angles[0] + angles[1]) * (rest[2].translation - rest[1].translation);
        assert!(
            (at(1) - elbow).length() < 1e-5,
            "elbow {} vs {elbow}",
            at(1)
        );
        assert!(
            (at(2) - wrist).length() < 1e-5,
            "wrist {} vs {wrist}",
            at(2)
        );
        // Cleared: back to the bind pose (nothing animates these bones here).
        app.world_mut().get_mut::<ArmPose>(root).unwrap().clear();
        app.update();
        app.update();
        let world = app.world();
        let back = global(world, h.joints[RIGHT_ARM]).rotation;
        assert!(qangle(back, rest[0].rotation) < 1e-5);
    }
}
