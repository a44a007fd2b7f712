//! Synthetic worlds with known ground truth, written as image sets: robot arms and a mobile
//! robot (`robots`), the virtual office of an avatar at a desk (`office`), the body-schema
//! agent that learns to reach from images of its own arm (`body`), and the thesis's
//! experiments that need that truth (`experiment`).

pub mod body;
pub mod experiment;
pub mod office;
pub mod robots;
