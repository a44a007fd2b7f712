//! Contact sheets of body-schema sets: the obstacle scenes, then `arm` images framed red
//! (arm over the body), blue (hand touching it from outside) or green (free) by the truth,
//! then the same poses' `hand` images.

use std::path::Path;

use image::{Rgb, RgbImage, imageops};

use super::BodyError;
use super::generate::TOUCH_EPS;
use super::truth::BodySet;
use crate::robots::generate::image_name;

fn load(path: &Path) -> Result<RgbImage, BodyError> {
    image::open(path)
        .map(|i| i.to_rgb8())
        .map_err(|e| BodyError::Read {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })
}

/// A sheet of the set at `dir`: `tiles` arm images (and their hand images), six per row,
/// each upscaled `scale` times.
///
/// # Errors
/// Unreadable set files.
pub fn body_contact_sheet(dir: &Path, tiles: usize, scale: u32) -> Result<RgbImage, BodyError> {
    let set = BodySet::open(dir)?;
    let world = set.world();
    let mut list: Vec<(RgbImage, Rgb<u8>)> = Vec::new();
    for sc in &world.scenes {
        let p = dir
            .join("scenes")
            .join(&sc.name)
            .join("obstacle_scene/arm.png");
        list.push((load(&p)?, Rgb([250, 250, 250])));
    }
    let n = tiles.min(world.count);
    for view in ["arm", "hand"] {
        for i in 0..n {
            let name = image_name(i, world.count);
            let q = &set.poses()[i];
            let frame = if set.truth().self_contact(q) {
                Rgb([220, 30, 30])
            } else if set.truth().touching(q, TOUCH_EPS).is_some() {
                Rgb([40, 90, 230])
            } else {
                Rgb([40, 190, 60])
            };
            list.push((load(&dir.join("images").join(view).join(&name))?, frame));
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
    for (k, (img, frame)) in list.iter().enumerate() {
        let (x, y) = (
            pad + (k % cols) as u32 * (tw + pad),
            pad + (k / cols) as u32 * (th + pad),
        );
        for yy in y - 2..y + th + 2 {
            for xx in x - 2..x + tw + 2 {
                sheet.put_pixel(xx, yy, *frame);
            }
        }
        let up = imageops::resize(img, tw, th, imageops::FilterType::Nearest);
        imageops::replace(&mut sheet, &up, x as i64, y as i64);
    }
    Ok(sheet)
}
