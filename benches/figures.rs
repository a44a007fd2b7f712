//! The measurements `docs/collision.md` quotes, printed as tables (no timing):
//!
//! - `threshold_sweep`: foreground-mask agreement with the exact masks of generated arm
//!   scenes, per background-difference threshold, noise level and background (given or the
//!   mean image).
//! - `thesis_hop_rule_misses`: the thesis's rule for re-testing nodes after an obstacle moves
//!   (nodes within `h` hops of the boundary nodes) against the exact tracker: the share of
//!   the nodes that change status on a move of at most `d` px that the rule misses.
//!
//! `cargo bench --bench figures` runs both; `cargo bench --bench figures -- threshold_sweep`
//! one of them.

use image::{Rgb, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use visual_roadmap::collision::{FreeSpaceTracker, MeanBackground, ObstacleMasks, foreground_mask};

#[path = "../tests/support/arm_image.rs"]
mod arm_image;
#[path = "../tests/support/point_world.rs"]
mod point_world;
use arm_image::arm_image;
use point_world::{H, W, rect, world};

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let wanted = |name: &str| filters.is_empty() || filters.iter().any(|f| name.contains(f));
    let figures: [(&str, fn()); 2] = [
        ("threshold_sweep", threshold_sweep),
        ("thesis_hop_rule_misses", thesis_hop_rule_misses),
    ];
    for (name, run) in figures {
        if wanted(name) {
            println!("== {name}");
            run();
        }
    }
}

fn threshold_sweep() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (w, h) = (100, 100);
    let bg = RgbImage::from_fn(w, h, |x, y| {
        Rgb([150 + (x % 7) as u8 * 5, 140 + (y % 5) as u8 * 6, 120])
    });
    for noise in [2, 4, 8] {
        let imgs: Vec<(RgbImage, Vec<bool>)> =
            (0..400).map(|_| arm_image(&mut rng, &bg, noise)).collect();
        let mut acc = MeanBackground::new(w, h);
        for (img, _) in &imgs {
            acc.add(img).unwrap();
        }
        let mean = acc.mean().unwrap();
        for (name, background) in [("given", &bg), ("mean", &mean)] {
            let mut line = format!("noise ±{noise:<2} {name:<5}");
            for t in [4u8, 8, 12, 16, 20, 24, 32, 40, 48, 64] {
                let (mut fp, mut fn_, mut total) = (0usize, 0usize, 0usize);
                for (img, exact) in &imgs {
                    let m = foreground_mask(img, background, t).unwrap().to_bits();
                    fp += m.iter().zip(exact).filter(|(a, b)| **a && !**b).count();
                    fn_ += m.iter().zip(exact).filter(|(a, b)| !**a && **b).count();
                    total += exact.len();
                }
                let pct = |k: usize| 100.0 * k as f64 / total as f64;
                line += &format!(
                    " | T={t}: {:.2}% ({:.2}/{:.2})",
                    pct(total - fp - fn_),
                    pct(fp),
                    pct(fn_)
                );
            }
            println!("{line}");
        }
    }
}

fn thesis_hop_rule_misses() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for (n, k) in [(1500, 8), (400, 8)] {
        let w = world(&mut rng, n, k);
        let mean_edge =
            w.graph.edges().map(|e| e.2 / 10.0).sum::<f32>() / w.graph.edge_count() as f32;
        for d in [1i64, 2, 3] {
            let mut line = format!("n={n:<5} k={k} mean edge {mean_edge:.1} px, move <= {d} px:");
            for h in [1usize, 2, 3, 4] {
                let (mut missed, mut changed, mut retested, mut exact) =
                    (0usize, 0usize, 0usize, 0usize);
                for trial in 0..60 {
                    let mut t = FreeSpaceTracker::new(Arc::new(w.masks.clone()));
                    let (x0, y0) = (rng.random_range(5..W - 20), rng.random_range(5..H - 20));
                    let o = rect(x0, y0, x0 + 12, y0 + 10);
                    t.set_obstacle(trial, ObstacleMasks::new(vec![o.clone()]))
                        .unwrap();
                    let cand = t.hop_candidates(&w.graph, trial, 6, h);
                    let moved = o.translated(rng.random_range(-d..=d), rng.random_range(-d..=d));
                    let up = t
                        .set_obstacle(trial, ObstacleMasks::new(vec![moved]))
                        .unwrap();
                    changed += up.changed.len();
                    retested += cand.len();
                    exact += up.retested;
                    missed += up
                        .changed
                        .iter()
                        .filter(|u| cand.binary_search(u).is_err())
                        .count();
                }
                line += &format!(
                    " | h={h}: missed {:.1}% of {changed}, re-tests {} (exact: {})",
                    100.0 * missed as f64 / changed.max(1) as f64,
                    retested / 60,
                    exact / 60
                );
            }
            println!("{line}");
        }
    }
}
