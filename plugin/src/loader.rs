//! The baked-roadmap asset and its loader (`*.roadmap.ron`).

use std::path::PathBuf;
use std::sync::Arc;

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use visual_roadmap::idle::{BehaviourConfig, IdleError, IdleModel};
use visual_roadmap::roadmap::{Roadmap, RoadmapFileError};

/// A baked roadmap loaded through the `AssetServer`, with its shared idle model.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct RoadmapAsset {
    /// The validated roadmap (graph, poses, names, semantics, masks).
    pub roadmap: Arc<Roadmap>,
    /// The idle-motion model, built when the roadmap has semantics (`None` otherwise); shared
    /// by every avatar on this roadmap (cloning it is cheap).
    pub idle: Option<IdleModel>,
}

impl RoadmapAsset {
    /// Wraps a roadmap, building the idle model with `behaviour` when it has semantics.
    ///
    /// # Complexity
    /// That of [`IdleModel::new`] when the roadmap has semantics, else O(1).
    pub fn new(roadmap: Roadmap, behaviour: &BehaviourConfig) -> Result<RoadmapAsset, IdleError> {
        let idle = match roadmap.semantics() {
            Some(labels) => Some(IdleModel::new(
                roadmap.graph(),
                roadmap.pose_params(),
                roadmap.poses(),
                labels,
                behaviour,
            )?),
            None => None,
        };
        Ok(RoadmapAsset {
            roadmap: Arc::new(roadmap),
            idle,
        })
    }
}

/// Per-asset load settings (a `.meta` file or `AssetServer::load_with_settings`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RoadmapLoaderSettings {
    /// The behaviour of this roadmap's idle model; `None` (the default) takes the plugin's
    /// (`RoadmapAssetPlugin::with_behaviour`, `VisualRoadmapPlugin::with_behaviour`).
    pub behaviour: Option<BehaviourConfig>,
}

/// Loads `*.roadmap.ron` files written by `roadmap bake` into [`RoadmapAsset`]s.
#[derive(Debug, Clone, Default, TypePath)]
pub struct RoadmapLoader {
    /// The behaviour config used when the load settings give none.
    pub behaviour: BehaviourConfig,
}

/// Why a roadmap asset did not load.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RoadmapLoaderError {
    /// The bytes could not be read.
    #[error("{path}: could not read the roadmap: {source}")]
    Io {
        /// The asset path.
        path: PathBuf,
        /// The reader's error.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text.
    #[error(
        "{path}: not UTF-8 text at byte {valid_up_to}: this is not a baked roadmap; re-bake it with `roadmap bake`"
    )]
    NotText {
        /// The asset path.
        path: PathBuf,
        /// Bytes before the first invalid one.
        valid_up_to: usize,
    },
    /// The core rejected the file (checksum, syntax, unknown fields, format tag, version,
    /// consistency).
    #[error(transparent)]
    Roadmap(#[from] RoadmapFileError),
    /// The roadmap has semantics but its idle model could not be built.
    #[error("{path}: cannot build the idle-motion model: {source}")]
    Idle {
        /// The asset path.
        path: PathBuf,
        /// The core's error.
        source: IdleError,
    },
}

impl AssetLoader for RoadmapLoader {
    type Asset = RoadmapAsset;
    type Settings = RoadmapLoaderSettings;
    type Error = RoadmapLoaderError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &RoadmapLoaderSettings,
        load_context: &mut LoadContext<'_>,
    ) -> Result<RoadmapAsset, RoadmapLoaderError> {
        let path = load_context.path().path().to_path_buf();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|source| RoadmapLoaderError::Io {
                path: path.clone(),
                source,
            })?;
        if let Err(e) = std::str::from_utf8(&bytes) {
            return Err(RoadmapLoaderError::NotText {
                path,
                valid_up_to: e.valid_up_to(),
            });
        }
        // The core checks the checksum line against the bytes, then the RON and the
        // contents, as `Roadmap::load` does for the CLI.
        let roadmap = Roadmap::from_bytes(&bytes, &path)?;
        let behaviour = settings.behaviour.as_ref().unwrap_or(&self.behaviour);
        RoadmapAsset::new(roadmap, behaviour)
            .map_err(|source| RoadmapLoaderError::Idle { path, source })
    }

    fn extensions(&self) -> &[&str] {
        &["roadmap.ron"]
    }
}
