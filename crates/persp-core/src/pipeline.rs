//! The only place that calls the stages in order (see the crate doc for the list).

use std::sync::Mutex;

use rayon::prelude::*;

use crate::binning::{BATCH_TRIANGLES, StagedBatch, TILE_H, TileBins, TileGrid, bin_pieces};
use crate::clip::ClipPlanes;
use crate::error::Result;
use crate::fragments::{TriangleData, Fragments, GBufferMut};
use crate::input::{ClipMesh, CullMode, Resolution};
use crate::raster::{TileScratch, raster_tile};
use crate::resolve::{RowStaging, StreamPattern, resolve_band};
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
    render(mesh, res, opts, out, triangles, Stores::Cached, StreamPattern::StagedRows)?;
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
    render(mesh, res, opts, out, triangles, Stores::Streaming, StreamPattern::for_this_cpu())
}

fn render(
    mesh: &ClipMesh,
    res: Resolution,
    opts: &RasterOptions,
    out: GBufferMut,
    triangles: &mut TriangleData,
    stores: Stores,
    pattern: StreamPattern,
) -> Result<()> {
    out.check(res)?;
    Workspace::with_cached(|ws| ws.run(mesh, res, opts, out, triangles, stores, pattern))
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

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        mesh: &ClipMesh,
        res: Resolution,
        opts: &RasterOptions,
        out: GBufferMut,
        triangles: &mut TriangleData,
        stores: Stores,
        pattern: StreamPattern,
    ) -> Result<()> {
        let pool = threads::pool(threads::thread_count(opts.threads)?)?;
        pool.install(|| {
            let viewport = Viewport::new(res);
            self.setup_all(mesh, viewport, res, opts.cull);
            let grid = TileGrid::new(res.width(), res.height());
            bin_pieces(grid, &self.batches, &mut self.staged, &mut self.bins);
            let bins = TileBins { grid, bins: &self.bins };
            raster_and_resolve(&self.batches, &bins, out, opts.simd, stores, pattern);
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
    pattern: StreamPattern,
) {
    let grid = bins.grid;
    let init = <(Vec<TileScratch>, RowStaging)>::default;
    out.for_each_band(grid.width, TILE_H, init, |tile_row, (tiles, stage), band| {
        tiles.resize_with(grid.cols, TileScratch::default);
        for (tile_col, tile) in tiles.iter_mut().enumerate() {
            let (rows, cols) = grid.tile_rect(tile_row, tile_col);
            raster_tile(rows, cols, bins.bin(tile_row, tile_col), batches, tile, simd);
        }
        resolve_band((tile_row * TILE_H) as i64, tiles, batches, stage, band, grid.width, simd, stores, pattern);
        store::fence();
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ground plane receding to the horizon over the lower half (tiles it covers alone, tiles it
    /// shares, empty tiles above), and small triangles scattered over the left half.
    fn scene(aspect: f64) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
        let mut pos = vec![[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [400.0, 0.1, 0.999, 400.0], [-400.0, 0.1, 0.999, 400.0]];
        let mut tri = vec![[0u32, 1, 2], [0, 2, 3]];
        let mut state = 7u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0
        };
        for _ in 0..40 {
            let (x, y, z) = (next() * 0.5 - 0.5, next(), next() * 0.5);
            let first = pos.len() as u32;
            for (dx, dy) in [(0.0, 0.0), (0.08, 0.0), (0.0, 0.08 * aspect as f32)] {
                pos.push([x + dx, y + dy, z, 1.0]);
            }
            tri.push([first, first + 1, first + 2]);
        }
        (pos, tri)
    }

    /// Reused buffers written with either streaming pattern hold the bytes a fresh render does,
    /// with rows whose planes are 16-byte aligned (width a multiple of 4, which the in-place
    /// writer takes) and rows that are not (which it leaves to the staged path).
    #[test]
    fn both_stream_patterns_write_the_bytes_of_a_fresh_render() {
        for (h, w) in [(160, 512), (70, 250), (64, 196)] {
            let res = Resolution::new(h, w).unwrap();
            let (pos, tri) = scene(w as f64 / h as f64);
            let mesh = ClipMesh::new(&pos, &tri).unwrap();
            for simd in [false, true] {
                let opts = RasterOptions { threads: Some(2), simd, ..Default::default() };
                let fresh = rasterize(&mesh, res, &opts).unwrap();
                assert!(fresh.tri_id.iter().filter(|&&t| t == 0 || t == 1).count() > (h * w / 4) as usize);
                assert!(fresh.tri_id.iter().any(|&t| t > 1) && fresh.tri_id.contains(&-1));
                for pattern in [StreamPattern::StagedRows, StreamPattern::InPlace] {
                    let mut reused = fresh.clone();
                    reused.tri_id.fill(5);
                    reused.bary.fill([9.0; 3]);
                    reused.depth.fill(-3.0);
                    reused.w.fill(f32::NAN);
                    let (out, triangles) = reused.split_mut();
                    render(&mesh, res, &opts, out, triangles, Stores::Streaming, pattern).unwrap();
                    let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
                    let what = format!("{h}x{w}, simd {simd}, {pattern:?}");
                    assert_eq!(reused.tri_id, fresh.tri_id, "{what}: tri_id");
                    assert!(same(reused.bary.as_flattened(), fresh.bary.as_flattened()), "{what}: bary");
                    assert!(same(&reused.depth, &fresh.depth), "{what}: depth");
                    assert!(same(&reused.w, &fresh.w), "{what}: w");
                }
            }
        }
    }
}
