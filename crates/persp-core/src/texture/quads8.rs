//! Bilinear and trilinear reads of four-channel textures whose sides are powers of two, with the
//! repeat wrap on both axes (the common case), eight samples at a time in AVX2: the same values,
//! bit for bit, as the per-sample code of [`super::filter`] (tested in [`super::sample`] and
//! [`super::gbuffer`], against the portable build, which does not use this).
//!
//! Per sample the per-sample code is one long chain of dependent operations, from the coordinates
//! through the texel indices and weights to the blend, and the CPU's window of instructions in
//! flight reaches across few samples. Here the coordinates, indices and weights of eight samples
//! are computed together, in vector lanes (f64, as there, so the same roundings), and only the
//! texel reads and blends go sample by sample.
//!
//! Why the lanes give the same bits: the reduced coordinate `r = u - floor(u)` is in `[0, 1]`
//! (or NaN), so `x = r size - 1/2` is at most a level's side and its floor fits an `i32`; a NaN is
//! clamped to `-2^52` by the same `max` (which returns its second operand on NaN, as Rust's
//! `f64::max` returns the number), and the conversion of `+-2^52` gives `i32::MIN`, whose low bits
//! are those of `+-2^52`: zero, so the repeat masks give the same indices. A level's side follows
//! from level 0's: `max(1, side >> l) = 2^max(log2 side - l, 0)` for a power of two.

use std::arch::x86_64::*;

use super::level::{Blend, LevelView, mix};
use crate::simd::weighted_sum4;

/// The samples a call takes.
pub(super) const LANES: usize = 8;

/// Reads eight samples of an RGBA texture with repeat wrap whose level 0 is `2^log2[0]` texels
/// wide and `2^log2[1]` high: `uv[k]` at the levels of `lods[k]` (settled, [`Blend::settled`]) into
/// `out[4 k..4 k + 4]`.
///
/// # Safety
/// The CPU must have AVX2; `levels` must be exactly that texture's levels, and `lods` must
/// be settled for its last level.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn read8(levels: &[LevelView], log2: [i32; 2], uv: &[[f32; 2]], lods: &[Blend], out: &mut [f32]) {
    assert!(uv.len() == LANES && lods.len() == LANES && out.len() == 4 * LANES);
    let (u, v): ([f32; LANES], [f32; LANES]) = (std::array::from_fn(|k| uv[k][0]), std::array::from_fn(|k| uv[k][1]));
    let first: [i32; LANES] = std::array::from_fn(|k| lods[k].level);
    let two_levels = lods.iter().any(|b| b.frac != 0.0);
    // The second level where a sample blends two (elsewhere unread, and kept in range).
    let second: [i32; LANES] = std::array::from_fn(|k| (lods[k].level + 1).min(levels.len() as i32 - 1));
    // SAFETY: AVX2 is enabled; the arrays hold `LANES` values each.
    let quads = unsafe { [quads(log2, &u, &v, &first), if two_levels { quads(log2, &u, &v, &second) } else { Quads::default() }] };
    for k in 0..LANES {
        let read = |quads: &Quads, l: i32| {
            debug_assert!((l as usize) < levels.len());
            // SAFETY: settled levels are at most the last (and `second` is clamped to it).
            let level = unsafe { levels.get_unchecked(l as usize) };
            debug_assert!(level.width == 1 << (log2[0] - l).max(0) && level.height == 1 << (log2[1] - l).max(0));
            debug_assert!(quads.offsets.iter().all(|o| (o[k] as usize) + 4 <= level.texels.len()));
            // (Indexed, not `map`ped: `map` would copy the arrays for every sample.)
            let texels: [__m128; 4] = std::array::from_fn(|c| {
                let at = quads.offsets[c][k] as usize;
                // SAFETY: every offset is of a texel of this level (its indices are masked to its
                // sides), and the level holds four values a texel (as bytes too, if it has them).
                unsafe {
                    match level.bytes {
                        Some(_) => _mm_loadu_ps(level.texel::<4>(at).as_ptr()),
                        None => _mm_loadu_ps(level.texels.as_ptr().add(at)),
                    }
                }
            });
            let weights: [f32; 4] = std::array::from_fn(|c| quads.weights[c][k]);
            let mut value = [0.0f32; 4];
            // SAFETY: `value` holds four floats.
            unsafe { _mm_storeu_ps(value.as_mut_ptr(), weighted_sum4(weights, &texels)) };
            value
        };
        let value = mix(lods[k].frac, read(&quads[0], first[k]), || read(&quads[1], second[k]));
        out[4 * k..4 * k + 4].copy_from_slice(&value);
    }
}

/// The four texels (offsets into their level's values) and weights of eight bilinear reads, by
/// corner `00, 10, 01, 11` and then sample.
#[derive(Default)]
struct Quads {
    offsets: [[u32; LANES]; 4],
    weights: [[f32; LANES]; 4],
}

/// The quads of the samples at `(u[k], v[k])` on levels `level[k]`, four samples to a register.
#[target_feature(enable = "avx2")]
unsafe fn quads(log2: [i32; 2], u: &[f32; LANES], v: &[f32; LANES], level: &[i32; LANES]) -> Quads {
    let mut q = Quads::default();
    for half in [0, 4] {
        // SAFETY: each array holds `LANES` values; `half + 4 <= LANES`.
        unsafe {
            let l = _mm_loadu_si128(level.as_ptr().add(half).cast());
            let axis = |c: &[f32; LANES], log2_side: i32| {
                let log2 = _mm_max_epi32(_mm_sub_epi32(_mm_set1_epi32(log2_side), l), _mm_setzero_si128());
                let side = _mm_sllv_epi32(_mm_set1_epi32(1), log2);
                let c = _mm256_cvtps_pd(_mm_loadu_ps(c.as_ptr().add(half)));
                // `Wrap::reduce`, then `floor_split(c * side - 0.5)` of the per-sample code.
                let r = _mm256_sub_pd(c, _mm256_floor_pd(c));
                let x = _mm256_sub_pd(_mm256_mul_pd(r, _mm256_cvtepi32_pd(side)), _mm256_set1_pd(0.5));
                const LIMIT: f64 = (1u64 << 52) as f64;
                let x = _mm256_min_pd(_mm256_max_pd(x, _mm256_set1_pd(-LIMIT)), _mm256_set1_pd(LIMIT));
                let whole = _mm256_floor_pd(x);
                let i = _mm256_cvttpd_epi32(whole);
                let mask = _mm_sub_epi32(side, _mm_set1_epi32(1));
                let (i0, i1) = (_mm_and_si128(i, mask), _mm_and_si128(_mm_add_epi32(i, _mm_set1_epi32(1)), mask));
                (i0, i1, side, _mm256_cvtpd_ps(_mm256_sub_pd(x, whole)))
            };
            let (i0, i1, width, a) = axis(u, log2[0]);
            let (j0, j1, _, b) = axis(v, log2[1]);
            let offset = |i, j| _mm_slli_epi32(_mm_add_epi32(_mm_mullo_epi32(j, width), i), 2);
            for (corner, o) in [offset(i0, j0), offset(i1, j0), offset(i0, j1), offset(i1, j1)].into_iter().enumerate() {
                _mm_storeu_si128(q.offsets[corner].as_mut_ptr().add(half).cast(), o);
            }
            let one = _mm_set1_ps(1.0);
            let (na, nb) = (_mm_sub_ps(one, a), _mm_sub_ps(one, b));
            let weights = [_mm_mul_ps(na, nb), _mm_mul_ps(a, nb), _mm_mul_ps(na, b), _mm_mul_ps(a, b)];
            for (corner, w) in weights.into_iter().enumerate() {
                _mm_storeu_ps(q.weights[corner].as_mut_ptr().add(half), w);
            }
        }
    }
    q
}
