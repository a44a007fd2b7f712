//! Ray casting against the scene primitives (boxes, upright cylinders, ellipsoids) and the
//! small vector / rotation algebra the office renderer needs.

use super::scene::Shape;
use std::ops::{Add, Mul, Neg, Sub};

/// A 3-vector of `f32` (metres or directions).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

impl Vec3 {
    /// `(x, y, z)`.
    pub const fn new(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3 { x, y, z }
    }
    /// From an array.
    pub const fn from_array(a: [f32; 3]) -> Vec3 {
        Vec3 {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
    /// Dot product.
    pub fn dot(self, o: Vec3) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Euclidean length.
    pub fn length(self) -> f32 {
        self.dot(self).sqrt()
    }
    /// Unit vector in the same direction (the zero vector stays zero).
    pub fn normalize(self) -> Vec3 {
        let l = self.length();
        if l > 0.0 { self * (1.0 / l) } else { self }
    }
    /// Component-wise product.
    pub fn mul_elem(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// Component-wise quotient.
    pub fn div_elem(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x / o.x, self.y / o.y, self.z / o.z)
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Mul<f32> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f32) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

/// A rotation matrix (rows), used for head orientation and box yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rot3 {
    rows: [Vec3; 3],
}

impl Rot3 {
    /// Rotation by `angle_rad` about +Y (Bevy `Quat::from_rotation_y`).
    pub fn about_y(angle_rad: f32) -> Rot3 {
        let (s, c) = angle_rad.sin_cos();
        Rot3 {
            rows: [
                Vec3::new(c, 0.0, s),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(-s, 0.0, c),
            ],
        }
    }
    /// Rotation by `angle_rad` about +X (Bevy `Quat::from_rotation_x`).
    pub fn about_x(angle_rad: f32) -> Rot3 {
        let (s, c) = angle_rad.sin_cos();
        Rot3 {
            rows: [
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, c, -s),
                Vec3::new(0.0, s, c),
            ],
        }
    }
    /// The head orientation for a pose: `R_y(yaw) * R_x(pitch)`, i.e. Bevy's
    /// `Quat::from_euler(EulerRot::YXZ, yaw, pitch, 0)`.
    pub fn head(yaw_deg: f32, pitch_deg: f32) -> Rot3 {
        Rot3::about_y(yaw_deg.to_radians()).then_local(Rot3::about_x(pitch_deg.to_radians()))
    }
    /// `self * other` (apply `other` first, in `self`'s rotated frame).
    pub fn then_local(self, other: Rot3) -> Rot3 {
        let t = other.transpose();
        Rot3 {
            rows: self
                .rows
                .map(|r| Vec3::new(r.dot(t.rows[0]), r.dot(t.rows[1]), r.dot(t.rows[2]))),
        }
    }
    /// The inverse rotation.
    pub fn transpose(self) -> Rot3 {
        let [a, b, c] = self.rows;
        Rot3 {
            rows: [
                Vec3::new(a.x, b.x, c.x),
                Vec3::new(a.y, b.y, c.y),
                Vec3::new(a.z, b.z, c.z),
            ],
        }
    }
    /// `self * v`.
    pub fn apply(self, v: Vec3) -> Vec3 {
        Vec3::new(
            self.rows[0].dot(v),
            self.rows[1].dot(v),
            self.rows[2].dot(v),
        )
    }
}

/// A ray `origin + t * dir`, `t >= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3,
    /// Direction (unit length for `t` in metres).
    pub dir: Vec3,
}

/// Where a ray first enters a shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Outward unit surface normal at the hit.
    pub normal: Vec3,
}

/// Hits closer than this are ignored (the ray starts inside or on the surface).
const T_MIN: f32 = 1e-5;

/// The first hit of `ray` on the outside of `shape` with `T_MIN < t < t_max`; a ray that
/// starts inside a shape sees its far side (so an eye inside a box sees the box's walls from
/// inside, which is what a room of thin walls needs anyway).
///
/// # Complexity
/// O(1).
pub fn intersect(shape: &Shape, ray: &Ray, t_max: f32) -> Option<Hit> {
    match *shape {
        Shape::Cuboid {
            center,
            half_size,
            yaw_deg,
        } => {
            let c = Vec3::from_array(center);
            if yaw_deg == 0.0 {
                slab(ray.origin - c, ray.dir, Vec3::from_array(half_size), t_max)
            } else {
                let r = Rot3::about_y(yaw_deg.to_radians());
                let inv = r.transpose();
                let h = slab(
                    inv.apply(ray.origin - c),
                    inv.apply(ray.dir),
                    Vec3::from_array(half_size),
                    t_max,
                )?;
                Some(Hit {
                    t: h.t,
                    normal: r.apply(h.normal),
                })
            }
        }
        Shape::Cylinder {
            center,
            radius,
            half_height,
        } => cylinder(
            ray.origin - Vec3::from_array(center),
            ray.dir,
            radius,
            half_height,
            t_max,
        ),
        Shape::Ellipsoid { center, radii } => {
            let r = Vec3::from_array(radii);
            let o = (ray.origin - Vec3::from_array(center)).div_elem(r);
            let d = ray.dir.div_elem(r);
            let a = d.dot(d);
            let b = o.dot(d);
            let cc = o.dot(o) - 1.0;
            let disc = b * b - a * cc;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            let t = [(-b - sq) / a, (-b + sq) / a]
                .into_iter()
                .find(|&t| t > T_MIN && t < t_max)?;
            let p = o + d * t; // on the unit sphere
            Some(Hit {
                t,
                normal: p.div_elem(r).normalize(),
            })
        }
    }
}

/// Axis-aligned box centred at the origin with half extents `h` (ray origin `o` relative).
fn slab(o: Vec3, d: Vec3, h: Vec3, t_max: f32) -> Option<Hit> {
    let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
    let (mut n0, mut n1) = (0usize, 0usize);
    let (mut s0, mut s1) = (0.0f32, 0.0f32);
    for (axis, (oa, da, ha)) in [(o.x, d.x, h.x), (o.y, d.y, h.y), (o.z, d.z, h.z)]
        .into_iter()
        .enumerate()
    {
        if da == 0.0 {
            if oa.abs() > ha {
                return None;
            }
            continue;
        }
        let inv = 1.0 / da;
        let (a, b) = {
            let (a, b) = ((-ha - oa) * inv, (ha - oa) * inv);
            if a <= b { (a, b) } else { (b, a) }
        };
        // The ray enters through the face whose outward normal opposes it and leaves through
        // the one that points along it.
        if a > t0 {
            t0 = a;
            n0 = axis;
            s0 = -da.signum();
        }
        if b < t1 {
            t1 = b;
            n1 = axis;
            s1 = da.signum();
        }
    }
    if t0 > t1 {
        return None;
    }
    let (t, axis, sign) = if t0 > T_MIN {
        (t0, n0, s0)
    } else {
        (t1, n1, s1)
    };
    if t <= T_MIN || t >= t_max {
        return None;
    }
    let mut n = [0.0f32; 3];
    n[axis] = sign;
    Some(Hit {
        t,
        normal: Vec3::from_array(n),
    })
}

/// Upright cylinder at the origin (ray origin `o` relative).
fn cylinder(o: Vec3, d: Vec3, r: f32, hh: f32, t_max: f32) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut consider = |t: f32, n: Vec3| {
        if t > T_MIN && t < t_max && best.is_none_or(|b| t < b.t) {
            best = Some(Hit { t, normal: n });
        }
    };
    // side
    let a = d.x * d.x + d.z * d.z;
    if a > 0.0 {
        let b = o.x * d.x + o.z * d.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-b - sq) / a, (-b + sq) / a] {
                let p = o + d * t;
                if p.y.abs() <= hh {
                    consider(t, Vec3::new(p.x, 0.0, p.z).normalize());
                }
            }
        }
    }
    // caps
    if d.y != 0.0 {
        for (y, ny) in [(hh, 1.0), (-hh, -1.0)] {
            let t = (y - o.y) / d.y;
            let p = o + d * t;
            if p.x * p.x + p.z * p.z <= r * r {
                consider(t, Vec3::new(0.0, ny, 0.0));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray {
            origin: Vec3::from_array(o),
            dir: Vec3::from_array(d).normalize(),
        }
    }

    #[test]
    fn box_hit_front_face() {
        let s = Shape::Cuboid {
            center: [0.0, 0.0, -5.0],
            half_size: [1.0, 1.0, 1.0],
            yaw_deg: 0.0,
        };
        let h = intersect(&s, &ray([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]), 100.0).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5);
        assert_eq!(h.normal, Vec3::new(0.0, 0.0, 1.0));
        assert!(intersect(&s, &ray([0.0, 2.5, 0.0], [0.0, 0.0, -1.0]), 100.0).is_none());
        assert!(intersect(&s, &ray([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]), 3.9).is_none());
    }

    #[test]
    fn yawed_box_matches_rotated_geometry() {
        // A 2 x 2 x 0.2 plate turned 90 degrees faces +-X: a ray along -Z from z = 0 hits it
        // at z = -4.9 (half depth 1 along z after the turn would be the 2 m side).
        let s = Shape::Cuboid {
            center: [0.0, 0.0, -5.0],
            half_size: [1.0, 1.0, 0.1],
            yaw_deg: 90.0,
        };
        let h = intersect(&s, &ray([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]), 100.0).unwrap();
        assert!((h.t - 4.0).abs() < 1e-4, "{h:?}");
        let h = intersect(&s, &ray([5.0, 0.0, -5.0], [-1.0, 0.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 4.9).abs() < 1e-4, "{h:?}");
        assert!((h.normal - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-5);
    }

    #[test]
    fn inside_box_sees_far_wall() {
        let s = Shape::Cuboid {
            center: [0.0, 0.0, 0.0],
            half_size: [2.0, 2.0, 2.0],
            yaw_deg: 0.0,
        };
        let h = intersect(&s, &ray([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 2.0).abs() < 1e-5);
    }

    #[test]
    fn sphere_and_ellipsoid() {
        let s = Shape::Ellipsoid {
            center: [0.0, 0.0, -3.0],
            radii: [1.0, 1.0, 1.0],
        };
        let h = intersect(&s, &ray([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]), 100.0).unwrap();
        assert!((h.t - 2.0).abs() < 1e-5);
        assert!((h.normal - Vec3::new(0.0, 0.0, 1.0)).length() < 1e-5);
        let e = Shape::Ellipsoid {
            center: [0.0, 0.0, 0.0],
            radii: [3.0, 1.0, 1.0],
        };
        let h = intersect(&e, &ray([10.0, 0.0, 0.0], [-1.0, 0.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 7.0).abs() < 1e-4);
        let h = intersect(&e, &ray([0.0, 10.0, 0.0], [0.0, -1.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 9.0).abs() < 1e-4);
        // grazing miss just outside the x semi-axis
        assert!(intersect(&e, &ray([3.01, 10.0, 0.0], [0.0, -1.0, 0.0]), 100.0).is_none());
    }

    #[test]
    fn cylinder_side_and_cap() {
        let c = Shape::Cylinder {
            center: [0.0, 0.0, 0.0],
            radius: 0.5,
            half_height: 1.0,
        };
        let h = intersect(&c, &ray([3.0, 0.0, 0.0], [-1.0, 0.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 2.5).abs() < 1e-5);
        assert!((h.normal - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-5);
        let h = intersect(&c, &ray([0.2, 5.0, 0.0], [0.0, -1.0, 0.0]), 100.0).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5);
        assert_eq!(h.normal, Vec3::new(0.0, 1.0, 0.0));
        assert!(intersect(&c, &ray([3.0, 1.5, 0.0], [-1.0, 0.0, 0.0]), 100.0).is_none());
    }

    #[test]
    fn head_rotation_follows_the_bevy_convention() {
        let fwd = Vec3::new(0.0, 0.0, -1.0);
        // yaw +90: looking left = -X
        let d = Rot3::head(90.0, 0.0).apply(fwd);
        assert!((d - Vec3::new(-1.0, 0.0, 0.0)).length() < 1e-6);
        // pitch +90: looking up
        let d = Rot3::head(0.0, 90.0).apply(fwd);
        assert!((d - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-6);
        // closed form (-cos p sin y, sin p, -cos p cos y)
        let (y, p) = (37.0f32.to_radians(), -21.0f32.to_radians());
        let d = Rot3::head(37.0, -21.0).apply(fwd);
        let e = Vec3::new(-p.cos() * y.sin(), p.sin(), -p.cos() * y.cos());
        assert!((d - e).length() < 1e-6);
        // the head's +X after yaw stays horizontal (pitch is about the head's own X)
        let x = Rot3::head(37.0, -21.0).apply(Vec3::new(1.0, 0.0, 0.0));
        assert!(x.y.abs() < 1e-6);
    }
}
