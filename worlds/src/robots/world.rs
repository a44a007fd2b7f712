//! The robot worlds' parameters (`world.ron`): robot kinds, joints and limits, link geometry,
//! cameras and the named obstacle scenes, plus forward kinematics.

use serde::{Deserialize, Serialize};

use super::geom2::Shape2;
use super::geom3::{Obb, PinholeCamera, V3};

/// Which robot a world holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RobotKind {
    /// Circular mobile robot in a planar workspace (C-space R^2; pose columns `x,y`).
    Mobile,
    /// Planar 2-link arm, joints rotating fully (C-space a torus).
    Arm2,
    /// Planar 3-link arm, joints rotating fully (the thesis's local-planner arm).
    Arm3,
    /// Planar 2-link SCARA-like arm, joints limited to -125..+125 degrees.
    Scara,
    /// 3-DOF spatial arm (base yaw, shoulder, elbow) seen by two fixed cameras.
    Spatial3,
}

impl RobotKind {
    /// The lower-case name used on the command line and in folder names.
    pub fn name(self) -> &'static str {
        match self {
            RobotKind::Mobile => "mobile",
            RobotKind::Arm2 => "arm2",
            RobotKind::Arm3 => "arm3",
            RobotKind::Scara => "scara",
            RobotKind::Spatial3 => "spatial3",
        }
    }
}

/// One configuration parameter (a `poses.csv` column) with its range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Column name (`q1_deg`, ..., or `x`, `y` for the mobile robot).
    pub name: String,
    /// Lower limit (degrees for `_deg` columns, workspace units otherwise).
    pub min: f64,
    /// Upper limit.
    pub max: f64,
    /// Whether the joint rotates fully (interpolated the shortest way round; the limits are
    /// then -180..180 and only say where samples are drawn).
    pub wraps: bool,
    /// The gold-standard edge checker's step for this parameter (1 degree for angles).
    pub gold_step: f64,
}

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

/// One link of a planar arm: a capsule from its joint along its direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanarLink {
    /// Name (`link1`, ...).
    pub name: String,
    /// Joint-to-joint length, workspace units.
    pub length: f64,
    /// Capsule radius (half thickness), workspace units.
    pub radius: f64,
    /// Colour in the images.
    pub color: Rgb,
}

/// One link of the spatial arm: a box along its axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoxLink {
    /// Name (`turret`, `upper_arm`, `forearm`).
    pub name: String,
    /// Length along the link axis, metres.
    pub length: f64,
    /// Width along the joint axis, metres.
    pub width: f64,
    /// Thickness, metres.
    pub height: f64,
    /// Colour (flat-shaded by face normal).
    pub color: Rgb,
}

/// The robot body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Body {
    /// Circular mobile robot; the pose is its centre `(x, y)`.
    Disc {
        /// Radius, workspace units.
        radius: f64,
        /// Colour.
        color: Rgb,
    },
    /// Planar serial arm with its base at the workspace origin; joint i's angle is relative to
    /// link i-1 (absolute for link 1, 0 deg = +x, counter-clockwise positive).
    PlanarArm {
        /// Links, base first.
        links: Vec<PlanarLink>,
    },
    /// Spatial arm standing at the origin on the ground plane z = 0: a turret (yaw q1 about
    /// +z), an upper arm from the shoulder at the turret top with elevation q2 above the
    /// horizontal, a forearm with elevation q2 + q3.
    SpatialArm {
        /// turret, upper arm, forearm.
        links: Vec<BoxLink>,
    },
}

/// An obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    /// A planar obstacle (box or disc) in the top-view workspace.
    Planar(Shape2),
    /// An axis-aligned box in 3-D, `min` to `max` corners, metres.
    Box3 {
        /// Minimum corner.
        min: V3,
        /// Maximum corner.
        max: V3,
    },
}

/// A named obstacle scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Scene name (`boxes`, `narrow`, `occluder`).
    pub name: String,
    /// What it is for.
    pub description: String,
    /// Its obstacles.
    pub obstacles: Vec<Obstacle>,
}

/// How the robot is seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Cameras {
    /// One orthographic top-down view `top`: the workspace square `[-half, half]^2` fills the
    /// image; +x to the right, +y up (image rows go down).
    Top {
        /// Half side of the workspace square, workspace units.
        half_extent: f64,
    },
    /// Fixed pinhole cameras, one view each.
    Pinhole(Vec<PinholeCamera>),
}

/// Everything that defines a generated world (`world.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Robot kind.
    pub kind: RobotKind,
    /// Image width = height, pixels.
    pub size: u32,
    /// Number of configurations sampled.
    pub count: usize,
    /// Seed of the sampling.
    pub seed: u64,
    /// Sub-samples per pixel side used for colours and masks (a mask pixel is set when any of
    /// its `supersample^2` sub-samples lies in the body).
    pub supersample: u32,
    /// Configuration parameters, in `poses.csv` order.
    pub joints: Vec<Joint>,
    /// The robot body.
    pub body: Body,
    /// The camera(s).
    pub cameras: Cameras,
    /// Obstacle colour in the scene images.
    pub obstacle_color: Rgb,
    /// Named obstacle scenes; the first is the set's own `obstacle_scene/`.
    pub scenes: Vec<Scene>,
}

/// Link colours (distinct hues, well away from the grey floor and the obstacle colour).
pub const LINK_COLORS: [Rgb; 3] = [(230, 57, 70), (42, 157, 143), (69, 123, 220)];

fn angle_joint(i: usize, min: f64, max: f64, wraps: bool) -> Joint {
    Joint {
        name: format!("q{i}_deg"),
        min,
        max,
        wraps,
        gold_step: 1.0,
    }
}

impl World {
    /// The standard world of a kind: the geometry, cameras and scenes documented in
    /// `docs/worlds.md`.
    pub fn standard(kind: RobotKind, size: u32, count: usize, seed: u64) -> World {
        let planar_link = |i: usize, length: f64, radius: f64| PlanarLink {
            name: format!("link{}", i + 1),
            length,
            radius,
            color: LINK_COLORS[i],
        };
        let (joints, body) = match kind {
            RobotKind::Mobile => {
                let r = 0.1;
                let lim = 1.0 - r;
                let j = |n: &str| Joint {
                    name: n.into(),
                    min: -lim,
                    max: lim,
                    wraps: false,
                    gold_step: 0.01,
                };
                (
                    vec![j("x"), j("y")],
                    Body::Disc {
                        radius: r,
                        color: LINK_COLORS[0],
                    },
                )
            }
            RobotKind::Arm2 => (
                (1..=2)
                    .map(|i| angle_joint(i, -180.0, 180.0, true))
                    .collect(),
                Body::PlanarArm {
                    links: vec![planar_link(0, 0.45, 0.05), planar_link(1, 0.4, 0.05)],
                },
            ),
            RobotKind::Arm3 => (
                (1..=3)
                    .map(|i| angle_joint(i, -180.0, 180.0, true))
                    .collect(),
                Body::PlanarArm {
                    links: vec![
                        planar_link(0, 0.36, 0.045),
                        planar_link(1, 0.3, 0.04),
                        planar_link(2, 0.24, 0.035),
                    ],
                },
            ),
            RobotKind::Scara => (
                (1..=2)
                    .map(|i| angle_joint(i, -125.0, 125.0, false))
                    .collect(),
                Body::PlanarArm {
                    links: vec![planar_link(0, 0.45, 0.06), planar_link(1, 0.45, 0.05)],
                },
            ),
            RobotKind::Spatial3 => (
                vec![
                    angle_joint(1, -150.0, 150.0, false),
                    angle_joint(2, 15.0, 95.0, false),
                    angle_joint(3, -125.0, 20.0, false),
                ],
                Body::SpatialArm {
                    links: vec![
                        BoxLink {
                            name: "turret".into(),
                            length: 0.4,
                            width: 0.22,
                            height: 0.22,
                            color: LINK_COLORS[0],
                        },
                        BoxLink {
                            name: "upper_arm".into(),
                            length: 0.5,
                            width: 0.1,
                            height: 0.1,
                            color: LINK_COLORS[1],
                        },
                        BoxLink {
                            name: "forearm".into(),
                            length: 0.45,
                            width: 0.08,
                            height: 0.08,
                            color: LINK_COLORS[2],
                        },
                    ],
                },
            ),
        };
        let cameras = match kind {
            RobotKind::Spatial3 => Cameras::Pinhole(vec![
                PinholeCamera::look_at("cam0", [2.6, 0.0, 1.4], [0.0, 0.0, 0.45], 50.0, size, size),
                PinholeCamera::look_at(
                    "cam1",
                    [0.0, -2.6, 1.4],
                    [0.0, 0.0, 0.45],
                    50.0,
                    size,
                    size,
                ),
            ]),
            _ => Cameras::Top { half_extent: 1.0 },
        };
        let scenes = standard_scenes(kind, &body);
        World {
            kind,
            size,
            count,
            seed,
            supersample: if kind == RobotKind::Spatial3 { 3 } else { 4 },
            joints,
            body,
            cameras,
            // Darker on the flat top view; lighter in 3-D so shaded faces stay readable.
            obstacle_color: if kind == RobotKind::Spatial3 {
                (112, 118, 138)
            } else {
                (60, 64, 80)
            },
            scenes,
        }
    }

    /// Checks that a (possibly hand-edited) world is consistent: joints match the body,
    /// cameras match the kind, sizes and limits are sane. Returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=4096).contains(&self.size) {
            return Err(format!("size {} must be 1..=4096", self.size));
        }
        if !(1..=16).contains(&self.supersample) {
            return Err(format!("supersample {} must be 1..=16", self.supersample));
        }
        for j in &self.joints {
            if !(j.min.is_finite() && j.max.is_finite() && j.min < j.max) {
                return Err(format!(
                    "joint {} has limits {}..{}; need min < max",
                    j.name, j.min, j.max
                ));
            }
            if !(j.gold_step.is_finite() && j.gold_step > 0.0) {
                return Err(format!(
                    "joint {} has gold_step {}; need > 0",
                    j.name, j.gold_step
                ));
            }
        }
        let (need_joints, spatial) = match &self.body {
            Body::Disc { radius, .. } => {
                if !radius.is_finite() || *radius <= 0.0 {
                    return Err(format!("disc radius {radius} must be > 0"));
                }
                (2, false)
            }
            Body::PlanarArm { links } => (links.len(), false),
            Body::SpatialArm { links } => {
                if links.len() != 3 {
                    return Err(format!(
                        "the spatial arm has 3 links, found {}",
                        links.len()
                    ));
                }
                (3, true)
            }
        };
        if need_joints == 0 || self.joints.len() != need_joints {
            return Err(format!(
                "the body needs {need_joints} joints, world.ron lists {}",
                self.joints.len()
            ));
        }
        match (&self.cameras, spatial) {
            (Cameras::Top { half_extent }, false) if *half_extent > 0.0 => {}
            (Cameras::Pinhole(c), true)
                if !c.is_empty()
                    && c.iter()
                        .all(|c| c.width == self.size && c.height == self.size) => {}
            _ => {
                return Err(
                    "cameras do not match the body (top view for planar robots, pinhole \
                             cameras of the image size for the spatial arm)"
                        .to_string(),
                );
            }
        }
        if self.scenes.is_empty() {
            return Err("world.ron lists no scenes".to_string());
        }
        for sc in &self.scenes {
            let ok = sc
                .obstacles
                .iter()
                .all(|o| matches!(o, Obstacle::Box3 { .. }) == spatial);
            if !ok {
                return Err(format!("scene {} mixes 2-D and 3-D obstacles", sc.name));
            }
        }
        Ok(())
    }

    /// View names, in order (`top`, or `cam0`, `cam1`).
    pub fn view_names(&self) -> Vec<String> {
        match &self.cameras {
            Cameras::Top { .. } => vec!["top".to_string()],
            Cameras::Pinhole(c) => c.iter().map(|c| c.name.clone()).collect(),
        }
    }

    /// Link names and colours (`links.ron`).
    pub fn links(&self) -> Vec<(String, Rgb)> {
        match &self.body {
            Body::Disc { color, .. } => vec![("body".to_string(), *color)],
            Body::PlanarArm { links } => links.iter().map(|l| (l.name.clone(), l.color)).collect(),
            Body::SpatialArm { links } => links.iter().map(|l| (l.name.clone(), l.color)).collect(),
        }
    }

    /// Index of the scene named `name`.
    pub fn scene_index(&self, name: &str) -> Option<usize> {
        self.scenes.iter().position(|s| s.name == name)
    }

    /// The planar body's shapes at configuration `q` (workspace units), link order; empty for
    /// the spatial arm.
    pub fn planar_shapes(&self, q: &[f64]) -> Vec<Shape2> {
        match &self.body {
            Body::Disc { radius, .. } => vec![Shape2::disc([q[0], q[1]], *radius)],
            Body::PlanarArm { links } => {
                let mut p = [0.0, 0.0];
                let mut angle = 0.0f64;
                links
                    .iter()
                    .zip(q)
                    .map(|(l, &qi)| {
                        angle += qi.to_radians();
                        let b = [p[0] + l.length * angle.cos(), p[1] + l.length * angle.sin()];
                        let s = Shape2::Capsule {
                            a: p,
                            b,
                            radius: l.radius,
                        };
                        p = b;
                        s
                    })
                    .collect()
            }
            Body::SpatialArm { .. } => Vec::new(),
        }
    }

    /// The spatial arm's link boxes at configuration `q` (metres), link order; empty for
    /// planar bodies. Also returns each link's axis start and end.
    pub fn spatial_boxes(&self, q: &[f64]) -> Vec<(Obb, V3, V3)> {
        let Body::SpatialArm { links } = &self.body else {
            return Vec::new();
        };
        let (sy, cy) = q[0].to_radians().sin_cos();
        let side = [-sy, cy, 0.0];
        let mut out = Vec::with_capacity(3);
        // Turret: vertical box, rotated by the yaw.
        let t = &links[0];
        let a0 = [0.0, 0.0, 0.0];
        let b0 = [0.0, 0.0, t.length];
        out.push((
            Obb::along(a0, b0, [cy, sy, 0.0], t.width / 2.0, t.height / 2.0),
            a0,
            b0,
        ));
        let mut start = b0;
        let mut elev = 0.0f64;
        for (l, &qi) in links[1..].iter().zip(&q[1..]) {
            elev += qi.to_radians();
            let (se, ce) = elev.sin_cos();
            let dir = [ce * cy, ce * sy, se];
            let end = [
                start[0] + l.length * dir[0],
                start[1] + l.length * dir[1],
                start[2] + l.length * dir[2],
            ];
            out.push((
                Obb::along(start, end, side, l.width / 2.0, l.height / 2.0),
                start,
                end,
            ));
            start = end;
        }
        out
    }

    /// Interpolated configurations from `a` to `b` for the gold-standard checker: joint by
    /// joint the shortest way round for fully rotating joints, linearly (never crossing a
    /// limit) otherwise, with `n = max_j ceil(|delta_j| / gold_step_j)` steps; returns the
    /// `n + 1` configurations including both ends.
    pub fn interpolate(&self, a: &[f64], b: &[f64]) -> Vec<Vec<f64>> {
        let deltas: Vec<f64> = self
            .joints
            .iter()
            .zip(a.iter().zip(b))
            .map(|(j, (&x, &y))| {
                if j.wraps {
                    let d = (y - x).rem_euclid(360.0);
                    if d > 180.0 { d - 360.0 } else { d }
                } else {
                    y - x
                }
            })
            .collect();
        let n = self
            .joints
            .iter()
            .zip(&deltas)
            .map(|(j, d)| (d.abs() / j.gold_step - 1e-9).ceil().max(0.0) as usize)
            .max()
            .unwrap_or(0)
            .max(1);
        (0..=n)
            .map(|i| {
                if i == n {
                    return b.to_vec();
                }
                let t = i as f64 / n as f64;
                a.iter()
                    .zip(&deltas)
                    .zip(&self.joints)
                    .map(|((&x, d), j)| {
                        let v = x + t * d;
                        if j.wraps {
                            (v + 180.0).rem_euclid(360.0) - 180.0
                        } else {
                            v
                        }
                    })
                    .collect()
            })
            .collect()
    }
}

/// The named scenes of each kind (first = the default `obstacle_scene/`).
fn standard_scenes(kind: RobotKind, body: &Body) -> Vec<Scene> {
    let bx = |cx: f64, cy: f64, hx: f64, hy: f64, ang: f64| {
        Obstacle::Planar(Shape2::Box {
            center: [cx, cy],
            half: [hx, hy],
            angle_deg: ang,
        })
    };
    let disc = |cx: f64, cy: f64, r: f64| Obstacle::Planar(Shape2::disc([cx, cy], r));
    match kind {
        RobotKind::Mobile => {
            let Body::Disc { radius, .. } = body else {
                unreachable!("mobile has a disc body")
            };
            let gap = 2.0 * radius + 0.06;
            vec![
                Scene {
                    name: "boxes".into(),
                    description: "several boxes and discs scattered in the workspace".into(),
                    obstacles: vec![
                        bx(-0.45, 0.5, 0.2, 0.12, 15.0),
                        bx(0.5, 0.35, 0.1, 0.25, 0.0),
                        bx(0.15, -0.5, 0.3, 0.08, -20.0),
                        disc(-0.5, -0.35, 0.15),
                        disc(0.05, 0.15, 0.1),
                    ],
                },
                Scene {
                    name: "narrow".into(),
                    description: format!(
                        "a wall across x = 0 with one gap {gap:.2} wide (robot diameter {:.2})",
                        2.0 * radius
                    ),
                    obstacles: vec![
                        bx(
                            0.0,
                            (1.0 + gap / 2.0) / 2.0 + 0.05,
                            0.06,
                            (1.0 - gap / 2.0) / 2.0 + 0.05,
                            0.0,
                        ),
                        bx(
                            0.0,
                            -(1.0 + gap / 2.0) / 2.0 - 0.05,
                            0.06,
                            (1.0 - gap / 2.0) / 2.0 + 0.05,
                            0.0,
                        ),
                    ],
                },
            ]
        }
        RobotKind::Arm2 | RobotKind::Arm3 | RobotKind::Scara => {
            let Body::PlanarArm { links } = body else {
                unreachable!("arms have links")
            };
            let r = links.iter().map(|l| l.radius).fold(0.0, f64::max);
            let gap = 2.0 * r + 0.06;
            let hy = 0.18;
            vec![
                Scene {
                    name: "boxes".into(),
                    description: "several boxes and a disc around the arm".into(),
                    obstacles: vec![
                        bx(0.55, 0.45, 0.12, 0.08, 20.0),
                        bx(-0.5, 0.55, 0.1, 0.1, 0.0),
                        disc(-0.45, -0.5, 0.12),
                        bx(0.45, -0.6, 0.15, 0.06, -30.0),
                    ],
                },
                Scene {
                    name: "narrow".into(),
                    description: format!(
                        "two boxes right of the base leaving a slit {gap:.2} wide (thickest link {:.2})",
                        2.0 * r
                    ),
                    obstacles: vec![
                        bx(0.62, gap / 2.0 + hy, 0.22, hy, 0.0),
                        bx(0.62, -gap / 2.0 - hy, 0.22, hy, 0.0),
                    ],
                },
            ]
        }
        RobotKind::Spatial3 => {
            let b3 = |min: V3, max: V3| Obstacle::Box3 { min, max };
            vec![
                Scene {
                    name: "boxes".into(),
                    description: "two boxes on the floor within the arm's reach".into(),
                    obstacles: vec![
                        b3([0.45, 0.25, 0.0], [0.75, 0.55, 0.45]),
                        b3([-0.6, -0.7, 0.0], [-0.3, -0.4, 0.3]),
                    ],
                },
                Scene {
                    name: "narrow".into(),
                    description: "two tall blocks on the -y side leaving a 0.2 m wide slot".into(),
                    obstacles: vec![
                        b3([-0.5, -0.9, 0.0], [-0.1, -0.4, 1.2]),
                        b3([0.1, -0.9, 0.0], [0.5, -0.4, 1.2]),
                    ],
                },
                Scene {
                    name: "occluder".into(),
                    description: "a panel between cam0 and the arm, out of the arm's reach: it \
                                  overlaps the arm in cam0's image but never in cam1's"
                        .into(),
                    obstacles: vec![b3([1.45, -0.35, 0.0], [1.55, 0.35, 0.9])],
                },
            ]
        }
    }
}
