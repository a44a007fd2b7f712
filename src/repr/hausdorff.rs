//! Point-set metrics of thesis Table "metrics": ST-H (Shi-Tomasi corners per link, Hausdorff
//! distance summed over links) and ITP L2 (L2 over the concatenated tracked-point
//! coordinates).
//!
//! Hausdorff distance of point sets A, B (Euclidean d):
//!
//! ```text
//! d_H(A, B) = max( max_{a∈A} min_{b∈B} d(a, b),  max_{b∈B} min_{a∈A} d(a, b) )
//! ST-H(u, v) = Σ_views Σ_links d_H(corners(u, view, link), corners(v, view, link))
//! ```
//!
//! With several views the sum runs over views too (one set per link per view). A link with
//! no corners in one image and some in the other (hidden, off-image) contributes a fixed
//! `empty_penalty` (the thesis does not say; d_H to an empty set is infinite); two empty sets
//! contribute 0.

use crate::features::{LinkCornerSets, Point, TrackedPoints};
use crate::kernels::Metric;

/// Hausdorff distance between two point sets, in pixels. `None` when exactly one is empty;
/// 0 when both are.
///
/// # Complexity
/// O(|A|·|B|) time, O(1) space.
pub fn hausdorff(a: &[Point], b: &[Point]) -> Option<f32> {
    match (a.is_empty(), b.is_empty()) {
        (true, true) => return Some(0.0),
        (true, false) | (false, true) => return None,
        _ => {}
    }
    Some(directed_sq(a, b).max(directed_sq(b, a)).sqrt())
}

/// max_{p∈from} min_{q∈to} |p - q|², both non-empty.
#[inline]
fn directed_sq(from: &[Point], to: &[Point]) -> f32 {
    let mut worst = 0f32;
    for p in from {
        let mut best = f32::INFINITY;
        for q in to {
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            best = best.min(dx * dx + dy * dy);
        }
        worst = worst.max(best);
    }
    worst
}

/// The ST-H metric over per-link Shi-Tomasi corner sets.
#[derive(Debug, Clone, Copy)]
pub struct StHausdorff<'a> {
    sets: &'a LinkCornerSets,
    empty_penalty: f32,
}

impl<'a> StHausdorff<'a> {
    /// ST-H over `sets`; `empty_penalty` (pixels, finite, >= 0) is what a link empty in one
    /// image only adds; the image diagonal (the largest distance two pixels can have) is the
    /// natural choice.
    pub fn new(sets: &'a LinkCornerSets, empty_penalty: f32) -> StHausdorff<'a> {
        let empty_penalty = if empty_penalty.is_finite() {
            empty_penalty.max(0.0)
        } else {
            0.0
        };
        StHausdorff {
            sets,
            empty_penalty,
        }
    }
}

impl Metric for StHausdorff<'_> {
    fn len(&self) -> usize {
        self.sets.node_count()
    }

    /// # Complexity
    /// O(Σ_views Σ_links |A|·|B|).
    fn distance(&self, i: usize, j: usize) -> f32 {
        if i == j {
            return 0.0;
        }
        let mut sum = 0f32;
        for v in 0..self.sets.views.len() {
            for l in 0..self.sets.links.len() {
                sum += hausdorff(self.sets.set(i, v, l), self.sets.set(j, v, l))
                    .unwrap_or(self.empty_penalty);
            }
        }
        sum
    }
}

/// ITP L2: Euclidean distance between the concatenated tracked-point coordinate vectors
/// (`2·P` numbers per node, all views).
#[derive(Debug, Clone, Copy)]
pub struct ItpL2<'a> {
    points: &'a TrackedPoints,
}

impl<'a> ItpL2<'a> {
    /// ITP L2 over `points`.
    pub fn new(points: &'a TrackedPoints) -> ItpL2<'a> {
        ItpL2 { points }
    }
}

impl Metric for ItpL2<'_> {
    fn len(&self) -> usize {
        self.points.node_count()
    }

    /// # Complexity
    /// O(P) for P tracked points per node.
    fn distance(&self, i: usize, j: usize) -> f32 {
        if i == j {
            return 0.0;
        }
        let (a, b) = (self.points.node(i), self.points.node(j));
        let mut s = 0f32;
        for (p, q) in a.iter().zip(b) {
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            s += dx * dx + dy * dy;
        }
        s.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Textbook definition, straight from the formula, in f64.
    fn hausdorff_oracle(a: &[Point], b: &[Point]) -> f64 {
        let d = |p: &Point, q: &Point| {
            (((p[0] - q[0]) as f64).powi(2) + ((p[1] - q[1]) as f64).powi(2)).sqrt()
        };
        let sup_inf = |x: &[Point], y: &[Point]| {
            x.iter()
                .map(|p| y.iter().map(|q| d(p, q)).fold(f64::INFINITY, f64::min))
                .fold(0.0, f64::max)
        };
        sup_inf(a, b).max(sup_inf(b, a))
    }

    #[test]
    fn analytic_cases() {
        // Two points vs one: the far point decides.
        assert_eq!(
            hausdorff(&[[0.0, 0.0], [3.0, 4.0]], &[[0.0, 0.0]]),
            Some(5.0)
        );
        assert_eq!(hausdorff(&[[1.0, 1.0]], &[[1.0, 1.0]]), Some(0.0));
        assert_eq!(hausdorff(&[], &[]), Some(0.0));
        assert_eq!(hausdorff(&[[1.0, 1.0]], &[]), None);
        // Asymmetric directed distances: A ⊂ B gives d(A→B) = 0 but d(B→A) > 0.
        assert_eq!(
            hausdorff(&[[0.0, 0.0]], &[[0.0, 0.0], [0.0, 10.0]]),
            Some(10.0)
        );
    }

    #[test]
    fn matches_the_formula_on_random_sets() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let na = rng.random_range(1..8);
            let nb = rng.random_range(1..8);
            let mut gen_set = |n| {
                (0..n)
                    .map(|_| {
                        [
                            rng.random_range(0.0..100.0f32),
                            rng.random_range(0.0..100.0f32),
                        ]
                    })
                    .collect::<Vec<Point>>()
            };
            let (a, b) = (gen_set(na), gen_set(nb));
            let got = hausdorff(&a, &b).unwrap() as f64;
            let want = hausdorff_oracle(&a, &b);
            assert!((got - want).abs() < 1e-3, "{got} vs {want}");
            assert_eq!(hausdorff(&a, &b), hausdorff(&b, &a));
        }
    }

    #[test]
    fn st_h_sums_links_and_views_and_penalises_empty() {
        let mut s =
            LinkCornerSets::new(vec!["v0".into(), "v1".into()], vec!["a".into(), "b".into()]);
        s.push_node(&[
            vec![vec![[0.0, 0.0]], vec![[5.0, 5.0]]],
            vec![vec![[1.0, 1.0]], vec![]],
        ])
        .unwrap();
        s.push_node(&[
            vec![vec![[3.0, 4.0]], vec![[5.0, 6.0]]],
            vec![vec![[1.0, 1.0]], vec![[2.0, 2.0]]],
        ])
        .unwrap();
        let m = StHausdorff::new(&s, 100.0);
        assert_eq!(m.len(), 2);
        // 5 (v0 a) + 1 (v0 b) + 0 (v1 a) + 100 (v1 b, empty in node 0)
        assert_eq!(m.distance(0, 1), 106.0);
        assert_eq!(m.distance(1, 0), 106.0);
        assert_eq!(m.distance(1, 1), 0.0);
        let mut out = [0f32; 4];
        m.block(0..2, 0..2, &mut out);
        assert_eq!(out, [0.0, 106.0, 106.0, 0.0]);
    }

    #[test]
    fn itp_l2_is_l2_of_concatenated_coordinates() {
        let t = TrackedPoints::new(
            vec!["v".into()],
            vec![vec![("l".into(), "0".into()), ("l".into(), "1".into())]],
            vec![vec![[0.0, 0.0], [1.0, 1.0]], vec![[3.0, 4.0], [1.0, 13.0]]],
        );
        let m = ItpL2::new(&t);
        assert_eq!(m.distance(0, 1), (25.0f32 + 144.0).sqrt());
        assert_eq!(m.distance(0, 0), 0.0);
    }
}
