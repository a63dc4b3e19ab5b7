//! The filters of [`super::sample`]'s module doc, per sample: [`Reader`], a texture's levels and
//! a sampler's settings for `C` channels, and its reads (nearest, bilinear, trilinear,
//! anisotropic), batch by batch, with [`super::quads8`] taking the samples it can in an AVX2
//! build.

use super::dispatch::{BATCH, Sample, Setting};
use super::level::{Blend, LevelView, MAX_LEVELS, mix};
use super::lod::{anisotropic_footprint, isotropic_lod};
use super::sample::{Filter, Sampler, UvDerivatives};
use super::{Texture, Wrap};
use crate::simd::Isa;

/// `floor(x)` as an integer, and `x - floor(x)`. `x` is clamped to `+-2^52` first (NaN to
/// `-2^52`), so that the cast needs no saturation checks: only coordinates that no wrap mode
/// brought near the texture (clamp or border modes, far anisotropic probes) get there, and they
/// read the same edge or border texels either way.
#[inline(always)]
fn floor_split(x: f64) -> (i64, f64) {
    const LIMIT: f64 = (1u64 << 52) as f64;
    // Not `clamp`: `max`/`min` send NaN to a bound, where `clamp` would keep it.
    #[allow(clippy::manual_clamp)]
    let x = x.max(-LIMIT).min(LIMIT);
    let whole = x.floor();
    // SAFETY: `whole` is an integer in [-2^52, 2^52], which i64 holds exactly.
    (unsafe { whole.to_int_unchecked::<i64>() }, x - whole)
}

/// A texture and sampler settings for `C` channels: the per-sample code, with no allocation.
pub(super) struct Reader<'a, const C: usize, F, U, V> {
    /// The texture's levels, then [`LevelView::EMPTY`].
    levels: [LevelView<'a>; MAX_LEVELS],
    /// The last level's number `q`.
    last: usize,
    /// Level 0's size.
    width: usize,
    height: usize,
    /// `[log2 width, log2 height]` of level 0 if both are powers of two (`quads8` reads those).
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    pow2: Option<[i32; 2]>,
    filter: F,
    wrap: (U, V),
    max_anisotropy: u32,
    border: [f32; C],
}

impl<'a, const C: usize, F, U, V> Reader<'a, C, F, U, V> {
    /// The reader of `tex` with `sampler`'s border and anisotropy limit, and the filter and wrap
    /// settings `filter` and `wrap` (the sampler's, fixed at compile time or not).
    pub(super) fn new(tex: &'a Texture, sampler: &Sampler, filter: F, wrap: (U, V)) -> Self {
        let border = std::array::from_fn(|k| sampler.border[k]);
        let mut levels = [LevelView::EMPTY; MAX_LEVELS];
        for (l, (view, level)) in levels.iter_mut().zip(tex.levels()).enumerate() {
            *view = LevelView::of(level, if l == 0 { tex.level0_bytes() } else { None });
        }
        let (last, width, height) = (tex.levels().len() - 1, tex.width(), tex.height());
        Reader {
            levels,
            last,
            width,
            height,
            #[cfg(all(target_arch = "x86_64", feature = "simd"))]
            pow2: (width.is_power_of_two() && height.is_power_of_two()).then(|| [width.ilog2() as i32, height.ilog2() as i32]),
            filter,
            wrap,
            max_anisotropy: sampler.max_anisotropy,
            border,
        }
    }
}

impl<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>> Sample<C> for Reader<'_, C, F, U, V> {
    #[inline(always)]
    fn sample_batch<S: Isa>(&self, isa: S, uv: &[[f32; 2]], derivatives: Option<UvDerivatives>, out: &mut [f32]) {
        let (n, w, h) = (uv.len(), self.width, self.height);
        // Plain arrays of small values: a struct per sample here costs store-forwarding stalls.
        let mut lods = [Blend::LEVEL_0; BATCH];
        let settle = |lods: &mut [Blend]| {
            for lod in lods {
                *lod = lod.settled(self.last);
            }
        };
        match (derivatives, self.filter.get()) {
            (Some((dx, dy)), Filter::Trilinear) => {
                for ((lod, dx), dy) in lods[..n].iter_mut().zip(dx).zip(dy) {
                    *lod = Blend::of(isotropic_lod(*dx, *dy, w, h));
                }
                settle(&mut lods[..n]);
            }
            (Some((dx, dy)), Filter::Anisotropic) => {
                // Probes and major axis: only this filter fills (and pays for) them.
                let mut axes = [(1u32, [0.0f64; 2]); BATCH];
                for (((lod, axis), dx), dy) in lods[..n].iter_mut().zip(&mut axes).zip(dx).zip(dy) {
                    let f = anisotropic_footprint(*dx, *dy, w, h, self.max_anisotropy);
                    (*lod, *axis) = (Blend::of(f.lod), (f.probes, f.major));
                }
                settle(&mut lods[..n]);
                for (((texel, uv), lod), axis) in out.chunks_exact_mut(C).zip(uv).zip(lods).zip(axes) {
                    texel.copy_from_slice(&self.filtered(*uv, lod, axis));
                }
                return;
            }
            _ => {}
        }
        let done = self.quads8(isa, uv, &lods[..n], out);
        for ((texel, uv), lod) in out[done * C..].chunks_exact_mut(C).zip(&uv[done..]).zip(&lods[done..n]) {
            texel.copy_from_slice(&self.filtered(*uv, *lod, (1, [0.0; 2])));
        }
    }
}

impl<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>> Reader<'_, C, F, U, V> {
    /// The samples [`super::quads8`] reads (bilinear or trilinear, four channels, repeat wrap,
    /// sides powers of two), eight at a time from the first, in `isa`'s AVX2 instance; returns
    /// how many it read.
    #[inline(always)]
    fn quads8<S: Isa>(&self, isa: S, uv: &[[f32; 2]], lods: &[Blend], out: &mut [f32]) -> usize {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if let Some(_avx2) = isa.avx2() {
            use super::quads8::{LANES, read8};
            let bilinear_reads = matches!(self.filter.get(), Filter::Bilinear | Filter::Trilinear);
            let repeat = matches!((self.wrap.0.get(), self.wrap.1.get()), (Wrap::Repeat, Wrap::Repeat));
            let (Some(log2), true, true, 4) = (self.pow2, bilinear_reads, repeat, C) else { return 0 };
            let whole = uv.len() - uv.len() % LANES;
            let levels = &self.levels[..=self.last];
            for ((uv, lods), out) in uv[..whole].chunks_exact(LANES).zip(lods.chunks_exact(LANES)).zip(out.chunks_exact_mut(4 * LANES)) {
                // SAFETY: `_avx2` proves that the CPU has AVX2; these are the texture's levels,
                // and `lods` were settled for its last level (or are level 0).
                unsafe { read8(levels, log2, uv, lods, out) };
            }
            return whole;
        }
        let _ = (isa, uv, lods, out);
        0
    }
}

impl<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>> Reader<'_, C, F, U, V> {
    /// The filtered value at `uv` for the level of detail `lod` and, for the anisotropic filter,
    /// `(probes, major axis)`.
    #[inline(always)]
    fn filtered(&self, uv: [f32; 2], lod: Blend, (probes, major): (u32, [f64; 2])) -> [f32; C] {
        // Whole periods off once for every level and probe (exact, `Wrap::reduce`).
        let (u, v) = (self.wrap.0.get().reduce(uv[0] as f64), self.wrap.1.get().reduce(uv[1] as f64));
        match self.filter.get() {
            Filter::Nearest => self.nearest(u, v),
            Filter::Bilinear => self.bilinear(0, u, v),
            Filter::Trilinear => self.trilinear(lod, u, v),
            Filter::Anisotropic => {
                if probes == 1 {
                    return self.trilinear(lod, u, v);
                }
                let n = probes as f64;
                let mut sum = [0.0f32; C];
                for i in 1..=probes {
                    let t = i as f64 / (n + 1.0) - 0.5;
                    let probe = self.trilinear(lod, u + t * major[0], v + t * major[1]);
                    for (s, p) in sum.iter_mut().zip(probe) {
                        *s += p;
                    }
                }
                sum.map(|s| s / probes as f32)
            }
        }
    }

    /// The level `l <= q` (the callers clamp it).
    #[inline(always)]
    fn level(&self, l: usize) -> &LevelView<'_> {
        debug_assert!(l <= self.last);
        // SAFETY: `l <= q < MAX_LEVELS` (`q` is the last level of a texture, at most `MAX_LEVELS`).
        unsafe { self.levels.get_unchecked(l) }
    }

    /// The texel at wrapped indices `(i, j)` of `level`, or the border color.
    #[inline(always)]
    fn texel(&self, level: &LevelView, i: Option<usize>, j: Option<usize>) -> [f32; C] {
        match (i, j) {
            (Some(i), Some(j)) => {
                let at = (j * level.width + i) * C;
                debug_assert!(i < level.width && j < level.height);
                // SAFETY: `Wrap::index` returns indices within the side it was given (`i < width`,
                // `j < height`), and the level holds `width * height * C` values.
                unsafe { level.texel(at) }
            }
            _ => self.border,
        }
    }

    /// Nearest texel to `(u, v)`, coordinates already [`Wrap::reduce`]d (as below).
    #[inline(always)]
    fn nearest(&self, u: f64, v: f64) -> [f32; C] {
        let (wu, wv) = (self.wrap.0.get(), self.wrap.1.get());
        let level = self.level(0);
        let [w, h] = level.size;
        let i = wu.index(floor_split(u * w).0, level.width);
        let j = wv.index(floor_split(v * h).0, level.height);
        self.texel(level, i, j)
    }

    #[inline(always)]
    fn bilinear(&self, l: usize, u: f64, v: f64) -> [f32; C] {
        let (wu, wv) = (self.wrap.0.get(), self.wrap.1.get());
        let level = self.level(l);
        let [w, h] = level.size;
        let ((i, a), (j, b)) = (floor_split(u * w - 0.5), floor_split(v * h - 0.5));
        let (a, b) = (a as f32, b as f32);
        let (i0, i1) = (wu.index(i, level.width), wu.index(i + 1, level.width));
        let (j0, j1) = (wv.index(j, level.height), wv.index(j + 1, level.height));
        let (t00, t10) = (self.texel(level, i0, j0), self.texel(level, i1, j0));
        let (t01, t11) = (self.texel(level, i0, j1), self.texel(level, i1, j1));
        // The corner weights as the per-channel expression below groups them (left to right).
        let weights = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if C == 4 {
            return super::level::blend_sse([t00, t10, t01, t11], weights);
        }
        std::array::from_fn(|k| weights[0] * t00[k] + weights[1] * t10[k] + weights[2] * t01[k] + weights[3] * t11[k])
    }

    /// The levels of `lod` ([`Blend::settled`]) read bilinearly and blended.
    #[inline(always)]
    fn trilinear(&self, lod: Blend, u: f64, v: f64) -> [f32; C] {
        let l = lod.level as usize;
        mix(lod.frac, self.bilinear(l, u, v), || self.bilinear(l + 1, u, v))
    }
}
