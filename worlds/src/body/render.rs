//! Rendering of the body-schema agent from above: the floor, the body with its marks (drawn
//! once per set), the arm and hand (anti-aliased capsules over it), exact masks, tracked
//! points, the obstacle scenes, and optional sensor noise.

use image::{GrayImage, Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::world::{BodyWorld, Colors, Rgb as Rgb8};
use crate::robots::geom2::{P2, Shape2};
use crate::robots::render::paint_shapes;

/// The two views of a body-schema set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyView {
    /// Body, arm and hand.
    Arm,
    /// The hand only (nothing else of the agent).
    Hand,
}

impl BodyView {
    /// View names in set order (`arm`, `hand`).
    pub const ALL: [BodyView; 2] = [BodyView::Arm, BodyView::Hand];

    /// The view's folder name.
    pub fn name(self) -> &'static str {
        match self {
            BodyView::Arm => "arm",
            BodyView::Hand => "hand",
        }
    }
}

/// One prepared obstacle scene.
#[derive(Debug, Clone)]
pub struct BodyScene {
    /// Name.
    pub name: String,
    /// The scene in the `arm` view: obstacles on the floor, agent absent.
    pub image: RgbImage,
    /// Exact obstacle mask (`true` = obstacle), row-major.
    pub mask: Vec<bool>,
    /// The obstacles, workspace units.
    pub obstacles: Vec<Shape2>,
}

/// Renders a [`BodyWorld`]; caches the floor, the body layer and the scenes.
#[derive(Clone)]
pub struct BodyRenderer {
    world: BodyWorld,
    colors: Colors,
    background: RgbImage,
    body_layer: RgbImage,
    body_mask: Vec<bool>,
    scenes: Vec<BodyScene>,
}

impl std::fmt::Debug for BodyRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BodyRenderer")
            .field("age", &self.world.age)
            .field("size", &self.world.size)
            .finish_non_exhaustive()
    }
}

fn to_u8(c: [f64; 3]) -> Rgb<u8> {
    Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8))
}

fn rgbf(c: Rgb8) -> [f64; 3] {
    [c.0 as f64, c.1 as f64, c.2 as f64]
}

impl BodyRenderer {
    /// Prepares the floor, the body layer and every scene.
    pub fn new(world: &BodyWorld) -> BodyRenderer {
        let colors = world.palette.colors();
        let size = world.size;
        let mut r = BodyRenderer {
            world: world.clone(),
            colors,
            background: RgbImage::new(size, size),
            body_layer: RgbImage::new(size, size),
            body_mask: vec![false; (size * size) as usize],
            scenes: Vec::new(),
        };
        r.background = RgbImage::from_fn(size, size, |x, y| {
            let p = r.pixel_to_world(x as f64 + 0.5, y as f64 + 0.5);
            to_u8(floor_color(colors.floor, p))
        });
        let ss = world.supersample as usize;
        let inv = 1.0 / (ss * ss) as f64;
        let mut layer = r.background.clone();
        for py in 0..size {
            for px in 0..size {
                let bg = rgbf((
                    r.background.get_pixel(px, py)[0],
                    r.background.get_pixel(px, py)[1],
                    r.background.get_pixel(px, py)[2],
                ));
                let (mut acc, mut any) = ([0.0f64; 3], false);
                for j in 0..ss {
                    for i in 0..ss {
                        let p = r.pixel_to_world(
                            px as f64 + (i as f64 + 0.5) / ss as f64,
                            py as f64 + (j as f64 + 0.5) / ss as f64,
                        );
                        let col = match r.body_color_at(p) {
                            Some(c) => {
                                any = true;
                                rgbf(c)
                            }
                            None => bg,
                        };
                        for ch in 0..3 {
                            acc[ch] += col[ch];
                        }
                    }
                }
                if any {
                    r.body_mask[(py * size + px) as usize] = true;
                    layer.put_pixel(px, py, to_u8(acc.map(|a| a * inv)));
                }
            }
        }
        r.body_layer = layer;
        r.scenes = world
            .scenes
            .iter()
            .map(|sc| {
                let shapes: Vec<(Shape2, Rgb8)> = sc
                    .obstacles
                    .iter()
                    .map(|s| (r.to_pixels(s), colors.obstacle))
                    .collect();
                let (image, mask) = r.paint(&r.background, &shapes);
                BodyScene {
                    name: sc.name.clone(),
                    image,
                    mask,
                    obstacles: sc.obstacles.clone(),
                }
            })
            .collect();
        r
    }

    /// The world rendered.
    pub fn world(&self) -> &BodyWorld {
        &self.world
    }

    /// The floor without the agent (`background/<view>.png` of both views).
    pub fn background(&self) -> &RgbImage {
        &self.background
    }

    /// The prepared scenes, in [`BodyWorld::scenes`] order.
    pub fn scenes(&self) -> &[BodyScene] {
        &self.scenes
    }

    /// The body's exact mask in the `arm` view (row-major, `true` = body).
    pub fn body_mask(&self) -> &[bool] {
        &self.body_mask
    }

    fn body_color_at(&self, p: P2) -> Option<Rgb8> {
        if !self.world.in_body(p) {
            return None;
        }
        let (nc, nr) = self.world.nose;
        if (p[0] - nc[0]).hypot(p[1] - nc[1]) <= nr || self.world.mouth.sdf(p) <= 0.0 {
            return Some(self.colors.marks);
        }
        Some(self.colors.body)
    }

    fn px_per_unit(&self) -> f64 {
        self.world.size as f64 / (2.0 * self.world.half_extent)
    }

    /// Workspace point -> image coordinates (origin at the top-left pixel corner, y down).
    pub fn world_to_pixel(&self, p: P2) -> P2 {
        let (h, s) = (self.world.half_extent, self.px_per_unit());
        [(p[0] + h) * s, (h - p[1]) * s]
    }

    fn pixel_to_world(&self, u: f64, v: f64) -> P2 {
        let (h, s) = (self.world.half_extent, self.px_per_unit());
        [u / s - h, h - v / s]
    }

    fn to_pixels(&self, s: &Shape2) -> Shape2 {
        s.transformed(|p| self.world_to_pixel(p), self.px_per_unit(), true)
    }

    /// The arm's parts at `q` in pixel coordinates with their colours; `hand_only` keeps the
    /// palm and fingers.
    fn arm_pixel_shapes(&self, q: &[f64], hand_only: bool) -> Vec<(Shape2, Rgb8)> {
        self.world
            .arm(q)
            .parts
            .iter()
            .filter(|(_, k)| !hand_only || *k == 2)
            .map(|(s, k)| (self.to_pixels(s), self.colors.links[*k]))
            .collect()
    }

    /// Renders pose `q` in `view`: the image (noise added when the world asks for it, drawn
    /// from stream `noise_stream` of the world's seed) and the exact foreground mask (body
    /// and arm in the `arm` view, the hand in the `hand` view).
    pub fn render(&self, q: &[f64], view: BodyView, noise_stream: u64) -> (RgbImage, GrayImage) {
        let (base, shapes) = match view {
            BodyView::Arm => (&self.body_layer, self.arm_pixel_shapes(q, false)),
            BodyView::Hand => (&self.background, self.arm_pixel_shapes(q, true)),
        };
        let (mut image, mut mask) = self.paint(base, &shapes);
        if view == BodyView::Arm {
            for (m, &b) in mask.iter_mut().zip(&self.body_mask) {
                *m |= b;
            }
        }
        if self.world.noise > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(self.world.seed ^ 0x6e6f_6973_6500_0000);
            rng.set_stream(noise_stream);
            let normal = Normal::new(0.0, self.world.noise).expect("noise is finite and >= 0");
            for p in image.pixels_mut() {
                for c in p.0.iter_mut() {
                    *c = (*c as f64 + normal.sample(&mut rng))
                        .round()
                        .clamp(0.0, 255.0) as u8;
                }
            }
        }
        let size = self.world.size;
        let mask = GrayImage::from_raw(
            size,
            size,
            mask.iter().map(|&m| if m { 255 } else { 0 }).collect(),
        )
        .expect("mask has size*size pixels");
        (image, mask)
    }

    /// Tracked points of pose `q` (image coordinates): per part (upper arm, forearm, hand) its
    /// joint, middle, far end and the two side points at the middle; the hand's are the
    /// wrist, the hand centre, the centre of the fingertips and the two fingertips.
    pub fn tracked_points(&self, q: &[f64]) -> Vec<Vec<P2>> {
        let arm = self.world.arm(q);
        let mut out = Vec::new();
        for (s, _) in &arm.parts[..2] {
            let Shape2::Capsule { a, b, radius } = *s else {
                continue;
            };
            let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-12);
            let n = [-(b[1] - a[1]) / len * radius, (b[0] - a[0]) / len * radius];
            out.push(
                [
                    a,
                    m,
                    b,
                    [m[0] + n[0], m[1] + n[1]],
                    [m[0] - n[0], m[1] - n[1]],
                ]
                .iter()
                .map(|&p| self.world_to_pixel(p))
                .collect(),
            );
        }
        let tips: Vec<P2> = arm.parts[3..]
            .iter()
            .filter_map(|(s, _)| match *s {
                Shape2::Capsule { b, .. } => Some(b),
                Shape2::Box { .. } => None,
            })
            .collect();
        let mid = [
            (tips[0][0] + tips[1][0]) / 2.0,
            (tips[0][1] + tips[1][1]) / 2.0,
        ];
        out.push(
            [arm.wrist, arm.hand, mid, tips[0], tips[1]]
                .iter()
                .map(|&p| self.world_to_pixel(p))
                .collect(),
        );
        out
    }

    /// Paints pixel-space shapes (later over earlier) onto `base`; returns the image and the
    /// any-sub-sample coverage mask of the shapes.
    fn paint(&self, base: &RgbImage, shapes: &[(Shape2, Rgb8)]) -> (RgbImage, Vec<bool>) {
        paint_shapes(
            base,
            shapes,
            self.world.size as usize,
            self.world.supersample as usize,
        )
    }
}

/// The floor: tiles with faint grout and a slow shading around `base`.
fn floor_color(base: [f64; 3], p: P2) -> [f64; 3] {
    let (x, y) = (p[0], p[1]);
    let tile = 0.25;
    let (tx, ty) = ((x / tile).floor(), (y / tile).floor());
    let (fx, fy) = (x / tile - tx, y / tile - ty);
    let grout = fx < 0.05 || fy < 0.05;
    let alt = ((tx + ty) as i64).rem_euclid(2) as f64;
    let shade = 5.0 * (1.3 * x + 0.4).sin() + 4.0 * (1.1 * y - 0.7).cos() + 4.0 * alt;
    let g = if grout { -14.0 } else { 0.0 };
    base.map(|b| b + shade + g)
}
