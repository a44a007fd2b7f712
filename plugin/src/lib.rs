//! # bevy_visual_roadmap
//!
//! The Bevy 0.19 layer of [`visual_roadmap`]: baked roadmaps (`*.roadmap.ron`) load as
//! [`RoadmapAsset`]s, and an [`IdleHeadMotion`] component makes an avatar's head move with
//! the thesis's idle "working at a desk" motion (ch. 6). The plugin is glue only: the core's
//! [`IdleCursor`] does the work; the plugin copies ECS state in, steps the cursor, and writes
//! the head's `Transform` back. A [`RobotPlayback`] robot plays planned paths (the core's
//! `DynamicPlanner`) on its joints, around [`VisualObstacle`]s.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_visual_roadmap::prelude::*;
//!
//! fn setup(mut commands: Commands, assets: Res<AssetServer>) {
//!     // Or the image set itself, baked as it loads: "office/office.imageset.ron".
//!     let roadmap = assets.load("office/office.roadmap.ron");
//!     commands
//!         .spawn(IdleHeadMotion::new(roadmap, 7))
//!         .observe(|ev: On<GazeShifted>| info!("looking at the {}", ev.to_name));
//! }
//!
//! App::new()
//!     .add_plugins((MinimalPlugins, AssetPlugin::default(), VisualRoadmapPlugin::default()))
//!     .add_systems(Startup, setup)
//!     .run();
//! ```
//!
//! ## Plugins
//! [`VisualRoadmapPlugin`] adds everything; it is the group [`VisualRoadmapPlugins`], whose
//! members an app can also add alone (the asset member first) or leave out with
//! `.disable::<..>()`:
//!
//! - [`RoadmapAssetPlugin`]: the [`RoadmapAsset`], its [`RoadmapLoader`] (`*.roadmap.ron`)
//!   and the [`ImageSetLoader`] (`*.imageset.ron`, baked as it loads; needs bevy's
//!   `AssetPlugin`);
//! - [`IdleHeadMotionPlugin`]: idle head motion on [`IdleHeadMotion`] avatars, look-at
//!   requests (needs [`RoadmapAssetPlugin`]);
//! - [`AvatarRigPlugin`]: skeletal rigs: an [`AvatarRig`] avatar's gaze on its spine,
//!   neck, head and eyes (the core's eye-head coordination), override or additive over
//!   animation clips (`docs/rigs.md`); the crowd LOD ([`CrowdLod`]) thins far avatars'
//!   idle motion and rigs;
//! - [`RobotPlaybackPlugin`]: path playback on [`RobotPlayback`] robots around
//!   [`VisualObstacle`]s (needs [`RoadmapAssetPlugin`]);
//! - [`ReachPlugin`]: [`Reach`] arms that reach with a body-schema roadmap (thesis ch. 5)
//!   and play the joint path there and back (needs [`RoadmapAssetPlugin`]);
//! - `FlipBookPlugin` (feature `flipbook`): atlas flip-books of the avatars' nodes;
//! - `DebugGizmosPlugin` (feature `gizmos`): gaze rays and robot paths.
//!
//! Every member shares the [`VisualRoadmapSettings`] resource and the [`VisualRoadmapSystems`]
//! sets, configured once by whichever member comes first. A member missing what it needs
//! panics at build time with a message naming it; so do the group and [`VisualRoadmapPlugin`]
//! added together.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_visual_roadmap::{RoadmapAssetPlugin, RobotPlaybackPlugin};
//!
//! // Robots only: no idle-motion system runs.
//! App::new()
//!     .add_plugins((
//!         MinimalPlugins,
//!         AssetPlugin::default(),
//!         RoadmapAssetPlugin::default(),
//!         RobotPlaybackPlugin,
//!     ))
//!     .run();
//! ```
//!
//! ## Systems
//! All run in [`PostUpdate`], in the chained sets
//! `VisualRoadmapSystems::Sync -> Step -> Writeback`, after `AssetEventSystems` and before
//! `TransformSystems::Propagate`
//! (so the written rotations reach `GlobalTransform` in the same frame):
//!
//! ```text
//!  Sync:      the crowd LOD's frame (frame count, clock, CrowdLodFocus position);
//!             new / changed IdleHeadMotion -> IdleHeadState (one IdleCursor each);
//!             AssetEvent::Modified (hot reload) -> cursors rebind to the new model;
//!             new RobotPlayback -> RobotState (one DynamicPlanner each, edges by LTS);
//!             AssetEvent::Modified -> robot planners rebuilt, goals re-requested;
//!             changed / removed VisualObstacle -> set_obstacle / remove_obstacle
//!  Step:      LookAtRequest messages -> IdleCursor::look_at_* (queued until bound);
//!             LookAtTarget avatars re-aim once each shift ends; advance every cursor by
//!             Time::delta_secs_f64() x time_scale (far ones under the CrowdLod every few
//!             frames, by the time since); GazeShifted / TargetUnreachable messages;
//!             PlanRequest -> set_goal; joints move towards the next waypoint, the planner
//!             steps at each; PathStarted / PathFinished / PathBlocked / Replanned / Waiting
//!  Writeback: head Transform.rotation = rest * from_euler(YXZ, yaw, pitch, 0);
//!             revolute joint Transform.rotation = from_axis_angle(axis, angle);
//!             prismatic joint Transform.translation = origin + axis * value;
//!             (feature `flipbook`) FlipBookFrame = the atlas tile of the avatar's node
//!  Rig:       (after Writeback and bevy's AnimationSystems) AvatarRig bones: the idle
//!             gaze through EyeHead::step, head turn shared over spine / neck / head, eyes,
//!             lids; override or additive over the clip, faded by RigWeight, LOD
//!  Debug:     (feature `gizmos`, setting `debug_gizmos`; after Writeback and after
//!             TransformSystems::Propagate) gaze rays, robots' planned tip paths
//! ```
//!
//! Hook in with `.before(VisualRoadmapSystems::Sync)` to send requests the same frame, or
//! `.after(VisualRoadmapSystems::Writeback)` to read the frame's [`IdleHeadState`].
//!
//! ## Features
//! `gizmos` (default): debug gizmos through bevy's gizmo API (`bevy_gizmos`, no render
//! stack), drawn while [`VisualRoadmapSettings::debug_gizmos`] is on and a `GizmoPlugin`
//! exists (see `docs/plugin.md`, "Debug gizmos").
//! `flipbook` (default): [`FlipBook`] playback of a roadmap view's images from a texture
//! atlas baked by `roadmap atlas` (`bevy_image` + `png`, no render stack; see
//! `docs/flipbook.md`).
//! `asset_processor`: Bevy's asset processor (`bevy/asset_processor`) bakes every
//! `*.imageset.ron` once into the roadmap RON `roadmap bake` writes (`RoadmapSaver`, the
//! default processor of `imageset.ron`), so a game in `AssetMode::Processed` loads the baked
//! file and never bakes at start-up (see `docs/plugin.md`, "Shipping builds").

mod avatar;
#[cfg(feature = "flipbook")]
mod flipbook;
#[cfg(feature = "gizmos")]
mod gizmos;
mod imageset;
mod loader;
mod lod;
mod plugins;
#[cfg(feature = "asset_processor")]
mod processor;
mod reach;
mod rig;
mod robot;

pub use avatar::{
    AvatarReady, GazeAxis, GazeShifted, GazeTarget, IdleHeadMotion, IdleHeadState, LookAtRequest,
    LookAtStarted, LookAtTarget, NoIdleModel, TargetUnreachable, gaze_angles_towards,
};
#[cfg(feature = "flipbook")]
pub use flipbook::{
    ATLAS_FORMAT_TAG, ATLAS_FORMAT_VERSION, FlipBook, FlipBookAtlas, FlipBookAtlasLoader,
    FlipBookAtlasLoaderError, FlipBookFrame,
};
#[cfg(feature = "gizmos")]
pub use gizmos::{CATEGORY_PALETTE, GOAL_COLOR, PATH_COLOR, category_color};
pub use imageset::{
    BakeStatus, ImageSetBakes, ImageSetLoader, ImageSetLoaderError, ImageSetLoaderSettings,
    ImageSetManifest, ManifestBake, ManifestEdges, ManifestLabelMethod, ManifestMasks,
    ManifestWeights, READING_STAGE,
};
pub use loader::{RoadmapAsset, RoadmapLoader, RoadmapLoaderError, RoadmapLoaderSettings};
pub use lod::{CrowdHidden, CrowdLod, CrowdLodFocus};
#[cfg(feature = "gizmos")]
pub use plugins::DebugGizmosPlugin;
#[cfg(feature = "flipbook")]
pub use plugins::FlipBookPlugin;
pub use plugins::{
    AvatarRigPlugin, IdleHeadMotionPlugin, RoadmapAssetPlugin, RobotPlaybackPlugin,
    VisualRoadmapPlugin, VisualRoadmapPlugins,
};
#[cfg(feature = "asset_processor")]
pub use processor::{ImageSetProcessor, RoadmapSaver, RoadmapSaverError};
pub use reach::{
    Reach, ReachDone, ReachFailed, ReachPhase, ReachPlugin, ReachPose, ReachReady, ReachRequest,
    ReachStarted, ReachState, ReachTarget,
};
pub use rig::{
    AvatarRig, RigBoneMissing, RigBones, RigGaze, RigLids, RigMode, RigState, RigWeight,
};
pub use robot::{
    GoalPicker, JointKind, PathBlocked, PathFinished, PathStarted, PlanGoal, PlanRequest,
    Replanned, RobotJoint, RobotLocalPlanner, RobotPlayback, RobotState, TipChain, VisualObstacle,
    Waiting,
};
pub use visual_roadmap;

// The Rust blocks of the game-developer guide and of the plugin's reference compile as
// doctests of this crate.
#[cfg(doctest)]
#[doc = include_str!("../../docs/your-game.md")]
struct YourGameGuide;

#[cfg(doctest)]
#[doc = include_str!("../../docs/plugin.md")]
struct PluginReference;

#[cfg(doctest)]
#[doc = include_str!("../../docs/rigs.md")]
struct RigsGuide;

// The README's windowed app (a block the core cannot compile: it has no Bevy), kept equal to
// this file by `tests/readme.rs`.
#[cfg(doctest)]
#[doc = concat!("```rust,no_run\n", include_str!("../doc-snippets/readme-quickstart.rs"), "```")]
struct ReadmeQuickstart;

/// What a game needs in one import: `use bevy_visual_roadmap::prelude::*;`.
pub mod prelude {
    pub use crate::{
        AvatarReady, AvatarRig, BakeStatus, CrowdHidden, CrowdLod, CrowdLodFocus, GazeAxis,
        GazeShifted, GazeTarget, IdleHeadMotion, IdleHeadState, ImageSetBakes, ImageSetManifest,
        LookAtRequest, LookAtStarted, LookAtTarget, NoIdleModel, PathBlocked, PathFinished,
        PathStarted, PlanGoal, PlanRequest, Reach, ReachDone, ReachFailed, ReachPhase, ReachPose,
        ReachReady, ReachRequest, ReachStarted, ReachState, ReachTarget, Replanned, RigBoneMissing,
        RigBones, RigGaze, RigLids, RigMode, RigState, RigWeight, RoadmapAsset, RobotJoint,
        RobotPlayback, RobotState, TargetUnreachable, VisualObstacle, VisualRoadmapPlugin,
        VisualRoadmapPlugins, VisualRoadmapSettings, VisualRoadmapSystems, Waiting,
    };
    #[cfg(feature = "flipbook")]
    pub use crate::{FlipBook, FlipBookAtlas, FlipBookFrame};
}

use bevy::prelude::*;
#[cfg(doc)]
use visual_roadmap::idle::IdleCursor;
use visual_roadmap::imageset::pose::ParamKind;

/// A column value of kind `kind` in radians (degrees converted; radians and linear columns
/// as they are). Interpolation and differences use the roadmap's own
/// [`PoseParam`](visual_roadmap::imageset::pose::PoseParam)s (limits, wrap), never this.
pub(crate) fn to_radians(kind: ParamKind, value: f64) -> f64 {
    match kind {
        ParamKind::Degrees => value.to_radians(),
        _ => value,
    }
}

/// The plugin's public, chained system sets (in [`PostUpdate`], before
/// `TransformSystems::Propagate`).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VisualRoadmapSystems {
    /// ECS state -> core state: cursors created, rebound on hot reload.
    Sync,
    /// The core steps: look-at requests, cursor advance, messages.
    Step,
    /// Core state -> ECS: head transforms written.
    Writeback,
    /// Skeletal rigs ([`AvatarRig`]): after `Writeback` and after bevy's `AnimationSystems`
    /// (the clips' poses of this frame), before `TransformSystems::Propagate`.
    Rig,
    /// Debug gizmos (feature `gizmos`, setting `debug_gizmos`): after `Writeback` and after
    /// `TransformSystems::Propagate`, so they draw this frame's propagated poses.
    Debug,
}

/// Runtime tunables.
#[derive(Resource, Reflect, Debug, Clone, PartialEq)]
#[reflect(Resource)]
pub struct VisualRoadmapSettings {
    /// Whether cursors advance at all (false freezes every avatar). Default: `true`.
    pub enabled: bool,
    /// Factor on the frame's `Time::delta_secs_f64()` (1 = real time, 0.5 = half speed);
    /// negative or non-finite values count as 0. Default: `1.0`.
    pub time_scale: f64,
    /// Longest step one frame may advance a cursor, in seconds (a hitch or a paused window
    /// does not fast-forward the motion beyond this). Default: `0.25`.
    pub max_step_secs: f64,
    /// Draw the debug gizmos (gaze rays, robot paths); needs the cargo feature `gizmos` and a
    /// `GizmoPlugin` (in `DefaultPlugins`). Default: `false`.
    pub debug_gizmos: bool,
    /// Length of the gaze rays, in world units (metres); the markers' radius is a twentieth
    /// of it. Default: `0.5`.
    pub gizmo_length: f32,
}

impl VisualRoadmapSettings {
    /// The step the plugin's systems take this frame for a frame time of `delta_secs`:
    /// scaled by `time_scale`, capped at `max_step_secs` (non-finite or negative settings count
    /// as 0 and 0.25 s); `None` while `enabled` is false.
    pub fn frame_dt(&self, delta_secs: f64) -> Option<f64> {
        if !self.enabled {
            return None;
        }
        let scale = if self.time_scale.is_finite() {
            self.time_scale.max(0.0)
        } else {
            0.0
        };
        let max = if self.max_step_secs.is_finite() {
            self.max_step_secs.max(0.0)
        } else {
            0.25
        };
        Some((delta_secs * scale).min(max))
    }
}

impl Default for VisualRoadmapSettings {
    fn default() -> Self {
        VisualRoadmapSettings {
            enabled: true,
            time_scale: 1.0,
            max_step_secs: 0.25,
            debug_gizmos: false,
            gizmo_length: 0.5,
        }
    }
}
