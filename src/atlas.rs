//! Texture atlases of a baked roadmap's images (tile i = node i's image) and their layout
//! file, for the plugin's flip-book playback (`docs/flipbook.md`): the format is defined here
//! once; `roadmap atlas` writes it and the plugin's loader reads it.
//!
//! The atlas is a grid of tiles, left to right, top to bottom, each `tile_width x tile_height`
//! pixels framed by `padding` pixels that repeat the tile's edge (so linear filtering at a
//! tile's border does not bleed in the neighbour's colour). The layout file
//! `<name>.atlas.ron`, next to `<name>.png`, is what the plugin loads:
//!
//! ```text
//! (
//!     format: "visual_roadmap_atlas",
//!     version: 1,
//!     image: "office-gaze.png",        // relative to the layout file's folder
//!     view: "gaze",
//!     tile_width: 48, tile_height: 48, padding: 1,
//!     columns: 68, rows: 67,
//!     names: ["00000.png", ...],       // tile i shows image names[i] = roadmap node i
//! )
//! ```

use crate::imageset::{ImageSet, ImageSetError};
use crate::io::{png_bytes, write_atomic};
use crate::roadmap::Roadmap;
use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The `format` tag of every atlas layout file.
pub const ATLAS_FORMAT_TAG: &str = "visual_roadmap_atlas";
/// The layout-file version this build writes.
pub const ATLAS_FORMAT_VERSION: u32 = 1;
/// The layout file's double extension (the plugin's asset loader claims it).
pub const ATLAS_EXTENSION: &str = "atlas.ron";
/// Largest atlas side written, in pixels: wgpu's default `max_texture_dimension_2d`.
pub const MAX_ATLAS_SIDE: u32 = 8192;

/// How the atlas is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AtlasOptions {
    /// Tiles per row; `None` for a near-square grid.
    pub columns: Option<u32>,
    /// Edge pixels repeated around each tile.
    pub padding: u32,
}

impl Default for AtlasOptions {
    fn default() -> Self {
        AtlasOptions {
            columns: None,
            padding: 1,
        }
    }
}

/// The layout file (`<name>.atlas.ron`): where node i's image lies in the atlas PNG. Unknown
/// fields are errors (a misspelt field is never ignored).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtlasLayout {
    /// Always [`ATLAS_FORMAT_TAG`].
    pub format: String,
    /// [`ATLAS_FORMAT_VERSION`].
    pub version: u32,
    /// The atlas PNG, relative to the layout file's folder.
    pub image: String,
    /// The image-set view the tiles come from.
    pub view: String,
    /// Tile width in pixels (the view's image width).
    pub tile_width: u32,
    /// Tile height in pixels.
    pub tile_height: u32,
    /// Edge pixels around each tile.
    pub padding: u32,
    /// Tiles per row.
    pub columns: u32,
    /// Rows of tiles.
    pub rows: u32,
    /// Tile i shows the image named `names[i]` (the roadmap's node i).
    pub names: Vec<String>,
}

impl AtlasLayout {
    /// Parses and checks a layout file's bytes (`path` only names it in errors): the format tag
    /// and version, tile size, columns and rows at least 1, at least one tile and no more
    /// than the grid holds, and an atlas size that fits in `u32` (so [`AtlasLayout::size`] and
    /// [`AtlasLayout::tile_origin`] of every tile cannot overflow).
    ///
    /// # Errors
    /// [`AtlasError::Layout`] naming the file and the problem.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<AtlasLayout, AtlasError> {
        let bad = |problem: String| AtlasError::Layout {
            path: path.to_path_buf(),
            problem,
        };
        let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
        let text = std::str::from_utf8(bytes)
            .map_err(|e| bad(format!("not UTF-8 text at byte {}", e.valid_up_to())))?;
        let l: AtlasLayout = ron::from_str(text).map_err(|e| bad(e.to_string()))?;
        if l.format != ATLAS_FORMAT_TAG || l.version != ATLAS_FORMAT_VERSION {
            return Err(bad(format!(
                "format `{}` version {} is not `{ATLAS_FORMAT_TAG}` version \
                 {ATLAS_FORMAT_VERSION}: rewrite it with `roadmap atlas`",
                l.format, l.version
            )));
        }
        if l.tile_width == 0 || l.tile_height == 0 || l.columns == 0 || l.rows == 0 {
            return Err(bad("tile size, columns and rows must be at least 1".into()));
        }
        if l.names.is_empty() {
            return Err(bad("the atlas has no tiles (`names` is empty)".into()));
        }
        let cells = u64::from(l.columns) * u64::from(l.rows);
        if l.names.len() as u64 > cells {
            return Err(bad(format!(
                "{} tiles do not fit a {}x{} grid",
                l.names.len(),
                l.columns,
                l.rows
            )));
        }
        let pad = 2 * u64::from(l.padding);
        let w = u64::from(l.columns) * (u64::from(l.tile_width) + pad);
        let h = u64::from(l.rows) * (u64::from(l.tile_height) + pad);
        if w > u64::from(u32::MAX) || h > u64::from(u32::MAX) {
            return Err(bad(format!("the grid is {w}x{h} pixels, too large")));
        }
        Ok(l)
    }

    /// The atlas size in pixels, `(width, height)`.
    pub fn size(&self) -> (u32, u32) {
        (
            self.columns * (self.tile_width + 2 * self.padding),
            self.rows * (self.tile_height + 2 * self.padding),
        )
    }

    /// The top-left pixel of tile `i` (padding excluded).
    pub fn tile_origin(&self, i: usize) -> (u32, u32) {
        let (c, r) = (i as u32 % self.columns, i as u32 / self.columns);
        (
            c * (self.tile_width + 2 * self.padding) + self.padding,
            r * (self.tile_height + 2 * self.padding) + self.padding,
        )
    }
}

/// Why an atlas could not be written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AtlasError {
    /// A layout file that does not parse or does not describe a usable grid.
    #[error("{}: {problem}", path.display())]
    Layout {
        /// The layout file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The roadmap's image set could not be opened or an image not decoded.
    #[error("{set}: {source}")]
    ImageSet {
        /// The image-set folder.
        set: PathBuf,
        /// The core's error.
        source: ImageSetError,
    },
    /// The view is not in the set (or none was given for a set with several).
    #[error("{set}: {problem}; the views are: {available}. Pass one with --view")]
    View {
        /// The image-set folder.
        set: PathBuf,
        /// What is wrong with the requested view.
        problem: String,
        /// The set's view names, comma-separated.
        available: String,
    },
    /// A node's image name is not in the set (the set changed since the bake).
    #[error(
        "{set}: node {node}'s image `{name}` is not in the set: re-bake the roadmap from this set"
    )]
    MissingImage {
        /// The image-set folder.
        set: PathBuf,
        /// The node.
        node: usize,
        /// Its image name.
        name: String,
    },
    /// The view's image size differs from the one the roadmap was baked with.
    #[error(
        "{set}: view `{view}` has {found_w}x{found_h} images but the roadmap was baked with {baked_w}x{baked_h}: re-bake it"
    )]
    SizeChanged {
        /// The image-set folder.
        set: PathBuf,
        /// The view.
        view: String,
        /// Width now.
        found_w: u32,
        /// Height now.
        found_h: u32,
        /// Width at bake time.
        baked_w: u32,
        /// Height at bake time.
        baked_h: u32,
    },
    /// The grid does not fit a GPU texture.
    #[error(
        "the atlas would be {width}x{height} pixels, more than {MAX_ATLAS_SIDE} on a side (the GPU limit): {hint}"
    )]
    TooLarge {
        /// Atlas width.
        width: u64,
        /// Atlas height.
        height: u64,
        /// How to fix it.
        hint: &'static str,
    },
    /// `--columns 0`, an empty roadmap, or an output name that does not end in `.png`.
    #[error("{0}")]
    Invalid(String),
    /// The atlas PNG could not be encoded.
    #[error("encoding {}", path.display())]
    Encode {
        /// The PNG file.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// The layout could not be serialised.
    #[error("serialising {}", path.display())]
    Serialize {
        /// The layout file.
        path: PathBuf,
        /// The serialiser's error.
        #[source]
        source: ron::Error,
    },
    /// A file could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// The layout-file path for an atlas PNG path: `a/b.png` -> `a/b.atlas.ron`.
pub fn layout_path(png: &Path) -> PathBuf {
    png.with_extension(ATLAS_EXTENSION)
}

/// Builds the atlas of view `view` (`None`: the set's only view) of `roadmap`'s image set:
/// tile i is node i's image. `png_name` is the file name the layout records.
///
/// # Errors
/// [`AtlasError`] naming the set, view, node or size at fault.
///
/// # Complexity
/// O(n w h) time and space for n nodes of w x h pixels (decoding runs in parallel).
pub fn build_atlas(
    roadmap: &Roadmap,
    view: Option<&str>,
    opts: AtlasOptions,
    png_name: &str,
) -> Result<(RgbImage, AtlasLayout), AtlasError> {
    let set_dir = roadmap.image_set_path();
    let set = ImageSet::open(&set_dir).map_err(|source| AtlasError::ImageSet {
        set: set_dir.clone(),
        source,
    })?;
    let available = set
        .views()
        .iter()
        .map(|v| format!("`{}`", v.name))
        .collect::<Vec<_>>()
        .join(", ");
    let view_err = |problem: String| AtlasError::View {
        set: set_dir.clone(),
        problem,
        available: available.clone(),
    };
    let vi = match view {
        Some(name) => set
            .view_index(name)
            .ok_or_else(|| view_err(format!("no view `{name}`")))?,
        None if set.views().len() == 1 => 0,
        None => return Err(view_err("the set has several views".into())),
    };
    let v = &set.views()[vi];
    if let Some(baked) = roadmap.views().iter().find(|b| b.name == v.name)
        && (baked.width, baked.height) != (v.width, v.height)
    {
        return Err(AtlasError::SizeChanged {
            set: set_dir,
            view: v.name.clone(),
            found_w: v.width,
            found_h: v.height,
            baked_w: baked.width,
            baked_h: baked.height,
        });
    }
    let n = roadmap.len();
    if n == 0 {
        return Err(AtlasError::Invalid("the roadmap has no nodes".into()));
    }
    let names: Vec<String> = (0..n as u32).map(|u| roadmap.name(u).to_string()).collect();
    let indices = names
        .iter()
        .enumerate()
        .map(|(node, name)| {
            set.index_of(name).ok_or_else(|| AtlasError::MissingImage {
                set: set_dir.clone(),
                node,
                name: name.clone(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let layout = grid_layout(v.name.clone(), v.width, v.height, names, opts, png_name)?;
    let tiles = indices
        .par_iter()
        .map(|&i| set.load_image(vi, i))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| AtlasError::ImageSet {
            set: set_dir.clone(),
            source,
        })?;
    let (w, h) = layout.size();
    let mut atlas = RgbImage::new(w, h);
    let p = layout.padding as i64;
    for (i, tile) in tiles.iter().enumerate() {
        let (x0, y0) = layout.tile_origin(i);
        let (tw, th) = (layout.tile_width as i64, layout.tile_height as i64);
        for dy in -p..th + p {
            let sy = dy.clamp(0, th - 1) as u32;
            for dx in -p..tw + p {
                let sx = dx.clamp(0, tw - 1) as u32;
                let (x, y) = ((x0 as i64 + dx) as u32, (y0 as i64 + dy) as u32);
                atlas.put_pixel(x, y, *tile.get_pixel(sx, sy));
            }
        }
    }
    Ok((atlas, layout))
}

/// The grid for `names.len()` tiles of `tile_w x tile_h`.
fn grid_layout(
    view: String,
    tile_w: u32,
    tile_h: u32,
    names: Vec<String>,
    opts: AtlasOptions,
    png_name: &str,
) -> Result<AtlasLayout, AtlasError> {
    let n = names.len() as u64;
    let (pw, ph) = (
        (tile_w + 2 * opts.padding) as u64,
        (tile_h + 2 * opts.padding) as u64,
    );
    let columns = match opts.columns {
        Some(0) => return Err(AtlasError::Invalid("--columns must be at least 1".into())),
        Some(c) => (c as u64).min(n),
        // Near-square in pixels: columns * pw ~ rows * ph.
        None => (((n * ph) as f64 / pw as f64).sqrt().ceil() as u64).clamp(1, n),
    };
    let rows = n.div_ceil(columns);
    let (width, height) = (columns * pw, rows * ph);
    if width > MAX_ATLAS_SIDE as u64 || height > MAX_ATLAS_SIDE as u64 {
        let hint = if opts.columns.is_some()
            && (width > MAX_ATLAS_SIDE as u64) != (height > MAX_ATLAS_SIDE as u64)
        {
            "choose --columns nearer the square root of the number of images"
        } else {
            "split the set, or bake from smaller images (fewer pixels per tile)"
        };
        return Err(AtlasError::TooLarge {
            width,
            height,
            hint,
        });
    }
    Ok(AtlasLayout {
        format: ATLAS_FORMAT_TAG.into(),
        version: ATLAS_FORMAT_VERSION,
        image: png_name.into(),
        view,
        tile_width: tile_w,
        tile_height: tile_h,
        padding: opts.padding,
        columns: columns as u32,
        rows: rows as u32,
        names,
    })
}

/// Builds and writes the atlas PNG `png` and its layout file next to it (each atomically; the
/// PNG first, so a layout never names a missing atlas). Returns the layout and its path.
///
/// # Errors
/// [`AtlasError`] naming the set, view, node, size or file at fault.
pub fn write_atlas(
    roadmap: &Roadmap,
    view: Option<&str>,
    opts: AtlasOptions,
    png: &Path,
) -> Result<(AtlasLayout, PathBuf), AtlasError> {
    let png_name = match png.file_name().map(|s| s.to_string_lossy().into_owned()) {
        Some(name) if name.ends_with(".png") && name.len() > 4 => name,
        _ => {
            return Err(AtlasError::Invalid(format!(
                "{}: the atlas output must be a file name ending in .png",
                png.display()
            )));
        }
    };
    let (atlas, layout) = build_atlas(roadmap, view, opts, &png_name)?;
    let bytes = png_bytes(&atlas).map_err(|source| AtlasError::Encode {
        path: png.to_path_buf(),
        source,
    })?;
    write_atomic(png, &bytes).map_err(|source| AtlasError::Write {
        path: png.to_path_buf(),
        source,
    })?;
    let ron_path = layout_path(png);
    let text = ron::ser::to_string_pretty(&layout, ron::ser::PrettyConfig::default()).map_err(
        |source| AtlasError::Serialize {
            path: ron_path.clone(),
            source,
        },
    )?;
    write_atomic(&ron_path, text.as_bytes()).map_err(|source| AtlasError::Write {
        path: ron_path.clone(),
        source,
    })?;
    Ok((layout, ron_path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_from_bytes_checks_the_grid() {
        let p = Path::new("a.atlas.ron");
        let good = "(format: \"visual_roadmap_atlas\", version: 1, image: \"a.png\", view: \"v\", \
                    tile_width: 4, tile_height: 3, padding: 1, columns: 2, rows: 2, \
                    names: [\"00000.png\", \"00001.png\", \"00002.png\"])";
        let l = AtlasLayout::from_bytes(good.as_bytes(), p).unwrap();
        assert_eq!(l.size(), (12, 10));
        let bom = format!("\u{feff}{good}");
        assert_eq!(AtlasLayout::from_bytes(bom.as_bytes(), p).unwrap(), l);
        for (from, to, words) in [
            ("columns: 2", "columns: 0", "at least 1"),
            ("rows: 2", "rows: 1", "do not fit"),
            ("tile_width: 4", "tile_width: 4294967295", "too large"),
            ("padding: 1", "padding: 2147483648", "too large"),
            ("version: 1", "version: 9", "rewrite it"),
            ("names: [", "x: 1, names: [", "`x`"),
        ] {
            let e = AtlasLayout::from_bytes(good.replace(from, to).as_bytes(), p).unwrap_err();
            let m = e.to_string();
            assert!(m.contains("a.atlas.ron") && m.contains(words), "{to}: {m}");
        }
        assert!(AtlasLayout::from_bytes(b"\xff(", p).is_err());
    }
    use crate::graph::Graph;
    use crate::repr::MetricSpec;
    use crate::repr::PixelSpec;
    use crate::roadmap::{BakeParams, Builder, ViewInfo};

    /// A two-view set of `n` distinct `w x h` images and a chain roadmap over them whose node
    /// order is the reverse of the set's sorted order (so node i != set image i).
    fn fixture(dir: &Path, n: usize, w: u32, h: u32) -> Roadmap {
        for view in ["a", "b"] {
            let d = dir.join("set/images").join(view);
            std::fs::create_dir_all(&d).unwrap();
            for i in 0..n {
                let img = RgbImage::from_fn(w, h, |x, y| {
                    let k = (i * 7 + view.len()) as u32;
                    image::Rgb([
                        (x * 13 + k) as u8,
                        (y * 17 + 3 * k) as u8,
                        (k * 5 + x * y) as u8,
                    ])
                });
                img.save(d.join(format!("{i:03}.png"))).unwrap();
            }
        }
        let names: Vec<String> = (0..n).rev().map(|i| format!("{i:03}.png")).collect();
        let edges: Vec<_> = (0..n as u32 - 1).map(|u| (u, u + 1, 1.0)).collect();
        let bake = BakeParams {
            k: 2,
            metric: MetricSpec::Pixels(PixelSpec::default()),
            metric_scales: vec![],
            builder: Builder::Exact,
            allow_disconnected: false,
            edges: Default::default(),
            weights: Default::default(),
        };
        let views = ["a", "b"]
            .map(|name| ViewInfo {
                name: name.into(),
                width: w,
                height: h,
            })
            .to_vec();
        let r = Roadmap::new(
            "set".into(),
            bake,
            views,
            vec![],
            names,
            None,
            Graph::from_edges(n, &edges).unwrap(),
        )
        .unwrap();
        let path = dir.join("r.roadmap.ron");
        r.save(&path).unwrap();
        Roadmap::load(&path).unwrap()
    }

    #[test]
    fn tile_i_is_node_i_image_pixel_by_pixel_with_padding_edges() {
        let dir = tempfile::tempdir().unwrap();
        let (n, w, h) = (11, 5, 3);
        let r = fixture(dir.path(), n, w, h);
        let png = dir.path().join("out/atlas-b.png");
        std::fs::create_dir_all(png.parent().unwrap()).unwrap();
        let opts = AtlasOptions {
            columns: None,
            padding: 2,
        };
        let (layout, ron_path) = write_atlas(&r, Some("b"), opts, &png).unwrap();
        assert_eq!(ron_path, dir.path().join("out/atlas-b.atlas.ron"));
        let read: AtlasLayout =
            ron::from_str(&std::fs::read_to_string(&ron_path).unwrap()).unwrap();
        assert_eq!(read, layout);
        assert_eq!(
            (layout.tile_width, layout.tile_height, layout.padding),
            (5, 3, 2)
        );
        assert!(layout.columns as usize * layout.rows as usize >= n);
        assert!((layout.columns as usize - 1) * (layout.rows as usize) < n);
        let atlas = image::open(&png).unwrap().to_rgb8();
        assert_eq!(atlas.dimensions(), layout.size());
        let set = ImageSet::open(dir.path().join("set")).unwrap();
        let vb = set.view_index("b").unwrap();
        for node in 0..n {
            // The oracle: the set's own decode of the node's image, found by name.
            let name = r.name(node as u32);
            assert_eq!(layout.names[node], name);
            let img = set.load_image(vb, set.index_of(name).unwrap()).unwrap();
            let (x0, y0) = layout.tile_origin(node);
            for y in -2i64..h as i64 + 2 {
                for x in -2i64..w as i64 + 2 {
                    let src = img.get_pixel(
                        x.clamp(0, w as i64 - 1) as u32,
                        y.clamp(0, h as i64 - 1) as u32,
                    );
                    let got = atlas.get_pixel((x0 as i64 + x) as u32, (y0 as i64 + y) as u32);
                    assert_eq!(got, src, "node {node} pixel ({x}, {y})");
                }
            }
        }
        // Node 0 is the set's last image (reversed order), so tiles follow nodes, not files.
        assert_eq!(layout.names[0], format!("{:03}.png", n - 1));
    }

    #[test]
    fn same_inputs_give_identical_bytes_and_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        let r = fixture(dir.path(), 6, 4, 4);
        let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
        let opts = AtlasOptions {
            columns: Some(4),
            padding: 0,
        };
        let (la, _) = write_atlas(&r, Some("a"), opts, &a).unwrap();
        write_atlas(&r, Some("a"), opts, &b).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!((la.columns, la.rows), (4, 2));
        assert_eq!(la.size(), (16, 8));
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    #[test]
    fn errors_name_the_view_the_image_and_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let r = fixture(dir.path(), 4, 4, 4);
        let out = dir.path().join("x.png");
        let err = |view: Option<&str>, opts: AtlasOptions, out: &Path| {
            let e = write_atlas(&r, view, opts, out).unwrap_err();
            (e.to_string(), e)
        };
        let (e, v) = err(Some("c"), AtlasOptions::default(), &out);
        assert!(matches!(v, AtlasError::View { .. }), "{v:?}");
        assert!(e.contains("no view `c`") && e.contains("`a`, `b`"), "{e}");
        let (e, v) = err(None, AtlasOptions::default(), &out);
        assert!(matches!(v, AtlasError::View { .. }), "{v:?}");
        assert!(e.contains("several views") && e.contains("--view"), "{e}");
        let (e, v) = err(
            Some("a"),
            AtlasOptions::default(),
            &dir.path().join("x.jpg"),
        );
        assert!(matches!(v, AtlasError::Invalid(_)), "{v:?}");
        assert!(e.contains("x.jpg") && e.contains(".png"), "{e}");
        let opts = AtlasOptions {
            columns: Some(0),
            padding: 0,
        };
        let (e, v) = err(Some("a"), opts, &out);
        assert!(
            matches!(v, AtlasError::Invalid(_)) && e.contains("--columns"),
            "{e}"
        );
        std::fs::remove_file(dir.path().join("set/images/a/002.png")).unwrap();
        std::fs::remove_file(dir.path().join("set/images/b/002.png")).unwrap();
        let (e, v) = err(Some("a"), AtlasOptions::default(), &out);
        assert!(
            matches!(v, AtlasError::MissingImage { node: 1, .. }),
            "{v:?}"
        );
        assert!(e.contains("002.png") && e.contains("re-bake"), "{e}");
        assert!(!out.exists() && !layout_path(&out).exists());
        let names = (0..30_000).map(|i| format!("{i}")).collect();
        let v =
            grid_layout("a".into(), 64, 64, names, AtlasOptions::default(), "x.png").unwrap_err();
        assert!(matches!(v, AtlasError::TooLarge { .. }), "{v:?}");
        let e = v.to_string();
        assert!(e.contains("8192") && e.contains("smaller images"), "{e}");
    }
}
