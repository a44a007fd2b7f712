//! Synthetic worlds with known ground truth, written as image sets: robot arms and a mobile
//! robot (`robots`), the virtual office of an avatar at a desk (`office`), and the thesis's
//! experiments that need that truth (`experiment`).

pub mod experiment;
pub mod office;
pub mod robots;
