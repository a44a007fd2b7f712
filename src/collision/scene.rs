//! Obstacles from obstacle-scene images (`obstacle_scene/<view>.png`): the obstacle foreground
//! is the scene's difference from the set's background, grown by a safety margin. This is the
//! one collision policy of the product: `roadmap plan`, `roadmap export --free`, the
//! local-planner experiment and the examples' robots all make obstacle masks through
//! [`obstacle_mask`] (from images) or [`grow_obstacle`] (from masks they rasterise).

use std::path::{Path, PathBuf};

use image::RgbImage;
use thiserror::Error;

use super::{CollisionError, RleMask, foreground_mask};

/// Obstacle foregrounds are grown by this many pixels (square neighbourhood). 0: with the
/// low obstacle threshold [`OBSTACLE_THRESHOLD`] the anti-aliased rims an earlier 1 px margin
/// covered are foreground already, and the margin only removed free poses. Measured on the
/// bundled arm3 set against the generator's exact truth (docs/planning.md, "Obstacle masks"):
/// threshold 24 and 1 px removed 8.60 % / 14.06 % of the free poses (scenes `boxes` /
/// `narrow`); threshold 8 and no margin removes 3.39 % / 7.46 %, exactly what the image test
/// on exact masks removes, with 0 colliding poses called free either way.
pub const OBSTACLE_MARGIN_PX: u32 = 0;

/// Foreground threshold for obstacles (levels of 255, largest channel): an obstacle pixel is
/// one that differs from the background by more than this, or than the roadmap's own mask
/// threshold when that is lower. Lower than the robot's default because a collision test must
/// err towards "colliding": every rim pixel an obstacle touches counts.
pub const OBSTACLE_THRESHOLD: u8 = 8;

/// `mask` grown by `r` pixels in every direction (Chebyshev distance).
///
/// # Complexity
/// O(w h r^2) time, O(w h) memory for a w x h mask.
pub fn dilate(mask: &RleMask, r: u32) -> RleMask {
    if r == 0 {
        return mask.clone();
    }
    let (w, h) = (mask.width() as i64, mask.height() as i64);
    let bits = mask.to_bits();
    let r = r as i64;
    RleMask::from_predicate(mask.width(), mask.height(), |i| {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        (y - r..=y + r).any(|yy| {
            yy >= 0
                && yy < h
                && (x - r..=x + r).any(|xx| xx >= 0 && xx < w && bits[(yy * w + xx) as usize])
        })
    })
}

/// An obstacle's exact (or rasterised) mask grown by the safety margin
/// [`OBSTACLE_MARGIN_PX`]: what every collision test of the product uses as the obstacle.
pub fn grow_obstacle(mask: &RleMask) -> RleMask {
    dilate(mask, OBSTACLE_MARGIN_PX)
}

/// The obstacle mask of one view: the pixels where `scene` differs from `background` by more
/// than `threshold.min(OBSTACLE_THRESHOLD)` in some channel ([`foreground_mask`]), grown by
/// [`OBSTACLE_MARGIN_PX`].
///
/// # Errors
/// [`CollisionError::ImageSize`] when the two images differ in size.
pub fn obstacle_mask(
    scene: &RgbImage,
    background: &RgbImage,
    threshold: u8,
) -> Result<RleMask, CollisionError> {
    foreground_mask(scene, background, threshold.min(OBSTACLE_THRESHOLD)).map(|m| grow_obstacle(&m))
}

/// Why the obstacle-scene images of a folder could not be read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The folder could not be listed.
    #[error("reading {}", path.display())]
    ReadDir {
        /// The folder.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A one-view roadmap's folder holds no PNG.
    #[error("{} holds no obstacle scene PNG for the roadmap's single view", .0.display())]
    NoPng(PathBuf),
    /// A one-view roadmap's folder holds several PNGs.
    #[error(
        "{} holds {count} PNGs; a one-view roadmap needs exactly one obstacle scene",
        dir.display()
    )]
    SeveralPngs {
        /// The folder.
        dir: PathBuf,
        /// How many PNGs it holds.
        count: usize,
    },
    /// A view has no scene image.
    #[error(
        "no obstacle scene for view {view:?}: expected {} (an obstacle folder holds obstacle_scene/<view>.png for every view of the roadmap)",
        path.display()
    )]
    Missing {
        /// The view.
        view: String,
        /// The file expected.
        path: PathBuf,
    },
    /// A scene image could not be decoded.
    #[error("reading obstacle scene {}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// A scene image has another size than its view.
    #[error(
        "obstacle scene {} is {}x{}, the roadmap's view {view:?} is {}x{}: render the scene from the same camera",
        path.display(), got.0, got.1, want.0, want.1
    )]
    Size {
        /// The file.
        path: PathBuf,
        /// The view.
        view: String,
        /// The image's size.
        got: (u32, u32),
        /// The view's size.
        want: (u32, u32),
    },
}

/// The obstacle scenes of `folder`, one image per view (`(name, width, height)`, in order):
/// `folder/obstacle_scene/<view>.png` (an image set or a named scene such as
/// `<set>/scenes/narrow`), or `folder/<view>.png`. A single unnamed view takes the one PNG
/// there.
///
/// # Errors
/// [`SceneError`] naming the folder, view or file at fault.
pub fn scene_images<'a>(
    folder: &Path,
    views: impl IntoIterator<Item = (&'a str, u32, u32)>,
) -> Result<Vec<RgbImage>, SceneError> {
    let dir = if folder.join("obstacle_scene").is_dir() {
        folder.join("obstacle_scene")
    } else {
        folder.to_path_buf()
    };
    let mut out = Vec::new();
    for (name, width, height) in views {
        let path = if name.is_empty() {
            let pngs: Vec<PathBuf> = std::fs::read_dir(&dir)
                .map_err(|source| SceneError::ReadDir {
                    path: dir.clone(),
                    source,
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "png"))
                .collect();
            match &pngs[..] {
                [one] => one.clone(),
                [] => return Err(SceneError::NoPng(dir)),
                _ => {
                    return Err(SceneError::SeveralPngs {
                        dir,
                        count: pngs.len(),
                    });
                }
            }
        } else {
            dir.join(format!("{name}.png"))
        };
        if !path.is_file() {
            return Err(SceneError::Missing {
                view: name.to_string(),
                path,
            });
        }
        let img = image::open(&path)
            .map_err(|source| SceneError::Decode {
                path: path.clone(),
                source,
            })?
            .into_rgb8();
        if img.dimensions() != (width, height) {
            return Err(SceneError::Size {
                got: img.dimensions(),
                path,
                view: name.to_string(),
                want: (width, height),
            });
        }
        out.push(img);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_is_the_chebyshev_neighbourhood() {
        let (w, h) = (9u32, 7u32);
        let seeds = [(0u32, 0u32), (5, 3), (8, 6)];
        let m = RleMask::from_predicate(w, h, |i| seeds.contains(&(i as u32 % w, i as u32 / w)));
        for r in 0..3u32 {
            let d = dilate(&m, r).to_bits();
            for y in 0..h {
                for x in 0..w {
                    let want = seeds
                        .iter()
                        .any(|&(sx, sy)| x.abs_diff(sx) <= r && y.abs_diff(sy) <= r);
                    assert_eq!(d[(y * w + x) as usize], want, "r {r} ({x}, {y})");
                }
            }
        }
        assert_eq!(grow_obstacle(&m), dilate(&m, OBSTACLE_MARGIN_PX));
    }

    #[test]
    fn obstacle_mask_is_the_low_threshold_foreground() {
        let bg = RgbImage::from_pixel(6, 6, image::Rgb([10, 10, 10]));
        let mut scene = bg.clone();
        scene.put_pixel(2, 2, image::Rgb([200, 10, 10]));
        scene.put_pixel(5, 0, image::Rgb([10, 30, 10])); // 20 > 8: an obstacle rim
        scene.put_pixel(0, 5, image::Rgb([10, 18, 10])); // 8 <= threshold: not obstacle
        let m = obstacle_mask(&scene, &bg, 24).unwrap();
        let bits = m.to_bits();
        for y in 0..6u32 {
            for x in 0..6u32 {
                let r = OBSTACLE_MARGIN_PX;
                let want = (x.abs_diff(2) <= r && y.abs_diff(2) <= r)
                    || (x.abs_diff(5) <= r && y.abs_diff(0) <= r);
                assert_eq!(bits[(y * 6 + x) as usize], want, "({x}, {y})");
            }
        }
        let small = RgbImage::new(5, 6);
        assert!(matches!(
            obstacle_mask(&small, &bg, 24),
            Err(CollisionError::ImageSize { .. })
        ));
    }

    #[test]
    fn scene_images_per_view_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let scenes = dir.path().join("s/obstacle_scene");
        std::fs::create_dir_all(&scenes).unwrap();
        let a = RgbImage::from_pixel(4, 3, image::Rgb([1, 2, 3]));
        a.save(scenes.join("top.png")).unwrap();
        let got = scene_images(&dir.path().join("s"), [("top", 4, 3)]).unwrap();
        assert_eq!(got, vec![a.clone()]);
        // The folder itself may hold the views.
        assert_eq!(scene_images(&scenes, [("top", 4, 3)]).unwrap(), vec![a]);
        let e = scene_images(&scenes, [("side", 4, 3)]).unwrap_err();
        assert!(
            matches!(&e, SceneError::Missing { view, .. } if view == "side"),
            "{e}"
        );
        let e = scene_images(&scenes, [("top", 5, 3)]).unwrap_err();
        assert!(matches!(
            e,
            SceneError::Size {
                got: (4, 3),
                want: (5, 3),
                ..
            }
        ));
        // One unnamed view: the single PNG, whatever its name.
        assert_eq!(scene_images(&scenes, [("", 4, 3)]).unwrap().len(), 1);
        RgbImage::new(4, 3).save(scenes.join("other.png")).unwrap();
        let e = scene_images(&scenes, [("", 4, 3)]).unwrap_err();
        assert!(matches!(e, SceneError::SeveralPngs { count: 2, .. }));
    }
}
