//! The office scene file (`assets/office/scene.ron`): objects, cameras, the avatar's head and
//! the head-pose distribution, as plain serde types that a game (the Bevy example) can parse
//! with exactly the same definitions.
//!
//! # Conventions (shared with the Bevy plugin and example)
//!
//! - Coordinates are Bevy's: metres, +Y up, right-handed. The seated avatar's head centre is
//!   [`OfficeScene::head_center`]; at yaw 0, pitch 0 the avatar looks along -Z (its right is
//!   +X).
//! - `yaw_deg > 0` turns the head left (rotation about +Y); `pitch_deg > 0` looks up (rotation
//!   about the head's own +X, applied after the yaw). In Bevy terms the head orientation is
//!   `Quat::from_euler(EulerRot::YXZ, yaw.to_radians(), pitch.to_radians(), 0.0)`, so the
//!   gaze direction is `(-cos(p) sin(y), sin(p), -cos(p) cos(y))`.
//! - Colours are sRGB bytes. A [`Shape::Cuboid`]'s `yaw_deg` is a rotation about +Y
//!   (`Quat::from_rotation_y`), cylinders stand along +Y, ellipsoids are axis-aligned (in
//!   head-local axes for head parts).
//! - Head parts are in head-local coordinates: origin at the head centre, -Z = the face's
//!   forward direction, +Y = up; the pose rotates them about the origin.
//! - Camera fields of view are *vertical*, in degrees, like Bevy's `PerspectiveProjection`.
//!
//! The types depend on serde (and ron / thiserror for [`OfficeScene::from_ron`]) only.

use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// What the avatar looks at: the thesis's seven semantic categories (ch. 6, Table
/// "exemplars") plus `desk`, the bare desk top (see `docs/office-world.md` for why it is a
/// category of its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    /// The computer mouse.
    Mouse,
    /// The keyboard.
    Keyboard,
    /// The screen (display, bezel and stand).
    Screen,
    /// The pen (and the notepad it lies on: the writing spot).
    Pen,
    /// Walls and ceiling.
    Wall,
    /// The floor.
    Floor,
    /// Open space: a window or doorway (and any ray that leaves the scene).
    Space,
    /// The bare desk top and its legs.
    Desk,
}

impl Category {
    /// Every category, in the order used in every output file.
    pub const ALL: [Category; 8] = [
        Category::Mouse,
        Category::Keyboard,
        Category::Screen,
        Category::Pen,
        Category::Wall,
        Category::Floor,
        Category::Space,
        Category::Desk,
    ];

    /// The lowercase name used in the scene file, `exemplars.ron` and `truth/*.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            Category::Mouse => "mouse",
            Category::Keyboard => "keyboard",
            Category::Screen => "screen",
            Category::Pen => "pen",
            Category::Wall => "wall",
            Category::Floor => "floor",
            Category::Space => "space",
            Category::Desk => "desk",
        }
    }

    /// The category named `name` (lowercase), if any.
    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.as_str() == name)
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A solid primitive. Positions and sizes in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A box: centre, half extents along its own axes, turned by `yaw_deg` about +Y
    /// (Bevy: `Cuboid::new(2*hx, 2*hy, 2*hz)` with `Quat::from_rotation_y`).
    Cuboid {
        /// Centre.
        center: [f32; 3],
        /// Half extents (x, y, z) before the yaw, all > 0.
        half_size: [f32; 3],
        /// Rotation about +Y in degrees (counter-clockwise seen from above).
        #[serde(default)]
        yaw_deg: f32,
    },
    /// An upright cylinder along +Y, caps included (Bevy: `Cylinder::new(radius, 2*half_height)`).
    Cylinder {
        /// Centre (half-way up).
        center: [f32; 3],
        /// Radius, > 0.
        radius: f32,
        /// Half the height, > 0.
        half_height: f32,
    },
    /// An axis-aligned ellipsoid; a sphere when the radii are equal (Bevy: `Sphere` scaled
    /// by `radii`).
    Ellipsoid {
        /// Centre.
        center: [f32; 3],
        /// Semi-axes (x, y, z), all > 0.
        radii: [f32; 3],
    },
}

impl Shape {
    /// The shape's centre.
    pub fn center(&self) -> [f32; 3] {
        match self {
            Shape::Cuboid { center, .. }
            | Shape::Cylinder { center, .. }
            | Shape::Ellipsoid { center, .. } => *center,
        }
    }

    /// Radius of a sphere around [`Shape::center`] that contains the shape.
    pub fn bounding_radius(&self) -> f32 {
        let [a, b, c] = match self {
            Shape::Cuboid { half_size, .. } => *half_size,
            Shape::Cylinder {
                radius,
                half_height,
                ..
            } => [*radius, *half_height, 0.0],
            Shape::Ellipsoid { radii, .. } => {
                let m = radii.iter().copied().fold(0.0, f32::max);
                [m, 0.0, 0.0]
            }
        };
        (a * a + b * b + c * c).sqrt()
    }

    fn sizes(&self) -> Vec<f32> {
        match self {
            Shape::Cuboid { half_size, .. } => half_size.to_vec(),
            Shape::Cylinder {
                radius,
                half_height,
                ..
            } => vec![*radius, *half_height],
            Shape::Ellipsoid { radii, .. } => radii.to_vec(),
        }
    }

    fn numbers(&self) -> Vec<f32> {
        let mut v = self.center().to_vec();
        v.extend(self.sizes());
        if let Shape::Cuboid { yaw_deg, .. } = self {
            v.push(*yaw_deg);
        }
        v
    }
}

/// One object of the office, seen in the gaze view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// Unique name (written to `truth/labels.csv`), e.g. `"screen_display"`.
    pub name: String,
    /// What looking at it means.
    pub category: Category,
    /// Base colour, sRGB.
    pub color: [u8; 3],
    /// Geometry in world coordinates.
    pub shape: Shape,
    /// Glows: drawn in its own colour, unshaded (a lit display, the sky through a window).
    /// Default: false.
    #[serde(default)]
    pub emissive: bool,
}

/// One primitive of the avatar's head, in head-local coordinates (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadPart {
    /// Name, e.g. `"skin"`, `"left_eye"`.
    pub name: String,
    /// Colour, sRGB.
    pub color: [u8; 3],
    /// Geometry in head-local coordinates.
    pub shape: Shape,
}

/// The one directional light both views are shaded with (plus ambient).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Light {
    /// Direction *towards* the light (need not be unit length, must not be zero).
    pub towards: [f32; 3],
    /// Ambient share of the colour, in [0, 1].
    pub ambient: f32,
    /// Diffuse (Lambert) share at normal incidence, in [0, 1].
    pub diffuse: f32,
}

/// The avatar's first-person camera: what it sees (view `gaze`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GazeCamera {
    /// Eye point in head-local coordinates (it moves with the head).
    pub eye_offset: [f32; 3],
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_deg: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Rays per pixel along each axis (2 = 2x2 supersampling).
    pub supersample: u32,
    /// Colour of rays that leave the scene (seen only if the room is open).
    pub sky_color: [u8; 3],
}

/// The fixed third-person camera that films the avatar's head (view `head`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadCamera {
    /// Camera position, world coordinates.
    pub position: [f32; 3],
    /// The point it looks at (world); its up is as close to +Y as possible.
    pub look_at: [f32; 3],
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_deg: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Rays per pixel along each axis.
    pub supersample: u32,
    /// Plain background colour (also written as `background/head.png`).
    pub background: [u8; 3],
}

/// One component of the head-pose mixture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum GazeComponent {
    /// A Gaussian in (yaw, pitch) around the direction from the head centre to the centre of
    /// the object named `target`.
    Around {
        /// Name of a [`SceneObject`].
        target: String,
        /// Relative weight, >= 0.
        weight: f32,
        /// Standard deviations (yaw, pitch) in degrees, > 0.
        sigma_deg: [f32; 2],
    },
    /// Uniform in yaw and pitch over the whole reachable range.
    Uniform {
        /// Relative weight, >= 0.
        weight: f32,
    },
}

impl GazeComponent {
    /// The component's relative weight.
    pub fn weight(&self) -> f32 {
        match self {
            GazeComponent::Around { weight, .. } | GazeComponent::Uniform { weight } => *weight,
        }
    }
}

/// How head poses are drawn: a mixture of [`GazeComponent`]s, truncated to the reachable
/// range (a sample outside it is drawn again).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseSampling {
    /// Reachable yaw range (min, max), degrees.
    pub yaw_range_deg: [f32; 2],
    /// Reachable pitch range (min, max), degrees.
    pub pitch_range_deg: [f32; 2],
    /// The mixture; weights are normalised.
    pub components: Vec<GazeComponent>,
}

/// The whole office scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OfficeScene {
    /// The seated avatar's head centre (pivot of yaw and pitch), world coordinates.
    pub head_center: [f32; 3],
    /// Lighting for both views.
    pub light: Light,
    /// The office: walls, floor, desk, screen, keyboard, mouse, pen, window...
    pub objects: Vec<SceneObject>,
    /// First-person camera (view `gaze`).
    pub gaze_camera: GazeCamera,
    /// Third-person camera (view `head`).
    pub head_camera: HeadCamera,
    /// The avatar's head as primitives in head-local coordinates.
    pub head: Vec<HeadPart>,
    /// The head-pose distribution.
    pub pose_sampling: PoseSampling,
}

/// Why a scene file was rejected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The text is not a valid scene (RON syntax or a missing / mistyped field).
    #[error(
        "{origin}: not a valid office scene: {message}. To fix this, compare it with assets/office/scene.ron"
    )]
    Parse {
        /// File name (or `<text>`).
        origin: String,
        /// The RON error, with its line and column.
        message: String,
    },
    /// A value is out of range or inconsistent.
    #[error("{origin}: {what}")]
    Invalid {
        /// File name (or `<text>`).
        origin: String,
        /// What is wrong and how to fix it.
        what: String,
    },
}

impl OfficeScene {
    /// Parses and validates a scene from RON text; `origin` names it in errors (a path).
    pub fn from_ron(text: &str, origin: &str) -> Result<OfficeScene, SceneError> {
        // A UTF-8 byte-order mark (some editors write one) is not part of the RON.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let scene: OfficeScene = ron::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        scene.validate().map_err(|what| SceneError::Invalid {
            origin: origin.to_string(),
            what,
        })?;
        Ok(scene)
    }

    /// The object named `name`, if any.
    pub fn object(&self, name: &str) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// Checks every range; the message names the offending item and how to fix it.
    pub fn validate(&self) -> Result<(), String> {
        fn finite(v: &[f32]) -> bool {
            v.iter().all(|x| x.is_finite())
        }
        if !finite(&self.head_center) {
            return Err("head_center must be finite numbers".into());
        }
        let l = &self.light;
        if !finite(&l.towards) || l.towards.iter().all(|&x| x == 0.0) {
            return Err("light.towards must be a non-zero finite direction".into());
        }
        for (name, v) in [("light.ambient", l.ambient), ("light.diffuse", l.diffuse)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} = {v} must be in [0, 1]"));
            }
        }
        if self.objects.is_empty() {
            return Err("objects is empty: the office needs at least one object".into());
        }
        let mut names = BTreeSet::new();
        for o in &self.objects {
            check_shape(&o.shape, &format!("object {:?}", o.name))?;
            if o.name.is_empty() || o.name.contains([',', '"', '\n']) {
                return Err(format!(
                    "object name {:?} must be non-empty without commas, quotes or newlines",
                    o.name
                ));
            }
            if !names.insert(o.name.as_str()) {
                return Err(format!(
                    "object name {:?} is used twice; names must be unique",
                    o.name
                ));
            }
        }
        if self.head.is_empty() {
            return Err("head is empty: the avatar needs at least one head part".into());
        }
        for p in &self.head {
            check_shape(&p.shape, &format!("head part {:?}", p.name))?;
        }
        let g = &self.gaze_camera;
        check_camera("gaze_camera", g.fov_deg, g.width, g.height, g.supersample)?;
        if !finite(&g.eye_offset) {
            return Err("gaze_camera.eye_offset must be finite numbers".into());
        }
        let h = &self.head_camera;
        check_camera("head_camera", h.fov_deg, h.width, h.height, h.supersample)?;
        if !finite(&h.position) || !finite(&h.look_at) {
            return Err("head_camera.position and look_at must be finite numbers".into());
        }
        let d = [0, 1, 2].map(|i| h.look_at[i] - h.position[i]);
        if d.iter().all(|&x| x == 0.0) || (d[0] == 0.0 && d[2] == 0.0) {
            return Err(
                "head_camera must not look straight up or down, nor at its own position".into(),
            );
        }
        let s = &self.pose_sampling;
        for (name, r, lim) in [
            ("yaw_range_deg", s.yaw_range_deg, 180.0),
            ("pitch_range_deg", s.pitch_range_deg, 90.0),
        ] {
            if !finite(&r) || r[0] >= r[1] || r[0] < -lim || r[1] > lim {
                return Err(format!(
                    "pose_sampling.{name} = {r:?} must be (min, max) with -{lim} <= min < max <= {lim}"
                ));
            }
        }
        if s.components.is_empty() {
            return Err(
                "pose_sampling.components is empty: add at least Uniform(weight: 1.0)".into(),
            );
        }
        let mut total = 0.0;
        for c in &s.components {
            let w = c.weight();
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("pose_sampling weight {w} must be finite and >= 0"));
            }
            total += w;
            if let GazeComponent::Around {
                target, sigma_deg, ..
            } = c
            {
                if self.object(target).is_none() {
                    return Err(format!(
                        "pose_sampling target {target:?} is not the name of any object"
                    ));
                }
                if !sigma_deg.iter().all(|&x| x.is_finite() && x > 0.0) {
                    return Err(format!(
                        "pose_sampling sigma_deg {sigma_deg:?} for {target:?} must be > 0"
                    ));
                }
            }
        }
        if total <= 0.0 {
            return Err("pose_sampling weights sum to zero; give one a positive weight".into());
        }
        Ok(())
    }
}

fn check_shape(shape: &Shape, who: &str) -> Result<(), String> {
    if !shape.numbers().iter().all(|x| x.is_finite()) {
        return Err(format!("{who}: shape has a non-finite number"));
    }
    if !shape.sizes().iter().all(|&x| x > 0.0) {
        return Err(format!(
            "{who}: shape sizes {:?} must all be > 0",
            shape.sizes()
        ));
    }
    Ok(())
}

fn check_camera(who: &str, fov: f32, w: u32, h: u32, ss: u32) -> Result<(), String> {
    if !(fov > 0.0 && fov < 180.0) {
        return Err(format!("{who}.fov_deg = {fov} must be in (0, 180)"));
    }
    if w == 0 || h == 0 || w > 4096 || h > 4096 {
        return Err(format!(
            "{who}: image size {w}x{h} must be 1..=4096 on each side"
        ));
    }
    if ss == 0 || ss > 8 {
        return Err(format!("{who}.supersample = {ss} must be 1..=8"));
    }
    Ok(())
}
