//! Stage 6, **coverage and depth test** of one tile.
//!
//! Walks the tile's bin in order. For each piece and each of its rows inside the tile, the covered
//! pixels form one span (a triangle is convex), found exactly by solving each integer edge
//! function for its sign change (`Edge::clip_row_span`), so the inner loop has no coverage test at
//! all, only the depth test: the key is `z/w` from the piece's depth plane in f64, and a pixel is
//! taken only by a strictly smaller value. Since pieces arrive in triangle order, an exact tie
//! keeps the lower triangle index.
//!
//! The tile keeps, per pixel, the winning depth and the index of the winner's weight planes;
//! `resolve` turns those into the G-buffer afterwards, once per pixel (a visibility buffer), so
//! overdraw costs only the depth test.

use crate::binning::{FULL, TILE_H, TILE_W};
use crate::setup::CoverageTri;

/// `id` of a pixel no piece covers.
pub const EMPTY: u32 = u32::MAX;

/// Per-tile scratch, reused from tile to tile by one worker.
pub struct TileScratch {
    pub depth: Box<[f64; TILE_W * TILE_H]>,
    pub id: Box<[u32; TILE_W * TILE_H]>,
}

impl Default for TileScratch {
    fn default() -> Self {
        TileScratch { depth: Box::new([f64::INFINITY; TILE_W * TILE_H]), id: Box::new([EMPTY; TILE_W * TILE_H]) }
    }
}

impl TileScratch {
    /// Every pixel empty, at infinite depth.
    pub fn clear(&mut self) {
        self.depth.fill(f64::INFINITY);
        self.id.fill(EMPTY);
    }
}

/// Rasterizes the pieces of `bin` into the tile spanning inclusive `rows` and `cols`.
pub fn raster_tile(
    rows: (i64, i64),
    cols: (i64, i64),
    bin: &[u32],
    coverage: &[CoverageTri],
    scratch: &mut TileScratch,
    simd: bool,
) {
    scratch.clear();
    raster_tile_over(rows, cols, bin, coverage, scratch, simd);
}

/// [`raster_tile`] over what `scratch` already holds: pieces must beat the depths there, so a
/// caller can seed the tile from an existing G-buffer (`lines` draws over triangles this way).
pub fn raster_tile_over(
    rows: (i64, i64),
    cols: (i64, i64),
    bin: &[u32],
    coverage: &[CoverageTri],
    scratch: &mut TileScratch,
    simd: bool,
) {
    #[cfg(target_arch = "x86_64")]
    if simd && crate::simd::avx2_available() {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        unsafe { raster_tile_avx2(rows, cols, bin, coverage, scratch) };
        return;
    }
    raster_tile_generic(rows, cols, bin, coverage, scratch);
}

/// The same code compiled for AVX2: the compiler vectorizes the depth loop 4 doubles wide. No FMA
/// is enabled, so every result is bit-identical to the generic path (tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn raster_tile_avx2(rows: (i64, i64), cols: (i64, i64), bin: &[u32], coverage: &[CoverageTri], scratch: &mut TileScratch) {
    raster_tile_generic(rows, cols, bin, coverage, scratch);
}

#[inline(always)]
fn raster_tile_generic(
    rows: (i64, i64),
    cols: (i64, i64),
    bin: &[u32],
    coverage: &[CoverageTri],
    scratch: &mut TileScratch,
) {
    for &entry in bin {
        let piece = &coverage[(entry & !FULL) as usize];
        let full = entry & FULL != 0;
        let [br0, br1, bc0, bc1] = piece.bbox.map(i64::from);
        let (r0, r1) = (rows.0.max(br0), rows.1.min(br1));
        let (c0, c1) = (cols.0.max(bc0), cols.1.min(bc1));
        for row in r0..=r1 {
            let (mut lo, mut hi) = (c0, c1);
            if !full {
                for edge in &piece.edges {
                    edge.clip_row_span(row, &mut lo, &mut hi);
                }
                if lo > hi {
                    continue;
                }
            }
            let base = (row - rows.0) as usize * TILE_W;
            let start = base + (lo - cols.0) as usize;
            let end = base + (hi - cols.0) as usize + 1;
            depth_test_span(
                &mut scratch.depth[start..end],
                &mut scratch.id[start..end],
                lo as f64,
                piece.depth.a,
                piece.depth.row_part(row as f64),
                piece.weights,
            );
        }
    }
}

/// The depth test over one span: `z = a col + row_part`, taken where strictly nearer.
#[inline(always)]
fn depth_test_span(depth: &mut [f64], id: &mut [u32], first_col: f64, a: f64, row_part: f64, winner: u32) {
    for (i, (d, id)) in depth.iter_mut().zip(id.iter_mut()).enumerate() {
        let z = a * (first_col + i as f64) + row_part;
        let nearer = z < *d;
        *d = if nearer { z } else { *d };
        *id = if nearer { winner } else { *id };
    }
}
