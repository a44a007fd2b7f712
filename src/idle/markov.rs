//! Category sequences: transition matrices learned from observed sequences, their stationary
//! distribution, and sampling from a cumulative row.

/// Counts the transitions of `sequence` (category indices `< n`) and normalises each row:
/// `m[a][b] = (count(a -> b) + smoothing) / (row total + smoothing * n_occurring)`, where the
/// smoothing pseudo-count goes only to categories that occur in the sequence. A row with no
/// outgoing transition (its category never occurs, or only last) gets the visit frequencies
/// of the sequence instead.
///
/// # Complexity
/// O(len + n^2) time, O(n^2) space.
pub fn learn_transitions(n: usize, sequence: &[usize], smoothing: f64) -> Vec<Vec<f64>> {
    let mut counts = vec![vec![0f64; n]; n];
    let mut occurs = vec![false; n];
    let mut visits = vec![0f64; n];
    for &c in sequence {
        occurs[c] = true;
        visits[c] += 1.0;
    }
    for w in sequence.windows(2) {
        counts[w[0]][w[1]] += 1.0;
    }
    let visit_total: f64 = visits.iter().sum();
    counts
        .into_iter()
        .map(|row| {
            let row: Vec<f64> = row
                .iter()
                .zip(&occurs)
                .map(|(&c, &o)| if o { c + smoothing } else { 0.0 })
                .collect();
            let total: f64 = row.iter().sum();
            if total > 0.0 {
                row.iter().map(|c| c / total).collect()
            } else if visit_total > 0.0 {
                visits.iter().map(|v| v / visit_total).collect()
            } else {
                vec![0.0; n]
            }
        })
        .collect()
}

/// Stationary distribution of a row-stochastic matrix by averaged power iteration (Cesaro
/// mean, so periodic chains converge too), starting from `start`.
///
/// # Complexity
/// O(iterations * n^2) time with at most 20,000 iterations, O(n) space.
pub fn stationary(m: &[Vec<f64>], start: &[f64]) -> Vec<f64> {
    let n = m.len();
    let mut x = start.to_vec();
    let mut avg = vec![0f64; n];
    let mut prev_avg = vec![f64::INFINITY; n];
    for it in 1..=20_000usize {
        let mut y = vec![0f64; n];
        for a in 0..n {
            if x[a] != 0.0 {
                for b in 0..n {
                    y[b] += x[a] * m[a][b];
                }
            }
        }
        let s: f64 = y.iter().sum();
        if s > 0.0 {
            y.iter_mut().for_each(|v| *v /= s);
        }
        x = y;
        for (a, v) in avg.iter_mut().zip(&x) {
            *a += (v - *a) / it as f64;
        }
        if it % 64 == 0 {
            let change: f64 = avg.iter().zip(&prev_avg).map(|(a, b)| (a - b).abs()).sum();
            if change < 1e-13 {
                break;
            }
            prev_avg.clone_from(&avg);
        }
    }
    // The Cesaro mean converges slowly for aperiodic chains; the last iterate is exact there.
    let last_ok = {
        let mut y = vec![0f64; n];
        for a in 0..n {
            for b in 0..n {
                y[b] += x[a] * m[a][b];
            }
        }
        y.iter().zip(&x).map(|(a, b)| (a - b).abs()).sum::<f64>() < 1e-12
    };
    if last_ok { x } else { avg }
}

/// Index drawn from a cumulative distribution (`cdf` ascending, last entry the total) with
/// `u` uniform in [0, 1).
#[inline]
pub(crate) fn draw(cdf: &[f64], u: f64) -> usize {
    let total = *cdf.last().unwrap_or(&0.0);
    let x = u * total;
    cdf.partition_point(|&c| c <= x)
        .min(cdf.len().saturating_sub(1))
}

/// Cumulative sums of `w`.
pub(crate) fn cumulative(w: &[f64]) -> Vec<f64> {
    w.iter()
        .scan(0.0, |s, &x| {
            *s += x;
            Some(*s)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stationary_of_two_state_chain_is_analytic() {
        // pi = (b, a) / (a + b) for [[1-a, a], [b, 1-b]].
        let (a, b) = (0.3, 0.1);
        let pi = stationary(&[vec![1.0 - a, a], vec![b, 1.0 - b]], &[0.5, 0.5]);
        assert!(
            (pi[0] - b / (a + b)).abs() < 1e-9 && (pi[1] - a / (a + b)).abs() < 1e-9,
            "{pi:?}"
        );
        // Periodic chain: uniform.
        let pi = stationary(&[vec![0.0, 1.0], vec![1.0, 0.0]], &[1.0, 0.0]);
        assert!((pi[0] - 0.5).abs() < 1e-3, "{pi:?}");
    }

    #[test]
    fn draw_respects_zero_weights() {
        let cdf = cumulative(&[0.0, 1.0, 0.0, 3.0]);
        assert_eq!(draw(&cdf, 0.0), 1);
        assert_eq!(draw(&cdf, 0.2499), 1);
        assert_eq!(draw(&cdf, 0.25), 3);
        assert_eq!(draw(&cdf, 0.999999), 3);
    }
}
