//! Flip-book playback: an avatar's current roadmap node shown as its image, a tile of a
//! texture atlas written by `roadmap atlas` (one image, one GPU texture per view).
//!
//! `roadmap atlas <file>.roadmap.ron --view gaze -o <name>.png` writes `<name>.png` and the
//! layout `<name>.atlas.ron`; loading the layout through the `AssetServer` gives a
//! [`FlipBookAtlas`] (the PNG loads as its dependency). A [`FlipBook`] on an avatar (or
//! pointing at one) gets a [`FlipBookFrame`] that follows the avatar's current node.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext};
use bevy::image::{TextureAtlas, TextureAtlasLayout, TextureAtlasPlugin};
use bevy::prelude::*;
use thiserror::Error;
use visual_roadmap::NodeId;
use visual_roadmap::atlas::{ATLAS_EXTENSION, AtlasLayout};

use crate::VisualRoadmapSystems;
use crate::avatar::{IdleHeadMotion, IdleHeadState};
use crate::loader::RoadmapAsset;

pub use visual_roadmap::atlas::{ATLAS_FORMAT_TAG, ATLAS_FORMAT_VERSION};

/// A texture atlas of one view of an image set, loaded from `<name>.atlas.ron`.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct FlipBookAtlas {
    /// The atlas image (`<name>.png`, loaded as a dependency of the layout file).
    pub image: Handle<Image>,
    /// The tiles as a Bevy layout (the labeled sub-asset `<name>.atlas.ron#layout`), for
    /// `ImageNode::texture_atlas` / `Sprite::texture_atlas`.
    pub layout: Handle<TextureAtlasLayout>,
    /// The image-set view the tiles come from.
    pub view: String,
    /// Tile size in pixels.
    pub tile_size: UVec2,
    /// Atlas size in pixels.
    pub size: UVec2,
    /// Tile i shows the image named `names[i]`.
    pub names: Arc<[String]>,
    /// Tile i's pixel rectangle in the atlas (padding excluded).
    pub rects: Arc<[URect]>,
}

/// Loads `*.atlas.ron` layout files written by `roadmap atlas` into [`FlipBookAtlas`]es.
#[derive(Debug, Clone, Default, TypePath)]
pub struct FlipBookAtlasLoader;

/// Why an atlas layout did not load.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FlipBookAtlasLoaderError {
    /// The bytes could not be read.
    #[error("{path}: could not read the atlas layout: {source}")]
    Io {
        /// The asset path.
        path: PathBuf,
        /// The reader's error.
        source: std::io::Error,
    },
    /// Not RON of the layout's shape.
    #[error("{path}: not an atlas layout ({message}); rewrite it with `roadmap atlas`")]
    Syntax {
        /// The asset path.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// Wrong format tag or version.
    #[error(
        "{path}: format `{format}` version {version}, expected `{ATLAS_FORMAT_TAG}` version {ATLAS_FORMAT_VERSION}; rewrite it with this build's `roadmap atlas`"
    )]
    Format {
        /// The asset path.
        path: PathBuf,
        /// The file's tag.
        format: String,
        /// The file's version.
        version: u32,
    },
    /// The numbers do not describe a grid holding every tile.
    #[error("{path}: {problem}; rewrite it with `roadmap atlas`")]
    Invalid {
        /// The asset path.
        path: PathBuf,
        /// What is inconsistent.
        problem: String,
    },
}

impl AssetLoader for FlipBookAtlasLoader {
    type Asset = FlipBookAtlas;
    type Settings = ();
    type Error = FlipBookAtlasLoaderError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<FlipBookAtlas, FlipBookAtlasLoaderError> {
        let path = load_context.path().path().to_path_buf();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|source| FlipBookAtlasLoaderError::Io {
                path: path.clone(),
                source,
            })?;
        let file = parse_layout(&bytes, &path)?;
        let (rects, size) =
            grid_rects(&file).map_err(|problem| FlipBookAtlasLoaderError::Invalid {
                path: path.clone(),
                problem,
            })?;
        let image_path = load_context
            .path()
            .resolve_embed_str(&file.image)
            .map_err(|e| FlipBookAtlasLoaderError::Invalid {
                path: path.clone(),
                problem: format!("bad image path `{}`: {e}", file.image),
            })?;
        let image = load_context.load(image_path);
        let layout = load_context.add_labeled_asset(
            "layout",
            TextureAtlasLayout {
                size,
                textures: rects.clone(),
            },
        );
        Ok(FlipBookAtlas {
            image,
            layout,
            view: file.view,
            tile_size: UVec2::new(file.tile_width, file.tile_height),
            size,
            names: file.names.into(),
            rects: rects.into(),
        })
    }

    fn extensions(&self) -> &[&str] {
        &[ATLAS_EXTENSION]
    }
}

fn parse_layout(
    bytes: &[u8],
    path: &std::path::Path,
) -> Result<AtlasLayout, FlipBookAtlasLoaderError> {
    let syntax = |message: String| FlipBookAtlasLoaderError::Syntax {
        path: path.to_path_buf(),
        message,
    };
    let text = std::str::from_utf8(bytes)
        .map_err(|e| syntax(format!("not UTF-8 text at byte {}", e.valid_up_to())))?;
    let file: AtlasLayout = ron::from_str(text).map_err(|e| syntax(e.to_string()))?;
    if file.format != ATLAS_FORMAT_TAG || file.version != ATLAS_FORMAT_VERSION {
        return Err(FlipBookAtlasLoaderError::Format {
            path: path.to_path_buf(),
            format: file.format,
            version: file.version,
        });
    }
    Ok(file)
}

/// The tile rectangles and atlas size of a layout, or what is wrong with it.
fn grid_rects(f: &AtlasLayout) -> Result<(Vec<URect>, UVec2), String> {
    if f.tile_width == 0 || f.tile_height == 0 || f.columns == 0 || f.rows == 0 {
        return Err("tile size, columns and rows must be at least 1".into());
    }
    if f.names.is_empty() {
        return Err("the atlas has no tiles (`names` is empty)".into());
    }
    let (pw, ph) = (
        f.tile_width as u64 + 2 * f.padding as u64,
        f.tile_height as u64 + 2 * f.padding as u64,
    );
    let (w, h) = (f.columns as u64 * pw, f.rows as u64 * ph);
    if w > u32::MAX as u64 || h > u32::MAX as u64 {
        return Err(format!("the grid is {w}x{h} pixels, too large"));
    }
    if (f.columns as u64 * f.rows as u64) < f.names.len() as u64 {
        return Err(format!(
            "{} columns x {} rows hold fewer than the {} tiles named",
            f.columns,
            f.rows,
            f.names.len()
        ));
    }
    let rects = (0..f.names.len() as u64)
        .map(|i| {
            let (c, r) = (i % f.columns as u64, i / f.columns as u64);
            let min = UVec2::new(
                (c * pw + f.padding as u64) as u32,
                (r * ph + f.padding as u64) as u32,
            );
            URect::from_corners(min, min + UVec2::new(f.tile_width, f.tile_height))
        })
        .collect();
    Ok((rects, UVec2::new(w as u32, h as u32)))
}

/// Shows an avatar's current roadmap node as a tile of `atlas`: the plugin keeps a
/// [`FlipBookFrame`] on this entity up to date.
///
/// The avatar is the entity with [`IdleHeadMotion`] named by `avatar` (`None`: this entity).
/// Tiles are matched to the avatar's roadmap nodes by image name, so the atlas may come from
/// any roadmap over the same image set; a node whose image has no tile keeps the last frame
/// (warned once).
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component)]
pub struct FlipBook {
    /// The atlas (`<name>.atlas.ron`).
    pub atlas: Handle<FlipBookAtlas>,
    /// The avatar whose node is shown. Default: `None` (this entity).
    pub avatar: Option<Entity>,
}

impl FlipBook {
    /// A flip-book of this entity's own [`IdleHeadMotion`].
    pub fn new(atlas: Handle<FlipBookAtlas>) -> FlipBook {
        FlipBook {
            atlas,
            avatar: None,
        }
    }

    /// A flip-book (e.g. on a UI panel) showing another entity's avatar.
    pub fn of(atlas: Handle<FlipBookAtlas>, avatar: Entity) -> FlipBook {
        FlipBook {
            atlas,
            avatar: Some(avatar),
        }
    }
}

/// The image to show this frame (inserted and updated by the plugin in
/// `VisualRoadmapSystems::Writeback`; changed only when the tile changes, so
/// `Changed<FlipBookFrame>` filters work).
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component)]
pub struct FlipBookFrame {
    /// The atlas image.
    pub image: Handle<Image>,
    /// The atlas layout (for [`FlipBookFrame::texture_atlas`]).
    pub layout: Handle<TextureAtlasLayout>,
    /// The tile index in the atlas (= index into the layout's `textures`).
    pub index: usize,
    /// The avatar's roadmap node shown.
    pub node: NodeId,
    /// The tile's pixel rectangle in the atlas image.
    pub rect: URect,
}

impl FlipBookFrame {
    /// The frame as a Bevy `TextureAtlas` (for `ImageNode` / `Sprite`).
    pub fn texture_atlas(&self) -> TextureAtlas {
        TextureAtlas {
            layout: self.layout.clone(),
            index: self.index,
        }
    }

    /// The tile's rectangle in pixels as a `Rect` (for `ImageNode::rect` / `Sprite::rect`).
    pub fn rect_f32(&self) -> Rect {
        self.rect.as_rect()
    }
}

/// An (atlas, roadmap) pair in use.
type TileKey = (AssetId<FlipBookAtlas>, AssetId<RoadmapAsset>);

/// node -> tile for each (atlas, roadmap) pair in use; `u32::MAX` = no tile.
#[derive(Resource, Default)]
pub(crate) struct FlipBookTiles {
    map: HashMap<TileKey, Arc<[u32]>>,
}

const NO_TILE: u32 = u32::MAX;

fn tile_map(atlas: &FlipBookAtlas, roadmap: &RoadmapAsset) -> Arc<[u32]> {
    let by_name: HashMap<&str, u32> = atlas
        .names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i as u32))
        .collect();
    let r = &roadmap.roadmap;
    let tiles: Arc<[u32]> = (0..r.len() as NodeId)
        .map(|u| by_name.get(r.name(u)).copied().unwrap_or(NO_TILE))
        .collect();
    let missing = tiles.iter().filter(|&&t| t == NO_TILE).count();
    if missing > 0 {
        let first = tiles.iter().position(|&t| t == NO_TILE).unwrap_or(0);
        warn!(
            "flip-book atlas of view `{}`: {missing} of {} roadmap nodes have no tile (first: `{}`); \
             rewrite the atlas with `roadmap atlas` from this roadmap",
            atlas.view,
            r.len(),
            r.name(first as NodeId)
        );
    }
    tiles
}

/// Writeback: each [`FlipBook`]'s frame follows its avatar's current node.
///
/// # Complexity
/// O(b) per frame for b flip-books, plus O(n) once per (atlas, roadmap) pair and reload.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_flipbook_frames(
    mut commands: Commands,
    mut tiles: ResMut<FlipBookTiles>,
    mut atlas_events: MessageReader<AssetEvent<FlipBookAtlas>>,
    mut roadmap_events: MessageReader<AssetEvent<RoadmapAsset>>,
    atlases: Res<Assets<FlipBookAtlas>>,
    roadmaps: Res<Assets<RoadmapAsset>>,
    avatars: Query<(&IdleHeadMotion, &IdleHeadState)>,
    mut books: Query<(Entity, &FlipBook, Option<&mut FlipBookFrame>)>,
) {
    for e in atlas_events.read() {
        if let AssetEvent::Modified { id } | AssetEvent::Removed { id } = e {
            tiles.map.retain(|k, _| k.0 != *id);
        }
    }
    for e in roadmap_events.read() {
        if let AssetEvent::Modified { id } | AssetEvent::Removed { id } = e {
            tiles.map.retain(|k, _| k.1 != *id);
        }
    }
    for (entity, book, frame) in &mut books {
        let Ok((motion, state)) = avatars.get(book.avatar.unwrap_or(entity)) else {
            continue;
        };
        let Some(node) = state.sample().map(|s| s.node) else {
            continue;
        };
        let Some(atlas) = atlases.get(&book.atlas) else {
            continue;
        };
        let key = (book.atlas.id(), motion.roadmap.id());
        let map = match tiles.map.get(&key) {
            Some(m) => m.clone(),
            None => {
                let Some(roadmap) = roadmaps.get(&motion.roadmap) else {
                    continue;
                };
                let m = tile_map(atlas, roadmap);
                tiles.map.insert(key, m.clone());
                m
            }
        };
        let tile = map.get(node as usize).copied().unwrap_or(NO_TILE);
        if tile == NO_TILE {
            continue;
        }
        let next = FlipBookFrame {
            image: atlas.image.clone(),
            layout: atlas.layout.clone(),
            index: tile as usize,
            node,
            rect: atlas.rects[tile as usize],
        };
        match frame {
            Some(mut f) => {
                f.set_if_neq(next);
            }
            None => {
                commands.entity(entity).insert(next);
            }
        }
    }
}

/// Registers the atlas asset, its loader and the components.
pub(crate) fn build(app: &mut App) {
    if !app.is_plugin_added::<TextureAtlasPlugin>() {
        app.add_plugins(TextureAtlasPlugin);
    }
    app.init_asset::<FlipBookAtlas>()
        .register_asset_loader(FlipBookAtlasLoader)
        .init_resource::<FlipBookTiles>()
        .register_type::<FlipBook>()
        .register_type::<FlipBookFrame>();
}

/// Adds the Writeback system that shows the avatars' nodes (it follows their idle cursors).
pub(crate) fn add_frame_system(app: &mut App) {
    app.add_systems(
        PostUpdate,
        write_flipbook_frames.in_set(VisualRoadmapSystems::Writeback),
    );
}
