//! Stage 7, **resolve**: a band of tiles' visibility (winner and depth per pixel) into the
//! G-buffer, one image row at a time.
//!
//! Once per run of pixels with the same winner, its weight planes are read from what setup
//! computed (`SetupBatch::planes`). Once per covered pixel they give
//! `q_i = b_i / w` (setup's module doc),
//! then `w = 1 / sum q` (paper eq. 12) and `b_i = q_i / sum q` (eq. 16), in f64, rounded once to
//! f32. Runs of pixels with the same winner share the planes' row parts, and the loop over a run
//! vectorizes. Empty pixels get `tri_id = -1`, zero weights, and `+inf` depth and w. So does a
//! covered center where `1/w <= 0` or where a weight leaves `[-1, 2]`: snapping can move an edge
//! lying within 1/256 pixel of its plane's horizon (a ground plane reaching 10^6 away) past it,
//! where no point of the triangle projects (legitimate weights at snapped edges are off by
//! about 1/256 pixel over the triangle's width, far inside that range).
//!
//! Into reused buffers the G-buffer is written with non-temporal stores (`store`), which write it
//! without first reading it, in the [`StreamPattern`] this CPU takes fastest: each row resolved
//! into a staging buffer (in L2) and then copied in one stream per plane, or each tile's row
//! written where it is resolved, a wholly covered tile's straight from the vector registers.

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::binning::TILE_W;
use crate::fragments::{GBufferMut, id_runs};
use crate::raster::{EMPTY, SolePiece, TileScratch};
use crate::setup::{Plane, SetupBatch};
use crate::store::{self, PiecewiseCopy, Stores};

/// How resolve's non-temporal stores reach a reused G-buffer. The two write the same bytes; they
/// differ in speed by CPU (measured on S1, two triangles filling a 3840 x 2160 G-buffer):
///
/// - on an Intel Xeon (2 cores), resolving into tile-row pieces of the four planes took 23-28 ms
///   against 8.3 ms for rows staged and copied as long runs of each plane;
/// - on an AMD EPYC (Zen 4, 2 cores), writing in place took 18.7 ms at 1 thread against 27.7 ms
///   staged (11.1 against 16.2 ms at 2 threads, medians of 12 frames interleaved in one run):
///   there four interleaved streams of 16-byte stores write as fast as one (26 GB/s, the
///   machine's floor), and a staged row's copy, a burst of stores at the memory's pace, stalls
///   the arithmetic instead of running under it. S3 (100k small triangles, few wholly covered
///   tiles) took the same time either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamPattern {
    /// Each image row staged, then copied one sequential stream per plane.
    StagedRows,
    /// Each tile's row written in place as it is resolved.
    InPlace,
}

impl StreamPattern {
    /// The faster pattern for this CPU: in place on AMD processors with AVX2 (the in-place
    /// writer is AVX2 code), staged rows elsewhere.
    pub fn for_this_cpu() -> StreamPattern {
        if crate::simd::avx2_available() && crate::simd::cpu_is_amd() { StreamPattern::InPlace } else { StreamPattern::StagedRows }
    }
}

/// One image row of the G-buffer, as slices of the output planes.
pub struct GBufferRow<'a> {
    pub tri_id: &'a mut [i32],
    pub bary: &'a mut [[f32; 3]],
    pub depth: &'a mut [f32],
    pub w: &'a mut [f32],
}

impl<'a> GBufferRow<'a> {
    /// The rows of `band`, a band of output planes `width` wide, top to bottom.
    pub fn rows_of(band: GBufferMut<'a>, width: usize) -> impl Iterator<Item = GBufferRow<'a>> {
        let GBufferMut { tri_id, bary, depth, w } = band;
        tri_id
            .chunks_mut(width)
            .zip(bary.chunks_mut(width))
            .zip(depth.chunks_mut(width))
            .zip(w.chunks_mut(width))
            .map(|(((tri_id, bary), depth), w)| GBufferRow { tri_id, bary, depth, w })
    }

    /// Columns `cols` of the row.
    fn span(&mut self, cols: std::ops::Range<usize>) -> GBufferRow<'_> {
        GBufferRow { tri_id: self.tri_id, bary: self.bary, depth: self.depth, w: self.w }.into_span(cols)
    }

    /// Columns `cols` of the row, keeping its borrow.
    fn into_span(self, cols: std::ops::Range<usize>) -> GBufferRow<'a> {
        GBufferRow { tri_id: &mut self.tri_id[cols.clone()], bary: &mut self.bary[cols.clone()], depth: &mut self.depth[cols.clone()], w: &mut self.w[cols] }
    }

    /// Copies `src` (as long) into the row, plane by plane.
    fn copy_from(&mut self, src: &GBufferRow<'_>, stores: Stores) {
        stores.copy(self.tri_id, src.tri_id);
        stores.copy(self.bary, src.bary);
        stores.copy(self.depth, src.depth);
        stores.copy(self.w, src.w);
    }

    /// Columns `cols.0..=cols.1` of row `local_row` of `band`, a band of output planes `width`
    /// wide (the slices a worker owns).
    pub fn in_band(band: &'a mut GBufferMut<'_>, width: usize, local_row: usize, cols: (i64, i64)) -> Self {
        let span = local_row * width + cols.0 as usize..local_row * width + cols.1 as usize + 1;
        GBufferRow { tri_id: band.tri_id, bary: band.bary, depth: band.depth, w: band.w }.into_span(span)
    }
}

/// Resolves a band of image rows into `band` (its planes, `width` pixels a row, starting at image
/// row `first_row`). `tiles` are the band's tiles, left to right, rastered by
/// `raster::raster_tile`.
///
/// Each row is resolved into a staging row, then copied to the image in one sequential stream
/// per plane: memory takes long runs of stores much faster than pieces of the four planes in
/// turn (measured on a 4K G-buffer: 8.3 ms against 23-28 ms for 256-byte pieces, whether of a
/// tile row or of consecutive tiles along a row). The copy of a row is spread over the
/// resolving of the next one (a slice of it after each tile), so that its streaming stores
/// drain to memory under the arithmetic instead of after it; two staging rows alternate.
#[allow(clippy::too_many_arguments)]
pub fn resolve_band(
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
    simd: bool,
    stores: Stores,
    pattern: StreamPattern,
) {
    #[cfg(target_arch = "x86_64")]
    if simd && crate::simd::avx2_available() {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        unsafe {
            if stores == Stores::Streaming && pattern == StreamPattern::InPlace {
                resolve_band_in_place(first_row, tiles, batches, stage, band, width);
            } else {
                resolve_band_avx2(first_row, tiles, batches, stage, band, width, stores);
            }
        }
        return;
    }
    let _ = pattern; // the in-place writer is AVX2 code
    resolve_band_generic::<false>(first_row, tiles, batches, stage, band, width, stores);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn resolve_band_avx2(
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
    stores: Stores,
) {
    resolve_band_generic::<true>(first_row, tiles, batches, stage, band, width, stores);
}

/// `AVX2`: whether the CPU has AVX2 (the caller is compiled for it), so that runs can take the
/// hand-vectorized kernel.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn resolve_band_generic<const AVX2: bool>(
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
    stores: Stores,
) {
    let RowStaging { rows: [even, odd], weights } = stage;
    even.resize(width);
    odd.resize(width);
    let mut previous = None;
    let mut local = 0;
    for image_row in GBufferRow::rows_of(band, width) {
        let (current, staged_before) = if local % 2 == 0 { (&mut *even, &*odd) } else { (&mut *odd, &*even) };
        let mut drain = previous.take().map(|dst| Drain::new(dst, staged_before));
        resolve_row::<AVX2>(first_row + local as i64, local, tiles, batches, current, weights, drain.as_mut(), stores);
        if let Some(drain) = drain.as_mut() {
            drain.advance(usize::MAX, stores);
        }
        previous = Some(image_row);
        local += 1;
    }
    if let Some(dst) = previous {
        let last = if (local - 1) % 2 == 0 { &*even } else { &*odd };
        Drain::new(dst, last).advance(usize::MAX, stores);
    }
}

/// Resolves image row `row` (row `local` of the band's `tiles`) into `staged`, and copies a
/// slice of `drain` after each tile.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn resolve_row<const AVX2: bool>(
    row: i64,
    local: usize,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    staged: &mut StagedRow,
    weights: &mut Weights,
    mut drain: Option<&mut Drain<'_>>,
    stores: Stores,
) {
    let width = staged.w.len();
    let slice = drain.as_ref().map_or(0, |d| d.bytes().div_ceil(tiles.len()));
    for (tile_col, tile) in tiles.iter().enumerate() {
        let first = tile_col * TILE_W;
        let n = TILE_W.min(width - first);
        resolve_tile_row::<AVX2>(tile, local, row, first, batches, &mut staged.span(first..first + n), weights);
        if let Some(drain) = drain.as_deref_mut() {
            drain.advance(slice, stores);
        }
    }
}

/// Resolves the row `local` of `tile` (image row `row`, from image column `first_col`) into
/// `out`, as wide as the tile.
#[inline(always)]
fn resolve_tile_row<const AVX2: bool>(
    tile: &TileScratch,
    local: usize,
    row: i64,
    first_col: usize,
    batches: &[SetupBatch],
    out: &mut GBufferRow<'_>,
    weights: &mut Weights,
) {
    let n = out.w.len();
    let first_col = first_col as i64;
    if tile.empty {
        return clear(out, 0..n);
    }
    match tile.sole {
        Some(sole) => {
            let row_part = sole.depth.row_part(row as f64);
            for (i, z) in out.depth.iter_mut().enumerate() {
                // The column through i32: the same exact integer in f64, and a conversion
                // that vectorizes.
                *z = sole.depth.at(first_col as f64 + (i as i32) as f64, row_part) as f32;
            }
            resolve_triangle::<AVX2>(sole.id, row, first_col, batches, out, weights, 0..n);
        }
        None => {
            let ids = &tile.id[local * TILE_W..][..n];
            out.depth.copy_from_slice(&tile.depth[local * TILE_W..][..n]);
            for (id, run) in id_runs(ids, 0..n) {
                if id == EMPTY {
                    clear(out, run);
                } else {
                    resolve_triangle::<AVX2>(id, row, first_col, batches, out, weights, run);
                }
            }
        }
    }
}

/// [`resolve_band`] with [`StreamPattern::InPlace`]: each tile's row is resolved where it goes
/// in the image, with non-temporal stores. A tile one piece covers is written straight from the
/// vector registers ([`sole_row_in_place`]); any other tile's row is resolved into a staging
/// span (in L1) and copied from there.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn resolve_band_in_place(
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
) {
    let RowStaging { rows: [staged, _], weights } = stage;
    staged.resize(TILE_W);
    for (local, mut image_row) in GBufferRow::rows_of(band, width).enumerate() {
        let row = first_row + local as i64;
        let mut staged_tile = |tile_col: usize, image_row: &mut GBufferRow<'_>| {
            let first = tile_col * TILE_W;
            let n = TILE_W.min(width - first);
            let mut out = staged.span(0..n);
            resolve_tile_row::<true>(&tiles[tile_col], local, row, first, batches, &mut out, weights);
            image_row.span(first..first + n).copy_from(&out, Stores::Streaming);
        };
        let mut tile_col = 0;
        while tile_col < tiles.len() {
            let Some(run) = InPlaceRun::of(&tiles[tile_col]) else {
                staged_tile(tile_col, &mut image_row);
                tile_col += 1;
                continue;
            };
            // The tiles after it of the same kind (empty, or the same piece alone) continue
            // its run of the row.
            let tiles_in_run = 1 + tiles[tile_col + 1..].iter().take_while(|t| InPlaceRun::of(t) == Some(run)).count();
            let (first, end) = (tile_col * TILE_W, ((tile_col + tiles_in_run) * TILE_W).min(width));
            let mut dst = image_row.span(first..end);
            let written = match run {
                InPlaceRun::Empty => empty_row_in_place(&mut dst),
                InPlaceRun::Sole(sole) => sole_row_in_place(sole, row, first, batches, &mut dst),
            };
            if !written {
                for t in tile_col..tile_col + tiles_in_run {
                    staged_tile(t, &mut image_row);
                }
            }
            tile_col += tiles_in_run;
        }
    }
}

/// A tile whose rows [`resolve_band_in_place`] writes straight from registers.
#[derive(Clone, Copy, PartialEq)]
enum InPlaceRun {
    Empty,
    Sole(SolePiece),
}

impl InPlaceRun {
    fn of(tile: &TileScratch) -> Option<InPlaceRun> {
        if tile.empty { Some(InPlaceRun::Empty) } else { tile.sole.map(InPlaceRun::Sole) }
    }
}

/// Whether the in-place writers can take `dst`: a multiple of 4 pixels wide, and every plane
/// 16-byte aligned at its start (and so at every 4th pixel), as streaming stores need.
fn streamable(dst: &GBufferRow<'_>) -> bool {
    let aligned = |p: *const u8| (p as usize).is_multiple_of(16);
    let planes = [dst.tri_id.as_ptr().cast(), dst.bary.as_ptr().cast(), dst.depth.as_ptr().cast(), dst.w.as_ptr().cast()];
    dst.w.len().is_multiple_of(4) && planes.into_iter().all(aligned)
}

/// Writes `dst` empty ([`clear`]'s values) with streaming stores, if it is [`streamable`];
/// returns whether it did.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn empty_row_in_place(dst: &mut GBufferRow<'_>) -> bool {
    use std::arch::x86_64::*;
    if !streamable(dst) {
        return false;
    }
    let (ids, zero, inf) = (_mm_castsi128_ps(_mm_set1_epi32(-1)), _mm_setzero_ps(), _mm_set1_ps(f32::INFINITY));
    for i in (0..dst.w.len()).step_by(4) {
        // SAFETY: as in `stream_sole_row`: i + 4 <= the planes' length, 16-byte aligned there.
        unsafe {
            _mm_stream_ps(dst.tri_id.as_mut_ptr().add(i).cast(), ids);
            let b = dst.bary.as_mut_ptr().add(i).cast::<f32>();
            for j in 0..3 {
                _mm_stream_ps(b.add(4 * j), zero);
            }
            _mm_stream_ps(dst.depth.as_mut_ptr().add(i), inf);
            _mm_stream_ps(dst.w.as_mut_ptr().add(i), inf);
        }
    }
    true
}

/// Writes a row of the tiles that `sole` covers wholly into `dst` (from image column
/// `first_col`), four pixels a step: the values of [`resolve_tile_row`], computed by the same
/// operations ([`Plane::at`] for the depth, [`Weights4`] for the rest), stored with
/// non-temporal stores. Writes nothing and returns false where it cannot (`dst` not
/// [`streamable`]). Returns false too, having
/// written, if some pixel is [`unresolvable`]; the caller then writes the row over.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sole_row_in_place(sole: SolePiece, row: i64, first_col: usize, batches: &[SetupBatch], dst: &mut GBufferRow<'_>) -> bool {
    let n = dst.w.len();
    if !streamable(dst) {
        return false;
    }
    let id = sole.id as usize;
    let planes = batches[id / BATCH_PRIMITIVES].planes[id % BATCH_PRIMITIVES];
    let row_parts = planes.map(|p| p.row_part(row as f64));
    let ok = if run_resolvable(&planes, row_parts, first_col as f64, (first_col + n - 1) as f64) {
        stream_sole_row::<false>(sole, row, first_col, &planes, row_parts, dst)
    } else {
        stream_sole_row::<true>(sole, row, first_col, &planes, row_parts, dst)
    };
    if !ok {
        // Rare (module doc); the rewrite must land after these stores.
        store::fence();
    }
    ok
}

/// [`sole_row_in_place`]'s loop, on a checked row; returns whether every pixel was resolvable.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn stream_sole_row<const TEST_WEIGHTS: bool>(
    sole: SolePiece,
    row: i64,
    first_col: usize,
    planes: &[Plane; 3],
    row_parts: [f64; 3],
    dst: &mut GBufferRow<'_>,
) -> bool {
    use std::arch::x86_64::*;
    let kernel = Weights4::new(planes, row_parts);
    let (depth_a, depth_row) = (_mm256_set1_pd(sole.depth.a), _mm256_set1_pd(sole.depth.row_part(row as f64)));
    let ids = _mm_castsi128_ps(_mm_set1_epi32(sole.id as i32));
    let four = _mm256_set1_pd(4.0);
    let mut col = _mm256_add_pd(_mm256_set1_pd(first_col as f64), _mm256_set_pd(3.0, 2.0, 1.0, 0.0));
    let mut ok = _mm_castsi128_ps(_mm_set1_epi32(-1));
    for i in (0..dst.w.len()).step_by(4) {
        let z = _mm256_cvtpd_ps(_mm256_add_pd(_mm256_mul_pd(depth_a, col), depth_row));
        let (bary, w, good) = kernel.at::<TEST_WEIGHTS>(col, z);
        // SAFETY: i + 4 <= the length of every plane of `dst` (a multiple of 4; 3 floats a
        // pixel in `bary`), and each plane is 16-byte aligned at its start and so at every
        // 4th pixel (the caller checked both).
        unsafe {
            _mm_stream_ps(dst.tri_id.as_mut_ptr().add(i).cast(), ids);
            let b = dst.bary.as_mut_ptr().add(i).cast::<f32>();
            for (j, v) in bary.iter().enumerate() {
                _mm_stream_ps(b.add(4 * j), *v);
            }
            _mm_stream_ps(dst.depth.as_mut_ptr().add(i), z);
            _mm_stream_ps(dst.w.as_mut_ptr().add(i), w);
        }
        ok = _mm_and_ps(ok, good);
        col = _mm256_add_pd(col, four);
    }
    _mm_movemask_ps(ok) == 0xF
}

/// A staged row on its way to its place in the image, copied a slice at a time, plane after
/// plane (each plane one sequential stream).
struct Drain<'a> {
    planes: [PiecewiseCopy<'a>; 4],
}

impl<'a> Drain<'a> {
    fn new(dst: GBufferRow<'a>, src: &'a StagedRow) -> Self {
        let planes = [
            PiecewiseCopy::new(dst.tri_id, &src.tri_id),
            PiecewiseCopy::new(dst.bary, &src.bary),
            PiecewiseCopy::new(dst.depth, &src.depth),
            PiecewiseCopy::new(dst.w, &src.w),
        ];
        Drain { planes }
    }

    /// The bytes of the whole row.
    fn bytes(&self) -> usize {
        self.planes.iter().map(PiecewiseCopy::remaining).sum()
    }

    /// Copies at least `bytes` more, or all that is left.
    fn advance(&mut self, mut bytes: usize, stores: Stores) {
        for plane in &mut self.planes {
            while bytes > 0 && plane.remaining() > 0 {
                bytes = bytes.saturating_sub(plane.advance(bytes, stores));
            }
        }
    }
}

/// Empties `run` of `out`.
fn clear(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    out.tri_id[run.clone()].fill(-1);
    out.bary[run.clone()].fill([0.0; 3]);
    out.depth[run.clone()].fill(f32::INFINITY);
    out.w[run].fill(f32::INFINITY);
}

/// Resolves `run` of `out` (whose depths are already there), pixels of triangle `id` in image
/// row `row`; `out` starts at image column `first_col`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn resolve_triangle<const AVX2: bool>(
    id: u32,
    row: i64,
    first_col: i64,
    batches: &[SetupBatch],
    out: &mut GBufferRow<'_>,
    weights: &mut Weights,
    run: std::ops::Range<usize>,
) {
    let planes = batches[id as usize / BATCH_PRIMITIVES].planes[id as usize % BATCH_PRIMITIVES];
    let r = row as f64;
    let row_parts = planes.map(|p| p.row_part(r));
    out.tri_id[run.clone()].fill(id as i32);
    let run_col = (first_col + run.start as i64) as f64;
    let (depth, bary, w) = (&out.depth[run.clone()], &mut out.bary[run.clone()], &mut out.w[run.clone()]);
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `AVX2` says the CPU has AVX2.
    let bad = if AVX2 { unsafe { resolve_run_avx2(&planes, row_parts, run_col, depth, weights, bary, w) } } else { resolve_run(&planes, row_parts, run_col, depth, weights, bary, w) };
    #[cfg(not(target_arch = "x86_64"))]
    let bad = resolve_run(&planes, row_parts, run_col, depth, weights, bary, w);
    // Unresolvable centers (module doc) are rare: blank them in a second pass over the staged
    // run, so that the pass above stays branch-free and vectorized.
    if bad {
        blank_unresolvable(out, run);
    }
}

/// The weights and `w` of a run of pixels of one triangle, whose `depth`s are given: the
/// vectorized heart of resolve. Computed into the separate arrays of `b` first (they vectorize 4
/// doubles wide), then interleaved. Returns whether some pixel is [`unresolvable`], found in the same
/// branch-free pass.
#[inline(always)]
fn resolve_run(
    planes: &[Plane; 3],
    row_parts: [f64; 3],
    first_col: f64,
    depth: &[f32],
    b: &mut Weights,
    bary: &mut [[f32; 3]],
    w: &mut [f32],
) -> bool {
    let n = w.len();
    let mut bad = false;
    for i in 0..n {
        let c = first_col + (i as i32) as f64;
        let q = [0, 1, 2].map(|k| planes[k].at(c, row_parts[k]));
        let inv = 1.0 / (q[0] + q[1] + q[2]);
        for k in 0..3 {
            b[k][i] = (q[k] * inv) as f32;
        }
        w[i] = inv as f32;
        bad |= unresolvable(depth[i], w[i], [b[0][i], b[1][i], b[2][i]]);
    }
    for (i, out) in bary.iter_mut().enumerate() {
        *out = [b[0][i], b[1][i], b[2][i]];
    }
    bad
}

/// [`resolve_run`] four pixels at a time in AVX2 registers (the compiler's own vectorization of
/// it spends most of its instructions converting and shuffling), weights interleaved in
/// registers, then the rest through `resolve_run`. The same operations in the same order,
/// without FMA, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn resolve_run_avx2(
    planes: &[Plane; 3],
    row_parts: [f64; 3],
    first_col: f64,
    depth: &[f32],
    b: &mut Weights,
    bary: &mut [[f32; 3]],
    w: &mut [f32],
) -> bool {
    let n = w.len();
    if n < 4 {
        return resolve_run(planes, row_parts, first_col, depth, b, bary, w);
    }
    let vectors = n / 4 * 4;
    let kernel = Weights4::new(planes, row_parts);
    // Long runs test their weights once, at their ends (short ones would spend more on it).
    let (depth_v, bary_v, w_v) = (&depth[..vectors], &mut bary[..vectors], &mut w[..vectors]);
    let ok = if n >= 16 && run_resolvable(planes, row_parts, first_col, first_col + (n - 1) as f64) {
        weights_run4::<false>(&kernel, first_col, depth_v, bary_v, w_v)
    } else {
        weights_run4::<true>(&kernel, first_col, depth_v, bary_v, w_v)
    };
    let tail = resolve_run(planes, row_parts, first_col + vectors as f64, &depth[vectors..], b, &mut bary[vectors..], &mut w[vectors..]);
    tail | !ok
}

/// [`resolve_run_avx2`]'s loop over a run of `w.len()` pixels (a multiple of 4) from column
/// `first_col`; returns whether every pixel was resolvable.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn weights_run4<const TEST_WEIGHTS: bool>(kernel: &Weights4, first_col: f64, depth: &[f32], bary: &mut [[f32; 3]], w: &mut [f32]) -> bool {
    use std::arch::x86_64::*;
    assert!(w.len().is_multiple_of(4) && depth.len() == w.len() && bary.len() == w.len());
    let four = _mm256_set1_pd(4.0);
    let mut col = _mm256_add_pd(_mm256_set1_pd(first_col), _mm256_set_pd(3.0, 2.0, 1.0, 0.0));
    let mut ok = _mm_castsi128_ps(_mm_set1_epi32(-1));
    for i in (0..w.len()).step_by(4) {
        // SAFETY: i + 4 <= the length of `w`, `depth` and `bary` (3 floats a pixel), asserted.
        unsafe {
            let (aos, wv, good) = kernel.at::<TEST_WEIGHTS>(col, _mm_loadu_ps(depth.as_ptr().add(i)));
            _mm_storeu_ps(w.as_mut_ptr().add(i), wv);
            let dst = bary.as_mut_ptr().add(i).cast::<f32>();
            for (j, v) in aos.iter().enumerate() {
                _mm_storeu_ps(dst.add(4 * j), *v);
            }
            ok = _mm_and_ps(ok, good);
        }
        col = _mm256_add_pd(col, four);
    }
    _mm_movemask_ps(ok) == 0xF
}

/// The weights and `w` of four pixels of a row of one triangle in AVX2 registers: what
/// [`resolve_run`] computes per pixel (paper eqs. 12 and 16), the same operations in the same
/// order without FMA, so the same bits.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Weights4 {
    a: [std::arch::x86_64::__m256d; 3],
    row_parts: [std::arch::x86_64::__m256d; 3],
}

#[cfg(target_arch = "x86_64")]
impl Weights4 {
    #[target_feature(enable = "avx2")]
    fn new(planes: &[Plane; 3], row_parts: [f64; 3]) -> Self {
        use std::arch::x86_64::_mm256_set1_pd;
        Weights4 { a: planes.map(|p| _mm256_set1_pd(p.a)), row_parts: row_parts.map(|r| _mm256_set1_pd(r)) }
    }

    /// At columns `col` (four lanes), whose depths are `z`: the weights interleaved as
    /// `[[f32; 3]; 4]` (`x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3`), `w`, and the lanes that are
    /// not [`unresolvable`] (all ones); with `TEST_WEIGHTS` false, where [`run_resolvable`] has
    /// ruled out the weights and `w`, only the depths are tested.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn at<const TEST_WEIGHTS: bool>(
        &self,
        col: std::arch::x86_64::__m256d,
        z: std::arch::x86_64::__m128,
    ) -> ([std::arch::x86_64::__m128; 3], std::arch::x86_64::__m128, std::arch::x86_64::__m128) {
        use std::arch::x86_64::*;
        // Plane::at: a * col + row_part.
        let q = [0, 1, 2].map(|j| _mm256_add_pd(_mm256_mul_pd(self.a[j], col), self.row_parts[j]));
        let inv = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_add_pd(_mm256_add_pd(q[0], q[1]), q[2]));
        let [x, y, zw] = q.map(|q| _mm256_cvtpd_ps(_mm256_mul_pd(q, inv)));
        let w = _mm256_cvtpd_ps(inv);
        let (t0, t1) = (_mm_unpacklo_ps(x, y), _mm_unpackhi_ps(x, y)); // x0 y0 x1 y1, x2 y2 x3 y3
        let u = _mm_shuffle_ps::<0xE4>(zw, t0); // z0 z1 x1 y1
        let v = _mm_shuffle_ps::<0xEE>(zw, t1); // z2 z3 x3 y3
        let bary = [_mm_shuffle_ps::<0x84>(t0, u), _mm_shuffle_ps::<0x47>(u, t1), _mm_shuffle_ps::<0x78>(v, v)];
        // unresolvable(), lane by lane: ordered compares are false for NaN, as Rust's are.
        let (lo, hi, inf) = (_mm_set1_ps(-1.0), _mm_set1_ps(2.0), _mm_set1_ps(f32::INFINITY));
        let mut good = _mm_cmp_ps::<_CMP_LT_OQ>(z, inf);
        if !TEST_WEIGHTS {
            return (bary, w, good);
        }
        good = _mm_and_ps(good, _mm_cmp_ps::<_CMP_GT_OQ>(w, _mm_setzero_ps()));
        good = _mm_and_ps(good, _mm_cmp_ps::<_CMP_LT_OQ>(w, inf));
        for v in [x, y, zw] {
            good = _mm_and_ps(good, _mm_and_ps(_mm_cmp_ps::<_CMP_GE_OQ>(v, lo), _mm_cmp_ps::<_CMP_LE_OQ>(v, hi)));
        }
        (bary, w, good)
    }
}

/// Whether no pixel of a run of one triangle's pixels, columns `first..=last` of a row, can be
/// [`unresolvable`] through its weights or `w` (its depths are left to test), decided at the
/// run's two ends. Along a row each `q_k` and their sum `s = 1/w` are linear in the column, so
/// `s` positive at both ends is positive between them, and each weight `q_k / s`, a
/// linear-fractional function of the column, takes its extremes at the ends. The margins (`s`
/// a millionth of the `q` it sums, weights 0.001 inside `[-1, 2]`, `1/s` far below f32's
/// largest) are many orders above the relative 1e-15 by which the per-pixel f64 arithmetic can
/// differ from these values, so where this holds the per-pixel test cannot fail.
fn run_resolvable(planes: &[Plane; 3], row_parts: [f64; 3], first: f64, last: f64) -> bool {
    const MARGIN: f64 = 1e-3;
    let end = |col: f64| {
        let q = [0, 1, 2].map(|k| planes[k].at(col, row_parts[k]));
        (q, q[0] + q[1] + q[2], q[0].abs() + q[1].abs() + q[2].abs())
    };
    let ((q0, s0, m0), (q1, s1, m1)) = (end(first), end(last));
    let floor = (1e-6 * m0.max(m1)).max(1e-30);
    // -1 + MARGIN <= q / s <= 2 - MARGIN, for s > 0 (tested first).
    let weights_inside = |q: [f64; 3], s: f64| q.iter().all(|&q| ((-1.0 + MARGIN) * s..=(2.0 - MARGIN) * s).contains(&q));
    // Written so that NaN anywhere fails.
    s0 > floor && s1 > floor && weights_inside(q0, s0) && weights_inside(q1, s1)
}

/// Whether a covered center cannot be resolved: beyond the triangle's horizon (`1/w <= 0` there:
/// w negative, infinite or NaN, or weights outside `[-1, 2]`), or at a depth that is not below
/// `+inf` (which the depth test never lets in; only a sole piece's depths reach here unchecked).
/// Branch-free (`&`, not `&&`), so that loops calling it vectorize.
#[inline(always)]
fn unresolvable(depth: f32, w: f32, bary: [f32; 3]) -> bool {
    let weight_ok = |b: f32| (b >= -1.0) & (b <= 2.0);
    let ok = (depth < f32::INFINITY) & (w > 0.0) & (w < f32::INFINITY);
    !(ok & weight_ok(bary[0]) & weight_ok(bary[1]) & weight_ok(bary[2]))
}

/// Empties the pixels of `run` that cannot be resolved.
#[cold]
fn blank_unresolvable(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    for p in run {
        if unresolvable(out.depth[p], out.w[p], out.bary[p]) {
            clear(out, p..p + 1);
        }
    }
}

/// The staging of [`resolve_band`], kept by each worker: two rows (one being resolved while the
/// other drains to the image) and the run scratch.
pub struct RowStaging {
    rows: [StagedRow; 2],
    /// Scratch of `resolve_run` (kept here: zeroing it for each run of a dense mesh's two or
    /// three pixels cost more than the run).
    weights: Box<Weights>,
}

/// One image row of output, resolved before it is copied to the image.
#[derive(Default)]
struct StagedRow {
    tri_id: Vec<i32>,
    bary: Vec<[f32; 3]>,
    depth: Vec<f32>,
    w: Vec<f32>,
}

/// Per weight, one value per pixel of a run.
type Weights = [[f32; TILE_W]; 3];

impl Default for RowStaging {
    fn default() -> Self {
        RowStaging { rows: Default::default(), weights: Box::new([[0.0; TILE_W]; 3]) }
    }
}

impl StagedRow {
    fn resize(&mut self, width: usize) {
        self.tri_id.resize(width, 0);
        self.bary.resize(width, [0.0; 3]);
        self.depth.resize(width, 0.0);
        self.w.resize(width, 0.0);
    }

    /// Columns `cols` of the staged row.
    fn span(&mut self, cols: std::ops::Range<usize>) -> GBufferRow<'_> {
        GBufferRow { tri_id: &mut self.tri_id, bary: &mut self.bary, depth: &mut self.depth, w: &mut self.w }.into_span(cols)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where `run_resolvable` says a run is safe, the per-pixel test passes at every pixel of it
    /// (the same arithmetic as `resolve_run`). Runs straddling a horizon (`1/w` crossing zero)
    /// and weights grazing -1 and 2 are among the cases, and both answers must occur often.
    #[test]
    fn resolvable_runs_have_no_unresolvable_pixel() {
        struct Lcg(u64);
        impl Lcg {
            fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
                self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                lo + (hi - lo) * (self.0 >> 11) as f64 / (1u64 << 53) as f64
            }
            /// A weight: sometimes right at (or just inside) -1 or 2.
            fn weight(&mut self, grazing: bool) -> f64 {
                let u = self.uniform(0.0, 1.0);
                if grazing { [-1.0, 2.0, -0.999, 1.999][(u * 4.0) as usize % 4] } else { -1.2 + 3.4 * u }
            }
        }
        let mut rng = Lcg(99);
        let (mut safe, mut unsafe_) = (0, 0);
        for case in 0..20_000 {
            let (first, len) = (rng.uniform(0.0, 4000.0).floor(), rng.uniform(2.0, 300.0).floor());
            // 1/w = s0 + ds * (col - first), zero somewhere near the run for some cases.
            let s0 = if case % 3 == 0 { rng.uniform(-1e-3, 1e-3) } else { rng.uniform(1e-6, 2.0) };
            let ds = rng.uniform(-1.0, 1.0) * s0.abs() / len * rng.uniform(0.0, 3.0);
            // Weights: two chosen at the run's ends, the third what makes them sum to one.
            let grazing = case % 5 == 0;
            let b_first = [rng.weight(grazing), rng.weight(grazing)];
            let b_last = [rng.weight(grazing), rng.weight(grazing)];
            let s_last = s0 + ds * (len - 1.0);
            let planes: [Plane; 3] = std::array::from_fn(|k| {
                let at = |b: [f64; 2], s: f64| if k < 2 { b[k] * s } else { (1.0 - b[0] - b[1]) * s };
                let (q0, q1) = (at(b_first, s0), at(b_last, s_last));
                let a = (q1 - q0) / (len - 1.0).max(1.0);
                Plane { a, b: 0.0, k: q0 - a * first }
            });
            let row_parts = planes.map(|p| p.row_part(0.0));
            let last = first + len - 1.0;
            let resolvable = run_resolvable(&planes, row_parts, first, last);
            if resolvable {
                safe += 1;
                for c in 0..len as usize {
                    let col = first + c as f64;
                    let q = [0, 1, 2].map(|k| planes[k].at(col, row_parts[k]));
                    let inv = 1.0 / (q[0] + q[1] + q[2]);
                    let b = q.map(|q| (q * inv) as f32);
                    assert!(!unresolvable(0.5, inv as f32, b), "case {case}: column {col} of {first}..={last}");
                }
            } else {
                unsafe_ += 1;
            }
        }
        assert!(safe > 2000 && unsafe_ > 2000, "{safe} resolvable, {unsafe_} not");
    }
}
