//! Contact sheets of generated robot sets: a small PNG grid to look at what a world shows.

use std::path::Path;

use image::{Rgb, RgbImage, imageops};

use super::RobotError;
use super::truth::TruthSet;

fn load(path: &Path) -> Result<RgbImage, RobotError> {
    image::open(path)
        .map(|i| i.to_rgb8())
        .map_err(|e| RobotError::Read {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })
}

/// Builds a contact sheet of the set at `dir`: per view, the obstacle scene of every scene,
/// then the first images composited over the default scene (robot pixels from the image where
/// its mask is set, the scene elsewhere), each framed green (free) or red (colliding) by the
/// geometric truth of the default scene. Six tiles per row, each upscaled `scale` times.
pub fn contact_sheet(dir: &Path, tiles: usize, scale: u32) -> Result<RgbImage, RobotError> {
    let set = TruthSet::open(dir)?;
    let world = set.world();
    let views = world.view_names();
    let per_view = (tiles / views.len()).max(world.scenes.len() + 1);
    let mut list: Vec<(RgbImage, Option<bool>)> = Vec::new();
    for view in &views {
        for sc in &world.scenes {
            let p = dir
                .join("scenes")
                .join(&sc.name)
                .join("obstacle_scene")
                .join(format!("{view}.png"));
            list.push((load(&p)?, None));
        }
        let scene_img = load(&dir.join("obstacle_scene").join(format!("{view}.png")))?;
        let n_img = (per_view - world.scenes.len()).min(world.count);
        for i in 0..n_img {
            let name = super::generate::image_name(i, world.count);
            let img = load(&dir.join("images").join(view).join(&name))?;
            let mask = load(&dir.join("masks").join(view).join(&name))?;
            let comp = RgbImage::from_fn(img.width(), img.height(), |x, y| {
                if mask.get_pixel(x, y)[0] > 0 {
                    *img.get_pixel(x, y)
                } else {
                    *scene_img.get_pixel(x, y)
                }
            });
            list.push((
                comp,
                Some(set.collides(&set.poses()[i], 0, super::CheckMode::Geometric)),
            ));
        }
    }
    let cols = 6usize;
    let (tw, th) = (world.size * scale, world.size * scale);
    let pad = 4u32;
    let rows = list.len().div_ceil(cols) as u32;
    let mut sheet = RgbImage::from_pixel(
        cols as u32 * (tw + pad) + pad,
        rows * (th + pad) + pad,
        Rgb([40, 40, 40]),
    );
    for (k, (img, verdict)) in list.iter().enumerate() {
        let (x, y) = (
            pad + (k % cols) as u32 * (tw + pad),
            pad + (k / cols) as u32 * (th + pad),
        );
        let frame = match verdict {
            None => Rgb([250, 250, 250]),
            Some(true) => Rgb([220, 30, 30]),
            Some(false) => Rgb([40, 190, 60]),
        };
        for yy in y - 2..y + th + 2 {
            for xx in x - 2..x + tw + 2 {
                sheet.put_pixel(xx, yy, frame);
            }
        }
        let up = imageops::resize(img, tw, th, imageops::FilterType::Nearest);
        imageops::replace(&mut sheet, &up, x as i64, y as i64);
    }
    Ok(sheet)
}
