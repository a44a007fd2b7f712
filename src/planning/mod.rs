//! Planning on the free roadmap (thesis ch. 4 "Start and Goal States", "Static Obstacle
//! Avoidance", "Dynamic Obstacle Avoidance"): resolving start and goal [`Endpoint`]s, shortest
//! paths with lazy edge checking by a [`LocalPlanner`](crate::collision::LocalPlanner), moving
//! obstacles with a stepping API, and rendering paths as the thesis's figures do.
//!
//! ```text
//!  Endpoint ──resolve──> seeds ──bidirectional Dijkstra on free nodes──> path
//!                                     ^                                  │ check unknown
//!                                     └──── drop unsafe edges (cache) <──┘ edges (Lazy PRM)
//! ```

pub mod dynamic;
pub mod edge_cache;
pub mod endpoint;
pub mod planner;
pub mod render;
pub mod search;
pub mod shortcut;

pub use dynamic::{DynamicPlanner, StepEvent};
pub use endpoint::{Endpoint, ImageEndpoint};
pub use planner::{
    EdgeCache, GoalPolicy, PlanNote, PlannedPath, Planner, StartPolicy, default_start_slack_px,
    nearest_free_node,
};
pub use render::render_path;
pub use search::{SearchSpace, Strategy};
pub use shortcut::{ShortcutMode, ShortcutOptions, ShortcutReport};

use crate::collision::CollisionError;
use crate::graph::NodeId;
use thiserror::Error;

/// Why a plan could not be made (printed by `roadmap plan`).
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// A node id beyond the roadmap.
    #[error("node {node} does not exist: the roadmap has {n} nodes (valid: 0..{n})")]
    UnknownNode {
        /// The node given.
        node: NodeId,
        /// Number of roadmap nodes.
        n: usize,
    },
    /// The start configuration collides with an obstacle (only under
    /// [`StartPolicy::Reject`]; by default the start is where the robot is and is linked to
    /// the roadmap whatever its image overlaps).
    #[error("the start is in collision{}: it overlaps an obstacle in every view; move the start or the obstacle", at(*node))]
    StartInCollision {
        /// The start node, when the start is a node.
        node: Option<NodeId>,
    },
    /// The goal configuration collides with an obstacle: its image overlaps the obstacles'
    /// in every view (`overlap_px`, per view, says by how much), so the image test removes
    /// it. `nearest_free` offers the nearest free node ([`GoalPolicy::NearestFree`] plans to
    /// it).
    #[error(
        "the goal is in collision{}: its image overlaps an obstacle in every view ({} px per view){}; choose another goal, plan to the nearest free node (roadmap plan --nearest-free-goal), or wait until it frees",
        at(*node),
        px_list(overlap_px),
        nearest(*nearest_free)
    )]
    GoalInCollision {
        /// The goal node, when the goal is a node.
        node: Option<NodeId>,
        /// Pixels the goal's image shares with the obstacles, per view (empty when unknown).
        overlap_px: Vec<u64>,
        /// The nearest free node (by the pose metric when the roadmap has poses, else by the
        /// image distances of a query image or the roadmap's graph distance), if any.
        nearest_free: Option<NodeId>,
    },
    /// Start and goal are free but no path of free nodes and safe edges joins them.
    #[error(
        "no free path from node {from} to node {to}: the obstacles cut the roadmap between them (or the roadmap is too sparse there; bake with more images or a larger k)"
    )]
    NoFreePath {
        /// The start node.
        from: NodeId,
        /// The goal node.
        to: NodeId,
    },
    /// An endpoint (a query image, or a start the image test rejects) could not be linked to
    /// any free node by a safe edge.
    #[error(
        "the {which} could not be linked to the roadmap: none of the {tried} nearest free nodes tried is reachable by a safe edge"
    )]
    NotConnected {
        /// `"start"` or `"goal"`.
        which: &'static str,
        /// Free nodes tried (by image distance, graph distance or pose, as the endpoint
        /// allows; each counted once).
        tried: usize,
    },
    /// A pose endpoint was given but the roadmap has no poses.
    #[error(
        "a pose was given but the roadmap has no poses (the image set had no poses.csv); give the endpoint as a node or an image"
    )]
    NoPoses,
    /// A pose endpoint has the wrong number of parameters.
    #[error(
        "the pose has {got} value(s) but the roadmap's poses have {expected} parameter(s) ({names})"
    )]
    PoseLength {
        /// Pose parameters of the roadmap.
        expected: usize,
        /// Values given.
        got: usize,
        /// The parameters' names, comma-separated.
        names: String,
    },
    /// A pose value is not finite.
    #[error("pose parameter {index} is {value}; pose values must be finite numbers")]
    BadPose {
        /// The parameter's index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// An image endpoint's distance list does not cover every node.
    #[error(
        "the image endpoint has {got} distance(s) but the roadmap has {expected} nodes; compute one distance per node"
    )]
    DistanceCount {
        /// Number of roadmap nodes.
        expected: usize,
        /// Distances given.
        got: usize,
    },
    /// The node masks do not cover the graph's nodes.
    #[error(
        "the node masks cover {masks} nodes but the graph has {nodes}; they must come from the same baked roadmap"
    )]
    MaskCount {
        /// Nodes the masks cover.
        masks: usize,
        /// Nodes of the graph.
        nodes: usize,
    },
    /// Image endpoints and obstacle tests need the roadmap's per-node masks.
    #[error(
        "this query needs the roadmap's per-node foreground masks, which this roadmap lacks; re-bake with masks"
    )]
    NoNodeMasks,
    /// An obstacle or mask does not fit the roadmap.
    #[error(transparent)]
    Collision(#[from] CollisionError),
}

fn px_list(px: &[u64]) -> String {
    if px.is_empty() {
        return "?".into();
    }
    px.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
}

fn nearest(node: Option<NodeId>) -> String {
    node.map_or(String::from("; no node is free"), |u| {
        format!("; the nearest free node is {u}")
    })
}

fn at(node: Option<NodeId>) -> String {
    node.map_or(String::new(), |u| format!(" (node {u})"))
}
