//! The optional per-view images beside `images/`: `background/<view>.png`,
//! `obstacle_scene/<view>.png` and `masks/<view>/<name>`, found, matched to views and
//! size-checked from headers.

use std::path::{Path, PathBuf};

use super::View;
use super::error::{ImageSetError, Size};
use super::scan::{list_dir, read_size, read_sizes, rel};

/// Whether `views` is a flat one-view set (images directly in `images/`).
fn is_flat(views: &[View]) -> bool {
    views.len() == 1 && views[0].name.is_empty()
}

/// Finds the image of each view in `root/<folder>/` (`background` or `obstacle_scene`).
///
/// A multi-view set matches files to views by file stem (`cam0.png` -> view `cam0`); a flat
/// set's folder must hold exactly one image (any name). Sizes must equal the view's.
///
/// # Complexity
/// O(f log f + v) for f files and v views, plus one header read per match.
pub(crate) fn find_scene_images(
    root: &Path,
    folder: &str,
    views: &[View],
    notes: &mut Vec<String>,
) -> Result<Vec<Option<PathBuf>>, ImageSetError> {
    let dir = root.join(folder);
    if !dir.is_dir() {
        if dir.exists() {
            notes.push(format!("ignored {folder}: not a folder"));
        }
        return Ok(vec![None; views.len()]);
    }
    let listing = list_dir(&dir, root, notes)?;
    for (_, path) in &listing.folders {
        notes.push(format!("skipped folder {}", rel(root, path)));
    }
    match_scene_images(root, folder, views, listing.images, notes, read_size)
}

/// Matches the images of a scene folder (`images`: `(name, path)`, sorted by name) to the
/// views as [`find_scene_images`] does, sizes from `size_of`.
pub(crate) fn match_scene_images(
    root: &Path,
    folder: &str,
    views: &[View],
    images: Vec<(String, PathBuf)>,
    notes: &mut Vec<String>,
    size_of: impl Fn(&Path) -> Result<Size, ImageSetError>,
) -> Result<Vec<Option<PathBuf>>, ImageSetError> {
    let mut found: Vec<Option<PathBuf>> = vec![None; views.len()];
    if is_flat(views) {
        let mut images = images.into_iter();
        if let Some((_, first)) = images.next() {
            if let Some((_, second)) = images.next() {
                return Err(ImageSetError::SceneAmbiguous {
                    view: views[0].label(),
                    first,
                    second,
                });
            }
            found[0] = Some(first);
        }
    } else {
        for (name, path) in images {
            let stem = Path::new(&name)
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("");
            let Some(v) = views.iter().position(|v| v.name == stem) else {
                notes.push(format!(
                    "skipped {}: no view named `{stem}`",
                    rel(root, &path)
                ));
                continue;
            };
            if let Some(first) = found[v].take() {
                return Err(ImageSetError::SceneAmbiguous {
                    view: views[v].label(),
                    first,
                    second: path,
                });
            }
            found[v] = Some(path);
        }
    }
    for (view, path) in views.iter().zip(&found) {
        match path {
            None => notes.push(format!("no {folder} image for view {}", view.label())),
            Some(path) => check_size(path, view, size_of(path)?)?,
        }
    }
    Ok(found)
}

pub(crate) fn check_size(path: &Path, view: &View, found: Size) -> Result<(), ImageSetError> {
    let expected = Size::new(view.width, view.height);
    if found != expected {
        return Err(ImageSetError::SceneSize {
            path: path.to_path_buf(),
            view: view.label(),
            expected,
            found,
        });
    }
    Ok(())
}

/// Finds each view's mask folder (`masks/<view>/`, or `masks/` itself for a flat set) and
/// checks that it holds exactly one mask per image name (same file name), each of the view's
/// size.
///
/// # Complexity
/// O(n log n) per view with masks for n names, plus n header reads.
pub(crate) fn find_mask_dirs(
    root: &Path,
    views: &[View],
    names: &[String],
    notes: &mut Vec<String>,
) -> Result<Vec<Option<PathBuf>>, ImageSetError> {
    let dir = root.join("masks");
    let mut found: Vec<Option<PathBuf>> = vec![None; views.len()];
    if !dir.is_dir() {
        if dir.exists() {
            notes.push("ignored masks: not a folder".to_string());
        }
        return Ok(found);
    }
    if is_flat(views) {
        found[0] = Some(dir);
    } else {
        let listing = list_dir(&dir, root, notes)?;
        for (_, path) in &listing.images {
            notes.push(format!(
                "skipped {}: masks of a multi-view set go in masks/<view>/",
                rel(root, path)
            ));
        }
        for (name, path) in listing.folders {
            match views.iter().position(|v| v.name == name) {
                Some(v) => found[v] = Some(path),
                None => notes.push(format!(
                    "skipped {}: no view named `{name}`",
                    rel(root, &path)
                )),
            }
        }
    }
    for (view, mask_dir) in views.iter().zip(&found) {
        let Some(mask_dir) = mask_dir else {
            notes.push(format!("no masks for view {}", view.label()));
            continue;
        };
        check_masks(root, view, mask_dir, names, notes)?;
    }
    Ok(found)
}

fn check_masks(
    root: &Path,
    view: &View,
    mask_dir: &Path,
    names: &[String],
    notes: &mut Vec<String>,
) -> Result<(), ImageSetError> {
    let listing = list_dir(mask_dir, root, notes)?;
    for (_, path) in &listing.folders {
        notes.push(format!("skipped folder {}", rel(root, path)));
    }
    check_mask_names(view, mask_dir, &listing.images, names)?;
    let masks = &listing.images;
    let paths: Vec<PathBuf> = masks.iter().map(|(_, p)| p.clone()).collect();
    let sizes = read_sizes(&paths)?;
    for (path, size) in paths.iter().zip(sizes) {
        check_size(path, view, size)?;
    }
    Ok(())
}

/// That the masks `masks` (name and path, sorted by name) of `view`'s mask folder `mask_dir`
/// are exactly one per image name: the first that names no image is
/// [`ImageSetError::MaskUnknown`], a missing one [`ImageSetError::MaskMissing`].
pub(crate) fn check_mask_names(
    view: &View,
    mask_dir: &Path,
    masks: &[(String, PathBuf)],
    names: &[String],
) -> Result<(), ImageSetError> {
    if let Some((_, path)) = masks
        .iter()
        .find(|(m, _)| names.binary_search_by(|n| n.as_str().cmp(m)).is_err())
    {
        return Err(ImageSetError::MaskUnknown {
            path: path.clone(),
            view: view.label(),
        });
    }
    // Every mask names an image and mask names are unique, so equal counts mean equal sets.
    if masks.len() < names.len() {
        let name = names
            .iter()
            .find(|n| masks.binary_search_by(|(m, _)| m.as_str().cmp(n)).is_err())
            .cloned()
            .unwrap_or_default();
        return Err(ImageSetError::MaskMissing {
            dir: mask_dir.to_path_buf(),
            name,
            count: names.len() - masks.len(),
        });
    }
    Ok(())
}
