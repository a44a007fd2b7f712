//! # visual_roadmap
//!
//! Motion planning on visual manifolds (M. Seetha Ramaiah, "Motion Planning on Visual
//! Manifolds", IIT Kanpur 2018): a *visual roadmap* is a k-nearest-neighbour graph whose
//! nodes are images of a robot or an avatar in sampled configurations. Planning happens on
//! the graph of images, with no kinematic model.
//!
//! This crate is the engine-agnostic core. Data flows one way, stage by stage, and the
//! modules are declared in that order:
//!
//! ```text
//! stage                    modules
//! image set                imageset, matrix, io
//!    ▼
//! metric kernels           kernels
//!    ▼
//! representations          features, repr
//!    ▼
//! k-NN                     knn
//!    ▼
//! graph                    graph
//!    ▼
//! semantics | collision    semantics | collision, local_planner | manifold
//!    ▼
//! idle | planning          idle (on semantics), eye_head | planning (on collision)
//!    ▼
//! baked roadmap            bake, roadmap, atlas, export
//!    ▼
//! body schema              reach (on planning, collision's self-contact, roadmap)
//! ```
//!
//! - [`imageset`]: the image-set reader (views, `poses.csv` with the pose metric and angle
//!   helpers in [`imageset::pose`], exemplars, scenes) and pixel decoding.
//! - [`io`]: atomic file writes (every output of the crate goes through it).
//! - [`matrix`]: dense row-major `u8` / `f32` rows, one per image: the storage every stage
//!   passes on.
//! - [`kernels`]: the [`kernels::Metric`] trait and the SIMD distance kernels, chosen per CPU.
//! - [`features`]: Shi-Tomasi corners, per-link segmentation and tracked points of robot
//!   images.
//! - [`repr`]: representations and their metrics (pixels, random projection, pose, ITP,
//!   ST-H, weighted combinations), named by a [`repr::MetricSpec`].
//! - [`knn`]: exact and approximate k-nearest-neighbour lists under any metric.
//! - [`graph`]: the roadmap graph (CSR), node masks, shortest paths, components; the plain
//!   data structure the k-NN lists are written into.
//! - [`collision`]: run-length foreground masks, obstacles and free space, the
//!   [`collision::LocalPlanner`] trait.
//! - [`local_planner`]: the LTS, JNST and ITP local planners testing roadmap edges.
//! - [`semantics`]: gaze categories of every image, learned from exemplars.
//! - `manifold` (Cargo feature `manifold`, on by default): Isomap embeddings of a roadmap's
//!   graph, residual variance and the intrinsic dimension of its images. The workspace's
//!   plugin and examples build the core without it, so a game never compiles its linear
//!   algebra (faer, pulp).
//! - [`idle`]: idle head motion: the behaviour model and per-avatar cursors.
//! - [`eye_head`]: eye-head coordination: a gaze split over the eyes, the head and the chain
//!   below it (propensity, eyes leading, the vestibulo-ocular reflex, soft limits, lids).
//! - [`planning`]: start / goal endpoints, lazy shortest paths, dynamic obstacles, rendering.
//! - [`bake`]: the pipeline from an image set to a baked roadmap.
//! - [`roadmap`]: the baked roadmap file (`*.roadmap.ron`).
//! - [`atlas`]: the flip-book atlas of a roadmap's images (layout format and writer).
//! - [`export`]: what the tools read off a baked roadmap: backgrounds, obstacles under the
//!   collision policy, edge / free-space CSV, query-image endpoints, local planners.
//! - [`reach`]: the body schema (thesis ch. 5): the body learned from an agent's own images,
//!   self-contact removal, and reaching to a desired hand (or arm) image.
//!
//! The Bevy plugin (`bevy_visual_roadmap`) and the `roadmap` tool are thin layers over it.
//! `tests/architecture.rs` fails if two modules, or two files of one module, import each
//! other in a circle.

// The stages, in the order of the diagram above.
pub mod imageset;
pub mod io;
pub mod matrix;

pub mod kernels;

pub mod features;
pub mod repr;

pub mod knn;

pub mod graph;

pub mod collision;
pub mod local_planner;
#[cfg(feature = "manifold")]
pub mod manifold;
pub mod semantics;

pub mod eye_head;
pub mod idle;
pub mod planning;

pub mod atlas;
pub mod bake;
pub mod export;
pub mod roadmap;

pub mod reach;

pub use graph::{Graph, NodeId, NodeMask};

// The README's Rust example is compiled as a doctest so it stays true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

// The eye-head page's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../docs/eye-head.md")]
struct EyeHeadDoctests;
