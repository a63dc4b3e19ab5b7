//! Run-time choice of the vector path, and the proof that it may run.
//!
//! The hot loops (`raster`, `resolve`, `interpolate`, `texture`) are written once, generic over an
//! [`Isa`]: [`Portable`], or [`Avx2`], a token that only [`Avx2::detect`] makes, so that no safe
//! call can reach AVX2 instructions on a CPU without them. Each loop's AVX2 instance is compiled
//! inside a `#[target_feature(enable = "avx2")]` function taking the token; no FMA is enabled, so
//! both instances give the same bits (each is tested against its portable twin).
//!
//! Every x86 intrinsic is behind `cfg(all(target_arch = "x86_64", feature = "simd"))`: without the
//! default-on cargo feature `simd`, or off x86_64, the crate compiles none and [`Portable`] is the
//! only [`Isa`].

/// An instruction set the hot loops are compiled for: [`Portable`] or (x86_64 with the `simd`
/// feature) [`Avx2`]. Sealed: implemented only here.
pub trait Isa: Copy + Send + Sync + private::Sealed {
    /// The AVX2 proof, if this is the AVX2 instance.
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    fn avx2(self) -> Option<Avx2>;
}

mod private {
    pub trait Sealed {}
}

/// Plain Rust, for any CPU (the compiler's own vectorization, baseline instructions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Portable;

impl private::Sealed for Portable {}

impl Isa for Portable {
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        None
    }
}

/// Proof that this CPU runs AVX2: zero-sized, and made only by [`Avx2::detect`] (its field is
/// private), so that code holding one may execute AVX2 instructions.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Avx2 {
    _detected: (),
}

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
impl Avx2 {
    /// The token, if this CPU has AVX2 (detected once, then cached).
    pub fn detect() -> Option<Avx2> {
        use std::sync::OnceLock;
        static AVAILABLE: OnceLock<bool> = OnceLock::new();
        AVAILABLE.get_or_init(|| std::arch::is_x86_feature_detected!("avx2")).then_some(Avx2 { _detected: () })
    }
}

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
impl private::Sealed for Avx2 {}

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
impl Isa for Avx2 {
    #[inline(always)]
    fn avx2(self) -> Option<Avx2> {
        Some(self)
    }
}

/// Whether this CPU is an AMD one (where `store::StreamPattern` differs).
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
pub fn cpu_is_amd() -> bool {
    use std::sync::OnceLock;
    static AMD: OnceLock<bool> = OnceLock::new();
    *AMD.get_or_init(|| {
        let id = std::arch::x86_64::__cpuid(0);
        // The vendor string, 12 bytes in EBX, EDX, ECX: "AuthenticAMD".
        [id.ebx, id.edx, id.ecx] == [0x6874_7541, 0x6974_6e65, 0x444d_4163]
    })
}

/// `(w0 v0 + w1 v1) + ...` of four-lane vectors, left to right, in SSE (part of the x86_64
/// baseline): the operations of the per-channel scalar sums in their order, so the same bits.
/// Blends four-channel attributes (`interpolate`) and texels (`texture`).
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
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

/// Asks for the cache lines of `value` (a hint: no effect on results; nothing without the `simd`
/// feature): for per-primitive data that a later step reads in another order than setup wrote
/// it, so that it comes from memory while the step works on what it asked for before.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (value as *const T).cast::<i8>();
        // Each 64-byte line from the first byte's to the last byte's.
        let into_line = p as usize % 64;
        let line = p.wrapping_sub(into_line);
        for offset in (0..into_line + size_of::<T>().max(1)).step_by(64) {
            // SAFETY: a prefetch never faults and reads nothing; SSE is part of the x86_64
            // baseline.
            #[allow(unused_unsafe)]
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(line.wrapping_add(offset))
            };
        }
    }
    #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
    let _ = value;
}
