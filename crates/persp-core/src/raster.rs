//! Stage 6, **coverage and depth test** of one tile.
//!
//! Walks the tile's bin in order. For each piece and each of its rows inside the tile, the covered
//! pixels form one span (a triangle is convex), found exactly by solving each integer edge
//! function for its sign change (`Edge::row_bound`, a floor division stepped from row to row), so
//! the inner loop has no coverage test at all, only the depth test: the key is `z/w` from the piece's depth plane, evaluated in f64 and
//! rounded to f32 (the value the output shows, so that "equal depth" means equal output depth),
//! and a pixel is taken only by a strictly smaller key. Since pieces arrive in triangle order, an
//! exact tie keeps the lower triangle index.
//!
//! Narrow pieces (at most `NARROW` columns in the tile, the common case in dense meshes) skip the
//! three divisions a row costs: their edge functions are stepped pixel by pixel instead, which is
//! the same integer test, so the coverage is identical.
//!
//! The tile keeps, per pixel, the winning depth and the winner's triangle index;
//! `resolve` turns those into the G-buffer afterwards, once per pixel (a visibility buffer), so
//! overdraw costs only the depth test.
//!
//! A tile whose bin holds a single piece that covers all of it (a large triangle's interior: a
//! full-screen quad, a ground plane) needs neither: every pixel is that piece's, at the depth its
//! plane gives. The tile then records just the piece ([`SolePiece`]), and resolve evaluates the
//! depth plane itself, with the same expression, so the bytes are the same as the general path's.

use crate::bin_entry::BinEntry;
use crate::binning::{TILE_H, TILE_W, lookup};
use crate::fixed::ONE_PIXEL;
use crate::setup::{CoverageTri, Plane, SetupBatch};
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
use crate::simd::Avx2;
use crate::simd::{Isa, Portable};

/// `id` of a pixel no piece covers.
pub const EMPTY: u32 = u32::MAX;

/// Per-tile scratch, reused from tile to tile by one worker.
pub struct TileScratch {
    /// `TILE_W * TILE_H` pixels, row-major, then `SPAN_LANES` that no pixel maps to, so that
    /// the vector kernel's last 8-pixel window never leaves the array.
    pub depth: Box<[f32; SCRATCH]>,
    pub id: Box<[u32; SCRATCH]>,
    /// Set by [`raster_tile`] when one piece covers the whole tile; `depth` and `id` are then
    /// not written.
    pub sole: Option<SolePiece>,
    /// Set by [`raster_tile`] when no piece touches the tile (every pixel empty); `depth` and
    /// `id` are then not written either.
    pub empty: bool,
}

/// The one piece of a tile that it covers wholly, alone in the tile's bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolePiece {
    /// The triangle the piece belongs to.
    pub id: u32,
    /// The piece's `z/w` plane; the depth test would have stored `depth.at(col, row_part) as f32`.
    pub depth: Plane,
}

impl Default for TileScratch {
    fn default() -> Self {
        TileScratch { depth: Box::new([f32::INFINITY; SCRATCH]), id: Box::new([EMPTY; SCRATCH]), sole: None, empty: false }
    }
}

impl TileScratch {
    /// Every pixel empty, at infinite depth.
    pub fn clear(&mut self) {
        self.depth.fill(f32::INFINITY);
        self.id.fill(EMPTY);
    }
}

/// Rasterizes the pieces of `bin` into the tile spanning inclusive `rows` and `cols`, or records
/// the [`SolePiece`] that covers it, or that nothing does.
pub fn raster_tile(rows: (i64, i64), cols: (i64, i64), bin: &[BinEntry], batches: &[SetupBatch], scratch: &mut TileScratch, simd: bool) {
    scratch.empty = bin.is_empty();
    scratch.sole = sole_piece(rows, cols, bin, batches);
    if !scratch.empty && scratch.sole.is_none() {
        scratch.clear();
        raster_tile_over(rows, cols, bin, batches, scratch, simd);
    }
}

/// The piece of a one-entry bin that covers every pixel center of the tile, if it does: flagged
/// as covering the tile ([`BinEntry::covers_tile`]: every center within its bounding box) and with a bounding box
/// holding the whole tile.
fn sole_piece(rows: (i64, i64), cols: (i64, i64), bin: &[BinEntry], batches: &[SetupBatch]) -> Option<SolePiece> {
    let &[entry] = bin else { return None };
    let (piece, full) = lookup(batches, entry);
    let [r0, r1, c0, c1] = piece.bbox.map(i64::from);
    let holds_tile = r0 <= rows.0 && rows.1 <= r1 && c0 <= cols.0 && cols.1 <= c1;
    (full && holds_tile).then_some(SolePiece { id: piece.parent, depth: piece.depth })
}

/// [`raster_tile`] over what `scratch` already holds: pieces must beat the depths there, so a
/// caller can seed the tile from an existing G-buffer (`lines` draws over triangles this way).
pub fn raster_tile_over(
    rows: (i64, i64),
    cols: (i64, i64),
    bin: &[BinEntry],
    batches: &[SetupBatch],
    scratch: &mut TileScratch,
    simd: bool,
) {
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    if let Some(avx2) = simd.then(Avx2::detect).flatten() {
        // SAFETY: `avx2` proves that the CPU has AVX2.
        unsafe { raster_tile_avx2(avx2, rows, cols, bin, batches, scratch) };
        return;
    }
    let _ = simd; // the portable build has one path
    raster_tile_generic(Portable, rows, cols, bin, batches, scratch);
}

/// The same code compiled for AVX2, spans through the hand-vectorized [`depth_test_span_avx2`].
/// No FMA is enabled, so every result is bit-identical to the generic path (tested).
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
fn raster_tile_avx2(avx2: Avx2, rows: (i64, i64), cols: (i64, i64), bin: &[BinEntry], batches: &[SetupBatch], scratch: &mut TileScratch) {
    raster_tile_generic(avx2, rows, cols, bin, batches, scratch);
}

/// The tile's pieces rastered with the kernels of `isa` (whose build the caller is compiled for).
#[inline(always)]
fn raster_tile_generic<S: Isa>(
    isa: S,
    rows: (i64, i64),
    cols: (i64, i64),
    bin: &[BinEntry],
    batches: &[SetupBatch],
    scratch: &mut TileScratch,
) {
    #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
    let _ = isa;
    for (k, &entry) in bin.iter().enumerate() {
        // Pieces are scattered through memory (a bin lists every fourth, every hundredth...):
        // fetch the one a few entries ahead while this one is rasterized.
        if let Some(&ahead) = bin.get(k + PREFETCH_AHEAD) {
            crate::simd::prefetch(lookup(batches, ahead).0);
        }
        let (piece, full) = lookup(batches, entry);
        let [br0, br1, bc0, bc1] = piece.bbox.map(i64::from);
        let (r0, r1) = (rows.0.max(br0), rows.1.min(br1));
        let (c0, c1) = (cols.0.max(bc0), cols.1.min(bc1));
        if !full && c1 - c0 < NARROW {
            #[cfg(all(target_arch = "x86_64", feature = "simd"))]
            if let Some(_avx2) = isa.avx2() {
                // SAFETY: `_avx2` proves that the CPU has AVX2.
                unsafe { raster_narrow_avx2(piece, (r0, r1), (c0, c1), rows, cols, scratch) };
                continue;
            }
            raster_narrow(piece, (r0, r1), (c0, c1), rows, cols, scratch);
            continue;
        }
        let mut bounds = piece.edges.map(|e| e.row_bound(r0));
        for row in r0..r1 + 1 {
            let (mut lo, mut hi) = (c0, c1);
            if !full {
                for bound in &mut bounds {
                    bound.clip(&mut lo, &mut hi);
                    bound.next_row();
                }
                if lo > hi {
                    continue;
                }
            }
            let base = (row - rows.0) as usize * TILE_W;
            let start = base + (lo - cols.0) as usize;
            let end = base + (hi - cols.0) as usize + 1;
            let row_part = piece.depth.row_part(row as f64);
            #[cfg(all(target_arch = "x86_64", feature = "simd"))]
            if let Some(_avx2) = isa.avx2() {
                // SAFETY: `_avx2` proves that the CPU has AVX2.
                unsafe { depth_test_span_avx2(scratch, start..end, lo as f64, piece.depth.a, row_part, piece.parent) };
                continue;
            }
            depth_test_span(&mut scratch.depth[start..end], &mut scratch.id[start..end], lo as f64, piece.depth.a, row_part, piece.parent);
        }
    }
}

/// How many bin entries ahead `raster_tile` prefetches.
const PREFETCH_AHEAD: usize = 12;

/// Pieces spanning fewer columns than this in a tile are covered pixel by pixel (no divisions),
/// or by one 8-lane vector step per row.
const NARROW: i64 = SPAN_LANES as i64;

/// Coverage by stepping the edge functions across each row of a narrow piece.
#[inline(always)]
fn raster_narrow(
    piece: &CoverageTri,
    (r0, r1): (i64, i64),
    (c0, c1): (i64, i64),
    rows: (i64, i64),
    cols: (i64, i64),
    scratch: &mut TileScratch,
) {
    let steps = piece.edges.map(|e| e.a * ONE_PIXEL);
    for row in r0..r1 + 1 {
        let mut e = piece.edges.map(|e| e.at_pixel(row, c0));
        let row_part = piece.depth.row_part(row as f64);
        let base = (row - rows.0) as usize * TILE_W;
        for col in c0..c1 + 1 {
            if e[0] >= 0 && e[1] >= 0 && e[2] >= 0 {
                let i = base + (col - cols.0) as usize;
                let z = piece.depth.at(col as f64, row_part) as f32;
                if z < scratch.depth[i] {
                    scratch.depth[i] = z;
                    scratch.id[i] = piece.parent;
                }
            }
            for k in 0..3 {
                e[k] += steps[k];
            }
        }
    }
}

/// The depth test over one span: `z = a col + row_part`, taken where strictly nearer.
#[inline(always)]
fn depth_test_span(depth: &mut [f32], id: &mut [u32], first_col: f64, a: f64, row_part: f64, winner: u32) {
    for (i, (d, id)) in depth.iter_mut().zip(id.iter_mut()).enumerate() {
        // = Plane::at, bit for bit; the offset through i32 (exact, and it vectorizes).
        let z = (a * (first_col + (i as i32) as f64) + row_part) as f32;
        let nearer = z < *d;
        *d = if nearer { z } else { *d };
        *id = if nearer { winner } else { *id };
    }
}

/// Pixels per step of [`depth_test_span_avx2`].
const SPAN_LANES: usize = 8;

/// Scratch elements a tile keeps: its pixels and the vector kernel's overhang.
const SCRATCH: usize = TILE_W * TILE_H + SPAN_LANES;

/// [`depth_test_span`] over `scratch[span]`, eight pixels a step in AVX2 registers, the last
/// step masked to the span. The compiler's own vectorization of the loop spent most of its
/// instructions on the scalar remainder of each row. Same arithmetic, same bits.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
fn depth_test_span_avx2(scratch: &mut TileScratch, span: std::ops::Range<usize>, first_col: f64, a: f64, row_part: f64, winner: u32) {
    use std::arch::x86_64::*;
    assert!(span.start <= span.end && span.end <= TILE_W * TILE_H);
    let plane = Plane8::new(a, row_part);
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let winner = _mm256_set1_epi32(winner as i32);
    let mut col = first_col;
    let mut i = span.start;
    while i < span.end {
        // Lanes inside the span: lane < end - i.
        let inside = _mm256_cmpgt_epi32(_mm256_set1_epi32((span.end - i) as i32), lane);
        // SAFETY: i < span.end <= TILE_W * TILE_H.
        unsafe { depth_test8(scratch, i, plane.z(col), inside, winner) };
        col += SPAN_LANES as f64;
        i += SPAN_LANES;
    }
}

/// [`raster_narrow`] with the eight columns of a row tested at once in AVX2 registers: the edge
/// functions in two i64 vectors per edge, the lanes' coverage packed to one mask, then one
/// masked [`depth_test8`]. The same integers and depth expression, so the same bits.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
fn raster_narrow_avx2(
    piece: &CoverageTri,
    (r0, r1): (i64, i64),
    (c0, c1): (i64, i64),
    rows: (i64, i64),
    cols: (i64, i64),
    scratch: &mut TileScratch,
) {
    use std::arch::x86_64::*;
    assert!(c0 >= cols.0 && c1 - c0 < SPAN_LANES as i64 && r0 >= rows.0 && r1 - rows.0 < TILE_H as i64);
    // Per edge, its change from the first column at each lane: lanes 0-3 and 4-7.
    let offsets = piece.edges.map(|e| {
        let s = e.a * ONE_PIXEL;
        [_mm256_setr_epi64x(0, s, 2 * s, 3 * s), _mm256_setr_epi64x(4 * s, 5 * s, 6 * s, 7 * s)]
    });
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let within = _mm256_cmpgt_epi32(_mm256_set1_epi32((c1 - c0 + 1) as i32), lanes);
    let low_halves = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    let winner = _mm256_set1_epi32(piece.parent as i32);
    let minus_one = _mm256_set1_epi64x(-1);
    let at_first_col = |row: i64| [0, 1, 2].map(|k| _mm256_set1_epi64x(piece.edges[k].at_pixel(row, c0)));
    let inside = |e: __m256i, offset: __m256i| _mm256_cmpgt_epi64(_mm256_add_epi64(e, offset), minus_one);
    for row in r0..r1 + 1 {
        let [e0, e1, e2] = at_first_col(row);
        let half = |h: usize| {
            let c = _mm256_and_si256(inside(e0, offsets[0][h]), inside(e1, offsets[1][h]));
            _mm256_and_si256(c, inside(e2, offsets[2][h]))
        };
        // 64-bit lane masks to 32-bit lanes: the low halves of lanes 0-3, then of lanes 4-7.
        let lo = _mm256_permutevar8x32_epi32(half(0), low_halves);
        let hi = _mm256_permutevar8x32_epi32(half(1), low_halves);
        let mask = _mm256_and_si256(_mm256_blend_epi32::<0xF0>(lo, hi), within);
        let start = (row - rows.0) as usize * TILE_W + (c0 - cols.0) as usize;
        let plane = Plane8::new(piece.depth.a, piece.depth.row_part(row as f64));
        // SAFETY: start < TILE_W * TILE_H (asserted bounds above).
        unsafe { depth_test8(scratch, start, plane.z(c0 as f64), mask, winner) };
    }
}

/// A depth plane's row, for eight consecutive columns at a time.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[derive(Clone, Copy)]
struct Plane8 {
    a: std::arch::x86_64::__m256d,
    row_part: std::arch::x86_64::__m256d,
}

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
impl Plane8 {
    #[target_feature(enable = "avx2")]
    fn new(a: f64, row_part: f64) -> Self {
        use std::arch::x86_64::_mm256_set1_pd;
        Plane8 { a: _mm256_set1_pd(a), row_part: _mm256_set1_pd(row_part) }
    }

    /// `(a * col + row_part) as f32` (Plane::at) at columns `first_col..first_col + 8`.
    #[target_feature(enable = "avx2")]
    fn z(&self, first_col: f64) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::*;
        let base = _mm256_set1_pd(first_col);
        let at = |c| _mm256_cvtpd_ps(_mm256_add_pd(_mm256_mul_pd(self.a, _mm256_add_pd(base, c)), self.row_part));
        let lo = at(_mm256_setr_pd(0.0, 1.0, 2.0, 3.0));
        let hi = at(_mm256_setr_pd(4.0, 5.0, 6.0, 7.0));
        _mm256_set_m128(hi, lo)
    }
}

/// One masked 8-pixel depth test at scratch index `i`: lanes of `mask` (all ones or zeros, per
/// 32 bits) whose `z` is strictly nearer take `z` and `winner`; the others store back what they
/// loaded.
///
/// # Safety
/// The CPU must have AVX2, and `i < TILE_W * TILE_H` (so `i + 8 <= SCRATCH`).
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn depth_test8(
    scratch: &mut TileScratch,
    i: usize,
    z: std::arch::x86_64::__m256,
    mask: std::arch::x86_64::__m256i,
    winner: std::arch::x86_64::__m256i,
) {
    use std::arch::x86_64::*;
    // SAFETY: i + 8 <= SCRATCH (the caller's promise).
    unsafe {
        let dp = scratch.depth.as_mut_ptr().add(i);
        let ip = scratch.id.as_mut_ptr().add(i).cast::<__m256i>();
        let d = _mm256_loadu_ps(dp);
        let nearer = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(z, d), _mm256_castsi256_ps(mask));
        _mm256_storeu_ps(dp, opaque(_mm256_blendv_ps(d, z, nearer)));
        let ids = _mm256_castsi256_ps(_mm256_loadu_si256(ip));
        _mm256_storeu_si256(ip, _mm256_castps_si256(opaque(_mm256_blendv_ps(ids, _mm256_castsi256_ps(winner), nearer))));
    }
}

/// `v` itself, hidden from the optimizer. Without it LLVM turns "load, blend with the load,
/// store to the same address" into a masked store (`vmaskmovps`), which AMD's Zen cores run at a
/// fraction of a plain store's rate, where the plain load, blend and store take a few cycles.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
#[inline]
fn opaque(mut v: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    // SAFETY: an empty instruction string: the register is left as it is.
    unsafe { std::arch::asm!("/* {0} */", inout(ymm_reg) v, options(pure, nomem, nostack, preserves_flags)) };
    v
}
