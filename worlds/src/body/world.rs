//! The body-schema agent's parameters (`body.ron`): a red elliptical body seen from above,
//! one planar 3-joint arm ending in a rigid U-shaped hand, the age that scales it, the
//! palette and the named obstacle scenes; forward kinematics and the exact geometry the
//! renderer and the truth share (thesis ch. 5, "Image Manifolds" and "Growing Body").

use serde::{Deserialize, Serialize};

use crate::robots::geom2::{P2, Shape2};

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

/// Joint limits of the thesis's agent, degrees: shoulder, elbow, wrist.
pub const JOINT_LIMITS: [(f64, f64); 3] = [(-30.0, 130.0), (0.0, 170.0), (-30.0, 60.0)];

/// `poses.csv` column names, in order.
pub const JOINT_NAMES: [&str; 3] = ["shoulder_deg", "elbow_deg", "wrist_deg"];

/// Growth from one age to the next (thesis ch. 5 "Growing Body"): arm width, arm length,
/// body size.
pub const GROWTH: (f64, f64, f64) = (1.1, 1.2, 1.15);

/// The colours of a rendering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Palette {
    /// The thesis's look: beige floor, red body, white marks, orange / blue / green arm.
    Standard,
    /// A second look for testing what is learned from images: grey-blue floor, purple body,
    /// yellow marks, pink / teal / white arm.
    Alternate,
}

/// Colours of one palette.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Colors {
    /// Floor base colour (tiles vary around it).
    pub floor: [f64; 3],
    /// The body.
    pub body: Rgb,
    /// The mouth and nose marks.
    pub marks: Rgb,
    /// Upper arm, forearm, hand.
    pub links: [Rgb; 3],
    /// Obstacles.
    pub obstacle: Rgb,
}

impl Palette {
    /// The palette's colours.
    pub fn colors(self) -> Colors {
        match self {
            Palette::Standard => Colors {
                floor: [196.0, 191.0, 181.0],
                body: (200, 48, 48),
                marks: (246, 246, 240),
                links: [(236, 160, 52), (64, 124, 214), (52, 160, 84)],
                obstacle: (60, 64, 80),
            },
            Palette::Alternate => Colors {
                floor: [140.0, 152.0, 170.0],
                body: (118, 64, 160),
                marks: (250, 226, 110),
                links: [(232, 92, 150), (80, 200, 188), (245, 245, 245)],
                obstacle: (34, 34, 30),
            },
        }
    }
}

/// An obstacle scene: boxes in the workspace (seen only in the `arm` view).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Name (`window`, `box`).
    pub name: String,
    /// What it is.
    pub description: String,
    /// The obstacles.
    pub obstacles: Vec<Shape2>,
}

/// Every generator parameter of a body-schema set (`body.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyWorld {
    /// Image side, pixels.
    pub size: u32,
    /// Images per view.
    pub count: usize,
    /// Seed of the joint samples (the same for every age).
    pub seed: u64,
    /// Age 1, 2 or 3.
    pub age: u32,
    /// Half the side of the square workspace the camera sees (workspace units).
    pub half_extent: f64,
    /// Sub-samples per pixel side for anti-aliasing.
    pub supersample: u32,
    /// Body ellipse centre.
    pub body_center: P2,
    /// Body ellipse semi-axes (x, y), this age.
    pub body_axes: P2,
    /// The shoulder joint (right of the body), this age.
    pub shoulder: P2,
    /// Upper arm and forearm lengths, this age.
    pub lengths: [f64; 2],
    /// Upper arm and forearm capsule radii, this age.
    pub radii: [f64; 2],
    /// Wrist to palm centre, this age.
    pub palm_offset: f64,
    /// Half the palm's length (across the hand), this age.
    pub palm_half: f64,
    /// Finger length (from the palm forward), this age.
    pub finger_length: f64,
    /// Palm and finger capsule radius, this age.
    pub finger_radius: f64,
    /// Nose mark: a disc (centre, radius).
    pub nose: (P2, f64),
    /// Mouth mark: a box.
    pub mouth: Shape2,
    /// Palette.
    pub palette: Palette,
    /// Standard deviation of the Gaussian noise added to every image channel (0 = none).
    pub noise: f64,
    /// Obstacle scenes.
    pub scenes: Vec<Scene>,
}

/// The arm's parts at one pose: capsules in workspace units, with the part index (0 upper
/// arm, 1 forearm, 2 hand).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmShapes {
    /// Upper arm, forearm, palm, finger, finger.
    pub parts: Vec<(Shape2, usize)>,
    /// The wrist joint.
    pub wrist: P2,
    /// The hand's centre (middle of the U).
    pub hand: P2,
}

impl BodyWorld {
    /// The agent at `age` (1, 2 or 3), rendered `size` pixels square.
    pub fn new(
        age: u32,
        size: u32,
        count: usize,
        seed: u64,
        palette: Palette,
        noise: f64,
    ) -> BodyWorld {
        let steps = age.saturating_sub(1) as i32;
        let (gw, gl, gb) = (
            GROWTH.0.powi(steps),
            GROWTH.1.powi(steps),
            GROWTH.2.powi(steps),
        );
        let body_center = [-0.42, -0.30];
        let body_axes = [0.26 * gb, 0.17 * gb];
        let radii = [0.032 * gw, 0.028 * gw];
        let shoulder = [
            body_center[0] + body_axes[0] + radii[0] + 0.035,
            body_center[1],
        ];
        let (cx, cy) = (body_center[0], body_center[1]);
        let (rx, ry) = (body_axes[0], body_axes[1]);
        BodyWorld {
            size,
            count,
            seed,
            age,
            half_extent: 1.0,
            supersample: 4,
            body_center,
            body_axes,
            shoulder,
            lengths: [0.30 * gl, 0.26 * gl],
            radii,
            palm_offset: 0.02 * gl,
            palm_half: 0.045 * gw,
            finger_length: 0.07 * gl,
            finger_radius: 0.014 * gw,
            nose: ([cx + 0.05 * rx, cy + 0.70 * ry], 0.022 * gb),
            mouth: Shape2::Box {
                center: [cx + 0.5 * rx, cy + 0.52 * ry],
                half: [0.05 * gb, 0.011 * gb],
                angle_deg: -30.0,
            },
            palette,
            noise,
            scenes: standard_scenes(),
        }
    }

    /// Checks a (possibly hand-edited) world; says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(16..=1024).contains(&self.size) {
            return Err(format!("size {} must be 16..=1024", self.size));
        }
        if !(1..=3).contains(&self.age) {
            return Err(format!("age {} must be 1, 2 or 3", self.age));
        }
        if !(1..=16).contains(&self.supersample) {
            return Err(format!("supersample {} must be 1..=16", self.supersample));
        }
        let pos = [
            self.half_extent,
            self.body_axes[0],
            self.body_axes[1],
            self.lengths[0],
            self.lengths[1],
            self.radii[0],
            self.radii[1],
            self.palm_half,
            self.finger_length,
            self.finger_radius,
        ];
        if pos.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err("every length, radius and axis must be finite and > 0".into());
        }
        if !(self.noise.is_finite() && (0.0..=64.0).contains(&self.noise)) {
            return Err(format!("noise {} must be 0..=64", self.noise));
        }
        Ok(())
    }

    /// The hand's width across the U (palm plus the fingers' thickness): the unit of reach
    /// accuracy.
    pub fn hand_width(&self) -> f64 {
        2.0 * (self.palm_half + self.finger_radius)
    }

    /// Forward kinematics: the arm's capsules at pose `q` (shoulder, elbow, wrist degrees;
    /// each angle relative to the previous link, 0 = +x for the shoulder, counter-clockwise).
    pub fn arm(&self, q: &[f64]) -> ArmShapes {
        let mut angle = 0.0f64;
        let mut p = self.shoulder;
        let mut parts = Vec::with_capacity(5);
        for (k, (&len, &r)) in self.lengths.iter().zip(&self.radii).enumerate() {
            angle += q[k].to_radians();
            let b = [p[0] + len * angle.cos(), p[1] + len * angle.sin()];
            parts.push((Shape2::Capsule { a: p, b, radius: r }, k));
            p = b;
        }
        let wrist = p;
        angle += q[2].to_radians();
        let d = [angle.cos(), angle.sin()];
        let n = [-d[1], d[0]];
        let c = [
            wrist[0] + self.palm_offset * d[0],
            wrist[1] + self.palm_offset * d[1],
        ];
        let e1 = [c[0] + self.palm_half * n[0], c[1] + self.palm_half * n[1]];
        let e2 = [c[0] - self.palm_half * n[0], c[1] - self.palm_half * n[1]];
        let fl = self.finger_length;
        let r = self.finger_radius;
        // The forearm reaches into the palm so the hand is attached.
        parts.push((
            Shape2::Capsule {
                a: e1,
                b: e2,
                radius: r,
            },
            2,
        ));
        for e in [e1, e2] {
            let tip = [e[0] + fl * d[0], e[1] + fl * d[1]];
            parts.push((
                Shape2::Capsule {
                    a: e,
                    b: tip,
                    radius: r,
                },
                2,
            ));
        }
        let hand = [c[0] + 0.5 * fl * d[0], c[1] + 0.5 * fl * d[1]];
        ArmShapes { parts, wrist, hand }
    }

    /// Whether point `p` lies in the body ellipse (boundary included).
    pub fn in_body(&self, p: P2) -> bool {
        let x = (p[0] - self.body_center[0]) / self.body_axes[0];
        let y = (p[1] - self.body_center[1]) / self.body_axes[1];
        x * x + y * y <= 1.0
    }

    /// Distance from `p` to the body ellipse (0 inside).
    pub fn body_distance(&self, p: P2) -> f64 {
        if self.in_body(p) {
            return 0.0;
        }
        let (a, b) = (self.body_axes[0], self.body_axes[1]);
        let (x, y) = (
            (p[0] - self.body_center[0]).abs(),
            (p[1] - self.body_center[1]).abs(),
        );
        if a >= b {
            point_ellipse_distance(a, b, x, y)
        } else {
            point_ellipse_distance(b, a, y, x)
        }
    }

    /// Distance from the segment `a`-`b` to the body (0 when it enters the body): the
    /// distance to a convex set is convex along a segment, so a golden-section search finds
    /// its minimum.
    pub fn segment_body_distance(&self, a: P2, b: P2) -> f64 {
        let at = |t: f64| self.body_distance([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut f1, mut f2) = (at(x1), at(x2));
        for _ in 0..80 {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - g * (hi - lo);
                f1 = at(x1);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + g * (hi - lo);
                f2 = at(x2);
            }
        }
        at(0.0).min(at(1.0)).min(f1).min(f2)
    }

    /// Whether a capsule touches the body.
    pub fn capsule_touches_body(&self, s: &Shape2) -> bool {
        match *s {
            Shape2::Capsule { a, b, radius } => {
                // The body lies inside the circle of its larger semi-axis around its centre:
                // a segment farther from the centre than that plus the radius cannot touch
                // it (an exact shortcut past the distance search).
                let r = self.body_axes[0].max(self.body_axes[1]);
                let c = self.body_center;
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len2 = dx * dx + dy * dy;
                let t = if len2 > 0.0 {
                    (((c[0] - a[0]) * dx + (c[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (a[0] + t * dx - c[0]).hypot(a[1] + t * dy - c[1]);
                if d > r + radius {
                    return false;
                }
                self.segment_body_distance(a, b) <= radius
            }
            Shape2::Box { .. } => false,
        }
    }
}

/// Distance from `(y0, y1)` (first quadrant) to the ellipse `x0^2/e0^2 + x1^2/e1^2 = 1` with
/// `e0 >= e1 > 0`: D. Eberly's robust bisection ("Distance from a Point to an Ellipse").
fn point_ellipse_distance(e0: f64, e1: f64, y0: f64, y1: f64) -> f64 {
    if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (y0 / e0, y1 / e1);
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return 0.0;
            }
            let r0 = (e0 / e1) * (e0 / e1);
            let n0 = r0 * z0;
            let (mut s0, mut s1) = (z1 - 1.0, if g < 0.0 { 0.0 } else { n0.hypot(z1) - 1.0 });
            let mut s = 0.0;
            for _ in 0..200 {
                s = (s0 + s1) / 2.0;
                if s == s0 || s == s1 {
                    break;
                }
                let (a, b) = (n0 / (s + r0), z1 / (s + 1.0));
                let gg = a * a + b * b - 1.0;
                if gg > 0.0 {
                    s0 = s;
                } else if gg < 0.0 {
                    s1 = s;
                } else {
                    break;
                }
            }
            let x0 = r0 * y0 / (s + r0);
            let x1 = y1 / (s + 1.0);
            (x0 - y0).hypot(x1 - y1)
        } else {
            (y1 - e1).abs()
        }
    } else {
        let (numer0, denom0) = (e0 * y0, e0 * e0 - e1 * e1);
        if numer0 < denom0 {
            let xde0 = numer0 / denom0;
            let x0 = e0 * xde0;
            let x1 = e1 * (1.0 - xde0 * xde0).max(0.0).sqrt();
            (x0 - y0).hypot(x1)
        } else {
            (y0 - e0).abs()
        }
    }
}

/// The two scenes of the thesis's reaching figure: a bar with a window, an object in a box.
fn standard_scenes() -> Vec<Scene> {
    let bx = |cx: f64, cy: f64, hx: f64, hy: f64| Shape2::Box {
        center: [cx, cy],
        half: [hx, hy],
        angle_deg: 0.0,
    };
    // Window: a bar across y = 0.30 with a gap 0.22 wide at x in [0.00, 0.22].
    let (y, t) = (0.30, 0.035);
    let (g0, g1) = (0.0, 0.22);
    vec![
        Scene {
            name: "window".into(),
            description: "a bar across the workspace above the agent with a window 0.22 wide"
                .into(),
            obstacles: vec![
                bx((-1.0 + g0) / 2.0 - 0.05, y, (g0 + 1.0) / 2.0 + 0.05, t),
                bx((g1 + 1.0) / 2.0 + 0.05, y, (1.0 - g1) / 2.0 + 0.05, t),
            ],
        },
        Scene {
            name: "box".into(),
            description: "a box open towards the agent, right of it, with room for the hand inside"
                .into(),
            obstacles: vec![
                // top and bottom walls, far wall; open on the left (towards the shoulder)
                bx(0.40, 0.16, 0.18, 0.025),
                bx(0.40, -0.24, 0.18, 0.025),
                bx(0.575, -0.04, 0.025, 0.225),
            ],
        },
    ]
}
