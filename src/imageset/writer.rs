//! Atomic, deterministic writer of image sets in the contract of `docs/imageset-format.md`, shared
//! by the world generators (robots, office).
//!
//! Everything goes into a partial folder `<out>.partial-<pid>/` beside the target and is renamed
//! into place by [`ImageSetWriter::finish`]; a writer dropped without `finish` removes its
//! partial folder, so a failed run never leaves a half-written set. PNGs are encoded with fixed
//! settings (zlib default level, adaptive filter), so the same pixels give the same bytes.

use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

/// Errors of [`ImageSetWriter`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The output folder exists and is not empty.
    #[error(
        "output folder {} exists and is not empty; to fix this, choose another folder or pass --overwrite \
         (the old folder is then replaced whole)",
        .0.display()
    )]
    Exists(PathBuf),
    /// The output path is an existing file (or another non-folder); an image set is a folder.
    #[error(
        "output {} is a file, not a folder; to fix this, choose a folder path for the set \
         (--overwrite replaces folders only, never a file)",
        .0.display()
    )]
    NotAFolder(PathBuf),
    /// The writer's cancel flag was set (SIGINT / SIGTERM): the partial folder was removed.
    #[error("cancelled: the partial set was removed and nothing was written to the output")]
    Cancelled,
    /// The output path has no file name (e.g. `/` or `..`).
    #[error("output path {} has no folder name; to fix this, name a folder such as `out/arm3`", .0.display())]
    BadOutput(PathBuf),
    /// A view name not declared in [`ImageSetWriter::create`].
    #[error("view `{view}` was not declared when the set was created (declared: {declared:?})")]
    UnknownView {
        /// The view asked for.
        view: String,
        /// The views given to `create`.
        declared: Vec<String>,
    },
    /// A view, image or scene name that is not a plain file name.
    #[error(
        "name `{0}` is not usable: it must be a non-empty plain name without `/`, `\\` or `..` \
         (and image names must end in `.png`)"
    )]
    BadName(String),
    /// A relative path that is absolute or leaves the set folder.
    #[error("path `{0}` must be relative and stay inside the set folder (no `..`, no leading `/`)")]
    BadRelPath(String),
    /// A file-system operation failed.
    #[error("cannot {what} {}: {source}", path.display())]
    Io {
        /// What was being done ("create", "write", "rename", ...).
        what: &'static str,
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// PNG encoding failed.
    #[error("cannot encode PNG {}: {source}", path.display())]
    Encode {
        /// The file being encoded.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
}

fn io_err<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(io::Error) -> WriteError + 'a {
    move |source| WriteError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// Writes an image set in the contract of `docs/imageset-format.md`, atomically: into
/// `<out>.partial-<pid>/`, then renamed to `<out>` by [`finish`](Self::finish). An existing
/// non-empty `<out>` is refused unless `overwrite` is set; then it is replaced whole.
///
/// All `write_*` methods take `&self` and may be called from many threads at once (e.g. from a
/// rayon loop over images).
///
/// # Example
/// ```
/// # use visual_roadmap::imageset::writer::ImageSetWriter;
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("set");
/// let w = ImageSetWriter::create(&out, &["top"], false).unwrap();
/// w.write_image("top", "00000.png", &image::RgbImage::new(4, 4)).unwrap();
/// w.write_text("poses.csv", "image,q1_deg\n00000.png,0.0000\n").unwrap();
/// assert_eq!(w.finish().unwrap(), out);
/// assert!(out.join("images/top/00000.png").is_file());
/// ```
#[derive(Debug)]
pub struct ImageSetWriter {
    out: PathBuf,
    tmp: PathBuf,
    views: Vec<String>,
    overwrite: bool,
    finished: bool,
    cancel: crate::io::Cancel,
    _cooperative: crate::io::CooperativeGuard,
    _temporary: crate::io::TemporaryGuard,
}

/// Checks a plain name: non-empty, no separators, not `.`/`..`, no leading dot.
fn check_name(name: &str) -> Result<(), WriteError> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\', '\0'])
        && name != ".."
        && name != ".";
    if ok {
        Ok(())
    } else {
        Err(WriteError::BadName(name.to_string()))
    }
}

fn check_png_name(name: &str) -> Result<(), WriteError> {
    check_name(name)?;
    if name.ends_with(".png") {
        Ok(())
    } else {
        Err(WriteError::BadName(name.to_string()))
    }
}

/// Encodes an 8-bit image as PNG bytes with fixed settings.
fn encode_png(
    path: &Path,
    data: &[u8],
    w: u32,
    h: u32,
    color: ExtendedColorType,
) -> Result<Vec<u8>, WriteError> {
    let mut bytes = Vec::with_capacity(data.len() / 2 + 128);
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Default, FilterType::Adaptive)
        .write_image(data, w, h, color)
        .map_err(|source| WriteError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(bytes)
}

impl ImageSetWriter {
    /// Starts a set at `out` with the given camera views (`images/<view>/` is created for each).
    ///
    /// # Errors
    /// [`WriteError::Exists`] if `out` is a non-empty folder (or a file) and `overwrite` is
    /// false; [`WriteError::BadName`] for a bad view name; [`WriteError::Io`] if the partial
    /// folder cannot be made.
    pub fn create(out: &Path, views: &[&str], overwrite: bool) -> Result<Self, WriteError> {
        let file_name = out
            .file_name()
            .ok_or_else(|| WriteError::BadOutput(out.to_path_buf()))?
            .to_string_lossy()
            .into_owned();
        for v in views {
            check_name(v)?;
        }
        if fs::symlink_metadata(out).is_ok_and(|m| !m.is_dir()) && !out.is_dir() {
            return Err(WriteError::NotAFolder(out.to_path_buf()));
        }
        crate::io::remove_stale_temporaries(out);
        if !overwrite && out.exists() {
            let empty_dir = out.is_dir()
                && fs::read_dir(out)
                    .map_err(io_err("read", out))?
                    .next()
                    .is_none();
            if !empty_dir {
                return Err(WriteError::Exists(out.to_path_buf()));
            }
        }
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(io_err("create folder", &parent))?;
        let tmp = parent.join(format!("{file_name}.partial-{}", std::process::id()));
        if tmp.exists() {
            fs::remove_dir_all(&tmp).map_err(io_err("remove stale partial folder", &tmp))?;
        }
        // Counted as cooperative before its folder exists, so a signal in between lets it
        // stop by itself rather than racing an exit.
        let cooperative = crate::io::CooperativeGuard::new();
        let temporary = crate::io::TemporaryGuard::register(&tmp);
        fs::create_dir(&tmp).map_err(io_err("create folder", &tmp))?;
        let writer = ImageSetWriter {
            out: out.to_path_buf(),
            tmp,
            views: views.iter().map(|v| v.to_string()).collect(),
            overwrite,
            finished: false,
            cancel: crate::io::Cancel::process(),
            _cooperative: cooperative,
            _temporary: temporary,
        };
        for v in views {
            let d = writer.tmp.join("images").join(v);
            fs::create_dir_all(&d).map_err(io_err("create folder", &d))?;
        }
        Ok(writer)
    }

    /// Checks `cancel` between outputs instead of the process's flag
    /// ([`crate::io::request_cancel`], the default).
    pub fn with_cancel(mut self, cancel: crate::io::Cancel) -> Self {
        self.cancel = cancel;
        self
    }

    /// [`WriteError::Cancelled`] when the cancel flag is set. Every `write_*` checks it first.
    pub fn check_cancel(&self) -> Result<(), WriteError> {
        if self.cancel.is_cancelled() {
            Err(WriteError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The partial folder being written: put extra files (truth/, points/, ...) here, or use
    /// [`write_text`](Self::write_text).
    pub fn tmp_root(&self) -> &Path {
        &self.tmp
    }

    /// The final location the set will have after [`finish`](Self::finish).
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The declared views, in declaration order.
    pub fn views(&self) -> &[String] {
        &self.views
    }

    fn check_view(&self, view: &str) -> Result<(), WriteError> {
        if self.views.iter().any(|v| v == view) {
            Ok(())
        } else {
            Err(WriteError::UnknownView {
                view: view.to_string(),
                declared: self.views.clone(),
            })
        }
    }

    fn write_bytes(&self, path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
        self.check_cancel()?;
        if let Some(dir) = path.parent() {
            fs::create_dir_all(dir).map_err(io_err("create folder", dir))?;
        }
        fs::write(path, bytes).map_err(io_err("write", path))
    }

    fn write_rgb(&self, path: PathBuf, img: &image::RgbImage) -> Result<(), WriteError> {
        let bytes = encode_png(
            &path,
            img.as_raw(),
            img.width(),
            img.height(),
            ExtendedColorType::Rgb8,
        )?;
        self.write_bytes(&path, &bytes)
    }

    /// Writes `images/<view>/<name>` (`name` like `00000.png`). Thread-safe.
    pub fn write_image(
        &self,
        view: &str,
        name: &str,
        img: &image::RgbImage,
    ) -> Result<(), WriteError> {
        self.check_view(view)?;
        check_png_name(name)?;
        self.write_rgb(self.tmp.join("images").join(view).join(name), img)
    }

    /// Writes the exact foreground mask `masks/<view>/<name>` (0 = background). Thread-safe.
    pub fn write_mask(
        &self,
        view: &str,
        name: &str,
        mask: &image::GrayImage,
    ) -> Result<(), WriteError> {
        self.check_view(view)?;
        check_png_name(name)?;
        let path = self.tmp.join("masks").join(view).join(name);
        let bytes = encode_png(
            &path,
            mask.as_raw(),
            mask.width(),
            mask.height(),
            ExtendedColorType::L8,
        )?;
        self.write_bytes(&path, &bytes)
    }

    /// Writes `background/<view>.png`, the empty scene seen from `view`.
    pub fn write_background(&self, view: &str, img: &image::RgbImage) -> Result<(), WriteError> {
        self.check_view(view)?;
        self.write_rgb(self.tmp.join("background").join(format!("{view}.png")), img)
    }

    /// Writes an obstacle scene image: `scene = None` is the set's own
    /// `obstacle_scene/<view>.png`; `Some(name)` is `scenes/<name>/obstacle_scene/<view>.png`.
    pub fn write_obstacle_scene(
        &self,
        scene: Option<&str>,
        view: &str,
        img: &image::RgbImage,
    ) -> Result<(), WriteError> {
        self.check_view(view)?;
        let mut dir = self.tmp.clone();
        if let Some(s) = scene {
            check_name(s)?;
            dir = dir.join("scenes").join(s);
        }
        self.write_rgb(dir.join("obstacle_scene").join(format!("{view}.png")), img)
    }

    /// Writes a text file at `rel_path` inside the set (`poses.csv`, `truth/scenes/a/x.csv`,
    /// ...), creating folders as needed.
    pub fn write_text(&self, rel_path: &str, contents: &str) -> Result<(), WriteError> {
        let rel = Path::new(rel_path);
        let ok =
            !rel_path.is_empty() && rel.components().all(|c| matches!(c, Component::Normal(_)));
        if !ok {
            return Err(WriteError::BadRelPath(rel_path.to_string()));
        }
        self.write_bytes(&self.tmp.join(rel), contents.as_bytes())
    }

    /// Writes a greyscale PNG at `rel_path` inside the set (e.g. a truth mask).
    pub fn write_gray_png(&self, rel_path: &str, img: &image::GrayImage) -> Result<(), WriteError> {
        let path = self.rel(rel_path)?;
        let bytes = encode_png(
            &path,
            img.as_raw(),
            img.width(),
            img.height(),
            ExtendedColorType::L8,
        )?;
        self.write_bytes(&path, &bytes)
    }

    /// Writes an RGB PNG at `rel_path` inside the set.
    pub fn write_rgb_png(&self, rel_path: &str, img: &image::RgbImage) -> Result<(), WriteError> {
        let path = self.rel(rel_path)?;
        self.write_rgb(path, img)
    }

    fn rel(&self, rel_path: &str) -> Result<PathBuf, WriteError> {
        let rel = Path::new(rel_path);
        let ok =
            !rel_path.is_empty() && rel.components().all(|c| matches!(c, Component::Normal(_)));
        if !ok {
            return Err(WriteError::BadRelPath(rel_path.to_string()));
        }
        Ok(self.tmp.join(rel))
    }

    /// Renames the partial folder into place and returns the final path. With `overwrite`, an
    /// existing `<out>` is first moved aside and removed after the rename succeeds.
    ///
    /// # Errors
    /// [`WriteError::Cancelled`] when the cancel flag is set (the partial folder is removed);
    /// [`WriteError::NotAFolder`] / [`WriteError::Exists`] for the target; an I/O error.
    pub fn finish(mut self) -> Result<PathBuf, WriteError> {
        self.check_cancel()?;
        crate::io::replace_dir(&self.tmp, &self.out, self.overwrite).map_err(|e| match e {
            crate::io::ReplaceDirError::Exists(p) => WriteError::Exists(p),
            crate::io::ReplaceDirError::NotAFolder(p) => WriteError::NotAFolder(p),
            crate::io::ReplaceDirError::Io { what, path, source } => {
                WriteError::Io { what, path, source }
            }
        })?;
        self.finished = true;
        Ok(self.out.clone())
    }
}

impl Drop for ImageSetWriter {
    fn drop(&mut self) {
        if !self.finished {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_layout_and_refuses_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("set");
        let w = ImageSetWriter::create(&out, &["cam0", "cam1"], false).unwrap();
        let img = image::RgbImage::from_pixel(3, 2, image::Rgb([1, 2, 3]));
        w.write_image("cam1", "00001.png", &img).unwrap();
        w.write_mask("cam0", "00001.png", &image::GrayImage::new(3, 2))
            .unwrap();
        w.write_background("cam0", &img).unwrap();
        w.write_obstacle_scene(None, "cam0", &img).unwrap();
        w.write_obstacle_scene(Some("narrow"), "cam1", &img)
            .unwrap();
        w.write_text("truth/scenes/narrow/collisions.csv", "x\n")
            .unwrap();
        assert!(matches!(
            w.write_image("cam9", "a.png", &img),
            Err(WriteError::UnknownView { .. })
        ));
        assert!(matches!(
            w.write_image("cam0", "../a.png", &img),
            Err(WriteError::BadName(_))
        ));
        assert!(matches!(
            w.write_text("../x", ""),
            Err(WriteError::BadRelPath(_))
        ));
        let tmp = w.tmp_root().to_path_buf();
        w.finish().unwrap();
        assert!(!tmp.exists());
        let back = image::open(out.join("images/cam1/00001.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(back, img);
        for f in [
            "masks/cam0/00001.png",
            "background/cam0.png",
            "obstacle_scene/cam0.png",
            "scenes/narrow/obstacle_scene/cam1.png",
            "truth/scenes/narrow/collisions.csv",
        ] {
            assert!(out.join(f).is_file(), "{f}");
        }
        assert!(matches!(
            ImageSetWriter::create(&out, &["a"], false),
            Err(WriteError::Exists(_))
        ));
        // Overwrite replaces the whole folder.
        let w = ImageSetWriter::create(&out, &["a"], true).unwrap();
        w.write_text("poses.csv", "image\n").unwrap();
        w.finish().unwrap();
        assert!(!out.join("images/cam1").exists());
        assert!(out.join("poses.csv").is_file());
    }

    #[test]
    fn drop_without_finish_removes_partial() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("set");
        let w = ImageSetWriter::create(&out, &["top"], false).unwrap();
        let tmp = w.tmp_root().to_path_buf();
        assert!(tmp.is_dir());
        drop(w);
        assert!(!tmp.exists());
        assert!(!out.exists());
    }

    #[test]
    fn cancel_stops_writes_and_removes_partial() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("set");
        let cancel = crate::io::Cancel::private();
        let w = ImageSetWriter::create(&out, &["top"], false)
            .unwrap()
            .with_cancel(cancel.clone());
        let img = image::RgbImage::new(2, 2);
        w.write_image("top", "00000.png", &img).unwrap();
        cancel.cancel();
        assert!(matches!(
            w.write_image("top", "00001.png", &img),
            Err(WriteError::Cancelled)
        ));
        assert!(matches!(w.finish(), Err(WriteError::Cancelled)));
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_file_target_is_refused_even_with_overwrite_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("f");
        fs::write(&out, "mine").unwrap();
        for overwrite in [false, true] {
            let e = ImageSetWriter::create(&out, &["top"], overwrite).unwrap_err();
            assert!(matches!(e, WriteError::NotAFolder(_)), "{e:?}");
            assert!(e.to_string().contains("is a file, not a folder"), "{e}");
        }
        assert_eq!(fs::read(&out).unwrap(), b"mine");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn stale_partial_of_a_dead_process_is_removed_and_a_live_one_kept() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("set");
        // pid 4194304 is above Linux's pid_max limit: never a live process.
        let dead = dir.path().join("set.partial-4194304");
        let live = dir
            .path()
            .join(format!("set.partial-{}", std::process::id()));
        let other = dir.path().join("other.partial-4194304");
        for d in [&dead, &other] {
            fs::create_dir_all(d.join("images")).unwrap();
        }
        let w = ImageSetWriter::create(&out, &["top"], false).unwrap();
        assert!(!dead.exists());
        assert!(
            other.exists(),
            "only the temporaries of this output are ours"
        );
        assert!(live.exists(), "our own partial folder");
        w.finish().unwrap();
    }

    #[test]
    fn png_bytes_are_deterministic() {
        let dir = tempfile::tempdir().unwrap();
        let img =
            image::RgbImage::from_fn(17, 9, |x, y| image::Rgb([x as u8 * 9, y as u8 * 20, 7]));
        let mut files = Vec::new();
        for i in 0..2 {
            let out = dir.path().join(format!("s{i}"));
            let w = ImageSetWriter::create(&out, &["top"], false).unwrap();
            w.write_image("top", "00000.png", &img).unwrap();
            w.finish().unwrap();
            files.push(fs::read(out.join("images/top/00000.png")).unwrap());
        }
        assert_eq!(files[0], files[1]);
    }
}
