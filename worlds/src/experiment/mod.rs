//! The thesis's table "% bad edges remaining" (ch. 4 "Empirical Analysis: Metrics and local
//! planners") and the fraction of unsafe edges against the number of images (figure
//! "Comparison of Metrics"), reproduced on a generated arm set
//! (`roadmap experiment local-planners`).
//!
//! ```text
//! image set ─> node masks, obstacle masks ─> free nodes                     (inputs)
//!     │                                        │
//!     ├─> Img L2 | RP L2 | theta-G | ITP L2 | ST-H ─> k-NN graph on the first N images,
//!     │   (metrics: the core's MetricSpec)            edges between free nodes kept
//!     └─> gold standard (joint interpolation at 1°) per edge: bad = unsafe  (evaluate)
//!                   planners none | LTS | ITP | JNST reject edges ─> % bad among the rest
//!                                                                           (report)
//! ```
//!
//! The core of the experiment ([`evaluate`]) takes the gold standard as a function, so it is
//! tested on synthetic data; [`run_local_planners`] wires it to a generated set's
//! `world.ron` through [`crate::robots::TruthSet`].

mod error;
mod evaluate;
mod inputs;
pub mod metrics;
mod report;
mod run;

pub use error::ExperimentError;
pub use evaluate::{EvalConfig, KnnOn, MetricResult, Report, SweepPoint, evaluate};
pub use inputs::{ExperimentInputs, load_inputs};
pub use report::{PLANNERS, THESIS_TABLE, format_report};
pub use run::{LocalPlannersOptions, run_local_planners};
