//! Exact planar geometry of the top-view worlds: capsules (links, the disc robot), rotated
//! boxes and discs (obstacles), their signed distance functions and exact distance tests.

use serde::{Deserialize, Serialize};

/// A 2-D point or vector.
pub type P2 = [f64; 2];

#[inline]
fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
fn norm(a: P2) -> f64 {
    dot(a, a).sqrt()
}

/// Distance from point `p` to the segment `a`-`b`.
#[inline]
pub fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + t * ab[0], a[1] + t * ab[1]]))
}

/// A planar shape. Links are capsules (a segment thickened by `radius`); a disc is a capsule
/// whose ends coincide.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape2 {
    /// All points within `radius` of the segment `a`-`b`.
    Capsule {
        /// Segment start.
        a: P2,
        /// Segment end.
        b: P2,
        /// Thickness (half-width), > 0.
        radius: f64,
    },
    /// A rectangle centred at `center` with half-sizes `half`, rotated by `angle_deg`
    /// counter-clockwise.
    Box {
        /// Centre.
        center: P2,
        /// Half-width and half-height (before rotation).
        half: P2,
        /// Rotation, degrees, counter-clockwise.
        angle_deg: f64,
    },
}

impl Shape2 {
    /// A disc of `radius` at `center` (a capsule of zero length).
    pub fn disc(center: P2, radius: f64) -> Shape2 {
        Shape2::Capsule {
            a: center,
            b: center,
            radius,
        }
    }

    /// Point `p` in the box's own frame (box axis-aligned, centred at the origin).
    #[inline]
    fn to_box_frame(center: P2, angle_deg: f64, p: P2) -> P2 {
        let (s, c) = angle_deg.to_radians().sin_cos();
        let d = sub(p, center);
        [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
    }

    /// Signed distance from `p` to the shape's boundary: negative inside, zero on it.
    /// It is exact, hence 1-Lipschitz.
    #[inline]
    pub fn sdf(&self, p: P2) -> f64 {
        match *self {
            Shape2::Capsule { a, b, radius } => point_segment_distance(p, a, b) - radius,
            Shape2::Box {
                center,
                half,
                angle_deg,
            } => {
                let q = Self::to_box_frame(center, angle_deg, p);
                let dx = q[0].abs() - half[0];
                let dy = q[1].abs() - half[1];
                let outside = norm([dx.max(0.0), dy.max(0.0)]);
                outside + dx.max(dy).min(0.0)
            }
        }
    }

    /// Axis-aligned bounding box `[min_x, min_y, max_x, max_y]`.
    pub fn bounds(&self) -> [f64; 4] {
        match *self {
            Shape2::Capsule { a, b, radius } => [
                a[0].min(b[0]) - radius,
                a[1].min(b[1]) - radius,
                a[0].max(b[0]) + radius,
                a[1].max(b[1]) + radius,
            ],
            Shape2::Box { .. } => {
                let c = self.box_corners();
                let mut bb = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
                for p in c {
                    bb = [
                        bb[0].min(p[0]),
                        bb[1].min(p[1]),
                        bb[2].max(p[0]),
                        bb[3].max(p[1]),
                    ];
                }
                bb
            }
        }
    }

    /// The four corners of a box (counter-clockwise); for a capsule, its two ends twice.
    pub fn box_corners(&self) -> [P2; 4] {
        match *self {
            Shape2::Capsule { a, b, .. } => [a, b, b, a],
            Shape2::Box {
                center,
                half,
                angle_deg,
            } => {
                let (s, c) = angle_deg.to_radians().sin_cos();
                let local = [
                    [-half[0], -half[1]],
                    [half[0], -half[1]],
                    [half[0], half[1]],
                    [-half[0], half[1]],
                ];
                local.map(|l| {
                    [
                        center[0] + c * l[0] - s * l[1],
                        center[1] + s * l[0] + c * l[1],
                    ]
                })
            }
        }
    }

    /// The same shape under `p -> (offset + scale * p.x, offset' - scale * p.y)`-style maps:
    /// `map` is applied to the points, `scale` (> 0) to lengths; `flip_y` mirrors angles.
    pub fn transformed(&self, map: impl Fn(P2) -> P2, scale: f64, flip_y: bool) -> Shape2 {
        match *self {
            Shape2::Capsule { a, b, radius } => Shape2::Capsule {
                a: map(a),
                b: map(b),
                radius: radius * scale,
            },
            Shape2::Box {
                center,
                half,
                angle_deg,
            } => Shape2::Box {
                center: map(center),
                half: [half[0] * scale, half[1] * scale],
                angle_deg: if flip_y { -angle_deg } else { angle_deg },
            },
        }
    }
}

/// Distance between segment `p0`-`p1` and the (closed, filled) box; 0 when they meet.
fn segment_box_distance(p0: P2, p1: P2, center: P2, half: P2, angle_deg: f64) -> f64 {
    let a = Shape2::to_box_frame(center, angle_deg, p0);
    let b = Shape2::to_box_frame(center, angle_deg, p1);
    // Liang-Barsky clip of the segment against [-hx, hx] x [-hy, hy]: a non-empty clip means
    // they intersect.
    let d = sub(b, a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let mut hit = true;
    for (p, q) in [
        (-d[0], a[0] + half[0]),
        (d[0], half[0] - a[0]),
        (-d[1], a[1] + half[1]),
        (d[1], half[1] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                hit = false;
                break;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                hit = false;
                break;
            }
        }
    }
    if hit {
        return 0.0;
    }
    // Disjoint convex sets: the closest pair involves a vertex of one of them.
    let bx = Shape2::Box {
        center: [0.0, 0.0],
        half,
        angle_deg: 0.0,
    };
    let mut best = bx.sdf(a).min(bx.sdf(b));
    for c in [
        [-half[0], -half[1]],
        [half[0], -half[1]],
        [half[0], half[1]],
        [-half[0], half[1]],
    ] {
        best = best.min(point_segment_distance(c, a, b));
    }
    best.max(0.0)
}

/// Distance between two segments (0 if they cross).
fn segment_segment_distance(a0: P2, a1: P2, b0: P2, b1: P2) -> f64 {
    let cross = |o: P2, p: P2, q: P2| (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]);
    let d1 = cross(b0, b1, a0);
    let d2 = cross(b0, b1, a1);
    let d3 = cross(a0, a1, b0);
    let d4 = cross(a0, a1, b1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return 0.0;
    }
    point_segment_distance(a0, b0, b1)
        .min(point_segment_distance(a1, b0, b1))
        .min(point_segment_distance(b0, a0, a1))
        .min(point_segment_distance(b1, a0, a1))
}

/// Whether two shapes intersect (touching counts), computed exactly from the geometry.
///
/// # Complexity
/// O(1).
pub fn shapes_intersect(s: &Shape2, t: &Shape2) -> bool {
    match (*s, *t) {
        (
            Shape2::Capsule { a, b, radius: r },
            Shape2::Capsule {
                a: c,
                b: d,
                radius: q,
            },
        ) => segment_segment_distance(a, b, c, d) <= r + q,
        (
            Shape2::Capsule { a, b, radius },
            Shape2::Box {
                center,
                half,
                angle_deg,
            },
        )
        | (
            Shape2::Box {
                center,
                half,
                angle_deg,
            },
            Shape2::Capsule { a, b, radius },
        ) => segment_box_distance(a, b, center, half, angle_deg) <= radius,
        (Shape2::Box { .. }, Shape2::Box { .. }) => {
            // Separating axis test over the four edge normals.
            let (pa, pb) = (s.box_corners(), t.box_corners());
            let axes = |c: &[P2; 4]| [sub(c[1], c[0]), sub(c[3], c[0])];
            for ax in axes(&pa).into_iter().chain(axes(&pb)) {
                let proj = |c: &[P2; 4]| {
                    c.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                        let v = dot(*p, ax);
                        (lo.min(v), hi.max(v))
                    })
                };
                let ((a0, a1), (b0, b1)) = (proj(&pa), proj(&pb));
                if a1 < b0 || b1 < a0 {
                    return false;
                }
            }
            true
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_sdf_analytic() {
        let b = Shape2::Box {
            center: [1.0, 1.0],
            half: [0.5, 0.25],
            angle_deg: 90.0,
        };
        // Rotated by 90 deg: extends 0.25 in x and 0.5 in y.
        assert!((b.sdf([1.0, 1.0]) + 0.25).abs() < 1e-12);
        assert!((b.sdf([1.5, 1.0]) - 0.25).abs() < 1e-12);
        assert!((b.sdf([1.0, 2.0]) - 0.5).abs() < 1e-12);
        assert!((b.sdf([2.25, 2.5]) - (1.0f64 + 1.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn capsule_box_touch_and_miss() {
        let bx = Shape2::Box {
            center: [0.0, 0.0],
            half: [1.0, 1.0],
            angle_deg: 0.0,
        };
        let touching = Shape2::Capsule {
            a: [1.5, -3.0],
            b: [1.5, 3.0],
            radius: 0.5,
        };
        let missing = Shape2::Capsule {
            a: [1.5, -3.0],
            b: [1.5, 3.0],
            radius: 0.499,
        };
        let crossing = Shape2::Capsule {
            a: [-3.0, 0.1],
            b: [3.0, -0.1],
            radius: 0.01,
        };
        assert!(shapes_intersect(&touching, &bx));
        assert!(!shapes_intersect(&missing, &bx));
        assert!(shapes_intersect(&crossing, &bx));
        // Rotated 45 deg: a corner at distance sqrt(2) on the x axis.
        let diamond = Shape2::Box {
            center: [0.0, 0.0],
            half: [1.0, 1.0],
            angle_deg: 45.0,
        };
        let s2 = 2f64.sqrt();
        let near = Shape2::Capsule {
            a: [s2 + 0.3, -1.0],
            b: [s2 + 0.3, 1.0],
            radius: 0.31,
        };
        let far = Shape2::Capsule {
            a: [s2 + 0.3, -1.0],
            b: [s2 + 0.3, 1.0],
            radius: 0.29,
        };
        assert!(shapes_intersect(&near, &diamond));
        assert!(!shapes_intersect(&far, &diamond));
    }

    #[test]
    fn intersection_agrees_with_dense_sampling() {
        // Brute-force oracle: sample a fine grid; points inside both shapes imply contact.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut checked = 0;
        for _ in 0..300 {
            let s = Shape2::Capsule {
                a: [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
                b: [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
                radius: rng.random_range(0.02..0.2),
            };
            let t = if rng.random_bool(0.5) {
                Shape2::Box {
                    center: [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
                    half: [rng.random_range(0.05..0.4), rng.random_range(0.05..0.4)],
                    angle_deg: rng.random_range(-180.0..180.0),
                }
            } else {
                Shape2::disc(
                    [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
                    rng.random_range(0.05..0.3),
                )
            };
            // Skip near-tangent cases the grid cannot decide.
            let n = 200;
            let mut min_sum = f64::MAX;
            let mut both = false;
            for i in 0..n {
                for j in 0..n {
                    let p = [
                        -1.5 + 3.0 * i as f64 / n as f64,
                        -1.5 + 3.0 * j as f64 / n as f64,
                    ];
                    let (a, b) = (s.sdf(p), t.sdf(p));
                    both |= a <= 0.0 && b <= 0.0;
                    min_sum = min_sum.min(a.max(b));
                }
            }
            if min_sum.abs() < 0.03 {
                continue;
            }
            checked += 1;
            assert_eq!(shapes_intersect(&s, &t), both, "{s:?} {t:?}");
        }
        assert!(checked > 200);
    }
}
