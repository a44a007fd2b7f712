//! The baked roadmap: what `roadmap bake` writes and the plugin loads (`*.roadmap.ron`).
//!
//! A baked roadmap records everything needed at runtime without the images: per node the
//! image name and pose, the k-NN graph's edges with weights, and the parameters it was
//! baked with (so a bake can be repeated or compared). The file is RON text, versioned, after
//! a first line carrying the CRC-32 of every byte after it:
//!
//! ```text
//! // visual_roadmap crc32:1a2b3c4d
//! (
//!     format: "visual_roadmap",
//!     version: 2,
//!     image_set: "../assets/office/set",     // relative to the file's folder
//!     bake: (k: 10, metric: ..., builder: Exact, edges: (rule: Union), weights: Motion, ...),
//!     views: [(name: "head", width: 48, height: 48), ...],
//!     pose_params: [(name: "q1_deg", kind: Degrees, wraps: false, limits: Some((-165.0, 165.0))), ...],
//!     nodes: [(name: "00000.png", pose: [12.5, -3.0]), ...],
//!     edges: [(0, 17, 1234.5), ...],          // u < v, sorted
//! )
//! ```
//!
//! Same inputs and parameters give a byte-identical file; files are written atomically
//! (temporary file in the same folder, then renamed), and [`Roadmap::load`] validates
//! everything it reads, so a truncated, corrupted, wrong-version or hand-edited file gives a
//! [`RoadmapFileError`] naming the problem, never a panic: the checksum line first (any
//! change of the bytes after it is caught: CRC-32 detects every one-bit flip and every burst
//! of up to 32 bits), then unknown fields (each struct denies them, the error names the
//! nearest known one), then the contents (graph, poses, decoded masks).

use crate::collision::NodeMasks;
use crate::graph::{Graph, GraphError, NodeId};
use crate::imageset::PoseParam;
use crate::io::write_atomic;
use crate::semantics::Labels;
use base64::Engine;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The `format` tag every baked roadmap starts with.
pub const FORMAT_TAG: &str = "visual_roadmap";
/// The file version this build writes and reads.
pub const FORMAT_VERSION: u32 = 2;
/// The start of a baked roadmap's first line; the line is `// visual_roadmap crc32:` then the
/// CRC-32 (IEEE, as `crc32fast` computes it) of every byte after the line's `\n`, as eight
/// lowercase hex digits. A RON comment, so the file stays plain RON.
pub const CHECKSUM_PREFIX: &str = "// visual_roadmap crc32:";
/// The file extension (a double extension) the plugin's asset loader claims.
pub const FILE_EXTENSION: &str = "roadmap.ron";

/// One camera view of the image set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewInfo {
    /// The view's folder name under `images/` (`""` for a flat one-view set).
    pub name: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl From<&crate::imageset::View> for ViewInfo {
    /// The roadmap's record of an image set's view (name and size).
    fn from(v: &crate::imageset::View) -> ViewInfo {
        ViewInfo {
            name: v.name.clone(),
            width: v.width,
            height: v.height,
        }
    }
}

/// One node: an image (all views of one configuration) and its pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeRecord {
    /// The image file name, as in `images/<view>/`.
    pub name: String,
    /// Pose parameters in [`Roadmap::pose_params`] order (empty when the set has no poses).
    #[serde(default)]
    pub pose: Vec<f64>,
}

/// How the roadmap was baked: recorded in the file so a bake can be reproduced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BakeParams {
    /// Neighbours per node.
    pub k: usize,
    /// The metric (representation and distance) the graph was built with.
    pub metric: crate::repr::MetricSpec,
    /// Normalisation scales of the metric's terms (see [`crate::repr::MetricSpec`]), as
    /// measured at bake time.
    #[serde(default)]
    pub metric_scales: Vec<f64>,
    /// Which k-NN builder made the graph.
    pub builder: Builder,
    /// Whether a disconnected graph was accepted.
    #[serde(default)]
    pub allow_disconnected: bool,
    /// Which k-NN pairs became edges.
    #[serde(default)]
    pub edges: crate::knn::EdgeOptions,
    /// What the edge weights measure.
    #[serde(default)]
    pub weights: EdgeWeights,
}

/// What a roadmap's edge weights measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EdgeWeights {
    /// The bake metric's distance between the two images (pixels for a pixel metric):
    /// shortest paths minimise image change (geodesics of the image manifold).
    #[default]
    Image,
    /// Joint-space motion: the pose metric between the two nodes' poses (radians summed over
    /// angles, the short way round only for wrapping joints, plus the Euclidean norm of
    /// linear columns): shortest paths minimise motion.
    Motion,
}

/// The k-NN builder used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Builder {
    /// Exact brute-force k-NN (blocked, parallel).
    Exact,
    /// Approximate: candidates from a random projection, exact re-rank.
    Fast {
        /// Dimensions of the candidate projection.
        projection_dims: usize,
        /// Candidates re-ranked per node.
        candidates: usize,
        /// Seed of the projection.
        seed: u64,
    },
}

/// The serialised twin of [`Roadmap`]: exactly what the file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadmapFile {
    /// Always [`FORMAT_TAG`].
    pub format: String,
    /// [`FORMAT_VERSION`] when written by this build.
    pub version: u32,
    /// The image set the roadmap was baked from, relative to the file's folder, with `/`
    /// separators (or absolute when no relative path exists, e.g. another drive).
    pub image_set: String,
    /// Bake parameters.
    pub bake: BakeParams,
    /// Camera views, in the order their images are stitched.
    pub views: Vec<ViewInfo>,
    /// Pose parameter columns (empty when the set has no `poses.csv`).
    #[serde(default)]
    pub pose_params: Vec<PoseParam>,
    /// One record per node, in node-id order.
    pub nodes: Vec<NodeRecord>,
    /// Undirected edges `(u, v, weight)` with `u < v`, sorted.
    pub edges: Vec<(NodeId, NodeId, f32)>,
    /// Semantic labels (what each image looks at), learned from `exemplars.ron` at bake time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semantics: Option<Labels>,
    /// Per-node, per-view robot foreground masks (interval RLE) for collision tests without
    /// the images.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub masks: Option<MaskSection>,
}

/// Where the stored foreground masks came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MaskSource {
    /// The set's exact `masks/<view>/` images.
    Exact,
    /// Difference from `background/<view>.png` above the threshold.
    Background,
    /// Difference from the mean of the view's images above the threshold (thesis).
    MeanImage,
}

/// The stored masks: [`NodeMasks`] in their compact byte form, base64 in the RON text
/// (RON lists of runs would be ~6x larger and slower to parse).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskSection {
    /// Per view, where its masks came from.
    pub sources: Vec<MaskSource>,
    /// Foreground threshold used for the views not read from exact masks (per-channel
    /// absolute difference greater than this).
    pub threshold: u8,
    /// `NodeMasks::to_bytes`, base64 (standard alphabet, padded).
    pub data: String,
}

/// A loaded, validated roadmap. Two roadmaps are equal when everything they hold is (the
/// folder they were loaded from included).
#[derive(Debug, Clone, PartialEq)]
pub struct Roadmap {
    /// The file's contents except the edges (kept in [`Roadmap::graph`]).
    meta: RoadmapFile,
    graph: Graph,
    /// Poses flattened row-major (`n x pose_params.len()`), empty without poses.
    poses: Vec<f64>,
    /// The decoded masks (the file keeps their encoded form in `meta.masks`).
    masks: Option<std::sync::Arc<NodeMasks>>,
    /// The folder the file was loaded from, to resolve `image_set`.
    base_dir: Option<PathBuf>,
}

/// Problems reading or writing a baked roadmap.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RoadmapFileError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid RON for a roadmap (truncated, corrupted, edited).
    #[error(
        "{path}: not a valid baked roadmap at {position}: {message}. The file may be truncated or edited by hand; re-bake it with `roadmap bake`"
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// `line:column` of the problem.
        position: String,
        /// What the parser expected.
        message: String,
    },
    /// The `format` tag is not [`FORMAT_TAG`].
    #[error(
        "{path}: format is {found:?}, expected {FORMAT_TAG:?}: this is not a baked visual roadmap"
    )]
    WrongFormat {
        /// The file.
        path: PathBuf,
        /// The tag found.
        found: String,
    },
    /// A version this build cannot read.
    #[error(
        "{path}: roadmap file version {found}, this build reads version {FORMAT_VERSION}: re-bake it with this version of `roadmap bake`"
    )]
    WrongVersion {
        /// The file.
        path: PathBuf,
        /// The version found.
        found: u32,
    },
    /// The contents parse but are inconsistent.
    #[error("{path}: {what}. Re-bake the roadmap with `roadmap bake` instead of editing it")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field and value.
        what: String,
    },
    /// The checksum line is missing or does not match the bytes after it.
    #[error(
        "{path}: not a valid baked roadmap: {what}. The file is truncated, corrupted or edited by hand; re-bake it with `roadmap bake`"
    )]
    Checksum {
        /// The file.
        path: PathBuf,
        /// What does not match (the stated and the computed CRC-32, or the missing line).
        what: String,
    },
    /// A field (or enum variant) this version does not know (boxed: the error type stays
    /// small for every `Result` that carries it).
    #[error("{0}")]
    UnknownField(Box<UnknownField>),
    /// Serialising failed (should not happen for valid data).
    #[error("could not serialise the roadmap: {0}")]
    Serialize(String),
}

/// A field (or enum variant) of a roadmap file that this version does not know.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "{path}: not a valid baked roadmap at {position}: unknown {kind} `{found}`{outer}{hint}. Re-bake it with `roadmap bake` instead of editing it"
)]
pub struct UnknownField {
    /// The file.
    pub path: PathBuf,
    /// `line:column` of the field.
    pub position: String,
    /// `field` or `variant`.
    pub kind: &'static str,
    /// The name found.
    pub found: String,
    /// ` in <struct>` when known, else empty.
    pub outer: String,
    /// `; did you mean `x`?` naming the nearest known name, else empty.
    pub hint: String,
}

impl Roadmap {
    /// Builds a roadmap from its file contents, validating them. `path` is only used in error
    /// messages; `base_dir` is the folder `image_set` is relative to.
    pub fn from_file(
        mut file: RoadmapFile,
        path: &Path,
        base_dir: Option<PathBuf>,
    ) -> Result<Roadmap, RoadmapFileError> {
        let invalid = |what: String| RoadmapFileError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        if file.format != FORMAT_TAG {
            return Err(RoadmapFileError::WrongFormat {
                path: path.to_path_buf(),
                found: file.format,
            });
        }
        if file.version != FORMAT_VERSION {
            return Err(RoadmapFileError::WrongVersion {
                path: path.to_path_buf(),
                found: file.version,
            });
        }
        let n = file.nodes.len();
        if n == 0 {
            return Err(invalid("the roadmap has no nodes".into()));
        }
        if n > NodeId::MAX as usize {
            return Err(invalid(format!(
                "{n} nodes is more than the {} a roadmap supports",
                NodeId::MAX
            )));
        }
        if file.views.is_empty() {
            return Err(invalid("`views` is empty".into()));
        }
        for v in &file.views {
            if v.width == 0 || v.height == 0 {
                return Err(invalid(format!(
                    "view {:?} has size {}x{}",
                    v.name, v.width, v.height
                )));
            }
        }
        if file.bake.k == 0 {
            return Err(invalid("bake.k is 0".into()));
        }
        let p = file.pose_params.len();
        let mut poses = Vec::with_capacity(if p > 0 { n * p } else { 0 });
        let mut names = std::collections::HashSet::with_capacity(n);
        for (i, node) in file.nodes.iter().enumerate() {
            if !names.insert(node.name.as_str()) {
                return Err(invalid(format!(
                    "node {i} repeats the image name {:?}",
                    node.name
                )));
            }
            if p > 0 && node.pose.len() != p {
                return Err(invalid(format!(
                    "node {i} ({:?}) has {} pose values, pose_params lists {p}",
                    node.name,
                    node.pose.len()
                )));
            }
            if p == 0 && !node.pose.is_empty() {
                return Err(invalid(format!(
                    "node {i} ({:?}) has pose values but pose_params is empty",
                    node.name
                )));
            }
            if let Some(bad) = node.pose.iter().find(|v| !v.is_finite()) {
                return Err(invalid(format!(
                    "node {i} ({:?}) has a non-finite pose value {bad}",
                    node.name
                )));
            }
            poses.extend_from_slice(&node.pose);
        }
        for (i, &(u, v, _)) in file.edges.iter().enumerate() {
            if u >= v {
                return Err(invalid(format!(
                    "edge {i} is ({u}, {v}); edges must have u < v"
                )));
            }
        }
        if let Some(labels) = &file.semantics {
            labels
                .validate()
                .map_err(|e| invalid(format!("semantics: {e}")))?;
            if labels.len() != n {
                return Err(invalid(format!(
                    "semantics labels {} images, the roadmap has {n} nodes",
                    labels.len()
                )));
            }
        }
        let masks = match &file.masks {
            None => None,
            Some(section) => {
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(section.data.as_bytes())
                    .map_err(|e| invalid(format!("masks.data is not valid base64: {e}")))?;
                let m =
                    NodeMasks::from_bytes(&bytes).map_err(|e| invalid(format!("masks: {e}")))?;
                if m.node_count() != n {
                    return Err(invalid(format!(
                        "masks cover {} nodes, the roadmap has {n}",
                        m.node_count()
                    )));
                }
                let sizes: Vec<(u32, u32)> =
                    file.views.iter().map(|v| (v.width, v.height)).collect();
                if m.sizes() != &sizes[..] {
                    return Err(invalid(format!(
                        "masks are for views of sizes {:?}, the roadmap's views are {sizes:?}",
                        m.sizes()
                    )));
                }
                if section.sources.len() != sizes.len() {
                    return Err(invalid(format!(
                        "masks.sources names {} mask sources for the roadmap's {} views",
                        section.sources.len(),
                        sizes.len()
                    )));
                }
                Some(std::sync::Arc::new(m))
            }
        };
        let graph =
            Graph::from_edges(n, &file.edges).map_err(|e: GraphError| invalid(e.to_string()))?;
        if graph.edge_count() != file.edges.len() {
            return Err(invalid("`edges` lists the same edge twice".into()));
        }
        file.edges = Vec::new();
        for node in &mut file.nodes {
            node.pose = Vec::new();
        }
        Ok(Roadmap {
            meta: file,
            graph,
            poses,
            masks,
            base_dir,
        })
    }

    /// Parses and validates a file's whole text (checksum line included, see
    /// [`CHECKSUM_PREFIX`]). `path` names the source in errors and its folder is the one
    /// `image_set` is relative to.
    pub fn from_ron_str(text: &str, path: &Path) -> Result<Roadmap, RoadmapFileError> {
        Roadmap::from_bytes(text.as_bytes(), path)
    }

    /// Parses and validates a file's bytes: the checksum line, then UTF-8, then the RON
    /// (unknown fields are errors), then the contents ([`Roadmap::from_file`]). The
    /// entry point of the CLI, the plugin's asset loader and the fuzz target.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Roadmap, RoadmapFileError> {
        // An editor's UTF-8 byte-order mark before the checksum line is not part of the file.
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        let body = verified_body(bytes, path)?;
        let text = std::str::from_utf8(body).map_err(|e| RoadmapFileError::Parse {
            path: path.to_path_buf(),
            position: format!("byte {}", bytes.len() - body.len() + e.valid_up_to()),
            message: "the file is not UTF-8 text".into(),
        })?;
        let parsed = match parse_fast(text) {
            Some(f) => Ok(f),
            None => ron::from_str(text),
        };
        let file: RoadmapFile = match parsed {
            Ok(f) => f,
            Err(e) => {
                // A file of another version fails to parse here: say so rather than name a
                // field that version has and this one lacks.
                if let Some(err) = probe_version(text, path) {
                    return Err(err);
                }
                return Err(parse_error(e, path, 1));
            }
        };
        let base = path.parent().map(|p| {
            if p.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                p.to_path_buf()
            }
        });
        Roadmap::from_file(file, path, base)
    }

    /// Reads and validates a baked roadmap file ([`Roadmap::from_bytes`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Roadmap, RoadmapFileError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| RoadmapFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Roadmap::from_bytes(&bytes, path)
    }

    /// The file contents (edges included) for writing.
    pub fn to_file(&self) -> RoadmapFile {
        let mut file = self.meta.clone();
        let p = file.pose_params.len();
        if p > 0 {
            for (i, node) in file.nodes.iter_mut().enumerate() {
                node.pose = self.poses[i * p..(i + 1) * p].to_vec();
            }
        }
        file.edges = self.graph.edges().collect();
        file
    }

    /// The text of the file (deterministic): the checksum line, then the RON.
    pub fn to_ron_string(&self) -> Result<String, RoadmapFileError> {
        let config = ron::ser::PrettyConfig::new()
            .depth_limit(2)
            .new_line("\n".to_string())
            .indentor("  ".to_string());
        let mut s = ron::ser::to_string_pretty(&self.to_file(), config)
            .map_err(|e| RoadmapFileError::Serialize(e.to_string()))?;
        s.push('\n');
        Ok(seal(&s))
    }

    /// Writes the file atomically: a temporary file in the same folder, then a rename, so a
    /// reader never sees a half-written roadmap.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), RoadmapFileError> {
        let path = path.as_ref();
        let text = self.to_ron_string()?;
        write_atomic(path, text.as_bytes()).map_err(|source| RoadmapFileError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.meta.nodes.len()
    }

    /// Whether the roadmap has no nodes (never true for a loaded one).
    pub fn is_empty(&self) -> bool {
        self.meta.nodes.is_empty()
    }

    /// Image name of node `u`.
    pub fn name(&self, u: NodeId) -> &str {
        &self.meta.nodes[u as usize].name
    }

    /// Node with image name `name`, if any. O(n).
    pub fn node_named(&self, name: &str) -> Option<NodeId> {
        self.meta
            .nodes
            .iter()
            .position(|n| n.name == name)
            .map(|i| i as NodeId)
    }

    /// The camera views.
    pub fn views(&self) -> &[ViewInfo] {
        &self.meta.views
    }

    /// The pose parameters (empty without poses).
    pub fn pose_params(&self) -> &[PoseParam] {
        &self.meta.pose_params
    }

    /// Pose of node `u` (empty without poses).
    pub fn pose(&self, u: NodeId) -> &[f64] {
        let p = self.meta.pose_params.len();
        &self.poses[u as usize * p..(u as usize + 1) * p]
    }

    /// All poses, row-major `n x pose_params().len()` (empty without poses).
    pub fn poses(&self) -> Option<&[f64]> {
        (!self.meta.pose_params.is_empty()).then_some(&self.poses[..])
    }

    /// The bake parameters.
    pub fn bake_params(&self) -> &BakeParams {
        &self.meta.bake
    }

    /// The semantic labels, when the set had exemplars.
    pub fn semantics(&self) -> Option<&Labels> {
        self.meta.semantics.as_ref()
    }

    /// Attaches semantic labels (one per node).
    pub fn set_semantics(&mut self, labels: Labels) -> Result<(), RoadmapFileError> {
        if labels.len() != self.len() {
            return Err(RoadmapFileError::Invalid {
                path: PathBuf::from("<new roadmap>"),
                what: format!(
                    "semantics labels {} images, the roadmap has {} nodes",
                    labels.len(),
                    self.len()
                ),
            });
        }
        self.meta.semantics = Some(labels);
        Ok(())
    }

    /// The robot foreground masks, when baked with them.
    pub fn masks(&self) -> Option<&std::sync::Arc<NodeMasks>> {
        self.masks.as_ref()
    }

    /// Where each view's masks came from, and the threshold.
    pub fn mask_info(&self) -> Option<(&[MaskSource], u8)> {
        self.meta
            .masks
            .as_ref()
            .map(|m| (&m.sources[..], m.threshold))
    }

    /// Attaches foreground masks (one list of per-view masks per node).
    pub fn set_masks(
        &mut self,
        masks: NodeMasks,
        sources: Vec<MaskSource>,
        threshold: u8,
    ) -> Result<(), RoadmapFileError> {
        let bad = |what: String| RoadmapFileError::Invalid {
            path: PathBuf::from("<new roadmap>"),
            what,
        };
        if masks.node_count() != self.len() || sources.len() != self.views().len() {
            return Err(bad(format!(
                "masks for {} nodes x {} views, the roadmap has {} x {}",
                masks.node_count(),
                sources.len(),
                self.len(),
                self.views().len()
            )));
        }
        let data = base64::engine::general_purpose::STANDARD.encode(masks.to_bytes());
        self.meta.masks = Some(MaskSection {
            sources,
            threshold,
            data,
        });
        self.masks = Some(std::sync::Arc::new(masks));
        Ok(())
    }

    /// The image-set path as written in the file.
    pub fn image_set_ref(&self) -> &str {
        &self.meta.image_set
    }

    /// The image-set folder resolved against the file's folder.
    pub fn image_set_path(&self) -> PathBuf {
        let p = PathBuf::from(&self.meta.image_set);
        match &self.base_dir {
            Some(base) if p.is_relative() => base.join(p),
            _ => p,
        }
    }

    /// Assembles a roadmap from bake results (the bake pipeline's constructor).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        image_set: String,
        bake: BakeParams,
        views: Vec<ViewInfo>,
        pose_params: Vec<PoseParam>,
        names: Vec<String>,
        poses: Option<&[f64]>,
        graph: Graph,
    ) -> Result<Roadmap, RoadmapFileError> {
        let p = pose_params.len();
        let nodes = names
            .into_iter()
            .enumerate()
            .map(|(i, name)| NodeRecord {
                name,
                pose: poses
                    .map(|ps| ps[i * p..(i + 1) * p].to_vec())
                    .unwrap_or_default(),
            })
            .collect();
        let edges = graph.edges().collect();
        let file = RoadmapFile {
            format: FORMAT_TAG.into(),
            version: FORMAT_VERSION,
            image_set,
            bake,
            views,
            pose_params,
            nodes,
            edges,
            semantics: None,
            masks: None,
        };
        Roadmap::from_file(file, Path::new("<new roadmap>"), None)
    }
}

/// `body` (RON text of a [`RoadmapFile`]) preceded by its checksum line: the bytes
/// [`Roadmap::save`] writes. For tools that generate roadmap files themselves; a file edited
/// by hand no longer loads until it is sealed again.
pub fn seal(body: &str) -> String {
    format!(
        "{CHECKSUM_PREFIX}{:08x}\n{body}",
        crc32fast::hash(body.as_bytes())
    )
}

/// The bytes after a valid checksum line, or why there is none.
fn verified_body<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a [u8], RoadmapFileError> {
    let bad = |what: String| RoadmapFileError::Checksum {
        path: path.to_path_buf(),
        what,
    };
    let prefix = CHECKSUM_PREFIX.as_bytes();
    let Some(rest) = bytes.strip_prefix(prefix) else {
        // No checksum line: an older file, another format, or a damaged first line. The
        // version error is the most useful one when the RON says which.
        if let Some(text) = std::str::from_utf8(bytes).ok()
            && let Some(err) = probe_version(text, path)
        {
            return Err(err);
        }
        if bytes.iter().take(prefix.len()).all(|b| b.is_ascii()) && !bytes.is_empty() {
            let first = String::from_utf8_lossy(&bytes[..bytes.len().min(40)]).into_owned();
            let first = first.lines().next().unwrap_or("").to_string();
            return Err(bad(format!(
                "the first line should be `{CHECKSUM_PREFIX}<8 hex digits>`, it is {first:?}"
            )));
        }
        return Err(bad(format!(
            "the file does not start with `{CHECKSUM_PREFIX}` (it is empty or not text)"
        )));
    };
    let hex = rest.get(..8).filter(|h| {
        h.iter()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(b))
    });
    let (Some(hex), Some(b'\n')) = (hex, rest.get(8)) else {
        return Err(bad(format!(
            "the checksum line must be `{CHECKSUM_PREFIX}` then 8 lowercase hex digits and a line end"
        )));
    };
    let stated = u32::from_str_radix(std::str::from_utf8(hex).unwrap_or("x"), 16)
        .map_err(|_| bad("the checksum is not hexadecimal".into()))?;
    let body = &rest[9..];
    let computed = crc32fast::hash(body);
    if stated != computed {
        return Err(bad(format!(
            "its checksum line states CRC-32 {stated:08x}, its contents have {computed:08x}"
        )));
    }
    Ok(body)
}

/// The layout [`Roadmap::to_ron_string`] writes for the two big lists, one item per line.
const NODES_OPEN: &str = "\n  nodes: [\n";
const EDGES_OPEN: &str = "  ],\n  edges: [\n";
const LIST_CLOSE: &str = "  ],\n";
/// The masks section and its data field, as [`Roadmap::to_ron_string`] writes them.
const MASKS_OPEN: &str = "  masks: Some((\n";
const DATA_OPEN: &str = "\n    data: \"";

/// Parses the file as the full RON parse would, several times faster: `nodes` and `edges`
/// (nearly all of a roadmap's text) are read line by line in the exact layout this build
/// writes, the rest by ron. `None` whenever anything differs from that layout (names with
/// escapes, other spacing, an empty list, ...): the caller then parses the whole text with
/// ron, so results and errors are always ron's.
fn parse_fast(text: &str) -> Option<RoadmapFile> {
    let ns = text.find(NODES_OPEN)? + NODES_OPEN.len();
    let ne = ns + text[ns..].find(EDGES_OPEN)?;
    let es = ne + EDGES_OPEN.len();
    let ee = es + text[es..].find(LIST_CLOSE)?;
    let mut nodes = Vec::new();
    for line in text[ns..ne].lines() {
        let rest = line.strip_prefix("    (name: \"")?;
        let (name, rest) = rest.split_once('"')?;
        if name.contains('\\') || name.chars().any(char::is_control) {
            return None;
        }
        let list = rest.strip_prefix(", pose: [")?.strip_suffix("]),")?;
        let pose = if list.is_empty() {
            Vec::new()
        } else {
            list.split(", ")
                .map(parse_number::<f64>)
                .collect::<Option<Vec<_>>>()?
        };
        nodes.push(NodeRecord {
            name: name.to_string(),
            pose,
        });
    }
    let mut edges = Vec::new();
    for line in text[es..ee].lines() {
        let inner = line.strip_prefix("    (")?.strip_suffix("),")?;
        let (u, rest) = inner.split_once(", ")?;
        let (v, w) = rest.split_once(", ")?;
        let w = parse_number::<f32>(w)?;
        edges.push((parse_id(u)?, parse_id(v)?, w));
    }
    // The masks' base64 string (about a third of a robot roadmap's text): taken as it is
    // when it holds base64 characters only (nothing ron would unescape).
    let tail = &text[ee + LIST_CLOSE.len()..];
    let mut data = None;
    let mut after = tail;
    let mut before = "";
    if let Some(ms) = tail.find(MASKS_OPEN) {
        let ds = ms + tail[ms..].find(DATA_OPEN)? + DATA_OPEN.len();
        let de = ds + tail[ds..].find('"')?;
        let b64 = &tail[ds..de];
        if !b64
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'+' | b'/' | b'='))
        {
            return None;
        }
        data = Some(b64);
        before = &tail[..ds];
        after = &tail[de..];
    }
    let mut rest = String::with_capacity(text.len() - (ee - ns) - data.map_or(0, str::len) + 32);
    rest.push_str(&text[..ns - 2]);
    rest.push_str("[],\n  edges: [],\n");
    if data.is_some() {
        rest.push_str(before);
    }
    rest.push_str(after);
    let mut file: RoadmapFile = ron::from_str(&rest).ok()?;
    if !file.nodes.is_empty() || !file.edges.is_empty() {
        return None;
    }
    match (data, file.masks.as_mut()) {
        (Some(d), Some(m)) if m.data.is_empty() => m.data = d.to_string(),
        (None, _) => {}
        _ => return None,
    }
    file.nodes = nodes;
    file.edges = edges;
    Some(file)
}

/// A node id as ron writes it (decimal digits only, in range); `None` sends the file to the
/// full parse.
#[inline]
fn parse_id(s: &str) -> Option<NodeId> {
    if s.is_empty() || s.len() > 10 {
        return None;
    }
    let mut v: u64 = 0;
    for b in s.bytes() {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u64::from(b - b'0');
    }
    NodeId::try_from(v).ok()
}

/// A number as ron writes it: digits, sign, point, exponent only (so `inf`, `NaN`, `_`
/// separators and the like go to the full parse).
fn parse_number<T: std::str::FromStr>(s: &str) -> Option<T> {
    if s.is_empty()
        || !s
            .bytes()
            .all(|b| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E'))
    {
        return None;
    }
    s.parse().ok()
}

/// Reads only `format` and `version` (every other field ignored); the error to report when
/// they are not this build's, `None` when they are or cannot be read.
fn probe_version(text: &str, path: &Path) -> Option<RoadmapFileError> {
    #[derive(Deserialize)]
    struct Probe {
        format: String,
        version: u32,
    }
    let p: Probe = ron::from_str(text).ok()?;
    if p.format != FORMAT_TAG {
        return Some(RoadmapFileError::WrongFormat {
            path: path.to_path_buf(),
            found: p.format,
        });
    }
    (p.version != FORMAT_VERSION).then(|| RoadmapFileError::WrongVersion {
        path: path.to_path_buf(),
        found: p.version,
    })
}

/// Maps ron's error to ours; `line_offset` lines precede the parsed text in the file.
fn parse_error(e: ron::error::SpannedError, path: &Path, line_offset: usize) -> RoadmapFileError {
    let position = format!("{}:{}", e.span.start.line + line_offset, e.span.start.col);
    let unknown = |kind, found: &str, expected: &[&str], outer: &Option<String>| {
        let hint = nearest(found, expected)
            .map(|n| format!("; did you mean `{n}`?"))
            .unwrap_or_else(|| {
                if expected.is_empty() {
                    String::new()
                } else {
                    format!("; known: {}", expected.join(", "))
                }
            });
        RoadmapFileError::UnknownField(Box::new(UnknownField {
            path: path.to_path_buf(),
            position: position.clone(),
            kind,
            found: found.to_string(),
            outer: outer
                .as_ref()
                .map(|o| format!(" in `{o}`"))
                .unwrap_or_default(),
            hint,
        }))
    };
    match &e.code {
        ron::Error::NoSuchStructField {
            expected,
            found,
            outer,
        } => unknown("field", found, expected, outer),
        ron::Error::NoSuchEnumVariant {
            expected,
            found,
            outer,
        } => unknown("variant", found, expected, outer),
        code => RoadmapFileError::Parse {
            path: path.to_path_buf(),
            position,
            message: code.to_string(),
        },
    }
}

/// The name in `known` nearest to `found` by edit distance, when it is close (at most a
/// third of the longer name's characters differ).
fn nearest<'a>(found: &str, known: &[&'a str]) -> Option<&'a str> {
    let d = |a: &str, b: &str| {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, &cb) in b.iter().enumerate() {
                let cur = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
                prev = cur;
            }
        }
        row[b.len()]
    };
    known
        .iter()
        .map(|k| (d(found, k), *k))
        .min()
        .filter(|&(dist, k)| dist * 2 <= found.chars().count().max(k.chars().count()))
        .map(|(_, k)| k)
}

/// `target` relative to the folder `from_dir`, with `/` separators; absolute `target` when
/// there is no relative path (different roots).
pub fn relative_path(target: &Path, from_dir: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (t, f) = (abs(target), abs(from_dir));
    let tc: Vec<_> = t.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return t.to_string_lossy().replace('\\', "/");
    }
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), fc.len() - common).collect();
    parts.extend(
        tc[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    if parts.is_empty() {
        ".".into()
    } else {
        parts.join("/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(text: &str) -> &str {
        &text[text.find('\n').unwrap() + 1..]
    }

    #[test]
    fn fast_parse_equals_the_full_ron_parse() {
        // The bundled roadmaps (office: two views, semantics; arm3: poses, masks).
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        for f in [
            "assets/office/office.roadmap.ron",
            "assets/robots/arm3.roadmap.ron",
        ] {
            let text = std::fs::read_to_string(root.join(f)).unwrap();
            let fast = parse_fast(body(&text)).expect(f);
            let full: RoadmapFile = ron::from_str(body(&text)).unwrap();
            assert_eq!(fast, full, "{f}");
        }
        // Layouts the fast path does not take fall back (same result through from_bytes).
        let g = Graph::from_edges(2, &[(0, 1, 0.5)]).unwrap();
        let bake = BakeParams {
            k: 1,
            metric: crate::repr::MetricSpec::Pose { params: vec![] },
            metric_scales: vec![],
            builder: Builder::Exact,
            allow_disconnected: false,
            edges: Default::default(),
            weights: Default::default(),
        };
        let views = vec![ViewInfo {
            name: "v".into(),
            width: 2,
            height: 2,
        }];
        let names = vec!["a \"quoted\".png".to_string(), "b.png".to_string()];
        let r = Roadmap::new("s".into(), bake, views, vec![], names, None, g).unwrap();
        let text = r.to_ron_string().unwrap();
        assert!(parse_fast(body(&text)).is_none());
        let back = Roadmap::from_bytes(text.as_bytes(), Path::new("x.roadmap.ron")).unwrap();
        assert_eq!(back.name(0), "a \"quoted\".png");
        assert_eq!(back.graph(), r.graph());
    }
}
