//! What the examples share: where the bundled assets are, the `--screenshot <file.png>
//! --frames N` mode that renders a fixed number of frames, saves the window and exits (for
//! machines with no screen, see `scripts/screenshot-examples.sh`), the office built from
//! `assets/office/scene.ron` with its seated avatars (rigged humanoids generated in code,
//! `character`), and the robot arm built from `assets/robots/arm3/world.ron`.
//!
//! The examples themselves are in `examples/` (`virtual_office/`, `idle_head.rs`,
//! `robot_playback.rs`); this library keeps them short.

pub mod character;
pub mod harness;
pub mod office;
pub mod robot;

pub use harness::{RunOptions, assets_root, example_app};
