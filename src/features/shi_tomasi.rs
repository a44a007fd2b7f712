//! Shi-Tomasi "good features to track" corners (Shi and Tomasi, CVPR 1994), computed the way
//! OpenCV's `goodFeaturesToTrack` does with `useHarrisDetector = false`, so that corner sets
//! (and the ST-H metric and JNST planner built on them) match what the thesis used.
//!
//! The pipeline, step by step as in OpenCV (`cornerMinEigenVal` then the selection):
//!
//! ```text
//! image ─Sobel 3x3─> (Ix, Iy) ─products─> (Ix², IxIy, Iy²) ─box blockSize²─> M(x, y)
//!   M ─min eigenvalue─> λ(x, y) ─keep λ > quality·max λ─> ─3x3 local maxima, not on the border─>
//!   ─sort by λ (desc.)─> ─greedy: drop corners closer than min_distance to a kept one─> corners
//! ```
//!
//! Borders are `BORDER_REFLECT_101` (OpenCV's default) for the Sobel and the box filter.
//! Gradients and window sums are exact integers here (OpenCV uses `f32`), so ties are real
//! ties; they are broken as OpenCV does, the later pixel in row-major order first.

use image::GrayImage;
use thiserror::Error;

/// Errors of the Shi-Tomasi detector: parameters out of range.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ShiTomasiError {
    /// `block_size` must be odd and at least 1.
    #[error("Shi-Tomasi block_size is {0}; it must be an odd number >= 1 (OpenCV's default is 3)")]
    BadBlockSize(usize),
    /// `quality_level` must lie in (0, 1].
    #[error("Shi-Tomasi quality_level is {0}; it must be in (0, 1] (typical: 0.01)")]
    BadQuality(f64),
    /// `min_distance` must be finite and >= 0.
    #[error("Shi-Tomasi min_distance is {0}; it must be a finite number of pixels >= 0")]
    BadMinDistance(f64),
}

/// Parameters of [`good_features_to_track`], named as OpenCV's.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShiTomasiParams {
    /// Most corners returned, strongest first; 0 = no limit. Default: 0.
    pub max_corners: usize,
    /// Corners weaker than `quality_level` times the strongest one are dropped. Default: 0.01.
    pub quality_level: f64,
    /// Smallest Euclidean distance in pixels between two returned corners (a corner closer
    /// than this to a stronger kept one is dropped). Default: 3.
    pub min_distance: f64,
    /// Side of the square window summing the gradient products, in pixels (odd). Default: 3.
    pub block_size: usize,
}

impl Default for ShiTomasiParams {
    fn default() -> Self {
        ShiTomasiParams {
            max_corners: 0,
            quality_level: 0.01,
            min_distance: 3.0,
            block_size: 3,
        }
    }
}

impl ShiTomasiParams {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ShiTomasiError> {
        if self.block_size == 0 || self.block_size.is_multiple_of(2) {
            return Err(ShiTomasiError::BadBlockSize(self.block_size));
        }
        if !(self.quality_level > 0.0 && self.quality_level <= 1.0) {
            return Err(ShiTomasiError::BadQuality(self.quality_level));
        }
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return Err(ShiTomasiError::BadMinDistance(self.min_distance));
        }
        Ok(())
    }
}

/// One detected corner: integer pixel position (column `x`, row `y`, origin top-left) and
/// its response (the smaller eigenvalue of the structure tensor, in OpenCV's scaling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// Column, pixels.
    pub x: u32,
    /// Row, pixels.
    pub y: u32,
    /// Minimum eigenvalue of the windowed structure tensor (OpenCV `cornerMinEigenVal` units).
    pub response: f64,
}

#[inline]
fn reflect101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let mut i = i;
    // One reflection suffices for the offsets used here (|offset| <= radius < n), but loop so
    // that a tiny image with a big window is still in range.
    loop {
        if i < 0 {
            i = -i;
        } else if i >= n {
            i = 2 * n - 2 - i;
        } else {
            return i as usize;
        }
    }
}

/// The minimum-eigenvalue map of `image` (OpenCV `cornerMinEigenVal(image, block_size, 3)`),
/// row-major, one value per pixel.
///
/// # Complexity
/// O(w·h) time (separable window sums) and O(w·h) auxiliary space.
pub fn min_eigen_map(image: &GrayImage, block_size: usize) -> Vec<f64> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let px = image.as_raw();
    let at = |x: isize, y: isize| px[reflect101(y, h) * w + reflect101(x, w)] as i64;
    // Sobel 3x3, exact integers.
    let mut prods = vec![[0i64; 3]; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let dx = (at(x + 1, y - 1) - at(x - 1, y - 1))
                + 2 * (at(x + 1, y) - at(x - 1, y))
                + (at(x + 1, y + 1) - at(x - 1, y + 1));
            let dy = (at(x - 1, y + 1) - at(x - 1, y - 1))
                + 2 * (at(x, y + 1) - at(x, y - 1))
                + (at(x + 1, y + 1) - at(x + 1, y - 1));
            prods[y as usize * w + x as usize] = [dx * dx, dx * dy, dy * dy];
        }
    }
    // Unnormalised box sum over block_size x block_size, reflect-101 border, separable.
    let r = (block_size / 2) as isize;
    let mut rows = vec![[0i64; 3]; w * h];
    for y in 0..h {
        for x in 0..w as isize {
            let mut s = [0i64; 3];
            for o in -r..=r {
                let p = prods[y * w + reflect101(x + o, w)];
                s[0] += p[0];
                s[1] += p[1];
                s[2] += p[2];
            }
            rows[y * w + x as usize] = s;
        }
    }
    // OpenCV scales the Sobel output by 1 / (2^(ksize-1) * blockSize * 255) for 8-bit input.
    let scale = 1.0 / (4.0 * block_size as f64 * 255.0);
    let s2 = scale * scale;
    let mut out = vec![0f64; w * h];
    for y in 0..h as isize {
        for x in 0..w {
            let mut s = [0i64; 3];
            for o in -r..=r {
                let p = rows[reflect101(y + o, h) * w + x];
                s[0] += p[0];
                s[1] += p[1];
                s[2] += p[2];
            }
            let a = s[0] as f64 * s2 * 0.5;
            let b = s[1] as f64 * s2;
            let c = s[2] as f64 * s2 * 0.5;
            let l = (a + c) - ((a - c) * (a - c) + b * b).sqrt();
            out[y as usize * w + x] = l.max(0.0);
        }
    }
    out
}

/// Shi-Tomasi corners of `image`, strongest first, as OpenCV's
/// `goodFeaturesToTrack(image, max_corners, quality_level, min_distance, noArray(),
/// block_size, gradientSize = 3, useHarrisDetector = false)`.
///
/// # Arguments
/// * `image` - 8-bit grey image (for a robot link: its binary mask, 0 / 255).
/// * `params` - see [`ShiTomasiParams`].
///
/// # Returns
/// The corners, sorted by decreasing response (ties: later pixel in row-major order first).
/// Empty for a flat image. Pixels on the one-pixel image border are never corners.
///
/// # Complexity
/// O(w·h + c log c) time for c candidate local maxima (the minimum-distance pass uses a grid
/// of `min_distance` cells, so it is O(c) for well-spread corners), O(w·h) auxiliary space.
///
/// # Example
/// ```
/// use image::GrayImage;
/// use visual_roadmap::features::shi_tomasi::{good_features_to_track, ShiTomasiParams};
/// let mut img = GrayImage::new(20, 20);
/// for y in 5..15 { for x in 5..15 { img.put_pixel(x, y, image::Luma([255])); } }
/// let corners = good_features_to_track(&img, &ShiTomasiParams::default()).unwrap();
/// assert_eq!(corners.len(), 4); // the square's four corners
/// ```
pub fn good_features_to_track(
    image: &GrayImage,
    params: &ShiTomasiParams,
) -> Result<Vec<Corner>, ShiTomasiError> {
    params.validate()?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w < 3 || h < 3 {
        return Ok(Vec::new());
    }
    let eig = min_eigen_map(image, params.block_size);
    let max = eig.iter().copied().fold(0.0f64, f64::max);
    if max <= 0.0 {
        return Ok(Vec::new());
    }
    let thresh = max * params.quality_level;
    let val = |x: usize, y: usize| {
        let v = eig[y * w + x];
        if v > thresh { v } else { 0.0 }
    };
    // Candidates: non-zero 3x3 local maxima (dilation equals the value), border excluded.
    let mut cand: Vec<(f64, usize)> = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = val(x, y);
            if v == 0.0 {
                continue;
            }
            let mut is_max = true;
            'n: for yy in y - 1..=y + 1 {
                for xx in x - 1..=x + 1 {
                    if val(xx, yy) > v {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                cand.push((v, y * w + x));
            }
        }
    }
    cand.sort_by(|a, b| b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)));
    let limit = if params.max_corners == 0 {
        usize::MAX
    } else {
        params.max_corners
    };
    let mut out = Vec::new();
    if params.min_distance < 1.0 {
        for &(v, i) in cand.iter().take(limit) {
            out.push(Corner {
                x: (i % w) as u32,
                y: (i / w) as u32,
                response: v,
            });
        }
        return Ok(out);
    }
    // Grid of cells of side round(min_distance): a corner closer than min_distance to a kept
    // one is in the same or an adjacent cell, so the test below equals a brute-force scan.
    let cell = (params.min_distance.round() as usize).max(1);
    let (gw, gh) = (w.div_ceil(cell), h.div_ceil(cell));
    let mut grid: Vec<Vec<(u32, u32)>> = vec![Vec::new(); gw * gh];
    let md2 = params.min_distance * params.min_distance;
    for &(v, i) in &cand {
        let (x, y) = (i % w, i / w);
        let (cx, cy) = (x / cell, y / cell);
        let mut good = true;
        'g: for gy in cy.saturating_sub(1)..=(cy + 1).min(gh - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(gw - 1) {
                for &(px, py) in &grid[gy * gw + gx] {
                    let dx = x as f64 - px as f64;
                    let dy = y as f64 - py as f64;
                    if dx * dx + dy * dy < md2 {
                        good = false;
                        break 'g;
                    }
                }
            }
        }
        if good {
            grid[cy * gw + cx].push((x as u32, y as u32));
            out.push(Corner {
                x: x as u32,
                y: y as u32,
                response: v,
            });
            if out.len() == limit {
                break;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect101_matches_opencv() {
        // OpenCV BORDER_REFLECT_101: gfedcb|abcdefgh|gfedcba
        assert_eq!(reflect101(-1, 8), 1);
        assert_eq!(reflect101(-2, 8), 2);
        assert_eq!(reflect101(8, 8), 6);
        assert_eq!(reflect101(9, 8), 5);
        assert_eq!(reflect101(3, 8), 3);
        assert_eq!(reflect101(5, 1), 0);
    }

    #[test]
    fn flat_image_has_no_corners() {
        let img = GrayImage::from_pixel(16, 16, image::Luma([77]));
        assert!(
            good_features_to_track(&img, &ShiTomasiParams::default())
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn bad_params_are_errors() {
        let img = GrayImage::new(8, 8);
        let p = ShiTomasiParams {
            block_size: 4,
            ..Default::default()
        };
        assert_eq!(
            good_features_to_track(&img, &p),
            Err(ShiTomasiError::BadBlockSize(4))
        );
        let p = ShiTomasiParams {
            quality_level: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            good_features_to_track(&img, &p),
            Err(ShiTomasiError::BadQuality(..))
        ));
    }

    #[test]
    fn min_distance_is_respected_and_order_is_by_response() {
        let mut img = GrayImage::new(40, 40);
        for (x, y) in [(5u32, 5u32), (9, 7), (30, 30), (31, 12)] {
            for yy in y..y + 6 {
                for xx in x..x + 6 {
                    img.put_pixel(xx, yy, image::Luma([255]));
                }
            }
        }
        let p = ShiTomasiParams {
            min_distance: 4.0,
            ..Default::default()
        };
        let c = good_features_to_track(&img, &p).unwrap();
        for i in 0..c.len() {
            for j in 0..i {
                let dx = c[i].x as f64 - c[j].x as f64;
                let dy = c[i].y as f64 - c[j].y as f64;
                assert!(dx * dx + dy * dy >= 16.0);
            }
            if i > 0 {
                assert!(c[i - 1].response >= c[i].response);
            }
        }
        let p1 = ShiTomasiParams {
            max_corners: 3,
            ..p
        };
        assert_eq!(good_features_to_track(&img, &p1).unwrap(), c[..3].to_vec());
    }
}
