//! Exact squared L2 between `u8` rows: packed, register-blocked SIMD tiles.
//!
//! `||a - b||^2 = ||a||^2 + ||b||^2 - 2 a.b`, all in integers. The dot products are computed
//! on tiles of at most [`MC`] rows x [`NC`] columns; the dimension is cut into chunks of
//! [`KC`] bytes, each chunk's rows and columns are copied into zero-padded panels (so the
//! micro-kernel needs no masks), and a 4 x 4 micro-kernel keeps 16 accumulators in
//! registers. `i32` lanes cannot overflow inside a chunk (see [`KC`]); chunk sums are widened
//! to `i64` between chunks, so any row length is exact.

use std::ops::Range;

use super::Kernel;
use crate::matrix::U8Rows;

/// Rows per tile.
pub(crate) const MC: usize = 128;
/// Columns per tile.
pub(crate) const NC: usize = 128;
/// Bytes of the dimension per chunk. A VNNI lane adds `KC / 64` steps of 4 products of
/// magnitude <= 255 * 128, at most 4.2e6, and a whole chunk's dot product at most
/// `KC * 255 * 255` = 1.3e8: far below `i32::MAX` = 2.1e9.
pub(crate) const KC: usize = 2048;

/// Which rows (or columns) a tile covers: a contiguous range or a list of indices.
#[derive(Clone, Copy)]
pub(crate) enum Idx<'a> {
    Range(usize, usize),
    List(&'a [u32]),
}

impl<'a> Idx<'a> {
    pub(crate) fn range(r: Range<usize>) -> Idx<'a> {
        Idx::Range(r.start, r.end)
    }
    #[inline]
    pub(crate) fn len(&self) -> usize {
        match self {
            Idx::Range(s, e) => e - s,
            Idx::List(l) => l.len(),
        }
    }
    #[inline]
    pub(crate) fn get(&self, a: usize) -> usize {
        match self {
            Idx::Range(s, _) => s + a,
            Idx::List(l) => l[a] as usize,
        }
    }
    fn sub(&self, from: usize, to: usize) -> Idx<'a> {
        match self {
            Idx::Range(s, _) => Idx::Range(s + from, s + to),
            Idx::List(l) => Idx::List(&l[from..to]),
        }
    }
}

/// Exact squared L2 distance, the portable reference. Inner sums of 4,096 squared
/// differences fit `u32` (4096 * 255^2 < 2^32), which lets the compiler vectorise.
pub(crate) fn sq_l2_scalar(a: &[u8], b: &[u8]) -> u64 {
    let mut total = 0u64;
    for (ca, cb) in a.chunks(4096).zip(b.chunks(4096)) {
        let s: u32 = ca
            .iter()
            .zip(cb)
            .map(|(&x, &y)| {
                let d = x as i32 - y as i32;
                (d * d) as u32
            })
            .sum();
        total += s as u64;
    }
    total
}

/// Per-row `||a||^2` and `sum(a)`.
pub(crate) fn norms_and_sums(data: &U8Rows) -> (Vec<u64>, Vec<u64>) {
    (0..data.len())
        .map(|i| {
            let r = data.row(i);
            let norm: u64 = r.iter().map(|&x| (x as u64) * (x as u64)).sum();
            let sum: u64 = r.iter().map(|&x| x as u64).sum();
            (norm, sum)
        })
        .unzip()
}

/// Rows, their precomputed norms and sums.
pub(crate) struct Prepared<'a> {
    pub data: &'a U8Rows,
    pub norms: &'a [u64],
    pub sums: &'a [u64],
}

#[inline]
fn to_f32(sq: u64) -> f32 {
    (sq as f64).sqrt() as f32
}

/// Distances `sqrt(||rows[a] - cols[b]||^2)` written row-major into `out`.
pub(crate) fn block_dist(kernel: Kernel, p: &Prepared, rows: Idx, cols: Idx, out: &mut [f32]) {
    let (nr, nc) = (rows.len(), cols.len());
    assert_eq!(
        out.len(),
        nr * nc,
        "block output must hold rows x cols distances"
    );
    assert!(
        p.norms.len() == p.data.len() && p.sums.len() == p.data.len(),
        "one norm and one sum per row"
    );
    if nr == 0 || nc == 0 {
        return;
    }
    let kernel = if kernel.is_supported() {
        kernel
    } else {
        Kernel::Scalar
    };
    if kernel == Kernel::Scalar || p.data.dim() == 0 {
        for a in 0..nr {
            let ra = p.data.row(rows.get(a));
            for b in 0..nc {
                out[a * nc + b] = to_f32(sq_l2_scalar(ra, p.data.row(cols.get(b))));
            }
        }
        return;
    }
    let mut acc = vec![0i64; MC * NC];
    let mut rpanel: Vec<u8> = Vec::new();
    let mut cpanel: Vec<u8> = Vec::new();
    for c0 in (0..nc).step_by(NC) {
        let c1 = (c0 + NC).min(nc);
        for r0 in (0..nr).step_by(MC) {
            let r1 = (r0 + MC).min(nr);
            let tr = rows.sub(r0, r1);
            let tc = cols.sub(c0, c1);
            let (tnr, tnc) = (r1 - r0, c1 - c0);
            acc[..tnr * tnc].iter_mut().for_each(|x| *x = 0);
            tile_dots(
                kernel,
                p.data,
                tr,
                tc,
                &mut acc[..tnr * tnc],
                &mut rpanel,
                &mut cpanel,
            );
            for a in 0..tnr {
                let i = tr.get(a);
                let corr = if kernel == Kernel::Avx512Vnni {
                    128 * p.sums[i] as i64
                } else {
                    0
                };
                let ni = p.norms[i] as i64;
                let orow = &mut out[(r0 + a) * nc + c0..(r0 + a) * nc + c1];
                for (b, o) in orow.iter_mut().enumerate() {
                    let j = tc.get(b);
                    let dot = acc[a * tnc + b] + corr;
                    let sq = ni + p.norms[j] as i64 - 2 * dot;
                    debug_assert!(sq >= 0);
                    *o = to_f32(sq.max(0) as u64);
                }
            }
        }
    }
}

/// Lane width the panel's chunk length is padded to, and bytes per element.
fn panel_geometry(kernel: Kernel) -> (usize, usize) {
    match kernel {
        Kernel::Avx512Vnni => (64, 1),
        Kernel::Avx512 => (32, 2),
        _ => (16, 2),
    }
}

/// Adds the dot products (VNNI: `a . (b - 128)`) of one tile into `acc` (row-major).
fn tile_dots(
    kernel: Kernel,
    data: &U8Rows,
    rows: Idx,
    cols: Idx,
    acc: &mut [i64],
    rpanel: &mut Vec<u8>,
    cpanel: &mut Vec<u8>,
) {
    let dim = data.dim();
    let (nr, nc) = (rows.len(), cols.len());
    let (nr4, nc4) = (nr.div_ceil(4) * 4, nc.div_ceil(4) * 4);
    let (lane, esize) = panel_geometry(kernel);
    for k0 in (0..dim).step_by(KC) {
        let len = KC.min(dim - k0);
        let lp = len.div_ceil(lane) * lane;
        let stride = lp * esize;
        rpanel.clear();
        rpanel.resize(nr4 * stride, 0);
        cpanel.clear();
        cpanel.resize(nc4 * stride, 0);
        for a in 0..nr {
            let src = &data.row(rows.get(a))[k0..k0 + len];
            pack(
                kernel,
                src,
                &mut rpanel[a * stride..(a + 1) * stride],
                false,
            );
        }
        for b in 0..nc {
            let src = &data.row(cols.get(b))[k0..k0 + len];
            pack(kernel, src, &mut cpanel[b * stride..(b + 1) * stride], true);
        }
        for a in (0..nr4).step_by(4) {
            for b in (0..nc4).step_by(4) {
                let r = &rpanel[a * stride..(a + 4) * stride];
                let c = &cpanel[b * stride..(b + 4) * stride];
                let d = micro(kernel, r, c, lp);
                for i in 0..4.min(nr - a) {
                    for j in 0..4.min(nc - b) {
                        acc[(a + i) * nc + b + j] += d[i * 4 + j] as i64;
                    }
                }
            }
        }
    }
}

/// Copies one chunk into a panel row: VNNI rows as `u8`, VNNI columns as `b - 128` (`i8`),
/// madd paths as little-endian `i16`. Padding stays 0 (contributes nothing).
fn pack(kernel: Kernel, src: &[u8], dst: &mut [u8], is_col: bool) {
    if kernel == Kernel::Avx512Vnni {
        if is_col {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = s ^ 0x80;
            }
        } else {
            dst[..src.len()].copy_from_slice(src);
        }
    } else {
        for (d, &s) in dst.chunks_exact_mut(2).zip(src) {
            d[0] = s;
            d[1] = 0;
        }
    }
}

/// 4 x 4 dot products of panel rows `r` (4 rows, `lp` elements each) with `c`. Only the
/// SIMD kernels come here: `block_dist` computes [`Kernel::Scalar`] pairs directly.
///
/// # Panics
/// If a panel is shorter than 4 rows of `lp` elements of the kernel's width, or the kernel
/// is not a SIMD kernel this CPU supports.
fn micro(kernel: Kernel, r: &[u8], c: &[u8], lp: usize) -> [i32; 16] {
    let (lane, esize) = panel_geometry(kernel);
    let need = 4 * lp * esize;
    assert!(
        lp.is_multiple_of(lane) && r.len() >= need && c.len() >= need,
        "panels must hold 4 rows of {lp} elements padded to {lane}"
    );
    assert!(
        kernel.is_supported(),
        "{kernel:?} is not supported by this CPU"
    );
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the kernel's CPU features and the panels' lengths were checked above; the
        // micro-kernels read exactly 4 rows of `lp` elements from each panel.
        unsafe {
            match kernel {
                Kernel::Avx512Vnni => return x86::micro_vnni(r.as_ptr(), c.as_ptr(), lp),
                Kernel::Avx512 => return x86::micro_madd512(r.as_ptr(), c.as_ptr(), lp),
                Kernel::Avx2 => return x86::micro_madd256(r.as_ptr(), c.as_ptr(), lp),
                _ => {}
            }
        }
    }
    unreachable!("block_dist computes {kernel:?} pairs without the tiled micro-kernel")
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// VNNI: `vpdpbusd` multiplies 4 adjacent u8 x i8 pairs and adds them into each i32 lane.
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    pub(super) unsafe fn micro_vnni(r: *const u8, c: *const u8, lp: usize) -> [i32; 16] {
        unsafe {
            let mut acc = [_mm512_setzero_si512(); 16];
            let mut off = 0;
            while off < lp {
                let r0 = _mm512_loadu_si512(r.add(off) as *const _);
                let r1 = _mm512_loadu_si512(r.add(lp + off) as *const _);
                let r2 = _mm512_loadu_si512(r.add(2 * lp + off) as *const _);
                let r3 = _mm512_loadu_si512(r.add(3 * lp + off) as *const _);
                for j in 0..4 {
                    let cj = _mm512_loadu_si512(c.add(j * lp + off) as *const _);
                    acc[j] = _mm512_dpbusd_epi32(acc[j], r0, cj);
                    acc[4 + j] = _mm512_dpbusd_epi32(acc[4 + j], r1, cj);
                    acc[8 + j] = _mm512_dpbusd_epi32(acc[8 + j], r2, cj);
                    acc[12 + j] = _mm512_dpbusd_epi32(acc[12 + j], r3, cj);
                }
                off += 64;
            }
            let mut out = [0i32; 16];
            for (o, a) in out.iter_mut().zip(acc) {
                *o = _mm512_reduce_add_epi32(a);
            }
            out
        }
    }

    /// AVX-512BW: `vpmaddwd` on i16 panels (32 elements per register).
    #[target_feature(enable = "avx512f,avx512bw")]
    pub(super) unsafe fn micro_madd512(r: *const u8, c: *const u8, lp: usize) -> [i32; 16] {
        unsafe {
            let s = 2 * lp;
            let mut acc = [_mm512_setzero_si512(); 16];
            let mut off = 0;
            while off < s {
                let r0 = _mm512_loadu_si512(r.add(off) as *const _);
                let r1 = _mm512_loadu_si512(r.add(s + off) as *const _);
                let r2 = _mm512_loadu_si512(r.add(2 * s + off) as *const _);
                let r3 = _mm512_loadu_si512(r.add(3 * s + off) as *const _);
                for j in 0..4 {
                    let cj = _mm512_loadu_si512(c.add(j * s + off) as *const _);
                    acc[j] = _mm512_add_epi32(acc[j], _mm512_madd_epi16(r0, cj));
                    acc[4 + j] = _mm512_add_epi32(acc[4 + j], _mm512_madd_epi16(r1, cj));
                    acc[8 + j] = _mm512_add_epi32(acc[8 + j], _mm512_madd_epi16(r2, cj));
                    acc[12 + j] = _mm512_add_epi32(acc[12 + j], _mm512_madd_epi16(r3, cj));
                }
                off += 64;
            }
            let mut out = [0i32; 16];
            for (o, a) in out.iter_mut().zip(acc) {
                *o = _mm512_reduce_add_epi32(a);
            }
            out
        }
    }

    #[target_feature(enable = "avx2")]
    unsafe fn hsum256(v: __m256i) -> i32 {
        let lo = _mm256_castsi256_si128(v);
        let hi = _mm256_extracti128_si256::<1>(v);
        let s = _mm_add_epi32(lo, hi);
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
        _mm_cvtsi128_si32(s)
    }

    /// AVX2: `vpmaddwd` on i16 panels, two passes of 2 rows x 4 columns (16 ymm registers).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn micro_madd256(r: *const u8, c: *const u8, lp: usize) -> [i32; 16] {
        unsafe {
            let s = 2 * lp;
            let mut out = [0i32; 16];
            for half in 0..2 {
                let ra = r.add(2 * half * s);
                let mut acc = [_mm256_setzero_si256(); 8];
                let mut off = 0;
                while off < s {
                    let r0 = _mm256_loadu_si256(ra.add(off) as *const _);
                    let r1 = _mm256_loadu_si256(ra.add(s + off) as *const _);
                    for j in 0..4 {
                        let cj = _mm256_loadu_si256(c.add(j * s + off) as *const _);
                        acc[j] = _mm256_add_epi32(acc[j], _mm256_madd_epi16(r0, cj));
                        acc[4 + j] = _mm256_add_epi32(acc[4 + j], _mm256_madd_epi16(r1, cj));
                    }
                    off += 32;
                }
                for (t, a) in acc.iter().enumerate() {
                    out[half * 8 + t] = hsum256(*a);
                }
            }
            out
        }
    }
}
