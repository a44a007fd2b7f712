//! # visual_roadmap
//!
//! Motion planning on visual manifolds (M. Seetha Ramaiah, "Motion Planning on Visual
//! Manifolds", IIT Kanpur 2018): a *visual roadmap* is a k-nearest-neighbour graph whose
//! nodes are images of a robot or an avatar in sampled configurations. Planning happens on
//! the graph of images, with no kinematic model.
//!
//! This crate is the engine-agnostic core. Data flows one way:
//!
//! ```text
//! image set ──> representation (metric) ──> k-NN graph ──> baked roadmap file
//!  imageset        repr                      knn, graph      roadmap
//! ```
//!
//! The Bevy plugin (`bevy_visual_roadmap`) and the `roadmap` tool are thin layers over it.

pub mod atlas;
pub mod bake;
pub mod collision;
pub mod export;
pub mod features;
pub mod graph;
pub mod idle;
pub mod imageset;
pub mod io;
pub mod knn;
pub mod local_planner;
pub mod matrix;
pub mod planning;
pub mod repr;
pub mod roadmap;
pub mod semantics;

pub use graph::{Graph, NodeId, NodeMask};

// The README's Rust example is compiled as a doctest so it stays true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
