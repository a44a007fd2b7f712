//! Obstacles for a baked roadmap from obstacle-scene images (`obstacle_scene/<view>.png`):
//! the obstacle foreground is the scene's difference from the set's background (given, or
//! the mean image, as the robot's masks were made).

use anyhow::{Context, Result, bail};
use image::RgbImage;
use std::path::{Path, PathBuf};
use visual_roadmap::bake::NoProgress;
use visual_roadmap::collision::{ObstacleMasks, RleMask, foreground_mask};
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::roadmap::Roadmap;

/// The obstacle scenes of `folder`, one image per roadmap view: `folder/obstacle_scene/<view>.png`
/// (an image set or a named scene such as `<set>/scenes/narrow`), or `folder/<view>.png`. A
/// flat one-view roadmap takes the single image there.
pub fn scene_images(folder: &Path, roadmap: &Roadmap) -> Result<Vec<RgbImage>> {
    let dir = if folder.join("obstacle_scene").is_dir() {
        folder.join("obstacle_scene")
    } else {
        folder.to_path_buf()
    };
    let mut out = Vec::new();
    for view in roadmap.views() {
        let path = if view.name.is_empty() {
            let pngs: Vec<PathBuf> = std::fs::read_dir(&dir)
                .with_context(|| format!("reading {}", dir.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "png"))
                .collect();
            match &pngs[..] {
                [one] => one.clone(),
                [] => bail!(
                    "{} holds no obstacle scene PNG for the roadmap's single view",
                    dir.display()
                ),
                _ => bail!(
                    "{} holds {} PNGs; a one-view roadmap needs exactly one obstacle scene",
                    dir.display(),
                    pngs.len()
                ),
            }
        } else {
            dir.join(format!("{}.png", view.name))
        };
        if !path.is_file() {
            bail!(
                "no obstacle scene for view {:?}: expected {} (an obstacle folder holds obstacle_scene/<view>.png for every view of the roadmap)",
                view.name,
                path.display()
            );
        }
        let img = image::open(&path)
            .with_context(|| format!("reading obstacle scene {}", path.display()))?
            .into_rgb8();
        if img.dimensions() != (view.width, view.height) {
            bail!(
                "obstacle scene {} is {}x{}, the roadmap's view {:?} is {}x{}: render the scene from the same camera",
                path.display(),
                img.width(),
                img.height(),
                view.name,
                view.width,
                view.height
            );
        }
        out.push(img);
    }
    Ok(out)
}

/// The background of every view of the roadmap's image set: `background/<view>.png`, else the
/// mean of the view's images (the thesis's background subtraction).
pub fn backgrounds(roadmap: &Roadmap) -> Result<Vec<RgbImage>> {
    let set_path = roadmap.image_set_path();
    let set = ImageSet::open(&set_path).with_context(|| {
        format!(
            "opening the roadmap's image set {} for its background",
            set_path.display()
        )
    })?;
    (0..set.views().len())
        .map(|vi| Ok(visual_roadmap::bake::view_background(&set, vi, &NoProgress)?.0))
        .collect()
}

/// Obstacle foregrounds are grown by this many pixels (square neighbourhood): anti-aliased
/// obstacle edges fall below the foreground threshold, and a collision test must err towards
/// "colliding" (thesis: the visual test is conservative). Measured on the bundled arm3 set,
/// scene `boxes`: without the margin 32 of 3,000 nodes were marked free although they touch
/// the exact obstacle mask; with 1 px, none (docs/planning-cli.md).
pub const OBSTACLE_MARGIN_PX: u32 = 1;

/// `mask` grown by `r` pixels in every direction (Chebyshev distance).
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

/// Obstacle masks of the scenes in `folder` for `roadmap`, by background difference at the
/// roadmap's mask threshold. Returns the masks and the scene images (for rendering).
pub fn load(
    folder: &Path,
    roadmap: &Roadmap,
    backgrounds: &[RgbImage],
) -> Result<(ObstacleMasks, Vec<RgbImage>)> {
    let scenes = scene_images(folder, roadmap)?;
    let threshold = roadmap
        .mask_info()
        .map(|m| m.1)
        .unwrap_or(visual_roadmap::collision::DEFAULT_THRESHOLD);
    let views = scenes
        .iter()
        .zip(backgrounds)
        .map(|(s, bg)| foreground_mask(s, bg, threshold).map(|m| dilate(&m, OBSTACLE_MARGIN_PX)))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((ObstacleMasks::new(views), scenes))
}

/// The foreground threshold the roadmap's masks were made with (the default for a roadmap
/// without masks): obstacles and query images must be cut out the same way.
pub fn mask_threshold(roadmap: &Roadmap) -> u8 {
    roadmap
        .mask_info()
        .map(|m| m.1)
        .unwrap_or(visual_roadmap::collision::DEFAULT_THRESHOLD)
}
