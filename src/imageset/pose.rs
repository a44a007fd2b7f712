//! Pose parameters (`poses.csv` columns) and the pose metric (thesis "theta-G": angles by
//! shortest circular difference summed over joints; other parameters Euclidean), with the
//! angle helpers (wrapping, shortest differences) and the nearest-pose scan that the
//! planner, the idle motion and the robot playback share.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How a pose parameter is measured; decided by the column name's suffix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ParamKind {
    /// An angle in degrees (`*_deg`): differences wrap around 360.
    Degrees,
    /// An angle in radians (`*_rad`): differences wrap around 2 pi.
    Radians,
    /// Any other number (a position, a length): plain difference.
    Linear,
}

/// One pose parameter: a `poses.csv` column, with its joint limits and whether it wraps
/// (from `joints.ron`, else inferred from the samples: see `docs/imageset-format.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "PoseParamRepr")]
pub struct PoseParam {
    /// The column name, e.g. `yaw_deg`.
    pub name: String,
    /// Its kind, from the suffix.
    pub kind: ParamKind,
    /// Whether the column is periodic (a fully rotating joint): differences and
    /// interpolation go the shortest way round. Only angles wrap; a non-wrapping angle is
    /// limited and never moves "the short way round" through its limit.
    pub wraps: bool,
    /// The joint limits `[min, max]` in the column's unit, `None` for a wrapping column (a
    /// full turn) or where they are not known ([`PoseParam::from_name`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<[f64; 2]>,
}

/// The serialised form: `wraps` may be left out (then angles wrap, as
/// [`PoseParam::from_name`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseParamRepr {
    name: String,
    kind: ParamKind,
    #[serde(default, deserialize_with = "present_bool")]
    wraps: Option<bool>,
    #[serde(default)]
    limits: Option<[f64; 2]>,
}

/// A `wraps: true` written as a plain bool (as [`PoseParam`] serialises it).
fn present_bool<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<bool>, D::Error> {
    bool::deserialize(d).map(Some)
}

impl From<PoseParamRepr> for PoseParam {
    fn from(r: PoseParamRepr) -> PoseParam {
        PoseParam {
            wraps: r.wraps.unwrap_or(r.kind != ParamKind::Linear),
            name: r.name,
            kind: r.kind,
            limits: r.limits,
        }
    }
}

/// Inference tolerance: an angle column wraps when its samples span at least a full turn
/// less twice this (5 degrees): they come within 5 degrees of both ends of the turn.
pub const WRAP_TOLERANCE_DEG: f64 = 5.0;

impl PoseParam {
    /// A parameter named `name`, its kind taken from the suffix (`_deg`, `_rad`, else
    /// linear); angles wrap, no limits are known (use [`PoseParam::infer`] when samples are).
    pub fn from_name(name: &str) -> PoseParam {
        let kind = if name.ends_with("_deg") {
            ParamKind::Degrees
        } else if name.ends_with("_rad") {
            ParamKind::Radians
        } else {
            ParamKind::Linear
        };
        PoseParam {
            name: name.to_string(),
            kind,
            wraps: kind != ParamKind::Linear,
            limits: None,
        }
    }

    /// The parameter named `name` as its samples show it: an angle wraps only if its samples
    /// come within [`WRAP_TOLERANCE_DEG`] (or the radian equivalent) of both ends of a turn
    /// (their range spans at least a turn less twice the tolerance); every other column is
    /// limited to the samples' range (`None` limits without samples).
    pub fn infer(name: &str, samples: impl IntoIterator<Item = f64>) -> PoseParam {
        let mut p = PoseParam::from_name(name);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in samples {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if lo > hi {
            return p;
        }
        let wraps = match p.turn() {
            Some(turn) => {
                let tol = turn * WRAP_TOLERANCE_DEG / 360.0;
                hi - lo >= turn - 2.0 * tol
            }
            None => false,
        };
        p.wraps = wraps;
        p.limits = if wraps { None } else { Some([lo, hi]) };
        p
    }

    /// One full turn in the column's unit (`None` for linear columns).
    pub fn turn(&self) -> Option<f64> {
        match self.kind {
            ParamKind::Degrees => Some(360.0),
            ParamKind::Radians => Some(std::f64::consts::TAU),
            ParamKind::Linear => None,
        }
    }

    /// `v` in range for this column: wrapped into `[-half turn, +half turn)` when the column
    /// wraps ([`wrap`]), clamped to the limits otherwise (unchanged without limits).
    #[inline]
    pub fn normalize(&self, v: f64) -> f64 {
        if self.wraps {
            wrap(self.kind, v)
        } else if let Some([lo, hi]) = self.limits {
            v.clamp(lo, hi)
        } else {
            v
        }
    }

    /// The value a fraction `t` (0..=1) of the way from `a` to `b`: along [`PoseParam::delta`]
    /// (the short way round for a wrapping column, wrapped back into range; straight within
    /// the limits otherwise, so never through a limit).
    #[inline]
    pub fn interpolate(&self, a: f64, b: f64, t: f64) -> f64 {
        let v = a + t * self.delta(a, b);
        if self.wraps { wrap(self.kind, v) } else { v }
    }

    /// Whether the parameter is an angle.
    pub fn is_angle(&self) -> bool {
        self.kind != ParamKind::Linear
    }

    /// Signed difference `b - a`: for a wrapping column the shortest way round, in the
    /// column's unit, in `[-half turn, +half turn)`; for any other column `b - a` (a limited
    /// joint moves straight, never through its limit).
    #[inline]
    pub fn delta(&self, a: f64, b: f64) -> f64 {
        if !self.wraps {
            return b - a;
        }
        circular_delta(self.kind, a, b)
    }

    /// [`wrapped_delta`] under this column's wrap flag: values already in range (see
    /// [`PoseParam::normalize`]), one compare instead of `rem_euclid`.
    #[inline]
    pub fn wrapped_delta(&self, a: f64, b: f64) -> f64 {
        if self.wraps {
            wrapped_delta(self.kind, a, b)
        } else {
            b - a
        }
    }

    /// The value in radians for angles (unchanged for linear parameters).
    #[inline]
    pub fn to_radians(&self, v: f64) -> f64 {
        match self.kind {
            ParamKind::Degrees => v.to_radians(),
            _ => v,
        }
    }
}

/// Signed difference `b - a` the shortest way round a turn of `kind` (plain `b - a` for
/// linear), in `[-half turn, +half turn)`, whatever the column's wrap flag.
#[inline]
pub fn circular_delta(kind: ParamKind, a: f64, b: f64) -> f64 {
    let turn = match kind {
        ParamKind::Degrees => 360.0,
        ParamKind::Radians => std::f64::consts::TAU,
        ParamKind::Linear => return b - a,
    };
    let d = (b - a).rem_euclid(turn);
    if d >= turn / 2.0 { d - turn } else { d }
}

/// Pose distance: the sum over angle parameters of the absolute difference in **radians**
/// (thesis "theta-G"; the shortest way round for wrapping columns, [`PoseParam::delta`]),
/// plus the Euclidean norm of the linear
/// parameters' differences.
pub fn pose_distance(params: &[PoseParam], a: &[f64], b: &[f64]) -> f64 {
    let mut angular = 0.0;
    let mut linear_sq = 0.0;
    for (p, (&x, &y)) in params.iter().zip(a.iter().zip(b)) {
        let d = p.delta(x, y);
        match p.kind {
            ParamKind::Degrees => angular += d.abs().to_radians(),
            ParamKind::Radians => angular += d.abs(),
            ParamKind::Linear => linear_sq += d * d,
        }
    }
    angular + linear_sq.sqrt()
}

/// `v` wrapped into `[-half turn, +half turn)` for angles (unchanged for linear parameters).
///
/// Values already in range are returned as they are (bit for bit).
#[inline]
pub fn wrap(kind: ParamKind, v: f64) -> f64 {
    let turn = match kind {
        ParamKind::Degrees => 360.0,
        ParamKind::Radians => std::f64::consts::TAU,
        ParamKind::Linear => return v,
    };
    if v >= -turn / 2.0 && v < turn / 2.0 {
        v
    } else {
        let w = (v + turn / 2.0).rem_euclid(turn) - turn / 2.0;
        if w >= turn / 2.0 { w - turn } else { w }
    }
}

/// Shortest signed difference `b - a` for values already wrapped to [-half turn, half turn)
/// (one compare instead of `rem_euclid`: the playback hot path). Equals
/// [`PoseParam::delta`] on wrapped values, up to rounding.
#[inline]
pub fn wrapped_delta(kind: ParamKind, a: f64, b: f64) -> f64 {
    let half = match kind {
        ParamKind::Degrees => 180.0,
        ParamKind::Radians => std::f64::consts::PI,
        ParamKind::Linear => return b - a,
    };
    let d = b - a;
    if d >= half {
        d - 2.0 * half
    } else if d < -half {
        d + 2.0 * half
    } else {
        d
    }
}

/// [`pose_distance`] for wrapped values (see [`wrap`]; equal up to rounding).
#[inline]
pub fn wrapped_distance(params: &[PoseParam], a: &[f64], b: &[f64]) -> f64 {
    let mut angular = 0.0;
    let mut linear_sq = 0.0;
    for (prm, (&x, &y)) in params.iter().zip(a.iter().zip(b)) {
        let d = prm.wrapped_delta(x, y);
        match prm.kind {
            ParamKind::Degrees => angular += d.abs().to_radians(),
            ParamKind::Radians => angular += d.abs(),
            ParamKind::Linear => linear_sq += d * d,
        }
    }
    if linear_sq > 0.0 {
        angular + linear_sq.sqrt()
    } else {
        angular
    }
}

/// The row whose pose (row `u` of the row-major `poses`, `params.len()` values per row; the
/// rows are the images, so `u` is a roadmap node id) is nearest to `pose` by
/// [`pose_distance`], ties by smallest id; `None` for no rows. Brute force: O(n d) for d
/// parameters, under a millisecond for 20,000 nodes of a few parameters. For many queries on
/// one table, the pose index (`knn::pose_index::PoseIndex`) answers the same, faster.
pub fn nearest_pose(params: &[PoseParam], poses: &[f64], pose: &[f64]) -> Option<(u32, f64)> {
    let d = params.len().max(1);
    poses
        .par_chunks(d)
        .enumerate()
        .map(|(u, row)| (u as u32, pose_distance(params, row, pose)))
        .reduce_with(|a, b| {
            if b.1 < a.1 || (b.1 == a.1 && b.0 < a.0) {
                b
            } else {
                a
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap_the_short_way() {
        let p = PoseParam::from_name("yaw_deg");
        assert_eq!(p.kind, ParamKind::Degrees);
        assert_eq!(p.delta(170.0, -170.0), 20.0);
        assert_eq!(p.delta(-170.0, 170.0), -20.0);
        assert_eq!(p.delta(10.0, 370.0), 0.0);
        let r = PoseParam::from_name("q_rad");
        assert!((r.delta(3.0, -3.0) - (std::f64::consts::TAU - 6.0)).abs() < 1e-12);
        assert_eq!(PoseParam::from_name("x").delta(1.0, 4.0), 3.0);
    }

    #[test]
    fn distance_sums_angles_in_radians_and_takes_norm_of_linear() {
        let ps = [
            PoseParam::from_name("a_deg"),
            PoseParam::from_name("b_deg"),
            PoseParam::from_name("x"),
            PoseParam::from_name("y"),
        ];
        let d = pose_distance(&ps, &[350.0, 0.0, 0.0, 0.0], &[10.0, 90.0, 3.0, 4.0]);
        assert!((d - (20f64.to_radians() + 90f64.to_radians() + 5.0)).abs() < 1e-12);
    }

    #[test]
    fn nearest_pose_wraps_angles() {
        let params = [PoseParam::from_name("a_deg")];
        let poses = [10.0, 180.0, 355.0];
        assert_eq!(nearest_pose(&params, &poses, &[-2.0]).unwrap().0, 2);
        assert_eq!(nearest_pose(&params, &poses, &[100.0]).unwrap().0, 1);
    }
}
