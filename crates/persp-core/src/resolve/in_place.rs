//! [`StreamPattern::InPlace`](crate::store::StreamPattern::InPlace) in AVX2: each tile's row
//! resolved where it goes in the image, with non-temporal stores, a wholly covered or empty
//! tile's straight from the vector registers.

use std::arch::x86_64::*;

use super::weights::run_resolvable;
use super::weights4::Weights4;
use super::{RowStaging, resolve_tile_row};
use crate::bin_entry::BATCH_PRIMITIVES;
use crate::binning::TILE_W;
use crate::fragments::{GBufferMut, GBufferRow};
use crate::raster::{SolePiece, TileScratch};
use crate::setup::{Plane, SetupBatch};
use crate::simd::Avx2;
use crate::store::{self, Stores};

/// [`resolve_band`](super::resolve_band) with [`StreamPattern::InPlace`](crate::store::StreamPattern::InPlace): each tile's row is resolved where it goes
/// in the image, with non-temporal stores. A tile one piece covers is written straight from the
/// vector registers ([`sole_row_in_place`]); any other tile's row is resolved into a staging
/// span (in L1) and copied from there.
#[target_feature(enable = "avx2")]
pub(super) fn resolve_band_in_place(
    avx2: Avx2,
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
            resolve_tile_row(avx2, &tiles[tile_col], local, row, first, batches, &mut out, weights);
            Stores::Streaming.copy_row(&mut image_row.span(first..first + n), &out);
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
#[target_feature(enable = "avx2")]
fn empty_row_in_place(dst: &mut GBufferRow<'_>) -> bool {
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
/// written, if some pixel is [`unresolvable`](super::weights::unresolvable); the caller then writes the row over.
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
