//! **Resolve** of segment and point pieces: their kind for the one driver (`pipeline`), whose
//! binning, tile raster and depth test they share with triangles (the key is `z/w` rounded to
//! f32, the stored depth, and a strictly smaller key wins, so ties keep the lower id).
//!
//! Per pixel a piece won: `w = 1 / (q_0 + q_1)` (paper eq. 12) and `t = q_1 w` (eq. 16), in f64,
//! rounded once to f32; where the pixel center projects beyond an end of the piece (`s` outside
//! `[0, 1]`, `lines::setup`), that end's weights, depth and `w`.

use crate::binning::TILE_W;
use crate::fragments::{GBufferMut, GBufferRow};
use crate::pipeline::{Primitives, Target, WorkspaceCache};
use crate::raster::{EMPTY, TileScratch};
use crate::setup::SetupBatch;

use super::setup::{LinePlanes, PrimChunk, planes_of};

/// Segments or points for the driver: `setup_one(i, chunk)` sets up primitive `i`.
pub struct Lines<'a, F> {
    pub count: usize,
    pub target: Target<'a>,
    pub setup_one: F,
}

impl<F: Fn(usize, &mut PrimChunk<'_>) + Sync> Primitives for Lines<'_, F> {
    type Extra = Vec<LinePlanes>;
    type BandState = ();

    fn count(&self) -> usize {
        self.count
    }

    fn target(&self) -> Target<'_> {
        self.target
    }

    fn cache() -> &'static WorkspaceCache<Vec<LinePlanes>> {
        static CACHE: WorkspaceCache<Vec<LinePlanes>> = std::sync::Mutex::new(Vec::new());
        &CACHE
    }

    fn setup_batch(&self, first: usize, end: usize, batch: &mut SetupBatch, planes: &mut Vec<LinePlanes>) {
        planes.clear();
        let mut chunk = PrimChunk { base: first as u32, setup: batch, planes };
        for i in first..end {
            (self.setup_one)(i, &mut chunk);
        }
    }

    fn resolve_band(
        &self,
        first_row: i64,
        tiles: &[TileScratch],
        _: &[SetupBatch],
        planes: &[Vec<LinePlanes>],
        _: &mut (),
        mut band: GBufferMut<'_>,
        width: usize,
        _: bool,
    ) {
        let clear = matches!(self.target, Target::Clear);
        let rows_in_band = band.w.len() / width;
        for (tile_col, tile) in tiles.iter().enumerate() {
            if tile.empty && !clear {
                continue;
            }
            let cols = ((tile_col * TILE_W) as i64, ((tile_col + 1) * TILE_W).min(width) as i64 - 1);
            let n = (cols.1 - cols.0 + 1) as usize;
            for local in 0..rows_in_band {
                let row = first_row + local as i64;
                let mut out = GBufferRow::in_band(&mut band, width, local, cols);
                if tile.empty {
                    clear_pixels(&mut out, 0..n);
                } else if let Some(sole) = tile.sole {
                    // The depth key the tile raster would have stored (`raster::SolePiece`).
                    let row_part = sole.depth.row_part(row as f64);
                    for i in 0..n {
                        let z = sole.depth.at(cols.0 as f64 + (i as i32) as f64, row_part) as f32;
                        resolve_pixel(row, cols.0 + i as i64, planes_of(planes, sole.id), z, &mut out, i);
                    }
                } else {
                    let (ids, depths) = (&tile.id[local * TILE_W..][..n], &tile.depth[local * TILE_W..][..n]);
                    resolve_row(row, cols.0, ids, depths, planes, out, clear);
                }
            }
        }
    }
}

/// Writes a row of pixels from column `first_col` from the tile row's winners `ids` and their
/// `depths` into `out`. Pixels no piece won are cleared if `clear`, else left alone.
fn resolve_row(row: i64, first_col: i64, ids: &[u32], depths: &[f32], planes: &[Vec<LinePlanes>], mut out: GBufferRow, clear: bool) {
    for (i, (&id, &z)) in ids.iter().zip(depths).enumerate() {
        if id != EMPTY {
            resolve_pixel(row, first_col + i as i64, planes_of(planes, id), z, &mut out, i);
        } else if clear {
            clear_pixels(&mut out, i..i + 1);
        }
    }
}

/// Empties the pixels `run` of `out`.
fn clear_pixels(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    out.tri_id[run.clone()].fill(-1);
    out.bary[run.clone()].fill([0.0; 3]);
    out.depth[run.clone()].fill(f32::INFINITY);
    out.w[run].fill(f32::INFINITY);
}

/// Pixel `i` of `out` (at `row`, `col`), won by the primitive of planes `p` at depth key `z`.
#[inline]
fn resolve_pixel(row: i64, col: i64, p: &LinePlanes, z: f32, out: &mut GBufferRow<'_>, i: usize) {
    let (r, c) = (row as f64, col as f64);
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
