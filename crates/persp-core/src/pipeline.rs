//! The only place that calls the stages in order (see the crate doc for the list).

use rayon::prelude::*;

use crate::binning::{TILE_H, TileBins, TileGrid, bin_pieces};
use crate::clip::ClipPlanes;
use crate::error::Result;
use crate::fragments::{TriangleData, Fragments, GBufferMut};
use crate::input::{ClipMesh, CullMode, Resolution};
use crate::raster::{TileScratch, raster_tile};
use crate::resolve::{GBufferRow, resolve_row};
use crate::setup::{SetupBatch, SetupContext};
use crate::threads;
use crate::viewport::Viewport;

/// Options of [`rasterize`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RasterOptions {
    pub cull: CullMode,
    /// Worker threads; `None`: `PERSP_NUM_THREADS`, else all cores. The output is the same bytes
    /// for every count.
    pub threads: Option<usize>,
    /// Use the vector (AVX2) build of the hot loops where the CPU has it. `false` forces the
    /// portable build; both give identical bytes (a test checks it).
    pub simd: bool,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions { cull: CullMode::None, threads: None, simd: true }
    }
}

/// Triangles per unit of parallel setup work.
const SETUP_CHUNK: usize = 4096;

/// Rasterizes clip-space triangles into a new G-buffer.
///
/// ```
/// use persp_core::{ClipMesh, RasterOptions, Resolution, rasterize};
/// // One triangle covering the left half of a 4 x 4 image, at depth 0.5.
/// let pos = [[-1.0, -1.0, 0.5, 1.0], [0.0, -1.0, 0.5, 1.0], [-1.0, 3.0, 0.5, 1.0]];
/// let mesh = ClipMesh::new(&pos, &[[0u32, 1, 2]]).unwrap();
/// let frags = rasterize(&mesh, Resolution::new(4, 4).unwrap(), &RasterOptions::default()).unwrap();
/// assert_eq!(frags.tri_id[0], 0); // top-left pixel
/// assert_eq!(frags.tri_id[3], -1); // top-right pixel
/// assert_eq!(frags.depth[0], 0.5);
/// ```
pub fn rasterize(mesh: &ClipMesh, res: Resolution, opts: &RasterOptions) -> Result<Fragments> {
    let mut frags = Fragments::zeroed(res);
    frags.triangles = rasterize_into(mesh, res, opts, frags.gbuffer_mut())?;
    Ok(frags)
}

/// Rasterizes into existing planes (every pixel is written), so repeated frames reuse memory.
/// Returns the per-triangle data that interpolation needs.
pub fn rasterize_into(mesh: &ClipMesh, res: Resolution, opts: &RasterOptions, out: GBufferMut) -> Result<TriangleData> {
    out.check(res)?;
    let pool = threads::pool(threads::thread_count(opts.threads)?)?;
    Ok(pool.install(|| {
        let setup = setup_all(mesh, res, opts.cull);
        let grid = TileGrid::new(res.width(), res.height());
        let bins = bin_pieces(grid, &setup.coverage);
        raster_and_resolve(&setup, &bins, out, opts.simd);
        let vertex_w = (0..mesh.triangles().len()).into_par_iter().map(|t| mesh.corners(t).map(|c| c[3])).collect();
        TriangleData { vertex_w, planes: setup.weights, clipped: setup.clipped }
    }))
}

/// Clip and setup for every triangle, in parallel chunks, concatenated in triangle order.
fn setup_all(mesh: &ClipMesh, res: Resolution, cull: CullMode) -> SetupBatch {
    let viewport = Viewport::new(res);
    let planes = ClipPlanes::new(&viewport);
    let ctx = SetupContext { viewport, res, cull };
    let n = mesh.triangles().len();
    let batches: Vec<SetupBatch> = (0..n.div_ceil(SETUP_CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let mut batch = SetupBatch::default();
            for t in chunk * SETUP_CHUNK..((chunk + 1) * SETUP_CHUNK).min(n) {
                let corners = mesh.corners(t);
                ctx.setup(t as u32, &corners, &planes.clip(&corners), &mut batch);
            }
            batch
        })
        .collect();
    let mut all = SetupBatch::default();
    for mut batch in batches {
        let offset = all.weights.len() as u32;
        all.coverage.extend(batch.coverage.iter_mut().map(|c| {
            c.weights += offset;
            *c
        }));
        all.weights.append(&mut batch.weights);
        all.clipped.append(&mut batch.clipped);
    }
    all
}

/// Tiles in parallel: each worker takes a band of `TILE_H` image rows, walks its tiles left to
/// right, and writes the band's rows of the output (disjoint slices: no locking, no unsafe).
fn raster_and_resolve(setup: &SetupBatch, bins: &TileBins, out: GBufferMut, simd: bool) {
    let grid = bins.grid;
    let band = TILE_H * grid.width;
    out.tri_id
        .par_chunks_mut(band)
        .zip(out.bary.par_chunks_mut(band))
        .zip(out.depth.par_chunks_mut(band))
        .zip(out.w.par_chunks_mut(band))
        .enumerate()
        .for_each_init(TileScratch::default, |scratch, (tile_row, (((tri_id, bary), depth), w))| {
            for tile_col in 0..grid.cols {
                let (rows, cols) = grid.tile_rect(tile_row, tile_col);
                raster_tile(rows, cols, bins.bin(tile_row, tile_col), &setup.coverage, scratch, simd);
                for row in rows.0..=rows.1 {
                    let local = (row - rows.0) as usize;
                    let span = local * grid.width + cols.0 as usize..local * grid.width + cols.1 as usize + 1;
                    let row_out = GBufferRow {
                        tri_id: &mut tri_id[span.clone()],
                        bary: &mut bary[span.clone()],
                        depth: &mut depth[span.clone()],
                        w: &mut w[span],
                    };
                    resolve_row(row, cols, local, scratch, &setup.weights, row_out, simd);
                }
            }
        });
}
