//! Drawing a path as the thesis's figures do: the robot's outline (mask boundary) at every node
//! of the path over the obstacle scene, one image per view, coloured from start (green) to goal
//! (orange).

use super::PlanError;
use crate::collision::{CollisionError, NodeMasks, RleMask};
use crate::graph::NodeId;
use image::{Rgb, RgbImage};

/// Colour of the start outline.
pub const START_COLOR: [u8; 3] = [40, 200, 60];
/// Colour of the goal outline.
pub const GOAL_COLOR: [u8; 3] = [255, 140, 0];

/// Calls `f(x, y)` for each boundary pixel of `mask`: a foreground pixel with a 4-neighbour
/// that is background or outside the image.
pub fn for_each_boundary_pixel(mask: &RleMask, mut f: impl FnMut(u32, u32)) {
    let w = mask.width();
    let bits = mask.to_bits();
    let at = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && (x as u32) < w
            && (y as u32) < mask.height()
            && bits[y as usize * w as usize + x as usize]
    };
    for &(s, e) in mask.runs() {
        for i in s..e {
            let (x, y) = (i64::from(i % w), i64::from(i / w));
            if !(at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1)) {
                f(x as u32, y as u32);
            }
        }
    }
}

/// One image per view: `scenes[v]` (the obstacle scene, or the background) with the outline
/// of the robot at every node of `path`, the colour going from [`START_COLOR`] to
/// [`GOAL_COLOR`]; later nodes are drawn over earlier ones, start and goal last so they show.
///
/// # Errors
/// [`PlanError::Collision`] when a scene's size or the number of scenes does not match the
/// roadmap's views; [`PlanError::UnknownNode`] for a node beyond the masks.
///
/// # Complexity
/// O(V * (scene pixels + sum over path nodes of mask pixels)).
pub fn render_path(
    scenes: &[RgbImage],
    masks: &NodeMasks,
    path: &[NodeId],
) -> Result<Vec<RgbImage>, PlanError> {
    if scenes.len() != masks.view_count() {
        return Err(CollisionError::ViewCount {
            expected: masks.view_count(),
            got: scenes.len(),
        }
        .into());
    }
    let n = masks.node_count();
    if let Some(&bad) = path.iter().find(|&&u| u as usize >= n) {
        return Err(PlanError::UnknownNode { node: bad, n });
    }
    let mut out = Vec::with_capacity(scenes.len());
    for (view, scene) in scenes.iter().enumerate() {
        let (w, h) = masks.sizes()[view];
        if scene.dimensions() != (w, h) {
            let (got_w, got_h) = scene.dimensions();
            return Err(CollisionError::ViewSize {
                view,
                want_w: w,
                want_h: h,
                got_w,
                got_h,
            }
            .into());
        }
        let mut img = scene.clone();
        if path.is_empty() {
            out.push(img);
            continue;
        }
        let last = path.len() - 1;
        let mut order: Vec<usize> = (1..last).collect();
        order.push(0);
        if last > 0 {
            order.push(last);
        }
        for k in order {
            let t = if last == 0 {
                0.0
            } else {
                k as f32 / last as f32
            };
            let c: [u8; 3] = std::array::from_fn(|i| {
                (f32::from(START_COLOR[i])
                    + t * (f32::from(GOAL_COLOR[i]) - f32::from(START_COLOR[i])))
                .round() as u8
            });
            for_each_boundary_pixel(masks.get(path[k], view), |x, y| img.put_pixel(x, y, Rgb(c)));
        }
        out.push(img);
    }
    Ok(out)
}

/// Lays the per-view images side by side (left to right) in one image, for a single
/// `--render path.png`. Heights may differ; the canvas is black where a view is shorter.
pub fn side_by_side(views: &[RgbImage]) -> RgbImage {
    let w: u32 = views.iter().map(|v| v.width()).sum();
    let h = views.iter().map(|v| v.height()).max().unwrap_or(0);
    let mut canvas = RgbImage::new(w, h);
    let mut x0 = 0;
    for v in views {
        image::imageops::replace(&mut canvas, v, i64::from(x0), 0);
        x0 += v.width();
    }
    canvas
}
