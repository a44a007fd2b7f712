//! # Robot path playback around obstacles
//!
//! The bundled planar arm (`assets/robots/arm3`) on its baked visual roadmap: two boxes stand
//! in its workspace, their masks rendered from their positions through the image set's own
//! camera model; the arm plays a planned path to a new goal node every few seconds, and the
//! plugin draws the remaining path (gizmos). Press `G` for a new goal now, arrow keys to push
//! the orange box (the plan changes as it moves).
//!
//! ```text
//! cargo run --example robot_playback
//! ```

use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap::graph::NodeId;
use bevy_visual_roadmap::{
    PathBlocked, PathFinished, PlanGoal, PlanRequest, RoadmapAsset, RobotPlayback, RobotState,
    VisualRoadmapPlugin, VisualRoadmapSettings, VisualRoadmapSystems, Waiting,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use visual_roadmap_examples::robot::{self, RobotBay};
use visual_roadmap_examples::{RunOptions, assets_root, example_app};

fn main() -> AppExit {
    let opts = RunOptions::from_env();
    let world = match robot::load_world(&assets_root().join("robots/arm3/world.ron")) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("robot_playback: {e}");
            return AppExit::error();
        }
    };
    let bay = RobotBay::new(&world, Transform::default());
    example_app("Visual roadmaps: robot playback", &opts)
        .add_plugins(VisualRoadmapPlugin::default())
        .insert_resource(VisualRoadmapSettings {
            debug_gizmos: true,
            ..default()
        })
        .insert_resource(bay)
        .insert_resource(Goals {
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
            next_in: Some(0.5),
        })
        .insert_resource(ArmWorld(world))
        .add_systems(Startup, setup)
        .add_systems(
            Update,
            (push_box, robot::refresh_obstacle_masks, new_goals)
                .chain()
                .before(VisualRoadmapSystems::Sync),
        )
        .run()
}

#[derive(Resource)]
struct Goals {
    rng: ChaCha8Rng,
    /// Seconds until the next goal is sent (`None` while a path plays).
    next_in: Option<f32>,
}

#[derive(Resource)]
struct ArmWorld(visual_roadmap_worlds::robots::World);

#[derive(Component)]
struct Pushable;

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    assets: Res<AssetServer>,
    bay: Res<RobotBay>,
    world: Res<ArmWorld>,
) {
    robot::spawn_robot(
        &mut commands,
        &mut meshes,
        &mut materials,
        &world.0,
        &bay,
        assets.load("robots/arm3.roadmap.ron"),
    );
    let grey = Color::srgb_u8(60, 64, 80);
    robot::spawn_box_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        &bay,
        [0.55, 0.45],
        [0.12, 0.08],
        20.0,
        0.3,
        grey,
    );
    let orange = robot::spawn_box_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        &bay,
        [-0.5, -0.45],
        [0.12, 0.1],
        0.0,
        0.25,
        Color::srgb_u8(210, 120, 40),
    );
    commands.entity(orange).insert(Pushable);
    commands.spawn((
        Camera3d::default(),
        Transform::from_xyz(0.0, 2.6, 1.5).looking_at(Vec3::new(0.0, 0.0, -0.1), Vec3::Y),
    ));
    commands.spawn((
        DirectionalLight {
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(0.6, 2.0, 0.8).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Text::new("G  new goal    arrow keys  push the orange box"),
        Node {
            position_type: PositionType::Absolute,
            left: Val::Px(10.0),
            bottom: Val::Px(8.0),
            ..default()
        },
    ));
}

fn push_box(
    keys: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut boxes: Query<&mut Transform, With<Pushable>>,
) {
    let mut d = Vec3::ZERO;
    for (key, dir) in [
        (KeyCode::ArrowLeft, Vec3::NEG_X),
        (KeyCode::ArrowRight, Vec3::X),
        (KeyCode::ArrowUp, Vec3::NEG_Z),
        (KeyCode::ArrowDown, Vec3::Z),
    ] {
        if keys.pressed(key) {
            d += dir;
        }
    }
    if d != Vec3::ZERO {
        for mut t in &mut boxes {
            t.translation += d * 0.5 * time.delta_secs();
        }
    }
}

fn new_goals(
    keys: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut goals: ResMut<Goals>,
    mut finished: MessageReader<PathFinished>,
    mut blocked: MessageReader<PathBlocked>,
    mut waiting: MessageReader<Waiting>,
    robots: Query<(Entity, &RobotState, &RobotPlayback)>,
    roadmaps: Res<Assets<RoadmapAsset>>,
    mut requests: MessageWriter<PlanRequest>,
) {
    if finished.read().count() > 0 {
        goals.next_in = Some(1.0);
    }
    for m in blocked.read() {
        // No free path there now: try another goal soon.
        info!("goal blocked: {}", m.reason);
        goals.next_in = Some(1.0);
    }
    if waiting.read().count() > 0 {
        // The goal is covered or cut off: another one after a while.
        info!("no free path to the goal now: a new goal in 3 s");
        goals.next_in = Some(3.0);
    }
    if let Some(t) = goals.next_in.as_mut() {
        *t -= time.delta_secs();
    }
    let due = goals.next_in.is_some_and(|t| t <= 0.0);
    if !(keys.just_pressed(KeyCode::KeyG) || due) {
        return;
    }
    let Some((entity, state, playback)) = robots.iter().next() else {
        return; // still loading
    };
    let Some(asset) = roadmaps.get(&playback.roadmap) else {
        return;
    };
    // A free node, different from here.
    let free = state.planner().free();
    for _ in 0..100 {
        let u = goals.rng.random_range(0..asset.roadmap.len() as NodeId);
        if free.is_free(u) && u != state.node() {
            requests.write(PlanRequest {
                entity,
                goal: PlanGoal::Node(u),
            });
            goals.next_in = None; // until this path finishes
            return;
        }
    }
}
