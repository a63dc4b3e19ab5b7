//! **The one driver**: the only place that calls the stages in order (see the crate doc for the
//! list), for every primitive kind. Triangles, segments and points differ only in their setup and
//! in the weight rule their resolve applies ([`Primitives`]); the order of the stages, the
//! parallel split, the depth test, the target (a new G-buffer, or drawing over an existing one)
//! and the reused working memory are the same for all of them.

use std::sync::Mutex;

use rayon::prelude::*;

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::binning::{StagedBatch, TILE_H, TILE_W, TileBins, TileGrid, bin_staged};
use crate::clip::ClipPlanes;
use crate::error::Result;
use crate::fragments::{Fragments, GBufferMut, TriangleData};
use crate::input::{ClipMesh, CullMode, Resolution};
use crate::raster::{EMPTY, TileScratch, raster_tile, raster_tile_over};
use crate::resolve::{RowStaging, resolve_band};
use crate::setup::{Plane, SetupBatch, SetupContext};
use crate::store::{self, Stores, StreamPattern};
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
    let mut frags = Fragments::zeroed(res)?;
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
pub fn rasterize_into(mesh: &ClipMesh, res: Resolution, opts: &RasterOptions, out: GBufferMut, triangles: &mut TriangleData) -> Result<()> {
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
    let viewport = Viewport::new(res);
    let ctx = SetupContext { viewport, res, cull: opts.cull };
    let kind = Triangles { mesh, ctx, planes: ClipPlanes::new(&viewport), stores, pattern, simd: opts.simd };
    draw(&kind, res, opts.threads, opts.simd, out, |batches| {
        let clipped: Vec<_> = batches.iter().flat_map(|b| b.clipped.iter().copied()).collect();
        triangles.refill(mesh, res, &clipped);
    })
}

/// A primitive kind, as the driver sees it: how its pieces are set up, and the weight rule its
/// resolve applies to the pixels they win.
pub(crate) trait Primitives: Sync {
    /// What resolve reads per setup batch besides the [`SetupBatch`] (triangles keep their
    /// weight planes in the batch itself; segments and points keep theirs here).
    type Extra: Default + Send + Sync + 'static;
    /// A worker's reusable resolve state.
    type BandState: Default + Send;

    /// The number of primitives.
    fn count(&self) -> usize;

    /// Where the pieces are drawn.
    fn target(&self) -> Target<'_>;

    /// The process-wide cache of this kind's working memory.
    fn cache() -> &'static WorkspaceCache<Self::Extra>;

    /// Sets up primitives `first..end` (one batch, `first` a multiple of [`BATCH_PRIMITIVES`]),
    /// in order, into the emptied `batch` and `extra`.
    fn setup_batch(&self, first: usize, end: usize, batch: &mut SetupBatch, extra: &mut Self::Extra);

    /// Resolves a band of tiles (rastered by the driver, left to right) into `band`, its image
    /// rows `first_row..`, `width` pixels a row. Under [`Target::Over`] the pixels no piece won
    /// must be left as they are.
    #[allow(clippy::too_many_arguments)]
    fn resolve_band(
        &self,
        first_row: i64,
        tiles: &[TileScratch],
        batches: &[SetupBatch],
        extras: &[Self::Extra],
        state: &mut Self::BandState,
        band: GBufferMut<'_>,
        width: usize,
        simd: bool,
    );
}

/// Where a kind's pieces are drawn.
#[derive(Debug, Clone, Copy)]
pub enum Target<'a> {
    /// Into a new G-buffer: every pixel is written.
    Clear,
    /// Over the G-buffer's current content ([`Over`]).
    Over(Over<'a>),
}

/// How the depth test sees what a G-buffer holds before drawing over it: each tile is seeded from
/// it, so the new pieces must beat what is there. The key of an existing pixel is its stored
/// depth, which is the key its own depth test used, plus a bias ([`Over::bias_of`]), rounded to
/// f32 (a bias below half an f32 step of the depth has no effect). So drawing over decides every
/// pixel as drawing everything in one pass would, but for the bias. Tiles that no piece touches
/// are not visited, and pixels no piece wins keep every plane as it was.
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

/// The working memory of one call (setup batches, the kind's extras, binning), kept between calls
/// so that repeated frames allocate nothing: O(primitives), no per-pixel or per-primitive
/// allocation.
pub(crate) struct Workspace<E> {
    batches: Vec<SetupBatch>,
    extras: Vec<E>,
    staged: Vec<StagedBatch>,
    bins: Vec<Vec<crate::bin_entry::BinEntry>>,
}

impl<E> Default for Workspace<E> {
    fn default() -> Self {
        Workspace { batches: Vec::new(), extras: Vec::new(), staged: Vec::new(), bins: Vec::new() }
    }
}

/// Workspaces not in use, one per call that ran at the same time as another.
pub(crate) type WorkspaceCache<E> = Mutex<Vec<Workspace<E>>>;

/// Draws `kind`'s primitives into `out` (checked by the caller to be `res`'s size), then calls
/// `finish` with the setup batches (for the per-primitive data the G-buffer keeps), all on the
/// pool of `threads` workers.
pub(crate) fn draw<K: Primitives>(
    kind: &K,
    res: Resolution,
    threads: Option<usize>,
    simd: bool,
    out: GBufferMut,
    finish: impl FnOnce(&[SetupBatch]) + Send,
) -> Result<()> {
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let take = || K::cache().lock().unwrap_or_else(|e| e.into_inner()).pop();
    let mut ws = take().unwrap_or_default();
    pool.install(|| {
        let grid = TileGrid::new(res.width(), res.height());
        setup_and_stage(kind, grid, &mut ws);
        bin_staged(grid, &ws.staged, &mut ws.bins);
        let bins = TileBins { grid, bins: &ws.bins };
        raster_and_resolve(kind, &ws.batches, &ws.extras, &bins, out, simd);
        finish(&ws.batches);
    });
    K::cache().lock().unwrap_or_else(|e| e.into_inner()).push(ws);
    Ok(())
}

/// Setup of every primitive, in parallel batches (kept in primitive order), each batch staged for
/// binning right after its setup, while its pieces are still in cache (a separate pass waits on
/// memory for every piece of a dense mesh).
fn setup_and_stage<K: Primitives>(kind: &K, grid: TileGrid, ws: &mut Workspace<K::Extra>) {
    let n = kind.count();
    let batches = n.div_ceil(BATCH_PRIMITIVES);
    ws.batches.resize_with(batches, Default::default);
    ws.extras.resize_with(batches, Default::default);
    ws.staged.resize_with(batches, StagedBatch::default);
    let work = ws.batches.par_iter_mut().zip(ws.extras.par_iter_mut()).zip(ws.staged.par_iter_mut());
    work.enumerate().for_each(|(b, ((batch, extra), staged))| {
        batch.clear();
        let first = b * BATCH_PRIMITIVES;
        kind.setup_batch(first, (first + BATCH_PRIMITIVES).min(n), batch, extra);
        staged.stage(grid, b, batch);
    });
}

/// Bands in parallel: each worker takes a band of `TILE_H` image rows (disjoint slices of the
/// output: no locking, no unsafe), rasters its tiles left to right, then resolves the band.
fn raster_and_resolve<K: Primitives>(
    kind: &K,
    batches: &[SetupBatch],
    extras: &[K::Extra],
    bins: &TileBins<'_>,
    out: GBufferMut,
    simd: bool,
) {
    let grid = bins.grid;
    let target = kind.target();
    let init = <(Vec<TileScratch>, K::BandState)>::default;
    out.for_each_band(grid.width, TILE_H, init, |tile_row, (tiles, state), band| {
        tiles.resize_with(grid.cols, TileScratch::default);
        for (tile_col, tile) in tiles.iter_mut().enumerate() {
            let (rows, cols) = grid.tile_rect(tile_row, tile_col);
            let bin = bins.bin(tile_row, tile_col);
            match target {
                Target::Clear => raster_tile(rows, cols, bin, batches, tile, simd),
                Target::Over(over) => {
                    tile.sole = None;
                    tile.empty = bin.is_empty();
                    if !tile.empty {
                        seed(rows, cols, grid.width, &band, over, tile);
                        raster_tile_over(rows, cols, bin, batches, tile, simd);
                    }
                }
            }
        }
        kind.resolve_band((tile_row * TILE_H) as i64, tiles, batches, extras, state, band, grid.width, simd);
        store::fence();
    });
}

/// Fills a tile's scratch from the band's existing pixels (the band starts at the tile's first
/// row; `width` is the image width): [`Over`]'s keys, and no winner yet.
fn seed(rows: (i64, i64), cols: (i64, i64), width: usize, band: &GBufferMut<'_>, over: Over, scratch: &mut TileScratch) {
    let n = (cols.1 - cols.0 + 1) as usize;
    for local in 0..=(rows.1 - rows.0) as usize {
        let src = local * width + cols.0 as usize;
        let dst = local * TILE_W;
        for i in 0..n {
            scratch.depth[dst + i] = (f64::from(band.depth[src + i]) + over.bias_of(band.tri_id[src + i])) as f32;
            scratch.id[dst + i] = EMPTY;
        }
    }
}

/// Triangles: setup clips (near/far, guard band), snaps and culls each one and keeps its weight
/// planes in the batch; resolve computes `b_i / w` from them (`resolve`). Drawn into a new
/// G-buffer only (no API draws triangles over one).
struct Triangles<'a> {
    mesh: &'a ClipMesh<'a>,
    ctx: SetupContext,
    planes: ClipPlanes,
    stores: Stores,
    pattern: StreamPattern,
    /// Set up four triangles at a time in AVX2 registers where the CPU has them.
    simd: bool,
}

impl Primitives for Triangles<'_> {
    type Extra = ();
    type BandState = RowStaging;

    fn count(&self) -> usize {
        self.mesh.triangles().len()
    }

    fn target(&self) -> Target<'_> {
        Target::Clear
    }

    fn cache() -> &'static WorkspaceCache<()> {
        static CACHE: WorkspaceCache<()> = Mutex::new(Vec::new());
        &CACHE
    }

    fn setup_batch(&self, first: usize, end: usize, batch: &mut SetupBatch, _: &mut ()) {
        batch.planes.resize(BATCH_PRIMITIVES, [Plane::default(); 3]);
        self.ctx.setup_triangles(self.mesh, &self.planes, first..end, self.simd, batch);
    }

    fn resolve_band(
        &self,
        first_row: i64,
        tiles: &[TileScratch],
        batches: &[SetupBatch],
        _: &[()],
        stage: &mut RowStaging,
        band: GBufferMut<'_>,
        width: usize,
        simd: bool,
    ) {
        resolve_band(first_row, tiles, batches, stage, band, width, simd, self.stores, self.pattern);
    }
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
