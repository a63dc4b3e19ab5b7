//! Filtering: a texture read at texture coordinates, as OpenGL 4.6 section 8.14 defines it.
//!
//! | [`Filter`] | OpenGL equivalent | levels |
//! |------------|-------------------|--------|
//! | `Nearest` | `GL_NEAREST` (min and mag) | 0 |
//! | `Bilinear` | `GL_LINEAR` (min and mag) | 0 |
//! | `Trilinear` | `GL_LINEAR_MIPMAP_LINEAR`, mag `GL_LINEAR` | all, by [`super::lod::isotropic_lod`] |
//! | `Anisotropic` | the above with `EXT_texture_filter_anisotropic` | all, by [`super::lod::anisotropic_footprint`] |
//!
//! - Nearest: texel `(floor(u W), floor(v H))`. Linear: `x = u W - 1/2`, `i0 = floor(x)`,
//!   `alpha = frac(x)`, the four texels `i0, i0 + 1` by `j0, j0 + 1` blended (eq. 8.11); each
//!   index goes through the [`Wrap`] mode of its axis first.
//! - Trilinear: `lambda <= 0` is magnification (level 0); otherwise `lambda` is clamped to the
//!   last level `q`, and levels `floor(lambda)` and `floor(lambda) + 1` are blended by
//!   `frac(lambda)`.
//! - Anisotropic: `N` trilinear probes at the footprint's `lambda`, spread evenly over the pixel
//!   footprint along its major axis, averaged (the extension's reference formula).
//! - Without derivatives the footprint is zero, so every filter reads level 0 (as GLSL's
//!   `textureLod(t, uv, 0)`).
//!
//! Coordinates are turned into texel indices in f64 after moving periodic (repeat, mirror)
//! coordinates by whole periods ([`Wrap::reduce`], exact), so coordinates far from `[0, 1]` keep
//! their sub-texel position. No sample allocates.

use rayon::prelude::*;

use super::lod::{Lod, anisotropic_footprint, isotropic_lod};
use super::{Level, Texture, Wrap};
use crate::error::{Error, Result};
use crate::limits::MAX_SIDE;
use crate::threads;

/// How a texture is filtered (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Filter {
    Nearest,
    Bilinear,
    #[default]
    Trilinear,
    Anisotropic,
}

impl std::str::FromStr for Filter {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "nearest" => Ok(Filter::Nearest),
            "bilinear" => Ok(Filter::Bilinear),
            "trilinear" => Ok(Filter::Trilinear),
            "anisotropic" => Ok(Filter::Anisotropic),
            _ => Err(Error::argument(
                "filter",
                format!("expected \"nearest\", \"bilinear\", \"trilinear\" or \"anisotropic\", got {s:?}"),
            )),
        }
    }
}

/// The largest anisotropy accepted (16 probes, as common GPUs).
pub const MAX_ANISOTROPY: u32 = 16;

/// The sampler state: filter, wrap mode per axis (`[u, v]`), border color (linear, the first
/// `channels` components are used), and the anisotropy limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampler {
    pub filter: Filter,
    pub wrap: [Wrap; 2],
    pub border: [f32; 4],
    pub max_anisotropy: u32,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler { filter: Filter::Trilinear, wrap: [Wrap::Repeat; 2], border: [0.0; 4], max_anisotropy: MAX_ANISOTROPY }
    }
}

impl Sampler {
    /// Checks the anisotropy limit and the border color.
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_ANISOTROPY).contains(&self.max_anisotropy) {
            return Err(Error::argument(
                "max_anisotropy",
                format!("must be between 1 and {MAX_ANISOTROPY}, got {}", self.max_anisotropy),
            ));
        }
        if let Some(i) = self.border.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite { arg: "border", what: "component", index: i, value: format!("{}", self.border[i]) });
        }
        Ok(())
    }
}

/// Per-sample texture coordinate derivatives `(uv_dx, uv_dy)`: per pixel right and down.
pub type UvDerivatives<'a> = (&'a [[f32; 2]], &'a [[f32; 2]]);

/// Samples `tex` at every coordinate of `uv`, with the per-pixel derivatives `(uv_dx, uv_dy)` if
/// given (module doc). Returns `uv.len() * tex.channels()` linear values.
///
/// ```
/// use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, Wrap, sample};
/// // A 2 x 1 texture, black then white; halfway between the texel centers is mid-gray.
/// let tex = Texture::from_u8(&[0, 255], 2, 1, 1, ColorSpace::Linear)?;
/// let s = Sampler { filter: Filter::Bilinear, wrap: [Wrap::ClampToEdge; 2], ..Default::default() };
/// let out = sample(&tex, &[[0.5, 0.5], [0.0, 0.5]], None, &s, None)?;
/// assert_eq!(out, vec![0.5, 0.0]);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn sample(
    tex: &Texture,
    uv: &[[f32; 2]],
    derivatives: Option<UvDerivatives>,
    sampler: &Sampler,
    threads: Option<usize>,
) -> Result<Vec<f32>> {
    sampler.check()?;
    check_finite("uv", uv)?;
    if let Some((dx, dy)) = derivatives {
        for (arg, d) in [("uv_dx", dx), ("uv_dy", dy)] {
            if d.len() != uv.len() {
                return Err(Error::Shape {
                    arg,
                    expected: format!("{} coordinates, as uv", uv.len()),
                    got: format!("{}", d.len()),
                });
            }
            check_finite(arg, d)?;
        }
    }
    let mut out = vec![0.0f32; uv.len() * tex.channels()];
    let pool = threads::pool(threads::thread_count(threads)?)?;
    pool.install(|| with_reader(tex, sampler, Points { uv, derivatives, out: &mut out }));
    Ok(out)
}

pub(super) fn check_finite(arg: &'static str, v: &[[f32; 2]]) -> Result<()> {
    match v.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        Some(index) => Err(Error::NonFinite { arg, what: "coordinate", index, value: format!("{:?}", v[index]) }),
        None => Ok(()),
    }
}

/// Samples per unit of parallel work.
const CHUNK: usize = 2048;

/// [`sample`]'s work: one sample per coordinate, in parallel chunks.
struct Points<'a> {
    uv: &'a [[f32; 2]],
    derivatives: Option<UvDerivatives<'a>>,
    out: &'a mut [f32],
}

impl SampleJob for Points<'_> {
    fn run<const C: usize, R: Sample<C>>(self, reader: &R) {
        let Points { uv, derivatives, out } = self;
        out.par_chunks_mut(CHUNK * C).enumerate().for_each(|(chunk, out)| {
            let first = chunk * CHUNK;
            #[cfg(target_arch = "x86_64")]
            if crate::simd::avx2_available() {
                // SAFETY: the CPU supports AVX2 (checked at run time just above).
                unsafe { sample_chunk_avx2(reader, uv, derivatives, first, out) };
                return;
            }
            sample_chunk::<C, R, false>(reader, uv, derivatives, first, out);
        });
    }
}

/// The same code built for AVX2 (rounding inline instead of a libm call, wider loads); no FMA,
/// so the values are identical to the portable build's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sample_chunk_avx2<const C: usize, R: Sample<C>>(
    reader: &R,
    uv: &[[f32; 2]],
    derivatives: Option<UvDerivatives>,
    first: usize,
    out: &mut [f32],
) {
    sample_chunk::<C, R, true>(reader, uv, derivatives, first, out);
}

/// Samples `uv[first..]` into `out` (as many samples as it holds), batch by batch.
#[inline(always)]
fn sample_chunk<const C: usize, R: Sample<C>, const AVX2: bool>(
    reader: &R,
    uv: &[[f32; 2]],
    derivatives: Option<UvDerivatives>,
    first: usize,
    out: &mut [f32],
) {
    for (n, out) in out.chunks_mut(BATCH * C).enumerate() {
        let points = first + n * BATCH..first + n * BATCH + out.len() / C;
        let derivatives = derivatives.map(|(dx, dy)| (&dx[points.clone()], &dy[points.clone()]));
        reader.sample_batch::<AVX2>(&uv[points], derivatives, out);
    }
}

/// Samples per batch. A batch's footprints (levels of detail) are computed first, in a loop of
/// independent iterations that the CPU overlaps, then its texels are read: per sample, the
/// division and logarithm of the level of detail would otherwise sit on one long chain of
/// dependent operations with the texel reads.
pub(super) const BATCH: usize = 32;

/// Filtered reads of a texture with `C` channels: what a sampling loop calls.
pub(super) trait Sample<const C: usize>: Sync {
    /// The filtered values at `uv[i]` with derivatives `(dx[i], dy[i])` (per pixel right and
    /// down; `None`: zero) into `out[i * C..][..C]`, for at most [`BATCH`] samples.
    /// `AVX2`: called from a build for AVX2 (which the CPU then has), where [`super::quads8`]
    /// takes the samples it can.
    fn sample_batch<const AVX2: bool>(&self, uv: &[[f32; 2]], derivatives: Option<UvDerivatives>, out: &mut [f32]);
}

/// A sampling loop, run by [`with_reader`] with the reader made for the texture and sampler.
pub(super) trait SampleJob {
    fn run<const C: usize, R: Sample<C>>(self, reader: &R);
}

/// A sampler setting (filter or wrap mode) fixed at compile time ([`Fixed`]) or read at run time
/// (the enum itself). The sample loop is compiled once per common sampler, so that no sample
/// branches on a setting and the texel reads of modes without a border carry no `Option`; other
/// samplers share one build with the settings read at run time. One body either way.
pub(super) trait Setting<T>: Copy + Send + Sync {
    fn get(self) -> T;
}

/// The setting number `K` of [`Filter::ALL`] or [`Wrap::ALL`].
#[derive(Clone, Copy)]
pub(super) struct Fixed<const K: usize>;

impl<const K: usize> Setting<Filter> for Fixed<K> {
    #[inline(always)]
    fn get(self) -> Filter {
        Filter::ALL[K]
    }
}

impl<const K: usize> Setting<Wrap> for Fixed<K> {
    #[inline(always)]
    fn get(self) -> Wrap {
        Wrap::ALL[K]
    }
}

impl Setting<Filter> for Filter {
    #[inline(always)]
    fn get(self) -> Filter {
        self
    }
}

impl Setting<Wrap> for Wrap {
    #[inline(always)]
    fn get(self) -> Wrap {
        self
    }
}

impl Filter {
    /// Every filter, in the order [`Fixed`] numbers them.
    pub const ALL: [Filter; 4] = [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic];
}

/// Runs `job` with the reader for `tex` and `sampler`: compiled per channel count and filter, and
/// per wrap mode where both axes use the same one (the rest read their wrap modes at run time).
pub(super) fn with_reader<J: SampleJob>(tex: &Texture, sampler: &Sampler, job: J) {
    match tex.channels() {
        1 => by_filter::<1, J>(tex, sampler, job),
        2 => by_filter::<2, J>(tex, sampler, job),
        3 => by_filter::<3, J>(tex, sampler, job),
        _ => by_filter::<4, J>(tex, sampler, job),
    }
}

fn by_filter<const C: usize, J: SampleJob>(tex: &Texture, sampler: &Sampler, job: J) {
    match sampler.filter {
        Filter::Nearest => by_wrap::<C, _, J>(tex, sampler, Fixed::<0>, job),
        Filter::Bilinear => by_wrap::<C, _, J>(tex, sampler, Fixed::<1>, job),
        Filter::Trilinear => by_wrap::<C, _, J>(tex, sampler, Fixed::<2>, job),
        Filter::Anisotropic => by_wrap::<C, _, J>(tex, sampler, Fixed::<3>, job),
    }
}

fn by_wrap<const C: usize, F: Setting<Filter>, J: SampleJob>(tex: &Texture, sampler: &Sampler, filter: F, job: J) {
    fn go<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>, J: SampleJob>(
        tex: &Texture,
        sampler: &Sampler,
        filter: F,
        wrap: (U, V),
        job: J,
    ) {
        let border = std::array::from_fn(|k| sampler.border[k]);
        let mut levels = [LevelView::EMPTY; MAX_LEVELS];
        for (view, level) in levels.iter_mut().zip(tex.levels()) {
            *view = LevelView::of(level);
        }
        let (last, width, height) = (tex.levels().len() - 1, tex.width(), tex.height());
        let pow2 = (width.is_power_of_two() && height.is_power_of_two()).then(|| [width.ilog2() as i32, height.ilog2() as i32]);
        let max_anisotropy = sampler.max_anisotropy;
        job.run(&Reader::<C, F, U, V> { levels, last, width, height, pow2, filter, wrap, max_anisotropy, border });
    }
    match sampler.wrap {
        [Wrap::Repeat, Wrap::Repeat] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<0>, Fixed::<0>), job),
        [Wrap::ClampToEdge, Wrap::ClampToEdge] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<1>, Fixed::<1>), job),
        [Wrap::Mirror, Wrap::Mirror] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<2>, Fixed::<2>), job),
        [Wrap::Border, Wrap::Border] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<3>, Fixed::<3>), job),
        [u, v] => go::<C, F, Wrap, Wrap, J>(tex, sampler, filter, (u, v), job),
    }
}

/// The most levels a texture has (a side of `MAX_SIDE` texels halved down to 1).
const MAX_LEVELS: usize = MAX_SIDE.ilog2() as usize + 1;

/// `floor(x)` as an integer, and `x - floor(x)`. `x` is clamped to `+-2^52` first (NaN to
/// `-2^52`), so that the cast needs no saturation checks: only coordinates that no wrap mode
/// brought near the texture (clamp or border modes, far anisotropic probes) get there, and they
/// read the same edge or border texels either way.
#[inline(always)]
fn floor_split(x: f64) -> (i64, f64) {
    const LIMIT: f64 = (1u64 << 52) as f64;
    let x = x.max(-LIMIT).min(LIMIT);
    let whole = x.floor();
    // SAFETY: `whole` is an integer in [-2^52, 2^52], which i64 holds exactly.
    (unsafe { whole.to_int_unchecked::<i64>() }, x - whole)
}

/// One mip level as the per-sample code reads it: a flat copy of what it needs, so that a read
/// goes through no `Vec` of levels and no bounds check.
#[derive(Clone, Copy)]
pub(super) struct LevelView<'a> {
    /// `width * height * C` values, row-major.
    pub(super) texels: &'a [f32],
    pub(super) width: usize,
    pub(super) height: usize,
    /// `[width, height]` as f64 (converting per sample costs several instructions).
    size: [f64; 2],
}

impl<'a> LevelView<'a> {
    /// The slots past a texture's last level (never read).
    const EMPTY: LevelView<'static> = LevelView { texels: &[], width: 0, height: 0, size: [0.0; 2] };

    fn of(level: &'a Level) -> LevelView<'a> {
        let (width, height) = (level.width, level.height);
        LevelView { texels: &level.data, width, height, size: [width as f64, height as f64] }
    }
}

/// A texture and sampler settings for `C` channels: the per-sample code, with no allocation.
struct Reader<'a, const C: usize, F, U, V> {
    /// The texture's levels, then [`LevelView::EMPTY`].
    levels: [LevelView<'a>; MAX_LEVELS],
    /// The last level's number `q`.
    last: usize,
    /// Level 0's size.
    width: usize,
    height: usize,
    /// `[log2 width, log2 height]` of level 0 if both are powers of two (`quads8` reads those).
    pow2: Option<[i32; 2]>,
    filter: F,
    wrap: (U, V),
    max_anisotropy: u32,
    border: [f32; C],
}

impl<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>> Sample<C> for Reader<'_, C, F, U, V> {
    #[inline(always)]
    fn sample_batch<const AVX2: bool>(&self, uv: &[[f32; 2]], derivatives: Option<UvDerivatives>, out: &mut [f32]) {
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
        let done = if AVX2 { self.quads8(uv, &lods[..n], out) } else { 0 };
        for ((texel, uv), lod) in out[done * C..].chunks_exact_mut(C).zip(&uv[done..]).zip(&lods[done..n]) {
            texel.copy_from_slice(&self.filtered(*uv, *lod, (1, [0.0; 2])));
        }
    }
}

impl<const C: usize, F: Setting<Filter>, U: Setting<Wrap>, V: Setting<Wrap>> Reader<'_, C, F, U, V> {
    /// The samples [`super::quads8`] reads (bilinear or trilinear, four channels, repeat wrap,
    /// sides powers of two), eight at a time from the first; returns how many it read.
    #[inline(always)]
    fn quads8(&self, uv: &[[f32; 2]], lods: &[Blend], out: &mut [f32]) -> usize {
        #[cfg(target_arch = "x86_64")]
        {
            use super::quads8::{LANES, read8};
            let bilinear_reads = matches!(self.filter.get(), Filter::Bilinear | Filter::Trilinear);
            let repeat = matches!((self.wrap.0.get(), self.wrap.1.get()), (Wrap::Repeat, Wrap::Repeat));
            let (Some(log2), true, true, 4) = (self.pow2, bilinear_reads, repeat, C) else { return 0 };
            let whole = uv.len() - uv.len() % LANES;
            let levels = &self.levels[..=self.last];
            for ((uv, lods), out) in uv[..whole].chunks_exact(LANES).zip(lods.chunks_exact(LANES)).zip(out.chunks_exact_mut(4 * LANES)) {
                // SAFETY: the caller runs in an AVX2 build (`sample_batch`'s `AVX2`); these are the
                // texture's levels, and `lods` were settled for its last level (or are level 0).
                unsafe { read8(levels, log2, uv, lods, out) };
            }
            whole
        }
        #[cfg(not(target_arch = "x86_64"))]
        0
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
    const LEVEL_0: Blend = Blend { level: 0, frac: 0.0 };

    /// `floor(lambda)` and `frac(lambda)` rounded to f32, not yet [`Blend::settled`].
    #[inline(always)]
    fn of(lod: Lod) -> Blend {
        Blend { level: lod.level, frac: lod.frac as f32 }
    }

    /// Levels `floor(lambda)` and `floor(lambda) + 1` blended by `frac(lambda)`; level 0 alone for
    /// `lambda <= 0` (magnification) or NaN, the last level `last` alone for `lambda >= last`.
    ///
    /// Done in a loop of its own after the level-of-detail loop (in that loop, it stops the
    /// loop from vectorizing; alone, it vectorizes), so that the texel reads branch only on
    /// `frac == 0`.
    #[inline(always)]
    fn settled(self, last: usize) -> Blend {
        let level = self.level.clamp(0, last as i32);
        let alone = (self.level < 0) | self.frac.is_nan() | (level == last as i32);
        Blend { level, frac: if alone { 0.0 } else { self.frac } }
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
                debug_assert!(i < level.width && j < level.height && at + C <= level.texels.len());
                // SAFETY: `Wrap::index` returns indices within the side it was given (`i < width`,
                // `j < height`), and the level holds `width * height * C` values.
                std::array::from_fn(|k| unsafe { *level.texels.get_unchecked(at + k) })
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
        #[cfg(target_arch = "x86_64")]
        if C == 4 {
            return blend_sse([t00, t10, t01, t11], weights);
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

/// Two levels' reads blended, `(1 - f) t1 + f t2` per channel; `t1` alone for `f = 0` (`t2` is
/// not read then).
#[inline(always)]
pub(super) fn mix<const C: usize>(f: f32, t1: [f32; C], t2: impl FnOnce() -> [f32; C]) -> [f32; C] {
    if f == 0.0 {
        return t1;
    }
    let t2 = t2();
    #[cfg(target_arch = "x86_64")]
    if C == 4 {
        return blend_sse([t1, t2], [1.0 - f, f]);
    }
    std::array::from_fn(|k| (1.0 - f) * t1[k] + f * t2[k])
}

/// `(w0 t0 + w1 t1) + ...` for 4-channel texels, the four channels in one SSE register
/// ([`crate::simd::weighted_sum4`]): the same bits as the per-channel expression.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn blend_sse<const C: usize, const N: usize>(t: [[f32; C]; N], w: [f32; N]) -> [f32; C] {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Both builds of [`sample_chunk`] on the same points.
    struct Both<'a> {
        uv: &'a [[f32; 2]],
        dx: &'a [[f32; 2]],
        dy: &'a [[f32; 2]],
        out: [&'a mut [f32]; 2],
    }

    impl SampleJob for Both<'_> {
        fn run<const C: usize, R: Sample<C>>(self, reader: &R) {
            let [a, b] = self.out;
            let derivatives = Some((self.dx, self.dy));
            sample_chunk::<C, R, false>(reader, self.uv, derivatives, 0, a);
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the caller checked that the CPU has AVX2.
            unsafe {
                sample_chunk_avx2(reader, self.uv, derivatives, 0, b)
            };
        }
    }

    /// The AVX2 build must give the same bits as the portable one (no FMA contraction).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_and_portable_builds_agree_bit_for_bit() {
        if !crate::simd::avx2_available() {
            return;
        }
        let mut state = 1u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1 << 24) as f32
        };
        let n = 4000;
        let mut uv: Vec<[f32; 2]> = (0..n).map(|_| [next() * 6.0 - 3.0, next() * 6.0 - 3.0]).collect();
        // Texels at the seams of the periodic modes, and coordinates no texel is at.
        uv[..9].copy_from_slice(&[[0.0, 0.0], [1.0, 1.0], [-1.0, 0.5], [0.999_999_9, 0.0], [-1e-8, 2.0], [3.0, -7.0], [1e30, 0.5], [0.5, f32::NAN], [f32::INFINITY, 0.0]]);
        let mut dx: Vec<[f32; 2]> = (0..n).map(|_| [next() * 0.2 - 0.1, next() * 0.02]).collect();
        let mut dy: Vec<[f32; 2]> = (0..n).map(|_| [next() * 0.01, next() * 0.5 - 0.25]).collect();
        // Footprints of zero, whole powers of two texels on a 64-texel side (a level exactly) and
        // just off them, huge, tiny, and not finite.
        let special = [0.0, 0.0, 4.0 / 64.0, 1.0 / 64.0, 0.999_999 / 64.0, 1.000_001 / 64.0, 1e30, 1e-30, f32::INFINITY, f32::NAN, 8.0 / 64.0, -2.0 / 64.0];
        for (k, d) in special.into_iter().enumerate() {
            dx[20 + k] = [d, 0.0];
            dy[20 + k] = [0.0, if k % 3 == 0 { d } else { 0.5 * d }];
        }
        // Each channel count, and each wrap mode alone (a reader fixed at compile time) and
        // paired with another (read at run time).
        for (c, (w, h)) in [(1, (37, 23)), (3, (37, 23)), (4, (37, 23)), (4, (64, 16))] {
            let data: Vec<f32> = (0..w * h * c).map(|_| next()).collect();
            let tex = Texture::from_f32(&data, w, h, c).unwrap();
            for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
                for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::Mirror, Wrap::Border] {
                    for wraps in [[wrap, Wrap::Mirror], [wrap; 2]] {
                        let sampler = Sampler { filter, wrap: wraps, border: [0.5; 4], ..Default::default() };
                        let (mut a, mut b) = (vec![0.0f32; n * c], vec![0.0f32; n * c]);
                        with_reader(&tex, &sampler, Both { uv: &uv, dx: &dx, dy: &dy, out: [&mut a, &mut b] });
                        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{c} channels, {filter:?} {wraps:?}");
                    }
                }
            }
        }
    }
}
