//! Stage 5, **binning**: lists, per tile, the pieces that may cover it, in submission order.
//!
//! The image is cut into tiles of `TILE_W x TILE_H` pixels. A piece is binned into every tile its
//! bounding box touches, except tiles that one of its edges rejects wholly (the edge's largest
//! value over the tile's pixel centers is negative: llvmpipe's trivial reject). A tile that all
//! three edges accept wholly is flagged ([`BinEntry::covering_tile`]), so the rasterizer skips
//! coverage there.
//!
//! Bins keep submission (triangle index) order, which together with the depth test's tie rule
//! makes the output independent of how tiles are spread over threads.

use rayon::prelude::*;

use crate::bin_entry::BinEntry;
use crate::setup::{CoverageTri, SetupBatch};

/// Tile width in pixels: a row of a tile is 256 bytes of depth, four cache lines.
pub const TILE_W: usize = 64;
/// Tile height in pixels; the tile's scratch (f32 depth + u32 id) is 16 KiB, within L1.
pub const TILE_H: usize = 32;

/// The piece a bin entry names, and whether it covers the whole tile.
#[inline(always)]
pub fn lookup(batches: &[SetupBatch], entry: BinEntry) -> (&CoverageTri, bool) {
    (&batches[entry.batch()].coverage[entry.local()], entry.covers_tile())
}

/// How an image is cut into tiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TileGrid {
    pub width: usize,
    pub height: usize,
    pub cols: usize,
    pub rows: usize,
}

impl TileGrid {
    pub fn new(width: usize, height: usize) -> Self {
        TileGrid { width, height, cols: width.div_ceil(TILE_W), rows: height.div_ceil(TILE_H) }
    }

    /// Inclusive pixel rows and columns of tile (tile_row, tile_col).
    pub fn tile_rect(&self, tile_row: usize, tile_col: usize) -> ((i64, i64), (i64, i64)) {
        let r0 = tile_row * TILE_H;
        let c0 = tile_col * TILE_W;
        let r1 = (r0 + TILE_H).min(self.height) - 1;
        let c1 = (c0 + TILE_W).min(self.width) - 1;
        ((r0 as i64, r1 as i64), (c0 as i64, c1 as i64))
    }
}

/// Per-tile lists of indices into the coverage array, row-major over tiles.
#[derive(Debug)]
pub struct TileBins<'a> {
    pub grid: TileGrid,
    pub bins: &'a [Vec<BinEntry>],
}

impl TileBins<'_> {
    pub fn bin(&self, tile_row: usize, tile_col: usize) -> &[BinEntry] {
        &self.bins[tile_row * self.grid.cols + tile_col]
    }
}

/// One batch's bin entries, grouped by row of tiles: the first step of binning, taken by each
/// batch right after its setup (while its pieces are in cache); kept between calls for its memory.
#[derive(Debug, Default)]
pub struct StagedBatch {
    /// `(tile, entry)` pairs in piece order.
    pairs: Vec<(u32, BinEntry)>,
    /// The same pairs grouped by row of tiles, in piece order within a row.
    by_row: Vec<(u32, BinEntry)>,
    /// `by_row[row_start[r]..row_start[r + 1]]` are the pairs of tile row `r`.
    row_start: Vec<u32>,
}

impl StagedBatch {
    /// Lists the batch's pairs and groups them by tile row with a counting sort (stable, so
    /// pieces stay in order within each row; linear time, where a comparison sort of a dense
    /// mesh's million entries cost a fifth of the frame).
    pub fn stage(&mut self, grid: TileGrid, batch_index: usize, batch: &SetupBatch) {
        self.pairs.clear();
        for (local, piece) in batch.coverage.iter().enumerate() {
            push_tiles(grid, piece, BinEntry::new(batch_index, local), &mut self.pairs);
        }
        let row_of = |tile: u32| tile as usize / grid.cols;
        self.row_start.clear();
        self.row_start.resize(grid.rows + 1, 0);
        for &(tile, _) in &self.pairs {
            self.row_start[row_of(tile) + 1] += 1;
        }
        for r in 0..grid.rows {
            self.row_start[r + 1] += self.row_start[r];
        }
        self.by_row.resize(self.pairs.len(), (0, BinEntry::new(0, 0)));
        let mut next = self.row_start.clone();
        for &pair in &self.pairs {
            let slot = &mut next[row_of(pair.0)];
            self.by_row[*slot as usize] = pair;
            *slot += 1;
        }
    }

    /// The pairs of tile row `r`.
    fn row(&self, r: usize) -> &[(u32, BinEntry)] {
        &self.by_row[self.row_start[r] as usize..self.row_start[r + 1] as usize]
    }
}

/// Bins the pieces of the batches that `staged` holds in order (each [`StagedBatch::stage`]d)
/// into the tiles of `grid`, reusing the lists in `bins`: each row of tiles takes, in parallel,
/// batch after batch, the pairs of that row, which keeps triangle order.
pub fn bin_staged(grid: TileGrid, staged: &[StagedBatch], bins: &mut Vec<Vec<BinEntry>>) {
    bins.resize_with(grid.rows * grid.cols, Vec::new);
    bins.par_chunks_mut(grid.cols).enumerate().for_each(|(tile_row, row_bins)| {
        row_bins.iter_mut().for_each(Vec::clear);
        let first = (tile_row * grid.cols) as u32;
        for st in staged {
            for &(tile, entry) in st.row(tile_row) {
                row_bins[(tile - first) as usize].push(entry);
            }
        }
    });
}

/// The `(tile, entry)` pairs of one piece: every tile its bounding box touches that no edge
/// rejects, flagged as covering it where all three accept the whole tile.
fn push_tiles(grid: TileGrid, piece: &CoverageTri, entry: BinEntry, pairs: &mut Vec<(u32, BinEntry)>) {
    let [r0, r1, c0, c1] = piece.bbox.map(|v| v as usize);
    let (tr0, tr1, tc0, tc1) = (r0 / TILE_H, r1 / TILE_H, c0 / TILE_W, c1 / TILE_W);
    if tr0 == tr1 && tc0 == tc1 {
        pairs.push(((tr0 * grid.cols + tc0) as u32, entry));
        return;
    }
    for tr in tr0..=tr1 {
        for tc in tc0..=tc1 {
            let (rows, cols) = grid.tile_rect(tr, tc);
            let rows = (rows.0.max(r0 as i64), rows.1.min(r1 as i64));
            let cols = (cols.0.max(c0 as i64), cols.1.min(c1 as i64));
            if piece.edges.iter().any(|e| e.max_over(rows, cols) < 0) {
                continue;
            }
            let full = piece.edges.iter().all(|e| e.min_over(rows, cols) >= 0);
            pairs.push(((tr * grid.cols + tc) as u32, if full { entry.covering_tile() } else { entry }));
        }
    }
}
