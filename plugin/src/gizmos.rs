//! Debug gizmos (cargo feature `gizmos`, runtime switch `VisualRoadmapSettings::debug_gizmos`):
//! each avatar's gaze ray coloured by its current category, each robot's planned tip path.

use bevy::gizmos::config::GizmoConfigStore;
use bevy::gizmos::gizmos::Gizmos;
use bevy::prelude::*;

use crate::VisualRoadmapSettings;
use crate::avatar::{IdleHeadMotion, IdleHeadState};
use crate::loader::RoadmapAsset;
use crate::robot::{RobotPlayback, RobotState, TipChain};

/// The fixed category palette (index = category index into `IdleModel::categories()`, modulo
/// 8): orange, sky blue, bluish green, yellow, blue, vermillion, reddish purple, grey (the
/// Okabe-Ito colour-blind-safe set).
pub const CATEGORY_PALETTE: [Color; 8] = [
    Color::srgb(0.902, 0.624, 0.0),
    Color::srgb(0.337, 0.706, 0.914),
    Color::srgb(0.0, 0.620, 0.451),
    Color::srgb(0.941, 0.894, 0.259),
    Color::srgb(0.0, 0.447, 0.698),
    Color::srgb(0.835, 0.369, 0.0),
    Color::srgb(0.800, 0.475, 0.655),
    Color::srgb(0.6, 0.6, 0.6),
];

/// Colour of the robots' planned tip paths (white) and of their goal marker (magenta).
pub const PATH_COLOR: Color = Color::WHITE;
/// Colour of a robot's goal marker.
pub const GOAL_COLOR: Color = Color::srgb(1.0, 0.0, 1.0);

/// The gaze-ray colour of category `index` ([`CATEGORY_PALETTE`], cycling after 8).
pub fn category_color(index: u16) -> Color {
    CATEGORY_PALETTE[index as usize % CATEGORY_PALETTE.len()]
}

/// Run condition: the runtime switch is on and a `GizmoPlugin` is present (`DefaultPlugins`
/// has one; a headless app adds `bevy::gizmos::GizmoPlugin`).
pub(crate) fn debug_gizmos_on(
    settings: Res<VisualRoadmapSettings>,
    store: Option<Res<GizmoConfigStore>>,
) -> bool {
    settings.debug_gizmos && store.is_some()
}

/// Debug: each avatar's gaze ray, from the head's `GlobalTransform` along its forward (-Z:
/// the plugin's convention, the head looks along -Z of its rest frame), `gizmo_length` long,
/// coloured by the current category, with a sphere of a twentieth of that at its end.
pub(crate) fn draw_gaze_rays(
    settings: Res<VisualRoadmapSettings>,
    avatars: Query<(Entity, &IdleHeadMotion, &IdleHeadState)>,
    globals: Query<&GlobalTransform>,
    mut gizmos: Gizmos,
) {
    let length = if settings.gizmo_length.is_finite() {
        settings.gizmo_length.max(0.0)
    } else {
        0.0
    };
    for (entity, motion, state) in &avatars {
        let Some(sample) = state.sample() else {
            continue;
        };
        let Ok(head) = globals.get(motion.head.unwrap_or(entity)) else {
            continue;
        };
        let color = category_color(sample.category);
        let start = head.translation();
        let end = start + head.forward() * length;
        gizmos.line(start, end, color);
        gizmos.sphere(Isometry3d::from_translation(end), length / 20.0, color);
    }
}

/// Debug: each robot's planned path, as the positions of its tip entity
/// ([`RobotPlayback::tip`]) along the remaining waypoints (forward kinematics through the
/// joint chain, [`TipChain`]), a linestrip, with a sphere on the goal. Robots without a tip,
/// or not travelling, draw nothing.
pub(crate) fn draw_robot_paths(
    settings: Res<VisualRoadmapSettings>,
    assets: Res<Assets<RoadmapAsset>>,
    robots: Query<(&RobotPlayback, &RobotState)>,
    links: Query<(&Transform, Option<&ChildOf>)>,
    mut gizmos: Gizmos,
) {
    let radius = if settings.gizmo_length.is_finite() {
        settings.gizmo_length.max(0.0) / 20.0
    } else {
        0.0
    };
    for (robot, state) in &robots {
        let Some(tip) = robot.tip else {
            continue;
        };
        let Some(asset) = assets.get(&robot.roadmap) else {
            continue;
        };
        let Some(chain) = TipChain::new(robot, tip, |e| {
            links.get(e).ok().map(|(t, p)| (*t, p.map(|p| p.parent())))
        }) else {
            continue;
        };
        let points = chain.planned_path(robot, state, &asset.roadmap);
        if let Some(&goal) = points.last() {
            gizmos.linestrip(points.iter().copied(), PATH_COLOR);
            gizmos.sphere(Isometry3d::from_translation(goal), radius, GOAL_COLOR);
        }
    }
}
