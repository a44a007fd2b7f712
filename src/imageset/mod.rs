//! The image-set reader: scans and validates a set folder (the product's input contract,
//! `docs/imageset-format.md`) and decodes its images into pixel rows.
//!
//! ```text
//! <set>/
//!   images/<view>/<name>.png    one folder per camera view, same <name>s in each
//!   images/<name>.png           (or, for a one-view set, the images directly)
//!   poses.csv                   optional: image,<param>,...   -> Poses
//!   exemplars.ron               optional: {"screen": [..]}    -> Exemplars
//!   background/<view>.png       optional: the empty scene per view
//!   obstacle_scene/<view>.png   optional: the scene with obstacles, robot absent
//!   masks/<view>/<name>.png     optional: exact foreground masks (0 = background)
//! ```
//!
//! [`ImageSet::open`] reads headers only (sizes), so it is fast even for 20,000 images;
//! pixels are decoded by [`ImageSet::load_pixels`] (all configurations, in parallel, into
//! one preallocated matrix) or one image at a time.

mod error;
mod exemplars;
mod joints;
mod pixels;
pub mod pose;
mod poses;
mod scan;
mod scenes;
pub mod writer;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::{GrayImage, RgbImage};
use rayon::prelude::*;

use crate::matrix::U8Rows;

pub use error::{ImageSetError, Size};
pub use exemplars::{Category, Exemplars};
pub use pixels::{PixelOptions, luma};
pub use pose::{ParamKind, PoseParam};
pub use poses::Poses;

/// One camera view: a folder of same-sized images, one per configuration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct View {
    /// The view folder's name (`cam0`), or `""` for a flat one-view set.
    pub name: String,
    /// Width of every image of the view, in pixels.
    pub width: u32,
    /// Height of every image of the view, in pixels.
    pub height: u32,
    dir: PathBuf,
    masks: Option<PathBuf>,
    background: Option<PathBuf>,
    obstacle_scene: Option<PathBuf>,
}

impl View {
    /// The path of image `name` of this view (`<set>/images/<view>/<name>`).
    pub fn image_path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The view's image folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether the view has a mask folder (`masks/<view>/`, or `masks/` for a flat set).
    pub fn has_masks(&self) -> bool {
        self.masks.is_some()
    }

    /// The path of the mask of image `name`, if the view has masks.
    pub fn mask_path(&self, name: &str) -> Option<PathBuf> {
        self.masks.as_ref().map(|d| d.join(name))
    }

    /// The view's background image (`background/<view>.png`), if given.
    pub fn background_path(&self) -> Option<&Path> {
        self.background.as_deref()
    }

    /// The view's obstacle-scene image (`obstacle_scene/<view>.png`), if given.
    pub fn obstacle_scene_path(&self) -> Option<&Path> {
        self.obstacle_scene.as_deref()
    }

    /// The view as shown in messages: `images/cam0/`, or `images/` for a flat set.
    pub(crate) fn label(&self) -> String {
        if self.name.is_empty() {
            "images/".into()
        } else {
            format!("images/{}/", self.name)
        }
    }
}

/// A validated image-set folder: its views, configuration names and optional files.
///
/// Configuration `i` is the images named `names()[i]` in every view, stitched in view order.
#[derive(Debug, Clone)]
pub struct ImageSet {
    root: PathBuf,
    names: Vec<String>,
    views: Vec<View>,
    poses: Option<Poses>,
    exemplars: Option<Exemplars>,
    notes: Vec<String>,
    /// The files' bytes, by full path (`root` joined), for a set built by
    /// [`ImageSet::from_files`]; `None` for a folder on disk.
    memory: Option<Arc<BTreeMap<PathBuf, Arc<[u8]>>>>,
}

/// The files of an image set held in memory (read through an asset loader, an archive, a
/// network source): each by its path relative to the set folder, `/`-separated, in the
/// folder layout of [`ImageSet::open`] (`images/<view>/<name>`, `poses.csv`,
/// `exemplars.ron`, `joints.ron`, `background/<view>.png`, `obstacle_scene/<view>.png`).
#[derive(Debug, Clone, Default)]
pub struct ImageSetFiles {
    files: BTreeMap<String, Arc<[u8]>>,
}

impl ImageSetFiles {
    /// No files.
    pub fn new() -> ImageSetFiles {
        ImageSetFiles::default()
    }

    /// Adds (or replaces) the file at `rel` (relative to the set folder, `/`-separated).
    pub fn insert(&mut self, rel: impl Into<String>, bytes: impl Into<Arc<[u8]>>) {
        self.files.insert(rel.into(), bytes.into());
    }

    /// The bytes of the file at `rel`, if held.
    pub fn get(&self, rel: &str) -> Option<&[u8]> {
        self.files.get(rel).map(|b| &b[..])
    }

    /// Number of files held.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether no file is held.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// The images directly in folder `dir` (`background`), sorted by name, as `(name, rel)`;
    /// hidden and non-image files are skipped with a note, as in a listed folder.
    fn images_in(&self, dir: &str, notes: &mut Vec<String>) -> Vec<(String, String)> {
        let prefix = format!("{dir}/");
        let mut out = Vec::new();
        for rel in self.files.keys() {
            let Some(name) = rel.strip_prefix(&prefix).filter(|n| !n.contains('/')) else {
                continue;
            };
            if name.starts_with('.') {
                notes.push(format!("skipped hidden file {rel}"));
            } else if scan::has_image_extension(name) {
                out.push((name.to_string(), rel.clone()));
            } else {
                notes.push(format!("skipped non-image file {rel}"));
            }
        }
        out
    }
}

impl ImageSet {
    /// Scans and validates the set folder `root`: views, names (the same set in every view),
    /// image sizes (from headers only, no pixel decoding), `poses.csv`, `exemplars.ron`,
    /// `background/`, `obstacle_scene/` and `masks/`. Hidden files and non-image files are
    /// skipped with a note ([`ImageSet::notes`]).
    ///
    /// `root` may also be the set's `images/` folder or one of its view folders: the set
    /// folder above is opened then, with a note.
    ///
    /// # Errors
    /// Any [`ImageSetError`] naming the file, line or value at fault.
    ///
    /// # Complexity
    /// O(V n log n) time for V views of n images, plus V n header reads (in parallel);
    /// O(V n) space.
    ///
    /// # Example
    /// ```no_run
    /// use visual_roadmap::imageset::ImageSet;
    /// let set = ImageSet::open("data/arm")?;
    /// println!("{} configurations, {} views", set.len(), set.views().len());
    /// # Ok::<(), visual_roadmap::imageset::ImageSetError>(())
    /// ```
    pub fn open(root: impl AsRef<Path>) -> Result<ImageSet, ImageSetError> {
        let mut notes = Vec::new();
        let root = locate_root(root.as_ref(), &mut notes)?;
        let images_dir = root.join("images");
        let listing = scan::list_dir(&images_dir, &root, &mut notes)?;

        let mut view_names: Vec<(View, Vec<String>)> = Vec::new();
        match (listing.folders.first(), listing.images.first()) {
            (Some((folder, _)), Some((file, _))) => {
                return Err(ImageSetError::MixedLayout {
                    dir: images_dir,
                    folder: folder.clone(),
                    file: file.clone(),
                });
            }
            (None, None) => {
                return Err(ImageSetError::EmptySet {
                    dir: images_dir,
                    detail: "holds neither images nor view folders".into(),
                });
            }
            (None, Some(_)) => {
                let names = listing.images.into_iter().map(|(n, _)| n).collect();
                view_names.push((new_view(String::new(), images_dir.clone()), names));
            }
            (Some(_), None) => {
                for (name, dir) in listing.folders {
                    let inner = scan::list_dir(&dir, &root, &mut notes)?;
                    for (_, path) in &inner.folders {
                        notes.push(format!("skipped folder {}", scan::rel(&root, path)));
                    }
                    let names = inner.images.into_iter().map(|(n, _)| n).collect();
                    view_names.push((new_view(name, dir), names));
                }
            }
        }

        let union: BTreeSet<&str> = view_names
            .iter()
            .flat_map(|(_, ns)| ns.iter().map(String::as_str))
            .collect();
        if union.is_empty() {
            return Err(ImageSetError::EmptySet {
                dir: images_dir,
                detail: "has view folders but no image in any of them".into(),
            });
        }
        for (view, ns) in &view_names {
            if ns.len() < union.len() {
                let missing = union
                    .iter()
                    .find(|u| ns.binary_search_by(|n| n.as_str().cmp(u)).is_err());
                let name = missing.map(|s| s.to_string()).unwrap_or_default();
                let present_in = view_names
                    .iter()
                    .find(|(_, other)| other.binary_search(&name).is_ok())
                    .map(|(v, _)| v.dir.clone())
                    .unwrap_or_default();
                return Err(ImageSetError::NameMissing {
                    name,
                    present_in,
                    missing_from: view.dir.clone(),
                    count: union.len() - ns.len(),
                });
            }
        }
        let names: Vec<String> = union.into_iter().map(str::to_owned).collect();
        let mut views: Vec<View> = view_names.into_iter().map(|(v, _)| v).collect();

        for view in &mut views {
            let paths: Vec<PathBuf> = names.iter().map(|n| view.image_path(n)).collect();
            let size = scan::common_size(&view.dir, &paths)?;
            view.width = size.width;
            view.height = size.height;
        }

        let backgrounds = scenes::find_scene_images(&root, "background", &views, &mut notes)?;
        let obstacles = scenes::find_scene_images(&root, "obstacle_scene", &views, &mut notes)?;
        let masks = scenes::find_mask_dirs(&root, &views, &names, &mut notes)?;
        for (((view, b), o), m) in views.iter_mut().zip(backgrounds).zip(obstacles).zip(masks) {
            view.background = b;
            view.obstacle_scene = o;
            view.masks = m;
        }

        let poses_path = root.join("poses.csv");
        let poses = if poses_path.is_file() {
            let joints_path = root.join("joints.ron");
            let joints = joints_path.is_file().then_some(joints_path.as_path());
            Some(poses::parse(&poses_path, &names, joints)?)
        } else {
            if poses_path.exists() {
                notes.push("ignored poses.csv: not a file".into());
            }
            None
        };
        let exemplars_path = root.join("exemplars.ron");
        let exemplars = if exemplars_path.is_file() {
            Some(exemplars::parse(&exemplars_path, &names)?)
        } else {
            if exemplars_path.exists() {
                notes.push("ignored exemplars.ron: not a file".into());
            }
            None
        };

        Ok(ImageSet {
            root,
            names,
            views,
            poses,
            exemplars,
            notes,
            memory: None,
        })
    }

    /// The background images (`background/<view>.png`) of the set at `root` for the views
    /// `views` (`(name, width, height)`, `""` for a flat one-view set), read without scanning
    /// the set's images: what a roadmap's obstacle tests need when the set has not changed.
    /// `None` when some view has no background image (its background is then the mean of its
    /// images, which needs [`ImageSet::open`]).
    ///
    /// # Errors
    /// [`ImageSetError::SceneSize`] naming a background whose size is not its view's, the
    /// errors of listing `background/` and of decoding.
    ///
    /// # Complexity
    /// O(V) file reads for V views, independent of the set's size.
    pub fn read_backgrounds(
        root: impl AsRef<Path>,
        views: &[(&str, u32, u32)],
    ) -> Result<Option<Vec<RgbImage>>, ImageSetError> {
        let root = root.as_ref();
        let views: Vec<View> = views
            .iter()
            .map(|&(name, width, height)| {
                let mut v = new_view(name.to_string(), root.join("images").join(name));
                (v.width, v.height) = (width, height);
                v
            })
            .collect();
        let mut notes = Vec::new();
        let found = scenes::find_scene_images(root, "background", &views, &mut notes)?;
        let Some(paths) = found.into_iter().collect::<Option<Vec<PathBuf>>>() else {
            return Ok(None);
        };
        paths
            .iter()
            .zip(&views)
            .map(|(path, view)| {
                let img = pixels::decode_dynamic(path)?.into_rgb8();
                check_changed(path, view, img.width(), img.height())?;
                Ok(img)
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// An image set from files held in memory: the views `views` (folder names under
    /// `images/`, sorted here; none for a flat one-view set with its images directly in
    /// `images/`) of the configurations `names` (sorted here; repeats dropped with a note),
    /// every image taken from `files`. `root` names the set in messages and paths (an asset
    /// path such as `office/set`); nothing is read from disk.
    ///
    /// The checks are those of [`ImageSet::open`] on the same files: sizes from headers
    /// (one per view), `poses.csv` (with `joints.ron`) and `exemplars.ron` against the names,
    /// `background/` and `obstacle_scene/` images matched to views and size-checked, with
    /// the same messages; exact masks (`masks/<view>/<name>`, `masks/<name>` for a flat set)
    /// when `files` holds any, one per image, each of its view's size.
    ///
    /// # Errors
    /// [`ImageSetError::EmptySet`] without names; [`ImageSetError::Io`] (not found) naming an
    /// image `files` does not hold; any error of [`ImageSet::open`] for the files' contents.
    ///
    /// # Complexity
    /// O(V n log n) time for V views of n images plus V n header reads (in parallel); the
    /// bytes are shared, not copied.
    pub fn from_files(
        root: impl Into<PathBuf>,
        views: &[String],
        names: &[String],
        files: &ImageSetFiles,
    ) -> Result<ImageSet, ImageSetError> {
        let root: PathBuf = root.into();
        let mut notes = Vec::new();
        let images_dir = root.join("images");
        let mut sorted: Vec<String> = names.to_vec();
        sorted.sort();
        let before = sorted.len();
        sorted.dedup();
        if sorted.len() < before {
            notes.push(format!(
                "{} repeated image name(s) dropped",
                before - sorted.len()
            ));
        }
        let names = sorted;
        if names.is_empty() {
            return Err(ImageSetError::EmptySet {
                dir: images_dir,
                detail: "is given no image names".into(),
            });
        }
        let mut view_names: Vec<String> = views.to_vec();
        view_names.sort();
        view_names.dedup();
        let flat = view_names.is_empty();
        if flat {
            view_names.push(String::new());
        }
        let mut memory: BTreeMap<PathBuf, Arc<[u8]>> = BTreeMap::new();
        let mut views: Vec<View> = Vec::with_capacity(view_names.len());
        for name in view_names {
            let prefix = if flat {
                "images".to_string()
            } else {
                format!("images/{name}")
            };
            let dir = root.join(&prefix);
            let mut paths = Vec::with_capacity(names.len());
            let mut bytes = Vec::with_capacity(names.len());
            for n in &names {
                let rel = format!("{prefix}/{n}");
                let path = root.join(&rel);
                let Some(b) = files.files.get(&rel) else {
                    return Err(ImageSetError::Io {
                        path,
                        source: std::io::Error::new(
                            std::io::ErrorKind::NotFound,
                            "not among the image set's files",
                        ),
                    });
                };
                memory.insert(path.clone(), b.clone());
                paths.push(path);
                bytes.push(b.clone());
            }
            let sizes: Vec<Result<Size, ImageSetError>> = paths
                .par_iter()
                .zip(bytes.par_iter())
                .map(|(p, b)| scan::read_size_bytes(p, b))
                .collect();
            let sizes = sizes.into_iter().collect::<Result<Vec<_>, _>>()?;
            let size = scan::check_common_size(&dir, &paths, sizes)?;
            let mut view = new_view(name, dir);
            view.width = size.width;
            view.height = size.height;
            views.push(view);
        }
        let size_of = |p: &Path| {
            let rel = scan::rel(&root, p);
            let b = files.files.get(&rel).map_or(&[][..], |b| &b[..]);
            scan::read_size_bytes(p, b)
        };
        for folder in ["background", "obstacle_scene"] {
            let images: Vec<(String, PathBuf)> = files
                .images_in(folder, &mut notes)
                .into_iter()
                .map(|(n, rel)| (n, root.join(rel)))
                .collect();
            for (_, p) in &images {
                if let Some(b) = files.files.get(&scan::rel(&root, p)) {
                    memory.insert(p.clone(), b.clone());
                }
            }
            let found = if images.is_empty() {
                vec![None; views.len()]
            } else {
                scenes::match_scene_images(&root, folder, &views, images, &mut notes, size_of)?
            };
            for (view, f) in views.iter_mut().zip(found) {
                match folder {
                    "background" => view.background = f,
                    _ => view.obstacle_scene = f,
                }
            }
        }
        if files.files.keys().any(|k| k.starts_with("masks/")) {
            // As `ImageSet::open` finds them: `masks/<view>/<name>` (`masks/<name>` for a
            // flat set), exactly one per image, each of its view's size.
            let flat = views.len() == 1 && views[0].name.is_empty();
            if !flat {
                for (_, rel) in files.images_in("masks", &mut notes) {
                    notes.push(format!(
                        "skipped {rel}: masks of a multi-view set go in masks/<view>/"
                    ));
                }
                let mut others: Vec<&str> = files
                    .files
                    .keys()
                    .filter_map(|k| k.strip_prefix("masks/")?.split_once('/').map(|(d, _)| d))
                    .filter(|d| !views.iter().any(|v| v.name == *d))
                    .collect();
                others.dedup();
                for d in others {
                    notes.push(format!("skipped masks/{d}: no view named `{d}`"));
                }
            }
            for view in &mut views {
                let prefix = if flat {
                    "masks".to_string()
                } else {
                    format!("masks/{}", view.name)
                };
                let rels = files.images_in(&prefix, &mut notes);
                if rels.is_empty() {
                    notes.push(format!("no masks for view {}", view.label()));
                    continue;
                }
                let listed: Vec<(String, PathBuf)> = rels
                    .iter()
                    .map(|(n, rel)| (n.clone(), root.join(rel)))
                    .collect();
                let dir = root.join(&prefix);
                scenes::check_mask_names(view, &dir, &listed, &names)?;
                for ((_, rel), (_, path)) in rels.iter().zip(&listed) {
                    if let Some(b) = files.files.get(rel) {
                        scenes::check_size(path, view, scan::read_size_bytes(path, b)?)?;
                        memory.insert(path.clone(), b.clone());
                    }
                }
                view.masks = Some(dir);
            }
        }
        let poses = match files.get("poses.csv") {
            Some(csv) => {
                let joints_path = root.join("joints.ron");
                let joints = files.get("joints.ron").map(|b| (b, joints_path.as_path()));
                Some(Poses::from_bytes(
                    csv,
                    &root.join("poses.csv"),
                    &names,
                    joints,
                )?)
            }
            None => None,
        };
        let exemplars = match files.get("exemplars.ron") {
            Some(b) => Some(Exemplars::from_bytes(
                b,
                &root.join("exemplars.ron"),
                &names,
            )?),
            None => None,
        };
        Ok(ImageSet {
            root,
            names,
            views,
            poses,
            exemplars,
            notes,
            memory: Some(Arc::new(memory)),
        })
    }

    /// Whether the set has a `scenes/` folder (obstacle scenes for planning); never for a
    /// set from [`ImageSet::from_files`].
    pub fn has_scenes(&self) -> bool {
        self.memory.is_none() && self.root.join("scenes").is_dir()
    }

    /// The set folder (absolute, symbolic links resolved; as given for a set from
    /// [`ImageSet::from_files`]).
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Number of configurations (image names).
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the set has no configurations (never true for an opened set).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The configuration names (image file names with extension, e.g. `00012.png`), sorted
    /// in byte order. Index `i` here is node `i` everywhere downstream.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of configuration `name` (exact, case-sensitive match).
    ///
    /// # Complexity
    /// O(log n).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.binary_search_by(|n| n.as_str().cmp(name)).ok()
    }

    /// The views, sorted by name; a flat one-view set has one view named `""`.
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The poses from `poses.csv`, if the set has one.
    pub fn poses(&self) -> Option<&Poses> {
        self.poses.as_ref()
    }

    /// The exemplar categories from `exemplars.ron`, if the set has one.
    pub fn exemplars(&self) -> Option<&Exemplars> {
        self.exemplars.as_ref()
    }

    /// What `open` skipped or noticed, in scan order, e.g.
    /// `skipped hidden file images/cam0/.DS_Store`, `no masks for view images/cam1/`.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Decodes every configuration into one `u8` row: for each view in order, its image
    /// (RGB interleaved, or one luma channel if `opts.grayscale`) after the optional
    /// `opts.downscale` box filter, the views' parts concatenated (stitched). Row `i` is
    /// configuration `names()[i]`; row length is [`PixelOptions::row_len`].
    ///
    /// Decodes in parallel (rayon) straight into disjoint rows of one preallocated
    /// n x row_len buffer, so peak memory is that buffer plus one decoded image per thread.
    /// Calls `progress(1)` after each configuration.
    ///
    /// # Errors
    /// [`ImageSetError::BadDownscale`] / [`ImageSetError::DownscaleTooLarge`] for bad
    /// options (before any decoding); [`ImageSetError::DecodeFailed`] naming the file;
    /// [`ImageSetError::ImageChanged`] if an image's size changed since `open`;
    /// [`ImageSetError::OutOfMemory`]. With several failing files, which one is reported
    /// may vary between runs.
    ///
    /// # Complexity
    /// O(n P) time for n configurations of P source pixels in all views, spread over the
    /// rayon pool; O(n row_len) output space plus O(P) per thread.
    pub fn load_pixels(
        &self,
        opts: &PixelOptions,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<U8Rows, ImageSetError> {
        let all: Vec<usize> = (0..self.views.len()).collect();
        self.load_pixels_of(&all, opts, progress)
    }

    /// [`ImageSet::load_pixels`] restricted to the views with indices `views` (in that
    /// order), e.g. only the `head` view of a set that also has `gaze` images.
    ///
    /// # Panics
    /// If a view index is out of range (resolve names with [`ImageSet::view_index`]).
    pub fn load_pixels_of(
        &self,
        views: &[usize],
        opts: &PixelOptions,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<U8Rows, ImageSetError> {
        let views: Vec<View> = views.iter().map(|&v| self.views[v].clone()).collect();
        opts.validate(&views)?;
        let row_len = opts.row_len(&views);
        let n = self.names.len();
        let total = n.checked_mul(row_len).ok_or(ImageSetError::OutOfMemory {
            bytes: n as u128 * row_len as u128,
        })?;
        // A fallible probe turns an impossible size into an error instead of an abort; the
        // real buffer is then zero-allocated (calloc: pages are mapped lazily, no memset), so
        // a set whose first image fails to decode never touches the whole matrix.
        let mut probe: Vec<u8> = Vec::new();
        probe
            .try_reserve_exact(total)
            .map_err(|_| ImageSetError::OutOfMemory {
                bytes: total as u128,
            })?;
        drop(probe);
        let mut data = vec![0u8; total];
        if total > 0 {
            data.par_chunks_mut(row_len)
                .enumerate()
                .try_for_each(|(i, row)| {
                    let mut offset = 0;
                    for view in &views {
                        let len = opts.view_len(view);
                        let img = self.decode_checked(view, i)?;
                        pixels::write_view(&img, opts, &mut row[offset..offset + len]);
                        offset += len;
                    }
                    progress(1);
                    Ok::<(), ImageSetError>(())
                })?;
        }
        Ok(U8Rows::new(n, row_len, data))
    }

    /// Index of the view named `name`, if any.
    pub fn view_index(&self, name: &str) -> Option<usize> {
        self.views.iter().position(|v| v.name == name)
    }

    /// Decodes image `index` of view `view` as 8-bit RGB (alpha dropped, gray replicated).
    ///
    /// # Errors
    /// [`ImageSetError::NoSuchImage`] for indices out of range,
    /// [`ImageSetError::DecodeFailed`], [`ImageSetError::ImageChanged`].
    pub fn load_image(&self, view: usize, index: usize) -> Result<RgbImage, ImageSetError> {
        let v = self.view_at(view, index)?;
        self.decode_checked(v, index)
    }

    /// Decodes the mask of image `index` of view `view` (one channel, 0 = background), or
    /// `None` if the view has no masks.
    ///
    /// # Errors
    /// As [`ImageSet::load_image`].
    pub fn load_mask(&self, view: usize, index: usize) -> Result<Option<GrayImage>, ImageSetError> {
        let v = self.view_at(view, index)?;
        let Some(path) = v.mask_path(&self.names[index]) else {
            return Ok(None);
        };
        Ok(Some(self.decode_gray_checked(&path, v)?))
    }

    /// Decodes the background image of view `view` (`background/<view>.png`), if given.
    ///
    /// # Errors
    /// As [`ImageSet::load_image`].
    pub fn load_background(&self, view: usize) -> Result<Option<RgbImage>, ImageSetError> {
        let v = self.view_at(view, 0)?;
        v.background
            .as_deref()
            .map(|p| self.decode_rgb_checked(p, v))
            .transpose()
    }

    /// Decodes the obstacle-scene image of view `view` (`obstacle_scene/<view>.png`), if
    /// given.
    ///
    /// # Errors
    /// As [`ImageSet::load_image`].
    pub fn load_obstacle_scene(&self, view: usize) -> Result<Option<RgbImage>, ImageSetError> {
        let v = self.view_at(view, 0)?;
        v.obstacle_scene
            .as_deref()
            .map(|p| self.decode_rgb_checked(p, v))
            .transpose()
    }

    fn view_at(&self, view: usize, index: usize) -> Result<&View, ImageSetError> {
        match self.views.get(view) {
            Some(v) if index < self.names.len() => Ok(v),
            _ => Err(ImageSetError::NoSuchImage {
                view,
                index,
                views: self.views.len(),
                len: self.names.len(),
            }),
        }
    }

    fn decode_checked(&self, view: &View, index: usize) -> Result<RgbImage, ImageSetError> {
        self.decode_rgb_checked(&view.image_path(&self.names[index]), view)
    }

    /// Decodes `path`: from the held bytes for a set from [`ImageSet::from_files`], else
    /// from disk.
    fn decode(&self, path: &Path) -> Result<image::DynamicImage, ImageSetError> {
        match &self.memory {
            None => pixels::decode_dynamic(path),
            Some(files) => match files.get(path) {
                Some(bytes) => pixels::decode_dynamic_bytes(path, bytes),
                None => Err(ImageSetError::Io {
                    path: path.to_path_buf(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "not among the image set's files",
                    ),
                }),
            },
        }
    }

    fn decode_rgb_checked(&self, path: &Path, view: &View) -> Result<RgbImage, ImageSetError> {
        let img = self.decode(path)?.into_rgb8();
        check_changed(path, view, img.width(), img.height())?;
        Ok(img)
    }

    fn decode_gray_checked(&self, path: &Path, view: &View) -> Result<GrayImage, ImageSetError> {
        let img = self.decode(path)?.into_luma8();
        check_changed(path, view, img.width(), img.height())?;
        Ok(img)
    }
}

fn new_view(name: String, dir: PathBuf) -> View {
    View {
        name,
        width: 0,
        height: 0,
        dir,
        masks: None,
        background: None,
        obstacle_scene: None,
    }
}

fn check_changed(path: &Path, view: &View, w: u32, h: u32) -> Result<(), ImageSetError> {
    let expected = Size::new(view.width, view.height);
    let found = Size::new(w, h);
    if expected != found {
        return Err(ImageSetError::ImageChanged {
            path: path.to_path_buf(),
            expected,
            found,
        });
    }
    Ok(())
}

/// Resolves the set folder: `given` itself if it holds `images/`, else the set above when
/// `given` is its `images/` folder or a view folder in it.
fn locate_root(given: &Path, notes: &mut Vec<String>) -> Result<PathBuf, ImageSetError> {
    let meta = std::fs::metadata(given).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => ImageSetError::MissingFolder {
            path: given.to_path_buf(),
        },
        _ => ImageSetError::Io {
            path: given.to_path_buf(),
            source,
        },
    })?;
    if !meta.is_dir() {
        return Err(ImageSetError::NotAFolder {
            path: given.to_path_buf(),
        });
    }
    let root = std::fs::canonicalize(given).map_err(|source| ImageSetError::Io {
        path: given.to_path_buf(),
        source,
    })?;
    if root.join("images").is_dir() {
        return Ok(root);
    }
    // Opened from a sub-path: <set>/images (up 1) or <set>/images/<view> (up 2).
    for up in 1..=2 {
        let Some(set) = root.ancestors().nth(up) else {
            break;
        };
        let images = set.join("images");
        let inside = root.ancestors().nth(up - 1) == Some(images.as_path());
        if inside && images.is_dir() {
            notes.push(format!(
                "opened the image set {} ({} is inside its images/ folder)",
                set.display(),
                given.display()
            ));
            return Ok(set.to_path_buf());
        }
    }
    Err(ImageSetError::NoImagesFolder {
        root: given.to_path_buf(),
    })
}
