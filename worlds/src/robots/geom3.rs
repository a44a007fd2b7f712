//! 3-D geometry of the spatial arm's world: vectors, oriented boxes with an exact
//! separating-axis intersection test, fixed pinhole cameras, and a z-buffer triangle
//! rasterizer with flat shading.

use serde::{Deserialize, Serialize};

/// A 3-D point or vector, metres.
pub type V3 = [f64; 3];

/// `a - b`.
#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// `a + s * b`.
#[inline]
pub fn add_scaled(a: V3, s: f64, b: V3) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}
/// Dot product.
#[inline]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// Cross product.
#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// `a / |a|` (zero stays zero).
#[inline]
pub fn normalize(a: V3) -> V3 {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        a
    }
}

/// An oriented box: centre, three orthonormal axes and half extents along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    /// Centre.
    pub center: V3,
    /// Orthonormal axes.
    pub axes: [V3; 3],
    /// Half extents along `axes`.
    pub half: V3,
}

impl Obb {
    /// The box from `a` to `b` along its first axis, `half_w` along `side` (a unit vector
    /// perpendicular to `b - a`) and `half_h` along the third axis.
    pub fn along(a: V3, b: V3, side: V3, half_w: f64, half_h: f64) -> Obb {
        let d = sub(b, a);
        let len = dot(d, d).sqrt();
        let u = normalize(d);
        let w = normalize(cross(u, side));
        let v = cross(w, u);
        Obb {
            center: add_scaled(a, 0.5, d),
            axes: [u, v, w],
            half: [len / 2.0, half_w, half_h],
        }
    }

    /// The axis-aligned box between `min` and `max`.
    pub fn aabb(min: V3, max: V3) -> Obb {
        Obb {
            center: [
                (min[0] + max[0]) / 2.0,
                (min[1] + max[1]) / 2.0,
                (min[2] + max[2]) / 2.0,
            ],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            half: [
                (max[0] - min[0]) / 2.0,
                (max[1] - min[1]) / 2.0,
                (max[2] - min[2]) / 2.0,
            ],
        }
    }

    /// The eight corners; corner `i` has sign `+` on axis `k` when bit `k` of `i` is set.
    pub fn corners(&self) -> [V3; 8] {
        std::array::from_fn(|i| {
            let mut p = self.center;
            for k in 0..3 {
                let s = if i >> k & 1 == 1 {
                    self.half[k]
                } else {
                    -self.half[k]
                };
                p = add_scaled(p, s, self.axes[k]);
            }
            p
        })
    }

    /// Half the extent of the box's projection on `axis`.
    #[inline]
    fn radius_on(&self, axis: V3) -> f64 {
        (0..3)
            .map(|k| self.half[k] * dot(self.axes[k], axis).abs())
            .sum()
    }

    /// Whether two boxes intersect (touching counts): the separating axis theorem over the
    /// 3 + 3 face normals and the 9 edge-pair cross products.
    ///
    /// # Complexity
    /// O(1) (15 axes).
    pub fn intersects(&self, other: &Obb) -> bool {
        let t = sub(other.center, self.center);
        let mut axes: Vec<V3> = Vec::with_capacity(15);
        axes.extend(self.axes);
        axes.extend(other.axes);
        for a in self.axes {
            for b in other.axes {
                let c = cross(a, b);
                // Near-parallel edges: the face axes already decide.
                if dot(c, c) > 1e-12 {
                    axes.push(normalize(c));
                }
            }
        }
        axes.iter()
            .all(|&ax| dot(t, ax).abs() <= self.radius_on(ax) + other.radius_on(ax) + 1e-12)
    }

    /// The six faces as quads of corner indices (counter-clockwise seen from outside) with
    /// their outward normals.
    pub fn faces(&self) -> [([usize; 4], V3); 6] {
        let [u, v, w] = self.axes;
        let neg = |a: V3| [-a[0], -a[1], -a[2]];
        [
            ([0, 4, 6, 2], neg(u)),
            ([1, 3, 7, 5], u),
            ([0, 1, 5, 4], neg(v)),
            ([2, 6, 7, 3], v),
            ([0, 2, 3, 1], neg(w)),
            ([4, 5, 7, 6], w),
        ]
    }
}

/// A fixed pinhole camera (`world.ron`): extrinsics from `eye`, `target` and the +z up
/// direction; intrinsics `fx, fy, cx, cy` in pixels (origin at the top-left pixel corner, x
/// right, y down).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PinholeCamera {
    /// View name (`cam0`, `cam1`).
    pub name: String,
    /// Camera centre, metres.
    pub eye: V3,
    /// The point it looks at.
    pub target: V3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length in pixels, x.
    pub fx: f64,
    /// Focal length in pixels, y.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// World-to-camera rotation rows: camera x (right), y (down), z (forward) in world
    /// coordinates. A point p has camera coordinates `R (p - eye)`.
    pub rotation: [V3; 3],
}

impl PinholeCamera {
    /// A camera at `eye` looking at `target` with +z up.
    pub fn look_at(
        name: &str,
        eye: V3,
        target: V3,
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> Self {
        let f = normalize(sub(target, eye));
        let r = normalize(cross(f, [0.0, 0.0, 1.0]));
        let d = cross(f, r);
        let fy = height as f64 / 2.0 / (fov_y_deg.to_radians() / 2.0).tan();
        PinholeCamera {
            name: name.to_string(),
            eye,
            target,
            fov_y_deg,
            width,
            height,
            fx: fy,
            fy,
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
            rotation: [r, d, f],
        }
    }

    /// Camera coordinates of a world point.
    #[inline]
    pub fn to_camera(&self, p: V3) -> V3 {
        let q = sub(p, self.eye);
        [
            dot(self.rotation[0], q),
            dot(self.rotation[1], q),
            dot(self.rotation[2], q),
        ]
    }

    /// Pixel coordinates `(u, v)` and depth of a world point (depth <= 0: behind the camera).
    #[inline]
    pub fn project(&self, p: V3) -> (f64, f64, f64) {
        let c = self.to_camera(p);
        (
            self.fx * c[0] / c[2] + self.cx,
            self.fy * c[1] / c[2] + self.cy,
            c[2],
        )
    }

    /// Direction (world, not normalised) of the ray through pixel position `(u, v)`.
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> V3 {
        let x = (u - self.cx) / self.fx;
        let y = (v - self.cy) / self.fy;
        let [r, d, f] = self.rotation;
        [
            r[0] * x + d[0] * y + f[0],
            r[1] * x + d[1] * y + f[1],
            r[2] * x + d[2] * y + f[2],
        ]
    }
}

/// A render target at `scale` sub-samples per pixel side: colour, inverse depth (0 = empty,
/// larger = nearer) and the id of what covers each sub-sample (0 = nothing).
#[derive(Debug, Clone)]
pub struct SampleBuffer {
    /// Width in sub-samples.
    pub w: usize,
    /// Height in sub-samples.
    pub h: usize,
    /// Sub-samples per pixel side.
    pub scale: usize,
    /// RGB per sub-sample.
    pub color: Vec<[f32; 3]>,
    /// Inverse depth per sub-sample.
    pub inv_z: Vec<f32>,
    /// Id per sub-sample (link index + 1, or obstacle marker).
    pub id: Vec<u8>,
}

impl SampleBuffer {
    /// An empty buffer for a `width x height` image.
    pub fn new(width: u32, height: u32, scale: u32) -> SampleBuffer {
        let (w, h, s) = (
            width as usize * scale as usize,
            height as usize * scale as usize,
            scale as usize,
        );
        SampleBuffer {
            w,
            h,
            scale: s,
            color: vec![[0.0; 3]; w * h],
            inv_z: vec![0.0; w * h],
            id: vec![0; w * h],
        }
    }

    /// Rasterizes a box, flat-shaded: each visible face gets `color * (0.35 + 0.65 max(0,
    /// n . light))`; faces turned away from the camera are culled; depth-tested per sub-sample.
    pub fn draw_box(&mut self, cam: &PinholeCamera, b: &Obb, color: (u8, u8, u8), id: u8) {
        let corners = b.corners();
        let proj: Vec<(f64, f64, f64)> = corners.iter().map(|&p| cam.project(p)).collect();
        if proj.iter().any(|p| p.2 <= 1e-6) {
            // Behind or at the camera: the standard scenes never do this.
            return;
        }
        let light = normalize([0.45, -0.3, 0.85]);
        for (quad, n) in b.faces() {
            let to_eye = sub(cam.eye, corners[quad[0]]);
            if dot(n, to_eye) <= 0.0 {
                continue;
            }
            let k = (0.35 + 0.65 * dot(n, light).max(0.0)) as f32;
            let c = [color.0 as f32 * k, color.1 as f32 * k, color.2 as f32 * k];
            let q = quad.map(|i| proj[i]);
            self.triangle([q[0], q[1], q[2]], c, id);
            self.triangle([q[0], q[2], q[3]], c, id);
        }
    }

    /// Rasterizes one triangle given as projected `(u, v, depth)` vertices.
    fn triangle(&mut self, t: [(f64, f64, f64); 3], c: [f32; 3], id: u8) {
        let s = self.scale as f64;
        let p = t.map(|(u, v, z)| (u * s, v * s, 1.0 / z));
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
        if area.abs() < 1e-12 {
            return;
        }
        let minx = p
            .iter()
            .map(|q| q.0)
            .fold(f64::MAX, f64::min)
            .floor()
            .max(0.0) as usize;
        let maxx =
            (p.iter().map(|q| q.0).fold(f64::MIN, f64::max).ceil() as isize).min(self.w as isize);
        let miny = p
            .iter()
            .map(|q| q.1)
            .fold(f64::MAX, f64::min)
            .floor()
            .max(0.0) as usize;
        let maxy =
            (p.iter().map(|q| q.1).fold(f64::MIN, f64::max).ceil() as isize).min(self.h as isize);
        if maxx <= 0 || maxy <= 0 {
            return;
        }
        let edge = |a: (f64, f64, f64), b: (f64, f64, f64), x: f64, y: f64| {
            ((b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)) / area
        };
        for y in miny..maxy as usize {
            let yc = y as f64 + 0.5;
            for x in minx..maxx as usize {
                let xc = x as f64 + 0.5;
                let w0 = edge(p[1], p[2], xc, yc);
                let w1 = edge(p[2], p[0], xc, yc);
                let w2 = edge(p[0], p[1], xc, yc);
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let iz = (w0 * p[0].2 + w1 * p[1].2 + w2 * p[2].2) as f32;
                let i = y * self.w + x;
                if iz > self.inv_z[i] {
                    self.inv_z[i] = iz;
                    self.color[i] = c;
                    self.id[i] = id;
                }
            }
        }
    }

    /// Averages the sub-samples into an image.
    pub fn resolve(&self) -> image::RgbImage {
        let (w, h, s) = (self.w / self.scale, self.h / self.scale, self.scale);
        let inv = 1.0 / (s * s) as f32;
        image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let mut acc = [0.0f32; 3];
            for j in 0..s {
                let row = (y as usize * s + j) * self.w + x as usize * s;
                for c in &self.color[row..row + s] {
                    acc[0] += c[0];
                    acc[1] += c[1];
                    acc[2] += c[2];
                }
            }
            image::Rgb(acc.map(|a| (a * inv).round().clamp(0.0, 255.0) as u8))
        })
    }

    /// Pixel mask: `true` where any sub-sample has an id accepted by `pick`.
    pub fn pixel_mask(&self, pick: impl Fn(u8) -> bool) -> Vec<bool> {
        let (w, h, s) = (self.w / self.scale, self.h / self.scale, self.scale);
        let mut out = vec![false; w * h];
        for y in 0..self.h {
            for x in 0..self.w {
                if pick(self.id[y * self.w + x]) {
                    out[(y / s) * w + x / s] = true;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obb_sat_analytic() {
        let a = Obb::aabb([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        assert!(a.intersects(&Obb::aabb([1.0, 0.5, 0.5], [2.0, 2.0, 2.0])));
        assert!(!a.intersects(&Obb::aabb([1.001, 0.0, 0.0], [2.0, 1.0, 1.0])));
        // A thin rod along the diagonal direction in the xy plane, passing near the corner
        // (1,1): its distance to the corner decides.
        let d = normalize([1.0, -1.0, 0.0]);
        let c = [1.0 + 0.1 / 2f64.sqrt(), 1.0 + 0.1 / 2f64.sqrt(), 0.5];
        let rod = |half_w: f64| {
            Obb::along(
                add_scaled(c, -1.0, d),
                add_scaled(c, 1.0, d),
                normalize([1.0, 1.0, 0.0]),
                half_w,
                0.05,
            )
        };
        assert!(rod(0.11).intersects(&a));
        assert!(!rod(0.09).intersects(&a));
    }

    #[test]
    fn camera_projects_target_to_centre() {
        let cam = PinholeCamera::look_at("c", [3.0, 1.0, 2.0], [0.0, 0.0, 0.5], 50.0, 100, 80);
        let (u, v, z) = cam.project([0.0, 0.0, 0.5]);
        assert!((u - 50.0).abs() < 1e-9 && (v - 40.0).abs() < 1e-9 && z > 0.0);
        // A point above the target appears higher (smaller v).
        assert!(cam.project([0.0, 0.0, 1.0]).1 < 40.0);
        let r = cam.ray(u, v);
        let t = normalize(sub([0.0, 0.0, 0.5], cam.eye));
        assert!((dot(normalize(r), t) - 1.0).abs() < 1e-12);
    }
}
