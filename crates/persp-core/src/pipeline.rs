//! The only place that calls the stages in order (see the crate doc for the list).

use std::sync::Mutex;

use rayon::prelude::*;

use crate::binning::{BATCH_TRIANGLES, StagedBatch, TILE_H, TileBins, TileGrid, bin_pieces};
use crate::clip::ClipPlanes;
use crate::error::Result;
use crate::fragments::{TriangleData, Fragments, GBufferMut};
use crate::input::{ClipMesh, CullMode, Resolution};
use crate::raster::{TileScratch, raster_tile};
use crate::resolve::{RowStaging, resolve_band};
use crate::setup::{ClippedPiece, Plane, SetupBatch, SetupContext};
use crate::store::{self, Stores};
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
    let (out, triangles) = frags.split_mut();
    render(mesh, res, opts, out, triangles, Stores::Cached)?;
    Ok(frags)
}

/// Rasterizes into existing planes (every pixel is written) and per-triangle data, so that
/// repeated frames reuse all their memory; the planes are written with streaming stores
/// (`store`), best when they were written before.
///
/// ```
/// use persp_core::*;
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
/// let mesh = ClipMesh::new(&pos, &[[0u32, 1, 2]]).unwrap();
/// let res = Resolution::new(16, 16).unwrap();
/// let mut frags = rasterize(&mesh, res, &RasterOptions::default()).unwrap();
/// let first = frags.clone();
/// let (out, triangles) = frags.split_mut();
/// rasterize_into(&mesh, res, &RasterOptions::default(), out, triangles).unwrap();
/// assert_eq!(frags, first);
/// ```
pub fn rasterize_into(
    mesh: &ClipMesh,
    res: Resolution,
    opts: &RasterOptions,
    out: GBufferMut,
    triangles: &mut TriangleData,
) -> Result<()> {
    render(mesh, res, opts, out, triangles, Stores::Streaming)
}

fn render(
    mesh: &ClipMesh,
    res: Resolution,
    opts: &RasterOptions,
    out: GBufferMut,
    triangles: &mut TriangleData,
    stores: Stores,
) -> Result<()> {
    out.check(res)?;
    Workspace::with_cached(|ws| ws.run(mesh, res, opts, out, triangles, stores))
}

/// The working memory of one call (setup batches, pieces, bins), kept between calls so that
/// repeated frames allocate nothing: O(triangles), no per-pixel or per-triangle allocation.
#[derive(Default)]
struct Workspace {
    batches: Vec<SetupBatch>,
    clipped: Vec<ClippedPiece>,
    staged: Vec<StagedBatch>,
    bins: Vec<Vec<u32>>,
}

impl Workspace {
    /// Runs `f` with a workspace from the process-wide cache (or a new one if another call holds
    /// them all), and returns it to the cache afterwards.
    fn with_cached<T>(f: impl FnOnce(&mut Workspace) -> T) -> T {
        static CACHE: Mutex<Vec<Workspace>> = Mutex::new(Vec::new());
        let take = || CACHE.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut ws = take().unwrap_or_default();
        let out = f(&mut ws);
        CACHE.lock().unwrap_or_else(|e| e.into_inner()).push(ws);
        out
    }

    fn run(
        &mut self,
        mesh: &ClipMesh,
        res: Resolution,
        opts: &RasterOptions,
        out: GBufferMut,
        triangles: &mut TriangleData,
        stores: Stores,
    ) -> Result<()> {
        let pool = threads::pool(threads::thread_count(opts.threads)?)?;
        pool.install(|| {
            let viewport = Viewport::new(res);
            self.setup_all(mesh, viewport, res, opts.cull);
            let grid = TileGrid::new(res.width(), res.height());
            bin_pieces(grid, &self.batches, &mut self.staged, &mut self.bins);
            let bins = TileBins { grid, bins: &self.bins };
            raster_and_resolve(&self.batches, &bins, out, opts.simd, stores);
            self.clipped.clear();
            self.clipped.extend(self.batches.iter().flat_map(|b| b.clipped.iter().copied()));
            triangles.refill(mesh, res, &self.clipped);
        });
        Ok(())
    }

    /// Clip and setup for every triangle, in parallel batches (kept in triangle order).
    fn setup_all(&mut self, mesh: &ClipMesh, viewport: Viewport, res: Resolution, cull: CullMode) {
        let planes = ClipPlanes::new(&viewport);
        let ctx = SetupContext { viewport, res, cull };
        let n = mesh.triangles().len();
        self.batches.resize_with(n.div_ceil(BATCH_TRIANGLES), Default::default);
        self.batches.par_iter_mut().enumerate().for_each(|(chunk, batch)| {
            batch.clear();
            batch.planes.resize(BATCH_TRIANGLES, [Plane::default(); 3]);
            for t in chunk * BATCH_TRIANGLES..((chunk + 1) * BATCH_TRIANGLES).min(n) {
                let corners = mesh.corners(t);
                ctx.setup(t as u32, &corners, &planes.clip(&corners), batch);
            }
        });
    }
}

/// Tiles in parallel: each worker takes a band of `TILE_H` image rows (disjoint slices of the
/// output: no locking, no unsafe), rasters its tiles left to right, then resolves the band row by
/// row across the whole image width.
fn raster_and_resolve(
    batches: &[SetupBatch],
    bins: &TileBins<'_>,
    out: GBufferMut,
    simd: bool,
    stores: Stores,
) {
    let grid = bins.grid;
    let init = <(Vec<TileScratch>, RowStaging)>::default;
    out.for_each_band(grid.width, TILE_H, init, |tile_row, (tiles, stage), band| {
        tiles.resize_with(grid.cols, TileScratch::default);
        for (tile_col, tile) in tiles.iter_mut().enumerate() {
            let (rows, cols) = grid.tile_rect(tile_row, tile_col);
            raster_tile(rows, cols, bins.bin(tile_row, tile_col), batches, tile, simd);
        }
        resolve_band((tile_row * TILE_H) as i64, tiles, batches, stage, band, grid.width, simd, stores);
        store::fence();
    });
}
