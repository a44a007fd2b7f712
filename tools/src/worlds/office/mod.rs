//! `roadmap generate office`: the virtual office of the thesis's ch. 6 (an avatar at a
//! desk), rendered from the scene file `assets/office/scene.ron` into an image set with
//! first-person (`gaze`) and third-person (`head`) views, plus ground truth under `truth/`.

pub mod cli;
pub mod generate;
pub mod raycast;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod sheet;

pub use cli::{GenerateOfficeArgs, run};
pub use generate::{OfficeConfig, OfficeError, OfficeTruth, generate_office, office_truth};
pub use render::{GazeTarget, HeadPose, OfficeRenderer};
pub use scene::{Category, OfficeScene, SceneError};

/// The bundled scene file, `assets/office/scene.ron`, as text.
pub const DEFAULT_SCENE_RON: &str = include_str!("../../../../assets/office/scene.ron");
