//! The `f32` matrix product behind the random projection (`matrixmultiply::sgemm`, which
//! picks its own SIMD kernel at run time).

/// `out = a * b` for row-major `a` (`n x d`), `b` (`d x m`) and `out` (`n x m`).
///
/// # Panics
/// If a slice's length is not its shape's.
pub(crate) fn matmul(n: usize, d: usize, m: usize, a: &[f32], b: &[f32], out: &mut [f32]) {
    assert_eq!(a.len(), n * d, "left matrix must be n x d");
    assert_eq!(b.len(), d * m, "right matrix must be d x m");
    assert_eq!(out.len(), n * m, "output must be n x m");
    // SAFETY: the three slices are live, row-major and exactly n x d, d x m and n x m (checked
    // above); `out` does not alias the inputs (a `&mut` borrow).
    unsafe {
        matrixmultiply::sgemm(
            n,
            d,
            m,
            1.0,
            a.as_ptr(),
            d as isize,
            1,
            b.as_ptr(),
            m as isize,
            1,
            0.0,
            out.as_mut_ptr(),
            m as isize,
            1,
        );
    }
}
