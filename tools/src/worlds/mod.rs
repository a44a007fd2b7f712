//! Synthetic worlds with known ground truth (robots, office) written as image sets.

pub mod robots;
pub mod writer;
pub mod office;
