//! **Texturing straight from the G-buffer**: per covered pixel, the texture coordinates and their
//! analytic derivatives are computed on the spot from the fragments and the per-vertex `uv`, and
//! the texture is sampled there. No coordinate or derivative arrays are written and read back,
//! and an empty pixel costs one store of zeros.
//!
//! On covered pixels the result is bit for bit that of [`interpolate_with_derivatives`] (mode
//! `Perspective`) followed by [`sample`](super::sample()): the same functions compute the values
//! ([`crate::interpolate`]'s blend of the G-buffer weights), the derivatives
//! ([`weight_gradients`]'s perspective case) and the filtered read. Empty pixels are 0 in every
//! channel (the two-step path samples the texture at `uv = 0` there).
//!
//! [`interpolate_with_derivatives`]: crate::interpolate_with_derivatives
//! [`weight_gradients`]: crate::derivatives::weight_gradients

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::dispatch::{BATCH, Sample, SampleJob, with_reader};
use super::sample::check_finite;
use super::{Sampler, Texture};
use crate::derivatives::perspective_pair_gradients;
use crate::error::{Error, Result};
use crate::fragments::{FragmentsRef, PlaneCache, id_runs};
use crate::input::VertexIndex;
use crate::interpolate::blend;
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
use crate::simd::Avx2;
use crate::simd::{Isa, Portable};
use crate::store::{self, Stores};
use crate::threads::{self, Execution};

/// Samples `tex` at every pixel of `frags` (module doc): `uv` holds the texture coordinates of
/// each vertex of `tri` (the triangles given to rasterize), interpolated perspective-correct.
/// Returns `(H, W, C)` linear values, row-major (`C = tex.channels()`), 0 on empty pixels.
/// `exec`: the thread count, or an [`Execution`] (threads and the `simd` switch).
///
/// ```
/// use persp_core::texture::{ColorSpace, Sampler, Texture, texture_fragments};
/// use persp_core::*;
/// // A plane receding from the camera over the lower half of the image, uv from 0 to 4.
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [4.0, 0.0, 0.9, 4.0], [-4.0, 0.0, 0.9, 4.0]];
/// let tri = [[0u32, 1, 2], [0, 2, 3]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(8, 8)?, &RasterOptions::default())?;
/// let uv = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
/// let tex = Texture::from_u8(&[0, 255, 255, 0], 2, 2, 1, ColorSpace::Linear)?; // a 2 x 2 checker
/// let out = texture_fragments(&tex, frags.view(), &tri, &uv, &Sampler::default(), None)?;
/// assert_eq!(out.len(), 64);
/// assert!(out[..32].iter().all(|&v| v == 0.0)); // the upper half is empty
/// assert!(out[32..].iter().all(|&v| v > 0.0 && v < 1.0)); // the checker, filtered
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn texture_fragments<I: VertexIndex>(
    tex: &Texture,
    frags: FragmentsRef,
    tri: &[[I; 3]],
    uv: &[[f32; 2]],
    sampler: &Sampler,
    exec: impl Into<Execution>,
) -> Result<Vec<f32>> {
    // Zeroed pages come lazily from the allocator (calloc); ordinary stores suit them (`store`).
    let mut out = crate::alloc::zeroed("out", frags.res.pixels() * tex.channels())?;
    run(tex, frags, tri, uv, sampler, exec.into(), Sink::Image { out: &mut out, stores: Stores::Cached })?;
    Ok(out)
}

/// [`texture_fragments`] into an existing `(H, W, C)` buffer (every value is written), so that
/// repeated frames reuse its memory; written with streaming stores, as `interpolate_into`.
pub fn texture_fragments_into<I: VertexIndex>(
    tex: &Texture,
    frags: FragmentsRef,
    tri: &[[I; 3]],
    uv: &[[f32; 2]],
    sampler: &Sampler,
    exec: impl Into<Execution>,
    out: &mut [f32],
) -> Result<()> {
    run(tex, frags, tri, uv, sampler, exec.into(), Sink::Image { out, stores: Stores::Streaming })
}

/// [`texture_fragments`] handed over a row at a time, with the caller's output row it goes
/// into: `out` is cut into `H` rows of equal length (a multiple of `H` values, at least one a
/// row), and `each_row(row, texels, out_row)` gets image row `row`'s `W * C` values (those
/// [`texture_fragments`] gives there) in a buffer of the calling thread, with row `row` of `out`,
/// rows in parallel and in no set order, so that a caller turns the texels into its output while
/// they are in cache instead of writing a whole image of them and reading it back. On an error
/// (the same as [`texture_fragments`]') some rows may have been handed over already.
///
/// ```
/// use persp_core::texture::{ColorSpace, Sampler, Texture, texture_fragments, texture_fragments_rows};
/// use persp_core::*;
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(6, 8)?, &RasterOptions::default())?;
/// let uv = [[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]];
/// let tex = Texture::from_u8(&[0, 255, 255, 0], 2, 2, 1, ColorSpace::Linear)?;
/// // Each texel doubled, into an output of the texture's shape.
/// let mut doubled = vec![0.0f32; 6 * 8];
/// texture_fragments_rows(&tex, frags.view(), &tri, &uv, &Sampler::default(), None, &mut doubled, &|_, texels, out| {
///     out.iter_mut().zip(texels).for_each(|(o, t)| *o = 2.0 * t);
/// })?;
/// let whole = texture_fragments(&tex, frags.view(), &tri, &uv, &Sampler::default(), None)?;
/// assert_eq!(doubled, whole.iter().map(|t| 2.0 * t).collect::<Vec<_>>());
/// assert!(texture_fragments_rows(&tex, frags.view(), &tri, &uv, &Sampler::default(), None, &mut [0.0; 7], &|_, _, _| ()).is_err());
/// # Ok::<(), persp_core::Error>(())
/// ```
#[allow(clippy::too_many_arguments)]
pub fn texture_fragments_rows<I: VertexIndex>(
    tex: &Texture,
    frags: FragmentsRef,
    tri: &[[I; 3]],
    uv: &[[f32; 2]],
    sampler: &Sampler,
    exec: impl Into<Execution>,
    out: &mut [f32],
    each_row: &EachRow<'_>,
) -> Result<()> {
    run(tex, frags, tri, uv, sampler, exec.into(), Sink::Rows { out, each_row })
}

/// What [`texture_fragments_rows`] calls per row: `(row, texels, out_row)`.
pub type EachRow<'a> = dyn Fn(usize, &[f32], &mut [f32]) + Sync + 'a;

/// Where sampled rows go.
enum Sink<'a> {
    /// Into an `(H, W, C)` image, with these stores.
    Image { out: &'a mut [f32], stores: Stores },
    /// To a caller, row by row with its output rows ([`texture_fragments_rows`]).
    Rows { out: &'a mut [f32], each_row: &'a EachRow<'a> },
}

#[allow(clippy::too_many_arguments)]
fn run<I: VertexIndex>(
    tex: &Texture,
    frags: FragmentsRef,
    tri: &[[I; 3]],
    uv: &[[f32; 2]],
    sampler: &Sampler,
    exec: Execution,
    sink: Sink,
) -> Result<()> {
    sampler.check()?;
    check_finite("uv", uv)?;
    let tri = frags.rasterized_triangles("uv", tri, uv.len())?;
    let (height, width, c) = (frags.res.height(), frags.res.width(), tex.channels());
    let (len, fits, expected) = match &sink {
        Sink::Image { out, .. } => (out.len(), out.len() == frags.res.pixels() * c, format!("({height}, {width}, {c}) values")),
        Sink::Rows { out, .. } => {
            (out.len(), !out.is_empty() && out.len() % height == 0, format!("a positive multiple of the {height} rows"))
        }
    };
    if !fits {
        return Err(Error::Shape { arg: "out", expected, got: format!("{len} values") });
    }
    let faults = Faults { bad_id: AtomicUsize::new(usize::MAX), non_finite: AtomicUsize::new(usize::MAX) };
    let pool = threads::pool(threads::thread_count(exec.threads)?)?;
    let rows = Rows { frags, tri: &tri, uv, faults: &faults, simd: exec.simd };
    pool.install(|| with_reader(tex, sampler, Pixels { rows, sink }));
    if let p @ 0..usize::MAX = faults.bad_id.into_inner() {
        return Err(frags.bad_tri_id(p));
    }
    match faults.non_finite.into_inner() {
        usize::MAX => Ok(()),
        p => Err(Error::NonFinite {
            arg: "uv",
            what: "the interpolated value or derivative at pixel",
            index: p,
            value: format!("row {}, col {}", p / width, p % width),
        }),
    }
}

/// The first pixel (in image order) of each kind of bad input, found while sampling.
struct Faults {
    /// A tri_id that names no triangle.
    bad_id: AtomicUsize,
    /// Texture coordinates or derivatives that overflowed (from huge per-vertex values).
    non_finite: AtomicUsize,
}

/// [`run`]'s work: every image row, in parallel.
struct Pixels<'a> {
    rows: Rows<'a>,
    sink: Sink<'a>,
}

impl SampleJob for Pixels<'_> {
    fn run<const C: usize, R: Sample<C>>(self, reader: &R) {
        let Pixels { rows, sink } = self;
        let (height, width) = (rows.frags.res.height(), rows.frags.res.width());
        match sink {
            Sink::Rows { out, each_row } => out.par_chunks_mut(out.len() / height).enumerate().for_each_init(
                || (vec![0.0f32; width * C], PlaneCache::new()),
                |(stage, planes), (row, dst)| {
                    rows.fill(reader, planes, row, stage);
                    each_row(row, stage, dst);
                },
            ),
            Sink::Image { out, stores: Stores::Cached } => out
                .par_chunks_mut(width * C)
                .enumerate()
                .for_each_init(PlaneCache::new, |planes, (row, dst)| rows.fill(reader, planes, row, dst)),
            Sink::Image { out, stores: stores @ Stores::Streaming } => {
                out.par_chunks_mut(width * C).enumerate().for_each_init(
                    || (vec![0.0f32; width * C], PlaneCache::new()),
                    |(stage, planes), (row, dst)| {
                        rows.fill(reader, planes, row, stage);
                        stores.copy(dst, stage);
                    },
                );
                store::fence();
            }
        }
    }
}

/// What every output row is computed from.
#[derive(Clone, Copy)]
struct Rows<'a> {
    frags: FragmentsRef<'a>,
    tri: &'a [[u32; 3]],
    uv: &'a [[f32; 2]],
    faults: &'a Faults,
    /// Whether to use the AVX2 build where the CPU has it.
    simd: bool,
}

impl Rows<'_> {
    /// Writes image row `row` (`width * C` values) into `dst`, taking triangles' planes through
    /// `planes` (the worker's).
    fn fill<const C: usize, R: Sample<C>>(&self, reader: &R, planes: &mut PlaneCache, row: usize, dst: &mut [f32]) {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if let Some(avx2) = self.simd.then(Avx2::detect).flatten() {
            // SAFETY: `avx2` proves that the CPU has AVX2.
            return unsafe { self.fill_avx2(avx2, reader, planes, row, dst) };
        }
        #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
        let _ = self.simd;
        self.fill_row(Portable, reader, planes, row, dst)
    }

    /// The same code compiled for AVX2 (no FMA, so the same bytes).
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    #[target_feature(enable = "avx2")]
    fn fill_avx2<const C: usize, R: Sample<C>>(&self, avx2: Avx2, reader: &R, planes: &mut PlaneCache, row: usize, dst: &mut [f32]) {
        self.fill_row(avx2, reader, planes, row, dst)
    }

    /// Writes image row `row` into `dst` with the reads of `isa` (whose build the caller is
    /// compiled for), taking triangles' planes through `plane_cache`.
    ///
    /// Samples are read in batches of [`BATCH`] that run across the row's triangles: a sample
    /// depends on its own coordinates alone, and the runs of one triangle in a row of a dense
    /// mesh are short, so batches per run would leave most samples outside the eight-at-a-time
    /// reads (`quads8`) and their chains of work unoverlapped.
    #[inline(always)]
    fn fill_row<const C: usize, R: Sample<C>, S: Isa>(
        &self,
        isa: S,
        reader: &R,
        plane_cache: &mut PlaneCache,
        row: usize,
        dst: &mut [f32],
    ) {
        let Rows { frags, tri, uv, faults, .. } = *self;
        let width = frags.res.width();
        let ids = &frags.tri_id[row * width..][..width];
        let bary = &frags.bary[row * width..][..width];
        let mut batch = Batch::<C>::new();
        let mut non_finite = None;
        // Runs of pixels of one triangle share its corners and weight planes.
        for (t, cols) in id_runs(ids, 0..width) {
            if t < 0 || t as usize >= tri.len() {
                dst[cols.start * C..cols.end * C].fill(0.0);
                if t != -1 {
                    faults.bad_id.fetch_min(row * width + cols.start, Ordering::Relaxed);
                }
                continue;
            }
            let corners = tri[t as usize].map(|v| uv[v as usize]);
            let (us, vs) = (corners.map(|c| c[0] as f64), corners.map(|c| c[1] as f64));
            let planes = plane_cache.planes_of(frags.triangles, t as u32);
            let mut start = cols.start;
            while start < cols.end {
                let (k, end) = (batch.len, cols.end.min(start + BATCH - batch.len));
                for (at, col) in batch.at[k..].iter_mut().zip(start..end) {
                    blend(bary[col], &corners[0], &corners[1], &corners[2], at);
                }
                // An edge-on triangle (no planes) covers no pixel; its derivatives stay zero.
                match &planes {
                    Some(planes) => perspective_pair_gradients(planes, row, start..end, us, vs, &mut batch.dx[k..], &mut batch.dy[k..]),
                    None => {
                        batch.dx[k..k + end - start].fill([0.0; 2]);
                        batch.dy[k..k + end - start].fill([0.0; 2]);
                    }
                }
                batch.push(start..end);
                if batch.len == BATCH {
                    non_finite = non_finite.or(batch.read(isa, reader, dst, row * width));
                }
                start = end;
            }
        }
        non_finite = non_finite.or(batch.read(isa, reader, dst, row * width));
        if let Some(p) = non_finite {
            faults.non_finite.fetch_min(p, Ordering::Relaxed);
        }
    }
}

/// Up to [`BATCH`] samples of one row gathered from its runs of covered pixels: their coordinates
/// and derivatives, and the runs of columns they go to.
struct Batch<const C: usize> {
    at: [[f32; 2]; BATCH],
    dx: [[f32; 2]; BATCH],
    dy: [[f32; 2]; BATCH],
    /// The row's columns the samples go to, in order (at most one run a sample).
    runs: [std::ops::Range<usize>; BATCH],
    run_count: usize,
    len: usize,
    texels: [[f32; C]; BATCH],
}

impl<const C: usize> Batch<C> {
    fn new() -> Self {
        Batch {
            at: [[0.0; 2]; BATCH],
            dx: [[0.0; 2]; BATCH],
            dy: [[0.0; 2]; BATCH],
            runs: std::array::from_fn(|_| 0..0),
            run_count: 0,
            len: 0,
            texels: [[0.0; C]; BATCH],
        }
    }

    /// Records that the samples just filled in go to columns `cols`.
    #[inline(always)]
    fn push(&mut self, cols: std::ops::Range<usize>) {
        self.len += cols.len();
        self.runs[self.run_count] = cols;
        self.run_count += 1;
    }

    /// Reads the batch's samples into their columns of the row `dst` (whose first pixel is pixel
    /// `first` of the image) and empties it; returns the first pixel whose coordinates or
    /// derivatives overflowed (sampled harmlessly; they make the call an error). The whole
    /// batch is checked at once (it vectorizes), and searched only when it fails.
    #[inline(always)]
    fn read<R: Sample<C>, S: Isa>(&mut self, isa: S, reader: &R, dst: &mut [f32], first: usize) -> Option<usize> {
        let n = self.len;
        if n == 0 {
            return None;
        }
        reader.sample_batch(isa, &self.at[..n], Some((&self.dx[..n], &self.dy[..n])), self.texels[..n].as_flattened_mut());
        let mut k = 0;
        for cols in &self.runs[..self.run_count] {
            dst[cols.start * C..cols.end * C].copy_from_slice(self.texels[k..k + cols.len()].as_flattened());
            k += cols.len();
        }
        let finite = |v: &[[f32; 2]]| v.as_flattened().iter().fold(true, |all, x| all & x.is_finite());
        let bad = if finite(&self.at[..n]) & finite(&self.dx[..n]) & finite(&self.dy[..n]) {
            None
        } else {
            let sample = (0..n).find(|&k| !(finite(&self.at[k..=k]) & finite(&self.dx[k..=k]) & finite(&self.dy[k..=k])));
            // The sample's column: its place among the runs' columns, in order.
            let cols = self.runs[..self.run_count].iter().flat_map(|c| c.clone());
            sample.and_then(|k| cols.clone().nth(k)).map(|col| first + col)
        };
        (self.len, self.run_count) = (0, 0);
        bad
    }
}

/// The AVX2 build against its portable twin (only where there is one).
#[cfg(all(test, target_arch = "x86_64", feature = "simd"))]
mod tests {
    use super::*;
    use crate::texture::{ColorSpace, Filter, Wrap};
    use crate::{ClipMesh, RasterOptions, Resolution, rasterize};

    /// Both builds of [`Rows::fill_row`] over every row of one image.
    struct Both<'a> {
        avx2: Avx2,
        rows: Rows<'a>,
        width: usize,
        out: [&'a mut [f32]; 2],
    }

    impl SampleJob for Both<'_> {
        fn run<const C: usize, R: Sample<C>>(self, reader: &R) {
            let [a, b] = self.out;
            let (mut planes_a, mut planes_b) = (PlaneCache::new(), PlaneCache::new());
            for (row, (a, b)) in a.chunks_mut(self.width * C).zip(b.chunks_mut(self.width * C)).enumerate() {
                self.rows.fill_row(Portable, reader, &mut planes_a, row, a);
                // SAFETY: `self.avx2` proves that the CPU has AVX2.
                unsafe { self.rows.fill_avx2(self.avx2, reader, &mut planes_b, row, b) };
            }
        }
    }

    /// The AVX2 build must give the same bits as the portable one (no FMA contraction).
    #[test]
    fn avx2_and_portable_builds_agree_bit_for_bit() {
        let avx2 = Avx2::detect()
            .expect("this test needs a CPU with AVX2 (the portable build, `--no-default-features`, has no AVX2 path to test)");
        // A receding plane: every level of detail.
        let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [20.0, 0.5, 0.99, 20.0], [-20.0, 0.5, 0.99, 20.0]];
        let tri = [[0u32, 1, 2], [0, 2, 3]];
        let (h, w) = (40, 64);
        let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(h, w).unwrap(), &RasterOptions::default()).unwrap();
        let uv = [[0.0, 0.0], [3.0, 0.0], [3.0, 40.0], [0.0, 40.0]];
        let faults = Faults { bad_id: AtomicUsize::new(usize::MAX), non_finite: AtomicUsize::new(usize::MAX) };
        let rows = Rows { frags: frags.view(), tri: &tri, uv: &uv, faults: &faults, simd: true };
        // RGB and RGBA, sides of any length and powers of two (which the AVX2 build reads eight
        // samples at a time, `quads8`), each wrap mode alone and paired with another.
        for (c, (tw, th)) in [(3, (29, 31)), (4, (29, 31)), (4, (32, 16))] {
            let texels: Vec<u8> = (0..tw * th * c).map(|i| (i * 37 % 256) as u8).collect();
            let tex = Texture::from_u8(&texels, tw, th, c, ColorSpace::Srgb).unwrap();
            for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
                for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::Mirror, Wrap::Border] {
                    for wraps in [[wrap, Wrap::Mirror], [wrap; 2]] {
                        let sampler = Sampler { filter, wrap: wraps, border: [0.5; 4], ..Default::default() };
                        let n = h as usize * w as usize * c;
                        let (mut a, mut b) = (vec![0.0f32; n], vec![1.0f32; n]);
                        with_reader(&tex, &sampler, Both { avx2, rows, width: w as usize, out: [&mut a, &mut b] });
                        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{c} channels, {filter:?} {wraps:?}");
                        assert!(a.iter().any(|&v| v > 0.0));
                    }
                }
            }
        }
    }
}
