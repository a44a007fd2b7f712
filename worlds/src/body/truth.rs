//! Ground truth of a body-schema set: self-contact (the arm over its own body), obstacle
//! contact, the hand's position, and the gold-standard edge check at 1 degree (as the robot
//! worlds' checker, thesis "Gold Standard Local Planner").

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::BodyError;
use super::world::{BodyWorld, JOINT_NAMES};
use crate::robots::geom2::{P2, shapes_intersect};

/// Which body mark a pose's hand is nearest when it touches the body from outside.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// The mouth.
    Mouth,
    /// The nose.
    Nose,
}

impl Mark {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Mark::Mouth => "mouth",
            Mark::Nose => "nose",
        }
    }
}

/// Geometric truth of one world (no files needed): every test is exact workspace geometry.
#[derive(Debug, Clone)]
pub struct BodyTruth {
    world: BodyWorld,
}

impl BodyTruth {
    /// Truth for `world`.
    pub fn new(world: &BodyWorld) -> BodyTruth {
        BodyTruth {
            world: world.clone(),
        }
    }

    /// The world.
    pub fn world(&self) -> &BodyWorld {
        &self.world
    }

    /// Whether the arm or hand at `q` touches or overlaps the body (the shoulder stands off
    /// the body, so no pose touches it there).
    pub fn self_contact(&self, q: &[f64]) -> bool {
        self.world
            .arm(q)
            .parts
            .iter()
            .any(|(s, _)| self.world.capsule_touches_body(s))
    }

    /// Whether the agent at `q` touches an obstacle of scene `scene` (index into
    /// [`BodyWorld::scenes`]).
    pub fn obstacle_contact(&self, q: &[f64], scene: usize) -> bool {
        let obs = &self.world.scenes[scene].obstacles;
        self.world
            .arm(q)
            .parts
            .iter()
            .any(|(s, _)| obs.iter().any(|o| shapes_intersect(s, o)))
    }

    /// Self-contact, or contact with scene `scene` when given.
    pub fn collides(&self, q: &[f64], scene: Option<usize>) -> bool {
        self.self_contact(q) || scene.is_some_and(|s| self.obstacle_contact(q, s))
    }

    /// The hand's centre (middle of the U), workspace units.
    pub fn hand_position(&self, q: &[f64]) -> P2 {
        self.world.arm(q).hand
    }

    /// For a pose free of its body whose hand comes within `eps` of it: the mark nearest the
    /// hand (the thesis's boundary poses, "hand to mouth").
    pub fn touching(&self, q: &[f64], eps: f64) -> Option<Mark> {
        if self.self_contact(q) {
            return None;
        }
        let arm = self.world.arm(q);
        let near = arm
            .parts
            .iter()
            .filter(|(_, k)| *k == 2)
            .any(|(s, _)| match *s {
                crate::robots::geom2::Shape2::Capsule { a, b, radius } => {
                    self.world.segment_body_distance(a, b) <= radius + eps
                }
                crate::robots::geom2::Shape2::Box { .. } => false,
            });
        if !near {
            return None;
        }
        let h = arm.hand;
        let nose = self.world.nose.0;
        let mouth = match self.world.mouth {
            crate::robots::geom2::Shape2::Box { center, .. } => center,
            crate::robots::geom2::Shape2::Capsule { a, .. } => a,
        };
        let dn = (h[0] - nose[0]).hypot(h[1] - nose[1]);
        let dm = (h[0] - mouth[0]).hypot(h[1] - mouth[1]);
        Some(if dm <= dn { Mark::Mouth } else { Mark::Nose })
    }

    /// Interpolated poses from `a` to `b` (joints move linearly, never wrapping) with
    /// `ceil(max |delta| / 1 degree)` steps, both ends included.
    pub fn interpolate(a: &[f64], b: &[f64]) -> Vec<Vec<f64>> {
        let n = a
            .iter()
            .zip(b)
            .map(|(x, y)| ((y - x).abs() - 1e-9).ceil().max(0.0) as usize)
            .max()
            .unwrap_or(0)
            .max(1);
        (0..=n)
            .map(|i| {
                if i == n {
                    return b.to_vec();
                }
                let t = i as f64 / n as f64;
                a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
            })
            .collect()
    }

    /// The gold-standard edge check: the first interpolated pose (1 degree steps) in
    /// self-contact or touching scene `scene`, `None` when the motion is free.
    pub fn edge_first_collision(
        &self,
        a: &[f64],
        b: &[f64],
        scene: Option<usize>,
    ) -> Option<usize> {
        Self::interpolate(a, b)
            .iter()
            .position(|q| self.collides(q, scene))
    }
}

/// A generated body-schema set opened for truth queries: `body.ron` and `poses.csv`.
#[derive(Debug, Clone)]
pub struct BodySet {
    dir: PathBuf,
    truth: BodyTruth,
    names: BTreeMap<String, usize>,
    poses: Vec<Vec<f64>>,
}

impl BodySet {
    /// Opens the set at `dir`.
    ///
    /// # Errors
    /// Missing or malformed `body.ron` / `poses.csv`, naming the file and line.
    pub fn open(dir: &Path) -> Result<BodySet, BodyError> {
        let wp = dir.join("body.ron");
        let text = std::fs::read_to_string(&wp).map_err(|source| BodyError::Read {
            path: wp.clone(),
            source,
        })?;
        let world: BodyWorld = ron::from_str(&text).map_err(|e| BodyError::BadWorld {
            path: wp.clone(),
            msg: e.to_string(),
        })?;
        world.validate().map_err(|msg| BodyError::BadWorld {
            path: wp.clone(),
            msg,
        })?;
        let pp = dir.join("poses.csv");
        let text = std::fs::read_to_string(&pp).map_err(|source| BodyError::Read {
            path: pp.clone(),
            source,
        })?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let expected: Vec<&str> = std::iter::once("image").chain(JOINT_NAMES).collect();
        if header != expected {
            return Err(BodyError::BadLine {
                path: pp,
                line: 1,
                msg: format!("header {header:?} is not {expected:?}"),
            });
        }
        let (mut names, mut poses) = (BTreeMap::new(), Vec::new());
        for (k, line) in lines.enumerate() {
            let bad = |msg: String| BodyError::BadLine {
                path: pp.clone(),
                line: k + 2,
                msg,
            };
            let mut f = line.split(',');
            let name = f.next().unwrap_or("").to_string();
            let q: Vec<f64> = f
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|_| bad(format!("`{v}` is not a number")))
                })
                .collect::<Result<_, _>>()?;
            if q.len() != 3 {
                return Err(bad(format!("expected 3 joint values, found {}", q.len())));
            }
            if names.insert(name.clone(), poses.len()).is_some() {
                return Err(bad(format!("duplicate image `{name}`")));
            }
            poses.push(q);
        }
        Ok(BodySet {
            dir: dir.to_path_buf(),
            truth: BodyTruth::new(&world),
            names,
            poses,
        })
    }

    /// The geometric truth.
    pub fn truth(&self) -> &BodyTruth {
        &self.truth
    }

    /// The world.
    pub fn world(&self) -> &BodyWorld {
        self.truth.world()
    }

    /// All poses, in `poses.csv` order (the image-name order of the set).
    pub fn poses(&self) -> &[Vec<f64>] {
        &self.poses
    }

    /// The pose of image `name`.
    ///
    /// # Errors
    /// [`BodyError::UnknownImage`].
    pub fn pose(&self, name: &str) -> Result<&[f64], BodyError> {
        self.names
            .get(name)
            .map(|&i| self.poses[i].as_slice())
            .ok_or_else(|| BodyError::UnknownImage {
                set: self.dir.clone(),
                name: name.to_string(),
            })
    }

    /// Scene index by name.
    ///
    /// # Errors
    /// [`BodyError::UnknownScene`] listing the world's scenes.
    pub fn scene(&self, name: &str) -> Result<usize, BodyError> {
        self.world()
            .scenes
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| BodyError::UnknownScene {
                name: name.to_string(),
                available: self.world().scenes.iter().map(|s| s.name.clone()).collect(),
            })
    }
}
