//! Folder scanning: sorted listings that skip hidden and non-image files with a note, and
//! image sizes read from headers only.

use std::path::{Path, PathBuf};

use image::error::{ImageFormatHint, UnsupportedErrorKind};
use image::{ImageError, ImageFormat, ImageReader};
use rayon::prelude::*;

use super::error::{ImageSetError, Size};

/// File extensions (lower-case) taken as images. Only PNG decoding is compiled in; the others
/// are recognised so that they give a clear "not supported in this build" error rather than
/// being skipped silently.
pub(crate) const IMAGE_EXTENSIONS: &[&str] = &[
    "png", "jpg", "jpeg", "bmp", "gif", "tif", "tiff", "webp", "tga", "pnm", "ppm", "pgm", "pbm",
    "pam", "qoi", "exr", "hdr", "ico",
];

/// Whether `name` has an image extension (case-insensitive).
pub(crate) fn has_image_extension(name: &str) -> bool {
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// A folder's entries, sorted by name (byte order), hidden and non-image files left out.
#[derive(Debug, Default)]
pub(crate) struct Listing {
    /// Sub-folders (not hidden): `(name, path)`.
    pub folders: Vec<(String, PathBuf)>,
    /// Image files (not hidden, image extension): `(name, path)`.
    pub images: Vec<(String, PathBuf)>,
}

/// `path` relative to `root`, with `/` separators, for notes.
pub(crate) fn rel(root: &Path, path: &Path) -> String {
    let p = path.strip_prefix(root).unwrap_or(path);
    let parts: Vec<String> = p
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.join("/")
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ImageSetError + '_ {
    move |source| ImageSetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Lists `dir`: hidden entries (`.` prefix) and non-image files are skipped with a note
/// (paths relative to `root`). Symbolic links are followed.
///
/// # Complexity
/// O(e log e) for e entries.
pub(crate) fn list_dir(
    dir: &Path,
    root: &Path,
    notes: &mut Vec<String>,
) -> Result<Listing, ImageSetError> {
    let mut entries = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let path = entry.path();
        let Some(name) = entry.file_name().to_str().map(str::to_owned) else {
            // A hidden file is skipped whatever its name's encoding.
            if entry.file_name().as_encoded_bytes().starts_with(b".") {
                notes.push(format!("skipped hidden entry {}", rel(root, &path)));
                continue;
            }
            return Err(ImageSetError::NonUtf8Name { path });
        };
        entries.push((name, path));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Listing::default();
    for (name, path) in entries {
        let meta = std::fs::metadata(&path).map_err(io_err(&path))?;
        let kind = if meta.is_dir() { "folder" } else { "file" };
        if name.starts_with('.') {
            notes.push(format!("skipped hidden {kind} {}", rel(root, &path)));
        } else if meta.is_dir() {
            out.folders.push((name, path));
        } else if has_image_extension(&name) {
            check_regular(&path, &meta)?;
            out.images.push((name, path));
        } else {
            notes.push(format!("skipped non-image file {}", rel(root, &path)));
        }
    }
    Ok(out)
}

/// [`ImageSetError::NotAFile`] unless `meta` (of `path`, links followed) is a regular file: a
/// FIFO, socket or device would block or never end when read.
pub(crate) fn check_regular(path: &Path, meta: &std::fs::Metadata) -> Result<(), ImageSetError> {
    if meta.is_file() {
        return Ok(());
    }
    let t = meta.file_type();
    let kind = if t.is_dir() {
        "a folder"
    } else {
        special_kind(&t)
    };
    Err(ImageSetError::NotAFile {
        path: path.to_path_buf(),
        kind,
    })
}

#[cfg(unix)]
fn special_kind(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a regular file"
    }
}

#[cfg(not(unix))]
fn special_kind(_: &std::fs::FileType) -> &'static str {
    "not a regular file"
}

/// Reads a whole input file (poses.csv, exemplars.ron, joints.ron) after checking that it is a
/// regular file ([`check_regular`]), so a FIFO never blocks the reader.
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>, ImageSetError> {
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    check_regular(path, &meta)?;
    std::fs::read(path).map_err(io_err(path))
}

/// Maps an `image` error for `path`: a missing decoder becomes
/// [`ImageSetError::UnsupportedFormat`], I/O stays [`ImageSetError::Io`], anything else is
/// [`ImageSetError::UnreadableImage`] (`at_open`) or [`ImageSetError::DecodeFailed`].
pub(crate) fn image_error(path: &Path, e: ImageError, at_open: bool) -> ImageSetError {
    let path = path.to_path_buf();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    match e {
        ImageError::Unsupported(u) if matches!(u.kind(), UnsupportedErrorKind::Format(_)) => {
            if let ImageFormatHint::Exact(f) = u.format_hint()
                && !f
                    .extensions_str()
                    .iter()
                    .any(|x| x.eq_ignore_ascii_case(&ext))
                && ImageFormat::from_extension(&ext).is_some()
            {
                return ImageSetError::MislabelledImage {
                    path,
                    format: format!("{f:?}").to_uppercase(),
                    ext,
                };
            }
            ImageSetError::UnsupportedFormat {
                format: u.format_hint().to_string(),
                path,
                ext,
            }
        }
        ImageError::IoError(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => {
            let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
            ImageSetError::TruncatedImage { path, bytes }
        }
        ImageError::IoError(source) => ImageSetError::Io { path, source },
        ImageError::Decoding(d) if is_truncation(&d.to_string()) => {
            let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
            ImageSetError::TruncatedImage { path, bytes }
        }
        ImageError::Decoding(d) if at_open => ImageSetError::UnreadableImage {
            path,
            source: ImageError::Decoding(d),
        },
        ImageError::Decoding(d) => ImageSetError::DecodeFailed {
            path,
            source: ImageError::Decoding(d),
        },
        source @ ImageError::Limits(_) => ImageSetError::ImageTooLarge { path, source },
        source if at_open => ImageSetError::UnreadableImage { path, source },
        source => ImageSetError::DecodeFailed { path, source },
    }
}

/// Whether a decoder message says the data ended early.
fn is_truncation(message: &str) -> bool {
    let m = message.to_ascii_lowercase();
    m.contains("eof")
        || m.contains("end of file")
        || m.contains("truncated")
        || m.contains("no more data")
}

/// Reads an image's size from its header (no pixel decoding). The format is guessed from the
/// content, falling back to the extension.
pub(crate) fn read_size(path: &Path) -> Result<Size, ImageSetError> {
    if std::fs::metadata(path).is_ok_and(|m| m.len() == 0) {
        return Err(ImageSetError::TruncatedImage {
            path: path.to_path_buf(),
            bytes: 0,
        });
    }
    let reader = ImageReader::open(path)
        .map_err(io_err(path))?
        .with_guessed_format()
        .map_err(io_err(path))?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| image_error(path, e, true))?;
    Ok(Size::new(w, h))
}

/// Reads the sizes of `paths` in parallel; the error of the first failing path (in order).
///
/// # Complexity
/// O(m) header reads for m paths, spread over the rayon pool.
pub(crate) fn read_sizes(paths: &[PathBuf]) -> Result<Vec<Size>, ImageSetError> {
    let results: Vec<Result<Size, ImageSetError>> =
        paths.par_iter().map(|p| read_size(p)).collect();
    results.into_iter().collect()
}

/// Checks that all images of a folder (`paths`, sorted by name) have one size; returns it.
pub(crate) fn common_size(dir: &Path, paths: &[PathBuf]) -> Result<Size, ImageSetError> {
    check_common_size(dir, paths, read_sizes(paths)?)
}

/// [`read_size`] on bytes held in memory (`path` names them in errors and gives the fallback
/// format by its extension).
pub(crate) fn read_size_bytes(path: &Path, bytes: &[u8]) -> Result<Size, ImageSetError> {
    if bytes.is_empty() {
        return Err(ImageSetError::TruncatedImage {
            path: path.to_path_buf(),
            bytes: 0,
        });
    }
    let mut reader = ImageReader::new(std::io::Cursor::new(bytes));
    if let Ok(format) = ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let (w, h) = reader
        .with_guessed_format()
        .map_err(io_err(path))?
        .into_dimensions()
        .map_err(|e| with_len(image_error(path, e, true), bytes.len()))?;
    Ok(Size::new(w, h))
}

/// The one size of the images `paths` of folder `dir` whose sizes are `sizes`, or the error
/// naming the first that differs.
pub(crate) fn check_common_size(
    dir: &Path,
    paths: &[PathBuf],
    sizes: Vec<Size>,
) -> Result<Size, ImageSetError> {
    let Some(&first) = sizes.first() else {
        return Err(ImageSetError::EmptySet {
            dir: dir.to_path_buf(),
            detail: "holds no image".into(),
        });
    };
    if let Some(k) = sizes.iter().position(|&s| s != first) {
        return Err(ImageSetError::SizeMismatch {
            dir: dir.to_path_buf(),
            first: paths[0].clone(),
            first_size: first,
            path: paths[k].clone(),
            size: sizes[k],
        });
    }
    Ok(first)
}

/// An error for in-memory bytes: a truncation names their length (not a file's on disk).
pub(crate) fn with_len(e: ImageSetError, len: usize) -> ImageSetError {
    match e {
        ImageSetError::TruncatedImage { path, .. } => ImageSetError::TruncatedImage {
            path,
            bytes: len as u64,
        },
        e => e,
    }
}
