//! The robot bay: the bundled planar arm (`assets/robots/arm3/world.ron`) as Bevy entities,
//! and obstacles whose masks come from their position in the game through the generator's
//! own camera model ([`Renderer::obstacle_masks`]), so moving a box really changes the plan.
//!
//! The robot's workspace plane maps onto the floor: workspace `(x, y)` (units of `world.ron`,
//! 1 unit = 1 m here) is the bay's `(x, -z)`; joint angles turn about the bay's +Y, so a
//! positive angle turns +x towards +y as in the generator.

use std::path::Path;

use bevy::prelude::*;
use bevy_visual_roadmap::{RoadmapAsset, RobotJoint, RobotPlayback, VisualObstacle};
use visual_roadmap::collision::RleMask;
use visual_roadmap::collision::scene::grow_obstacle;
use visual_roadmap_worlds::robots::geom2::Shape2;
use visual_roadmap_worlds::robots::world::{Body, Cameras, Obstacle};
use visual_roadmap_worlds::robots::{Renderer, World};

/// Height of the first link's centre line above the floor (workspace units).
pub const LINK_HEIGHT: f32 = 0.09;
/// How much higher each further link is drawn (workspace units; the planar robot's links
/// all lie in one plane, so folded links would overlap).
pub const LINK_LIFT: f32 = 0.012;

/// Reads and validates a robot world (`world.ron`).
pub fn load_world(path: &Path) -> Result<World, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("reading the robot world {}: {e}", path.display()))?;
    let world: World =
        ron::from_str(&text).map_err(|e| format!("{}: not a robot world: {e}", path.display()))?;
    world
        .validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    match (&world.body, &world.cameras) {
        (Body::PlanarArm { .. }, Cameras::Top { .. }) => Ok(world),
        _ => Err(format!(
            "{}: the examples play planar arms seen from the top camera (arm2, arm3)",
            path.display()
        )),
    }
}

/// The bay: where the robot's workspace lies in the scene, and the camera model that turns
/// obstacles into masks.
#[derive(Resource, Clone)]
pub struct RobotBay {
    /// Renders obstacle masks exactly as the image set's masks were made.
    pub renderer: Renderer,
    /// Bay frame: workspace origin on the floor, +X = workspace +x, -Z = workspace +y.
    pub frame: Transform,
}

impl RobotBay {
    /// A bay for `world` with its workspace origin at `frame`.
    pub fn new(world: &World, frame: Transform) -> RobotBay {
        RobotBay {
            renderer: Renderer::new(world),
            frame,
        }
    }

    /// Scene point -> workspace point.
    pub fn to_workspace(&self, p: Vec3) -> [f64; 2] {
        let local = self.frame.compute_affine().inverse().transform_point3(p);
        [local.x as f64, -local.z as f64]
    }

    /// Workspace point -> scene point at height `y` above the bay's floor.
    pub fn to_scene(&self, q: [f64; 2], y: f32) -> Vec3 {
        self.frame
            .transform_point(Vec3::new(q[0] as f32, y, -(q[1] as f32)))
    }

    /// `p` (a scene point) moved to workspace point `q`, keeping its height in the bay.
    pub fn moved_to(&self, p: Vec3, q: [f64; 2]) -> Vec3 {
        let affine = self.frame.compute_affine();
        let mut local = affine.inverse().transform_point3(p);
        local.x = q[0] as f32;
        local.z = -(q[1] as f32);
        affine.transform_point3(local)
    }

    /// The obstacle masks (one per view) of `shapes` (workspace coordinates), grown by the
    /// core's safety margin ([`grow_obstacle`]) like `roadmap plan --obstacles`.
    pub fn masks(&self, shapes: &[Shape2]) -> Vec<RleMask> {
        let obstacles: Vec<Obstacle> = shapes.iter().map(|s| Obstacle::Planar(*s)).collect();
        let size = self.renderer.world().size;
        self.renderer
            .obstacle_masks(&obstacles)
            .iter()
            .map(|bits| grow_obstacle(&RleMask::from_bits(size, size, bits)))
            .collect()
    }
}

/// A box obstacle standing in the bay: its footprint follows the entity's `Transform`
/// (position on the floor, turn about +Y), and the plugin's [`VisualObstacle`] on the same
/// entity is refreshed whenever the footprint covers other pixels.
#[derive(Component, Debug, Clone, Copy)]
pub struct BayObstacle {
    /// Half sizes of the footprint (workspace units).
    pub half: [f64; 2],
}

impl BayObstacle {
    /// The footprint at `transform` in `bay`.
    pub fn footprint(&self, bay: &RobotBay, transform: &Transform) -> Shape2 {
        let center = bay.to_workspace(transform.translation);
        let (yaw, _, _) = transform.rotation.to_euler(EulerRot::YXZ);
        let (bay_yaw, _, _) = bay.frame.rotation.to_euler(EulerRot::YXZ);
        Shape2::Box {
            center,
            half: self.half,
            angle_deg: ((yaw - bay_yaw) as f64).to_degrees(),
        }
    }
}

/// Keeps every [`BayObstacle`]'s [`VisualObstacle`] equal to the masks of its current
/// footprint (inserting it the first time); unchanged masks are not rewritten, so the planner
/// only updates when an obstacle really moved in the camera's image.
pub fn refresh_obstacle_masks(
    mut commands: Commands,
    bay: Res<RobotBay>,
    obstacles: Query<
        (Entity, &BayObstacle, &Transform, Option<&VisualObstacle>),
        Changed<Transform>,
    >,
) {
    for (entity, obstacle, transform, current) in &obstacles {
        let views = bay.masks(&[obstacle.footprint(&bay, transform)]);
        if current.is_none_or(|c| c.views != views) {
            commands.entity(entity).insert(VisualObstacle { views });
        }
    }
}

/// The arm's entities.
#[derive(Debug, Clone)]
pub struct ArmEntities {
    /// The base (child of nothing; at the bay frame).
    pub base: Entity,
    /// One per joint, in pose-column order; each turns about its +Y.
    pub joints: Vec<Entity>,
    /// The end of the last link.
    pub tip: Entity,
}

/// Spawns the planar arm of `world` in `bay`: a base, one joint per link (child of the
/// previous one, at the previous link's end), capsules in the links' colours.
pub fn spawn_arm(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    world: &World,
    bay: &RobotBay,
) -> ArmEntities {
    let Body::PlanarArm { links } = &world.body else {
        unreachable!("load_world accepts planar arms only")
    };
    let base = commands
        .spawn((Name::new("robot"), bay.frame, Visibility::default()))
        .id();
    let pedestal = commands
        .spawn((
            Mesh3d(meshes.add(Cylinder::new(0.09, LINK_HEIGHT))),
            MeshMaterial3d(materials.add(Color::srgb(0.25, 0.25, 0.3))),
            Transform::from_xyz(0.0, LINK_HEIGHT / 2.0, 0.0),
        ))
        .id();
    commands.entity(base).add_child(pedestal);
    let mut parent = base;
    let mut offset = Vec3::new(0.0, LINK_HEIGHT, 0.0);
    let mut joints = Vec::new();
    for link in links {
        let (r, g, b) = link.color;
        let joint = commands
            .spawn((
                Name::new(link.name.clone()),
                Transform::from_translation(offset),
                Visibility::default(),
            ))
            .id();
        let (len, radius) = (link.length as f32, link.radius as f32);
        let capsule = commands
            .spawn((
                Mesh3d(meshes.add(Capsule3d::new(radius, len))),
                MeshMaterial3d(materials.add(StandardMaterial {
                    base_color: Color::srgb_u8(r, g, b),
                    perceptual_roughness: 0.5,
                    ..default()
                })),
                Transform::from_xyz(len / 2.0, 0.0, 0.0)
                    .with_rotation(Quat::from_rotation_z(-std::f32::consts::FRAC_PI_2)),
            ))
            .id();
        let hub = commands
            .spawn((
                Mesh3d(meshes.add(Cylinder::new(radius * 1.15, radius * 2.2))),
                MeshMaterial3d(materials.add(Color::srgb(0.15, 0.15, 0.18))),
                Transform::default(),
            ))
            .id();
        commands.entity(joint).add_children(&[capsule, hub]);
        commands.entity(parent).add_child(joint);
        joints.push(joint);
        parent = joint;
        // Each link a little above the one before: folded links do not z-fight.
        offset = Vec3::new(len, LINK_LIFT, 0.0);
    }
    let tip = commands
        .spawn((Name::new("tip"), Transform::from_translation(offset)))
        .id();
    commands.entity(parent).add_child(tip);
    ArmEntities { base, joints, tip }
}

/// Spawns the bay's floor mat (the camera's workspace square) and the arm of `world` with a
/// [`RobotPlayback`] on `roadmap` (starting at node 0, one revolute joint about +Y per pose
/// column, the tip set so the plugin's gizmos draw its path). Returns the arm; its base
/// carries the playback.
pub fn spawn_robot(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    world: &World,
    bay: &RobotBay,
    roadmap: Handle<RoadmapAsset>,
) -> ArmEntities {
    let half = match world.cameras {
        Cameras::Top { half_extent } => half_extent as f32,
        Cameras::Pinhole(_) => 1.0,
    };
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(2.0 * half, 0.01, 2.0 * half))),
        MeshMaterial3d(materials.add(Color::srgb_u8(196, 191, 181))),
        bay.frame
            .mul_transform(Transform::from_xyz(0.0, 0.005, 0.0)),
    ));
    let arm = spawn_arm(commands, meshes, materials, world, bay);
    let joints = arm
        .joints
        .iter()
        .map(|&j| RobotJoint::revolute(j, Vec3::Y))
        .collect();
    let mut playback = RobotPlayback::new(roadmap, 0, joints);
    playback.tip = Some(arm.tip);
    commands.entity(arm.base).insert(playback);
    arm
}

/// Spawns a box obstacle of `half` and `height` (workspace units, scaled with the bay) at
/// workspace point `at`, turned `angle_deg`; the mask refresh gives it its
/// [`VisualObstacle`].
#[allow(clippy::too_many_arguments)]
pub fn spawn_box_obstacle(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    bay: &RobotBay,
    at: [f64; 2],
    half: [f64; 2],
    angle_deg: f32,
    height: f32,
    color: Color,
) -> Entity {
    let local = Transform::from_xyz(at[0] as f32, height / 2.0, -(at[1] as f32))
        .with_rotation(Quat::from_rotation_y(angle_deg.to_radians()));
    commands
        .spawn((
            Name::new("obstacle"),
            BayObstacle { half },
            Mesh3d(meshes.add(Cuboid::new(
                2.0 * half[0] as f32,
                height,
                2.0 * half[1] as f32,
            ))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: color,
                perceptual_roughness: 0.7,
                ..default()
            })),
            bay.frame.mul_transform(local),
        ))
        .id()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_follow_the_box_in_the_scene() {
        let world = load_world(&crate::assets_root().join("robots/arm3/world.ron")).unwrap();
        let frame = Transform::from_xyz(3.0, 0.0, -1.5).with_rotation(Quat::from_rotation_y(0.4));
        let bay = RobotBay::new(&world, frame);
        let ob = BayObstacle { half: [0.1, 0.1] };
        // A box at workspace (0.5, 0.25): the mask's centre of mass is there in pixels.
        let p = bay.to_scene([0.5, 0.25], 0.1);
        let t = Transform::from_translation(p).with_rotation(frame.rotation);
        let m = &bay.masks(&[ob.footprint(&bay, &t)])[0];
        let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for y in 0..m.height() {
            for x in 0..m.width() {
                if m.get(x, y) {
                    n += 1.0;
                    sx += x as f64 + 0.5;
                    sy += y as f64 + 0.5;
                }
            }
        }
        let s = 64.0 / 2.0; // 64 px over [-1, 1]
        assert!(((sx / n) - (0.5 + 1.0) * s).abs() < 0.6, "{}", sx / n);
        assert!(((sy / n) - (1.0 - 0.25) * s).abs() < 0.6, "{}", sy / n);
        // The box spans x 44.8..51.2 px and y 20.8..27.2 px: any sub-sample inside sets 8 x 8
        // pixels, grown by the obstacle margin.
        let side = 8.0 + 2.0 * visual_roadmap::collision::scene::OBSTACLE_MARGIN_PX as f64;
        assert_eq!(n, side * side);
        let back = bay.to_workspace(p);
        assert!((back[0] - 0.5).abs() < 1e-5 && (back[1] - 0.25).abs() < 1e-5);
    }
}
