//! Decoding a set into one `u8` row per configuration: optional grayscale, integer
//! box-filter downscale, the views' images concatenated (stitched).

use std::path::Path;

use image::{DynamicImage, ImageReader, RgbImage};
use serde::{Deserialize, Serialize};

use super::View;
use super::error::{ImageSetError, Size};
use super::scan::{image_error, with_len};

/// How [`ImageSet::load_pixels`](super::ImageSet::load_pixels) turns images into rows.
#[derive(Clone, Serialize, Deserialize, PartialEq, Eq, Debug)]
#[serde(default)]
pub struct PixelOptions {
    /// One luma channel per pixel instead of interleaved RGB.
    /// Luma = round((2126 R + 7152 G + 722 B) / 10000) (Rec. 709 weights on the 8-bit
    /// values; a gray image keeps its values exactly). Default: `false`.
    pub grayscale: bool,
    /// Integer box-filter factor: each output pixel is the rounded mean of an f x f block, so
    /// a w x h view becomes floor(w/f) x floor(h/f) (the right / bottom remainder is
    /// dropped). 1 = no downscale; 0, or a factor larger than a view, is an error.
    /// Default: `1`.
    pub downscale: u32,
}

impl Default for PixelOptions {
    fn default() -> Self {
        PixelOptions {
            grayscale: false,
            downscale: 1,
        }
    }
}

impl PixelOptions {
    /// The row of one configuration that is not in a set (e.g. a query image): its views'
    /// images (same sizes as the set's views, in the same order) turned into bytes exactly as
    /// [`ImageSet::load_pixels_of`](super::ImageSet::load_pixels_of) does.
    ///
    /// # Panics
    /// If an image is smaller than the downscale factor (validate the options first).
    pub fn pixel_row(&self, images: &[&RgbImage]) -> Vec<u8> {
        let mut row = Vec::new();
        for img in images {
            let (w, h) = (
                img.width() / self.downscale.max(1),
                img.height() / self.downscale.max(1),
            );
            let start = row.len();
            row.resize(start + w as usize * h as usize * self.channels(), 0);
            write_view(img, self, &mut row[start..]);
        }
        row
    }

    /// Channels per output pixel: 1 (grayscale) or 3 (RGB).
    pub fn channels(&self) -> usize {
        if self.grayscale { 1 } else { 3 }
    }

    /// The output size of `view`: floor(w/f) x floor(h/f) (0 x 0 for f = 0).
    pub fn view_size(&self, view: &View) -> (u32, u32) {
        let f = self.downscale;
        (
            view.width.checked_div(f).unwrap_or(0),
            view.height.checked_div(f).unwrap_or(0),
        )
    }

    /// Bytes of one view's part of a row.
    pub fn view_len(&self, view: &View) -> usize {
        let (w, h) = self.view_size(view);
        w as usize * h as usize * self.channels()
    }

    /// Bytes per configuration row: the views' parts, concatenated in view order.
    pub fn row_len(&self, views: &[View]) -> usize {
        views.iter().map(|v| self.view_len(v)).sum()
    }

    /// Checks the options against `views`: the factor must be at least 1 and leave every
    /// view at least 1 x 1.
    pub fn validate(&self, views: &[View]) -> Result<(), ImageSetError> {
        if self.downscale == 0 {
            return Err(ImageSetError::BadDownscale);
        }
        for v in views {
            let (w, h) = self.view_size(v);
            if w == 0 || h == 0 {
                return Err(ImageSetError::DownscaleTooLarge {
                    view: v.label(),
                    size: Size::new(v.width, v.height),
                    factor: self.downscale,
                    max: v.width.min(v.height),
                });
            }
        }
        Ok(())
    }
}

/// Decodes `path`; the format is guessed from the content, falling back to the extension,
/// as at open time.
pub(crate) fn decode_dynamic(path: &Path) -> Result<DynamicImage, ImageSetError> {
    let io = |source| ImageSetError::Io {
        path: path.to_path_buf(),
        source,
    };
    ImageReader::open(path)
        .map_err(io)?
        .with_guessed_format()
        .map_err(io)?
        .decode()
        .map_err(|e| image_error(path, e, false))
}

/// [`decode_dynamic`] on bytes held in memory (`path` names them in errors and gives the
/// fallback format by its extension).
pub(crate) fn decode_dynamic_bytes(
    path: &Path,
    bytes: &[u8],
) -> Result<DynamicImage, ImageSetError> {
    let mut reader = ImageReader::new(std::io::Cursor::new(bytes));
    if let Ok(format) = image::ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    reader
        .with_guessed_format()
        .map_err(|source| ImageSetError::Io {
            path: path.to_path_buf(),
            source,
        })?
        .decode()
        .map_err(|e| with_len(image_error(path, e, false), bytes.len()))
}

/// Luma of an 8-bit RGB pixel (Rec. 709 weights, rounded half up).
#[inline]
pub fn luma(r: u8, g: u8, b: u8) -> u8 {
    ((2126 * r as u32 + 7152 * g as u32 + 722 * b as u32 + 5000) / 10000) as u8
}

/// Writes `img` (of `view`'s size) into `out` (`opts.view_len(view)` bytes): optional luma,
/// then the f x f box mean (rounded half up) per channel.
///
/// # Complexity
/// O(w h) time for a w x h image; O(w) auxiliary space.
pub(crate) fn write_view(img: &RgbImage, opts: &PixelOptions, out: &mut [u8]) {
    let c = opts.channels();
    let f = opts.downscale.max(1) as usize;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (ow, oh) = (w / f, h / f);
    let src = img.as_raw();
    let pixel = |x: usize, y: usize, out: &mut [u32]| {
        let p = &src[(y * w + x) * 3..(y * w + x) * 3 + 3];
        if c == 1 {
            out[0] += luma(p[0], p[1], p[2]) as u32;
        } else {
            out[0] += p[0] as u32;
            out[1] += p[1] as u32;
            out[2] += p[2] as u32;
        }
    };
    if f == 1 {
        if c == 3 {
            out.copy_from_slice(&src[..w * h * 3]);
        } else {
            for (o, p) in out.iter_mut().zip(src.chunks_exact(3)) {
                *o = luma(p[0], p[1], p[2]);
            }
        }
        return;
    }
    let n = (f * f) as u32;
    let mut sums = vec![0u32; ow * c];
    for oy in 0..oh {
        sums.fill(0);
        for y in oy * f..oy * f + f {
            for ox in 0..ow {
                let acc = &mut sums[ox * c..ox * c + c];
                for x in ox * f..ox * f + f {
                    pixel(x, y, acc);
                }
            }
        }
        let row = &mut out[oy * ow * c..(oy + 1) * ow * c];
        for (o, &s) in row.iter_mut().zip(&sums) {
            *o = ((s + n / 2) / n) as u8;
        }
    }
}
