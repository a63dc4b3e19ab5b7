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
use crate::fragments::{FragmentsRef, id_runs};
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
    run(tex, frags, tri, uv, sampler, exec.into(), &mut out, Stores::Cached)?;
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
    run(tex, frags, tri, uv, sampler, exec.into(), out, Stores::Streaming)
}

#[allow(clippy::too_many_arguments)]
fn run<I: VertexIndex>(
    tex: &Texture,
    frags: FragmentsRef,
    tri: &[[I; 3]],
    uv: &[[f32; 2]],
    sampler: &Sampler,
    exec: Execution,
    out: &mut [f32],
    stores: Stores,
) -> Result<()> {
    sampler.check()?;
    check_finite("uv", uv)?;
    let tri = frags.rasterized_triangles("uv", tri, uv.len())?;
    let (height, width, c) = (frags.res.height(), frags.res.width(), tex.channels());
    if out.len() != frags.res.pixels() * c {
        return Err(Error::Shape {
            arg: "out",
            expected: format!("({height}, {width}, {c}) values"),
            got: format!("{} values", out.len()),
        });
    }
    let faults = Faults { bad_id: AtomicUsize::new(usize::MAX), non_finite: AtomicUsize::new(usize::MAX) };
    let pool = threads::pool(threads::thread_count(exec.threads)?)?;
    let rows = Rows { frags, tri: &tri, uv, faults: &faults, simd: exec.simd };
    pool.install(|| with_reader(tex, sampler, Pixels { rows, out, stores }));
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
    out: &'a mut [f32],
    stores: Stores,
}

impl SampleJob for Pixels<'_> {
    fn run<const C: usize, R: Sample<C>>(self, reader: &R) {
        let Pixels { rows, out, stores } = self;
        let width = rows.frags.res.width();
        match stores {
            Stores::Cached => out.par_chunks_mut(width * C).enumerate().for_each(|(row, dst)| rows.fill(reader, row, dst)),
            Stores::Streaming => {
                out.par_chunks_mut(width * C).enumerate().for_each_init(
                    || vec![0.0f32; width * C],
                    |stage, (row, dst)| {
                        rows.fill(reader, row, stage);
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
    /// Writes image row `row` (`width * C` values) into `dst`.
    fn fill<const C: usize, R: Sample<C>>(&self, reader: &R, row: usize, dst: &mut [f32]) {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if let Some(avx2) = self.simd.then(Avx2::detect).flatten() {
            // SAFETY: `avx2` proves that the CPU has AVX2.
            return unsafe { self.fill_avx2(avx2, reader, row, dst) };
        }
        #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
        let _ = self.simd;
        self.fill_row(Portable, reader, row, dst)
    }

    /// The same code compiled for AVX2 (no FMA, so the same bytes).
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    #[target_feature(enable = "avx2")]
    fn fill_avx2<const C: usize, R: Sample<C>>(&self, avx2: Avx2, reader: &R, row: usize, dst: &mut [f32]) {
        self.fill_row(avx2, reader, row, dst)
    }

    /// Writes image row `row` into `dst` with the reads of `isa` (whose build the caller is
    /// compiled for).
    #[inline(always)]
    fn fill_row<const C: usize, R: Sample<C>, S: Isa>(&self, isa: S, reader: &R, row: usize, dst: &mut [f32]) {
        let Rows { frags, tri, uv, faults, .. } = *self;
        let width = frags.res.width();
        let ids = &frags.tri_id[row * width..][..width];
        let bary = &frags.bary[row * width..][..width];
        let mut non_finite = None;
        // Runs of pixels of one triangle share its corners and weight planes.
        for (t, cols) in id_runs(ids, 0..width) {
            let (end, texels) = (cols.end, &mut dst[cols.start * C..cols.end * C]);
            if t < 0 || t as usize >= tri.len() {
                texels.fill(0.0);
                if t != -1 {
                    faults.bad_id.fetch_min(row * width + cols.start, Ordering::Relaxed);
                }
                continue;
            }
            let corners = tri[t as usize].map(|v| uv[v as usize]);
            let (us, vs) = (corners.map(|c| c[0] as f64), corners.map(|c| c[1] as f64));
            let planes = frags.triangles.planes_of(t as u32);
            // Batch by batch: coordinates and derivatives first, then the texture reads.
            for (cols, texels) in cols.step_by(BATCH).map(|c| c..(c + BATCH).min(end)).zip(texels.chunks_mut(BATCH * C)) {
                let (mut at, mut dx, mut dy) = ([[0.0f32; 2]; BATCH], [[0.0f32; 2]; BATCH], [[0.0f32; 2]; BATCH]);
                let n = cols.len();
                for (k, col) in cols.clone().enumerate() {
                    blend(bary[col], &corners[0], &corners[1], &corners[2], &mut at[k]);
                }
                // An edge-on triangle (no planes) covers no pixel; its derivatives stay zero.
                if let Some(planes) = &planes {
                    perspective_pair_gradients(planes, row, cols.clone(), us, vs, &mut dx, &mut dy);
                }
                reader.sample_batch(isa, &at[..n], Some((&dx[..n], &dy[..n])), texels);
                // Overflowed values (from huge per-vertex ones) were sampled harmlessly; they
                // make the call an error. The whole batch is checked at once (it vectorizes),
                // and searched only when it fails.
                let finite = |v: &[[f32; 2]]| v.as_flattened().iter().fold(true, |all, x| all & x.is_finite());
                if !(finite(&at[..n]) & finite(&dx[..n]) & finite(&dy[..n])) {
                    let bad = (0..n).find(|&k| !(finite(&at[k..=k]) & finite(&dx[k..=k]) & finite(&dy[k..=k])));
                    non_finite = non_finite.or(bad.map(|k| row * width + cols.start + k));
                }
            }
        }
        if let Some(p) = non_finite {
            faults.non_finite.fetch_min(p, Ordering::Relaxed);
        }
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
            for (row, (a, b)) in a.chunks_mut(self.width * C).zip(b.chunks_mut(self.width * C)).enumerate() {
                self.rows.fill_row(Portable, reader, row, a);
                // SAFETY: `self.avx2` proves that the CPU has AVX2.
                unsafe { self.rows.fill_avx2(self.avx2, reader, row, b) };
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
