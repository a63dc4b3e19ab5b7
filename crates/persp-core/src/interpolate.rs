//! Stage 8, **interpolate**: per-vertex attributes over the G-buffer.
//!
//! | mode | value at a pixel of triangle `t` with corners `i0, i1, i2` |
//! |------|------|
//! | `Perspective` | `sum_k b_k a[i_k]` with the perspective-correct `b` (paper eq. 16) |
//! | `Affine` | `sum_k lambda_k a[i_k]`, `lambda` linear in screen space (OpenGL `noperspective`) |
//! | `Flat` | `a[i0]`, the triangle's first corner (OpenGL's provoking vertex is the last; persp picks the first, as the issue asks) |
//!
//! Affine weights come from the perspective ones: `lambda_k = b_k w_k / sum_j b_j w_j` (and back:
//! `b_k = (lambda_k / w_k) / sum_j lambda_j / w_j`). On a triangle clipped by the near or far
//! plane, `affine` means what OpenGL does: linear in screen space over each piece of the clipped
//! polygon, whose new corners carry the true attribute values at the cut (see
//! [`TriangleData`](crate::TriangleData)). Empty pixels get 0.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fragments::{FragmentsRef, id_runs};
use crate::gl_layout::RowOrder;
use crate::input::VertexIndex;
use crate::setup::ClippedPiece;
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
use crate::simd::Avx2;
use crate::store::{self, Drain, FillRow, Stores, StreamPattern};
use crate::threads::{self, Execution};

/// How attributes vary across a triangle's image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InterpMode {
    #[default]
    Perspective,
    Affine,
    Flat,
}

impl std::str::FromStr for InterpMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "perspective" => Ok(InterpMode::Perspective),
            "affine" => Ok(InterpMode::Affine),
            "flat" => Ok(InterpMode::Flat),
            _ => Err(Error::argument("mode", format!("expected \"perspective\", \"affine\" or \"flat\", got {s:?}"))),
        }
    }
}

/// Per-vertex attributes: `values.len() == vertices * channels`, row-major.
#[derive(Debug, Clone, Copy)]
pub struct Attributes<'a> {
    pub values: &'a [f32],
    pub channels: usize,
}

impl<'a> Attributes<'a> {
    pub fn new(values: &'a [f32], channels: usize) -> Result<Self> {
        if channels == 0 || !values.len().is_multiple_of(channels) {
            return Err(Error::Shape {
                arg: "attr",
                expected: "an (N, C) array with C >= 1".into(),
                got: format!("{} values in rows of {channels}", values.len()),
            });
        }
        Ok(Attributes { values, channels })
    }

    pub fn vertices(&self) -> usize {
        self.values.len() / self.channels
    }

    fn row(&self, v: u32) -> &'a [f32] {
        &self.values[v as usize * self.channels..][..self.channels]
    }
}

/// Interpolates `attr` over `frags`, whose triangles are `tri` (the same array given to
/// rasterize). Returns `(H, W, C)` values, row-major. `exec`: the thread count, or an
/// [`Execution`] (threads and the `simd` switch).
///
/// ```
/// use persp_core::*;
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [3.0, -1.0, 0.0, 1.0], [-1.0, 3.0, 0.0, 1.0]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(2, 2).unwrap(),
///                       &RasterOptions::default()).unwrap();
/// // Color each vertex; the bottom-left pixel center is nearest vertex 0.
/// let attr = Attributes::new(&[1.0, 0.0, 0.0], 1).unwrap();
/// let out = interpolate(frags.view(), &tri, attr, InterpMode::Perspective, None).unwrap();
/// assert_eq!(out.len(), 4);
/// assert!((out[2] - 0.75).abs() < 1e-6); // pixel (row 1, col 0): NDC (-0.5, -0.5)
/// ```
pub fn interpolate<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: impl Into<Execution>,
) -> Result<Vec<f32>> {
    let mut out = zeroed_output(frags.res.pixels(), attr.channels)?;
    run(frags, tri, attr, mode, exec.into(), &mut out, Stores::Cached, StreamPattern::StagedRows, RowOrder::TopDown)?;
    Ok(out)
}

/// [`interpolate`] into an existing `(H, W, C)` buffer (every value is written), so that repeated
/// frames reuse its memory; written with streaming stores (`store`), as `rasterize_into` does,
/// in the pattern [`StreamPattern::for_this_cpu`] picks (in place: four channels go straight
/// from the register that blends each pixel).
pub fn interpolate_into<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: impl Into<Execution>,
    out: &mut [f32],
) -> Result<()> {
    run(frags, tri, attr, mode, exec.into(), out, Stores::Streaming, StreamPattern::for_this_cpu(), RowOrder::TopDown)
}

/// [`interpolate`] into `out` with its rows in the order `rows` (every value written, with
/// ordinary stores): bottom-up is nvdiffrast's layout, written in place rather than flipped after.
pub fn interpolate_rows_into<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: impl Into<Execution>,
    out: &mut [f32],
    rows: RowOrder,
) -> Result<()> {
    run(frags, tri, attr, mode, exec.into(), out, Stores::Cached, StreamPattern::StagedRows, rows)
}

#[allow(clippy::too_many_arguments)]
fn run<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: Execution,
    out: &mut [f32],
    stores: Stores,
    pattern: StreamPattern,
    image_rows: RowOrder,
) -> Result<()> {
    debug_assert!(stores == Stores::Cached || image_rows == RowOrder::TopDown, "the streaming writers write top-down");
    let tri = frags.rasterized_triangles("attr", tri, attr.vertices())?;
    let (width, c) = (frags.res.width(), attr.channels);
    if out.len() != frags.res.pixels() * c {
        return Err(Error::Shape {
            arg: "out",
            expected: format!("({}, {width}, {c}) values", frags.res.height()),
            got: format!("{} values", out.len()),
        });
    }
    let pool = threads::pool(threads::thread_count(exec.threads)?)?;
    let rows = Rows { frags, tri: &tri, attr, mode, simd: exec.simd };
    // The first pixel (in image order) whose tri_id names no triangle, found while filling.
    let first_bad = AtomicUsize::new(usize::MAX);
    let report = |row: usize, bad: Option<usize>| {
        if let Some(col) = bad {
            first_bad.fetch_min(row * width + col, Ordering::Relaxed);
        }
    };
    #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
    let _ = pattern; // the in-place writer is SSE code
    pool.install(|| match stores {
        Stores::Cached => out.par_chunks_mut(width * c).enumerate().for_each(|(i, dst)| {
            let row = image_rows.row(i, frags.res.height());
            report(row, rows.fill(row, 0..width, dst))
        }),
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        Stores::Streaming if exec.simd && pattern == StreamPattern::InPlace && c == 4 && (out.as_ptr() as usize).is_multiple_of(16) => {
            out.par_chunks_mut(width * c).enumerate().for_each(|(row, dst)| report(row, rows.stream_row4(row, dst)));
            store::fence();
        }
        Stores::Streaming => {
            out.par_chunks_mut(BAND_ROWS * width * c).enumerate().for_each_init(<[Vec<f32>; 2]>::default, |stages, (band, dst)| {
                stages.iter_mut().for_each(|stage| stage.resize(width * c, 0.0));
                let image_rows = dst.chunks_mut(width * c).map(|row| [bytemuck::cast_slice_mut(row)]);
                store::drain_rows(
                    stages,
                    image_rows,
                    Stores::Streaming,
                    BandRows { rows: &rows, first_row: band * BAND_ROWS, report: &report },
                );
            });
            store::fence();
        }
    });
    match first_bad.into_inner() {
        usize::MAX => Ok(()),
        p => Err(frags.bad_tri_id(p)),
    }
}

/// Rows a worker takes at a time in reused outputs (its rows' copies overlap the next row's work).
const BAND_ROWS: usize = 16;

/// Columns computed between two slices of the previous row's copy.
const SEGMENT: usize = 256;

/// What every output row is computed from.
struct Rows<'a> {
    frags: FragmentsRef<'a>,
    tri: &'a [[u32; 3]],
    attr: Attributes<'a>,
    mode: InterpMode,
    /// Whether to use the AVX2 build where the CPU has it.
    simd: bool,
}

impl Rows<'_> {
    /// Writes columns `cols` of image row `row` (`cols.len() * channels` values) into `dst`;
    /// returns the first column whose tri_id names no triangle (those pixels get 0).
    fn fill(&self, row: usize, cols: Range<usize>, dst: &mut [f32]) -> Option<usize> {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if let Some(avx2) = self.simd.then(Avx2::detect).flatten() {
            // SAFETY: `avx2` proves that the CPU has AVX2.
            return unsafe { self.fill_avx2(avx2, row, cols, dst) };
        }
        #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
        let _ = self.simd;
        self.fill_channels(row, cols, dst)
    }

    /// [`fill_row`](Self::fill_row) of a whole row of four channels into reused memory, each
    /// pixel's values stored from the register that blends them with a streaming store (`out`
    /// is 16-byte aligned): `StreamPattern::InPlace`, for the CPUs where stores that trickle out
    /// among the arithmetic beat a staged row copied in a burst. The same arithmetic as
    /// [`blend`], channel for channel, so the same bits.
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    fn stream_row4(&self, row: usize, out: &mut [f32]) -> Option<usize> {
        use crate::simd::weighted_sum4;
        use std::arch::x86_64::*;
        let Rows { frags, tri, attr, mode, .. } = *self;
        let width = frags.res.width();
        assert!(out.len() == width * 4 && (out.as_ptr() as usize).is_multiple_of(16));
        let bary = &frags.bary[row * width..][..width];
        let dst = out.as_mut_ptr();
        // SAFETY: (the stores) `col < width`: the four floats from 4 col are within `out`, and
        // 16-byte aligned as `out` is (asserted). SSE is part of the x86_64 baseline.
        let put = |col: usize, v: __m128| unsafe { _mm_stream_ps(dst.add(4 * col), v) };
        let mut first_bad = None;
        for (t, run) in id_runs(&frags.tri_id[row * width..][..width], 0..width) {
            if t < 0 || t as usize >= tri.len() {
                // SAFETY: SSE is part of the x86_64 baseline.
                run.clone().for_each(|col| put(col, unsafe { _mm_setzero_ps() }));
                if t != -1 {
                    first_bad = first_bad.or(Some(run.start));
                }
                continue;
            }
            // SAFETY: each attribute row holds `attr.channels` = 4 floats.
            let a = tri[t as usize].map(|v| unsafe { _mm_loadu_ps(attr.row(v).as_ptr()) });
            match mode {
                InterpMode::Flat => run.for_each(|col| put(col, a[0])),
                InterpMode::Perspective => run.for_each(|col| put(col, weighted_sum4(bary[col], &a))),
                InterpMode::Affine => {
                    run.for_each(|col| put(col, weighted_sum4(affine_weights(frags, t as u32, row * width + col, row, col), &a)))
                }
            }
        }
        first_bad
    }

    /// The same code compiled for AVX2 (no FMA, so the same bytes); `_avx2` proves the CPU has it.
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    #[target_feature(enable = "avx2")]
    fn fill_avx2(&self, _avx2: Avx2, row: usize, cols: Range<usize>, dst: &mut [f32]) -> Option<usize> {
        self.fill_channels(row, cols, dst)
    }

    /// [`fill_row`](Self::fill_row) with the channel count a constant where it is 1 to 4, so that
    /// the per-pixel loop has no inner loop (the same arithmetic either way).
    #[inline(always)]
    fn fill_channels(&self, row: usize, cols: Range<usize>, dst: &mut [f32]) -> Option<usize> {
        match self.attr.channels {
            1 => self.fill_row::<1>(row, cols, dst),
            2 => self.fill_row::<2>(row, cols, dst),
            3 => self.fill_row::<3>(row, cols, dst),
            4 => self.fill_row::<4>(row, cols, dst),
            _ => self.fill_row::<0>(row, cols, dst),
        }
    }

    /// Fills columns `cols` of one row into `out` (which starts at column `cols.start`); `C` is
    /// the channel count, or 0 for "`attr.channels`, not known until run time".
    #[inline(always)]
    fn fill_row<const C: usize>(&self, row: usize, cols: Range<usize>, out: &mut [f32]) -> Option<usize> {
        let Rows { frags, tri, attr, mode, .. } = *self;
        let width = frags.res.width();
        let c = if C == 0 { attr.channels } else { C };
        let ids = &frags.tri_id[row * width..][..cols.end];
        let bary = &frags.bary[row * width..][..cols.end];
        let mut first_bad = None;
        let first = cols.start;
        // Runs of pixels of one triangle share its three attribute rows.
        for (t, run) in id_runs(ids, cols) {
            let values = &mut out[(run.start - first) * c..(run.end - first) * c];
            if t < 0 || t as usize >= tri.len() {
                values.fill(0.0);
                if t != -1 {
                    first_bad = first_bad.or(Some(run.start));
                }
                continue;
            }
            let [i0, i1, i2] = tri[t as usize];
            let (a0, a1, a2) = (&attr.row(i0)[..c], &attr.row(i1)[..c], &attr.row(i2)[..c]);
            let pixels = run.clone().zip(values.chunks_exact_mut(c));
            match mode {
                InterpMode::Flat => values.chunks_exact_mut(c).for_each(|v| v.copy_from_slice(a0)),
                InterpMode::Perspective => pixels.for_each(|(col, v)| blend(bary[col], a0, a1, a2, v)),
                InterpMode::Affine => {
                    pixels.for_each(|(col, v)| blend(affine_weights(frags, t as u32, row * width + col, row, col), a0, a1, a2, v))
                }
            }
        }
        first_bad
    }
}

/// A band's rows of a reused output, for [`store::drain_rows`]: each row computed a segment of
/// columns at a time into its staging row, a slice of the previous row's copy after each.
struct BandRows<'a, R> {
    rows: &'a Rows<'a>,
    first_row: usize,
    /// Told the first column of each row whose tri_id names no triangle.
    report: &'a R,
}

impl<R: Fn(usize, Option<usize>)> FillRow<1, Vec<f32>> for BandRows<'_, R> {
    fn fill(&mut self, k: usize, stage: &mut Vec<f32>, drain: &mut Drain<'_, 1>) {
        let (width, c, row) = (self.rows.frags.res.width(), self.rows.attr.channels, self.first_row + k);
        let slice = drain.bytes().div_ceil(width.div_ceil(SEGMENT));
        let mut bad = None;
        for first in (0..width).step_by(SEGMENT) {
            let cols = first..(first + SEGMENT).min(width);
            bad = bad.or(self.rows.fill(row, cols.clone(), &mut stage[cols.start * c..cols.end * c]));
            drain.advance(slice, Stores::Streaming);
        }
        (self.report)(row, bad);
    }
}

/// `out = w0 a0 + w1 a1 + w2 a2`, channel by channel: a pixel's value from its triangle's corner
/// values `a0..a2` and its G-buffer weights `w` (perspective-correct already), bit for bit what
/// [`interpolate`] writes there in mode `Perspective` (every build: no fused multiply-add), so
/// that a caller needing a pixel's value once computes it on the spot rather than reading an
/// interpolated image back.
///
/// ```
/// use persp_core::interpolate::blend;
/// let mut out = [0.0f32; 2];
/// blend([0.25, 0.25, 0.5], &[4.0, 0.0], &[0.0, 8.0], &[2.0, 2.0], &mut out);
/// assert_eq!(out, [2.0, 3.0]);
/// ```
#[inline(always)]
pub fn blend(w: [f32; 3], a0: &[f32], a1: &[f32], a2: &[f32], out: &mut [f32]) {
    for (((o, x0), x1), x2) in out.iter_mut().zip(a0).zip(a1).zip(a2) {
        *o = w[0] * x0 + w[1] * x1 + w[2] * x2;
    }
}

/// A zero-filled `pixels * channels` output, or an error if it cannot be allocated (a huge
/// channel count must not abort the process).
fn zeroed_output(pixels: usize, channels: usize) -> Result<Vec<f32>> {
    let n = pixels.checked_mul(channels).filter(|n| n.checked_mul(4).is_some_and(|b| b <= isize::MAX as usize));
    let too_big = || Error::OutOfMemory { arg: "attr", bytes: pixels as u128 * channels as u128 * 4 };
    crate::alloc::zeroed("attr", n.ok_or_else(too_big)?)
}

/// Screen-space weights of pixel `p` (module doc).
fn affine_weights(frags: FragmentsRef, t: u32, p: usize, row: usize, col: usize) -> [f32; 3] {
    let pieces = frags.triangles.affine_pieces_of(t);
    if pieces.is_empty() {
        let b = frags.bary[p];
        let w = frags.triangles.vertex_w(t);
        let bw = [b[0] * w[0], b[1] * w[1], b[2] * w[2]];
        let sum = bw[0] + bw[1] + bw[2];
        return bw.map(|v| v / sum);
    }
    let (piece, l) = ClippedPiece::containing(pieces, [col as f64 + 0.5, row as f64 + 0.5]);
    let mut lambda = [0.0f64; 3];
    for (k, lk) in l.iter().enumerate() {
        for (out, b) in lambda.iter_mut().zip(piece.bary[k]) {
            *out += lk * b;
        }
    }
    lambda.map(|v| v as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClipMesh, RasterOptions, Resolution, rasterize};

    /// Reused outputs written pixel by pixel in place (`StreamPattern::InPlace`, 4 channels)
    /// hold the bytes of a fresh output, in every mode, on a ground plane the near plane clips
    /// (affine weights per piece) with empty pixels above it and small triangles over it; other
    /// channel counts take the staged path, checked the same way.
    #[test]
    fn both_stream_patterns_write_the_values_of_a_fresh_output() {
        let mut pos = vec![[-2.0, -1.0, -1.5, 0.5], [2.0, -1.0, -1.5, 0.5], [60.0, 0.2, 59.0, 60.0], [-60.0, 0.2, 59.0, 60.0]];
        let mut tri = vec![[0u32, 1, 2], [0, 2, 3]];
        for k in 0..12 {
            let (x, y) = (-0.9 + 0.15 * k as f32, -0.6 + 0.05 * k as f32);
            let first = pos.len() as u32;
            pos.extend([[x, y, 0.1, 1.0], [x + 0.1, y, 0.2, 1.0], [x, y + 0.1, 0.3, 1.0]]);
            tri.push([first, first + 1, first + 2]);
        }
        let res = Resolution::new(48, 100).unwrap();
        let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
        assert!(!frags.triangles.pieces_of(0).is_empty() && frags.tri_id.contains(&-1) && frags.tri_id.iter().any(|&t| t > 1));
        for c in [4, 3] {
            let values: Vec<f32> = (0..pos.len() * c).map(|i| (i as f32 * 0.37).sin() * 10.0).collect();
            let attr = Attributes::new(&values, c).unwrap();
            for mode in [InterpMode::Perspective, InterpMode::Affine, InterpMode::Flat] {
                let fresh = interpolate(frags.view(), &tri, attr, mode, None).unwrap();
                for pattern in [StreamPattern::StagedRows, StreamPattern::InPlace] {
                    let mut reused = vec![f32::NAN; fresh.len()];
                    assert!((reused.as_ptr() as usize).is_multiple_of(16), "the in-place path needs 16-byte alignment");
                    run(frags.view(), &tri, attr, mode, Some(2).into(), &mut reused, Stores::Streaming, pattern, RowOrder::TopDown)
                        .unwrap();
                    let same = reused.iter().zip(&fresh).all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "{c} channels, {mode:?}, {pattern:?}");
                }
            }
        }
        // A bad id is reported at its pixel either way.
        let mut bad = frags.clone();
        bad.tri_id[1234] = 99;
        let values = vec![1.0f32; pos.len() * 4];
        let attr = Attributes::new(&values, 4).unwrap();
        for pattern in [StreamPattern::StagedRows, StreamPattern::InPlace] {
            let mut out = vec![0.0f32; res.pixels() * 4];
            let e = run(
                bad.view(),
                &tri,
                attr,
                InterpMode::Perspective,
                Execution::default(),
                &mut out,
                Stores::Streaming,
                pattern,
                RowOrder::TopDown,
            )
            .unwrap_err();
            assert!(matches!(e, Error::IndexOutOfRange { element: 1234, .. }), "{pattern:?}: {e}");
        }
    }
}
