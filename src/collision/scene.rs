//! Obstacles from obstacle-scene images (`obstacle_scene/<view>.png`): the obstacle foreground
//! is the scene's difference from the set's background less the obstacles' cast shadows
//! ([`shadow_mask`]), grown by a safety margin. This is the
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

/// Shadow test: how far (a fraction of the background's level) each channel of a shadow pixel
/// may be from the background dimmed by the pixel's mean ratio `k` (scene / background), or
/// [`SHADOW_TEXTURE_TOLERANCE`] levels where that is more (dark backgrounds, where 8-bit
/// quantisation and sensor noise outweigh a fraction). A cast shadow dims every channel by one
/// factor; an obstacle's own colour rarely matches the floor's in every channel's proportion.
pub const SHADOW_RATIO_TOLERANCE: f32 = 0.03;

/// Shadow test: the range of the mean ratio scene / background a shadow pixel may have.
pub const SHADOW_RATIO_RANGE: (f32, f32) = (0.3, 0.95);

/// Shadow test: how far (levels of 255, every channel) a shadowed neighbour may be from the
/// background dimmed by the centre pixel's ratio: the background's texture is kept under the
/// shadow wherever it varies more than this.
pub const SHADOW_TEXTURE_TOLERANCE: f32 = 6.0;

/// Background channels darker than this carry too little light to tell a shadow's ratio.
const SHADOW_MIN_BACKGROUND: u8 = 16;

/// The obstacle mask of one view: the pixels where `scene` differs from `background` by more
/// than `threshold.min(OBSTACLE_THRESHOLD)` in some channel ([`foreground_mask`]), less the
/// cast shadows ([`shadow_mask`]), grown by [`OBSTACLE_MARGIN_PX`].
///
/// # Errors
/// [`CollisionError::ImageSize`] when the two images differ in size.
pub fn obstacle_mask(
    scene: &RgbImage,
    background: &RgbImage,
    threshold: u8,
) -> Result<RleMask, CollisionError> {
    obstacle_mask_with(scene, background, threshold, ObstacleShadows::Ignore)
}

/// What an obstacle foreground does with cast shadows (pixels darker than the background by
/// one consistent ratio, its texture kept).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObstacleShadows {
    /// Shadows are not obstacle ([`shadow_mask`] is taken out of the foreground).
    #[default]
    Ignore,
    /// Every pixel that differs from the background is obstacle, shadows included.
    Keep,
}

/// [`obstacle_mask`] with an explicit shadow policy.
///
/// # Errors
/// [`CollisionError::ImageSize`] when the two images differ in size.
pub fn obstacle_mask_with(
    scene: &RgbImage,
    background: &RgbImage,
    threshold: u8,
    shadows: ObstacleShadows,
) -> Result<RleMask, CollisionError> {
    let threshold = threshold.min(OBSTACLE_THRESHOLD);
    let fg = foreground_mask(scene, background, threshold)?;
    let fg = match shadows {
        ObstacleShadows::Keep => fg,
        ObstacleShadows::Ignore => {
            let shadow = shadow_mask(scene, background, threshold)?.to_bits();
            let bits = fg.to_bits();
            RleMask::from_predicate(fg.width(), fg.height(), |i| bits[i] && !shadow[i])
        }
    };
    Ok(grow_obstacle(&fg))
}

/// The cast-shadow pixels of `scene` over `background`: conservative, since a pixel called
/// shadow is one no collision test sees. A pixel is shadow when
/// - it differs from the background by more than `threshold` (it is foreground),
/// - it is darker in every channel, each background channel at least 16 levels, the mean `k`
///   of its per-channel ratios scene / background in [`SHADOW_RATIO_RANGE`], and each channel
///   within [`SHADOW_RATIO_TOLERANCE`] of the background's level (or [`SHADOW_TEXTURE_TOLERANCE`]
///   levels, whichever is more) of the background dimmed by `k`,
/// - every pixel of its 3x3 neighbourhood (the part inside the image, on the border) is either
///   the background dimmed by `k` (within [`SHADOW_TEXTURE_TOLERANCE`] in every channel: the
///   background's texture is kept under it) or the background itself (within `threshold`).
///   A neighbour that is neither is an obstacle's pixel, and the pixel stays obstacle: an
///   obstacle's own grey over a textured floor does not follow the floor's texture, and the
///   rim of a shadow touching its obstacle stays obstacle.
///
/// # Errors
/// [`CollisionError::ImageSize`] when the two images differ in size.
///
/// # Complexity
/// O(w h) time and memory.
pub fn shadow_mask(
    scene: &RgbImage,
    background: &RgbImage,
    threshold: u8,
) -> Result<RleMask, CollisionError> {
    let fg = foreground_mask(scene, background, threshold)?.to_bits();
    let (w, h) = (scene.width() as usize, scene.height() as usize);
    let (s, b) = (scene.as_raw(), background.as_raw());
    let ratio = |p: usize| -> Option<f32> {
        let mut r = [0f32; 3];
        for c in 0..3 {
            if s[3 * p + c] >= b[3 * p + c] || b[3 * p + c] < SHADOW_MIN_BACKGROUND {
                return None;
            }
            r[c] = s[3 * p + c] as f32 / b[3 * p + c] as f32;
        }
        let k = (r[0] + r[1] + r[2]) / 3.0;
        let consistent = (0..3).all(|c| {
            let b = b[3 * p + c] as f32;
            (s[3 * p + c] as f32 - k * b).abs()
                <= (SHADOW_RATIO_TOLERANCE * b).max(SHADOW_TEXTURE_TOLERANCE)
        });
        (consistent && k >= SHADOW_RATIO_RANGE.0 && k <= SHADOW_RATIO_RANGE.1).then_some(k)
    };
    Ok(RleMask::from_predicate(w as u32, h as u32, |i| {
        let (x, y) = (i % w, i / w);
        if !fg[i] {
            return false;
        }
        let Some(k) = ratio(i) else { return false };
        (y.saturating_sub(1)..=(y + 1).min(h - 1)).all(|yy| {
            (x.saturating_sub(1)..=(x + 1).min(w - 1)).all(|xx| {
                let q = 3 * (yy * w + xx);
                let dimmed = (0..3).all(|c| {
                    (s[q + c] as f32 - k * b[q + c] as f32).abs() <= SHADOW_TEXTURE_TOLERANCE
                });
                let background = (0..3).all(|c| s[q + c].abs_diff(b[q + c]) <= threshold);
                dimmed || background
            })
        })
    }))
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
    /// A folder holds an obstacle image for none of the roadmap's views.
    #[error(
        "{} holds no obstacle scene for any view of the roadmap: expected at least one of {}; an obstacle folder holds obstacle_scene/<view>.png for the views that see the obstacle (e.g. <set>/scenes/window)",
        dir.display(),
        expected.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    NoView {
        /// The folder searched.
        dir: PathBuf,
        /// The files expected, one per view.
        expected: Vec<PathBuf>,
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

/// The obstacle scenes of `folder` for the views that have one (`(name, width, height)`, in
/// order; `None` for a view without `<view>.png`): the obstacle rule applies over the views
/// that have an obstacle image ([`crate::collision::ObstacleMasks::from_seen`]). Files as
/// [`scene_images`]; a single unnamed view needs its one PNG.
///
/// # Errors
/// [`SceneError::NoView`] when no view has an image (naming the files expected), else as
/// [`scene_images`] for the images found.
pub fn scene_images_seen<'a>(
    folder: &Path,
    views: impl IntoIterator<Item = (&'a str, u32, u32)>,
) -> Result<Vec<Option<RgbImage>>, SceneError> {
    let dir = scene_dir(folder);
    let mut out = Vec::new();
    let mut expected = Vec::new();
    for (name, width, height) in views {
        if name.is_empty() {
            out.push(Some(scene_image(&dir, name, width, height)?));
            continue;
        }
        let path = dir.join(format!("{name}.png"));
        if path.is_file() {
            out.push(Some(scene_image(&dir, name, width, height)?));
        } else {
            expected.push(path);
            out.push(None);
        }
    }
    if !out.is_empty() && out.iter().all(Option::is_none) {
        return Err(SceneError::NoView { dir, expected });
    }
    Ok(out)
}

/// `folder/obstacle_scene` when it is a folder, else `folder`.
fn scene_dir(folder: &Path) -> PathBuf {
    if folder.join("obstacle_scene").is_dir() {
        folder.join("obstacle_scene")
    } else {
        folder.to_path_buf()
    }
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
    let dir = scene_dir(folder);
    views
        .into_iter()
        .map(|(name, width, height)| scene_image(&dir, name, width, height))
        .collect()
}

/// View `name`'s scene image in `dir` (the one PNG for an unnamed view), checked against the
/// view's size.
fn scene_image(dir: &Path, name: &str, width: u32, height: u32) -> Result<RgbImage, SceneError> {
    let dir = dir.to_path_buf();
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
    Ok(img)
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
    fn cast_shadows_are_not_obstacle_but_the_obstacles_own_pixels_are() {
        // A textured floor (values 100..160 in a pattern), a red box, a grey box whose value
        // is the floor's dimmed by the shadow's own ratio at some pixels, and a shadow: the
        // floor times 0.7 over a region that touches the red box and is crossed by the grey.
        let (w, h) = (24u32, 16u32);
        let floor = |x: u32, y: u32| -> [u8; 3] {
            let v = 100 + 15 * ((x * 7 + y * 13) % 5) as u8;
            [v, v.saturating_sub(10), v.saturating_sub(20)]
        };
        let bg = RgbImage::from_fn(w, h, |x, y| image::Rgb(floor(x, y)));
        let k = 0.7f32;
        let red = |x: u32, y: u32| (2..6).contains(&x) && (3..9).contains(&y);
        let grey = |x: u32, y: u32| (14..17).contains(&x) && (4..8).contains(&y);
        let shadow = |x: u32, y: u32| (6..22).contains(&x) && (2..12).contains(&y);
        let scene = RgbImage::from_fn(w, h, |x, y| {
            let f = floor(x, y);
            if red(x, y) {
                image::Rgb([200, 20, 20])
            } else if grey(x, y) {
                // The floor's middle value dimmed by k in every channel: the grey passes the
                // ratio test wherever the floor is 130 / 120 / 110, not the texture test.
                image::Rgb([(130.0 * k) as u8, (120.0 * k) as u8, (110.0 * k) as u8])
            } else if shadow(x, y) {
                image::Rgb(f.map(|c| (c as f32 * k).round() as u8))
            } else {
                image::Rgb(f)
            }
        });
        let near = |x: u32, y: u32, o: &dyn Fn(u32, u32) -> bool| {
            (x.saturating_sub(1)..=x + 1)
                .any(|xx| (y.saturating_sub(1)..=y + 1).any(|yy| o(xx, yy)))
        };
        let ignore = obstacle_mask(&scene, &bg, 24).unwrap().to_bits();
        let keep = obstacle_mask_with(&scene, &bg, 24, ObstacleShadows::Keep)
            .unwrap()
            .to_bits();
        let mut freed = 0;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if red(x, y) || grey(x, y) {
                    assert!(ignore[i] && keep[i], "obstacle pixel ({x}, {y}) lost");
                } else if shadow(x, y) {
                    assert!(keep[i], "kept shadow ({x}, {y})");
                    let inner = x > 6 && x < 21 && y > 2 && y < 11;
                    if inner && !near(x, y, &red) && !near(x, y, &grey) {
                        assert!(!ignore[i], "shadow pixel ({x}, {y}) called obstacle");
                        freed += 1;
                    }
                } else {
                    assert!(!ignore[i] && !keep[i], "floor ({x}, {y})");
                }
            }
        }
        assert!(freed > 50, "{freed}");
        // The grey box passes the per-pixel ratio test somewhere: the neighbourhood test is
        // what keeps it.
        let grey_ratio_ok = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .any(|(x, y)| grey(x, y) && floor(x, y) == [130, 120, 110]);
        assert!(grey_ratio_ok);
    }

    #[test]
    fn shadows_over_dark_noisy_surfaces_and_at_the_border_are_shadow() {
        // A dark, shaded surface (a robot's pedestal: levels 40..90, a bluish tint) under a
        // shadow of ratio 0.85 that runs off the image's bottom edge, each pixel of scene and
        // background with its own noise of up to 1 level per channel, as a renderer's
        // sensor noise and 8-bit rounding give. A fraction of the level alone (3 % of 60 is
        // 1.8 levels) calls such pixels obstacle; the level floor keeps them shadow. A black
        // box sits in the shadow: its pixels and their rim stay obstacle.
        let (w, h) = (20u32, 14u32);
        let noise = |x: u32, y: u32, c: u32, salt: u32| -> f32 {
            let mut v = (x * 73_856_093) ^ (y * 19_349_663) ^ (c * 83_492_791) ^ salt;
            v ^= v >> 13;
            v = v.wrapping_mul(0x5bd1_e995);
            v ^= v >> 15;
            (v % 3) as f32 - 1.0
        };
        let surface = |x: u32, y: u32| -> [f32; 3] {
            let v = 40.0 + 50.0 * x as f32 / w as f32 + 2.0 * (y % 3) as f32;
            [v, v + 2.0, v + 12.0]
        };
        let px = |v: [f32; 3], x: u32, y: u32, salt: u32| {
            image::Rgb([0, 1, 2].map(|c| (v[c] + noise(x, y, c as u32, salt)).round() as u8))
        };
        let bg = RgbImage::from_fn(w, h, |x, y| px(surface(x, y), x, y, 1));
        let shadow = |x: u32, y: u32| (3..17).contains(&x) && y >= 5;
        let bx = |x: u32, y: u32| (8..11).contains(&x) && (8..10).contains(&y);
        let scene = RgbImage::from_fn(w, h, |x, y| {
            if bx(x, y) {
                image::Rgb([4, 4, 4])
            } else if shadow(x, y) {
                px(surface(x, y).map(|v| v * 0.85), x, y, 2)
            } else {
                *bg.get_pixel(x, y)
            }
        });
        let m = obstacle_mask(&scene, &bg, 24).unwrap().to_bits();
        let (mut shadow_px, mut border_px) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let near_box = (x.saturating_sub(1)..=x + 1)
                    .any(|xx| (y.saturating_sub(1)..=y + 1).any(|yy| bx(xx, yy)));
                if bx(x, y) {
                    assert!(m[i], "box pixel ({x}, {y}) lost");
                } else if shadow(x, y) && !near_box {
                    // The shadow's own edge: the step from lit to shadowed is in the
                    // background's texture only where the texture test allows it.
                    let edge = x == 3 || x == 16 || y == 5;
                    if !edge {
                        assert!(!m[i], "shadow pixel ({x}, {y}) called obstacle");
                        shadow_px += 1;
                        border_px += usize::from(y == h - 1);
                    }
                } else if near_box && !bx(x, y) {
                    assert!(m[i], "rim ({x}, {y}) of the box called shadow");
                }
            }
        }
        assert!(
            shadow_px >= 70 && border_px >= 10,
            "{shadow_px} {border_px}"
        );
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
        // The views that have an image: `side` has none, which is no error while `top` has.
        let a = image::open(scenes.join("top.png")).unwrap().into_rgb8();
        let got = scene_images_seen(&dir.path().join("s"), [("top", 4, 3), ("side", 4, 3)]);
        assert_eq!(got.unwrap(), vec![Some(a), None]);
        let e = scene_images_seen(&scenes, [("side", 4, 3), ("front", 4, 3)]).unwrap_err();
        assert!(
            matches!(&e, SceneError::NoView { expected, .. } if expected.len() == 2),
            "{e}"
        );
        assert!(e.to_string().contains("side.png") && e.to_string().contains("front.png"));
        // An image that is there is still checked.
        let e = scene_images_seen(&scenes, [("top", 5, 3), ("side", 4, 3)]).unwrap_err();
        assert!(matches!(e, SceneError::Size { .. }), "{e}");
    }
}
