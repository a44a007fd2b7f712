//! The per-avatar state of eye-head coordination and its frame step.

use super::config::{EyeHeadConfig, OutOfReach, SETTLE_HOLD_S};

/// Critically damped response: `-ln(0.05)`-ish factor so that a step is 95 % covered in the
/// settle time (the solution `(1 + w t) e^(-w t) = 0.05` at `w t = 4.744`).
const SETTLE_WT: f64 = 4.743_864_6;

/// `x` limited to `[lo, hi]`, compressed smoothly within `soft` of each end: the identity
/// in `[lo + soft, hi - soft]`, beyond it `soft * tanh(excess / soft)` (continuous with a
/// continuous slope, monotone, and never passing the limit). `soft` larger than half the
/// range is taken as half the range; `soft = 0` is a hard clamp. A NaN `x` gives `lo`.
pub fn soft_clamp(x: f64, lo: f64, hi: f64, soft: f64) -> f64 {
    if x.is_nan() {
        return lo;
    }
    let soft = soft.max(0.0).min((hi - lo) / 2.0);
    if soft <= 0.0 {
        return x.clamp(lo, hi);
    }
    let (a, b) = (lo + soft, hi - soft);
    if x > b {
        b + soft * ((x - b) / soft).tanh()
    } else if x < a {
        a - soft * ((a - x) / soft).tanh()
    } else {
        x
    }
}

/// One eye's rotation in its orbit, degrees: yaw positive to the avatar's left, pitch up.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EyeAngles {
    /// Left-right.
    pub yaw: f64,
    /// Up-down.
    pub pitch: f64,
}

/// One frame's split of the gaze.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EyeHeadPose {
    /// The gaze the eyes, head and body make together, `[yaw, pitch]` degrees (the input
    /// unless a limit held it back).
    pub gaze: [f64; 2],
    /// The head's rotation relative to the body, `[yaw, pitch]` degrees (the whole chain;
    /// [`EyeHeadConfig::chain_angles`] shares it over the bones).
    pub head: [f64; 2],
    /// The body's turn (yaw degrees) under [`OutOfReach::TurnBody`]; 0 otherwise.
    pub body_yaw: f64,
    /// The left and right eye in the head.
    pub eyes: [EyeAngles; 2],
    /// The upper lids' pitch (degrees, following each eye's pitch).
    pub lids: [f64; 2],
    /// Whether a limit kept the gaze from where it was asked to go (beyond reach, or an
    /// eye at its limit while the head catches up).
    pub clamped: bool,
}

/// Critically damped follower on one axis (exact solution, stable for any time step).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Follower {
    x: f64,
    v: f64,
}

impl Follower {
    fn step(&mut self, goal: f64, w: f64, dt: f64) {
        let e = self.x - goal;
        let c = self.v + w * e;
        let k = (-w * dt).exp();
        self.x = goal + (e + c * dt) * k;
        self.v = (self.v - w * c * dt) * k;
    }
}

/// One avatar's eye-head state (about 150 bytes, no allocation): step it every frame with
/// the gaze from the idle motion or a look-at.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EyeHead {
    head: [Follower; 2],
    body: Follower,
    head_goal: [f64; 2],
    /// Where the gaze (relative to the body's goal) and the head's goal were when the gaze
    /// last settled: a shift's head share is measured from there.
    anchor_gaze: [f64; 2],
    anchor_head: [f64; 2],
    last_gaze: Option<[f64; 2]>,
    held: [f64; 2],
    still_s: f64,
}

impl EyeHead {
    /// At rest: eyes, head and body straight ahead.
    pub fn new() -> EyeHead {
        EyeHead::default()
    }

    /// Starts with the head already carrying its share of `gaze` (no catch-up at spawn).
    pub fn settled(cfg: &EyeHeadConfig, gaze: [f64; 2]) -> EyeHead {
        let mut s = EyeHead::new();
        let target = s.target(cfg, gaze);
        let goal = s.goal_for(cfg, target.0, target.1);
        s.head = [
            Follower { x: goal[0], v: 0.0 },
            Follower { x: goal[1], v: 0.0 },
        ];
        s.body = Follower {
            x: target.1,
            v: 0.0,
        };
        s.head_goal = goal;
        s.anchor_gaze = [target.0[0] - target.1, target.0[1]];
        s.anchor_head = goal;
        s.last_gaze = Some(target.0);
        s.held = target.0;
        s.still_s = SETTLE_HOLD_S;
        s
    }

    /// The gaze to follow (reach applied) and the body's yaw goal.
    fn target(&mut self, cfg: &EyeHeadConfig, gaze: [f64; 2]) -> ([f64; 2], f64) {
        let gaze = if gaze.iter().all(|g| g.is_finite()) {
            gaze
        } else {
            self.last_gaze.unwrap_or([0.0; 2])
        };
        let (lo, hi) = cfg.reach();
        let clamp = |g: [f64; 2]| [g[0].clamp(lo[0], hi[0]), g[1].clamp(lo[1], hi[1])];
        match cfg.out_of_reach {
            OutOfReach::Clamp => (clamp(gaze), 0.0),
            OutOfReach::Drop => {
                if cfg.within_reach(gaze) {
                    self.held = gaze;
                }
                (self.held, 0.0)
            }
            OutOfReach::TurnBody => {
                // The body takes what the eyes and head cannot make outside their soft
                // zones, so the gaze is reached exactly.
                let m = 2.0 * cfg.soft_zone_deg;
                let yaw = gaze[0].clamp(lo[0] + m, hi[0] - m);
                ([gaze[0], gaze[1].clamp(lo[1], hi[1])], gaze[0] - yaw)
            }
        }
    }

    /// The head's goal for `gaze` (relative to the body's goal `body`): the propensity's share
    /// of the shift since the gaze last settled, added to the head's goal then, pulled along
    /// so the eyes rest within comfort, within the head's limits.
    fn goal_for(&self, cfg: &EyeHeadConfig, gaze: [f64; 2], body: f64) -> [f64; 2] {
        let rel = [gaze[0] - body, gaze[1]];
        let lim = [
            (-cfg.head.right_deg, cfg.head.left_deg),
            (-cfg.head.down_deg, cfg.head.up_deg),
        ];
        let mut goal = [0.0; 2];
        for (a, p) in [cfg.yaw, cfg.pitch].into_iter().enumerate() {
            let o = rel[a] - self.anchor_gaze[a];
            let share = p.slope * (o.abs() - p.eye_only_deg).max(0.0);
            let g = self.anchor_head[a] + share.copysign(o);
            let comfort = cfg.eye_comfort_deg;
            goal[a] = g
                .clamp(rel[a] - comfort, rel[a] + comfort)
                .clamp(lim[a].0, lim[a].1);
        }
        goal
    }

    /// Advances by `dt` seconds towards looking along `gaze` (`[yaw, pitch]` degrees relative
    /// to the body; non-finite values hold the last gaze). `distance_m` is how far the target
    /// is (vergence), `None` for far away.
    pub fn step(
        &mut self,
        cfg: &EyeHeadConfig,
        gaze: [f64; 2],
        distance_m: Option<f64>,
        dt: f64,
    ) -> EyeHeadPose {
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let (target, body_goal) = self.target(cfg, gaze);
        // Settled: the next shift's share is measured from where the head is going now.
        let speed = match self.last_gaze {
            Some(l) if dt > 0.0 => (target[0] - l[0]).hypot(target[1] - l[1]) / dt,
            Some(_) => 0.0,
            None => f64::INFINITY,
        };
        if speed < cfg.settle_speed_deg_s {
            self.still_s += dt;
        } else {
            self.still_s = 0.0;
        }
        self.last_gaze = Some(target);
        self.head_goal = self.goal_for(cfg, target, body_goal);
        if self.still_s >= SETTLE_HOLD_S {
            self.anchor_gaze = [target[0] - body_goal, target[1]];
            self.anchor_head = self.head_goal;
        }
        let w = SETTLE_WT / cfg.head_settle_s;
        self.body.step(body_goal, w / 2.0, dt);
        for a in 0..2 {
            self.head[a].step(self.head_goal[a], w, dt);
        }
        self.pose(cfg, target, distance_m, gaze)
    }

    fn pose(
        &self,
        cfg: &EyeHeadConfig,
        target: [f64; 2],
        distance_m: Option<f64>,
        asked: [f64; 2],
    ) -> EyeHeadPose {
        let soft = cfg.soft_zone_deg;
        let head = [
            soft_clamp(self.head[0].x, -cfg.head.right_deg, cfg.head.left_deg, soft),
            soft_clamp(self.head[1].x, -cfg.head.down_deg, cfg.head.up_deg, soft),
        ];
        let body_yaw = self.body.x;
        // Vestibulo-ocular reflex: the eyes hold what the head and body do not.
        let cyc = [target[0] - body_yaw - head[0], target[1] - head[1]];
        let verg = match distance_m {
            Some(d) if d.is_finite() && d > 0.0 => (cfg.interocular_m / 2.0).atan2(d).to_degrees(),
            _ => 0.0,
        };
        let e = &cfg.eyes;
        // Left eye: positive yaw is outwards; right eye: positive yaw is inwards.
        let yaw_l = soft_clamp(cyc[0] - verg, -e.inner_deg, e.outer_deg, soft);
        let yaw_r = soft_clamp(cyc[0] + verg, -e.outer_deg, e.inner_deg, soft);
        let pitch = soft_clamp(cyc[1], -e.down_deg, e.up_deg, soft);
        let eyes = [
            EyeAngles { yaw: yaw_l, pitch },
            EyeAngles { yaw: yaw_r, pitch },
        ];
        let lid = if pitch < 0.0 {
            pitch * cfg.lid_down
        } else {
            pitch * cfg.lid_up
        };
        let gaze = [body_yaw + head[0] + (yaw_l + yaw_r) / 2.0, head[1] + pitch];
        let asked_ok = asked.iter().all(|g| g.is_finite());
        let off = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs().max((a[1] - b[1]).abs());
        let clamped = off(gaze, target) > 0.01 || (asked_ok && off(target, asked) > 1e-9);
        EyeHeadPose {
            gaze,
            head,
            body_yaw,
            eyes,
            lids: [lid, lid],
            clamped,
        }
    }

    /// Where the head is going (relative to the body), `[yaw, pitch]` degrees.
    pub fn head_goal(&self) -> [f64; 2] {
        self.head_goal
    }
}
