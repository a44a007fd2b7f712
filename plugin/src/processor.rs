//! Shipping builds (feature `asset_processor`): Bevy's asset processor turns every
//! `*.imageset.ron` into the baked roadmap once, at build time, so a game in
//! `AssetMode::Processed` loads the baked file and never bakes at start-up.
//!
//! The processor runs [`ImageSetProcessor`] (the [`ImageSetLoader`] bakes, the identity
//! transformer keeps the asset, the [`RoadmapSaver`] writes the roadmap's RON exactly as
//! `roadmap bake` writes it); the processed file keeps the manifest's path
//! (`imported_assets/Default/office/office.imageset.ron`, holding roadmap RON) and its `.meta`
//! names the [`RoadmapLoader`], which loads it in the shipped game.

use std::path::PathBuf;

use bevy::asset::io::Writer;
use bevy::asset::processor::LoadTransformAndSave;
use bevy::asset::saver::{AssetSaver, SavedAsset};
use bevy::asset::transformer::IdentityAssetTransformer;
use bevy::asset::{AssetPath, AsyncWriteExt};
use bevy::prelude::*;
use thiserror::Error;
use visual_roadmap::roadmap::RoadmapFileError;

#[cfg(doc)]
use crate::ImageSetLoader;
use crate::loader::{RoadmapAsset, RoadmapLoader, RoadmapLoaderSettings};

/// The processor registered for `imageset.ron` (the default processor of that extension):
/// bake with the [`ImageSetLoader`](crate::ImageSetLoader), keep the asset, save it with the
/// [`RoadmapSaver`].
pub type ImageSetProcessor = LoadTransformAndSave<
    crate::ImageSetLoader,
    IdentityAssetTransformer<RoadmapAsset>,
    RoadmapSaver,
>;

/// Writes a [`RoadmapAsset`]'s roadmap as the baked-roadmap RON `roadmap bake` writes
/// (`Roadmap::to_ron_string`: checksum line, format tag, version, contents), byte for byte.
/// The processed file is then loaded by the [`RoadmapLoader`] with the saver's settings as its
/// load settings (`saver_settings.behaviour` in the manifest's `.meta` is the shipped idle
/// model's behaviour; `None` takes the plugin's).
#[derive(Debug, Clone, Copy, Default, TypePath)]
pub struct RoadmapSaver;

/// Why a roadmap could not be saved by the processor.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RoadmapSaverError {
    /// The roadmap could not be written as RON (a bug: the core rejected its own roadmap).
    #[error(transparent)]
    Roadmap(#[from] RoadmapFileError),
    /// The processed file could not be written.
    #[error("{path}: could not write the processed roadmap: {source}")]
    Io {
        /// The asset path being processed.
        path: PathBuf,
        /// The writer's error.
        source: std::io::Error,
    },
}

impl AssetSaver for RoadmapSaver {
    type Asset = RoadmapAsset;
    type Settings = RoadmapLoaderSettings;
    type OutputLoader = RoadmapLoader;
    type Error = RoadmapSaverError;

    async fn save(
        &self,
        writer: &mut Writer,
        asset: SavedAsset<'_, '_, RoadmapAsset>,
        settings: &RoadmapLoaderSettings,
        asset_path: AssetPath<'_>,
    ) -> Result<RoadmapLoaderSettings, RoadmapSaverError> {
        let text = asset.roadmap.to_ron_string()?;
        let io = |source| RoadmapSaverError::Io {
            path: asset_path.path().to_path_buf(),
            source,
        };
        writer.write_all(text.as_bytes()).await.map_err(io)?;
        writer.flush().await.map_err(io)?;
        Ok(settings.clone())
    }
}

/// Registers the [`ImageSetProcessor`] and makes it the default processor of
/// `imageset.ron` (no-ops unless the app runs Bevy's asset processor).
pub(crate) fn register(app: &mut App) {
    app.register_asset_processor::<ImageSetProcessor>(RoadmapSaver.into())
        .set_default_asset_processor::<ImageSetProcessor>("imageset.ron");
}
