//! The settings of [`super::EyeHead`]: limits, propensity, timing, the chain (RON or code).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// How far each eye turns in its orbit, degrees from straight ahead, per direction. *Inner*
/// is towards the nose (the left eye turning right), *outer* away from it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeLimits {
    /// Towards the nose (adduction).
    pub inner_deg: f64,
    /// Away from the nose (abduction).
    pub outer_deg: f64,
    /// Upwards (elevation).
    pub up_deg: f64,
    /// Downwards (depression).
    pub down_deg: f64,
}

impl Default for EyeLimits {
    /// 45 degrees inwards and outwards, 35 up, 45 down: a typical adult range of ocular
    /// rotation, smaller upwards than downwards.
    fn default() -> EyeLimits {
        EyeLimits {
            inner_deg: 45.0,
            outer_deg: 45.0,
            up_deg: 35.0,
            down_deg: 45.0,
        }
    }
}

/// How far the head turns relative to the body (the whole chain from the spine to the head
/// together), degrees, per side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadLimits {
    /// Turning left (positive yaw).
    pub left_deg: f64,
    /// Turning right.
    pub right_deg: f64,
    /// Looking up (extension).
    pub up_deg: f64,
    /// Looking down (flexion).
    pub down_deg: f64,
}

impl Default for HeadLimits {
    /// 80 degrees to each side, 60 up, 50 down: a typical adult cervical range of motion.
    fn default() -> HeadLimits {
        HeadLimits {
            left_deg: 80.0,
            right_deg: 80.0,
            up_deg: 60.0,
            down_deg: 50.0,
        }
    }
}

/// The head's share of a gaze shift on one axis (Stahl 1999): none within `eye_only_deg`,
/// beyond it `slope` of the rest. A shift of A degrees moves the head by
/// `slope * (A - eye_only_deg)` when A is larger than `eye_only_deg`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Propensity {
    /// Shifts up to this size (degrees) are made by the eyes alone.
    pub eye_only_deg: f64,
    /// The head's share of the part of a shift beyond `eye_only_deg`, in 0..=1.
    pub slope: f64,
}

/// What a gaze beyond what the eyes and the head reach does.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum OutOfReach {
    /// Eyes and head go as far as they can and stay there (the pose is flagged clamped).
    #[default]
    Clamp,
    /// The body turns by the yaw the eyes and head cannot make (pitch is clamped).
    TurnBody,
    /// The gaze holds the last direction within reach (flagged clamped).
    Drop,
}

/// One bone of the chain that carries the head's rotation (from the body up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainLink {
    /// The bone's role or name (`spine`, `neck`, `head`): the plugin maps it to a bone.
    pub name: String,
    /// Its share of the head's rotation (the shares are normalised to sum to 1).
    pub weight: f64,
}

/// Settings of eye-head coordination (one per avatar kind; the per-avatar state is
/// [`super::EyeHead`]). Every field has a default; a RON file may give only some.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EyeHeadConfig {
    /// Each eye's limits (the right eye's mirror the left's).
    pub eyes: EyeLimits,
    /// The head's limits relative to the body.
    pub head: HeadLimits,
    /// Width (degrees) of the soft zone inside every limit, where angles are compressed
    /// towards the limit instead of stopping at it ([`super::soft_clamp`]).
    pub soft_zone_deg: f64,
    /// Horizontal head-movement propensity.
    pub yaw: Propensity,
    /// Vertical head-movement propensity.
    pub pitch: Propensity,
    /// Seconds the head takes to cover 95 % of a step of its goal (critically damped).
    pub head_settle_s: f64,
    /// Eccentricity (degrees, per axis) beyond which the eyes do not rest: the head's goal is
    /// pulled along so that the eyes come back within it.
    pub eye_comfort_deg: f64,
    /// A gaze moving slower than this (degrees per second) for [`SETTLE_HOLD_S`] has
    /// settled: the next shift's head share is measured from where the head is going then.
    pub settle_speed_deg_s: f64,
    /// Distance between the eyes, metres (vergence on a near target).
    pub interocular_m: f64,
    /// Upper-lid degrees per degree of downward eye pitch.
    pub lid_down: f64,
    /// Upper-lid degrees per degree of upward eye pitch.
    pub lid_up: f64,
    /// A gaze beyond eyes + head.
    pub out_of_reach: OutOfReach,
    /// The bones sharing the head's rotation, from the body up.
    pub chain: Vec<ChainLink>,
}

/// How long a gaze must stay slow to count as settled, seconds.
pub const SETTLE_HOLD_S: f64 = 0.05;

impl Default for EyeHeadConfig {
    fn default() -> EyeHeadConfig {
        EyeHeadConfig {
            eyes: EyeLimits::default(),
            head: HeadLimits::default(),
            soft_zone_deg: 5.0,
            yaw: Propensity {
                eye_only_deg: 15.0,
                slope: 0.7,
            },
            pitch: Propensity {
                eye_only_deg: 12.0,
                slope: 0.5,
            },
            head_settle_s: 0.4,
            eye_comfort_deg: 25.0,
            settle_speed_deg_s: 10.0,
            interocular_m: 0.063,
            lid_down: 1.0,
            lid_up: 0.8,
            out_of_reach: OutOfReach::Clamp,
            chain: vec![
                ChainLink {
                    name: "spine".into(),
                    weight: 0.1,
                },
                ChainLink {
                    name: "neck".into(),
                    weight: 0.35,
                },
                ChainLink {
                    name: "head".into(),
                    weight: 0.55,
                },
            ],
        }
    }
}

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EyeHeadConfigError {
    /// A number outside its range (or not finite).
    #[error("eye-head setting `{field}` is {value}; it must be {range}")]
    OutOfRange {
        /// The field, e.g. `eyes.inner_deg`.
        field: String,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// The chain has no bone with a positive weight.
    #[error(
        "eye-head `chain` needs at least one bone with a positive weight (e.g. `(name: \"head\", weight: 1.0)`)"
    )]
    EmptyChain,
    /// The RON text does not parse.
    #[error("eye-head settings: {0}")]
    Parse(String),
}

impl EyeHeadConfig {
    /// Parses RON settings (missing fields take their defaults) and validates them.
    ///
    /// # Errors
    /// [`EyeHeadConfigError::Parse`] naming the line and column, or a validation error.
    pub fn from_ron(text: &str) -> Result<EyeHeadConfig, EyeHeadConfigError> {
        let cfg: EyeHeadConfig =
            ron::from_str(text).map_err(|e| EyeHeadConfigError::Parse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every number against its range.
    ///
    /// # Errors
    /// [`EyeHeadConfigError::OutOfRange`] naming the first field out of range, or
    /// [`EyeHeadConfigError::EmptyChain`].
    pub fn validate(&self) -> Result<(), EyeHeadConfigError> {
        let check = |field: &str, value: f64, ok: bool, range: &'static str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(EyeHeadConfigError::OutOfRange {
                    field: field.to_string(),
                    value,
                    range,
                })
            }
        };
        let e = &self.eyes;
        for (f, v) in [
            ("eyes.inner_deg", e.inner_deg),
            ("eyes.outer_deg", e.outer_deg),
            ("eyes.up_deg", e.up_deg),
            ("eyes.down_deg", e.down_deg),
        ] {
            check(f, v, v > 0.0 && v <= 90.0, "in (0, 90] degrees")?;
        }
        let h = &self.head;
        for (f, v) in [
            ("head.left_deg", h.left_deg),
            ("head.right_deg", h.right_deg),
            ("head.up_deg", h.up_deg),
            ("head.down_deg", h.down_deg),
        ] {
            check(f, v, (0.0..=180.0).contains(&v), "in [0, 180] degrees")?;
        }
        let smallest = [e.inner_deg, e.outer_deg, e.up_deg, e.down_deg]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        check(
            "soft_zone_deg",
            self.soft_zone_deg,
            self.soft_zone_deg >= 0.0 && self.soft_zone_deg < smallest,
            "at least 0 and below the smallest eye limit",
        )?;
        for (name, p) in [("yaw", &self.yaw), ("pitch", &self.pitch)] {
            check(
                &format!("{name}.eye_only_deg"),
                p.eye_only_deg,
                (0.0..=180.0).contains(&p.eye_only_deg),
                "in [0, 180] degrees",
            )?;
            check(
                &format!("{name}.slope"),
                p.slope,
                (0.0..=1.0).contains(&p.slope),
                "in [0, 1]",
            )?;
        }
        check(
            "head_settle_s",
            self.head_settle_s,
            self.head_settle_s > 0.0 && self.head_settle_s <= 60.0,
            "in (0, 60] seconds",
        )?;
        check(
            "eye_comfort_deg",
            self.eye_comfort_deg,
            self.eye_comfort_deg > 0.0 && self.eye_comfort_deg <= 90.0,
            "in (0, 90] degrees",
        )?;
        check(
            "settle_speed_deg_s",
            self.settle_speed_deg_s,
            self.settle_speed_deg_s > 0.0,
            "above 0 degrees per second",
        )?;
        check(
            "interocular_m",
            self.interocular_m,
            (0.0..=1.0).contains(&self.interocular_m),
            "in [0, 1] metres",
        )?;
        for (f, v) in [("lid_down", self.lid_down), ("lid_up", self.lid_up)] {
            check(f, v, (0.0..=2.0).contains(&v), "in [0, 2]")?;
        }
        for (i, l) in self.chain.iter().enumerate() {
            check(
                &format!("chain[{i}].weight"),
                l.weight,
                l.weight >= 0.0,
                "at least 0",
            )?;
        }
        if self.chain.iter().map(|l| l.weight).sum::<f64>() <= 0.0 {
            return Err(EyeHeadConfigError::EmptyChain);
        }
        Ok(())
    }

    /// The cyclopean (both eyes together) horizontal range: the smaller of inner and outer,
    /// since one eye turns inwards while the other turns outwards.
    pub fn eye_yaw_range(&self) -> f64 {
        self.eyes.inner_deg.min(self.eyes.outer_deg)
    }

    /// The gaze range of eyes and head together, `([yaw_min, pitch_min], [yaw_max,
    /// pitch_max])`, relative to the body.
    pub fn reach(&self) -> ([f64; 2], [f64; 2]) {
        let ey = self.eye_yaw_range();
        (
            [
                -(self.head.right_deg + ey),
                -(self.head.down_deg + self.eyes.down_deg),
            ],
            [self.head.left_deg + ey, self.head.up_deg + self.eyes.up_deg],
        )
    }

    /// Whether the eyes and the head together can look along `gaze` (`[yaw, pitch]`
    /// degrees relative to the body) without turning the body.
    pub fn within_reach(&self, gaze: [f64; 2]) -> bool {
        let (lo, hi) = self.reach();
        (0..2).all(|a| gaze[a] >= lo[a] && gaze[a] <= hi[a])
    }

    /// Each chain bone's share of `head` (`[yaw, pitch]` degrees), in chain order: the
    /// normalised weights times the head's rotation (they sum to `head`).
    pub fn chain_angles(&self, head: [f64; 2]) -> impl Iterator<Item = (&str, [f64; 2])> + '_ {
        let total: f64 = self.chain.iter().map(|l| l.weight).sum();
        self.chain.iter().map(move |l| {
            let s = if total > 0.0 { l.weight / total } else { 0.0 };
            (l.name.as_str(), [head[0] * s, head[1] * s])
        })
    }
}
