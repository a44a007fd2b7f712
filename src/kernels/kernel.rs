//! Which SIMD instruction set a distance kernel uses, chosen at run time.
//!
//! Binaries are built for baseline x86-64; the fast paths are `#[target_feature]` functions
//! picked by [`Kernel::detect`]. Every path returns bit-identical results (integer pixel
//! distances are exact; `f32` sums use one fixed order), so a graph does not depend on the
//! CPU it was built on. The CPU is asked once per process; every later check reads the
//! cached answer.

use std::sync::OnceLock;

/// A distance-kernel implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Kernel {
    /// Portable Rust, any target. The reference the others are tested against.
    Scalar,
    /// x86-64 AVX2 (+ FMA for `f32`): 256-bit `vpmaddwd` / `vfmadd`.
    Avx2,
    /// x86-64 AVX-512F/BW: 512-bit `vpmaddwd` / `vfmadd`.
    Avx512,
    /// x86-64 AVX-512 VNNI: 512-bit `vpdpbusd` (u8 x i8 dot products) for pixels; `f32`
    /// metrics use the [`Kernel::Avx512`] path.
    Avx512Vnni,
}

impl Kernel {
    /// The fastest kernel this CPU supports.
    pub fn detect() -> Kernel {
        *supported().last().unwrap_or(&Kernel::Scalar)
    }

    /// Every kernel this CPU supports, slowest first (always starts with [`Kernel::Scalar`]).
    pub fn available() -> Vec<Kernel> {
        supported().to_vec()
    }

    /// Whether this CPU can run the kernel.
    #[inline]
    pub fn is_supported(self) -> bool {
        supported().contains(&self)
    }
}

/// The kernels this CPU supports, slowest first; detected on the first call.
fn supported() -> &'static [Kernel] {
    static SUPPORTED: OnceLock<Vec<Kernel>> = OnceLock::new();
    SUPPORTED.get_or_init(|| {
        let mut v = vec![Kernel::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                v.push(Kernel::Avx2);
            }
            if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bw") {
                v.push(Kernel::Avx512);
                if is_x86_feature_detected!("avx512vnni") {
                    v.push(Kernel::Avx512Vnni);
                }
            }
        }
        v
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_runs_once_and_agrees_with_itself() {
        assert!(std::ptr::eq(supported(), supported()), "one cached answer");
        let all = Kernel::available();
        assert_eq!(all[0], Kernel::Scalar);
        assert_eq!(Kernel::detect(), *all.last().unwrap());
        for k in [
            Kernel::Scalar,
            Kernel::Avx2,
            Kernel::Avx512,
            Kernel::Avx512Vnni,
        ] {
            assert_eq!(k.is_supported(), all.contains(&k), "{k:?}");
        }
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            Kernel::Avx2.is_supported(),
            is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
        );
    }
}
