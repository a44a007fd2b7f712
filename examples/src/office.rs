//! The 3-D office from the generator's own scene file (`assets/office/scene.ron`, parsed with
//! the generator's types, so the example shows exactly the world the images were rendered
//! from): the scene's workstation (desk, screen, keyboard, mouse, notepad, pen) copied to every
//! desk of a grid, the room (floor, walls, door, poster, window) stretched around the grid,
//! and at each desk a seated rigged character whose head is the scene's head parts.
//!
//! Coordinates are the scene's (Bevy's: metres, +Y up; a desk frame's avatar looks along -Z
//! at yaw 0). The ceiling and the wall nearest the viewer are cut away so an overview camera
//! sees in.

use std::collections::HashMap;
use std::path::Path;

use bevy::prelude::*;
use visual_roadmap_worlds::office::scene::{Category, OfficeScene, SceneObject, Shape};

use crate::character::{BodyColors, CharacterAssets, Humanoid, spawn_character};

/// Reads and validates the scene file.
pub fn load_scene(path: &Path) -> Result<OfficeScene, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("reading the office scene {}: {e}", path.display()))?;
    OfficeScene::from_ron(&text, &path.display().to_string()).map_err(|e| e.to_string())
}

/// Whether an object belongs to the room (walls, floor, openings) rather than to the desk.
pub fn is_room_object(o: &SceneObject) -> bool {
    matches!(
        o.category,
        Category::Wall | Category::Floor | Category::Space
    )
}

/// Where the desks and the room are.
#[derive(Debug, Clone)]
pub struct OfficeLayout {
    /// One transform per desk: the scene's coordinates are local to it.
    pub desks: Vec<Transform>,
    /// Floor rectangle of the room, `(min x, min z)`.
    pub room_min: Vec2,
    /// Floor rectangle of the room, `(max x, max z)`.
    pub room_max: Vec2,
}

/// Desks in two facing rows of `per_row` (the second row turned half a turn, back to back
/// with the first), `spacing` metres apart along x, and the room around them with `margin`
/// metres of floor on every side plus `bay` extra metres on the +x side (for the robot).
pub fn office_layout(
    scene: &OfficeScene,
    per_row: usize,
    spacing: f32,
    margin: f32,
    bay: f32,
) -> OfficeLayout {
    // The workstation's depth: from the desk's far edge to just behind the avatar.
    let far = scene
        .objects
        .iter()
        .filter(|o| !is_room_object(o))
        .map(|o| o.shape.center()[2] - half_depth(&o.shape))
        .fold(0.0f32, f32::min);
    let near = scene.head_center[2] + 0.45;
    // Second row: mirrored about the plane just beyond the desks' far edges.
    let back_to_back = 2.0 * far - 0.1;
    let mut desks = Vec::new();
    let x0 = -(per_row as f32 - 1.0) * spacing / 2.0 - bay / 2.0;
    for row in 0..2 {
        for i in 0..per_row {
            let x = x0 + i as f32 * spacing;
            desks.push(if row == 0 {
                Transform::from_xyz(x, 0.0, 0.0)
            } else {
                Transform::from_xyz(x, 0.0, back_to_back)
                    .with_rotation(Quat::from_rotation_y(std::f32::consts::PI))
            });
        }
    }
    let half_w = 0.9f32.max(spacing / 2.0);
    let room_min = Vec2::new(x0 - half_w - margin, back_to_back - near - margin);
    let room_max = Vec2::new(
        x0 + (per_row as f32 - 1.0) * spacing + half_w + margin + bay,
        near + margin,
    );
    OfficeLayout {
        desks,
        room_min,
        room_max,
    }
}

/// Half the extent of a shape along z.
fn half_depth(shape: &Shape) -> f32 {
    match *shape {
        Shape::Cuboid {
            half_size, yaw_deg, ..
        } => {
            let (s, c) = yaw_deg.to_radians().sin_cos();
            s.abs() * half_size[0] + c.abs() * half_size[2]
        }
        Shape::Cylinder { radius, .. } => radius,
        Shape::Ellipsoid { radii, .. } => radii[2],
    }
}

/// A Bevy mesh and its transform for a scene shape.
pub fn shape_mesh(shape: &Shape) -> (Mesh, Transform) {
    match *shape {
        Shape::Cuboid {
            center,
            half_size,
            yaw_deg,
        } => (
            Cuboid::new(2.0 * half_size[0], 2.0 * half_size[1], 2.0 * half_size[2]).into(),
            Transform::from_translation(Vec3::from(center))
                .with_rotation(Quat::from_rotation_y(yaw_deg.to_radians())),
        ),
        Shape::Cylinder {
            center,
            radius,
            half_height,
        } => (
            Cylinder::new(radius, 2.0 * half_height).into(),
            Transform::from_translation(Vec3::from(center)),
        ),
        Shape::Ellipsoid { center, radii } => (
            Sphere::new(1.0).mesh().uv(24, 16),
            Transform::from_translation(Vec3::from(center)).with_scale(Vec3::from(radii)),
        ),
    }
}

/// A matte material of an sRGB colour; `emissive` ones glow unshaded (displays, the sky).
pub fn material(color: [u8; 3], emissive: bool) -> StandardMaterial {
    let base = Color::srgb_u8(color[0], color[1], color[2]);
    StandardMaterial {
        base_color: base,
        perceptual_roughness: 0.85,
        unlit: emissive,
        ..default()
    }
}

/// Meshes and materials shared by every copy of an object (one per shape size, one per
/// colour): the desks' copies batch into few draw calls.
#[derive(Debug, Default)]
pub struct SharedAssets {
    meshes: HashMap<String, Handle<Mesh>>,
    materials: HashMap<([u8; 3], bool), Handle<StandardMaterial>>,
}

impl SharedAssets {
    /// The mesh of `shape` (shared by every shape of the same size) and its transform.
    pub fn mesh(&mut self, meshes: &mut Assets<Mesh>, shape: &Shape) -> (Handle<Mesh>, Transform) {
        let (mesh, transform) = shape_mesh(shape);
        let key = match shape {
            Shape::Cuboid { half_size, .. } => format!("cuboid {half_size:?}"),
            Shape::Cylinder {
                radius,
                half_height,
                ..
            } => format!("cylinder {radius} {half_height}"),
            // Unit spheres, scaled by the transform.
            Shape::Ellipsoid { .. } => "sphere".to_string(),
        };
        let handle = self
            .meshes
            .entry(key)
            .or_insert_with(|| meshes.add(mesh))
            .clone();
        (handle, transform)
    }

    /// A mesh made by `make`, shared under `key` by every caller naming that key.
    pub fn mesh_with(
        &mut self,
        meshes: &mut Assets<Mesh>,
        key: &str,
        make: impl FnOnce() -> Mesh,
    ) -> Handle<Mesh> {
        self.meshes
            .entry(key.to_string())
            .or_insert_with(|| meshes.add(make()))
            .clone()
    }

    /// The material of an sRGB colour ([`material`]), shared by every object of that colour.
    pub fn material(
        &mut self,
        materials: &mut Assets<StandardMaterial>,
        color: [u8; 3],
        emissive: bool,
    ) -> Handle<StandardMaterial> {
        self.materials
            .entry((color, emissive))
            .or_insert_with(|| materials.add(material(color, emissive)))
            .clone()
    }
}

/// `x` moved from the old interval to the new one: near an end it keeps its distance to that
/// end (a wall, a door on it), elsewhere it scales.
fn remap(x: f32, old: (f32, f32), new: (f32, f32)) -> f32 {
    const NEAR: f32 = 0.3;
    if x - old.0 < NEAR {
        new.0 + (x - old.0)
    } else if old.1 - x < NEAR {
        new.1 - (old.1 - x)
    } else {
        new.0 + (x - old.0) / (old.1 - old.0) * (new.1 - new.0)
    }
}

/// The room's objects refitted to the layout's floor: slabs (floor, walls) stretched along
/// the axes they span, fixtures (door, poster, window) moved with the wall they are on. The
/// ceiling and the wall at the largest z (towards the viewer) are left out.
pub fn room_objects(scene: &OfficeScene, layout: &OfficeLayout) -> Vec<SceneObject> {
    let Some(floor) = scene.objects.iter().find(|o| o.category == Category::Floor) else {
        return Vec::new();
    };
    let Shape::Cuboid {
        center: fc,
        half_size: fh,
        ..
    } = floor.shape
    else {
        return Vec::new();
    };
    let old_x = (fc[0] - fh[0], fc[0] + fh[0]);
    let old_z = (fc[2] - fh[2], fc[2] + fh[2]);
    let new_x = (layout.room_min.x, layout.room_max.x);
    let new_z = (layout.room_min.y, layout.room_max.y);
    let (sx, sz) = (
        (new_x.1 - new_x.0) / (old_x.1 - old_x.0),
        (new_z.1 - new_z.0) / (old_z.1 - old_z.0),
    );
    let top = scene
        .objects
        .iter()
        .filter(|o| is_room_object(o))
        .map(|o| o.shape.center()[1])
        .fold(f32::MIN, f32::max);
    let mut out = Vec::new();
    for o in scene.objects.iter().filter(|o| is_room_object(o)) {
        let c = o.shape.center();
        // Cut away: the ceiling (the topmost slab) and the wall nearest the viewer.
        if (c[1] >= top - 1e-3 && o.category == Category::Wall) || old_z.1 - c[2] < 0.1 {
            continue;
        }
        let mut o = o.clone();
        if let Shape::Cuboid {
            center, half_size, ..
        } = &mut o.shape
        {
            let spans_x = half_size[0] > 0.45 * (old_x.1 - old_x.0);
            let spans_z = half_size[2] > 0.45 * (old_z.1 - old_z.0);
            center[0] = if spans_x {
                new_x.0 + (center[0] - old_x.0) * sx
            } else {
                remap(center[0], old_x, new_x)
            };
            center[2] = if spans_z {
                new_z.0 + (center[2] - old_z.0) * sz
            } else {
                remap(center[2], old_z, new_z)
            };
            if spans_x {
                half_size[0] *= sx;
            }
            if spans_z {
                half_size[2] *= sz;
            }
        }
        out.push(o);
    }
    out
}

/// Spawns one scene object (world coordinates of `parent`'s frame) as a child of `parent`.
pub fn spawn_object(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    shared: &mut SharedAssets,
    parent: Entity,
    object: &SceneObject,
) {
    let (mesh, transform) = shared.mesh(meshes, &object.shape);
    let child = commands
        .spawn((
            Name::new(object.name.clone()),
            Mesh3d(mesh),
            MeshMaterial3d(shared.material(materials, object.color, object.emissive)),
            transform,
        ))
        .id();
    commands.entity(parent).add_child(child);
}

/// One desk's avatar: the entities the plugin and the example drive.
#[derive(Debug, Clone)]
pub struct AvatarEntities {
    /// The desk frame (carries `IdleHeadMotion` and the rig).
    pub root: Entity,
    /// The face's frame on the head bone (looks along its -Z): where the avatar's head is.
    pub head: Entity,
    /// The character's bones.
    pub humanoid: Humanoid,
}

/// Spawns a desk at `desk`: the scene's workstation, a chair, and a seated rigged character
/// ([`crate::character`]) in `shirt` colour with the scene's head at `head_center`, its idle
/// clip's pace and phase from `seed`. Returns the desk frame, the face and the bones.
#[allow(clippy::too_many_arguments)]
pub fn spawn_desk(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    shared: &mut SharedAssets,
    character: &CharacterAssets,
    scene: &OfficeScene,
    desk: Transform,
    shirt: [u8; 3],
    seed: u64,
) -> AvatarEntities {
    let root = commands
        .spawn((Name::new("desk"), desk, Visibility::default()))
        .id();
    for o in scene.objects.iter().filter(|o| !is_room_object(o)) {
        spawn_object(commands, meshes, materials, shared, root, o);
    }
    let h = Vec3::from(scene.head_center);
    let chair = [
        (
            "seat",
            [60, 60, 70],
            Vec3::new(0.0, 0.45, h.z + 0.12),
            Vec3::new(0.46, 0.05, 0.44),
        ),
        (
            "chair_back",
            [60, 60, 70],
            Vec3::new(0.0, 0.8, h.z + 0.36),
            Vec3::new(0.44, 0.6, 0.05),
        ),
        (
            "post",
            [40, 40, 44],
            Vec3::new(0.0, 0.22, h.z + 0.12),
            Vec3::new(0.05, 0.44, 0.05),
        ),
    ];
    for (name, color, center, size) in chair {
        let child = commands
            .spawn((
                Name::new(name),
                Mesh3d(
                    shared
                        .mesh(
                            meshes,
                            &Shape::Cuboid {
                                center: [0.0; 3],
                                half_size: (size / 2.0).to_array(),
                                yaw_deg: 0.0,
                            },
                        )
                        .0,
                ),
                MeshMaterial3d(shared.material(materials, color, false)),
                Transform::from_translation(center),
            ))
            .id();
        commands.entity(root).add_child(child);
    }
    let humanoid = spawn_character(
        commands,
        meshes,
        materials,
        shared,
        character,
        root,
        &scene.head,
        h,
        BodyColors::new(shirt, &scene.head),
        seed,
    );
    AvatarEntities {
        root,
        head: humanoid.face,
        humanoid,
    }
}

/// Distinct shirt colours for the avatars.
pub const SHIRTS: [[u8; 3]; 12] = [
    [52, 101, 164],
    [204, 102, 51],
    [78, 154, 6],
    [117, 80, 123],
    [196, 160, 0],
    [32, 74, 135],
    [164, 0, 0],
    [46, 139, 130],
    [143, 89, 2],
    [92, 53, 102],
    [85, 87, 83],
    [206, 92, 0],
];

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled() -> OfficeScene {
        load_scene(&crate::assets_root().join("office/scene.ron")).unwrap()
    }

    #[test]
    fn layout_rows_face_each_other_inside_the_room() {
        let scene = bundled();
        let l = office_layout(&scene, 4, 1.8, 1.0, 2.5);
        assert_eq!(l.desks.len(), 8);
        let head = Vec3::from(scene.head_center);
        for d in &l.desks {
            let p = d.transform_point(head);
            assert!(
                p.x > l.room_min.x
                    && p.x < l.room_max.x
                    && p.z > l.room_min.y
                    && p.z < l.room_max.y
            );
        }
        // Row 2 looks along +Z (turned half a turn), row 1 along -Z.
        assert!((l.desks[0].rotation * Vec3::NEG_Z).z < -0.99);
        assert!((l.desks[4].rotation * Vec3::NEG_Z).z > 0.99);
    }

    #[test]
    fn room_is_refitted_and_cut_away() {
        let scene = bundled();
        let l = office_layout(&scene, 4, 1.8, 1.0, 2.5);
        let room = room_objects(&scene, &l);
        assert!(
            room.iter()
                .all(|o| o.name != "ceiling" && o.name != "wall_back")
        );
        let floor = room.iter().find(|o| o.name == "floor").unwrap();
        let Shape::Cuboid {
            center, half_size, ..
        } = floor.shape
        else {
            panic!()
        };
        assert!((center[0] - half_size[0] - l.room_min.x).abs() < 1e-3);
        assert!((center[0] + half_size[0] - l.room_max.x).abs() < 1e-3);
        // The door keeps its distance to the right wall.
        let door = room.iter().find(|o| o.name == "door").unwrap();
        let wall = room.iter().find(|o| o.name == "wall_right").unwrap();
        let gap = wall.shape.center()[0] - door.shape.center()[0];
        assert!((gap - (2.025 - 1.99)).abs() < 1e-4, "{gap}");
    }
}
