//! Synthetic robot worlds with known ground truth (thesis ch. 4): a circular mobile robot,
//! planar 2- and 3-link arms, a SCARA-like arm and a 3-DOF spatial arm seen by two cameras,
//! written as image sets with exact masks, tracked points, named obstacle scenes and a
//! `truth/` folder (collisions per scene, gold-standard edge and path checkers).
//!
//! See `docs/worlds.md` for the worlds, the files written and measured figures.
//!
//! # Example
//! ```
//! use visual_roadmap_worlds::robots::{CheckMode, GenerateConfig, RobotKind, TruthSet, generate};
//! let dir = tempfile::tempdir().unwrap();
//! let out = dir.path().join("arm2");
//! let cfg = GenerateConfig {
//!     kind: RobotKind::Arm2, count: 20, size: 32, seed: 7, out: out.clone(), overwrite: false,
//! };
//! let report = generate(&cfg).unwrap();
//! assert_eq!(report.count, 20);
//! // Ground truth: the gold-standard checker between two images, in the `narrow` scene.
//! let set = TruthSet::open(&out).unwrap();
//! let scene = set.scene(Some("narrow")).unwrap();
//! let v = set.edge_check_names("00000.png", "00001.png", scene, CheckMode::Geometric).unwrap();
//! assert!(v.poses_tested >= 1);
//! ```

pub mod generate;
pub mod geom2;
pub mod geom3;
pub mod render;
pub mod sheet;
pub mod truth;
pub mod world;

pub use generate::{GenerateConfig, GenerateReport, generate};
pub use render::Renderer;
pub use truth::{CheckMode, EdgeVerdict, PathVerdict, TruthSet};
pub use world::{RobotKind, World};

use std::path::PathBuf;

/// Errors of the robot worlds.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A generation parameter out of range.
    #[error("invalid {what} {value}: {hint}")]
    BadParam {
        /// The parameter.
        what: &'static str,
        /// Its value.
        value: String,
        /// How to fix it.
        hint: &'static str,
    },
    /// Writing the set failed.
    #[error(transparent)]
    Write(#[from] visual_roadmap::imageset::writer::WriteError),
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// `world.ron` could not be parsed.
    #[error("cannot parse {}: {msg}; to fix this, regenerate the set with `roadmap generate robot`", path.display())]
    BadWorld {
        /// The file.
        path: PathBuf,
        /// Parser message.
        msg: String,
    },
    /// A malformed line in `poses.csv` or a path file.
    #[error("{}:{line}: {msg}", path.display())]
    BadLine {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and how to fix it.
        msg: String,
    },
    /// An image name not in the set.
    #[error("image `{name}` is not in {} (names look like `00042.png`)", set.display())]
    UnknownImage {
        /// The set folder.
        set: PathBuf,
        /// The name asked for.
        name: String,
    },
    /// A scene name not in the world.
    #[error("scene `{name}` is not in this world; available: {available:?}")]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// The world's scenes.
        available: Vec<String>,
    },
}
