//! **Raster and resolve** of segment and point pieces. Coverage and the depth test are the core's
//! own (`binning`, `raster::raster_tile_over`: the key is `z/w` rounded to f32, the stored depth,
//! and a strictly smaller key wins, so ties keep the lower id); around them:
//!
//! - [`Target::Over`] seeds each tile from the G-buffer being drawn over, so the new pieces must
//!   beat what is there: the key of an existing pixel is its stored depth, which is the key its
//!   own depth test used, plus a bias ([`Over::bias_of`]), rounded to f32 (a bias below half an
//!   f32 step of the depth has no effect). So drawing segments over triangles decides every pixel
//!   as drawing them all in one pass would, but for the bias. Tiles that no piece touches are not
//!   visited, and pixels no piece wins keep every plane as it was.
//! - Resolve, per pixel a piece won: `w = 1 / (q_0 + q_1)` (paper eq. 12) and `t = q_1 w`
//!   (eq. 16), in f64, rounded once to f32; where the pixel center projects beyond an end of the
//!   piece (`s` outside `[0, 1]`, `lines::setup`), that end's weights, depth and `w`.

use crate::binning::{TILE_H, TILE_W, TileBins, TileGrid, bin_pieces};
use crate::fragments::GBufferMut;
use crate::raster::{EMPTY, TileScratch, raster_tile_over};
use crate::resolve::GBufferRow;

use crate::setup::SetupBatch;

use super::setup::{LinePlanes, planes_of};

/// How the depth test sees what the G-buffer holds before drawing over it.
#[derive(Debug, Clone, Copy)]
pub struct Over<'a> {
    /// Added to every existing pixel's depth.
    pub bias: f64,
    /// Added as well to the depth of pixels whose id is an index into it (a per-triangle,
    /// slope-scaled bias; see `lines::wireframe`).
    pub per_id: &'a [f64],
}

impl Over<'_> {
    /// The bias an existing pixel of id `id` gets.
    pub fn bias_of(&self, id: i32) -> f64 {
        self.bias + usize::try_from(id).ok().and_then(|i| self.per_id.get(i)).copied().unwrap_or(0.0)
    }
}

/// Where the pieces are drawn.
#[derive(Debug, Clone, Copy)]
pub enum Target<'a> {
    /// Into cleared planes: every pixel is written.
    Clear,
    /// Over the planes' current content.
    Over(Over<'a>),
}

/// Draws the pieces of `batches` into `out` (checked to be `width * height` pixels); `planes`
/// are the chunks' planes (`lines::setup::PrimChunk`). Tiles in parallel, one band of `TILE_H`
/// rows per task (disjoint slices), as the triangle pipeline.
pub fn draw(
    batches: &[SetupBatch],
    planes: &[Vec<LinePlanes>],
    width: usize,
    height: usize,
    out: GBufferMut,
    target: Target,
    simd: bool,
) {
    let grid = TileGrid::new(width, height);
    let mut lists = Vec::new();
    bin_pieces(grid, batches, &mut Vec::new(), &mut lists);
    let bins = TileBins { grid, bins: &lists };
    out.for_each_band(grid.width, TILE_H, TileScratch::default, |tile_row, scratch, mut band| {
        for tile_col in 0..grid.cols {
            let bin = bins.bin(tile_row, tile_col);
            let (rows, cols) = grid.tile_rect(tile_row, tile_col);
            let clear = match target {
                Target::Clear => {
                    scratch.clear();
                    true
                }
                Target::Over(_) if bin.is_empty() => continue,
                Target::Over(over) => {
                    seed(rows, cols, grid.width, band.tri_id, band.depth, over, scratch);
                    false
                }
            };
            raster_tile_over(rows, cols, bin, batches, scratch, simd);
            for row in rows.0..=rows.1 {
                let local = (row - rows.0) as usize;
                let row_out = GBufferRow::in_band(&mut band, grid.width, local, cols);
                resolve_row(row, cols, &scratch.id[local * TILE_W..], &scratch.depth[local * TILE_W..], planes, row_out, clear);
            }
        }
    });
}

/// Fills the tile's scratch from the band's existing pixels (`tri_id`, `depth` start at the
/// band's first row; `width` is the image width).
fn seed(
    rows: (i64, i64),
    cols: (i64, i64),
    width: usize,
    tri_id: &[i32],
    depth: &[f32],
    over: Over,
    scratch: &mut TileScratch,
) {
    let n = (cols.1 - cols.0 + 1) as usize;
    for local in 0..=(rows.1 - rows.0) as usize {
        let src = local * width + cols.0 as usize;
        let dst = local * TILE_W;
        for i in 0..n {
            scratch.depth[dst + i] = (f64::from(depth[src + i]) + over.bias_of(tri_id[src + i])) as f32;
            scratch.id[dst + i] = EMPTY;
        }
    }
}

/// Writes image row `row`, columns `cols`, from the tile row's winners `ids` and their `depths`
/// into `out` (whose slices start at column `cols.0`). Pixels no piece won are cleared if
/// `clear`, else left alone.
fn resolve_row(
    row: i64,
    cols: (i64, i64),
    ids: &[u32],
    depths: &[f32],
    planes: &[Vec<LinePlanes>],
    out: GBufferRow,
    clear: bool,
) {
    let r = row as f64;
    for (i, (&id, &z)) in ids.iter().zip(depths).take((cols.1 - cols.0 + 1) as usize).enumerate() {
        if id == EMPTY {
            if clear {
                out.tri_id[i] = -1;
                out.bary[i] = [0.0; 3];
                out.depth[i] = f32::INFINITY;
                out.w[i] = f32::INFINITY;
            }
            continue;
        }
        let p = planes_of(planes, id);
        let c = (cols.0 + i as i64) as f64;
        out.tri_id[i] = p.parent as i32;
        let s = p.s.at(c, p.s.row_part(r));
        if !(0.0..=1.0).contains(&s) {
            let end = &p.ends[usize::from(s > 1.0)];
            out.bary[i] = end.bary;
            out.depth[i] = end.depth;
            out.w[i] = end.w;
        } else {
            let q = p.q.map(|q| q.at(c, q.row_part(r)));
            let w = 1.0 / (q[0] + q[1]);
            out.bary[i] = [(q[0] * w) as f32, (q[1] * w) as f32, 0.0];
            out.depth[i] = z;
            out.w[i] = w as f32;
        }
    }
}
