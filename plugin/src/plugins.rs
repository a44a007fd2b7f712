//! The plugins: [`VisualRoadmapPlugins`], a group with one member per concern, and
//! [`VisualRoadmapPlugin`], which adds the whole group.
//!
//! Every member configures what the members share, once, whichever comes first: the
//! [`VisualRoadmapSettings`] resource and the chained [`VisualRoadmapSystems`] sets in
//! [`PostUpdate`].

use bevy::app::{AnimationSystems, PluginGroupBuilder};
use bevy::asset::AssetEventSystems;
use bevy::prelude::*;
use bevy::transform::TransformSystems;
use visual_roadmap::idle::BehaviourConfig;

use crate::avatar::{
    self, AvatarReady, GazeAxis, GazeShifted, IdleHeadMotion, IdleHeadState, LookAtRequest,
    LookAtStarted, LookAtTarget, TargetUnreachable,
};
#[cfg(feature = "flipbook")]
use crate::flipbook;
#[cfg(feature = "gizmos")]
use crate::gizmos;
use crate::imageset::{ImageSetBakes, ImageSetLoader};
use crate::loader::{RoadmapAsset, RoadmapLoader};
use crate::lod::{self, CrowdHidden, CrowdLod, CrowdLodFocus, CrowdLodFrame};
use crate::rig::{self, AvatarRig, RigBoneMissing, RigBones, RigGaze, RigLids, RigMode, RigWeight};
use crate::robot::{
    self, JointKind, PathBlocked, PathFinished, PathStarted, PlanRequest, Replanned, RobotJoint,
    RobotLocalPlanner, RobotPlayback, Waiting,
};
use crate::{VisualRoadmapSettings, VisualRoadmapSystems};

/// Every plugin of this crate, in the order they must be added:
///
/// - [`RoadmapAssetPlugin`]: the [`RoadmapAsset`] and its loader (`*.roadmap.ron`);
/// - [`IdleHeadMotionPlugin`]: idle head motion on [`IdleHeadMotion`] avatars, look-at
///   requests;
/// - [`AvatarRigPlugin`]: skeletal rigs ([`AvatarRig`]): the gaze on spine, neck, head and
///   eyes, layered over animation clips;
/// - [`RobotPlaybackPlugin`]: path playback on [`RobotPlayback`] robots, visual obstacles;
/// - [`ReachPlugin`](crate::ReachPlugin): body-schema arms ([`Reach`](crate::Reach)) that
///   reach there and back;
/// - [`FlipBookPlugin`] (feature `flipbook`): atlas flip-books of the avatars' nodes;
/// - [`DebugGizmosPlugin`] (feature `gizmos`): gaze rays and robot paths.
///
/// A member can be left out (`VisualRoadmapPlugins.build().disable::<IdleHeadMotionPlugin>()`)
/// or configured (`.set(RoadmapAssetPlugin::default().with_behaviour(b))`); members can also
/// be added alone, the asset plugin first.
///
/// ```no_run
/// use bevy::prelude::*;
/// use bevy_visual_roadmap::{IdleHeadMotionPlugin, VisualRoadmapPlugins};
///
/// // Robots only: no idle-motion systems run.
/// App::new()
///     .add_plugins((
///         MinimalPlugins,
///         AssetPlugin::default(),
///         VisualRoadmapPlugins.build().disable::<IdleHeadMotionPlugin>(),
///     ))
///     .run();
/// ```
///
/// Adding the group and [`VisualRoadmapPlugin`] (which adds the group) panics at build time:
/// add one of them.
#[derive(Debug, Clone, Copy, Default)]
pub struct VisualRoadmapPlugins;

impl PluginGroup for VisualRoadmapPlugins {
    fn build(self) -> PluginGroupBuilder {
        let group = PluginGroupBuilder::start::<Self>()
            .add(GroupGuard)
            .add(RoadmapAssetPlugin::default())
            .add(IdleHeadMotionPlugin)
            .add(AvatarRigPlugin)
            .add(RobotPlaybackPlugin)
            .add(crate::reach::ReachPlugin);
        #[cfg(feature = "flipbook")]
        let group = group.add(FlipBookPlugin);
        #[cfg(feature = "gizmos")]
        let group = group.add(DebugGizmosPlugin);
        group
    }
}

/// The whole plugin in one: adds [`VisualRoadmapPlugins`] with the given behaviour config on
/// its [`RoadmapAssetPlugin`]. Adding it and the group panics at build time (every member
/// would be added twice).
#[derive(Debug, Clone, Default)]
pub struct VisualRoadmapPlugin {
    behaviour: BehaviourConfig,
}

impl VisualRoadmapPlugin {
    /// The behaviour config every roadmap's idle model is built with, unless the asset's load
    /// settings ([`RoadmapLoaderSettings::behaviour`](crate::RoadmapLoaderSettings)) give
    /// another. Default: `BehaviourConfig::default()` (the thesis's office behaviour).
    pub fn with_behaviour(mut self, behaviour: BehaviourConfig) -> Self {
        self.behaviour = behaviour;
        self
    }
}

impl Plugin for VisualRoadmapPlugin {
    fn build(&self, app: &mut App) {
        if app.is_plugin_added::<RoadmapAssetPlugin>() {
            panic!(
                "VisualRoadmapPlugin: a RoadmapAssetPlugin was already added; VisualRoadmapPlugin \
                 adds every member of VisualRoadmapPlugins itself, so add either the group (or \
                 its members) or VisualRoadmapPlugin, not both"
            );
        }
        app.add_plugins(
            VisualRoadmapPlugins
                .set(RoadmapAssetPlugin {
                    behaviour: self.behaviour.clone(),
                })
                .disable::<GroupGuard>(),
        );
    }
}

/// The group's first member: refuses the group after [`VisualRoadmapPlugin`] or after one of
/// its members, with a message saying what to do (instead of Bevy's "plugin was already
/// added").
struct GroupGuard;

impl Plugin for GroupGuard {
    fn build(&self, app: &mut App) {
        if app.is_plugin_added::<VisualRoadmapPlugin>() {
            panic!(
                "VisualRoadmapPlugins: VisualRoadmapPlugin was already added, and it adds every \
                 member of VisualRoadmapPlugins itself; add either the group (or its members) or \
                 VisualRoadmapPlugin, not both"
            );
        }
        if app.is_plugin_added::<RoadmapAssetPlugin>() {
            panic!(
                "VisualRoadmapPlugins: RoadmapAssetPlugin was already added; the group adds it \
                 itself, so add either the group or its members one by one, not both (configure a \
                 member with VisualRoadmapPlugins.set(..))"
            );
        }
    }

    fn is_unique(&self) -> bool {
        false
    }
}

/// The baked roadmap as an asset: registers [`RoadmapAsset`] and its [`RoadmapLoader`]
/// (`*.roadmap.ron`). Needs bevy's `AssetPlugin` (in `DefaultPlugins`) added before it; the
/// idle and robot members need this one added before them.
#[derive(Debug, Clone, Default)]
pub struct RoadmapAssetPlugin {
    /// The behaviour config of the roadmaps' idle models (when the asset's load settings give
    /// none). Default: `BehaviourConfig::default()`.
    pub behaviour: BehaviourConfig,
}

impl RoadmapAssetPlugin {
    /// The behaviour config every roadmap's idle model is built with, unless the asset's load
    /// settings ([`RoadmapLoaderSettings::behaviour`](crate::RoadmapLoaderSettings)) give
    /// another.
    pub fn with_behaviour(mut self, behaviour: BehaviourConfig) -> Self {
        self.behaviour = behaviour;
        self
    }
}

impl Plugin for RoadmapAssetPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<AssetPlugin>() {
            panic!(
                "RoadmapAssetPlugin needs bevy's AssetPlugin (part of DefaultPlugins): add it \
                 before RoadmapAssetPlugin"
            );
        }
        shared(app);
        let progress = ImageSetBakes::default();
        app.init_asset::<RoadmapAsset>()
            .insert_resource(progress.clone())
            .register_asset_loader(RoadmapLoader {
                behaviour: self.behaviour.clone(),
            })
            .register_asset_loader(ImageSetLoader {
                behaviour: self.behaviour.clone(),
                progress,
            });
        #[cfg(feature = "asset_processor")]
        crate::processor::register(app);
    }
}

/// Idle "working at a desk" head motion (thesis ch. 6): [`IdleHeadMotion`] avatars get one
/// core `IdleCursor` each, advanced every frame and written to the head's rotation;
/// [`LookAtRequest`] in, [`GazeShifted`] / [`TargetUnreachable`] out. Needs
/// [`RoadmapAssetPlugin`] added before it.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdleHeadMotionPlugin;

impl Plugin for IdleHeadMotionPlugin {
    fn build(&self, app: &mut App) {
        require_assets(app, "IdleHeadMotionPlugin");
        shared(app);
        app.register_type::<IdleHeadMotion>()
            .register_type::<GazeAxis>()
            .register_type::<IdleHeadState>()
            .register_type::<LookAtTarget>()
            .add_message::<LookAtRequest>()
            .add_message::<AvatarReady>()
            .add_message::<GazeShifted>()
            .add_message::<LookAtStarted>()
            .add_message::<TargetUnreachable>()
            .add_systems(
                PostUpdate,
                (
                    (avatar::bind_cursors, avatar::rebind_on_reload)
                        .chain()
                        .in_set(VisualRoadmapSystems::Sync),
                    (
                        avatar::apply_look_at,
                        avatar::end_tracking,
                        avatar::track_targets,
                        avatar::advance_cursors,
                    )
                        .chain()
                        .in_set(VisualRoadmapSystems::Step),
                    avatar::write_head_rotation.in_set(VisualRoadmapSystems::Writeback),
                ),
            );
    }
}

/// Skeletal rigs: [`AvatarRig`] avatars' bones (spine, neck, head, eyes) carry their gaze
/// through the core's eye-head coordination, override or additive over animation clips,
/// faded by [`RigWeight`], with the crowd LOD [`CrowdLod`]; [`RigBoneMissing`] out. Its system
/// runs in [`VisualRoadmapSystems::Rig`]: after `Writeback` (this frame's idle gaze) and
/// bevy's `AnimationSystems` (this frame's clip poses), before transform propagation. Needs
/// nothing else; with [`IdleHeadMotionPlugin`] the idle motion drives the gaze.
#[derive(Debug, Clone, Copy, Default)]
pub struct AvatarRigPlugin;

impl Plugin for AvatarRigPlugin {
    fn build(&self, app: &mut App) {
        shared(app);
        app.register_type::<AvatarRig>()
            .register_type::<RigBones>()
            .register_type::<RigMode>()
            .register_type::<RigGaze>()
            .register_type::<RigWeight>()
            .register_type::<RigLids>()
            .add_message::<RigBoneMissing>()
            .configure_sets(
                PostUpdate,
                VisualRoadmapSystems::Rig
                    .after(VisualRoadmapSystems::Writeback)
                    .after(AnimationSystems)
                    .before(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (
                    rig::bind_rigs.in_set(VisualRoadmapSystems::Sync),
                    rig::drive_rigs.in_set(VisualRoadmapSystems::Rig),
                ),
            );
    }
}

/// Robot path playback (thesis ch. 3-4): [`RobotPlayback`] robots get one core
/// `DynamicPlanner` each on the roadmap's masks, replanning around `VisualObstacle`s, their
/// joints moved along the path; [`PlanRequest`] in, [`PathStarted`], [`PathFinished`],
/// [`PathBlocked`], [`Replanned`], [`Waiting`] out. Needs [`RoadmapAssetPlugin`] added before
/// it.
#[derive(Debug, Clone, Copy, Default)]
pub struct RobotPlaybackPlugin;

impl Plugin for RobotPlaybackPlugin {
    fn build(&self, app: &mut App) {
        require_assets(app, "RobotPlaybackPlugin");
        shared(app);
        app.register_type::<RobotPlayback>()
            .register_type::<RobotJoint>()
            .register_type::<JointKind>()
            .register_type::<RobotLocalPlanner>()
            .add_message::<PlanRequest>()
            .add_message::<PathStarted>()
            .add_message::<PathFinished>()
            .add_message::<PathBlocked>()
            .add_message::<Replanned>()
            .add_message::<Waiting>()
            .add_systems(
                PostUpdate,
                (
                    (
                        robot::systems::bind_robots,
                        robot::systems::rebuild_on_reload,
                        robot::systems::sync_obstacles,
                    )
                        .chain()
                        .in_set(VisualRoadmapSystems::Sync),
                    (
                        robot::systems::apply_plan_requests,
                        robot::systems::step_robots,
                    )
                        .chain()
                        .in_set(VisualRoadmapSystems::Step),
                    robot::systems::write_joints.in_set(VisualRoadmapSystems::Writeback),
                ),
            );
    }
}

/// Flip-books (feature `flipbook`): the atlas asset `*.atlas.ron` ([`FlipBookAtlas`]) and its
/// loader, and, when [`IdleHeadMotionPlugin`] is in the app too, the Writeback system that
/// gives each [`FlipBook`](crate::FlipBook) the atlas tile of its avatar's current node (added in
/// `Plugin::finish`, so the order of the two does not matter).
///
/// [`FlipBookAtlas`]: crate::FlipBookAtlas
#[cfg(feature = "flipbook")]
#[derive(Debug, Clone, Copy, Default)]
pub struct FlipBookPlugin;

#[cfg(feature = "flipbook")]
impl Plugin for FlipBookPlugin {
    fn build(&self, app: &mut App) {
        shared(app);
        flipbook::build(app);
    }

    fn finish(&self, app: &mut App) {
        if app.is_plugin_added::<IdleHeadMotionPlugin>() {
            flipbook::add_frame_system(app);
        } else {
            debug!("FlipBookPlugin without IdleHeadMotionPlugin: no FlipBook frames are written");
        }
    }
}

/// Debug gizmos (feature `gizmos`), drawn while [`VisualRoadmapSettings::debug_gizmos`] is on
/// and a `GizmoPlugin` exists, in [`VisualRoadmapSystems::Debug`]: the avatars' gaze rays
/// when [`IdleHeadMotionPlugin`] is in the app, the robots' planned tip paths when
/// [`RobotPlaybackPlugin`] is (decided in `Plugin::finish`, so the order does not matter).
#[cfg(feature = "gizmos")]
#[derive(Debug, Clone, Copy, Default)]
pub struct DebugGizmosPlugin;

#[cfg(feature = "gizmos")]
impl Plugin for DebugGizmosPlugin {
    fn build(&self, app: &mut App) {
        shared(app);
    }

    fn finish(&self, app: &mut App) {
        if app.is_plugin_added::<IdleHeadMotionPlugin>() {
            app.add_systems(
                PostUpdate,
                gizmos::draw_gaze_rays
                    .run_if(gizmos::debug_gizmos_on)
                    .in_set(VisualRoadmapSystems::Debug),
            );
        }
        if app.is_plugin_added::<RobotPlaybackPlugin>() {
            app.add_systems(
                PostUpdate,
                gizmos::draw_robot_paths
                    .run_if(gizmos::debug_gizmos_on)
                    .in_set(VisualRoadmapSystems::Debug),
            );
        }
    }
}

/// Panics, naming `member`, when [`RoadmapAssetPlugin`] is not added yet.
fn require_assets(app: &App, member: &str) {
    if !app.is_plugin_added::<RoadmapAssetPlugin>() {
        panic!(
            "{member} needs RoadmapAssetPlugin: add RoadmapAssetPlugin before {member} (or add \
             VisualRoadmapPlugins / VisualRoadmapPlugin, which add both in order; if you \
             disabled RoadmapAssetPlugin in the group, enable it, or disable {member} too)"
        );
    }
}

/// What the members share, configured by whichever member comes first.
struct SharedPlugin;

impl Plugin for SharedPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<VisualRoadmapSettings>()
            .register_type::<VisualRoadmapSettings>()
            .init_resource::<CrowdLod>()
            .init_resource::<CrowdLodFrame>()
            .register_type::<CrowdLod>()
            .register_type::<CrowdLodFocus>()
            .register_type::<CrowdHidden>()
            .add_systems(PostUpdate, lod::tick.in_set(VisualRoadmapSystems::Sync))
            .configure_sets(
                PostUpdate,
                (
                    VisualRoadmapSystems::Sync,
                    VisualRoadmapSystems::Step,
                    VisualRoadmapSystems::Writeback,
                )
                    .chain()
                    .before(TransformSystems::Propagate),
            )
            // Hot-reload events of this frame are visible to Sync.
            .configure_sets(
                PostUpdate,
                VisualRoadmapSystems::Sync.after(AssetEventSystems),
            )
            .configure_sets(
                PostUpdate,
                VisualRoadmapSystems::Debug
                    .after(VisualRoadmapSystems::Writeback)
                    .after(TransformSystems::Propagate),
            );
    }
}

/// Adds [`SharedPlugin`] unless a member did already.
fn shared(app: &mut App) {
    if !app.is_plugin_added::<SharedPlugin>() {
        app.add_plugins(SharedPlugin);
    }
}
