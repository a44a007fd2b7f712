//! The body-schema world (thesis ch. 5, "Manifold Body Schema"): an agent seen from above
//! with a red elliptical body marked with a mouth and a nose, and one planar 3-joint arm
//! (shoulder -30..130, elbow 0..170, wrist -30..60 degrees) ending in a rigid U-shaped hand.
//! Two views per pose: `arm` (body, arm and hand) and `hand` (the hand alone); the age
//! (1, 2, 3) grows it (arm width x1.1, arm length x1.2, body x1.15 per step) on the same
//! joint samples. Truth: self-contact, obstacle contact in the `window` and `box` scenes,
//! the hand's position and a 1-degree edge check.
//!
//! See `docs/body-schema.md`.
//!
//! # Example
//! ```
//! use visual_roadmap_worlds::body::{BodyConfig, BodySet, Palette, generate_body};
//! let dir = tempfile::tempdir().unwrap();
//! let out = dir.path().join("body");
//! let cfg = BodyConfig {
//!     count: 12, age: 1, size: 64, seed: 3, palette: Palette::Standard, noise: 0.0,
//!     out: out.clone(), overwrite: false,
//! };
//! let report = generate_body(&cfg).unwrap();
//! assert_eq!(report.count, 12);
//! let set = BodySet::open(&out).unwrap();
//! let q = set.pose("00000.png").unwrap().to_vec();
//! let _ = set.truth().self_contact(&q);
//! ```

pub mod eval;
pub mod experiment;
pub mod generate;
pub mod render;
pub mod sheet;
pub mod truth;
pub mod world;

pub use generate::{BodyConfig, BodyReport, generate_body, sample_pose};
pub use render::{BodyRenderer, BodyView};
pub use truth::{BodySet, BodyTruth, Mark};
pub use world::{BodyWorld, Palette};

use std::path::PathBuf;

/// Errors of the body-schema world.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BodyError {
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
    /// `body.ron` could not be parsed or is inconsistent.
    #[error("cannot use {}: {msg}; to fix this, regenerate the set with `roadmap generate body`", path.display())]
    BadWorld {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A malformed line in `poses.csv`.
    #[error("{}:{line}: {msg}", path.display())]
    BadLine {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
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
