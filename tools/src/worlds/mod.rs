//! Synthetic worlds with known ground truth (robots, office) written as image sets.

pub mod office;
pub mod robots;
pub mod writer;
