//! Stage 7, **resolve**: a band of tiles' visibility (winner and depth per pixel) into the
//! G-buffer, one image row at a time.
//!
//! This module walks the band's rows and tiles (the traversal); [`weights`] holds the formula:
//! once per run of pixels with the same winner, its weight planes are read from what setup
//! computed (`SetupBatch::planes`), and once per covered pixel they give `q_i = b_i / w`
//! (setup's module doc), then `w = 1 / sum q` (paper eq. 12) and `b_i = q_i / sum q` (eq. 16),
//! in f64, rounded once to f32. Empty pixels get `tri_id = -1`, zero weights, and `+inf` depth
//! and w. So does a covered center where `1/w <= 0` or where a weight leaves `[-1, 2]`: snapping
//! can move an edge lying within 1/256 pixel of its plane's horizon (a ground plane reaching
//! 10^6 away) past it, where no point of the triangle projects (legitimate weights at snapped
//! edges are off by about 1/256 pixel over the triangle's width, far inside that range).
//!
//! How the rows reach a reused G-buffer is `store`'s policy ([`StreamPattern`]): each row
//! resolved into a staging row and drained to the image while the next is resolved
//! ([`store::drain_rows`]), or (`in_place`, AVX2) each tile's row written where it goes, a
//! wholly covered tile's straight from the vector registers.

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
mod in_place;
mod weights;
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
mod weights4;

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::binning::TILE_W;
use crate::fragments::{GBufferMut, GBufferRow, id_runs};
use crate::raster::{EMPTY, TileScratch};
use crate::setup::SetupBatch;
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
use crate::simd::Avx2;
use crate::simd::{Isa, Portable};
use crate::store::{self, Drain, FillRow, StagedRow, Stores, StreamPattern};
use weights::{Weights, clear, resolve_triangle};

/// Resolves a band of image rows into `band` (its planes, `width` pixels a row, starting at image
/// row `first_row`). `tiles` are the band's tiles, left to right, rastered by
/// `raster::raster_tile`. `simd`: use the AVX2 kernels where the CPU has them (the same bytes);
/// `pattern`: how a reused G-buffer (`Stores::Streaming`) is written.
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
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    if let Some(avx2) = simd.then(Avx2::detect).flatten() {
        // SAFETY: `avx2` proves that the CPU has AVX2.
        unsafe {
            if stores == Stores::Streaming && pattern == StreamPattern::InPlace {
                in_place::resolve_band_in_place(avx2, first_row, tiles, batches, stage, band, width);
            } else {
                resolve_band_avx2(avx2, first_row, tiles, batches, stage, band, width, stores);
            }
        }
        return;
    }
    let _ = (simd, pattern); // the in-place writer is AVX2 code
    resolve_band_staged(Portable, first_row, tiles, batches, stage, band, width, stores);
}

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn resolve_band_avx2(
    avx2: Avx2,
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
    stores: Stores,
) {
    resolve_band_staged(avx2, first_row, tiles, batches, stage, band, width, stores);
}

/// [`resolve_band`] through staging rows ([`store::drain_rows`]), with the kernels of `isa`
/// (whose build the caller is compiled for).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn resolve_band_staged<S: Isa>(
    isa: S,
    first_row: i64,
    tiles: &[TileScratch],
    batches: &[SetupBatch],
    stage: &mut RowStaging,
    band: GBufferMut<'_>,
    width: usize,
    stores: Stores,
) {
    let RowStaging { rows, weights } = stage;
    rows.iter_mut().for_each(|row| row.resize(width));
    let image_rows = GBufferRow::rows_of(band, width).map(GBufferRow::into_bytes);
    store::drain_rows(rows, image_rows, stores, BandRows { isa, first_row, tiles, batches, weights, stores });
}

/// The rows of a band, for [`store::drain_rows`].
struct BandRows<'a, S> {
    isa: S,
    first_row: i64,
    tiles: &'a [TileScratch],
    batches: &'a [SetupBatch],
    weights: &'a mut Weights,
    stores: Stores,
}

impl<S: Isa> FillRow<4, StagedRow> for BandRows<'_, S> {
    /// Resolves row `local` of the band into `staged`, and copies a slice of `drain` after each
    /// tile.
    #[inline(always)]
    fn fill(&mut self, local: usize, staged: &mut StagedRow, drain: &mut Drain<'_, 4>) {
        let BandRows { isa, first_row, tiles, batches, ref mut weights, stores } = *self;
        let row = first_row + local as i64;
        let width = staged.width();
        let slice = drain.bytes().div_ceil(tiles.len());
        for (tile_col, tile) in tiles.iter().enumerate() {
            let first = tile_col * TILE_W;
            let n = TILE_W.min(width - first);
            resolve_tile_row(isa, tile, local, row, first, batches, &mut staged.span(first..first + n), weights);
            drain.advance(slice, stores);
        }
    }
}

/// Resolves the row `local` of `tile` (image row `row`, from image column `first_col`) into
/// `out`, as wide as the tile.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn resolve_tile_row<S: Isa>(
    isa: S,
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
            resolve_triangle(isa, sole.id, row, first_col, batches, out, weights, 0..n);
        }
        None => {
            prefetch_planes(tile, local + 1, n, batches);
            let ids = &tile.id[local * TILE_W..][..n];
            out.depth.copy_from_slice(&tile.depth[local * TILE_W..][..n]);
            for (id, run) in id_runs(ids, 0..n) {
                if id == EMPTY {
                    clear(out, run);
                } else {
                    resolve_triangle(isa, id, row, first_col, batches, out, weights, run);
                }
            }
        }
    }
}

/// Asks for the weight planes of the triangles in row `local` of `tile` (`n` pixels), which
/// resolve reads when it comes back to this tile for that row: setup wrote them in triangle
/// order long before, and a row of a dense mesh's tile meets many triangles, each otherwise a
/// wait on memory. Ids past the band's last row are stale but name planes of some batch or
/// none (looked up with `get`): a hint either way.
#[inline(always)]
fn prefetch_planes(tile: &TileScratch, local: usize, n: usize, batches: &[SetupBatch]) {
    let Some(ids) = tile.id.get(local * TILE_W..local * TILE_W + n) else { return };
    let mut last = EMPTY;
    for &id in ids {
        if id != last && id != EMPTY {
            let (batch, slot) = (id as usize / BATCH_PRIMITIVES, id as usize % BATCH_PRIMITIVES);
            if let Some(planes) = batches.get(batch).and_then(|b| b.planes.get(slot)) {
                crate::simd::prefetch(planes);
            }
        }
        last = id;
    }
}

/// The staging of [`resolve_band`], kept by each worker: two rows (one being resolved while the
/// other drains to the image, `store::drain_rows`) and the run scratch.
pub struct RowStaging {
    rows: [StagedRow; 2],
    /// Scratch of the weight kernel (kept here: zeroing it for each run of a dense mesh's two or
    /// three pixels cost more than the run).
    weights: Box<Weights>,
}

impl Default for RowStaging {
    fn default() -> Self {
        RowStaging { rows: Default::default(), weights: Box::new([[0.0; TILE_W]; 3]) }
    }
}
