//! The dispatch scaffolding of sampling: a sampling loop ([`SampleJob`]) run with the reader
//! ([`Sample`]) compiled for the texture's channel count and the sampler's settings.

use super::filter::Reader;
use super::sample::{Filter, Sampler, UvDerivatives};
use super::{Texture, Wrap};
use crate::simd::Isa;

/// Samples per batch. A batch's footprints (levels of detail) are computed first, in a loop of
/// independent iterations that the CPU overlaps, then its texels are read: per sample, the
/// division and logarithm of the level of detail would otherwise sit on one long chain of
/// dependent operations with the texel reads.
pub(super) const BATCH: usize = 32;

/// Filtered reads of a texture with `C` channels: what a sampling loop calls.
pub(super) trait Sample<const C: usize>: Sync {
    /// The filtered values at `uv[i]` with derivatives `(dx[i], dy[i])` (per pixel right and
    /// down; `None`: zero) into `out[i * C..][..C]`, for at most [`BATCH`] samples.
    /// `isa`: the build the caller is compiled for (in AVX2's, [`super::quads8`] takes the
    /// samples it can).
    fn sample_batch<S: Isa>(&self, isa: S, uv: &[[f32; 2]], derivatives: Option<UvDerivatives>, out: &mut [f32]);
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
        job.run(&Reader::<C, F, U, V>::new(tex, sampler, filter, wrap));
    }
    match sampler.wrap {
        [Wrap::Repeat, Wrap::Repeat] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<0>, Fixed::<0>), job),
        [Wrap::ClampToEdge, Wrap::ClampToEdge] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<1>, Fixed::<1>), job),
        [Wrap::Mirror, Wrap::Mirror] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<2>, Fixed::<2>), job),
        [Wrap::Border, Wrap::Border] => go::<C, F, _, _, J>(tex, sampler, filter, (Fixed::<3>, Fixed::<3>), job),
        [u, v] => go::<C, F, Wrap, Wrap, J>(tex, sampler, filter, (u, v), job),
    }
}
