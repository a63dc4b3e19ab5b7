//! Mip levels as the per-sample code reads them: [`LevelView`], a flat copy of what a read of
//! one level needs, and [`Blend`], the levels a trilinear read blends and how ([`mix`]). A leaf:
//! the filters (`filter`) and the eight-sample reads (`quads8`) both build on it.

use super::Level;
use super::lod::Lod;
use crate::limits::MAX_SIDE;

/// The most levels a texture has (a side of `MAX_SIDE` texels halved down to 1).
pub(super) const MAX_LEVELS: usize = MAX_SIDE.ilog2() as usize + 1;

/// One mip level as the per-sample code reads it: a flat copy of what it needs, so that a read
/// goes through no `Vec` of levels and no bounds check.
#[derive(Clone, Copy)]
pub(super) struct LevelView<'a> {
    /// `width * height * C` values, row-major.
    pub(super) texels: &'a [f32],
    /// The same values as 8-bit ones and their decode table, where the texture has them (level
    /// 0 of [`Texture::from_u8`](super::Texture::from_u8)): read instead of `texels`.
    pub(super) bytes: Option<(&'a [u8], &'a [f32; 512])>,
    pub(super) width: usize,
    pub(super) height: usize,
    /// `[width, height]` as f64 (converting per sample costs several instructions).
    pub(super) size: [f64; 2],
}

/// Where channel `k` of `channels` finds its values in a decode table: 256 for alpha (the last
/// channel of LA and RGBA), else 0.
#[inline(always)]
pub(super) const fn alpha_part(channels: usize, k: usize) -> usize {
    if channels.is_multiple_of(2) && k == channels - 1 { 256 } else { 0 }
}

impl<'a> LevelView<'a> {
    /// The slots past a texture's last level (never read).
    pub(super) const EMPTY: LevelView<'static> = LevelView { texels: &[], bytes: None, width: 0, height: 0, size: [0.0; 2] };

    pub(super) fn of(level: &'a Level, bytes: Option<(&'a [u8], &'a [f32; 512])>) -> LevelView<'a> {
        let (width, height) = (level.width, level.height);
        debug_assert!(bytes.is_none_or(|(b, _)| b.len() == level.data.len()));
        LevelView { texels: &level.data, bytes, width, height, size: [width as f64, height as f64] }
    }

    /// The `C` values from value `at` on (a texel's).
    ///
    /// # Safety
    /// `at + C` must be at most the level's number of values.
    #[inline(always)]
    pub(super) unsafe fn texel<const C: usize>(&self, at: usize) -> [f32; C] {
        debug_assert!(at + C <= self.texels.len());
        match self.bytes {
            // SAFETY: the bytes are as many as the values (`of`), and a byte indexes 256 values.
            Some((bytes, decode)) => {
                std::array::from_fn(|k| unsafe { *decode.get_unchecked(*bytes.get_unchecked(at + k) as usize + alpha_part(C, k)) })
            }
            // SAFETY: `at + C` is in bounds (the caller's promise).
            None => std::array::from_fn(|k| unsafe { *self.texels.get_unchecked(at + k) }),
        }
    }
}

/// The levels a trilinear read blends: `level` and, with weight `frac` (0: not read), `level + 1`.
#[derive(Clone, Copy)]
pub(super) struct Blend {
    pub(super) level: i32,
    pub(super) frac: f32,
}

impl Blend {
    /// Level 0 alone (magnification, or no derivatives).
    pub(super) const LEVEL_0: Blend = Blend { level: 0, frac: 0.0 };

    /// `floor(lambda)` and `frac(lambda)` rounded to f32, not yet [`Blend::settled`].
    #[inline(always)]
    pub(super) fn of(lod: Lod) -> Blend {
        Blend { level: lod.level, frac: lod.frac as f32 }
    }

    /// Levels `floor(lambda)` and `floor(lambda) + 1` blended by `frac(lambda)`; level 0 alone for
    /// `lambda <= 0` (magnification) or NaN, the last level `last` alone for `lambda >= last`.
    ///
    /// Done in a loop of its own after the level-of-detail loop (in that loop, it stops the
    /// loop from vectorizing; alone, it vectorizes), so that the texel reads branch only on
    /// `frac == 0`.
    #[inline(always)]
    pub(super) fn settled(self, last: usize) -> Blend {
        let level = self.level.clamp(0, last as i32);
        let alone = (self.level < 0) | self.frac.is_nan() | (level == last as i32);
        Blend { level, frac: if alone { 0.0 } else { self.frac } }
    }
}

/// Two levels' reads blended, `(1 - f) t1 + f t2` per channel; `t1` alone for `f = 0` (`t2` is
/// not read then).
#[inline(always)]
pub(super) fn mix<const C: usize>(f: f32, t1: [f32; C], t2: impl FnOnce() -> [f32; C]) -> [f32; C] {
    if f == 0.0 {
        return t1;
    }
    let t2 = t2();
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    if C == 4 {
        return blend_sse([t1, t2], [1.0 - f, f]);
    }
    std::array::from_fn(|k| (1.0 - f) * t1[k] + f * t2[k])
}

/// `(w0 t0 + w1 t1) + ...` for 4-channel texels, the four channels in one SSE register
/// ([`crate::simd::weighted_sum4`]): the same bits as the per-channel expression.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[inline(always)]
pub(super) fn blend_sse<const C: usize, const N: usize>(t: [[f32; C]; N], w: [f32; N]) -> [f32; C] {
    use std::arch::x86_64::*;
    assert!(C == 4);
    let mut out = [0.0f32; C];
    // SAFETY: every array holds 4 floats (asserted), read and written unaligned.
    unsafe {
        let texels = t.map(|t| _mm_loadu_ps(t.as_ptr()));
        _mm_storeu_ps(out.as_mut_ptr(), crate::simd::weighted_sum4(w, &texels));
    }
    out
}
