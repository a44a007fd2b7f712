//! The behaviour model's configuration ([`BehaviourConfig`], RON) and per-avatar
//! [`Personality`].

use super::IdleError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Largest supported `targets.anti_repeat`.
pub const MAX_ANTI_REPEAT: usize = 8;

/// How the sequence of gaze categories is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SequenceModel {
    /// The thesis: categories drawn independently so that the share of *dwell time* spent on
    /// each category equals its weight. `weights` maps category -> weight; empty (default)
    /// means P(s) of the roadmap's labels.
    Probabilities {
        /// Category -> target time share (normalised; need not sum to 1). Default: empty.
        weights: BTreeMap<String, f64>,
    },
    /// The thesis's named future work: a Markov chain over categories. `transitions` maps
    /// the current category to the probabilities of the next one (rows are normalised; every
    /// category of the roadmap with a non-zero row is a state).
    Markov {
        /// Current category -> (next category -> probability).
        transitions: BTreeMap<String, BTreeMap<String, f64>>,
    },
    /// A Markov chain learned from an observed category sequence (e.g. a gaze recording):
    /// transition probabilities = counted transitions / row total, plus `smoothing` on every
    /// entry of the categories that occur.
    Observed {
        /// The observed category names, in time order (at least 2).
        sequence: Vec<String>,
        /// Pseudo-count added to every transition between occurring categories (>= 0).
        /// Default in RON: 0.
        #[serde(default)]
        smoothing: f64,
    },
}

impl Default for SequenceModel {
    fn default() -> Self {
        SequenceModel::Probabilities {
            weights: BTreeMap::new(),
        }
    }
}

/// A dwell-time distribution: log-normal with the given mean and coefficient of variation,
/// clamped to `[min_secs, max_secs]` (the clamping is taken into account wherever the mean
/// is used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dwell {
    /// Mean dwell time before clamping, seconds (> 0). Default: 1.5.
    pub mean_secs: f64,
    /// Coefficient of variation (standard deviation / mean, >= 0). Default: 0.6.
    pub cv: f64,
    /// Shortest dwell, seconds (>= 0). Default: 0.2.
    pub min_secs: f64,
    /// Longest dwell, seconds (>= min_secs). Default: 15.
    pub max_secs: f64,
}

impl Default for Dwell {
    fn default() -> Self {
        Dwell {
            mean_secs: 1.5,
            cv: 0.6,
            min_secs: 0.2,
            max_secs: 15.0,
        }
    }
}

impl Dwell {
    fn with_mean(mean_secs: f64) -> Dwell {
        Dwell {
            mean_secs,
            ..Dwell::default()
        }
    }
}

/// Gaze-shift timing: main-sequence style, bigger shifts take longer; the pose follows a
/// minimum-jerk profile (eased in and out) whose peak speed is 15/8 of the mean speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShiftTiming {
    /// Duration of a zero-amplitude shift, seconds (>= 0). Default: 0.2.
    pub base_secs: f64,
    /// Extra duration per radian of amplitude (pose metric: summed angle change), seconds per
    /// radian (>= 0). Default: 0.45 (a 20 degree shift takes 0.36 s, 60 degrees 0.67 s).
    pub secs_per_rad: f64,
    /// Hard cap on the pose speed, radians per second of the pose metric (> 0). Shifts are
    /// lengthened so the eased peak never exceeds it. Default: 4.0 (about 230 deg/s).
    pub peak_speed_rad_per_sec: f64,
    /// For roadmaps without poses: extra duration per edge of the path, seconds (>= 0).
    /// Default: 0.04.
    pub secs_per_hop: f64,
    /// For roadmaps without poses: cap on the speed in edges per second (> 0). Default: 40.
    pub peak_hops_per_sec: f64,
}

impl Default for ShiftTiming {
    fn default() -> Self {
        ShiftTiming {
            base_secs: 0.2,
            secs_per_rad: 0.45,
            peak_speed_rad_per_sec: 4.0,
            secs_per_hop: 0.04,
            peak_hops_per_sec: 40.0,
        }
    }
}

/// Fixational micro-motion while dwelling: small moves to neighbouring nodes of the same
/// category, staying within one edge of the dwell's anchor node, so a still head is never
/// frozen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MicroMotion {
    /// Whether micro-motion happens. Default: true.
    pub enabled: bool,
    /// Mean time between micro-moves, seconds (exponentially distributed, > 0). Default: 0.7.
    pub interval_mean_secs: f64,
    /// Duration of one micro-move, seconds (> 0; lengthened if the peak speed demands).
    /// Default: 0.3.
    pub move_secs: f64,
}

impl Default for MicroMotion {
    fn default() -> Self {
        MicroMotion {
            enabled: true,
            interval_mean_secs: 0.7,
            move_secs: 0.3,
        }
    }
}

/// How gaze targets are chosen among the images of a category.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TargetChoice {
    /// Only images whose label confidence is at least this are targets, in [0, 1] (a category
    /// with none falls back to all its images). Default: 0.5.
    pub min_confidence: f32,
    /// Number of target nodes per category drawn (seeded by `pool_seed`) from all eligible
    /// images; each gets a precomputed shortest-path tree (memory: 2 bytes per node per
    /// target). Default: 48.
    pub pool_per_category: usize,
    /// Seed of the target pool draw. Default: 0.
    pub pool_seed: u64,
    /// An avatar avoids its last `anti_repeat` targets (0..=8). Default: 4.
    pub anti_repeat: usize,
}

impl Default for TargetChoice {
    fn default() -> Self {
        TargetChoice {
            min_confidence: 0.5,
            pool_per_category: 48,
            pool_seed: 0,
            anti_repeat: 4,
        }
    }
}

/// A speed factor for shifts between two categories (thesis future work: "different
/// velocities for different object pairs").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpeed {
    /// Category the shift starts from.
    pub from: String,
    /// Category the shift goes to.
    pub to: String,
    /// Speed factor (> 0): 2 halves the shift's duration (still capped by the peak speed).
    pub speed_scale: f64,
    /// Whether the factor also applies from `to` to `from`. Default in RON: true.
    #[serde(default = "yes")]
    pub both_ways: bool,
}

fn yes() -> bool {
    true
}

/// The idle behaviour model's configuration: serialisable (RON), every field with its unit
/// and default. Categories are named; names the roadmap lacks are reported by
/// [`super::IdleModel::ignored_names`] (dwell entries) or rejected (sequence, pair speeds).
///
/// ```
/// use visual_roadmap::idle::BehaviourConfig;
/// let c = BehaviourConfig::from_ron_str("(shift: (peak_speed_rad_per_sec: 3.0))").unwrap();
/// assert_eq!(c.shift.peak_speed_rad_per_sec, 3.0);
/// assert_eq!(c.shift.base_secs, 0.2); // the rest keeps its defaults
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BehaviourConfig {
    /// How categories follow each other. Default: `Probabilities(weights: {})` (P(s)).
    pub sequence: SequenceModel,
    /// Dwell distribution per category name. Default: office categories of the thesis
    /// (screen 2.5 s, keyboard 1.2 s, mouse 0.9 s, pen 1.2 s, wall 1.5 s, floor 1.0 s,
    /// space 1.0 s mean, cv 0.6); see docs/idle-motion.md for the sources.
    pub dwell: BTreeMap<String, Dwell>,
    /// Dwell distribution of categories not in `dwell`. Default: mean 1.5 s, cv 0.6,
    /// 0.2..15 s.
    pub default_dwell: Dwell,
    /// Gaze-shift timing.
    pub shift: ShiftTiming,
    /// Fixational micro-motion.
    pub micro: MicroMotion,
    /// Target choice.
    pub targets: TargetChoice,
    /// Per-pair speed factors. Default: none.
    pub pair_speed: Vec<PairSpeed>,
}

impl Default for BehaviourConfig {
    fn default() -> Self {
        let dwell = [
            ("screen", 2.5),
            ("keyboard", 1.2),
            ("mouse", 0.9),
            ("pen", 1.2),
            ("wall", 1.5),
            ("floor", 1.0),
            ("space", 1.0),
        ]
        .into_iter()
        .map(|(k, m)| (k.to_string(), Dwell::with_mean(m)))
        .collect();
        BehaviourConfig {
            sequence: SequenceModel::default(),
            dwell,
            default_dwell: Dwell::default(),
            shift: ShiftTiming::default(),
            micro: MicroMotion::default(),
            targets: TargetChoice::default(),
            pair_speed: Vec::new(),
        }
    }
}

fn check(ok: bool, field: &str, value: f64, rule: &str) -> Result<(), IdleError> {
    if ok {
        Ok(())
    } else {
        Err(IdleError::ConfigValue {
            field: field.to_string(),
            value,
            rule: rule.to_string(),
        })
    }
}

impl BehaviourConfig {
    /// Parses and validates a RON config. Missing fields keep their defaults.
    ///
    /// Errors name the line and column (syntax, unknown field) or the field and value
    /// (out-of-range numbers).
    pub fn from_ron_str(text: &str) -> Result<BehaviourConfig, IdleError> {
        // A UTF-8 byte-order mark (some editors write one) is not part of the RON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let config: BehaviourConfig = ron::from_str(text).map_err(|e| IdleError::ConfigSyntax {
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// [`BehaviourConfig::from_ron_str`] on a file's bytes: a UTF-8 byte-order mark is
    /// skipped; bytes that are not UTF-8 are a syntax error naming the line and column.
    ///
    /// # Errors
    /// [`IdleError::ConfigSyntax`] or a range error naming the field.
    pub fn from_bytes(bytes: &[u8]) -> Result<BehaviourConfig, IdleError> {
        let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let before = &bytes[..e.valid_up_to()];
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let col = before.len()
                - before
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1)
                + 1;
            IdleError::ConfigSyntax {
                line,
                col,
                message: "not UTF-8 text".into(),
            }
        })?;
        Self::from_ron_str(text)
    }

    /// The config as pretty RON (round-trips through [`BehaviourConfig::from_ron_str`]).
    pub fn to_ron_string(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("BehaviourConfig serialises: it has only maps with string keys and numbers")
    }

    /// Checks every number's range; errors name the field.
    pub fn validate(&self) -> Result<(), IdleError> {
        let mut dwells: Vec<(String, &Dwell)> = self
            .dwell
            .iter()
            .map(|(k, d)| (format!("dwell[{k:?}]"), d))
            .collect();
        dwells.push(("default_dwell".to_string(), &self.default_dwell));
        for (name, d) in dwells {
            let f = |x: &str| format!("{name}.{x}");
            check(
                d.mean_secs.is_finite() && d.mean_secs > 0.0,
                &f("mean_secs"),
                d.mean_secs,
                "must be > 0 seconds",
            )?;
            check(
                d.cv.is_finite() && d.cv >= 0.0 && d.cv <= 10.0,
                &f("cv"),
                d.cv,
                "must be in [0, 10]",
            )?;
            check(
                d.min_secs.is_finite() && d.min_secs >= 0.0,
                &f("min_secs"),
                d.min_secs,
                "must be >= 0 seconds",
            )?;
            check(
                d.max_secs.is_finite() && d.max_secs >= d.min_secs,
                &f("max_secs"),
                d.max_secs,
                "must be finite and >= min_secs",
            )?;
        }
        let s = &self.shift;
        check(
            s.base_secs.is_finite() && s.base_secs >= 0.0,
            "shift.base_secs",
            s.base_secs,
            "must be >= 0",
        )?;
        check(
            s.secs_per_rad.is_finite() && s.secs_per_rad >= 0.0,
            "shift.secs_per_rad",
            s.secs_per_rad,
            "must be >= 0",
        )?;
        check(
            s.peak_speed_rad_per_sec.is_finite() && s.peak_speed_rad_per_sec > 0.0,
            "shift.peak_speed_rad_per_sec",
            s.peak_speed_rad_per_sec,
            "must be > 0",
        )?;
        check(
            s.secs_per_hop.is_finite() && s.secs_per_hop >= 0.0,
            "shift.secs_per_hop",
            s.secs_per_hop,
            "must be >= 0",
        )?;
        check(
            s.peak_hops_per_sec.is_finite() && s.peak_hops_per_sec > 0.0,
            "shift.peak_hops_per_sec",
            s.peak_hops_per_sec,
            "must be > 0",
        )?;
        let m = &self.micro;
        check(
            m.interval_mean_secs.is_finite() && m.interval_mean_secs > 0.0,
            "micro.interval_mean_secs",
            m.interval_mean_secs,
            "must be > 0",
        )?;
        check(
            m.move_secs.is_finite() && m.move_secs > 0.0,
            "micro.move_secs",
            m.move_secs,
            "must be > 0",
        )?;
        let t = &self.targets;
        check(
            (0.0..=1.0).contains(&t.min_confidence),
            "targets.min_confidence",
            t.min_confidence as f64,
            "must be in [0, 1]",
        )?;
        check(
            (1..=4096).contains(&t.pool_per_category),
            "targets.pool_per_category",
            t.pool_per_category as f64,
            "must be in 1..=4096",
        )?;
        check(
            t.anti_repeat <= MAX_ANTI_REPEAT,
            "targets.anti_repeat",
            t.anti_repeat as f64,
            "must be in 0..=8",
        )?;
        for (i, p) in self.pair_speed.iter().enumerate() {
            check(
                p.speed_scale.is_finite() && p.speed_scale > 0.0,
                &format!("pair_speed[{i}].speed_scale"),
                p.speed_scale,
                "must be > 0",
            )?;
        }
        match &self.sequence {
            SequenceModel::Probabilities { weights } => {
                for (k, &w) in weights {
                    check(
                        w.is_finite() && w >= 0.0,
                        &format!("sequence.weights[{k:?}]"),
                        w,
                        "must be >= 0",
                    )?;
                }
            }
            SequenceModel::Markov { transitions } => {
                for (from, row) in transitions {
                    for (to, &p) in row {
                        check(
                            p.is_finite() && p >= 0.0,
                            &format!("sequence.transitions[{from:?}][{to:?}]"),
                            p,
                            "must be >= 0",
                        )?;
                    }
                }
            }
            SequenceModel::Observed {
                sequence,
                smoothing,
            } => {
                check(
                    smoothing.is_finite() && *smoothing >= 0.0,
                    "sequence.smoothing",
                    *smoothing,
                    "must be >= 0",
                )?;
                check(
                    sequence.len() >= 2,
                    "sequence.sequence",
                    sequence.len() as f64,
                    "needs at least 2 observed categories",
                )?;
            }
        }
        Ok(())
    }
}

/// Per-avatar personality: scales applied on top of the shared [`BehaviourConfig`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Personality {
    /// Shift speed factor (> 0): 1.25 = shifts 25 % faster (never above the peak speed).
    /// Default: 1.
    pub speed_scale: f32,
    /// Dwell-time factor (> 0): 1.5 = dwells 50 % longer. Default: 1.
    pub dwell_scale: f32,
    /// Amplitude preference (> 0): each shift draws three candidate targets of the chosen
    /// category; below 1 the nearest is taken (small head movements), above 1 the farthest,
    /// exactly 1 a uniformly random one. Default: 1.
    pub amplitude_scale: f32,
}

impl Default for Personality {
    fn default() -> Self {
        Personality {
            speed_scale: 1.0,
            dwell_scale: 1.0,
            amplitude_scale: 1.0,
        }
    }
}

impl Personality {
    /// A personality drawn from `seed`: speed and dwell scales uniform in [0.8, 1.25],
    /// amplitude scale 0.9, 1 or 1.1 with equal odds.
    pub fn from_seed(seed: u64) -> Personality {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5045_5253_4f4e_4131);
        Personality {
            speed_scale: rng.random_range(0.8..1.25),
            dwell_scale: rng.random_range(0.8..1.25),
            amplitude_scale: [0.9, 1.0, 1.1][rng.random_range(0..3)],
        }
    }

    pub(crate) fn sanitised(self) -> Personality {
        let fix = |x: f32| {
            if x.is_finite() && x > 0.0 {
                x.clamp(0.01, 100.0)
            } else {
                1.0
            }
        };
        Personality {
            speed_scale: fix(self.speed_scale),
            dwell_scale: fix(self.dwell_scale),
            amplitude_scale: fix(self.amplitude_scale),
        }
    }
}

#[cfg(test)]
mod from_bytes_tests {
    use super::*;

    #[test]
    fn from_bytes_accepts_a_byte_order_mark_and_names_bad_utf8() {
        let text = "(shift: (peak_speed_rad_per_sec: 3.0))";
        let plain = BehaviourConfig::from_bytes(text.as_bytes()).unwrap();
        let bom = [b"\xef\xbb\xbf".as_slice(), text.as_bytes()].concat();
        assert_eq!(BehaviourConfig::from_bytes(&bom).unwrap(), plain);
        assert_eq!(
            BehaviourConfig::from_ron_str(&format!("\u{feff}{text}")).unwrap(),
            plain
        );
        match BehaviourConfig::from_bytes(b"(\n  shift: \xff)") {
            Err(IdleError::ConfigSyntax { line, col, message }) => {
                assert_eq!((line, col), (2, 10));
                assert!(message.contains("UTF-8"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }
}
