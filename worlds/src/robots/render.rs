//! Rendering of the robot worlds: the top-view supersampled coverage rasterizer for planar
//! robots, the z-buffer rasterizer for the spatial arm, exact masks, tracked points, and the
//! two collision tests (geometric and image overlap) built on the same geometry.

use image::{GrayImage, Rgb, RgbImage};

use super::geom2::{Shape2, shapes_intersect};
use super::geom3::{Obb, PinholeCamera, SampleBuffer, add_scaled};
use super::world::{Body, Cameras, Obstacle, Rgb as Rgb8, World};

/// Half the diagonal of a pixel: a pixel whose centre is farther than this from a shape's
/// boundary is entirely inside or entirely outside it (signed distances are 1-Lipschitz).
const HALF_DIAG: f64 = std::f64::consts::SQRT_2 / 2.0 + 1e-9;

/// Id used for obstacles in the spatial sample buffers.
const OBSTACLE_ID: u8 = 255;

/// A rendered view of one configuration.
#[derive(Debug, Clone)]
pub struct ViewRender {
    /// The colour image (robot on the background).
    pub image: RgbImage,
    /// Exact foreground mask: 255 where any sub-sample of the pixel lies in the robot.
    pub mask: GrayImage,
}

/// An obstacle scene prepared for collision tests.
#[derive(Clone)]
pub struct PreparedScene {
    /// Scene name.
    pub name: String,
    planar: Vec<Shape2>,
    boxes: Vec<Obb>,
    /// Per view: obstacle foreground mask, row-major, `true` = obstacle.
    pub masks: Vec<Vec<bool>>,
    /// Per view: the obstacle scene image (obstacles on the background, robot absent).
    pub images: Vec<RgbImage>,
}

/// Renders a [`World`] and tests collisions; caches backgrounds and scene masks.
#[derive(Clone)]
pub struct Renderer {
    world: World,
    backgrounds: Vec<RgbImage>,
    /// Spatial only: background sub-sample buffer per view.
    bg_samples: Vec<SampleBuffer>,
    scenes: Vec<PreparedScene>,
}

impl std::fmt::Debug for PreparedScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedScene")
            .field("name", &self.name)
            .field("planar", &self.planar)
            .field("boxes", &self.boxes)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Pixel buffers are left out: they would drown any message.
        f.debug_struct("Renderer")
            .field("kind", &self.world.kind)
            .field("size", &self.world.size)
            .field("views", &self.backgrounds.len())
            .field(
                "scenes",
                &self.scenes.iter().map(|s| &s.name).collect::<Vec<_>>(),
            )
            .finish()
    }
}

/// The floor of the top view: light tiles with faint grout and a slow shading, so the
/// background is plain but not flat.
fn floor_color(x: f64, y: f64) -> [f64; 3] {
    let tile = 0.25;
    let (tx, ty) = ((x / tile).floor(), (y / tile).floor());
    let (fx, fy) = (x / tile - tx, y / tile - ty);
    let grout = fx < 0.05 || fy < 0.05;
    let alt = ((tx + ty) as i64).rem_euclid(2) as f64;
    let shade = 5.0 * (1.3 * x + 0.4).sin() + 4.0 * (1.1 * y - 0.7).cos() + 4.0 * alt;
    let g = if grout { -14.0 } else { 0.0 };
    [196.0 + shade + g, 191.0 + shade + g, 181.0 + shade + g]
}

/// The floor seen by a pinhole camera: checker tiles of 0.25 m on z = 0 within 3 m, a pale
/// wall/sky gradient elsewhere.
fn ground_color(cam: &PinholeCamera, u: f64, v: f64) -> [f32; 3] {
    let d = cam.ray(u, v);
    if d[2] < -1e-9 {
        let t = -cam.eye[2] / d[2];
        let p = add_scaled(cam.eye, t, d);
        if p[0].abs() < 3.0 && p[1].abs() < 3.0 {
            let alt = (((p[0] / 0.25).floor() + (p[1] / 0.25).floor()) as i64).rem_euclid(2) as f32;
            let fade = (t as f32 / 6.0).min(1.0) * 10.0;
            let b = 178.0 + 12.0 * alt - fade;
            return [b, b - 3.0, b - 9.0];
        }
    }
    let k = (v / cam.height as f64) as f32;
    [214.0 - 20.0 * k, 222.0 - 20.0 * k, 230.0 - 16.0 * k]
}

fn to_u8(c: [f64; 3]) -> Rgb<u8> {
    Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8))
}

impl Renderer {
    /// Prepares a renderer: backgrounds and every scene's image and mask.
    pub fn new(world: &World) -> Renderer {
        let size = world.size;
        let mut r = Renderer {
            world: world.clone(),
            backgrounds: Vec::new(),
            bg_samples: Vec::new(),
            scenes: Vec::new(),
        };
        match &world.cameras {
            Cameras::Top { .. } => {
                r.backgrounds.push(RgbImage::from_fn(size, size, |x, y| {
                    let p = r.pixel_to_world(x as f64 + 0.5, y as f64 + 0.5);
                    to_u8(floor_color(p[0], p[1]))
                }));
            }
            Cameras::Pinhole(cams) => {
                for cam in cams {
                    let mut buf = SampleBuffer::new(cam.width, cam.height, world.supersample);
                    let s = buf.scale as f64;
                    for y in 0..buf.h {
                        for x in 0..buf.w {
                            buf.color[y * buf.w + x] =
                                ground_color(cam, (x as f64 + 0.5) / s, (y as f64 + 0.5) / s);
                        }
                    }
                    r.backgrounds.push(buf.resolve());
                    r.bg_samples.push(buf);
                }
            }
        }
        r.scenes = world
            .scenes
            .iter()
            .map(|s| r.prepare_scene(&s.name, &s.obstacles))
            .collect();
        r
    }

    /// The world rendered.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Background image of view `view` (index into [`World::view_names`]).
    pub fn background(&self, view: usize) -> &RgbImage {
        &self.backgrounds[view]
    }

    /// The prepared scenes, in [`World::scenes`] order.
    pub fn scenes(&self) -> &[PreparedScene] {
        &self.scenes
    }

    fn half_extent(&self) -> f64 {
        match self.world.cameras {
            Cameras::Top { half_extent } => half_extent,
            Cameras::Pinhole(_) => 1.0,
        }
    }

    /// Pixels per workspace unit in the top view.
    fn px_per_unit(&self) -> f64 {
        self.world.size as f64 / (2.0 * self.half_extent())
    }

    /// Masks of `obstacles` in every view, exactly as the generator renders an obstacle
    /// scene (a pixel is set when any of its `supersample^2` sub-samples lies in an obstacle):
    /// row-major, `true` = obstacle, in [`World::view_names`] order. This is how a game turns
    /// an obstacle's position in its scene into the masks the planner needs (the camera model
    /// of `world.ron`); planar obstacles count in a top-view world, boxes in a pinhole one.
    ///
    /// # Complexity
    /// Top view: O(P s^2) for the P pixels near the shapes' boundaries; pinhole: O(P s^2) for
    /// the P pixels the boxes cover.
    pub fn obstacle_masks(&self, obstacles: &[Obstacle]) -> Vec<Vec<bool>> {
        self.prepare_scene("", obstacles).masks
    }

    /// Top view: workspace point -> image coordinates (origin top-left pixel corner).
    pub fn world_to_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        let (h, s) = (self.half_extent(), self.px_per_unit());
        [(p[0] + h) * s, (h - p[1]) * s]
    }

    fn pixel_to_world(&self, u: f64, v: f64) -> [f64; 2] {
        let (h, s) = (self.half_extent(), self.px_per_unit());
        [u / s - h, h - v / s]
    }

    fn shape_to_pixels(&self, s: &Shape2) -> Shape2 {
        s.transformed(|p| self.world_to_pixel(p), self.px_per_unit(), true)
    }

    fn prepare_scene(&self, name: &str, obstacles: &[Obstacle]) -> PreparedScene {
        let planar: Vec<Shape2> = obstacles
            .iter()
            .filter_map(|o| {
                if let Obstacle::Planar(s) = o {
                    Some(*s)
                } else {
                    None
                }
            })
            .collect();
        let boxes: Vec<Obb> = obstacles
            .iter()
            .filter_map(|o| {
                if let Obstacle::Box3 { min, max } = o {
                    Some(Obb::aabb(*min, *max))
                } else {
                    None
                }
            })
            .collect();
        let (mut masks, mut images) = (Vec::new(), Vec::new());
        match &self.world.cameras {
            Cameras::Top { .. } => {
                let px: Vec<(Shape2, Rgb8)> = planar
                    .iter()
                    .map(|s| (self.shape_to_pixels(s), self.world.obstacle_color))
                    .collect();
                let (img, mask) = self.paint_planar(&px);
                images.push(img);
                masks.push(mask);
            }
            Cameras::Pinhole(cams) => {
                for (v, cam) in cams.iter().enumerate() {
                    let mut buf = self.bg_samples[v].clone();
                    for b in &boxes {
                        buf.draw_box(cam, b, self.world.obstacle_color, OBSTACLE_ID);
                    }
                    images.push(buf.resolve());
                    masks.push(buf.pixel_mask(|id| id == OBSTACLE_ID));
                }
            }
        }
        PreparedScene {
            name: name.to_string(),
            planar,
            boxes,
            masks,
            images,
        }
    }

    /// Paints pixel-space shapes (later over earlier) onto the top-view background; returns
    /// the image and the any-sub-sample coverage mask ([`paint_shapes`]).
    fn paint_planar(&self, shapes: &[(Shape2, Rgb8)]) -> (RgbImage, Vec<bool>) {
        paint_shapes(
            &self.backgrounds[0],
            shapes,
            self.world.size as usize,
            self.world.supersample as usize,
        )
    }

    /// The robot's planar shapes in pixel coordinates with their colours.
    fn planar_pixel_shapes(&self, q: &[f64]) -> Vec<(Shape2, Rgb8)> {
        let colors = self.world.links();
        self.world
            .planar_shapes(q)
            .iter()
            .zip(colors)
            .map(|(s, (_, c))| (self.shape_to_pixels(s), c))
            .collect()
    }

    fn spatial_buffer(&self, q: &[f64], view: usize) -> SampleBuffer {
        let Cameras::Pinhole(cams) = &self.world.cameras else {
            unreachable!("spatial worlds have pinhole cameras")
        };
        let mut buf = self.bg_samples[view].clone();
        let links = self.world.links();
        for (k, (b, _, _)) in self.world.spatial_boxes(q).iter().enumerate() {
            buf.draw_box(&cams[view], b, links[k].1, k as u8 + 1);
        }
        buf
    }

    /// Renders configuration `q` in view `view`: colour image and exact mask.
    ///
    /// # Complexity
    /// Planar: O(A s^2) for the A pixels near the links' boundaries (s = supersample), O(1)
    /// per interior pixel. Spatial: O(P s^2) for the P pixels the link boxes cover, plus a
    /// copy of the cached background buffer.
    pub fn render(&self, q: &[f64], view: usize) -> ViewRender {
        let size = self.world.size;
        let (image, mask) = match self.world.cameras {
            Cameras::Top { .. } => self.paint_planar(&self.planar_pixel_shapes(q)),
            Cameras::Pinhole(_) => {
                let buf = self.spatial_buffer(q, view);
                (
                    buf.resolve(),
                    buf.pixel_mask(|id| id > 0 && id != OBSTACLE_ID),
                )
            }
        };
        let mask = GrayImage::from_raw(
            size,
            size,
            mask.iter().map(|&m| if m { 255 } else { 0 }).collect(),
        )
        .expect("mask has size*size pixels");
        ViewRender { image, mask }
    }

    /// Ideal tracked points of configuration `q` in view `view`: per link, points in image
    /// coordinates (origin top-left pixel corner). Arms: the link's joint, middle, far end,
    /// and the two side points at the middle; the disc robot: its centre and the four rim
    /// points at +x, +y, -x, -y.
    pub fn tracked_points(&self, q: &[f64], view: usize) -> Vec<Vec<[f64; 2]>> {
        match &self.world.body {
            Body::Disc { radius, .. } => {
                let c = [q[0], q[1]];
                let r = *radius;
                vec![
                    [
                        c,
                        [c[0] + r, c[1]],
                        [c[0], c[1] + r],
                        [c[0] - r, c[1]],
                        [c[0], c[1] - r],
                    ]
                    .iter()
                    .map(|&p| self.world_to_pixel(p))
                    .collect(),
                ]
            }
            Body::PlanarArm { .. } => self
                .world
                .planar_shapes(q)
                .iter()
                .map(|s| {
                    let Shape2::Capsule { a, b, radius } = *s else {
                        unreachable!("links are capsules")
                    };
                    let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2))
                        .sqrt()
                        .max(1e-12);
                    let n = [-(b[1] - a[1]) / len * radius, (b[0] - a[0]) / len * radius];
                    [
                        a,
                        m,
                        b,
                        [m[0] + n[0], m[1] + n[1]],
                        [m[0] - n[0], m[1] - n[1]],
                    ]
                    .iter()
                    .map(|&p| self.world_to_pixel(p))
                    .collect()
                })
                .collect(),
            Body::SpatialArm { .. } => {
                let Cameras::Pinhole(cams) = &self.world.cameras else {
                    unreachable!("spatial worlds have pinhole cameras")
                };
                let cam = &cams[view];
                self.world
                    .spatial_boxes(q)
                    .iter()
                    .map(|(b, a, e)| {
                        let m = [
                            (a[0] + e[0]) / 2.0,
                            (a[1] + e[1]) / 2.0,
                            (a[2] + e[2]) / 2.0,
                        ];
                        let side = b.axes[1];
                        [
                            *a,
                            m,
                            *e,
                            add_scaled(m, b.half[1], side),
                            add_scaled(m, -b.half[1], side),
                        ]
                        .iter()
                        .map(|&p| {
                            let (u, v, _) = cam.project(p);
                            [u, v]
                        })
                        .collect()
                    })
                    .collect()
            }
        }
    }

    /// The geometric (true workspace) test: does the robot at `q` touch an obstacle of scene
    /// `scene`?
    ///
    /// # Complexity
    /// O(L O) exact primitive tests for L links and O obstacles.
    pub fn collides_geometric(&self, q: &[f64], scene: usize) -> bool {
        let sc = &self.scenes[scene];
        match self.world.body {
            Body::SpatialArm { .. } => self
                .world
                .spatial_boxes(q)
                .iter()
                .any(|(b, _, _)| sc.boxes.iter().any(|o| b.intersects(o))),
            _ => self
                .world
                .planar_shapes(q)
                .iter()
                .any(|s| sc.planar.iter().any(|o| shapes_intersect(s, o))),
        }
    }

    /// Image overlap in one view: does the robot's exact mask at `q` share a pixel with the
    /// scene's obstacle mask in view `view`?
    ///
    /// # Complexity
    /// Planar: O(B) for the B pixels in the links' bounding boxes, stopping at the first
    /// shared pixel. Spatial: one mask render.
    pub fn overlaps_in_view(&self, q: &[f64], scene: usize, view: usize) -> bool {
        let obstacle = &self.scenes[scene].masks[view];
        match self.world.cameras {
            Cameras::Top { .. } => {
                let size = self.world.size as usize;
                let ss = self.world.supersample as usize;
                self.planar_pixel_shapes(q).iter().any(|(s, _)| {
                    let Some((x0, y0, x1, y1)) = pixel_range(std::iter::once(s), size) else {
                        return false;
                    };
                    (y0..y1).any(|py| {
                        (x0..x1).any(|px| obstacle[py * size + px] && pixel_touched(s, px, py, ss))
                    })
                })
            }
            Cameras::Pinhole(_) => {
                let buf = self.spatial_buffer(q, view);
                let m = buf.pixel_mask(|id| id > 0 && id != OBSTACLE_ID);
                m.iter().zip(obstacle).any(|(&a, &b)| a && b)
            }
        }
    }

    /// The image-overlap test over all views (thesis rule): the configuration collides only
    /// if its mask overlaps the obstacle mask in **every** view.
    pub fn collides_image(&self, q: &[f64], scene: usize) -> bool {
        (0..self.backgrounds.len()).all(|v| self.overlaps_in_view(q, scene, v))
    }
}

/// Paints pixel-space shapes (later over earlier) onto `base` (`size` x `size`, `ss` x `ss`
/// sub-samples per mixed pixel); returns the image and the any-sub-sample coverage mask.
/// The robot worlds' top view and the body-schema world share it.
pub(crate) fn paint_shapes(
    base: &RgbImage,
    shapes: &[(Shape2, Rgb8)],
    size: usize,
    ss: usize,
) -> (RgbImage, Vec<bool>) {
    let mut img = base.clone();
    let mut mask = vec![false; size * size];
    let Some((x0, y0, x1, y1)) = pixel_range(shapes.iter().map(|s| &s.0), size) else {
        return (img, mask);
    };
    let inv = 1.0 / (ss * ss) as f64;
    let mut d = vec![0.0f64; shapes.len()];
    for py in y0..y1 {
        for px in x0..x1 {
            let c = [px as f64 + 0.5, py as f64 + 0.5];
            for (k, (s, _)) in shapes.iter().enumerate() {
                d[k] = s.sdf(c);
            }
            if d.iter().all(|&v| v > HALF_DIAG) {
                continue;
            }
            mask[py * size + px] = true;
            let bg = *img.get_pixel(px as u32, py as u32);
            // Topmost shape covering the whole pixel, with nothing above touching it.
            let top = (0..shapes.len()).rev().find(|&k| d[k] <= HALF_DIAG);
            let pure = top.filter(|&k| d[k] <= -HALF_DIAG);
            let out = if let Some(k) = pure {
                let c = shapes[k].1;
                Rgb([c.0, c.1, c.2])
            } else {
                let mut acc = [0.0f64; 3];
                let mut any = false;
                for j in 0..ss {
                    for i in 0..ss {
                        let p = [
                            px as f64 + (i as f64 + 0.5) / ss as f64,
                            py as f64 + (j as f64 + 0.5) / ss as f64,
                        ];
                        let hit = (0..shapes.len())
                            .rev()
                            .find(|&k| d[k] <= HALF_DIAG && shapes[k].0.sdf(p) <= 0.0);
                        let col = match hit {
                            Some(k) => {
                                any = true;
                                let c = shapes[k].1;
                                [c.0 as f64, c.1 as f64, c.2 as f64]
                            }
                            None => [bg[0] as f64, bg[1] as f64, bg[2] as f64],
                        };
                        for ch in 0..3 {
                            acc[ch] += col[ch];
                        }
                    }
                }
                mask[py * size + px] = any;
                to_u8(acc.map(|a| a * inv))
            };
            img.put_pixel(px as u32, py as u32, out);
        }
    }
    (img, mask)
}

/// Whether any sub-sample of pixel `(px, py)` lies in `s` (pixel coordinates).
#[inline]
fn pixel_touched(s: &Shape2, px: usize, py: usize, ss: usize) -> bool {
    let c = [px as f64 + 0.5, py as f64 + 0.5];
    let d = s.sdf(c);
    if d > HALF_DIAG {
        return false;
    }
    if d <= -HALF_DIAG {
        return true;
    }
    (0..ss).any(|j| {
        (0..ss).any(|i| {
            s.sdf([
                px as f64 + (i as f64 + 0.5) / ss as f64,
                py as f64 + (j as f64 + 0.5) / ss as f64,
            ]) <= 0.0
        })
    })
}

/// Pixel rectangle `[x0, x1) x [y0, y1)` covering the shapes' bounds, clamped to the image.
fn pixel_range<'a>(
    shapes: impl Iterator<Item = &'a Shape2>,
    size: usize,
) -> Option<(usize, usize, usize, usize)> {
    let mut bb = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    for s in shapes {
        let b = s.bounds();
        bb = [
            bb[0].min(b[0]),
            bb[1].min(b[1]),
            bb[2].max(b[2]),
            bb[3].max(b[3]),
        ];
    }
    if bb[0] > bb[2] {
        return None;
    }
    let clamp = |v: f64| v.max(0.0).min(size as f64) as usize;
    let (x0, y0, x1, y1) = (
        clamp(bb[0].floor()),
        clamp(bb[1].floor()),
        clamp(bb[2].ceil() + 1.0),
        clamp(bb[3].ceil() + 1.0),
    );
    (x0 < x1 && y0 < y1).then_some((x0, y0, x1, y1))
}
