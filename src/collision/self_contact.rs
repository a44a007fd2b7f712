//! Self-collision learned from images (thesis ch. 5, "Image Manifolds": the agent "quickly
//! learns to rule out this part of its motion space"): an agent that sees its own body in
//! every image of a view finds the body, and the poses where its arm lies over it, from the
//! set alone.
//!
//! - The **static foreground** S is what is foreground (against the bare scene,
//!   `background/<view>.png`) in nearly all images (share [`SelfContactOptions::static_share`]):
//!   the body, which never moves.
//! - Its **reference** is the per-pixel, per-channel median over all images: the body's own
//!   look. An arm over the body shows as pixels of S that differ from the reference.
//! - The **body** is the largest connected region of S. Other static specks are parts of the
//!   agent that are always there but are not its body (the arm's own root at the shoulder,
//!   seen at every angle): they count as arm.
//! - A pose is in **self-contact** when at least [`SelfContactOptions::min_pixels`] pixels of
//!   the body differ from the reference. Its **arm mask** (the moving part) is its foreground outside S plus the
//!   differing pixels of S: the mask the planner tests against S (as an obstacle) and against
//!   the scene's obstacles, so poses on the boundary (touching the body) stay free.
//!
//! Nothing here reads the generator's truth: the figures against truth are in
//! `docs/body-schema.md`.

use image::RgbImage;
use rayon::prelude::*;

use super::foreground::foreground_mask;
use super::{CollisionError, RleMask};

/// How the body and the contacts are found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfContactOptions {
    /// A pixel is static foreground when it is foreground in at least this share of the
    /// images (default 0.95).
    pub static_share: f64,
    /// Foreground threshold against the background, and change threshold against the
    /// reference: largest per-channel difference, levels of 255 (default the product's
    /// [`DEFAULT_THRESHOLD`](super::DEFAULT_THRESHOLD), 24).
    pub threshold: u8,
    /// Changed pixels of S that make a contact (default 2: one pixel can be sensor noise).
    pub min_pixels: u64,
    /// A static pixel must also look like its median (within `threshold`) in at least this
    /// share of the images (default 0.6): the body is covered by the arm only now and then,
    /// while the rim of the arm's own root (always there, but seen at every angle) is not.
    pub stable_share: f64,
}

impl Default for SelfContactOptions {
    fn default() -> Self {
        SelfContactOptions {
            static_share: 0.95,
            threshold: super::DEFAULT_THRESHOLD,
            min_pixels: 2,
            stable_share: 0.6,
        }
    }
}

/// What was learned of the body from one view of an image set.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    background: RgbImage,
    reference: RgbImage,
    static_mask: RleMask,
    interior: RleMask,
    options: SelfContactOptions,
}

/// A mark on the body (thesis ch. 5: the mouth, the nose), found from the images: a region of
/// the body whose own look differs from the body's colour.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMark {
    /// Its pixels.
    pub mask: RleMask,
    /// Its centroid, pixel coordinates (x, y; pixel centres at +0.5).
    pub centroid: [f64; 2],
}

/// One image's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Pixels of the body that differ from the reference.
    pub changed: u64,
    /// The moving part of the agent (foreground outside the body, plus the body's changed
    /// pixels).
    pub arm: RleMask,
}

impl BodyModel {
    /// Learns the body from the `n` images `image(0..n)` of one view (called twice per
    /// image, in parallel) and the view's bare scene `background`.
    ///
    /// # Errors
    /// What `image` returns (converted), [`CollisionError::ImageSize`] for an image of another
    /// size than the background.
    ///
    /// # Complexity
    /// O(n P) time for n images of P pixels; O(P + n |S|) memory.
    pub fn learn<E: From<CollisionError> + Send>(
        background: &RgbImage,
        n: usize,
        image: impl Fn(usize) -> Result<RgbImage, E> + Sync,
        options: SelfContactOptions,
    ) -> Result<BodyModel, E> {
        let (w, h) = background.dimensions();
        let p = (w * h) as usize;
        let counts = (0..n)
            .into_par_iter()
            .map(|i| -> Result<Vec<u32>, E> {
                let img = image(i)?;
                let fg = foreground_mask(&img, background, options.threshold)?;
                let mut c = vec![0u32; p];
                for &(a, b) in fg.runs() {
                    for v in &mut c[a as usize..b as usize] {
                        *v += 1;
                    }
                }
                Ok(c)
            })
            .try_reduce(
                || vec![0u32; p],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    Ok(a)
                },
            )?;
        let need = (options.static_share * n as f64).ceil().max(1.0) as u32;
        let candidates = RleMask::from_predicate(w, h, |i| counts[i] >= need);
        let pixels: Vec<usize> = candidates
            .runs()
            .iter()
            .flat_map(|&(a, b)| a as usize..b as usize)
            .collect();
        // Values of S's pixels in every image: n x |S| x 3 bytes.
        let values: Vec<Vec<u8>> = (0..n)
            .into_par_iter()
            .map(|i| -> Result<Vec<u8>, E> {
                let img = image(i)?;
                if img.dimensions() != (w, h) {
                    return Err(CollisionError::ImageSize {
                        width: img.width(),
                        height: img.height(),
                        bg_width: w,
                        bg_height: h,
                    }
                    .into());
                }
                let raw = img.as_raw();
                Ok(pixels
                    .iter()
                    .flat_map(|&q| raw[3 * q..3 * q + 3].iter().copied())
                    .collect())
            })
            .collect::<Result<_, _>>()?;
        let mut reference = background.clone();
        let raw = reference.as_mut();
        let mut column = Vec::with_capacity(n);
        let mut stable = vec![false; p];
        let need_stable = (options.stable_share * n as f64).ceil() as usize;
        for (k, &q) in pixels.iter().enumerate() {
            let mut median = [0u8; 3];
            for (ch, m) in median.iter_mut().enumerate() {
                column.clear();
                column.extend(values.iter().map(|v| v[3 * k + ch]));
                let mid = column.len() / 2;
                *m = *column.select_nth_unstable(mid).1;
            }
            let like = values
                .iter()
                .filter(|v| {
                    (0..3).all(|ch| v[3 * k + ch].abs_diff(median[ch]) <= options.threshold)
                })
                .count();
            if like >= need_stable {
                stable[q] = true;
                raw[3 * q..3 * q + 3].copy_from_slice(&median);
            }
        }
        let static_mask = RleMask::from_predicate(w, h, |i| stable[i]);
        let interior = largest_component(w as usize, h as usize, &stable);
        Ok(BodyModel {
            background: background.clone(),
            reference,
            static_mask,
            interior,
            options,
        })
    }

    /// The static foreground S (the body as the images show it).
    pub fn static_mask(&self) -> &RleMask {
        &self.static_mask
    }

    /// The body: the largest 4-connected region of S, where a change is a contact (the
    /// obstacle the planner tests arm masks against).
    pub fn body(&self) -> &RleMask {
        &self.interior
    }

    /// The per-pixel median image (the background outside S).
    pub fn reference(&self) -> &RgbImage {
        &self.reference
    }

    /// The options it was learned with.
    pub fn options(&self) -> SelfContactOptions {
        self.options
    }

    /// The verdict on one image of the view.
    ///
    /// # Errors
    /// [`CollisionError::ImageSize`] for an image of another size.
    ///
    /// # Complexity
    /// O(P) for P pixels.
    pub fn contact(&self, image: &RgbImage) -> Result<Contact, CollisionError> {
        let t = self.options.threshold;
        let fg = foreground_mask(image, &self.background, t)?;
        let changed = foreground_mask(image, &self.reference, t)?.intersection(&self.interior);
        let arm = fg.difference(&self.interior).union(&changed);
        Ok(Contact {
            changed: changed.count(),
            arm,
        })
    }

    /// Whether a verdict is a self-contact (at least `min_pixels` changed pixels of S).
    pub fn is_contact(&self, c: &Contact) -> bool {
        c.changed >= self.options.min_pixels
    }

    /// The marks on the body: the 4-connected regions (2 pixels or more) of body pixels inside
    /// the body (all four neighbours body too: the rim is anti-aliased) whose reference colour
    /// differs from the body's own colour (the per-channel median of the
    /// reference over the body) by more than the threshold in some channel. Ordered by
    /// centroid, top to bottom, then left to right.
    ///
    /// # Complexity
    /// O(P) for P pixels.
    pub fn marks(&self) -> Vec<BodyMark> {
        let (w, h) = self.reference.dimensions();
        let raw = self.reference.as_raw();
        let body: Vec<usize> = self
            .interior
            .runs()
            .iter()
            .flat_map(|&(a, b)| a as usize..b as usize)
            .collect();
        if body.is_empty() {
            return Vec::new();
        }
        let mut own = [0u8; 3];
        let mut column: Vec<u8> = Vec::with_capacity(body.len());
        for (ch, m) in own.iter_mut().enumerate() {
            column.clear();
            column.extend(body.iter().map(|&q| raw[3 * q + ch]));
            let mid = column.len() / 2;
            *m = *column.select_nth_unstable(mid).1;
        }
        let t = self.options.threshold;
        // Inside the body only: its rim is anti-aliased against the floor, not a mark.
        let (wu, hu) = (w as usize, h as usize);
        let mut inside = vec![false; wu * hu];
        for &q in &body {
            inside[q] = true;
        }
        let mut bits = vec![false; wu * hu];
        for &q in &body {
            let (x, y) = (q % wu, q / wu);
            let interior = x > 0
                && y > 0
                && x + 1 < wu
                && y + 1 < hu
                && inside[q - 1]
                && inside[q + 1]
                && inside[q - wu]
                && inside[q + wu];
            bits[q] = interior && (0..3).any(|ch| raw[3 * q + ch].abs_diff(own[ch]) > t);
        }
        let mut marks: Vec<BodyMark> = components(w as usize, h as usize, &bits)
            .into_iter()
            .filter(|c| c.len() >= 2)
            .map(|pixels| {
                let n = pixels.len() as f64;
                let (sx, sy) = pixels.iter().fold((0.0, 0.0), |(x, y), &q| {
                    (
                        x + (q % w as usize) as f64 + 0.5,
                        y + (q / w as usize) as f64 + 0.5,
                    )
                });
                let mut on = vec![false; (w * h) as usize];
                for &q in &pixels {
                    on[q] = true;
                }
                BodyMark {
                    mask: RleMask::from_predicate(w, h, |i| on[i]),
                    centroid: [sx / n, sy / n],
                }
            })
            .collect();
        marks.sort_by(|a, b| {
            a.centroid[1]
                .total_cmp(&b.centroid[1])
                .then(a.centroid[0].total_cmp(&b.centroid[0]))
        });
        marks
    }

    /// For a pose free of self-contact (`contact` its verdict) whose `hand` (its mask in
    /// the same image geometry, e.g. the foreground of its `hand` view) comes within
    /// `radius_px` pixels of the body: the index into `marks` of the mark nearest the pixels
    /// where it touches (a boundary pose, "hand to mouth"). `None` for a self-contact, a hand
    /// away from the body, or no marks.
    ///
    /// # Complexity
    /// O(P + M) for P pixels and M mark pixels.
    pub fn touched_mark(
        &self,
        contact: &Contact,
        hand: &RleMask,
        marks: &[BodyMark],
        radius_px: u32,
    ) -> Option<usize> {
        if self.is_contact(contact) || marks.is_empty() {
            return None;
        }
        let touch = super::scene::dilate(hand, radius_px).intersection(&self.interior);
        let w = touch.width() as usize;
        let (mut n, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
        for &(a, b) in touch.runs() {
            for q in a as usize..b as usize {
                n += 1.0;
                sx += (q % w) as f64 + 0.5;
                sy += (q / w) as f64 + 0.5;
            }
        }
        if n == 0.0 {
            return None;
        }
        let c = [sx / n, sy / n];
        let d = |m: &BodyMark| (m.centroid[0] - c[0]).hypot(m.centroid[1] - c[1]);
        (0..marks.len()).min_by(|&a, &b| d(&marks[a]).total_cmp(&d(&marks[b])))
    }
}

/// The 4-connected regions of `bits` (a `w` x `h` grid, row-major), each its pixel indices,
/// in the order of their first pixel.
fn components(w: usize, h: usize, bits: &[bool]) -> Vec<Vec<usize>> {
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !bits[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut region = Vec::new();
        while let Some(i) = stack.pop() {
            region.push(i);
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if bits[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        region.sort_unstable();
        out.push(region);
    }
    out
}

/// The largest 4-connected region of `bits` (a `w` x `h` grid, row-major), ties to the
/// first found in row-major order.
fn largest_component(w: usize, h: usize, bits: &[bool]) -> RleMask {
    let mut label = vec![0u32; w * h];
    let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !bits[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        let mut size = 0;
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if bits[j] && label[j] == 0 {
                    label[j] = next;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        if size > best_size {
            (best, best_size) = (next, size);
        }
    }
    RleMask::from_predicate(w as u32, h as u32, |i| best != 0 && label[i] == best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// A 12x8 scene: a 4x4 "body" at x 2..6, y 2..6 in every image; image i has a one-pixel
    /// "arm" at column 8 + i % 3, row 1..7; images 0 and 1 also put the arm over the body.
    fn scene(i: usize) -> RgbImage {
        let mut img = RgbImage::from_pixel(12, 8, Rgb([200, 200, 200]));
        for y in 2..6 {
            for x in 2..6 {
                img.put_pixel(x, y, Rgb([200, 40, 40]));
            }
        }
        for y in 1..7 {
            img.put_pixel(8 + (i % 3) as u32, y, Rgb([40, 90, 220]));
        }
        if i < 2 {
            for x in 3..5 {
                img.put_pixel(x, 3, Rgb([40, 90, 220]));
            }
        }
        img
    }

    #[test]
    fn finds_the_marks_and_the_mark_a_hand_touches() {
        // A 16x10 scene: a 10x8 red body at x 1..11, y 1..9 with two white marks inside,
        // (3, 3)-(4, 3) and (8, 6)-(8, 7); a one-pixel arm column at x 13 + i % 3.
        let marked = |i: usize| {
            let mut img = RgbImage::from_pixel(16, 10, Rgb([200, 200, 200]));
            for y in 1..9 {
                for x in 1..11 {
                    img.put_pixel(x, y, Rgb([200, 40, 40]));
                }
            }
            for (x, y) in [(3, 3), (4, 3), (8, 6), (8, 7)] {
                img.put_pixel(x, y, Rgb([250, 250, 250]));
            }
            for y in 1..9 {
                img.put_pixel(13 + (i % 3) as u32, y, Rgb([40, 90, 220]));
            }
            img
        };
        let bg = RgbImage::from_pixel(16, 10, Rgb([200, 200, 200]));
        let m = BodyModel::learn::<CollisionError>(
            &bg,
            30,
            |i| Ok(marked(i)),
            SelfContactOptions::default(),
        )
        .unwrap();
        let marks = m.marks();
        assert_eq!(marks.len(), 2, "{marks:?}");
        assert_eq!(marks[0].centroid, [4.0, 3.5]);
        assert_eq!(marks[1].centroid, [8.5, 7.0]);
        let c = m.contact(&marked(0)).unwrap();
        // A one-pixel hand just right of the body at row 7 touches the lower mark; one above
        // the body at column 3 the upper one; one two pixels away touches nothing.
        let px = |x: usize, y: usize| RleMask::from_predicate(16, 10, |i| i == y * 16 + x);
        assert_eq!(m.touched_mark(&c, &px(11, 7), &marks, 1), Some(1));
        assert_eq!(m.touched_mark(&c, &px(3, 0), &marks, 1), Some(0));
        assert_eq!(m.touched_mark(&c, &px(12, 4), &marks, 1), None);
    }

    #[test]
    fn finds_the_body_and_the_arm_over_it() {
        let bg = RgbImage::from_pixel(12, 8, Rgb([200, 200, 200]));
        let m = BodyModel::learn::<CollisionError>(
            &bg,
            40,
            |i| Ok(scene(i)),
            SelfContactOptions::default(),
        )
        .unwrap();
        // S is exactly the 4x4 body.
        let want = RleMask::from_predicate(12, 8, |i| {
            let (x, y) = (i % 12, i / 12);
            (2..6).contains(&x) && (2..6).contains(&y)
        });
        assert_eq!(m.static_mask(), &want);
        assert_eq!(m.body(), &want);
        for i in 0..40 {
            let c = m.contact(&scene(i)).unwrap();
            assert_eq!(m.is_contact(&c), i < 2, "image {i}");
            assert_eq!(c.changed, if i < 2 { 2 } else { 0 });
            // The arm mask: its column (6 px) plus, over the body, the 2 changed pixels.
            assert_eq!(c.arm.count(), 6 + c.changed);
            assert!(!c.arm.difference(&want).is_empty());
        }
    }
}
