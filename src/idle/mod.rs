//! Idle head motion ("working at desk", thesis ch. 6): a shared behaviour model per roadmap
//! and a small playback cursor per avatar.
//!
//! ```text
//!  Labels + Graph + poses + BehaviourConfig ──> IdleModel (Arc, read-only, shared)
//!                                                   │  path trees to pooled targets
//!  seed + Personality ──> IdleCursor ── advance(dt) ┴─> Sample { node, pose, category, phase }
//! ```
//!
//! A cursor alternates *gaze shifts* (along the shortest path to a target image of the next
//! category, timed from the amplitude and eased in and out) and *dwells* (a drawn dwell time
//! with fixational micro-moves among neighbouring images of the same category).

mod config;
mod cursor;
mod evaluate;
mod markov;
mod model;
mod paths;

pub use config::{
    BehaviourConfig, Dwell, MAX_ANTI_REPEAT, MicroMotion, PairSpeed, Personality, SequenceModel,
    ShiftTiming, TargetChoice,
};
pub use cursor::{
    CursorStats, IdleCursor, LookAt, MAX_EVENTS_PER_ADVANCE, Phase, PoseValues, Sample,
};
pub use evaluate::{
    CategoryShare, ColumnCorrelation, IdleReport, evaluate_idle, longest_repeat, repeated_window,
};
pub use markov::{learn_transitions, stationary};
pub use model::IdleModel;
pub use paths::PathTrees;

use crate::graph::NodeId;
use thiserror::Error;

/// Most pose parameters a model supports (poses are stored inline in each cursor).
pub const MAX_POSE_PARAMS: usize = 8;

/// Errors of the idle module.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IdleError {
    /// The RON text does not parse (or names an unknown field).
    #[error(
        "behaviour config, line {line}, column {col}: {message}; see docs/idle-motion.md for the fields"
    )]
    ConfigSyntax {
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// The parser's message.
        message: String,
    },
    /// A config number is out of range.
    #[error("behaviour config field `{field}` = {value} {rule}")]
    ConfigValue {
        /// The field path, e.g. `shift.base_secs`.
        field: String,
        /// The value given.
        value: f64,
        /// The rule it breaks.
        rule: String,
    },
    /// The config names a category the roadmap's labels lack.
    #[error(
        "behaviour config field `{field}` names category {name:?}, which the roadmap does not have (it has: {known})"
    )]
    UnknownCategory {
        /// The field.
        field: String,
        /// The name.
        name: String,
        /// The roadmap's categories.
        known: String,
    },
    /// A Markov chain can enter a category it cannot leave.
    #[error(
        "the category sequence can enter {category:?} but has no transitions out of it; give it a row in sequence.transitions"
    )]
    DeadEndCategory {
        /// The category.
        category: String,
    },
    /// No category can be looked at (all weights zero).
    #[error(
        "no category has both a non-zero weight and target images; check sequence weights and labels"
    )]
    NoTargets,
    /// The roadmap has no nodes.
    #[error("the roadmap has no nodes")]
    EmptyRoadmap,
    /// Labels and graph disagree in size.
    #[error(
        "{labels} labels for a roadmap of {nodes} nodes; re-run the semantics step on this roadmap"
    )]
    LabelCount {
        /// Labels given.
        labels: usize,
        /// Nodes in the graph.
        nodes: usize,
    },
    /// The labels are inconsistent.
    #[error("labels: {0}")]
    Labels(crate::semantics::SemanticsError),
    /// Poses do not match nodes x parameters.
    #[error(
        "{values} pose values given for {nodes} nodes x {params} parameters; pass n x p row-major values"
    )]
    PoseCount {
        /// Values given.
        values: usize,
        /// Nodes.
        nodes: usize,
        /// Parameters.
        params: usize,
    },
    /// Too many pose parameters.
    #[error("{count} pose parameters; at most {max} are supported")]
    TooManyPoseParams {
        /// Parameters given.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A pose value is NaN or infinite.
    #[error("pose of node {node}, parameter {param:?} is {value}; poses must be finite")]
    BadPose {
        /// The node.
        node: usize,
        /// The parameter.
        param: String,
        /// The value.
        value: f64,
    },
    /// A node's degree exceeds what the path trees can index.
    #[error(
        "a node has degree {degree}, above the supported {max}; rebuild the roadmap with a smaller k"
    )]
    DegreeTooLarge {
        /// The degree.
        degree: usize,
        /// The limit.
        max: usize,
    },
    /// look_at_pose on a model without poses.
    #[error("this roadmap has no poses; use look_at_node instead of look_at_pose")]
    NoPoses,
    /// look_at_pose with a pose of the wrong length.
    #[error("look-at pose has {got} values, the roadmap's poses have {want}")]
    PoseLength {
        /// Given.
        got: usize,
        /// Expected.
        want: usize,
    },
    /// look_at_pose with a non-finite value.
    #[error("look-at pose contains {value}; give finite values")]
    BadLookAt {
        /// The value.
        value: f64,
    },
    /// A hold time that is negative or not finite.
    #[error("hold time {value} s; give a finite time >= 0")]
    BadHold {
        /// The value.
        value: f64,
    },
    /// A node id out of range.
    #[error("node {node} does not exist (the roadmap has {n} nodes)")]
    NodeOutOfRange {
        /// The node.
        node: NodeId,
        /// Nodes in the roadmap.
        n: usize,
    },
}
