//! Rasterising thick line segments into an [`RleMask`]: the drawn part of the ITP and JNST
//! swept images.
//!
//! A pixel `(x, y)` (centre at integer coordinates, origin top-left, as tracked points and
//! corners are given) is on segment `[p, q]` of radius `r` when the Euclidean distance from
//! its centre to the segment is at most `r` (a capsule). Pixels outside the image are
//! clipped.

use crate::collision::RleMask;
use crate::features::Point;

/// Squared distance from `(px, py)` to the segment `[a, b]`.
#[inline]
fn dist2_point_segment(px: f64, py: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - a[0]) * dx + (py - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (a[0] + t * dx, a[1] + t * dy);
    (px - cx) * (px - cx) + (py - cy) * (py - cy)
}

/// A reusable rasteriser that gathers flat pixel intervals of many segments and emits one
/// [`RleMask`].
#[derive(Debug, Default, Clone)]
pub struct SegmentRaster {
    runs: Vec<(u32, u32)>,
}

impl SegmentRaster {
    /// An empty raster.
    pub fn new() -> SegmentRaster {
        SegmentRaster::default()
    }

    /// Adds the capsule of radius `r` around `[p, q]`, clipped to `width x height`.
    ///
    /// # Complexity
    /// O(area of the capsule's bounding box).
    pub fn add(&mut self, width: u32, height: u32, p: Point, q: Point, r: f32) {
        let a = [p[0] as f64, p[1] as f64];
        let b = [q[0] as f64, q[1] as f64];
        let r = r as f64;
        let r2 = r * r + 1e-9;
        let x0 = (a[0].min(b[0]) - r).ceil().max(0.0);
        let x1 = (a[0].max(b[0]) + r).floor().min(width as f64 - 1.0);
        let y0 = (a[1].min(b[1]) - r).ceil().max(0.0);
        let y1 = (a[1].max(b[1]) + r).floor().min(height as f64 - 1.0);
        if !(x0 <= x1 && y0 <= y1) {
            return;
        }
        let (x0, x1, y0, y1) = (x0 as u32, x1 as u32, y0 as u32, y1 as u32);
        for y in y0..=y1 {
            let mut start: Option<u32> = None;
            for x in x0..=x1 {
                let inside = dist2_point_segment(x as f64, y as f64, a, b) <= r2;
                match (inside, start) {
                    (true, None) => start = Some(x),
                    (false, Some(s)) => {
                        self.runs.push((y * width + s, y * width + x));
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                self.runs.push((y * width + s, y * width + x1 + 1));
            }
        }
    }

    /// The mask of everything added so far (and clears the raster for reuse).
    ///
    /// # Complexity
    /// O(k log k) for k gathered intervals.
    pub fn take_mask(&mut self, width: u32, height: u32) -> RleMask {
        self.runs.sort_unstable();
        let mut merged: Vec<(u32, u32)> = Vec::with_capacity(self.runs.len());
        for &(s, e) in &self.runs {
            match merged.last_mut() {
                // Overlapping or touching intervals become one run (the RLE invariant).
                Some(last) if s <= last.1 => last.1 = last.1.max(e),
                _ => merged.push((s, e)),
            }
        }
        self.runs.clear();
        RleMask::from_runs(width, height, merged)
            .expect("merged clipped intervals are sorted, disjoint and inside the image")
    }
}

/// The mask of the capsules of radius `r` around each segment, on a `width x height` image.
///
/// # Complexity
/// O(Σ capsule bounding-box areas + k log k), k intervals.
pub fn rasterize_segments(width: u32, height: u32, segments: &[(Point, Point)], r: f32) -> RleMask {
    let mut raster = SegmentRaster::new();
    for &(p, q) in segments {
        raster.add(width, height, p, q, r);
    }
    raster.take_mask(width, height)
}

/// The swept image of an edge drawn as segments: per view, `segments(view)` united with
/// both end masks (shared by ITP and JNST).
pub(crate) fn swept_with_ends(
    masks: &crate::collision::NodeMasks,
    u: crate::graph::NodeId,
    v: crate::graph::NodeId,
    segments: impl Fn(usize) -> RleMask,
) -> Vec<RleMask> {
    (0..masks.view_count())
        .map(|view| {
            segments(view)
                .union(masks.get(u, view))
                .union(masks.get(v, view))
        })
        .collect()
}

/// Whether an edge drawn as segments is safe: unsafe only when, in every view, an end mask or
/// the segments overlap the obstacle (the multi-view rule). Shared by ITP and JNST.
pub(crate) fn segments_edge_is_safe(
    masks: &crate::collision::NodeMasks,
    u: crate::graph::NodeId,
    v: crate::graph::NodeId,
    obstacle: &crate::collision::ObstacleMasks,
    segments: impl Fn(usize) -> RleMask,
) -> bool {
    if obstacle.views.is_empty() {
        return true;
    }
    !obstacle.views.iter().enumerate().all(|(view, o)| {
        masks.get(u, view).overlaps(o)
            || masks.get(v, view).overlaps(o)
            || segments(view).overlaps(o)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizontal_segment_radius_one_is_a_three_row_bar_with_round_caps() {
        let m = rasterize_segments(20, 10, &[([3.0, 5.0], [8.0, 5.0])], 1.0);
        for y in 0..10u32 {
            for x in 0..20u32 {
                let want = match y {
                    5 => (2..=9).contains(&x),
                    4 | 6 => (3..=8).contains(&x),
                    _ => false,
                };
                assert_eq!(m.get(x, y), want, "({x}, {y})");
            }
        }
    }

    #[test]
    fn point_segment_radius_zero_is_one_pixel_and_clipping_works() {
        let m = rasterize_segments(5, 5, &[([2.0, 3.0], [2.0, 3.0])], 0.0);
        assert_eq!(m.count(), 1);
        assert!(m.get(2, 3));
        let m = rasterize_segments(5, 5, &[([-10.0, -10.0], [-5.0, -5.0])], 1.0);
        assert!(m.is_empty());
        let m = rasterize_segments(5, 5, &[([-3.0, 2.0], [10.0, 2.0])], 0.0);
        assert_eq!(m.count(), 5);
    }

    #[test]
    fn matches_dense_sampling_of_the_segment() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (w, h) = (32u32, 24u32);
        for _ in 0..10 {
            let mut pt = || {
                [
                    rng.random_range(-4.0..36.0f32),
                    rng.random_range(-4.0..28.0f32),
                ]
            };
            let segs = vec![(pt(), pt()), (pt(), pt())];
            let r = 1.3f32;
            let m = rasterize_segments(w, h, &segs, r);
            // Oracle: distance to 2000 samples along each segment (error <= L / 4000).
            for y in 0..h {
                for x in 0..w {
                    let mut best = f64::INFINITY;
                    let mut maxlen = 0f64;
                    for &(p, q) in &segs {
                        let len = (((q[0] - p[0]) as f64).powi(2) + ((q[1] - p[1]) as f64).powi(2))
                            .sqrt();
                        maxlen = maxlen.max(len);
                        for s in 0..=2000 {
                            let t = s as f64 / 2000.0;
                            let cx = p[0] as f64 + t * (q[0] - p[0]) as f64;
                            let cy = p[1] as f64 + t * (q[1] - p[1]) as f64;
                            best = best
                                .min(((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt());
                        }
                    }
                    let tol = maxlen / 4000.0 + 1e-6;
                    if (best - r as f64).abs() > tol {
                        assert_eq!(m.get(x, y), best <= r as f64, "({x}, {y}) d = {best}");
                    }
                }
            }
        }
    }
}
