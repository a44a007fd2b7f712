//! Metric kernels: the [`Metric`] trait every representation implements and every k-NN
//! builder consumes, and the SIMD distance kernels behind the pixel and projected-vector
//! metrics, with the run-time choice of instruction set ([`Kernel`]).
//!
//! This stage sits below both the representations (`repr`) and the k-NN builders (`knn`):
//! it knows rows of numbers, not images or graphs. It is the one module of the crate that
//! may use `unsafe` (SIMD intrinsics, the matrix product); every unsafe call sits behind a
//! safe function that checks its lengths and the CPU's support first.

#![allow(unsafe_code)]

pub(crate) mod gemm;
mod kernel;
mod metric;
pub(crate) mod simd_f32;
pub(crate) mod simd_u8;

pub use kernel::Kernel;
pub use metric::Metric;
