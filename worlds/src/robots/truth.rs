//! Ground truth on a generated robot set: the collision tests of one configuration, the
//! gold-standard edge checker (interpolate joints at 1 degree, test every pose; thesis
//! "Gold Standard Local Planner") and the path checker.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::RobotError;
use super::render::Renderer;
use super::world::World;

/// Which collision test the checkers apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CheckMode {
    /// Exact workspace geometry (capsules / boxes against obstacles).
    Geometric,
    /// Exact robot mask AND obstacle mask, colliding only when they overlap in every view.
    Image,
}

/// Verdict of the gold-standard edge checker.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeVerdict {
    /// Interpolated configurations tested (both ends included).
    pub poses_tested: usize,
    /// Index (0 = start) and configuration of the first colliding pose, if any.
    pub first_collision: Option<(usize, Vec<f64>)>,
}

impl EdgeVerdict {
    /// Whether the whole motion is collision-free.
    pub fn safe(&self) -> bool {
        self.first_collision.is_none()
    }
}

/// Verdict of the path checker.
#[derive(Debug, Clone, PartialEq)]
pub struct PathVerdict {
    /// Waypoints (image names) that collide themselves.
    pub colliding_nodes: Vec<String>,
    /// Consecutive pairs whose interpolated motion collides (from, to, first colliding step).
    pub bad_edges: Vec<(String, String, usize)>,
    /// Edges checked.
    pub edges: usize,
}

impl PathVerdict {
    /// Whether the path is collision-free, nodes and edges.
    pub fn safe(&self) -> bool {
        self.colliding_nodes.is_empty() && self.bad_edges.is_empty()
    }
}

/// A generated robot set opened for ground-truth queries: its `world.ron`, its poses and a
/// prepared renderer. Cheap queries, safe to share between threads (`&self`).
#[derive(Clone)]
pub struct TruthSet {
    dir: PathBuf,
    renderer: Renderer,
    names: BTreeMap<String, usize>,
    poses: Vec<Vec<f64>>,
}

impl std::fmt::Debug for TruthSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TruthSet")
            .field("dir", &self.dir)
            .field("renderer", &self.renderer)
            .field("poses", &self.poses.len())
            .finish()
    }
}

impl TruthSet {
    /// Opens the set at `dir` (reads `world.ron` and `poses.csv`).
    ///
    /// # Errors
    /// Missing or malformed files, with the file and line.
    pub fn open(dir: &Path) -> Result<TruthSet, RobotError> {
        let world_path = dir.join("world.ron");
        let text = std::fs::read_to_string(&world_path).map_err(|source| RobotError::Read {
            path: world_path.clone(),
            source,
        })?;
        let world: World = ron::from_str(&text).map_err(|e| RobotError::BadWorld {
            path: world_path.clone(),
            msg: e.to_string(),
        })?;
        world.validate().map_err(|msg| RobotError::BadWorld {
            path: world_path.clone(),
            msg,
        })?;
        let poses_path = dir.join("poses.csv");
        let text = std::fs::read_to_string(&poses_path).map_err(|source| RobotError::Read {
            path: poses_path.clone(),
            source,
        })?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let expected: Vec<&str> = std::iter::once("image")
            .chain(world.joints.iter().map(|j| j.name.as_str()))
            .collect();
        if header != expected {
            return Err(RobotError::BadLine {
                path: poses_path,
                line: 1,
                msg: format!("header {header:?} does not match world.ron's joints {expected:?}"),
            });
        }
        let mut names = BTreeMap::new();
        let mut poses = Vec::new();
        for (k, line) in lines.enumerate() {
            let bad = |msg: String| RobotError::BadLine {
                path: poses_path.clone(),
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
            if q.len() != world.joints.len() {
                return Err(bad(format!(
                    "expected {} values, found {}",
                    world.joints.len(),
                    q.len()
                )));
            }
            if names.insert(name.clone(), poses.len()).is_some() {
                return Err(bad(format!("duplicate image `{name}`")));
            }
            poses.push(q);
        }
        Ok(TruthSet {
            dir: dir.to_path_buf(),
            renderer: Renderer::new(&world),
            names,
            poses,
        })
    }

    /// The world.
    pub fn world(&self) -> &World {
        self.renderer.world()
    }

    /// The prepared renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Scene index by name; `None` = the default scene (index 0).
    pub fn scene(&self, name: Option<&str>) -> Result<usize, RobotError> {
        match name {
            None => Ok(0),
            Some(n) => self
                .world()
                .scene_index(n)
                .ok_or_else(|| RobotError::UnknownScene {
                    name: n.to_string(),
                    available: self.world().scenes.iter().map(|s| s.name.clone()).collect(),
                }),
        }
    }

    /// The configuration of image `name` (as in `poses.csv`).
    pub fn pose(&self, name: &str) -> Result<&[f64], RobotError> {
        self.names
            .get(name)
            .map(|&i| self.poses[i].as_slice())
            .ok_or_else(|| RobotError::UnknownImage {
                set: self.dir.clone(),
                name: name.to_string(),
            })
    }

    /// All configurations, in `poses.csv` order.
    pub fn poses(&self) -> &[Vec<f64>] {
        &self.poses
    }

    /// Whether configuration `q` collides with scene `scene` under `mode`.
    pub fn collides(&self, q: &[f64], scene: usize, mode: CheckMode) -> bool {
        match mode {
            CheckMode::Geometric => self.renderer.collides_geometric(q, scene),
            CheckMode::Image => self.renderer.collides_image(q, scene),
        }
    }

    /// The gold-standard edge check: interpolates from `a` to `b` (shortest way round for
    /// fully rotating joints, linearly within limits otherwise) at each joint's `gold_step`
    /// (1 degree) and tests every pose, both ends included, stopping at the first collision.
    ///
    /// # Complexity
    /// O(n T) for n = max joint change / step and T the cost of one test (O(L O) geometric;
    /// O(link bounding-box pixels) planar image test).
    pub fn edge_check(&self, a: &[f64], b: &[f64], scene: usize, mode: CheckMode) -> EdgeVerdict {
        let steps = self.world().interpolate(a, b);
        let first = steps.iter().position(|q| self.collides(q, scene, mode));
        EdgeVerdict {
            poses_tested: first.map_or(steps.len(), |i| i + 1),
            first_collision: first.map(|i| (i, steps[i].clone())),
        }
    }

    /// Edge check between two images of the set, by name.
    pub fn edge_check_names(
        &self,
        from: &str,
        to: &str,
        scene: usize,
        mode: CheckMode,
    ) -> Result<EdgeVerdict, RobotError> {
        Ok(self.edge_check(self.pose(from)?, self.pose(to)?, scene, mode))
    }

    /// Checks a path of image names: every waypoint and every consecutive motion.
    pub fn path_check(
        &self,
        path: &[String],
        scene: usize,
        mode: CheckMode,
    ) -> Result<PathVerdict, RobotError> {
        let mut v = PathVerdict {
            colliding_nodes: Vec::new(),
            bad_edges: Vec::new(),
            edges: 0,
        };
        for n in path {
            if self.collides(self.pose(n)?, scene, mode) {
                v.colliding_nodes.push(n.clone());
            }
        }
        for w in path.windows(2) {
            v.edges += 1;
            if let Some((i, _)) = self
                .edge_check_names(&w[0], &w[1], scene, mode)?
                .first_collision
            {
                v.bad_edges.push((w[0].clone(), w[1].clone(), i));
            }
        }
        Ok(v)
    }
}

/// Reads a path file: a JSON array of image names, or one name per line (blank lines and
/// lines starting with `#` skipped).
pub fn read_path_file(path: &Path) -> Result<Vec<String>, RobotError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let t = text.trim_start();
    if t.starts_with('[') {
        return serde_json::from_str::<Vec<String>>(t).map_err(|e| RobotError::BadLine {
            path: path.to_path_buf(),
            line: e.line(),
            msg: format!(
                "{e}; expected a JSON array of image names like [\"00001.png\", \"00042.png\"]"
            ),
        });
    }
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect())
}
