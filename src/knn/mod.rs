//! k-nearest-neighbour search and the k-NN graph (thesis ch. 4 "Visual Roadmap" and
//! Algorithm "Constructing k-NN Graph", ch. 6).

mod metric;
pub use metric::Metric;
