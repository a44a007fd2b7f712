//! Foreground extraction (thesis "Background Subtraction"): robot and obstacle pixels as
//! [`RleMask`]s, from exact `masks/` images or by difference from a background image (given,
//! or the mean of all images of the view, computed streaming).

use super::{CollisionError, RleMask};
use image::{DynamicImage, RgbImage};

/// Default foreground threshold: a pixel is foreground when some channel differs from the
/// background by more than this many levels (of 255).
///
/// Chosen by measuring mask agreement on generated arm images with exact masks
/// (`docs/collision.md`, "Choosing the threshold"): anti-aliased edges and sensor-like noise
/// of a few levels must stay background, while robot links darker or lighter than the scene
/// by a few tens of levels must be foreground. With the mean-image background the mean is
/// pulled towards the robot's colours where the robot often is, which shrinks differences; 24
/// keeps agreement above 99.5% in both settings.
pub const DEFAULT_THRESHOLD: u8 = 24;

/// Foreground of `image` against `background`: pixels where the largest per-channel absolute
/// difference is **greater than** `threshold`.
///
/// # Errors
/// [`CollisionError::ImageSize`] when the two images differ in size.
///
/// # Complexity
/// O(width * height).
pub fn foreground_mask(
    image: &RgbImage,
    background: &RgbImage,
    threshold: u8,
) -> Result<RleMask, CollisionError> {
    if image.dimensions() != background.dimensions() {
        let (w, h) = image.dimensions();
        let (bw, bh) = background.dimensions();
        return Err(CollisionError::ImageSize {
            width: w,
            height: h,
            bg_width: bw,
            bg_height: bh,
        });
    }
    let (a, b) = (image.as_raw(), background.as_raw());
    Ok(RleMask::from_predicate(
        image.width(),
        image.height(),
        |i| {
            let p = 3 * i;
            (0..3).any(|c| a[p + c].abs_diff(b[p + c]) > threshold)
        },
    ))
}

/// Foreground of an exact mask image (`masks/<view>/<name>.png`): a pixel is foreground when
/// any channel is non-zero (0 = background), whatever the image's colour type; alpha is
/// ignored.
pub fn mask_from_image(mask: &DynamicImage) -> RleMask {
    match mask {
        DynamicImage::ImageLuma8(g) => RleMask::from_gray(g, 0),
        other => {
            let rgb = other.to_rgb8();
            let raw = rgb.as_raw();
            RleMask::from_predicate(rgb.width(), rgb.height(), |i| {
                raw[3 * i..3 * i + 3].iter().any(|&c| c != 0)
            })
        }
    }
}

/// The mean image of a view, accumulated one image at a time (the thesis's background when
/// none is given). Memory: 8 bytes per channel per pixel, whatever the number of images.
#[derive(Debug, Clone)]
pub struct MeanBackground {
    width: u32,
    height: u32,
    sums: Vec<u64>,
    count: u64,
}

impl MeanBackground {
    /// An empty accumulator for `width x height` images.
    pub fn new(width: u32, height: u32) -> MeanBackground {
        MeanBackground {
            width,
            height,
            sums: vec![0; 3 * width as usize * height as usize],
            count: 0,
        }
    }

    /// Adds one image.
    ///
    /// # Errors
    /// [`CollisionError::ImageSize`] when its size differs from the accumulator's.
    pub fn add(&mut self, image: &RgbImage) -> Result<(), CollisionError> {
        if image.dimensions() != (self.width, self.height) {
            return Err(CollisionError::ImageSize {
                width: image.width(),
                height: image.height(),
                bg_width: self.width,
                bg_height: self.height,
            });
        }
        for (s, &p) in self.sums.iter_mut().zip(image.as_raw()) {
            *s += u64::from(p);
        }
        self.count += 1;
        Ok(())
    }

    /// Number of images added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The mean image, rounded to the nearest level; `None` when no image was added.
    pub fn mean(&self) -> Option<RgbImage> {
        if self.count == 0 {
            return None;
        }
        let n = self.count;
        let data = self.sums.iter().map(|&s| ((s + n / 2) / n) as u8).collect();
        RgbImage::from_raw(self.width, self.height, data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, Luma, Rgb};

    #[test]
    fn threshold_is_strictly_greater_on_the_largest_channel() {
        let bg = RgbImage::from_pixel(3, 1, Rgb([100, 100, 100]));
        let mut img = bg.clone();
        img.put_pixel(0, 0, Rgb([124, 100, 100])); // diff 24: background
        img.put_pixel(1, 0, Rgb([100, 100, 75])); // diff 25 in blue: foreground
        img.put_pixel(2, 0, Rgb([110, 90, 120])); // all below: background
        let m = foreground_mask(&img, &bg, 24).unwrap();
        assert_eq!(m.to_bits(), vec![false, true, false]);
        let small = RgbImage::new(2, 1);
        assert!(matches!(
            foreground_mask(&small, &bg, 24),
            Err(CollisionError::ImageSize { .. })
        ));
    }

    #[test]
    fn mean_background_rounds_and_masks_read_nonzero() {
        let mut acc = MeanBackground::new(1, 1);
        assert!(acc.mean().is_none());
        acc.add(&RgbImage::from_pixel(1, 1, Rgb([0, 10, 255])))
            .unwrap();
        acc.add(&RgbImage::from_pixel(1, 1, Rgb([1, 11, 255])))
            .unwrap();
        assert_eq!(acc.mean().unwrap().get_pixel(0, 0), &Rgb([1, 11, 255]));
        assert!(matches!(
            acc.add(&RgbImage::new(2, 1)),
            Err(CollisionError::ImageSize { .. })
        ));
        let mut g = GrayImage::new(2, 1);
        g.put_pixel(1, 0, Luma([1]));
        assert_eq!(
            mask_from_image(&DynamicImage::ImageLuma8(g)).to_bits(),
            vec![false, true]
        );
        let mut c = RgbImage::new(2, 1);
        c.put_pixel(0, 0, Rgb([0, 0, 3]));
        assert_eq!(
            mask_from_image(&DynamicImage::ImageRgb8(c)).to_bits(),
            vec![true, false]
        );
    }
}
