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

/// One pose parameter: a `poses.csv` column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseParam {
    /// The column name, e.g. `yaw_deg`.
    pub name: String,
    /// Its kind, from the suffix.
    pub kind: ParamKind,
}

impl PoseParam {
    /// A parameter named `name`, its kind taken from the suffix (`_deg`, `_rad`, else linear).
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
        }
    }

    /// Whether the parameter is an angle.
    pub fn is_angle(&self) -> bool {
        self.kind != ParamKind::Linear
    }

    /// Signed difference `b - a`: for angles the shortest way round, in the column's unit,
    /// in `[-half turn, +half turn)`.
    #[inline]
    pub fn delta(&self, a: f64, b: f64) -> f64 {
        let turn = match self.kind {
            ParamKind::Degrees => 360.0,
            ParamKind::Radians => std::f64::consts::TAU,
            ParamKind::Linear => return b - a,
        };
        let d = (b - a).rem_euclid(turn);
        if d >= turn / 2.0 { d - turn } else { d }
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

/// Pose distance: the sum over angle parameters of the absolute shortest circular
/// difference in **radians** (thesis "theta-G"), plus the Euclidean norm of the linear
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
        let d = wrapped_delta(prm.kind, x, y);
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
/// parameters, under a millisecond for 20,000 nodes of a few parameters, which is why no
/// k-d tree is built (the circular angle metric would need a custom one).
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
