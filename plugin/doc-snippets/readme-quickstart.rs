use bevy::prelude::*;
use bevy_visual_roadmap::prelude::*;

fn main() -> AppExit {
    App::new()
        .add_plugins((DefaultPlugins, VisualRoadmapPlugin::default()))
        .add_systems(Startup, setup)
        .run()
}

fn setup(mut commands: Commands, assets: Res<AssetServer>) {
    // A baked roadmap (assets/office/office.roadmap.ron, or your own: see below). Or the
    // image set itself, baked when it loads: assets.load("office/office.imageset.ron").
    let roadmap = assets.load("office/office.roadmap.ron");
    // A head that looks along -Z at rest; seed 7 gives it its own endless motion.
    commands
        .spawn((Transform::from_xyz(0.0, 1.2, 0.0), IdleHeadMotion::new(roadmap, 7)))
        .observe(|ev: On<GazeShifted>| info!("looking at the {} now", ev.to_name));
}
