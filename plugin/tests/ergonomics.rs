//! The plugin as a game uses it: the prelude, builders, required components, reflected
//! state, queued look-ats and the ready event, observers, and a tracking look-at against a
//! moving target (oracle: the geometric angle between the head's forward and the target).

use std::path::Path;
use std::time::Duration;

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_visual_roadmap::prelude::*;

mod common;

const FRAME: Duration = Duration::from_micros(16_667);

fn app(dir: &Path) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin {
            file_path: dir.to_string_lossy().into_owned(),
            ..default()
        },
        bevy::transform::TransformPlugin,
        VisualRoadmapPlugin::default(),
    ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(FRAME));
    app.finish();
    app.cleanup();
    app
}

/// A 1.5-degree yaw/pitch grid (yaw -60..60, pitch -30..30), office-like labels.
fn fine_grid(dir: &Path) -> Handle<RoadmapAsset> {
    common::yaw_pitch_grid(81, 41, 1.5, 0.0, true)
        .save(dir.join("grid.roadmap.ron"))
        .unwrap();
    Handle::default()
}

fn wait_loaded(app: &mut App, handle: &Handle<RoadmapAsset>) {
    for _ in 0..5000 {
        app.update();
        match app.world().resource::<AssetServer>().load_state(handle) {
            LoadState::Loaded => return,
            LoadState::Failed(e) => panic!("{e}"),
            _ => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    panic!("not loaded");
}

#[derive(Resource, Default)]
struct Seen {
    ready: Vec<Entity>,
    shifts: Vec<GazeShifted>,
    started: Vec<LookAtStarted>,
}

#[test]
fn builders_required_components_and_reflected_state() {
    let dir = tempfile::tempdir().unwrap();
    fine_grid(dir.path());
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.roadmap.ron");
    let head = app.world_mut().spawn_empty().id();
    let rest = Quat::from_rotation_y(0.2);
    let motion = IdleHeadMotion::new(handle.clone(), 4)
        .with_head(head)
        .with_rest(rest)
        .with_yaw(GazeAxis::new("yaw_deg").with_sign(-1.0));
    assert_eq!(motion.head, Some(head));
    assert_eq!(motion.rest, rest);
    assert_eq!(motion.yaw.sign, -1.0);
    let avatar = app.world_mut().spawn(motion).id();
    // `#[require(Transform)]`: the avatar got a Transform (and with it a GlobalTransform).
    assert!(app.world().get::<Transform>(avatar).is_some());
    assert!(app.world().get::<GlobalTransform>(avatar).is_some());
    app.world_mut()
        .entity_mut(head)
        .insert(Transform::default());
    wait_loaded(&mut app, &handle);
    for _ in 0..200 {
        app.update();
    }
    let world = app.world();
    let state = world.get::<IdleHeadState>(avatar).unwrap();
    let model = common::idle_model(world, &handle);
    let sample = *state.sample().unwrap();
    assert_eq!(state.node(), sample.node);
    assert_eq!(
        state.category_name(),
        model.categories()[sample.category as usize]
    );
    let pose = sample.pose.unwrap();
    let (yaw, pitch) = state.angles_deg();
    assert!((yaw as f64 + pose.as_slice()[0]).abs() < 1e-3, "sign -1");
    assert!((pitch as f64 - pose.as_slice()[1]).abs() < 1e-3);
    // The same values through reflection, as an inspector reads them.
    let registry = world.resource::<AppTypeRegistry>().read();
    let reflect_component = registry
        .get_type_data::<ReflectComponent>(std::any::TypeId::of::<IdleHeadState>())
        .expect("IdleHeadState is registered with ReflectComponent");
    let reflected = reflect_component
        .reflect(world.entity(avatar))
        .unwrap()
        .reflect_ref();
    let bevy::reflect::ReflectRef::Struct(fields) = reflected else {
        panic!("a struct");
    };
    let field = |name: &str| fields.field(name).unwrap_or_else(|| panic!("field {name}"));
    assert_eq!(
        field("category_name").try_downcast_ref::<String>().unwrap(),
        state.category_name()
    );
    assert_eq!(
        *field("node").try_downcast_ref::<u32>().unwrap(),
        state.node()
    );
    assert_eq!(*field("yaw_deg").try_downcast_ref::<f32>().unwrap(), yaw);
    assert_eq!(
        *field("pitch_deg").try_downcast_ref::<f32>().unwrap(),
        pitch
    );
    assert!(!*field("clamped").try_downcast_ref::<bool>().unwrap());
    assert!(
        fields.field("cursor").is_none(),
        "the core cursor is not reflected"
    );
    // The head (another entity) got the rotation, the avatar kept its own.
    assert_eq!(
        world.get::<Transform>(head).unwrap().rotation,
        state.rotation(world.get::<IdleHeadMotion>(avatar).unwrap())
    );
}

#[test]
fn a_look_at_before_the_roadmap_loads_is_queued_and_ready_fires() {
    let dir = tempfile::tempdir().unwrap();
    fine_grid(dir.path());
    let mut app = app(dir.path());
    app.init_resource::<Seen>();
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.roadmap.ron");
    let avatar = app
        .world_mut()
        .spawn(IdleHeadMotion::new(handle.clone(), 8))
        .observe(|ev: On<AvatarReady>, mut seen: ResMut<Seen>| seen.ready.push(ev.entity))
        .observe(|ev: On<GazeShifted>, mut seen: ResMut<Seen>| seen.shifts.push(ev.clone()))
        .observe(|ev: On<LookAtStarted>, mut seen: ResMut<Seen>| seen.started.push(*ev))
        .id();
    // Sent before the first frame: the asset is not loaded yet.
    assert!(
        app.world()
            .resource::<Assets<RoadmapAsset>>()
            .get(&handle)
            .is_none()
    );
    app.world_mut().write_message(LookAtRequest {
        entity: avatar,
        target: GazeTarget::Pose(vec![-40.5, 19.5]),
        hold_secs: 30.0,
    });
    let mut ready_messages = 0;
    let mut shift_messages = Vec::new();
    for _ in 0..3000 {
        app.update();
        ready_messages += app
            .world()
            .resource::<Messages<AvatarReady>>()
            .iter_current_update_messages()
            .filter(|m| m.entity == avatar)
            .count();
        shift_messages.extend(
            app.world()
                .resource::<Messages<GazeShifted>>()
                .iter_current_update_messages()
                .cloned(),
        );
        if ready_messages > 0 && app.world().resource::<Seen>().started.len() == 1 {
            break;
        }
    }
    assert_eq!(ready_messages, 1);
    let seen = app.world().resource::<Seen>();
    assert_eq!(
        seen.ready,
        vec![avatar],
        "the observer saw AvatarReady once"
    );
    assert_eq!(seen.started.len(), 1, "the queued request was applied");
    assert!(!seen.started[0].clamped);
    for _ in 0..120 {
        app.update();
    }
    let state = app.world().get::<IdleHeadState>(avatar).unwrap();
    let v = state.sample().unwrap().pose.unwrap().as_slice().to_vec();
    assert!(state.looking_at());
    assert!(
        (v[0] + 40.5).abs() <= 1.5 + 1e-9 && (v[1] - 19.5).abs() <= 1.5 + 1e-9,
        "holding near the requested pose: {v:?}"
    );
    // Idle a while: observers see exactly the messages, with the categories' names.
    app.world_mut().remove_resource::<Seen>();
    app.init_resource::<Seen>();
    shift_messages.clear();
    app.world_mut().write_message(LookAtRequest {
        entity: avatar,
        target: GazeTarget::Node(0),
        hold_secs: 0.0,
    });
    for _ in 0..1200 {
        app.update();
        shift_messages.extend(
            app.world()
                .resource::<Messages<GazeShifted>>()
                .iter_current_update_messages()
                .cloned(),
        );
    }
    let seen = app.world().resource::<Seen>();
    assert!(shift_messages.len() >= 2, "{shift_messages:?}");
    assert_eq!(seen.shifts, shift_messages);
    let names = ["screen", "keyboard", "mouse", "wall", "space"];
    for m in &shift_messages {
        assert_eq!(m.from_name, names[m.from as usize]);
        assert_eq!(m.to_name, names[m.to as usize]);
    }
}

#[test]
fn a_tracking_look_at_follows_a_moving_target_within_3_degrees() {
    let dir = tempfile::tempdir().unwrap();
    fine_grid(dir.path());
    let mut app = app(dir.path());
    let handle: Handle<RoadmapAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("grid.roadmap.ron");
    wait_loaded(&mut app, &handle);
    let target = app.world_mut().spawn(Transform::default()).id();
    let avatar = app
        .world_mut()
        .spawn((
            Transform::from_xyz(0.0, 1.6, 0.0),
            IdleHeadMotion::new(handle.clone(), 21),
            LookAtTarget(target),
        ))
        .id();
    // The target circles the avatar 3 m away at 36 degrees a second, 8 degrees up, swinging
    // between yaw -45 and 45 degrees.
    let place = |t: f64| {
        let leg = 90.0 / 36.0;
        let ph = (t / leg).rem_euclid(2.0);
        let yaw = if ph < 1.0 {
            -45.0 + 90.0 * ph
        } else {
            45.0 - 90.0 * (ph - 1.0)
        };
        let (y, p) = ((yaw as f32).to_radians(), 8f32.to_radians());
        Vec3::new(0.0, 1.6, 0.0) + 3.0 * Vec3::new(-y.sin() * p.cos(), p.sin(), -y.cos() * p.cos())
    };
    let mut errors = Vec::new();
    let mut started = 0;
    let mut t = 0.0;
    for frame in 0..900 {
        app.world_mut()
            .get_mut::<Transform>(target)
            .unwrap()
            .translation = place(t);
        app.update();
        t += FRAME.as_secs_f64();
        started += app
            .world()
            .resource::<Messages<LookAtStarted>>()
            .iter_current_update_messages()
            .count();
        if frame >= 60 {
            let g = app.world().get::<GlobalTransform>(avatar).unwrap();
            let forward = g.rotation() * Vec3::NEG_Z;
            let to_target = (place(t - FRAME.as_secs_f64()) - g.translation()).normalize();
            errors.push(forward.angle_between(to_target).to_degrees());
        }
    }
    errors.sort_by(f32::total_cmp);
    let median = errors[errors.len() / 2];
    let p90 = errors[errors.len() * 9 / 10];
    eprintln!("tracking error at 36 deg/s: median {median:.2} deg, 90th percentile {p90:.2} deg");
    assert!(median < 3.0, "median error {median} degrees");
    assert_eq!(started, 1, "one LookAtStarted for the whole tracking");
    assert!(
        app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .looking_at()
    );
    // Removing the component resumes idling.
    app.world_mut().entity_mut(avatar).remove::<LookAtTarget>();
    for _ in 0..240 {
        app.update();
    }
    assert!(
        !app.world()
            .get::<IdleHeadState>(avatar)
            .unwrap()
            .looking_at()
    );
}
