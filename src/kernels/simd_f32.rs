//! Squared L2 between `f32` rows with one fixed summation order on every CPU.
//!
//! Element `e` of a row goes to lane `e % 16`; each lane accumulates `(a - b)^2` with a
//! fused multiply-add in element order; the 16 lanes are then added by the fixed tree
//! `(l_i + l_{i+8})`, `(+4)`, `(+2)`, `(+1)`. AVX-512 holds the 16 lanes in one register,
//! AVX2 in two, the scalar path in an array, so all paths give bit-identical sums.

use super::Kernel;

/// The fixed lane reduction.
#[inline]
fn reduce16(mut v: [f32; 16]) -> f32 {
    for w in [8, 4, 2, 1] {
        for i in 0..w {
            v[i] += v[i + w];
        }
    }
    v[0]
}

/// Adds the elements from `start` (a multiple of 16) onwards into the lanes.
#[inline]
fn tail(acc: &mut [f32; 16], a: &[f32], b: &[f32], start: usize) {
    for e in start..a.len() {
        let d = a[e] - b[e];
        acc[e % 16] = d.mul_add(d, acc[e % 16]);
    }
}

/// Portable reference.
pub(crate) fn sq_l2_scalar(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 16];
    tail(&mut acc, a, b, 0);
    reduce16(acc)
}

/// Squared distances of up to 4 x 4 row pairs: `rows`/`cols` are full rows of equal length.
/// Missing rows/columns repeat the last one (their results are ignored by the caller).
///
/// # Panics
/// If the rows and columns differ in length.
pub(crate) fn quad(kernel: Kernel, rows: [&[f32]; 4], cols: [&[f32]; 4]) -> [f32; 16] {
    let n = rows[0].len();
    assert!(
        rows.iter().chain(&cols).all(|r| r.len() == n),
        "all rows and columns of a quad must have one length"
    );
    #[cfg(target_arch = "x86_64")]
    {
        if kernel.is_supported() {
            // SAFETY: the kernel's features were just confirmed; all rows have one length
            // (checked above).
            unsafe {
                match kernel {
                    Kernel::Avx512 | Kernel::Avx512Vnni => return x86::quad512(rows, cols),
                    Kernel::Avx2 => return x86::quad256(rows, cols),
                    _ => {}
                }
            }
        }
    }
    let _ = kernel;
    let mut out = [0f32; 16];
    for i in 0..4 {
        for j in 0..4 {
            out[i * 4 + j] = sq_l2_scalar(rows[i], cols[j]);
        }
    }
    out
}

/// One pair.
///
/// # Panics
/// If `a` and `b` differ in length.
pub(crate) fn pair(kernel: Kernel, a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "a pair's rows must have one length");
    #[cfg(target_arch = "x86_64")]
    {
        if kernel.is_supported() {
            // SAFETY: the kernel's features were just confirmed; `a` and `b` have one length
            // (checked above).
            unsafe {
                match kernel {
                    Kernel::Avx512 | Kernel::Avx512Vnni => return x86::pair512(a, b),
                    Kernel::Avx2 => return x86::pair256(a, b),
                    _ => {}
                }
            }
        }
    }
    sq_l2_scalar(a, b)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{reduce16, tail};
    use std::arch::x86_64::*;

    /// The fixed lane tree of `reduce16` in registers: (+8) (+4) (+2) (+1).
    #[target_feature(enable = "avx512f")]
    unsafe fn reduce512(v: __m512) -> f32 {
        let lo = _mm512_castps512_ps256(v);
        let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)));
        let s8 = _mm256_add_ps(lo, hi);
        let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps::<1>(s8));
        let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
        let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<1>(s2, s2));
        _mm_cvtss_f32(s1)
    }

    /// Loads elements `e..` of a row, zero beyond its end (a zero difference adds exactly 0).
    #[target_feature(enable = "avx512f")]
    unsafe fn load_tail(p: &[f32], e: usize) -> __m512 {
        let m: __mmask16 = ((1u32 << (p.len() - e)) - 1) as __mmask16;
        unsafe { _mm512_maskz_loadu_ps(m, p.as_ptr().add(e)) }
    }

    #[target_feature(enable = "avx512f,fma")]
    pub(super) unsafe fn pair512(a: &[f32], b: &[f32]) -> f32 {
        unsafe {
            let full = a.len() / 16 * 16;
            let mut acc = _mm512_setzero_ps();
            let mut e = 0;
            while e < full {
                let d = _mm512_sub_ps(
                    _mm512_loadu_ps(a.as_ptr().add(e)),
                    _mm512_loadu_ps(b.as_ptr().add(e)),
                );
                acc = _mm512_fmadd_ps(d, d, acc);
                e += 16;
            }
            if full < a.len() {
                let d = _mm512_sub_ps(load_tail(a, full), load_tail(b, full));
                acc = _mm512_fmadd_ps(d, d, acc);
            }
            reduce512(acc)
        }
    }

    #[target_feature(enable = "avx512f,fma")]
    pub(super) unsafe fn quad512(rows: [&[f32]; 4], cols: [&[f32]; 4]) -> [f32; 16] {
        unsafe {
            let n = rows[0].len();
            let full = n / 16 * 16;
            let mut acc = [_mm512_setzero_ps(); 16];
            let mut e = 0;
            while e < n {
                let r = if e < full {
                    [
                        _mm512_loadu_ps(rows[0].as_ptr().add(e)),
                        _mm512_loadu_ps(rows[1].as_ptr().add(e)),
                        _mm512_loadu_ps(rows[2].as_ptr().add(e)),
                        _mm512_loadu_ps(rows[3].as_ptr().add(e)),
                    ]
                } else {
                    [
                        load_tail(rows[0], e),
                        load_tail(rows[1], e),
                        load_tail(rows[2], e),
                        load_tail(rows[3], e),
                    ]
                };
                for j in 0..4 {
                    let c = if e < full {
                        _mm512_loadu_ps(cols[j].as_ptr().add(e))
                    } else {
                        load_tail(cols[j], e)
                    };
                    for i in 0..4 {
                        let d = _mm512_sub_ps(r[i], c);
                        acc[i * 4 + j] = _mm512_fmadd_ps(d, d, acc[i * 4 + j]);
                    }
                }
                e += 16;
            }
            let mut out = [0f32; 16];
            for (o, a) in out.iter_mut().zip(acc) {
                *o = reduce512(a);
            }
            out
        }
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn pair256(a: &[f32], b: &[f32]) -> f32 {
        unsafe {
            let full = a.len() / 16 * 16;
            let (mut lo, mut hi) = (_mm256_setzero_ps(), _mm256_setzero_ps());
            let mut e = 0;
            while e < full {
                let dl = _mm256_sub_ps(
                    _mm256_loadu_ps(a.as_ptr().add(e)),
                    _mm256_loadu_ps(b.as_ptr().add(e)),
                );
                let dh = _mm256_sub_ps(
                    _mm256_loadu_ps(a.as_ptr().add(e + 8)),
                    _mm256_loadu_ps(b.as_ptr().add(e + 8)),
                );
                lo = _mm256_fmadd_ps(dl, dl, lo);
                hi = _mm256_fmadd_ps(dh, dh, hi);
                e += 16;
            }
            let mut lanes = [0f32; 16];
            _mm256_storeu_ps(lanes.as_mut_ptr(), lo);
            _mm256_storeu_ps(lanes.as_mut_ptr().add(8), hi);
            tail(&mut lanes, a, b, full);
            reduce16(lanes)
        }
    }

    /// 4 x 4 as four 2 x 2 passes (8 pairs of ymm accumulators fit 16 registers).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn quad256(rows: [&[f32]; 4], cols: [&[f32]; 4]) -> [f32; 16] {
        unsafe {
            let n = rows[0].len();
            let full = n / 16 * 16;
            let mut out = [0f32; 16];
            for pi in 0..2 {
                for pj in 0..2 {
                    let mut acc = [_mm256_setzero_ps(); 8];
                    let mut e = 0;
                    while e < full {
                        for h in 0..2 {
                            let c0 = _mm256_loadu_ps(cols[2 * pj].as_ptr().add(e + 8 * h));
                            let c1 = _mm256_loadu_ps(cols[2 * pj + 1].as_ptr().add(e + 8 * h));
                            for i in 0..2 {
                                let r = _mm256_loadu_ps(rows[2 * pi + i].as_ptr().add(e + 8 * h));
                                let d0 = _mm256_sub_ps(r, c0);
                                let d1 = _mm256_sub_ps(r, c1);
                                acc[(i * 2) * 2 + h] =
                                    _mm256_fmadd_ps(d0, d0, acc[(i * 2) * 2 + h]);
                                acc[(i * 2 + 1) * 2 + h] =
                                    _mm256_fmadd_ps(d1, d1, acc[(i * 2 + 1) * 2 + h]);
                            }
                        }
                        e += 16;
                    }
                    for i in 0..2 {
                        for j in 0..2 {
                            let mut lanes = [0f32; 16];
                            _mm256_storeu_ps(lanes.as_mut_ptr(), acc[(i * 2 + j) * 2]);
                            _mm256_storeu_ps(lanes.as_mut_ptr().add(8), acc[(i * 2 + j) * 2 + 1]);
                            let (ri, cj) = (2 * pi + i, 2 * pj + j);
                            tail(&mut lanes, rows[ri], cols[cj], full);
                            out[ri * 4 + cj] = reduce16(lanes);
                        }
                    }
                }
            }
            out
        }
    }
}
