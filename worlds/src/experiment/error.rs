//! The experiment's errors: one variant per cause, the cause's own error kept as source.

use std::path::PathBuf;

use thiserror::Error;
use visual_roadmap::bake::BakeError;
use visual_roadmap::collision::CollisionError;
use visual_roadmap::features::{LinksError, PointsError};
use visual_roadmap::graph::GraphError;
use visual_roadmap::imageset::ImageSetError;
use visual_roadmap::knn::KnnError;
use visual_roadmap::local_planner::LocalPlannerError;
use visual_roadmap::repr::ProjectionError;

use crate::robots::RobotError;

/// Errors of the local-planner experiment.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// Reading the image set failed.
    #[error(transparent)]
    ImageSet(#[from] ImageSetError),
    /// Backgrounds or node masks could not be made from the set.
    #[error(transparent)]
    Masks(#[from] BakeError),
    /// `links.ron` is missing or bad.
    #[error(transparent)]
    Links(#[from] LinksError),
    /// `points/<view>.csv` is missing or bad.
    #[error(transparent)]
    Points(#[from] PointsError),
    /// Masks do not fit together.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// k-NN search failed.
    #[error(transparent)]
    Knn(#[from] KnnError),
    /// Random projection failed.
    #[error(transparent)]
    Projection(#[from] ProjectionError),
    /// A planner could not be built.
    #[error(transparent)]
    Planner(#[from] LocalPlannerError),
    /// The roadmap graph of a metric could not be built.
    #[error("graph")]
    Graph(#[from] GraphError),
    /// The ground truth (world.ron, poses) could not be read.
    #[error("ground truth")]
    Truth(#[from] RobotError),
    /// A metric needs data the set lacks.
    #[error("metric {metric} needs {what}, which the set lacks")]
    MissingData {
        /// The metric's label.
        metric: String,
        /// What it needs.
        what: &'static str,
    },
    /// A metric that is not a column of the thesis's table.
    #[error("metric {0} is not a column of the thesis's table (img, rp[:D], theta, itp, sth)")]
    NotAColumn(String),
    /// A view has no obstacle scene and no scene was named.
    #[error(
        "view {view:?} has no obstacle_scene/ image; give --scene <name> or add obstacle_scene/<view>.png"
    )]
    NoObstacleScene {
        /// The view.
        view: String,
    },
    /// A named scene's image could not be read.
    #[error("scene {scene:?}: cannot read {}: {cause}; name a folder under {}", path.display(), scenes.display())]
    SceneImage {
        /// The scene name.
        scene: String,
        /// The file.
        path: PathBuf,
        /// The set's `scenes/` folder.
        scenes: PathBuf,
        /// The decoder's error (in the message).
        cause: image::ImageError,
    },
    /// No set size was given.
    #[error("no set size given (e.g. --sizes 1000,2000,5000)")]
    NoSizes,
    /// A set size larger than the set.
    #[error(
        "size {size} is larger than the set ({images} images); generate more images or lower --sizes"
    )]
    SizeAboveSet {
        /// The size asked for.
        size: usize,
        /// Images in the set.
        images: usize,
    },
    /// `--sizes` asks for more images than the set has.
    #[error(
        "--sizes asks for {size} images but the set has {images}; generate more or lower --sizes"
    )]
    SizesAboveSet {
        /// The largest size asked for.
        size: usize,
        /// Images in the set.
        images: usize,
    },
    /// A set size not above k.
    #[error("every size must exceed k = {k}")]
    SizeNotAboveK {
        /// Neighbours per node.
        k: usize,
    },
    /// k = 0.
    #[error("-k must be at least 1 (the thesis uses 10)")]
    ZeroK,
    /// A negative or non-finite segment radius.
    #[error("--segment-radius {0} must be a finite number of pixels >= 0")]
    BadSegmentRadius(f32),
    /// Zero projection dimensions.
    #[error("--rp-dims must be at least 1 (thesis: 2000)")]
    ZeroRpDims,
    /// Writing the output failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}
