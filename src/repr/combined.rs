//! The pose metric over a pose table, and weighted combinations of metrics.

use crate::imageset::pose::{PoseParam, pose_distance};
use crate::kernels::Metric;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// [`pose_distance`] over the rows of a pose table (thesis "theta-G").
#[derive(Debug, Clone)]
pub struct PoseMetric {
    params: Vec<PoseParam>,
    /// Row-major `n x params.len()`.
    values: Vec<f64>,
}

impl PoseMetric {
    /// The metric over `values` (row-major, one row of `params.len()` per node).
    ///
    /// # Panics
    /// If `values.len()` is not a multiple of `params.len()` (a programming error).
    pub fn new(params: Vec<PoseParam>, values: Vec<f64>) -> PoseMetric {
        assert!(
            !params.is_empty() && values.len().is_multiple_of(params.len()),
            "pose table shape"
        );
        PoseMetric { params, values }
    }

    /// The parameters.
    pub fn params(&self) -> &[PoseParam] {
        &self.params
    }

    /// All rows, row-major (`params().len()` values per node).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let p = self.params.len();
        &self.values[i * p..(i + 1) * p]
    }
}

impl Metric for PoseMetric {
    fn len(&self) -> usize {
        self.values.len() / self.params.len()
    }

    fn distance(&self, i: usize, j: usize) -> f32 {
        pose_distance(&self.params, self.row(i), self.row(j)) as f32
    }
}

/// A weighted sum of metrics, each divided by its scale: `d = sum_t w_t * d_t / s_t`.
///
/// The sum is taken in a fixed order in `f64` and rounded once, so `distance` and `block`
/// agree exactly.
pub struct Combined<'a> {
    terms: Vec<(f64, Box<dyn Metric + Send + 'a>)>,
    scales: Vec<f64>,
}

impl<'a> Combined<'a> {
    /// Combines `terms` (weight, metric) with the given per-term `scales` (from
    /// [`Combined::measure_scale`] at bake time, or from a baked roadmap).
    ///
    /// # Panics
    /// If the terms disagree on `len()` or `scales.len() != terms.len()`.
    pub fn new(terms: Vec<(f64, Box<dyn Metric + Send + 'a>)>, scales: Vec<f64>) -> Combined<'a> {
        assert_eq!(terms.len(), scales.len(), "one scale per term");
        assert!(
            terms.windows(2).all(|w| w[0].1.len() == w[1].1.len()),
            "terms over different node counts"
        );
        Combined { terms, scales }
    }

    /// The per-term scales.
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }

    /// The scale of a metric: its mean distance over `pairs` random pairs of distinct items
    /// (seeded, so deterministic); 1 when that mean is 0 (all items identical).
    ///
    /// # Complexity
    /// O(pairs) distance evaluations.
    pub fn measure_scale(metric: &dyn Metric, pairs: usize, seed: u64) -> f64 {
        let n = metric.len();
        if n < 2 {
            return 1.0;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sum = 0.0f64;
        for _ in 0..pairs {
            let i = rng.random_range(0..n);
            let mut j = rng.random_range(0..n - 1);
            if j >= i {
                j += 1;
            }
            sum += metric.distance(i, j) as f64;
        }
        let mean = sum / pairs as f64;
        if mean > 0.0 && mean.is_finite() {
            mean
        } else {
            1.0
        }
    }
}

impl Metric for Combined<'_> {
    fn len(&self) -> usize {
        self.terms[0].1.len()
    }

    fn distance(&self, i: usize, j: usize) -> f32 {
        let mut d = 0.0f64;
        for ((w, m), s) in self.terms.iter().zip(&self.scales) {
            if *w != 0.0 {
                d += w * m.distance(i, j) as f64 / s;
            }
        }
        d as f32
    }

    fn block(&self, rows: Range<usize>, cols: Range<usize>, out: &mut [f32]) {
        let mut acc = vec![0.0f64; out.len()];
        for ((w, m), s) in self.terms.iter().zip(&self.scales) {
            if *w == 0.0 {
                continue;
            }
            m.block(rows.clone(), cols.clone(), out);
            for (a, &d) in acc.iter_mut().zip(out.iter()) {
                *a += w * d as f64 / s;
            }
        }
        for (o, a) in out.iter_mut().zip(acc) {
            *o = a as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pm(vals: &[f64]) -> PoseMetric {
        PoseMetric::new(vec![PoseParam::from_name("a_deg")], vals.to_vec())
    }

    #[test]
    fn combined_is_the_weighted_normalised_sum_and_block_matches_distance() {
        let a = pm(&[0.0, 90.0, 180.0, 350.0]);
        let b = PoseMetric::new(vec![PoseParam::from_name("x")], vec![0.0, 1.0, 5.0, 2.0]);
        let expect = |i: usize, j: usize| {
            (2.0 * a.distance(i, j) as f64 / 3.0 + 0.5 * b.distance(i, j) as f64 / 7.0) as f32
        };
        let c = Combined::new(
            vec![(2.0, Box::new(a.clone())), (0.5, Box::new(b.clone()))],
            vec![3.0, 7.0],
        );
        let mut out = vec![0.0; 16];
        c.block(0..4, 0..4, &mut out);
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(c.distance(i, j), expect(i, j));
                assert_eq!(out[i * 4 + j], expect(i, j));
            }
        }
    }

    #[test]
    fn scale_is_the_mean_random_pair_distance() {
        // Two points at distance 1: every distinct pair has distance 1.
        let m = PoseMetric::new(vec![PoseParam::from_name("x")], vec![0.0, 1.0]);
        assert_eq!(Combined::measure_scale(&m, 100, 3), 1.0);
        let same = PoseMetric::new(vec![PoseParam::from_name("x")], vec![2.0, 2.0, 2.0]);
        assert_eq!(Combined::measure_scale(&same, 100, 3), 1.0);
        let far = PoseMetric::new(vec![PoseParam::from_name("x")], vec![0.0, 10.0]);
        assert_eq!(Combined::measure_scale(&far, 50, 1), 10.0);
    }
}
