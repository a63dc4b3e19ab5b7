//! Run-time choice of the vector path. The vector and generic paths are the same source compiled
//! twice (`raster`, `resolve`), with no FMA, so they give identical bytes; the tests compare them
//! through `RasterOptions::simd`.

use std::sync::OnceLock;

/// Whether this CPU can run the AVX2 build of the hot loops.
pub fn avx2_available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// Whether this CPU is an AMD one (where `resolve::StreamPattern` differs).
pub fn cpu_is_amd() -> bool {
    static AMD: OnceLock<bool> = OnceLock::new();
    *AMD.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            let id = std::arch::x86_64::__cpuid(0);
            // The vendor string, 12 bytes in EBX, EDX, ECX: "AuthenticAMD".
            [id.ebx, id.edx, id.ecx] == [0x6874_7541, 0x6974_6e65, 0x444d_4163]
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// `(w0 v0 + w1 v1) + ...` of four-lane vectors, left to right, in SSE (part of the x86_64
/// baseline): the operations of the per-channel scalar sums in their order, so the same bits.
/// Blends four-channel attributes (`interpolate`) and texels (`texture::sample`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn weighted_sum4<const N: usize>(w: [f32; N], v: &[std::arch::x86_64::__m128; N]) -> std::arch::x86_64::__m128 {
    use std::arch::x86_64::*;
    assert!(N >= 1);
    // SAFETY: SSE is part of the x86_64 baseline.
    unsafe {
        let mut sum = _mm_mul_ps(_mm_set1_ps(w[0]), v[0]);
        for k in 1..N {
            sum = _mm_add_ps(sum, _mm_mul_ps(_mm_set1_ps(w[k]), v[k]));
        }
        sum
    }
}
