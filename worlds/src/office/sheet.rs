//! Contact sheets of an office set (gaze image beside head image, upscaled), for looking at
//! what the generator makes; the docs' figures are made with these.

use super::generate::OfficeTruth;
use super::render::OfficeRenderer;
use super::scene::Category;
use image::{Rgb, RgbImage, imageops};
use std::path::Path;

/// Sheet background and the gap between tiles, pixels.
const PAPER: Rgb<u8> = Rgb([255, 255, 255]);
const GAP: u32 = 6;
const SWATCH: u32 = 12;

/// One tile: the gaze image and the head image side by side, each scaled by `scale`
/// (nearest neighbour, so pixels stay visible).
fn tile(renderer: &OfficeRenderer<'_>, truth: &OfficeTruth, i: usize, scale: u32) -> RgbImage {
    let pose = truth.poses[i];
    let g = renderer.render_gaze(pose);
    let h = renderer.render_head(pose);
    let up = |img: &RgbImage| {
        imageops::resize(
            img,
            img.width() * scale,
            img.height() * scale,
            imageops::Nearest,
        )
    };
    let (g, h) = (up(&g), up(&h));
    let mut t = RgbImage::from_pixel(g.width() + 2 + h.width(), g.height().max(h.height()), PAPER);
    imageops::replace(&mut t, &g, 0, 0);
    imageops::replace(&mut t, &h, i64::from(g.width() + 2), 0);
    // A cross on the gaze image's centre pixel corners: where the label's centre ray goes.
    let (cx, cy) = (g.width() / 2, g.height() / 2);
    for d in 0..scale.min(4) {
        for (x, y) in [
            (cx - 1 - d, cy),
            (cx + d, cy),
            (cx, cy - 1 - d),
            (cx, cy + d),
        ] {
            if x < g.width() && y < g.height() {
                t.put_pixel(x, y, Rgb([255, 0, 255]));
            }
        }
    }
    t
}

/// A sheet with one row per category: a swatch of the category's colour (that of its first
/// object, white for a category with no object) then its exemplars as gaze|head tiles.
pub fn exemplar_sheet(renderer: &OfficeRenderer<'_>, truth: &OfficeTruth, scale: u32) -> RgbImage {
    let rows: Vec<(Category, Vec<RgbImage>)> = truth
        .exemplars
        .iter()
        .map(|(c, idx)| {
            (
                *c,
                idx.iter()
                    .map(|&i| tile(renderer, truth, i, scale))
                    .collect(),
            )
        })
        .collect();
    let colour = |c: Category| {
        renderer
            .scene()
            .objects
            .iter()
            .find(|o| o.category == c)
            .map_or(PAPER, |o| Rgb(o.color))
    };
    grid(
        rows.into_iter()
            .map(|(c, tiles)| (Some(colour(c)), tiles))
            .collect(),
    )
}

/// A sheet of the first `count` images in `cols` columns (the sampled distribution as it is).
pub fn sample_sheet(
    renderer: &OfficeRenderer<'_>,
    truth: &OfficeTruth,
    count: usize,
    cols: usize,
    scale: u32,
) -> RgbImage {
    let tiles: Vec<RgbImage> = (0..count.min(truth.poses.len()))
        .map(|i| tile(renderer, truth, i, scale))
        .collect();
    grid(
        tiles
            .chunks(cols.max(1))
            .map(|r| (None, r.to_vec()))
            .collect(),
    )
}

fn grid(rows: Vec<(Option<Rgb<u8>>, Vec<RgbImage>)>) -> RgbImage {
    let tw = rows
        .iter()
        .flat_map(|r| r.1.iter())
        .map(|t| t.width())
        .max()
        .unwrap_or(1);
    let th = rows
        .iter()
        .flat_map(|r| r.1.iter())
        .map(|t| t.height())
        .max()
        .unwrap_or(1);
    let cols = rows.iter().map(|r| r.1.len()).max().unwrap_or(1).max(1) as u32;
    let left = if rows.iter().any(|r| r.0.is_some()) {
        SWATCH + GAP
    } else {
        0
    };
    let w = GAP + left + cols * (tw + GAP);
    let h = GAP + rows.len() as u32 * (th + GAP);
    let mut sheet = RgbImage::from_pixel(w, h, PAPER);
    for (r, (swatch, tiles)) in rows.iter().enumerate() {
        let y = GAP + r as u32 * (th + GAP);
        if let Some(c) = swatch {
            for yy in y..y + th {
                for xx in GAP..GAP + SWATCH {
                    sheet.put_pixel(xx, yy, *c);
                }
            }
        }
        for (k, t) in tiles.iter().enumerate() {
            let x = GAP + left + k as u32 * (tw + GAP);
            imageops::replace(&mut sheet, t, i64::from(x), i64::from(y));
        }
    }
    sheet
}

/// Saves `img` as PNG at `path` atomically (temporary file in the same folder, then rename).
pub fn save_png_atomic(img: &RgbImage, path: &Path) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    visual_roadmap::io::write_png_atomic(path, img)
}
