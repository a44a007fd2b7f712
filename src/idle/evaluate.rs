//! Measured realism of idle motion (`roadmap evaluate idle`): pose smoothness, time shares,
//! repetition, correlation between avatars, reachability and label accuracy, each beside its
//! bar.

use super::{IdleCursor, IdleModel, Personality, Phase};
use crate::graph::NodeId;
use crate::imageset::pose::pose_distance;
use crate::semantics::TruthLabels;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt;

/// Playback rate of the evaluation, frames per second.
pub const FRAME_HZ: f64 = 60.0;
const WINDOW_FRAMES: usize = 600; // 10 s at 60 Hz
const REPEAT_HORIZON_FRAMES: usize = 36_000; // 10 min at 60 Hz
/// Longest evaluation, simulated minutes per avatar (memory grows with it: about 20 bytes per
/// frame per avatar in flight).
pub const MAX_MINUTES: f64 = 600.0;
/// Largest allowed |share - target|, in percentage points.
pub const SHARE_BAR_POINTS: f64 = 3.0;
/// Largest allowed |correlation| between two avatars' pose series.
pub const CORRELATION_BAR: f64 = 0.1;

/// One category's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CategoryShare {
    /// Category name.
    pub name: String,
    /// P(s) of the learned labels (share of images).
    pub p_learned: f64,
    /// P(s) of the truth labels, when given.
    pub p_truth: Option<f64>,
    /// Target share of dwell time.
    pub target_share: f64,
    /// Measured share of dwell time (all avatars pooled).
    pub dwell_share: f64,
    /// Measured share of all time, shifts included (a shift counts for its target).
    pub time_share: f64,
}

/// Correlation between avatars for one pose column.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColumnCorrelation {
    /// The pose column.
    pub param: String,
    /// Pearson r pooled over the disjoint avatar pairs (0, 1), (2, 3), ...: the sums of
    /// cross products and squares (each pair centred on its own means) added over pairs.
    /// This is the figure the bar applies to: a systematic coupling between avatars shows in
    /// it, while one pair's sampling noise (about 1 / sqrt(effective samples)) averages out.
    pub pooled: f64,
    /// Mean |Pearson r| over the disjoint avatar pairs (0, 1), (2, 3), ...
    pub mean_abs: f64,
    /// Largest |r| over those pairs.
    pub max_abs: f64,
}

/// The realism report of [`evaluate_idle`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdleReport {
    /// Avatars simulated.
    pub avatars: usize,
    /// Simulated minutes per avatar.
    pub minutes: f64,
    /// Frames per second.
    pub frame_hz: f64,
    /// Nodes in the roadmap.
    pub nodes: usize,
    /// Share of images whose learned label equals the truth, when truth is given.
    pub label_accuracy: Option<f64>,
    /// Per-category figures.
    pub categories: Vec<CategoryShare>,
    /// Largest |dwell share - target| over categories, percentage points.
    pub max_share_error_points: f64,
    /// Largest pose step between consecutive frames (pose metric: radians summed over
    /// angles + norm of linear parameters); `None` without poses.
    pub max_pose_step: Option<f64>,
    /// 99th percentile of the pose steps.
    pub p99_pose_step: Option<f64>,
    /// The step bar: configured peak speed x frame time.
    pub pose_step_bar: Option<f64>,
    /// Longest run of node visits (consecutive repeats collapsed) that occurs twice within
    /// one avatar's whole run, in visits (max over avatars).
    pub longest_repeat_visits: usize,
    /// Visits per avatar (mean), for scale.
    pub mean_visits: f64,
    /// Avatars in which some 10 s window of shown nodes (frame by frame) occurs twice within
    /// the first 10 minutes.
    pub avatars_with_repeated_window: usize,
    /// Correlation between avatars per pose column.
    pub correlations: Vec<ColumnCorrelation>,
    /// Gaze shifts made (all avatars).
    pub shifts: u64,
    /// Target draws skipped as unreachable (all avatars).
    pub unreachable_targets: u64,
    /// Bytes of one cursor.
    pub cursor_bytes: usize,
    /// Bytes of the shared model.
    pub model_bytes: usize,
}

struct AvatarRun {
    dwell_frames: Vec<u64>,
    all_frames: Vec<u64>,
    steps: Vec<f32>,
    longest_repeat: usize,
    visits: usize,
    repeated_window: bool,
    shifts: u64,
    unreachable: u64,
    /// Per pose column: the frame series (only kept for pairing).
    series: Vec<Vec<f32>>,
}

/// The runs of one avatar pair and, for a full pair, the centred sums per pose column.
type PairRun = (Vec<AvatarRun>, Option<Vec<(f64, f64, f64)>>);

fn avatar_seed(seed: u64, i: usize) -> u64 {
    let mut z = seed
        ^ (i as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^ (z >> 29)
}

fn run_avatar(model: &IdleModel, seed: u64, frames: usize) -> AvatarRun {
    let nc = model.categories().len();
    let p = model.pose_params().len() * model.has_poses() as usize;
    let mut cur = IdleCursor::new(model, seed, Personality::from_seed(seed));
    let dt = 1.0 / FRAME_HZ;
    let mut dwell_frames = vec![0u64; nc];
    let mut all_frames = vec![0u64; nc];
    let mut steps = Vec::with_capacity(if p > 0 { frames } else { 0 });
    let mut series = vec![Vec::with_capacity(frames); p];
    let mut nodes = Vec::with_capacity(frames);
    let mut prev: Option<[f64; super::MAX_POSE_PARAMS]> = None;
    let params = model.pose_params();
    for _ in 0..frames {
        let s = cur.advance(model, dt);
        nodes.push(s.node);
        all_frames[s.category as usize] += 1;
        if s.phase == Phase::Dwelling && !s.looking_at {
            dwell_frames[s.category as usize] += 1;
        }
        if let Some(pose) = s.pose {
            let v = pose.as_slice();
            let mut arr = [0.0; super::MAX_POSE_PARAMS];
            arr[..v.len()].copy_from_slice(v);
            if let Some(q) = prev {
                steps.push(pose_distance(params, &q[..v.len()], v) as f32);
            }
            prev = Some(arr);
            for (j, x) in v.iter().enumerate() {
                series[j].push(*x as f32);
            }
        }
    }
    let horizon = nodes.len().min(REPEAT_HORIZON_FRAMES);
    let repeated_window = repeated_window(&nodes[..horizon], WINDOW_FRAMES, 1).is_some();
    let mut visits = nodes.clone();
    visits.dedup();
    let st = cur.stats();
    AvatarRun {
        dwell_frames,
        all_frames,
        steps,
        longest_repeat: longest_repeat(&visits),
        visits: visits.len(),
        repeated_window,
        shifts: st.shifts as u64,
        unreachable: st.unreachable_targets as u64,
        series,
    }
}

/// Centred sums (sxy, sxx, syy) of two series.
fn pearson(a: &[f32], b: &[f32], wrap_turn: Option<f64>) -> (f64, f64, f64) {
    // Angles: correlate around the circular mean of each series (short-way deviations).
    let centre = |x: &[f32]| -> Vec<f64> {
        match wrap_turn {
            None => {
                let m = x.iter().map(|&v| v as f64).sum::<f64>() / x.len().max(1) as f64;
                x.iter().map(|&v| v as f64 - m).collect()
            }
            Some(turn) => {
                let k = std::f64::consts::TAU / turn;
                let (s, c) = x.iter().fold((0.0, 0.0), |(s, c), &v| {
                    (s + (v as f64 * k).sin(), c + (v as f64 * k).cos())
                });
                let mean = s.atan2(c) / k;
                x.iter()
                    .map(|&v| {
                        let d = (v as f64 - mean).rem_euclid(turn);
                        if d >= turn / 2.0 { d - turn } else { d }
                    })
                    .collect()
            }
        }
    };
    let (x, y) = (centre(a), centre(b));
    let sxy: f64 = x.iter().zip(&y).map(|(p, q)| p * q).sum();
    let sxx: f64 = x.iter().map(|p| p * p).sum();
    let syy: f64 = y.iter().map(|q| q * q).sum();
    (sxy, sxx, syy)
}

fn r_of((sxy, sxx, syy): (f64, f64, f64)) -> f64 {
    if sxx <= 0.0 || syy <= 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

/// Simulates `avatars` avatars (seeds derived from `seed`, personalities from their seeds)
/// for `minutes` at 60 Hz and measures realism against the bars. `minutes` is clamped to
/// [0, 600] (not finite: 0); `avatars` to at least 1.
///
/// # Complexity
/// O(avatars x frames) time (parallel over avatar pairs); O(frames x (p + 1)) memory per
/// avatar pair in flight.
pub fn evaluate_idle(
    model: &IdleModel,
    avatars: usize,
    minutes: f64,
    seed: u64,
    truth: Option<&TruthLabels>,
) -> IdleReport {
    let avatars = avatars.max(1);
    let minutes = if minutes.is_finite() {
        minutes.clamp(0.0, MAX_MINUTES)
    } else {
        0.0
    };
    let frames = (minutes * 60.0 * FRAME_HZ).round() as usize;
    let params = model.pose_params();
    let p = params.len() * model.has_poses() as usize;
    let pairs: Vec<usize> = (0..avatars.div_ceil(2)).collect();
    // Each pair yields (runs with series dropped, per-column r).
    let results: Vec<PairRun> = pairs
        .par_iter()
        .map(|&k| {
            let a = run_avatar(model, avatar_seed(seed, 2 * k), frames);
            let mut runs = vec![a];
            let mut rs = None;
            if 2 * k + 1 < avatars {
                let b = run_avatar(model, avatar_seed(seed, 2 * k + 1), frames);
                rs = Some(
                    (0..p)
                        .map(|j| {
                            let turn = match params[j].kind {
                                crate::imageset::ParamKind::Degrees => Some(360.0),
                                crate::imageset::ParamKind::Radians => Some(std::f64::consts::TAU),
                                crate::imageset::ParamKind::Linear => None,
                            };
                            pearson(&runs[0].series[j], &b.series[j], turn)
                        })
                        .collect(),
                );
                runs.push(b);
            }
            for r in runs.iter_mut() {
                r.series = Vec::new();
            }
            (runs, rs)
        })
        .collect();

    let nc = model.categories().len();
    let mut dwell = vec![0u64; nc];
    let mut all = vec![0u64; nc];
    let mut steps: Vec<f32> = Vec::new();
    let (mut longest, mut visits, mut repeated, mut shifts, mut unreachable) = (0, 0usize, 0, 0, 0);
    let mut rs: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    for (runs, r) in results {
        for run in runs {
            for c in 0..nc {
                dwell[c] += run.dwell_frames[c];
                all[c] += run.all_frames[c];
            }
            steps.extend_from_slice(&run.steps);
            longest = longest.max(run.longest_repeat);
            visits += run.visits;
            repeated += run.repeated_window as usize;
            shifts += run.shifts;
            unreachable += run.unreachable;
        }
        if let Some(r) = r {
            rs.push(r);
        }
    }
    let share = |v: &[u64]| {
        let t: u64 = v.iter().sum();
        v.iter()
            .map(|&x| if t == 0 { 0.0 } else { x as f64 / t as f64 })
            .collect::<Vec<f64>>()
    };
    let (dwell_share, time_share) = (share(&dwell), share(&all));
    let n = model.node_count();
    let mut learned = vec![0usize; nc];
    for u in 0..n {
        learned[model.category_of(u as NodeId)] += 1;
    }
    let mut truth_p = None;
    let mut label_accuracy = None;
    if let Some(t) = truth {
        let mut counts = vec![0usize; nc];
        let (mut compared, mut right) = (0usize, 0usize);
        for (u, name) in t.per_node.iter().enumerate().take(n) {
            let Some(name) = name else { continue };
            compared += 1;
            if let Some(c) = model.categories().iter().position(|c| c == name) {
                counts[c] += 1;
                right += (model.category_of(u as NodeId) == c) as usize;
            }
        }
        if compared > 0 {
            label_accuracy = Some(right as f64 / compared as f64);
            truth_p = Some(
                counts
                    .iter()
                    .map(|&c| c as f64 / compared as f64)
                    .collect::<Vec<_>>(),
            );
        }
    }
    let targets = model.target_shares();
    let categories: Vec<CategoryShare> = (0..nc)
        .map(|c| CategoryShare {
            name: model.categories()[c].clone(),
            p_learned: learned[c] as f64 / n as f64,
            p_truth: truth_p.as_ref().map(|v| v[c]),
            target_share: targets[c],
            dwell_share: dwell_share[c],
            time_share: time_share[c],
        })
        .collect();
    let max_share_error_points = categories
        .iter()
        .map(|c| (c.dwell_share - c.target_share).abs() * 100.0)
        .fold(0.0, f64::max);
    let (max_pose_step, p99_pose_step, pose_step_bar) = if p > 0 && !steps.is_empty() {
        let max = steps.iter().copied().fold(0.0f32, f32::max) as f64;
        let idx = ((steps.len() as f64 * 0.99).ceil() as usize).clamp(1, steps.len()) - 1;
        let (_, p99, _) = steps.select_nth_unstable_by(idx, |a, b| a.total_cmp(b));
        (
            Some(max),
            Some(*p99 as f64),
            Some(model.config().shift.peak_speed_rad_per_sec / FRAME_HZ),
        )
    } else {
        (None, None, None)
    };
    let correlations = (0..p)
        .map(|j| {
            let v: Vec<f64> = rs.iter().map(|r| r_of(r[j]).abs()).collect();
            let sum = rs.iter().fold((0.0, 0.0, 0.0), |a, r| {
                (a.0 + r[j].0, a.1 + r[j].1, a.2 + r[j].2)
            });
            ColumnCorrelation {
                param: params[j].name.clone(),
                pooled: r_of(sum),
                mean_abs: if v.is_empty() {
                    0.0
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                },
                max_abs: v.iter().copied().fold(0.0, f64::max),
            }
        })
        .collect();
    IdleReport {
        avatars,
        minutes,
        frame_hz: FRAME_HZ,
        nodes: n,
        label_accuracy,
        categories,
        max_share_error_points,
        max_pose_step,
        p99_pose_step,
        pose_step_bar,
        longest_repeat_visits: longest,
        mean_visits: visits as f64 / avatars as f64,
        avatars_with_repeated_window: repeated,
        correlations,
        shifts,
        unreachable_targets: unreachable,
        cursor_bytes: IdleCursor::STATE_BYTES,
        model_bytes: model.memory_bytes(),
    }
}

impl IdleReport {
    /// Whether the pose-step bar holds (true without poses).
    pub fn steps_pass(&self) -> bool {
        match (self.max_pose_step, self.pose_step_bar) {
            (Some(m), Some(b)) => m <= b * (1.0 + 1e-6),
            _ => true,
        }
    }
    /// Whether every dwell share is within 3 points of its target.
    pub fn shares_pass(&self) -> bool {
        self.max_share_error_points <= SHARE_BAR_POINTS
    }
    /// Whether no avatar repeats a 10 s window within 10 minutes.
    pub fn repetition_pass(&self) -> bool {
        self.avatars_with_repeated_window == 0
    }
    /// Whether the pooled |r| of every pose column is below 0.1 (true with fewer than 2
    /// avatars or no poses).
    pub fn correlation_pass(&self) -> bool {
        self.correlations
            .iter()
            .all(|c| c.pooled.abs() < CORRELATION_BAR)
    }
    /// Whether every bar holds.
    pub fn pass(&self) -> bool {
        self.steps_pass() && self.shares_pass() && self.repetition_pass() && self.correlation_pass()
    }
}

fn verdict(ok: bool) -> &'static str {
    if ok { "PASS" } else { "FAIL" }
}

impl fmt::Display for IdleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "idle motion: {} avatars x {} min at {} Hz on {} nodes",
            self.avatars, self.minutes, self.frame_hz, self.nodes
        )?;
        if let Some(a) = self.label_accuracy {
            writeln!(f, "label accuracy against truth: {:.2} %", a * 100.0)?;
        }
        writeln!(
            f,
            "{:<12} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "category", "P", "P truth", "target", "dwell", "all time"
        )?;
        for c in &self.categories {
            let t = c.p_truth.map_or("-".to_string(), |v| format!("{v:.4}"));
            writeln!(
                f,
                "{:<12} {:>8.4} {:>8} {:>8.4} {:>8.4} {:>8.4}",
                c.name, c.p_learned, t, c.target_share, c.dwell_share, c.time_share
            )?;
        }
        writeln!(
            f,
            "{:<44} {:>12} {:>14}  verdict",
            "measure", "value", "bar"
        )?;
        let row = |f: &mut fmt::Formatter<'_>, m: &str, v: String, b: String, ok: bool| {
            writeln!(f, "{m:<44} {v:>12} {b:>14}  {}", verdict(ok))
        };
        if let (Some(m), Some(p), Some(b)) =
            (self.max_pose_step, self.p99_pose_step, self.pose_step_bar)
        {
            row(
                f,
                "largest pose step per frame (rad)",
                format!("{m:.5}"),
                format!("<= {b:.5}"),
                self.steps_pass(),
            )?;
            writeln!(
                f,
                "{:<44} {:>12}",
                "99th-percentile pose step per frame (rad)",
                format!("{p:.5}")
            )?;
        }
        row(
            f,
            "largest |dwell share - target| (points)",
            format!("{:.2}", self.max_share_error_points),
            format!("<= {SHARE_BAR_POINTS:.1}"),
            self.shares_pass(),
        )?;
        row(
            f,
            "avatars repeating a 10 s window in 10 min",
            format!("{}", self.avatars_with_repeated_window),
            "0".to_string(),
            self.repetition_pass(),
        )?;
        writeln!(
            f,
            "{:<44} {:>12}",
            "longest repeated stretch (visits)",
            format!("{} of {:.0}", self.longest_repeat_visits, self.mean_visits)
        )?;
        if self.avatars < 2 && !self.correlations.is_empty() {
            // One avatar has no other to correlate with: the bar is not measured, and says so
            // rather than printing a correlation of 0 as a pass.
            writeln!(
                f,
                "{:<44} {:>12} {:>14}  not measured (needs 2 or more avatars)",
                "|corr| between avatars",
                "n/a",
                format!("< {CORRELATION_BAR}"),
            )?;
        }
        for c in self.correlations.iter().filter(|_| self.avatars >= 2) {
            row(
                f,
                &format!("|corr| between avatars (pooled), {}", c.param),
                format!("{:.4}", c.pooled.abs()),
                format!("< {CORRELATION_BAR}"),
                c.pooled.abs() < CORRELATION_BAR,
            )?;
            writeln!(
                f,
                "{:<44} {:>12}",
                format!("  per pair: mean / max |corr|, {}", c.param),
                format!("{:.4} / {:.4}", c.mean_abs, c.max_abs)
            )?;
        }
        writeln!(
            f,
            "{:<44} {:>12}",
            "unreachable targets skipped",
            format!("{} of {} shifts", self.unreachable_targets, self.shifts)
        )?;
        writeln!(
            f,
            "{:<44} {:>12}",
            "bytes per avatar / shared model",
            format!("{} / {}", self.cursor_bytes, self.model_bytes)
        )?;
        write!(f, "overall: {}", verdict(self.pass()))
    }
}

/// Polynomial hashes of every length-`w` window of `seq`.
fn window_hashes(seq: &[NodeId], w: usize) -> Vec<u64> {
    const B: u64 = 0x100_0000_01b3;
    if w == 0 || w > seq.len() {
        return Vec::new();
    }
    let bw = (0..w).fold(1u64, |a, _| a.wrapping_mul(B));
    let mut h = 0u64;
    let mut out = Vec::with_capacity(seq.len() - w + 1);
    for (i, &x) in seq.iter().enumerate() {
        h = h.wrapping_mul(B).wrapping_add(x as u64 + 1);
        if i >= w {
            h = h.wrapping_sub((seq[i - w] as u64 + 1).wrapping_mul(bw));
        }
        if i + 1 >= w {
            out.push(h);
        }
    }
    out
}

/// Two window starts `i < j` with `j - i >= min_gap` whose length-`w` windows of `seq` are
/// equal (the first such pair by `(hash, i)` order), or `None`.
///
/// # Complexity
/// O(len log len) time, O(len) space (hashing, then exact comparison of candidates).
pub fn repeated_window(seq: &[NodeId], w: usize, min_gap: usize) -> Option<(usize, usize)> {
    let hashes = window_hashes(seq, w);
    let mut order: Vec<(u64, usize)> = hashes.iter().copied().zip(0..).collect();
    order.sort_unstable();
    for group in order.chunk_by(|a, b| a.0 == b.0) {
        for (x, &(_, i)) in group.iter().enumerate() {
            for &(_, j) in &group[x + 1..] {
                if j - i >= min_gap && seq[i..i + w] == seq[j..j + w] {
                    return Some((i, j));
                }
            }
        }
    }
    None
}

/// Length of the longest stretch of `seq` that occurs at two different start positions
/// (occurrences may overlap).
///
/// # Complexity
/// O(len log^2 len) time (binary search on the length, hashing at each), O(len) space.
pub fn longest_repeat(seq: &[NodeId]) -> usize {
    let (mut lo, mut hi) = (0usize, seq.len().saturating_sub(1));
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if repeated_window(seq, mid, 1).is_some() {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Oracle: compare every pair of windows directly.
    fn brute_longest(seq: &[NodeId]) -> usize {
        let n = seq.len();
        let mut best = 0;
        for i in 0..n {
            for j in i + 1..n {
                let mut l = 0;
                while j + l < n && seq[i + l] == seq[j + l] {
                    l += 1;
                }
                best = best.max(l);
            }
        }
        best
    }

    #[test]
    fn repeat_search_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let n = rng.random_range(0..60);
            let alphabet = rng.random_range(1..5);
            let seq: Vec<NodeId> = (0..n).map(|_| rng.random_range(0..alphabet)).collect();
            assert_eq!(longest_repeat(&seq), brute_longest(&seq), "{seq:?}");
        }
        assert_eq!(repeated_window(&[1, 2, 3, 1, 2, 3], 3, 1), Some((0, 3)));
        assert_eq!(repeated_window(&[1, 2, 3, 1, 2, 4], 3, 1), None);
        assert_eq!(repeated_window(&[5, 5, 5], 2, 2), None);
        assert_eq!(repeated_window(&[5, 5, 5], 2, 1), Some((0, 1)));
    }
}
