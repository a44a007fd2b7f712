//! `roadmap generate office`: the virtual office of the thesis's ch. 6 (an avatar at a
//! desk), rendered from the scene file `assets/office/scene.ron` into an image set with
//! first-person (`gaze`) and third-person (`head`) views, plus ground truth under `truth/`.
//! See `docs/office-world.md`.
//!
//! # Example
//! ```
//! use visual_roadmap_worlds::office::{
//!     Category, DEFAULT_SCENE_RON, HeadPose, OfficeRenderer, OfficeScene,
//! };
//! let scene = OfficeScene::from_ron(DEFAULT_SCENE_RON, "scene.ron").unwrap();
//! let renderer = OfficeRenderer::new(&scene);
//! // Straight ahead, a little down: the avatar looks at its screen.
//! let pose = HeadPose { yaw_deg: 0.0, pitch_deg: -5.0 };
//! assert_eq!(renderer.gaze_target(pose).category, Category::Screen);
//! let img = renderer.render_gaze(pose);
//! assert_eq!(img.dimensions(), (48, 48));
//! ```

pub mod generate;
pub mod raycast;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod sheet;

pub use generate::{OfficeConfig, OfficeError, OfficeTruth, generate_office, office_truth};
pub use render::{GazeTarget, HeadPose, OfficeRenderer};
pub use scene::{Category, OfficeScene, SceneError};

/// The bundled scene file, `assets/office/scene.ron`, as text.
pub const DEFAULT_SCENE_RON: &str = include_str!("../../../assets/office/scene.ron");
