//! # Idle head motion, the least code
//!
//! One head (a sphere with eyes and a nose, so its pose reads at a glance) idling like a
//! person at a desk: the bundled office roadmap as an asset, one `IdleHeadMotion` component,
//! and the plugin turns the head. Everything else here is camera and light.
//!
//! ```text
//! cargo run --example idle_head
//! cargo run --example idle_head -- --seed 7          # another person
//! ```

use bevy::prelude::*;
use bevy_visual_roadmap::{IdleHeadMotion, VisualRoadmapPlugin};
use visual_roadmap_examples::{RunOptions, example_app};

fn main() -> AppExit {
    let opts = RunOptions::from_env();
    example_app("Visual roadmaps: idle head", &opts)
        .add_plugins(VisualRoadmapPlugin::default())
        .add_systems(Startup, setup)
        .run()
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    opts: Res<RunOptions>,
) {
    // The head: at yaw = pitch = 0 it looks along -Z (the roadmap's convention).
    let skin = materials.add(Color::srgb_u8(232, 186, 150));
    let eye = materials.add(Color::srgb_u8(30, 30, 60));
    let head = commands
        .spawn((
            Mesh3d(meshes.add(Sphere::new(0.1).mesh().uv(32, 18))),
            MeshMaterial3d(skin.clone()),
            Transform::from_xyz(0.0, 1.2, 0.0),
            // The whole integration: roadmap + seed.
            IdleHeadMotion::new(assets.load("office/office.roadmap.ron"), opts.seed),
        ))
        .id();
    let nose = commands
        .spawn((
            Mesh3d(meshes.add(Cone::new(0.025, 0.06))),
            MeshMaterial3d(skin),
            Transform::from_xyz(0.0, -0.01, -0.115)
                .with_rotation(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)),
        ))
        .id();
    let eyes = [-0.035, 0.035].map(|x| {
        commands
            .spawn((
                Mesh3d(meshes.add(Sphere::new(0.014))),
                MeshMaterial3d(eye.clone()),
                Transform::from_xyz(x, 0.025, -0.09),
            ))
            .id()
    });
    commands
        .entity(head)
        .add_children(&[nose, eyes[0], eyes[1]]);

    // A floor and a wall behind the head, so its turns read at a glance.
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(4.0, 0.02, 4.0))),
        MeshMaterial3d(materials.add(Color::srgb_u8(95, 100, 112))),
        Transform::from_xyz(0.0, -0.01, 0.0),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(4.0, 3.0, 0.05))),
        MeshMaterial3d(materials.add(Color::srgb_u8(214, 204, 178))),
        Transform::from_xyz(0.0, 1.5, 0.9),
    ));
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.25, 1.4, -0.7).looking_at(Vec3::new(0.0, 1.1, 0.0), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight::default(),
        Transform::from_xyz(1.0, 2.0, -1.5).looking_at(Vec3::ZERO, Vec3::Y),
    ));
}
