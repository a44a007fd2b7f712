//! Interval run-length masks of binary images (thesis "Interval Based RLE") and the merge-walk
//! collision and penetration tests on them (Algorithms "Collision Detection using Image RLE"
//! and "Measure of Penetration").

use super::CollisionError;
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// Interval run-length mask of a binary image: the image flattened row-major, runs of ones as
/// sorted, disjoint, non-adjacent half-open `[start, end)` intervals (thesis "Interval Based
/// RLE").
///
/// ```text
///   3 x 3 image      flattened             runs
///   . # #            . # # # . . . # #     [1, 4), [7, 9)
///   # . .
///   . # #
/// ```
///
/// Runs may cross row ends (a run ending a row and one starting the next are one run), which is
/// what makes the collision test a single merge walk over two short lists.
///
/// Deserialising checks the invariants (sorted, disjoint, non-adjacent, non-empty runs inside
/// `width * height`), so a baked file cannot smuggle in a mask that breaks the merge walk.
///
/// # Example
/// ```
/// use visual_roadmap::collision::RleMask;
/// let robot = RleMask::from_bits(3, 2, &[false, true, true, true, false, false]);
/// assert_eq!(robot.runs(), &[(1, 4)]); // runs cross the row end
/// let obstacle = RleMask::from_runs(3, 2, vec![(3, 5)]).unwrap();
/// assert!(robot.overlaps(&obstacle));
/// assert_eq!(robot.penetration(&obstacle), 1);
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "RawRle")]
pub struct RleMask {
    width: u32,
    height: u32,
    runs: Vec<(u32, u32)>,
}

#[derive(Deserialize)]
struct RawRle {
    width: u32,
    height: u32,
    runs: Vec<(u32, u32)>,
}

impl TryFrom<RawRle> for RleMask {
    type Error = CollisionError;
    fn try_from(r: RawRle) -> Result<RleMask, CollisionError> {
        RleMask::from_runs(r.width, r.height, r.runs)
    }
}

fn pixel_count(width: u32, height: u32) -> u32 {
    u32::try_from(u64::from(width) * u64::from(height))
        .expect("image too large for an RLE mask: width * height must be below 2^32 pixels")
}

impl RleMask {
    /// An empty (all background) mask of `width x height`.
    pub fn empty(width: u32, height: u32) -> RleMask {
        pixel_count(width, height);
        RleMask {
            width,
            height,
            runs: Vec::new(),
        }
    }

    /// A full (all foreground) mask of `width x height`.
    pub fn full(width: u32, height: u32) -> RleMask {
        let n = pixel_count(width, height);
        RleMask {
            width,
            height,
            runs: if n > 0 { vec![(0, n)] } else { Vec::new() },
        }
    }

    /// Encodes a binary image given as one flag per pixel, row-major.
    ///
    /// # Panics
    /// If `bits.len() != width * height` (a programming error, not a user-data one).
    ///
    /// # Complexity
    /// O(width * height) time.
    pub fn from_bits(width: u32, height: u32, bits: &[bool]) -> RleMask {
        let n = pixel_count(width, height);
        assert_eq!(
            bits.len(),
            n as usize,
            "RleMask::from_bits: bits.len() must be width * height"
        );
        Self::from_predicate(width, height, |i| bits[i])
    }

    /// Encodes a grey image: a pixel is foreground when its value is **greater than**
    /// `threshold` (so `threshold = 0` reads a `masks/` image, where 0 is background).
    ///
    /// # Complexity
    /// O(width * height) time.
    pub fn from_gray(image: &GrayImage, threshold: u8) -> RleMask {
        let raw = image.as_raw();
        Self::from_predicate(image.width(), image.height(), |i| raw[i] > threshold)
    }

    /// Encodes the pixels `i` (row-major index) for which `fg(i)` is true.
    ///
    /// # Complexity
    /// O(width * height) calls of `fg`.
    pub fn from_predicate(width: u32, height: u32, mut fg: impl FnMut(usize) -> bool) -> RleMask {
        let n = pixel_count(width, height);
        let mut runs = Vec::new();
        let mut start: Option<u32> = None;
        for i in 0..n {
            match (fg(i as usize), start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    runs.push((s, i));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            runs.push((s, n));
        }
        RleMask {
            width,
            height,
            runs,
        }
    }

    /// Builds a mask from runs, checking that they are non-empty, sorted, disjoint,
    /// non-adjacent and inside the image.
    pub fn from_runs(
        width: u32,
        height: u32,
        runs: Vec<(u32, u32)>,
    ) -> Result<RleMask, CollisionError> {
        let n = u64::from(width) * u64::from(height);
        if n > u64::from(u32::MAX) {
            return Err(CollisionError::MaskTooLarge { width, height });
        }
        let mut prev_end: Option<u32> = None;
        for (index, &(s, e)) in runs.iter().enumerate() {
            let ok = s < e && u64::from(e) <= n && prev_end.is_none_or(|p| s > p);
            if !ok {
                return Err(CollisionError::BadRun {
                    index,
                    start: s,
                    end: e,
                    width,
                    height,
                });
            }
            prev_end = Some(e);
        }
        Ok(RleMask {
            width,
            height,
            runs,
        })
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The runs of foreground pixels, `[start, end)` on the row-major flattened image.
    pub fn runs(&self) -> &[(u32, u32)] {
        &self.runs
    }

    /// Number of foreground pixels.
    pub fn count(&self) -> u64 {
        self.runs.iter().map(|&(s, e)| u64::from(e - s)).sum()
    }

    /// Whether no pixel is foreground.
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Whether every pixel is foreground (a mask of no pixels is not full). O(1).
    pub fn is_full(&self) -> bool {
        let n = u64::from(self.width) * u64::from(self.height);
        n > 0 && self.runs.len() == 1 && self.runs[0] == (0, n as u32)
    }

    /// Whether pixel `(x, y)` is foreground (`false` outside the image). O(log runs).
    pub fn get(&self, x: u32, y: u32) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        let i = y * self.width + x;
        let k = self.runs.partition_point(|&(_, e)| e <= i);
        k < self.runs.len() && self.runs[k].0 <= i
    }

    /// Decodes to one flag per pixel, row-major.
    pub fn to_bits(&self) -> Vec<bool> {
        let mut bits = vec![false; (self.width * self.height) as usize];
        for &(s, e) in &self.runs {
            bits[s as usize..e as usize].fill(true);
        }
        bits
    }

    /// Decodes to a grey image: foreground 255, background 0.
    pub fn to_gray(&self) -> GrayImage {
        let data = self
            .to_bits()
            .into_iter()
            .map(|b| if b { 255 } else { 0 })
            .collect();
        GrayImage::from_raw(self.width, self.height, data).expect("size matches by construction")
    }

    /// The flat index range `[first start, last end)` covering every run, or `None` when empty.
    /// Two masks whose spans do not meet cannot overlap: the O(1) prune before a merge walk.
    #[inline]
    pub fn span(&self) -> Option<(u32, u32)> {
        Some((self.runs.first()?.0, self.runs.last()?.1))
    }

    /// The rows `[first, last]` holding foreground, or `None` when empty.
    pub fn row_range(&self) -> Option<(u32, u32)> {
        let (s, e) = self.span()?;
        Some((s / self.width, (e - 1) / self.width))
    }

    /// Whether the two masks share a foreground pixel: the thesis's merge walk (Algorithm
    /// "Collision Detection using Image RLE"), after an O(1) span test and a binary search that
    /// skips the runs of each list lying before the other's first run.
    ///
    /// Masks of different sizes are compared on their flat indices; callers check sizes once
    /// per view when obstacles are loaded ([`super::ObstacleMasks::check_against`]).
    ///
    /// # Complexity
    /// O(log r1 + log r2 + r1' + r2') time, r' the runs inside the common span; O(1) space.
    #[inline]
    pub fn overlaps(&self, other: &RleMask) -> bool {
        let (a, b) = (&self.runs[..], &other.runs[..]);
        let (Some(&(a0, _)), Some(&(b0, _))) = (a.first(), b.first()) else {
            return false;
        };
        let (a1, b1) = (a[a.len() - 1].1, b[b.len() - 1].1);
        if a0 >= b1 || b0 >= a1 {
            return false;
        }
        // Skip runs that end before the other list starts.
        let mut i = a.partition_point(|&(_, e)| e <= b0);
        let mut j = b.partition_point(|&(_, e)| e <= a0);
        while i < a.len() && j < b.len() {
            let (rs, re) = a[i];
            let (os, oe) = b[j];
            if re.min(oe) > rs.max(os) {
                return true;
            }
            if re <= oe {
                i += 1;
            } else {
                j += 1;
            }
        }
        false
    }

    /// Number of foreground pixels the two masks share: the thesis's degree of penetration
    /// (Algorithm "Measure of Penetration"). Unlike the thesis's pseudocode, only positive
    /// interval overlaps are added (its `min(ru, ou) - max(rl, ol)` is negative for disjoint
    /// intervals, which would subtract).
    ///
    /// # Complexity
    /// O(r1 + r2) time, O(1) space.
    pub fn penetration(&self, other: &RleMask) -> u64 {
        let (a, b) = (&self.runs[..], &other.runs[..]);
        let (mut i, mut j, mut mu) = (0, 0, 0u64);
        if let (Some(&(a0, _)), Some(&(b0, _))) = (a.first(), b.first()) {
            i = a.partition_point(|&(_, e)| e <= b0);
            j = b.partition_point(|&(_, e)| e <= a0);
        }
        while i < a.len() && j < b.len() {
            let (rs, re) = a[i];
            let (os, oe) = b[j];
            let (lo, hi) = (rs.max(os), re.min(oe));
            if hi > lo {
                mu += u64::from(hi - lo);
            }
            if re <= oe {
                i += 1;
            } else {
                j += 1;
            }
        }
        mu
    }

    /// Combines two sorted run lists with a boolean rule on "inside a" / "inside b" by
    /// sweeping the run boundaries.
    fn combine(&self, other: &RleMask, rule: impl Fn(bool, bool) -> bool) -> RleMask {
        debug_assert_eq!((self.width, self.height), (other.width, other.height));
        let mut events: Vec<(u32, u8)> =
            Vec::with_capacity(2 * (self.runs.len() + other.runs.len()));
        for &(s, e) in &self.runs {
            events.push((s, 1));
            events.push((e, 1));
        }
        for &(s, e) in &other.runs {
            events.push((s, 2));
            events.push((e, 2));
        }
        events.sort_unstable();
        let (mut in_a, mut in_b) = (false, false);
        let mut runs: Vec<(u32, u32)> = Vec::new();
        let mut open: Option<u32> = None;
        let mut k = 0;
        while k < events.len() {
            let pos = events[k].0;
            while k < events.len() && events[k].0 == pos {
                if events[k].1 == 1 {
                    in_a = !in_a;
                } else {
                    in_b = !in_b;
                }
                k += 1;
            }
            let inside = rule(in_a, in_b);
            match (inside, open) {
                (true, None) => open = Some(pos),
                (false, Some(s)) => {
                    runs.push((s, pos));
                    open = None;
                }
                _ => {}
            }
        }
        RleMask {
            width: self.width,
            height: self.height,
            runs,
        }
    }

    /// Pixels in either mask (both must have the same size).
    ///
    /// # Complexity
    /// O((r1 + r2) log(r1 + r2)) time, O(r1 + r2) space.
    pub fn union(&self, other: &RleMask) -> RleMask {
        self.combine(other, |a, b| a || b)
    }

    /// Pixels in both masks (same size). O((r1 + r2) log(r1 + r2)).
    pub fn intersection(&self, other: &RleMask) -> RleMask {
        self.combine(other, |a, b| a && b)
    }

    /// Pixels of `self` that are not in `other` (same size). O((r1 + r2) log(r1 + r2)).
    pub fn difference(&self, other: &RleMask) -> RleMask {
        self.combine(other, |a, b| a && !b)
    }

    /// Pixels in exactly one of the masks (same size): what changed when an obstacle moved.
    /// O((r1 + r2) log(r1 + r2)).
    pub fn symmetric_difference(&self, other: &RleMask) -> RleMask {
        self.combine(other, |a, b| a != b)
    }

    /// The mask moved by `(dx, dy)` pixels, clipped to the image (pixels leaving the image
    /// are lost). O(runs + height) time.
    pub fn translated(&self, dx: i64, dy: i64) -> RleMask {
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let mut runs: Vec<(u32, u32)> = Vec::with_capacity(self.runs.len() + 8);
        for &(s, e) in &self.runs {
            // Split each run at row ends, shift each piece, clip.
            let (mut s, e) = (i64::from(s), i64::from(e));
            while s < e {
                let y = s / w;
                let row_end = ((y + 1) * w).min(e);
                let (x0, x1) = (s - y * w + dx, row_end - y * w + dx);
                let ny = y + dy;
                let (cx0, cx1) = (x0.max(0), x1.min(w));
                if (0..h).contains(&ny) && cx0 < cx1 {
                    let (ns, ne) = ((ny * w + cx0) as u32, (ny * w + cx1) as u32);
                    match runs.last_mut() {
                        Some(last) if last.1 == ns => last.1 = ne,
                        _ => runs.push((ns, ne)),
                    }
                }
                s = row_end;
            }
        }
        RleMask {
            width: self.width,
            height: self.height,
            runs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_the_thesis_example() {
        // Figure "binary_image_example" of the thesis, 10 x 10.
        let rows = [
            "..........",
            "...####...",
            "..#....#..",
            "..#....#..",
            "...#####..",
            ".......#..",
            ".......#..",
            "..#....#..",
            "...####...",
            "..........",
        ];
        let bits: Vec<bool> = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '#'))
            .collect();
        let m = RleMask::from_bits(10, 10, &bits);
        assert_eq!(
            m.runs(),
            &[
                (13, 17),
                (22, 23),
                (27, 28),
                (32, 33),
                (37, 38),
                (43, 48),
                (57, 58),
                (67, 68),
                (72, 73),
                (77, 78),
                (83, 87)
            ]
        );
        assert_eq!(m.to_bits(), bits);
        assert_eq!(m.count(), bits.iter().filter(|&&b| b).count() as u64);
    }

    #[test]
    fn from_runs_rejects_broken_invariants() {
        assert!(RleMask::from_runs(4, 4, vec![(0, 2), (3, 5)]).is_ok());
        assert!(
            matches!(
                RleMask::from_runs(4, 4, vec![(0, 2), (2, 5)]),
                Err(CollisionError::BadRun {
                    index: 1,
                    start: 2,
                    ..
                })
            ),
            "adjacent"
        );
        assert!(
            matches!(
                RleMask::from_runs(4, 4, vec![(3, 5), (0, 2)]),
                Err(CollisionError::BadRun {
                    index: 1,
                    start: 0,
                    ..
                })
            ),
            "unsorted"
        );
        assert!(
            matches!(
                RleMask::from_runs(4, 4, vec![(3, 3)]),
                Err(CollisionError::BadRun {
                    index: 0,
                    start: 3,
                    end: 3,
                    ..
                })
            ),
            "empty run"
        );
        assert!(
            matches!(
                RleMask::from_runs(4, 4, vec![(3, 17)]),
                Err(CollisionError::BadRun {
                    index: 0,
                    end: 17,
                    ..
                })
            ),
            "outside"
        );
        let text = "(width: 4, height: 4, runs: [(3, 2)])";
        let e = ron::from_str::<RleMask>(text).unwrap_err();
        assert!(
            e.to_string()
                .contains("run 0 [3, 2) of a 4x4 RLE mask is invalid"),
            "{e}"
        );
    }

    #[test]
    fn translation_clips_at_borders() {
        let m = RleMask::from_runs(4, 3, vec![(2, 6)]).unwrap(); // (2,0),(3,0),(0,1),(1,1)
        let t = m.translated(1, 1);
        let want: Vec<bool> = (0..12).map(|i| [7, 9, 10].contains(&i)).collect();
        assert_eq!(t.to_bits(), want);
        assert!(m.translated(0, 5).is_empty());
    }
}
