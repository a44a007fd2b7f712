//! Gaze semantics (thesis ch. 6, "Adding Semantics to Images" and Algorithm "Learning
//! Probabilities of Semantic Categories"): every image is labelled with the object the avatar
//! looks at, learned from a few exemplar images per category.
//!
//! ```text
//!  exemplars.ron ─┐
//!                 ├─> learn_labels (k nearest exemplars vote) ─> Labels { category, confidence }
//!  gaze metric  ──┘                                                 └─> P(s) = share of images
//! ```

mod geodesic;
mod labels;

pub use geodesic::geodesic_labels;

pub use labels::{
    LabelAccuracy, Labels, SemanticsError, THESIS_PROBABILITIES, TruthLabels, learn_labels,
};
