//! Atomic output: every file and folder the crates write appears whole or not at all.
//!
//! A file is written to a temporary name in its own folder, synced and renamed over the
//! target ([`write_atomic`]); a folder is built under a temporary name and swapped into place
//! ([`replace_dir`]). Renames within one folder are atomic on the platforms we support, so a
//! reader (the asset server watching a folder, a second run) never sees half an output.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use image::{ExtendedColorType, ImageEncoder, RgbImage};

/// Writes `bytes` to `path` atomically (temporary file in the same folder, fsync, rename).
/// The temporary file is removed when a step fails.
///
/// # Errors
/// The I/O error of the failing step (the caller names the file).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let file_name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The PNG bytes of `img` with the encoder's default settings (deterministic: same pixels,
/// same bytes).
///
/// # Errors
/// The encoder's error.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        ExtendedColorType::Rgb8,
    )?;
    Ok(buf)
}

/// Encodes `img` as PNG ([`png_bytes`]) and writes it to `path` atomically.
///
/// # Errors
/// An encoding error as [`io::ErrorKind::Other`], or the write's I/O error.
pub fn write_png_atomic(path: &Path, img: &RgbImage) -> io::Result<()> {
    let bytes = png_bytes(img).map_err(io::Error::other)?;
    write_atomic(path, &bytes)
}

/// Why [`replace_dir`] failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ReplaceDirError {
    /// The target exists, is not an empty folder, and `overwrite` was not set.
    Exists(PathBuf),
    /// A file-system step failed.
    Io {
        /// The step ("read", "move aside", "rename into place", ...).
        what: &'static str,
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
}

/// Renames the folder `staged` to `target`. An empty `target` folder is replaced; a
/// non-empty one only with `overwrite`: it is moved aside first and removed after the rename
/// succeeds (and put back when the rename fails, so nothing is lost).
///
/// # Errors
/// [`ReplaceDirError`] naming the step and path.
pub fn replace_dir(staged: &Path, target: &Path, overwrite: bool) -> Result<(), ReplaceDirError> {
    let io_err = |what: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| ReplaceDirError::Io { what, path, source }
    };
    let mut aside = None;
    if target.exists() {
        let empty_dir = target.is_dir()
            && fs::read_dir(target)
                .map_err(io_err("read", target))?
                .next()
                .is_none();
        if empty_dir {
            fs::remove_dir(target).map_err(io_err("remove empty folder", target))?;
        } else if overwrite {
            let mut name = target.file_name().unwrap_or_default().to_os_string();
            name.push(format!(".old-{}", std::process::id()));
            let old = target.with_file_name(name);
            fs::rename(target, &old).map_err(io_err("move aside", target))?;
            aside = Some(old);
        } else {
            return Err(ReplaceDirError::Exists(target.to_path_buf()));
        }
    }
    if let Err(e) = fs::rename(staged, target) {
        if let Some(old) = &aside {
            // Put the previous folder back so the user loses nothing.
            let _ = fs::rename(old, target);
        }
        return Err(ReplaceDirError::Io {
            what: "rename into place",
            path: staged.to_path_buf(),
            source: e,
        });
    }
    if let Some(old) = aside {
        fs::remove_dir_all(&old).map_err(io_err("remove the replaced set", &old))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn write_atomic_replaces_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(names(dir.path()), ["a.txt"]);
        // A missing folder fails and leaves nothing behind.
        let e = write_atomic(&dir.path().join("no/such/b.txt"), b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn png_round_trips_and_is_deterministic() {
        let img = RgbImage::from_fn(7, 5, |x, y| image::Rgb([x as u8 * 30, y as u8 * 40, 9]));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("i.png");
        write_png_atomic(&p, &img).unwrap();
        assert_eq!(image::open(&p).unwrap().to_rgb8(), img);
        assert_eq!(fs::read(&p).unwrap(), png_bytes(&img).unwrap());
    }

    #[test]
    fn replace_dir_refuses_then_overwrites_a_non_empty_target() {
        let dir = tempfile::tempdir().unwrap();
        let (staged, target) = (dir.path().join("new"), dir.path().join("set"));
        fs::create_dir(&staged).unwrap();
        fs::write(staged.join("n"), "new").unwrap();
        fs::create_dir(&target).unwrap();
        fs::write(target.join("o"), "old").unwrap();
        match replace_dir(&staged, &target, false) {
            Err(ReplaceDirError::Exists(p)) => assert_eq!(p, target),
            other => panic!("{other:?}"),
        }
        assert_eq!(names(&target), ["o"]);
        replace_dir(&staged, &target, true).unwrap();
        assert_eq!(names(&target), ["n"]);
        assert_eq!(names(dir.path()), ["set"]);
        // An empty target folder is replaced without `overwrite`.
        let staged = dir.path().join("newer");
        fs::create_dir(&staged).unwrap();
        fs::remove_dir_all(&target).unwrap();
        fs::create_dir(&target).unwrap();
        replace_dir(&staged, &target, false).unwrap();
        assert_eq!(names(dir.path()), ["set"]);
    }
}
