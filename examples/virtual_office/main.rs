//! # The virtual office
//!
//! Everything the product does, in one scene: eight avatars at their desks, each running the
//! thesis's idle "working at a desk" head motion (ch. 6) from the one bundled roadmap with its
//! own seed and personality; a panel with what the followed avatar sees (the gaze-space image
//! of its current roadmap node), what it looks at, and the learned category probabilities
//! next to its own share of time so far; a passer-by the avatars glance at; and in the corner
//! a robot arm playing paths planned on its visual roadmap (ch. 3-4) around a static box and
//! a cart that moves back and forth: the cart's masks come from its position through the
//! robot camera's model, so the plan really changes (replans, waits when the goal is
//! covered).
//!
//! ```text
//! cargo run --example virtual_office
//! cargo run --example virtual_office -- --screenshot office.png --frames 150
//! cargo run --example virtual_office -- --from-images
//! ```
//!
//! `--from-images` loads the office's image set (`office/office.imageset.ron`) instead of its
//! baked roadmap: the roadmap is baked off the main thread as the game starts, and a progress
//! bar shows the bake's stage and how far it is (`ImageSetBakes`).
//!
//! The avatars are rigged characters generated in code (`visual_roadmap_examples::character`:
//! a skinned body on a Mixamo-named skeleton, eyes and lids, an idle clip of breathing and
//! typing played by bevy's `AnimationPlayer`); the plugin's `AvatarRig` puts each one's idle
//! gaze on its spine, neck, head and eyes, additive over the clip.
//!
//! Keys: `G` new robot goal, `D` gizmos on/off, `Tab` next avatar, `C` close-up of the
//! followed avatar's face (`--follow-closeup` starts with it), `P` pause; click on the floor
//! or a desk and the avatars near it glance there.

use std::collections::VecDeque;

use std::sync::Arc;

use bevy::mesh::skinning::SkinnedMeshInverseBindposes;
use bevy::prelude::*;
use bevy_visual_roadmap::visual_roadmap::eye_head::EyeHeadConfig;
use bevy_visual_roadmap::{
    AvatarRig, FlipBook, FlipBookAtlas, FlipBookFrame, GazeTarget, GoalPicker, IdleHeadMotion,
    IdleHeadState, ImageSetBakes, LookAtRequest, PathBlocked, PathFinished, PathStarted, PlanGoal,
    PlanRequest, Reach, ReachFailed, ReachPhase, ReachPose, ReachRequest, ReachStarted, ReachState,
    ReachTarget, Replanned, RigBones, RigMode, RoadmapAsset, RobotPlayback, RobotState,
    VisualRoadmapPlugin, VisualRoadmapSettings, VisualRoadmapSystems, Waiting, category_color,
    gaze_angles_towards,
};
use visual_roadmap::idle::Phase;
use visual_roadmap_examples::character::{
    ArmPose, CharacterAssets, CharacterPlugin, Skeleton, apply_arm_pose,
};
use visual_roadmap_examples::office::{self, OfficeLayout};
use visual_roadmap_examples::robot::{self, RobotBay};
use visual_roadmap_examples::{RunOptions, assets_root, example_app};
use visual_roadmap_worlds::office::scene::OfficeScene;
use visual_roadmap_worlds::robots::World as RobotWorld;

const DESKS_PER_ROW: usize = 4;
/// Metres per workspace unit of the robot world (its arm reaches 0.9 units).
const BAY_SCALE: f32 = 1.3;
const OFFICE_ROADMAP: &str = "office/office.roadmap.ron";
/// The same roadmap baked from the image set as it loads (`--from-images`).
const OFFICE_IMAGE_SET: &str = "office/office.imageset.ron";
/// The avatars' arm: a body-schema roadmap of top-view images of the arm (docs/body-schema.md).
const ARM_ROADMAP: &str = "body/arm.roadmap.ron";
/// Where the hand goes for each object the idle gaze settles on: points of the arm set's
/// `hand` view (64 x 64 pixels seen from above, the avatar facing up the image), each mapped
/// by the plugin to the set's image whose hand is there, then planned on the arm's roadmap.
const REACH_POINTS: [(&str, Vec2); 3] = [
    ("pen", Vec2::new(17.0, 28.0)),
    ("keyboard", Vec2::new(29.0, 24.0)),
    ("mouse", Vec2::new(42.0, 33.0)),
];
/// Seconds after a reach before the same avatar reaches again.
const REACH_COOLDOWN_SECS: f32 = 6.0;
/// The gaze view's images as one texture atlas (`roadmap atlas`, docs/flipbook.md).
const GAZE_ATLAS: &str = "office/office-gaze.atlas.ron";
const ROBOT_ROADMAP: &str = "robots/arm3.roadmap.ron";
/// Head yaw / pitch the avatars can turn to (the bundled set's reachable range, a little
/// inside it).
const YAW_LIMIT_DEG: f32 = 105.0;
const PITCH_RANGE_DEG: (f32, f32) = (-55.0, 35.0);

fn main() -> AppExit {
    let opts = RunOptions::from_env();
    let root = assets_root();
    let scene = match office::load_scene(&root.join("office/scene.ron")) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let world = match robot::load_world(&root.join("robots/arm3/world.ron")) {
        Ok(w) => w,
        Err(e) => return fail(&e),
    };
    let layout = office::office_layout(&scene, DESKS_PER_ROW, 1.75, 0.7, 3.0);
    // The robot bay: the front corner at +x; the workspace square [-1, 1]^2 at 1.3 m a unit.
    let bay_frame = Transform::from_xyz(layout.room_max.x - 1.5, 0.0, layout.room_max.y - 1.5)
        .with_scale(Vec3::splat(BAY_SCALE));
    let bay = RobotBay::new(&world, bay_frame);
    let mut app = example_app("Visual roadmaps: the virtual office", &opts);
    app.add_plugins((VisualRoadmapPlugin::default(), CharacterPlugin))
        .insert_resource(VisualRoadmapSettings {
            debug_gizmos: true,
            ..default()
        })
        .insert_resource(OfficeData { scene, layout })
        .insert_resource(RobotData { world })
        .insert_resource(bay)
        .insert_resource(Picker(GoalPicker::new(opts.seed)))
        // Start with an avatar of the row that faces the camera.
        .insert_resource(Followed(DESKS_PER_ROW + 1))
        .insert_resource(Closeup(opts.closeup))
        .init_resource::<RobotLog>()
        .add_systems(Startup, (setup_scene, setup_panel, setup_bake_bar))
        .add_systems(
            Update,
            (
                show_bake_progress,
                controls,
                walk_passer_by,
                glance_at_passer_by,
                click_to_glance,
                move_cart,
                follow_closeup,
                robot::refresh_obstacle_masks,
                robot_goals,
                fade_markers,
            )
                .chain()
                .before(VisualRoadmapSystems::Sync),
        )
        .add_systems(
            PostUpdate,
            (
                tally_gaze,
                build_bars,
                follow_in_panel,
                show_flipbook.after(VisualRoadmapSystems::Writeback),
                update_panel,
                update_robot_text,
                place_follow_marker,
            )
                .chain()
                .after(VisualRoadmapSystems::Writeback),
        )
        .add_systems(
            PostUpdate,
            (reach_for_objects, log_reaches, arm_follows_reach)
                .chain()
                .after(VisualRoadmapSystems::Writeback)
                .before(apply_arm_pose),
        );
    app.run()
}

fn fail(message: &str) -> AppExit {
    eprintln!("virtual_office: {message}");
    AppExit::error()
}

#[derive(Resource)]
struct OfficeData {
    scene: OfficeScene,
    layout: OfficeLayout,
}

#[derive(Resource)]
struct RobotData {
    world: RobotWorld,
}

/// Goals for the robot arm.
#[derive(Resource)]
struct Picker(GoalPicker);

/// An avatar: its index, seed and head.
#[derive(Component, Debug, Clone, Copy)]
struct Avatar {
    index: usize,
    head: Entity,
    /// Seconds until it may glance at the passer-by again.
    glance_cooldown: f32,
}

/// Seconds this avatar spent on each category (for the panel's "observed" bars).
#[derive(Component, Debug, Clone, Default)]
struct GazeTally {
    secs: Vec<f64>,
}

/// An avatar's reaching: the object last reached for, the time until it may reach again,
/// and the arm's pose at rest when the reach began (the character's typing pose stands for
/// it, so the bones move by the roadmap's joint path relative to it).
#[derive(Component, Debug, Clone, Default)]
struct ArmReach {
    last: Option<&'static str>,
    cooldown: f32,
    rest_deg: Option<[f64; 3]>,
}

/// When an avatar's idle gaze settles (dwells) on the pen, the keyboard or the mouse and its
/// arm is at rest, the arm reaches there and back (`ReachRequest` on the arm roadmap).
fn reach_for_objects(
    time: Res<Time>,
    mut avatars: Query<(Entity, &IdleHeadState, &ReachState, &mut ArmReach)>,
    mut requests: MessageWriter<ReachRequest>,
) {
    for (entity, state, reach, mut arm) in &mut avatars {
        arm.cooldown = (arm.cooldown - time.delta_secs()).max(0.0);
        let Some(sample) = state.sample() else {
            continue;
        };
        if sample.phase != Phase::Dwelling {
            continue;
        }
        let name = state.category_name();
        let Some(&(object, point)) = REACH_POINTS.iter().find(|(n, _)| *n == name) else {
            // Looking elsewhere: the next look at an object may reach for it again.
            arm.last = None;
            continue;
        };
        if arm.last == Some(object)
            || arm.cooldown > 0.0
            || !reach.is_ready()
            || reach.phase() != ReachPhase::Idle
        {
            continue;
        }
        arm.last = Some(object);
        arm.cooldown = REACH_COOLDOWN_SECS;
        info!("{entity}: the right hand reaches for the {object}");
        requests.write(ReachRequest {
            entity,
            target: ReachTarget::Point(point),
        });
    }
}

/// Logs each reach the arm roadmap planned (how long, how many nodes) or refused (why).
fn log_reaches(mut started: MessageReader<ReachStarted>, mut failed: MessageReader<ReachFailed>) {
    for m in started.read() {
        info!(
            "{}: reach planned in {:.1} ms, {} nodes to node {}",
            m.entity, m.query_ms, m.nodes, m.goal
        );
    }
    for m in failed.read() {
        warn!("{}: reach refused: {}", m.entity, m.reason);
    }
}

/// Puts the arm roadmap's joint path on the character's right arm while it reaches: the
/// bones turn by the path's angles relative to the rest pose (so the arm leaves and comes
/// back to the clip's typing pose without a jump); at rest the clip has the arm.
fn arm_follows_reach(mut avatars: Query<(&ReachPose, &ReachState, &mut ArmReach, &mut ArmPose)>) {
    for (pose, state, mut arm, mut bones) in &mut avatars {
        if pose.phase == ReachPhase::Idle || pose.phase == ReachPhase::Planning {
            if bones.right.is_some() {
                bones.clear();
            }
            arm.rest_deg = None;
            continue;
        }
        let now = state.pose_deg();
        let rest = *arm.rest_deg.get_or_insert(now);
        let d = |k: usize| ((now[k] - rest[k]) as f32).to_radians();
        bones.set_arm_pose(d(0), d(1), d(2));
    }
}

/// Index of the avatar the panel shows.
#[derive(Resource, Debug)]
struct Followed(usize);

/// Whether the camera is close in front of the followed avatar's face (`C`,
/// `--follow-closeup`).
#[derive(Resource, Debug)]
struct Closeup(bool);

/// The camera, with its overview placement (where `C` brings it back).
#[derive(Component)]
struct MainCamera {
    overview: Transform,
}

#[derive(Component)]
struct FollowMarker;

#[derive(Component)]
struct PasserBy {
    head: Entity,
    /// Corners of the walk around the desks, in order (loops).
    route: Vec<Vec3>,
    leg: usize,
    speed: f32,
}

#[derive(Component)]
struct Cart {
    /// Workspace y of the two ends of its track, and its x.
    track: (f64, f64, f64),
    period_secs: f32,
}

#[derive(Component)]
struct GlanceMarker {
    secs_left: f32,
}

#[derive(Component)]
struct TheRobot;

/// What happened to the robot lately (for the panel).
#[derive(Resource, Debug, Default)]
struct RobotLog {
    /// (latest time, line, repeats), newest first.
    lines: VecDeque<(f32, String, u32)>,
    started: u32,
    finished: u32,
    replans: u32,
    waits: u32,
    /// Seconds until the next goal after arriving.
    next_goal_in: Option<f32>,
    want_goal: bool,
}

impl RobotLog {
    /// Logs `line` at `time`; a repeat of the latest line is counted instead.
    fn push(&mut self, time: f32, line: String) {
        match self.lines.front_mut() {
            Some((t, l, n)) if *l == line => {
                *t = time;
                *n += 1;
            }
            _ => self.lines.push_front((time, line, 1)),
        }
        self.lines.truncate(4);
    }
}

#[allow(clippy::too_many_arguments)]
fn setup_scene(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    (mut bindposes, mut clips, mut graphs): (
        ResMut<Assets<SkinnedMeshInverseBindposes>>,
        ResMut<Assets<AnimationClip>>,
        ResMut<Assets<AnimationGraph>>,
    ),
    assets: Res<AssetServer>,
    office_data: Res<OfficeData>,
    robot_data: Res<RobotData>,
    bay: Res<RobotBay>,
    opts: Res<RunOptions>,
    mut log: ResMut<RobotLog>,
) {
    let scene = &office_data.scene;
    let layout = &office_data.layout;
    let mut shared = office::SharedAssets::default();
    // The room.
    let room = commands
        .spawn((
            Name::new("room"),
            Transform::default(),
            Visibility::default(),
        ))
        .id();
    for o in office::room_objects(scene, layout) {
        office::spawn_object(
            &mut commands,
            &mut meshes,
            &mut materials,
            &mut shared,
            room,
            &o,
        );
    }
    // Desks and avatars: one roadmap, a seed each.
    let roadmap: Handle<RoadmapAsset> = assets.load(if opts.from_images {
        OFFICE_IMAGE_SET
    } else {
        OFFICE_ROADMAP
    });
    // Their right arms reach for the pen, the keyboard and the mouse on one arm roadmap.
    let arm: Handle<RoadmapAsset> = assets.load(ARM_ROADMAP);
    // The rigged characters: one skeleton, material and idle clip for all; the rig puts the
    // idle gaze on their bones (Mixamo names), additive over the clip's breathing.
    let character = CharacterAssets::new(
        Skeleton::for_head(&scene.head),
        &mut bindposes,
        &mut materials,
        &mut clips,
        &mut graphs,
    );
    let eye_head = Arc::new(EyeHeadConfig::default());
    for (i, desk) in layout.desks.iter().enumerate() {
        let shirt = office::SHIRTS[i % office::SHIRTS.len()];
        let seed = opts.seed.wrapping_mul(1000) + i as u64;
        let e = office::spawn_desk(
            &mut commands,
            &mut meshes,
            &mut materials,
            &mut shared,
            &character,
            scene,
            *desk,
            shirt,
            seed,
        );
        let idle = IdleHeadMotion::new(roadmap.clone(), seed).with_head(e.head);
        commands.entity(e.root).insert((
            idle,
            Reach::new(arm.clone()),
            ArmReach::default(),
            AvatarRig::new(RigBones::mixamo())
                .with_mode(RigMode::Additive)
                .with_config(eye_head.clone()),
            Avatar {
                index: i,
                head: e.head,
                glance_cooldown: 0.0,
            },
            GazeTally::default(),
        ));
    }
    commands.spawn((
        FollowMarker,
        Mesh3d(meshes.add(Cone::new(0.09, 0.22))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(1.0, 0.85, 0.1),
            unlit: true,
            ..default()
        })),
        Transform::from_rotation(Quat::from_rotation_x(std::f32::consts::PI)),
    ));
    // The passer-by walks around the block of desks.
    let (lo, hi) = (layout.room_min, layout.room_max);
    let (x0, x1) = (lo.x + 0.55, bay.frame.translation.x - 1.35);
    let (z0, z1) = (lo.y + 0.55, hi.y - 0.55);
    let route = vec![
        Vec3::new(x0, 0.0, z1),
        Vec3::new(x1, 0.0, z1),
        Vec3::new(x1, 0.0, z0),
        Vec3::new(x0, 0.0, z0),
    ];
    let passer_head = commands
        .spawn((
            Mesh3d(meshes.add(Sphere::new(0.11).mesh().uv(24, 16))),
            MeshMaterial3d(materials.add(Color::srgb_u8(225, 180, 145))),
            Transform::from_xyz(0.0, 1.62, 0.0),
        ))
        .id();
    let passer_body = commands
        .spawn((
            Mesh3d(meshes.add(Capsule3d::new(0.17, 0.9))),
            MeshMaterial3d(materials.add(Color::srgb_u8(200, 60, 90))),
            Transform::from_xyz(0.0, 0.92, 0.0),
        ))
        .id();
    commands
        .spawn((
            Name::new("passer-by"),
            PasserBy {
                head: passer_head,
                route: route.clone(),
                leg: 0,
                speed: 0.9,
            },
            Transform::from_translation(route[0]),
            Visibility::default(),
        ))
        .add_children(&[passer_head, passer_body]);

    // The robot bay: a mat, the arm, a static box and a cart on a track.
    let world = &robot_data.world;
    let arm = robot::spawn_robot(
        &mut commands,
        &mut meshes,
        &mut materials,
        world,
        &bay,
        assets.load(ROBOT_ROADMAP),
    );
    commands.entity(arm.base).insert(TheRobot);
    // The static box: the first box of the set's own obstacle scene.
    robot::spawn_box_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        &bay,
        [0.55, 0.45],
        [0.12, 0.08],
        20.0,
        0.25,
        Color::srgb_u8(60, 64, 80),
    );
    let cart = robot::spawn_box_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        &bay,
        [-0.6, -0.75],
        [0.11, 0.09],
        0.0,
        0.18,
        Color::srgb_u8(210, 120, 40),
    );
    commands.entity(cart).insert(Cart {
        track: (-0.75, 0.75, -0.6),
        period_secs: 18.0,
    });
    log.want_goal = true;

    // Light and camera.
    let towards = Vec3::from(scene.light.towards).normalize();
    commands.spawn((
        DirectionalLight {
            illuminance: 6_000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_translation(towards).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight {
        color: Color::WHITE,
        brightness: 900.0,
        ..default()
    });
    let centre = Vec3::new((lo.x + hi.x) / 2.0 + 0.3, 0.7, (lo.y + hi.y) / 2.0);
    // Moved right of the room's centre: the room fills the part left of the panel.
    let overview = Transform::from_translation(centre + Vec3::new(1.9, 7.3, 8.2))
        .looking_at(centre + Vec3::new(1.9, 0.0, -0.2), Vec3::Y);
    commands.spawn((Camera3d::default(), overview, MainCamera { overview }));
}

/// The panel's pieces.
#[derive(Component)]
struct PanelTitle;
#[derive(Component)]
struct PanelImage;
#[derive(Component)]
struct PanelCategory;
#[derive(Component)]
struct BarsRoot;
#[derive(Component)]
struct Bar {
    category: usize,
    observed: bool,
}
#[derive(Component)]
struct BarValue(usize);
#[derive(Component)]
struct RobotText;

const BAR_WIDTH_PX: f32 = 120.0;

fn text(s: impl Into<String>, size: f32) -> (Text, TextFont, TextColor) {
    (
        Text::new(s),
        TextFont::from_font_size(size),
        TextColor(Color::srgb(0.93, 0.93, 0.95)),
    )
}

fn setup_panel(mut commands: Commands, assets: Res<AssetServer>) {
    let atlas: Handle<FlipBookAtlas> = assets.load(GAZE_ATLAS);
    let panel = commands
        .spawn((
            Node {
                position_type: PositionType::Absolute,
                right: Val::Px(10.0),
                top: Val::Px(10.0),
                width: Val::Px(290.0),
                flex_direction: FlexDirection::Column,
                padding: UiRect::all(Val::Px(10.0)),
                row_gap: Val::Px(5.0),
                ..default()
            },
            BackgroundColor(Color::srgba(0.08, 0.09, 0.12, 0.86)),
        ))
        .id();
    commands.entity(panel).with_children(|p| {
        p.spawn((text("avatar", 16.0), PanelTitle));
        p.spawn(text("what it sees (gaze image of its current node):", 12.0));
        p.spawn((
            Node {
                width: Val::Px(192.0),
                height: Val::Px(192.0),
                align_self: AlignSelf::Center,
                ..default()
            },
            ImageNode::default(),
            // Which avatar it shows is set by `follow_in_panel`.
            FlipBook::new(atlas),
            PanelImage,
        ));
        p.spawn((text("looking at: -", 15.0), PanelCategory));
        p.spawn(text(
            "category probability: learned (bar) / its time so far (thin)",
            11.0,
        ));
        p.spawn((
            Node {
                flex_direction: FlexDirection::Column,
                row_gap: Val::Px(3.0),
                ..default()
            },
            BarsRoot,
        ));
        p.spawn((text("robot: loading", 12.0), RobotText));
    });
    commands.spawn((
        text(
            "G  new robot goal    D  gizmos on/off    Tab  next avatar    C  close-up    P  pause    click  avatars glance there",
            14.0,
        ),
        Node {
            position_type: PositionType::Absolute,
            left: Val::Px(10.0),
            bottom: Val::Px(8.0),
            ..default()
        },
        BackgroundColor(Color::srgba(0.08, 0.09, 0.12, 0.7)),
    ));
}

#[derive(Component)]
struct BakeBar;
#[derive(Component)]
struct BakeBarFill;
#[derive(Component)]
struct BakeBarText;

const BAKE_BAR_WIDTH_PX: f32 = 360.0;

/// With `--from-images`: a bar at the top while the office bakes from its images.
fn setup_bake_bar(mut commands: Commands, opts: Res<RunOptions>) {
    if !opts.from_images {
        return;
    }
    commands
        .spawn((
            Node {
                position_type: PositionType::Absolute,
                left: Val::Px(10.0),
                top: Val::Px(10.0),
                flex_direction: FlexDirection::Column,
                padding: UiRect::all(Val::Px(8.0)),
                row_gap: Val::Px(4.0),
                ..default()
            },
            BackgroundColor(Color::srgba(0.08, 0.09, 0.12, 0.86)),
            BakeBar,
        ))
        .with_children(|p| {
            p.spawn((text("baking the office from its images", 13.0), BakeBarText));
            p.spawn((
                Node {
                    width: Val::Px(BAKE_BAR_WIDTH_PX),
                    height: Val::Px(10.0),
                    ..default()
                },
                BackgroundColor(Color::srgb(0.25, 0.27, 0.32)),
            ))
            .with_children(|bar| {
                bar.spawn((
                    Node {
                        width: Val::Px(0.0),
                        height: Val::Percent(100.0),
                        ..default()
                    },
                    BackgroundColor(Color::srgb(0.35, 0.75, 0.45)),
                    BakeBarFill,
                ));
            });
        });
}

/// The bake's stage and fraction into the bar; the bar goes once the load ends (an error
/// stays on it, the scene runs on).
fn show_bake_progress(
    mut commands: Commands,
    bakes: Res<ImageSetBakes>,
    assets: Res<AssetServer>,
    bars: Query<Entity, With<BakeBar>>,
    avatars: Query<&IdleHeadMotion>,
    mut fill: Query<&mut Node, With<BakeBarFill>>,
    mut label: Query<&mut Text, With<BakeBarText>>,
) {
    let Ok(bar) = bars.single() else {
        return;
    };
    let Some(status) = bakes.get(OFFICE_IMAGE_SET) else {
        return;
    };
    if let Ok(mut node) = fill.single_mut() {
        node.width = Val::Px(BAKE_BAR_WIDTH_PX * status.fraction);
    }
    let failed = avatars
        .iter()
        .next()
        .and_then(|m| match assets.load_state(&m.roadmap) {
            bevy::asset::LoadState::Failed(e) => Some(e.to_string()),
            _ => None,
        });
    if let Ok(mut t) = label.single_mut() {
        t.0 = match &failed {
            Some(e) => format!("the office did not bake: {e}"),
            None => format!(
                "baking the office from its images: {} ({:.0} %), {:.0} % in all",
                status.stage,
                100.0 * status.stage_fraction,
                100.0 * status.fraction
            ),
        };
    }
    if status.finished && failed.is_none() {
        commands.entity(bar).despawn();
    }
}

fn build_bars(
    mut commands: Commands,
    roots: Query<(Entity, Option<&Children>), With<BarsRoot>>,
    roadmaps: Res<Assets<RoadmapAsset>>,
    avatars: Query<&IdleHeadMotion>,
) {
    let Ok((root, children)) = roots.single() else {
        return;
    };
    if children.is_some_and(|c| !c.is_empty()) {
        return;
    }
    let Some(model) = avatars
        .iter()
        .next()
        .and_then(|m| roadmaps.get(&m.roadmap))
        .and_then(|a| a.idle.as_ref())
    else {
        return;
    };
    commands.entity(root).with_children(|p| {
        for (c, name) in model.categories().iter().enumerate() {
            p.spawn(Node {
                flex_direction: FlexDirection::Row,
                align_items: AlignItems::Center,
                column_gap: Val::Px(6.0),
                ..default()
            })
            .with_children(|row| {
                row.spawn((
                    text(name.clone(), 12.0),
                    Node {
                        width: Val::Px(62.0),
                        ..default()
                    },
                ));
                row.spawn(Node {
                    width: Val::Px(BAR_WIDTH_PX),
                    flex_direction: FlexDirection::Column,
                    row_gap: Val::Px(1.0),
                    ..default()
                })
                .with_children(|bars| {
                    for observed in [false, true] {
                        bars.spawn((
                            Node {
                                width: Val::Px(0.0),
                                height: Val::Px(if observed { 3.0 } else { 9.0 }),
                                ..default()
                            },
                            BackgroundColor(category_color(c as u16)),
                            Bar {
                                category: c,
                                observed,
                            },
                        ));
                    }
                });
                row.spawn((text("", 11.0), BarValue(c)));
            });
        }
    });
}

fn controls(
    keys: Res<ButtonInput<KeyCode>>,
    mut time: ResMut<Time<Virtual>>,
    mut settings: ResMut<VisualRoadmapSettings>,
    mut followed: ResMut<Followed>,
    mut closeup: ResMut<Closeup>,
    avatars: Query<&Avatar>,
    mut log: ResMut<RobotLog>,
) {
    if keys.just_pressed(KeyCode::KeyP) {
        if time.is_paused() {
            time.unpause();
        } else {
            time.pause();
        }
    }
    if keys.just_pressed(KeyCode::KeyD) {
        settings.debug_gizmos = !settings.debug_gizmos;
    }
    if keys.just_pressed(KeyCode::Tab) {
        let n = avatars.iter().count().max(1);
        followed.0 = (followed.0 + 1) % n;
    }
    if keys.just_pressed(KeyCode::KeyG) {
        log.want_goal = true;
    }
    if keys.just_pressed(KeyCode::KeyC) {
        closeup.0 = !closeup.0;
    }
}

/// The camera: the overview, or (close-up) 0.8 m in front of the followed avatar's face and
/// a little to its right, in its desk's frame (the head turns, the camera stays).
fn follow_closeup(
    closeup: Res<Closeup>,
    followed: Res<Followed>,
    avatars: Query<(&Avatar, &GlobalTransform)>,
    heads: Query<&GlobalTransform>,
    mut cameras: Query<(&mut Transform, &MainCamera)>,
) {
    let Ok((mut t, camera)) = cameras.single_mut() else {
        return;
    };
    if !closeup.0 {
        if *t != camera.overview {
            *t = camera.overview;
        }
        return;
    }
    let Some((avatar, desk)) = avatars.iter().find(|a| a.0.index == followed.0) else {
        return;
    };
    let Ok(head) = heads.get(avatar.head) else {
        return;
    };
    let frame = desk.rotation();
    let at = head.translation();
    let eye = at + frame * Vec3::new(0.22, 0.08, -0.78);
    *t = Transform::from_translation(eye).looking_at(at + Vec3::Y * 0.02, Vec3::Y);
}

/// Whether an avatar whose head is at `head` (turned by its desk's rotation `frame`) can look
/// at `point` within its range of motion.
fn reachable(head: &GlobalTransform, frame: Quat, point: Vec3) -> bool {
    gaze_angles_towards(head.translation(), frame, point).is_some_and(|(yaw, pitch)| {
        yaw.to_degrees().abs() <= YAW_LIMIT_DEG
            && (PITCH_RANGE_DEG.0..=PITCH_RANGE_DEG.1).contains(&pitch.to_degrees())
    })
}

fn walk_passer_by(time: Res<Time>, mut walkers: Query<(&mut PasserBy, &mut Transform)>) {
    for (mut w, mut t) in &mut walkers {
        let mut step = w.speed * time.delta_secs();
        while step > 0.0 {
            let target = w.route[(w.leg + 1) % w.route.len()];
            let to = target - t.translation;
            let d = to.length();
            if d <= step {
                t.translation = target;
                w.leg = (w.leg + 1) % w.route.len();
                step -= d;
            } else {
                t.translation += to / d * step;
                t.rotation = Quat::from_rotation_arc(
                    Vec3::NEG_Z,
                    (to / d).with_y(0.0).normalize_or(Vec3::NEG_Z),
                );
                step = 0.0;
            }
        }
    }
}

fn glance_at_passer_by(
    time: Res<Time>,
    walkers: Query<&PasserBy>,
    heads: Query<&GlobalTransform>,
    mut avatars: Query<(Entity, &mut Avatar, &GlobalTransform)>,
    mut requests: MessageWriter<LookAtRequest>,
) {
    let dt = time.delta_secs();
    for (entity, mut avatar, frame) in &mut avatars {
        avatar.glance_cooldown = (avatar.glance_cooldown - dt).max(0.0);
        if avatar.glance_cooldown > 0.0 {
            continue;
        }
        let Ok(head) = heads.get(avatar.head) else {
            continue;
        };
        for w in &walkers {
            let Ok(target) = heads.get(w.head) else {
                continue;
            };
            let p = target.translation();
            if head.translation().distance(p) < 2.3 && reachable(head, frame.rotation(), p) {
                requests.write(LookAtRequest {
                    entity,
                    target: GazeTarget::Entity(w.head),
                    hold_secs: 1.4,
                });
                avatar.glance_cooldown = 9.0;
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn click_to_glance(
    mut commands: Commands,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    avatars: Query<(Entity, &Avatar, &GlobalTransform)>,
    heads: Query<&GlobalTransform>,
    mut requests: MessageWriter<LookAtRequest>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if !buttons.just_pressed(MouseButton::Left) {
        return;
    }
    let (Ok(window), Ok((camera, cam_t))) = (windows.single(), cameras.single()) else {
        return;
    };
    let Some(ray) = window
        .cursor_position()
        .and_then(|c| camera.viewport_to_world(cam_t, c).ok())
    else {
        return;
    };
    // Desk-top height: a click on a desk or the floor around it.
    let Some(t) = ray.intersect_plane(Vec3::Y * 0.76, InfinitePlane3d::new(Vec3::Y)) else {
        return;
    };
    let p = ray.get_point(t);
    commands.spawn((
        GlanceMarker { secs_left: 2.0 },
        Mesh3d(meshes.add(Sphere::new(0.05).mesh().uv(16, 10))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(1.0, 0.3, 0.8),
            unlit: true,
            ..default()
        })),
        Transform::from_translation(p),
    ));
    for (entity, avatar, frame) in &avatars {
        if let Ok(head) = heads.get(avatar.head)
            && head.translation().distance(p) < 3.5
            && reachable(head, frame.rotation(), p)
        {
            requests.write(LookAtRequest {
                entity,
                target: GazeTarget::Point(p),
                hold_secs: 1.5,
            });
        }
    }
}

fn fade_markers(
    mut commands: Commands,
    time: Res<Time>,
    mut markers: Query<(Entity, &mut GlanceMarker)>,
) {
    for (e, mut m) in &mut markers {
        m.secs_left -= time.delta_secs();
        if m.secs_left <= 0.0 {
            commands.entity(e).despawn();
        }
    }
}

fn move_cart(time: Res<Time>, bay: Res<RobotBay>, mut carts: Query<(&Cart, &mut Transform)>) {
    for (cart, mut t) in &mut carts {
        let phase = (time.elapsed_secs() / cart.period_secs).fract();
        let s = 0.5 - 0.5 * (phase * std::f32::consts::TAU).cos();
        let y = cart.track.0 + (cart.track.1 - cart.track.0) * s as f64;
        let p = bay.moved_to(t.translation, [cart.track.2, y]);
        if t.translation != p {
            t.translation = p;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn robot_goals(
    time: Res<Time>,
    mut log: ResMut<RobotLog>,
    mut picker: ResMut<Picker>,
    robots: Query<(Entity, &RobotState, &RobotPlayback), With<TheRobot>>,
    roadmaps: Res<Assets<RoadmapAsset>>,
    mut requests: MessageWriter<PlanRequest>,
    mut started: MessageReader<PathStarted>,
    mut finished: MessageReader<PathFinished>,
    mut blocked: MessageReader<PathBlocked>,
    mut replanned: MessageReader<Replanned>,
    mut waiting: MessageReader<Waiting>,
) {
    let now = time.elapsed_secs();
    for m in started.read() {
        log.started += 1;
        log.push(now, format!("path to node {} started", m.goal));
    }
    for m in finished.read() {
        log.finished += 1;
        log.push(now, format!("arrived at node {}", m.goal));
        log.next_goal_in = Some(1.5);
    }
    for m in blocked.read() {
        // The reason's first clause (the rest is advice for the roadmap's author).
        let reason = m.reason.split(':').next().unwrap_or(&m.reason);
        log.push(now, format!("blocked: {reason}"));
        log.next_goal_in = Some(3.0);
    }
    for _ in replanned.read() {
        log.replans += 1;
        log.push(now, "an obstacle moved: replanned".into());
    }
    for _ in waiting.read() {
        log.waits += 1;
        log.push(now, "no free path now: waiting".into());
    }
    if let Some(t) = log.next_goal_in.as_mut() {
        *t -= time.delta_secs();
        if *t <= 0.0 {
            log.next_goal_in = None;
            log.want_goal = true;
        }
    }
    if !log.want_goal {
        return;
    }
    let Some((entity, state, roadmap)) = robots
        .single()
        .ok()
        .and_then(|(e, s, p)| Some((e, s, roadmaps.get(&p.roadmap)?.roadmap.clone())))
    else {
        return; // the roadmap is still loading: ask again next frame
    };
    log.want_goal = false;
    // A goal whose roadmap path moves the joints visibly but briefly (the farthest of a few
    // free nodes took over ten seconds of roadmap path, longer than the cart leaves a way
    // open).
    if let Some(goal) = picker.0.pick(state, &roadmap) {
        requests.write(PlanRequest {
            entity,
            goal: PlanGoal::Node(goal),
        });
    }
}

fn tally_gaze(time: Res<Time>, mut avatars: Query<(&IdleHeadState, &mut GazeTally)>) {
    let dt = time.delta_secs_f64();
    for (state, mut tally) in &mut avatars {
        let Some(s) = state.sample() else { continue };
        let c = s.category as usize;
        if tally.secs.len() <= c {
            tally.secs.resize(c + 1, 0.0);
        }
        tally.secs[c] += dt;
    }
}

fn update_panel(
    roadmaps: Res<Assets<RoadmapAsset>>,
    followed: Res<Followed>,
    avatars: Query<(
        &Avatar,
        &IdleHeadMotion,
        Option<&IdleHeadState>,
        &GazeTally,
        Option<(&ReachState, &ArmReach)>,
    )>,
    mut title: Query<&mut Text, (With<PanelTitle>, Without<PanelCategory>, Without<BarValue>)>,
    mut category: Query<&mut Text, (With<PanelCategory>, Without<PanelTitle>, Without<BarValue>)>,
    mut values: Query<(&mut Text, &BarValue), (Without<PanelTitle>, Without<PanelCategory>)>,
    mut bars: Query<(&mut Node, &Bar)>,
) {
    let Some((avatar, motion, state, tally, arm)) =
        avatars.iter().find(|a| a.0.index == followed.0)
    else {
        return;
    };
    let Some(asset) = roadmaps.get(&motion.roadmap) else {
        return;
    };
    let Some(model) = asset.idle.as_ref() else {
        return;
    };
    let p = motion.personality;
    if let Ok(mut t) = title.single_mut() {
        let s = format!(
            "avatar {} of {}  (seed {}; speed x{:.2}, dwell x{:.2}, amplitude x{:.1})",
            avatar.index + 1,
            avatars.iter().count(),
            motion.seed,
            p.speed_scale,
            p.dwell_scale,
            p.amplitude_scale
        );
        if t.0 != s {
            t.0 = s;
        }
    }
    let Some(sample) = state.and_then(|s| s.sample()) else {
        return;
    };
    let names = model.categories();
    if let Ok(mut t) = category.single_mut() {
        let what = names
            .get(sample.category as usize)
            .map_or("?", |s| s.as_str());
        let doing = match (sample.looking_at, sample.phase) {
            (true, _) => "glancing",
            (false, visual_roadmap::idle::Phase::Shifting) => "turning to",
            (false, visual_roadmap::idle::Phase::Dwelling) => "looking at",
        };
        let hand = match arm {
            Some((reach, arm)) => match (reach.phase(), arm.last) {
                (ReachPhase::Reaching, Some(o)) => format!("\nright hand: reaching for the {o}"),
                (ReachPhase::Holding, Some(o)) => format!("\nright hand: at the {o}"),
                (ReachPhase::Returning, _) => "\nright hand: back to the keyboard".to_string(),
                (ReachPhase::Planning, Some(o)) => format!("\nright hand: planning to the {o}"),
                _ if reach.error().is_some() => "\nright hand: cannot reach".to_string(),
                _ => "\nright hand: typing".to_string(),
            },
            None => String::new(),
        };
        t.0 = format!("{doing}: {what}   (node {}){hand}", sample.node);
    }
    let learned = model.target_shares();
    let total: f64 = tally.secs.iter().sum();
    let max = learned.iter().copied().fold(0.0, f64::max).max(1e-9);
    for (mut node, bar) in &mut bars {
        let share = if bar.observed {
            tally.secs.get(bar.category).copied().unwrap_or(0.0) / total.max(1e-9)
        } else {
            learned.get(bar.category).copied().unwrap_or(0.0)
        };
        node.width = Val::Px((share / max).min(1.0) as f32 * BAR_WIDTH_PX);
    }
    for (mut t, v) in &mut values {
        let s = format!("{:4.1} %", 100.0 * learned.get(v.0).copied().unwrap_or(0.0));
        if t.0 != s {
            t.0 = s;
        }
    }
}

/// Points the panel's flip-book at the followed avatar.
fn follow_in_panel(
    followed: Res<Followed>,
    avatars: Query<(Entity, &Avatar)>,
    mut books: Query<&mut FlipBook, With<PanelImage>>,
) {
    let Some((entity, _)) = avatars.iter().find(|(_, a)| a.index == followed.0) else {
        return;
    };
    for mut book in &mut books {
        if book.avatar != Some(entity) {
            book.avatar = Some(entity);
        }
    }
}

/// The plugin's current flip-book tile into the UI image (docs/flipbook.md).
fn show_flipbook(mut q: Query<(&FlipBookFrame, &mut ImageNode), Changed<FlipBookFrame>>) {
    for (frame, mut node) in &mut q {
        node.image = frame.image.clone();
        node.texture_atlas = Some(frame.texture_atlas());
    }
}

fn update_robot_text(
    log: Res<RobotLog>,
    robots: Query<&RobotState>,
    mut text: Query<&mut Text, With<RobotText>>,
) {
    let Ok(mut t) = text.single_mut() else { return };
    let state = match robots.iter().next() {
        Some(s) if s.travelling() => format!("travelling to node {}", s.goal()),
        Some(s) => format!("at node {}", s.node()),
        None => "loading its roadmap".into(),
    };
    let mut s = format!(
        "robot: {state}\n{} paths done, {} replans, {} waits",
        log.finished, log.replans, log.waits
    );
    for (time, line, n) in &log.lines {
        s.push_str(&format!("\n{time:6.1}s  {line}"));
        if *n > 1 {
            s.push_str(&format!(" (x{n})"));
        }
    }
    if t.0 != s {
        t.0 = s;
    }
}

fn place_follow_marker(
    followed: Res<Followed>,
    avatars: Query<&Avatar>,
    heads: Query<&GlobalTransform>,
    mut marker: Query<&mut Transform, With<FollowMarker>>,
) {
    let Some(a) = avatars.iter().find(|a| a.index == followed.0) else {
        return;
    };
    if let (Ok(head), Ok(mut m)) = (heads.get(a.head), marker.single_mut()) {
        m.translation = head.translation() + Vec3::Y * 0.3;
    }
}
