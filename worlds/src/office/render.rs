//! The office renderer: first-person gaze images, third-person head images and the
//! centre-ray ground truth, all by ray casting the scene file's primitives.

use super::raycast::{Hit, Ray, Rot3, Vec3, intersect};
use super::scene::{Category, OfficeScene, Shape};
use image::{Rgb, RgbImage};

/// A head pose in degrees (see the conventions in [`super::scene`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadPose {
    /// Yaw, degrees; > 0 turns the head left (about +Y).
    pub yaw_deg: f32,
    /// Pitch, degrees; > 0 looks up (about the head's +X).
    pub pitch_deg: f32,
}

/// What a ray sees first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GazeTarget {
    /// Index into [`OfficeScene::objects`]; `None` when the ray leaves the scene.
    pub object: Option<usize>,
    /// The object's category; [`Category::Space`] when the ray leaves the scene.
    pub category: Category,
}

/// A pinhole camera: origin and orthonormal frame (forward = -Z of the camera).
#[derive(Debug, Clone, Copy)]
struct Frame {
    origin: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    tan_half: f32,
    width: u32,
    height: u32,
}

impl Frame {
    /// The ray through the image point (`px`, `py`), in pixels from the top-left image corner.
    fn ray(&self, px: f32, py: f32) -> Ray {
        let aspect = self.width as f32 / self.height as f32;
        let u = (2.0 * px / self.width as f32 - 1.0) * self.tan_half * aspect;
        let v = (1.0 - 2.0 * py / self.height as f32) * self.tan_half;
        Ray {
            origin: self.origin,
            dir: (self.forward + self.right * u + self.up * v).normalize(),
        }
    }
}

/// Renders one office scene; cheap to build, `Sync`, shared by all rendering threads.
#[derive(Debug, Clone)]
pub struct OfficeRenderer<'a> {
    scene: &'a OfficeScene,
    objects: Vec<Bounded<'a>>,
    head_parts: Vec<Bounded<'a>>,
    light: Vec3,
    head_center: Vec3,
    head_frame: Frame,
}

impl<'a> OfficeRenderer<'a> {
    /// A renderer for a validated scene.
    pub fn new(scene: &'a OfficeScene) -> OfficeRenderer<'a> {
        let hc = &scene.head_camera;
        let pos = Vec3::from_array(hc.position);
        let forward = (Vec3::from_array(hc.look_at) - pos).normalize();
        let right = forward.cross(Vec3::new(0.0, 1.0, 0.0)).normalize();
        let up = right.cross(forward);
        OfficeRenderer {
            scene,
            objects: scene
                .objects
                .iter()
                .map(|o| Bounded::new(&o.shape))
                .collect(),
            head_parts: scene.head.iter().map(|p| Bounded::new(&p.shape)).collect(),
            light: Vec3::from_array(scene.light.towards).normalize(),
            head_center: Vec3::from_array(scene.head_center),
            head_frame: Frame {
                origin: pos,
                right,
                up,
                forward,
                tan_half: (hc.fov_deg.to_radians() * 0.5).tan(),
                width: hc.width,
                height: hc.height,
            },
        }
    }

    /// The scene rendered.
    pub fn scene(&self) -> &OfficeScene {
        self.scene
    }

    fn gaze_frame(&self, pose: HeadPose) -> Frame {
        let r = Rot3::head(pose.yaw_deg, pose.pitch_deg);
        let g = &self.scene.gaze_camera;
        Frame {
            origin: self.head_center + r.apply(Vec3::from_array(g.eye_offset)),
            right: r.apply(Vec3::new(1.0, 0.0, 0.0)),
            up: r.apply(Vec3::new(0.0, 1.0, 0.0)),
            forward: r.apply(Vec3::new(0.0, 0.0, -1.0)),
            tan_half: (g.fov_deg.to_radians() * 0.5).tan(),
            width: g.width,
            height: g.height,
        }
    }

    /// The nearest scene object on `ray` and its hit.
    ///
    /// # Complexity
    /// O(objects).
    pub fn trace_scene(&self, ray: &Ray) -> Option<(usize, Hit)> {
        nearest(&self.objects, ray)
    }

    /// What the centre ray of the gaze camera (its optical axis) hits at `pose`: the ground
    /// truth label of the image.
    pub fn gaze_target(&self, pose: HeadPose) -> GazeTarget {
        let f = self.gaze_frame(pose);
        self.target_of(&f.ray(f.width as f32 * 0.5, f.height as f32 * 0.5))
    }

    /// Whether the 3x3 rays around the image centre, one pixel apart, all hit objects of the
    /// centre ray's category (the image is an unambiguous exemplar of it).
    pub fn gaze_unambiguous(&self, pose: HeadPose) -> bool {
        let f = self.gaze_frame(pose);
        let (cx, cy) = (f.width as f32 * 0.5, f.height as f32 * 0.5);
        let centre = self.target_of(&f.ray(cx, cy)).category;
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                self.target_of(&f.ray(cx + dx as f32, cy + dy as f32))
                    .category
                    == centre
            })
        })
    }

    fn target_of(&self, ray: &Ray) -> GazeTarget {
        match self.trace_scene(ray) {
            Some((i, _)) => GazeTarget {
                object: Some(i),
                category: self.scene.objects[i].category,
            },
            None => GazeTarget {
                object: None,
                category: Category::Space,
            },
        }
    }

    /// The first-person image at `pose` (view `gaze`).
    ///
    /// # Complexity
    /// O(width * height * supersample^2 * objects).
    pub fn render_gaze(&self, pose: HeadPose) -> RgbImage {
        let f = self.gaze_frame(pose);
        let g = &self.scene.gaze_camera;
        render(&f, g.supersample, |ray| match self.trace_scene(ray) {
            Some((i, _)) if self.scene.objects[i].emissive => {
                self.scene.objects[i].color.map(f32::from)
            }
            Some((i, hit)) => self.shade(self.scene.objects[i].color, hit.normal, ray.dir),
            None => g.sky_color.map(f32::from),
        })
    }

    /// The third-person image of the avatar's head at `pose` (view `head`), on the plain
    /// background.
    ///
    /// # Complexity
    /// O(width * height * supersample^2 * head parts).
    pub fn render_head(&self, pose: HeadPose) -> RgbImage {
        let r = Rot3::head(pose.yaw_deg, pose.pitch_deg);
        let inv = r.transpose();
        let hc = &self.scene.head_camera;
        render(&self.head_frame, hc.supersample, |ray| {
            let local = Ray {
                origin: inv.apply(ray.origin - self.head_center),
                dir: inv.apply(ray.dir),
            };
            match nearest(&self.head_parts, &local) {
                Some((i, hit)) => {
                    self.shade(self.scene.head[i].color, r.apply(hit.normal), ray.dir)
                }
                None => hc.background.map(f32::from),
            }
        })
    }

    /// The head view with no head: the plain background (`background/head.png`).
    pub fn head_background(&self) -> RgbImage {
        let hc = &self.scene.head_camera;
        RgbImage::from_pixel(hc.width, hc.height, Rgb(hc.background))
    }

    /// Lambert shading from the one directional light plus ambient; the normal is turned
    /// towards the viewer so thin walls seen from inside are lit like their outside.
    fn shade(&self, color: [u8; 3], normal: Vec3, view: Vec3) -> [f32; 3] {
        let n = if normal.dot(view) > 0.0 {
            -normal
        } else {
            normal
        };
        let l = &self.scene.light;
        let k = l.ambient + l.diffuse * n.dot(self.light).max(0.0);
        color.map(|c| (f32::from(c) * k).min(255.0))
    }
}

/// A shape with its bounding sphere, so most rays skip it after one dot product.
#[derive(Debug, Clone)]
struct Bounded<'a> {
    shape: &'a Shape,
    center: Vec3,
    radius_sq: f32,
}

impl<'a> Bounded<'a> {
    fn new(shape: &'a Shape) -> Bounded<'a> {
        let r = shape.bounding_radius() * 1.001 + 1e-5;
        Bounded {
            shape,
            center: Vec3::from_array(shape.center()),
            radius_sq: r * r,
        }
    }

    /// Whether `ray` (unit direction) can hit the bounding sphere before `t_max`.
    fn may_hit(&self, ray: &Ray, t_max: f32) -> bool {
        let oc = self.center - ray.origin;
        let tca = oc.dot(ray.dir);
        let d2 = oc.dot(oc) - tca * tca;
        if d2 > self.radius_sq {
            return false;
        }
        let half = (self.radius_sq - d2).sqrt();
        tca + half > 0.0 && tca - half < t_max
    }
}

/// Index and hit of the nearest of `shapes` on `ray`.
fn nearest(shapes: &[Bounded<'_>], ray: &Ray) -> Option<(usize, Hit)> {
    let mut best: Option<(usize, Hit)> = None;
    for (i, s) in shapes.iter().enumerate() {
        let t_max = best.map_or(f32::INFINITY, |(_, h)| h.t);
        if !s.may_hit(ray, t_max) {
            continue;
        }
        if let Some(h) = intersect(s.shape, ray, t_max) {
            best = Some((i, h));
        }
    }
    best
}

/// Renders `frame` with `ss` x `ss` rays per pixel (box filter), colours from `color_of`.
fn render(frame: &Frame, ss: u32, color_of: impl Fn(&Ray) -> [f32; 3]) -> RgbImage {
    let mut img = RgbImage::new(frame.width, frame.height);
    let inv = 1.0 / (ss * ss) as f32;
    for (x, y, px) in img.enumerate_pixels_mut() {
        let mut acc = [0.0f32; 3];
        for sy in 0..ss {
            for sx in 0..ss {
                let fx = x as f32 + (sx as f32 + 0.5) / ss as f32;
                let fy = y as f32 + (sy as f32 + 0.5) / ss as f32;
                let c = color_of(&frame.ray(fx, fy));
                for k in 0..3 {
                    acc[k] += c[k];
                }
            }
        }
        *px = Rgb(acc.map(|a| (a * inv).round().clamp(0.0, 255.0) as u8));
    }
    img
}
