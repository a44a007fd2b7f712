//! A generated arm-like scene with its exact foreground mask, shared by `tests/collision.rs`
//! and `benches/figures.rs`.

use image::RgbImage;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Draws a generated arm-like scene: a textured background with noise, and a dark, anti-
/// aliased thick segment (the robot); returns the image and the exact mask (coverage >= 50%).
pub fn arm_image(rng: &mut ChaCha8Rng, bg: &RgbImage, noise: i32) -> (RgbImage, Vec<bool>) {
    let (w, h) = bg.dimensions();
    let (x0, y0) = (
        rng.random_range(0.3..0.7) * w as f32,
        rng.random_range(0.3..0.7) * h as f32,
    );
    let a: f32 = rng.random_range(0.0..std::f32::consts::TAU);
    let (x1, y1) = (x0 + 0.4 * w as f32 * a.cos(), y0 + 0.4 * h as f32 * a.sin());
    let half = 3.0;
    let color = [
        rng.random_range(20..60),
        rng.random_range(60..120),
        rng.random_range(150..230),
    ];
    let mut img = bg.clone();
    let mut exact = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            // 4x4 supersampled coverage of the capsule.
            let mut cov = 0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let (px, py) = (
                        x as f32 + (sx as f32 + 0.5) / 4.0,
                        y as f32 + (sy as f32 + 0.5) / 4.0,
                    );
                    let (dx, dy) = (x1 - x0, y1 - y0);
                    let t =
                        (((px - x0) * dx + (py - y0) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                    let (qx, qy) = (x0 + t * dx - px, y0 + t * dy - py);
                    cov += i32::from(qx * qx + qy * qy <= half * half);
                }
            }
            let p = img.get_pixel_mut(x, y);
            for c in 0..3 {
                let mixed = (i32::from(p[c]) * (16 - cov) + color[c] * cov) / 16;
                p[c] = (mixed + rng.random_range(-noise..=noise)).clamp(0, 255) as u8;
            }
            exact[(y * w + x) as usize] = cov >= 8;
        }
    }
    (img, exact)
}
