//! Synthetic worlds with ground truth: generators that write image sets in the contract of
//! `IMAGESET-FORMAT.md`, keeping what only an evaluator may know under `truth/`.

pub mod office;
