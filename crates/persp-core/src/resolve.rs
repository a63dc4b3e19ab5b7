//! Stage 7, **resolve**: a tile's visibility (winner and depth per pixel) into the G-buffer.
//!
//! Once per run of pixels with the same winner, its weight planes are recomputed from its corners
//! ([`WeightPlanes::new`], the function setup uses). Once per covered pixel they give
//! `q_i = b_i / w` (setup's module doc),
//! then `w = 1 / sum q` (paper eq. 12) and `b_i = q_i / sum q` (eq. 16), in f64, rounded once to
//! f32. Runs of pixels with the same winner share the planes' row parts, and the loop over a run
//! vectorizes. Empty pixels get `tri_id = -1`, zero weights, and `+inf` depth and w. So does a
//! covered center where `1/w <= 0` or where a weight leaves `[-1, 2]`: snapping can move an edge
//! lying within 1/256 pixel of its plane's horizon (a ground plane reaching 10^6 away) past it,
//! where no point of the triangle projects (legitimate weights at snapped edges are off by
//! about 1/256 pixel over the triangle's width, far inside that range).
//!
//! A row is resolved into a small staging buffer (in L1) and then streamed out to the image with
//! non-temporal stores (`store`), which write the G-buffer without first reading it.

use crate::binning::TILE_W;
use crate::raster::{EMPTY, TileScratch};
use crate::input::ClipMesh;
use crate::setup::{Plane, WeightPlanes};
use crate::viewport::Viewport;
use crate::store::Stores;

/// One image row of the G-buffer, as slices of the output planes.
pub struct GBufferRow<'a> {
    pub tri_id: &'a mut [i32],
    pub bary: &'a mut [[f32; 3]],
    pub depth: &'a mut [f32],
    pub w: &'a mut [f32],
}

impl<'a> GBufferRow<'a> {
    /// Columns `cols.0..=cols.1` of row `local_row` of a band of output planes `width` wide (the
    /// slices a worker owns): what one tile row resolves into.
    #[allow(clippy::too_many_arguments)]
    pub fn in_band(
        tri_id: &'a mut [i32],
        bary: &'a mut [[f32; 3]],
        depth: &'a mut [f32],
        w: &'a mut [f32],
        width: usize,
        local_row: usize,
        cols: (i64, i64),
    ) -> Self {
        let span = local_row * width + cols.0 as usize..local_row * width + cols.1 as usize + 1;
        GBufferRow { tri_id: &mut tri_id[span.clone()], bary: &mut bary[span.clone()], depth: &mut depth[span.clone()], w: &mut w[span] }
    }
}

/// Writes tile row `tile_row` (image row `row`, columns `cols.0..=cols.1`) into `out`, whose
/// slices start at column `cols.0`.
pub fn resolve_row(
    row: i64,
    cols: (i64, i64),
    tile_row: usize,
    scratch: &TileScratch,
    cache: &mut PlaneCache,
    mesh: &ClipMesh,
    viewport: &Viewport,
    out: GBufferRow<'_>,
    simd: bool,
    stores: Stores,
) {
    #[cfg(target_arch = "x86_64")]
    if simd && crate::simd::avx2_available() {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        unsafe { resolve_row_avx2(row, cols, tile_row, scratch, cache, mesh, viewport, out, stores) };
        return;
    }
    resolve_row_generic(row, cols, tile_row, scratch, cache, mesh, viewport, out, stores);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn resolve_row_avx2(
    row: i64,
    cols: (i64, i64),
    tile_row: usize,
    scratch: &TileScratch,
    cache: &mut PlaneCache,
    mesh: &ClipMesh,
    viewport: &Viewport,
    out: GBufferRow<'_>,
    stores: Stores,
) {
    resolve_row_generic(row, cols, tile_row, scratch, cache, mesh, viewport, out, stores);
}

#[inline(always)]
fn resolve_row_generic(
    row: i64,
    cols: (i64, i64),
    tile_row: usize,
    scratch: &TileScratch,
    cache: &mut PlaneCache,
    mesh: &ClipMesh,
    viewport: &Viewport,
    out: GBufferRow<'_>,
    stores: Stores,
) {
    let n = (cols.1 - cols.0 + 1) as usize;
    let ids = &scratch.id[tile_row * TILE_W..][..n];
    let depths = &scratch.depth[tile_row * TILE_W..][..n];
    let mut stage = Staging { tri_id: [0; TILE_W], bary: [[0.0; 3]; TILE_W], depth: [0.0; TILE_W], w: [0.0; TILE_W] };
    let image = out;
    let mut out = GBufferRow {
        tri_id: &mut stage.tri_id[..n],
        bary: &mut stage.bary[..n],
        depth: &mut stage.depth[..n],
        w: &mut stage.w[..n],
    };
    let mut start = 0;
    while start < n {
        let id = ids[start];
        let end = start + ids[start..].iter().position(|&v| v != id).unwrap_or(n - start);
        let run = start..end;
        if id == EMPTY {
            out.tri_id[run.clone()].fill(-1);
            out.bary[run.clone()].fill([0.0; 3]);
            out.depth[run.clone()].fill(f32::INFINITY);
            out.w[run].fill(f32::INFINITY);
        } else {
            let planes = cache.get(id, mesh, viewport);
            let r = row as f64;
            let row_parts = planes.map(|p| p.row_part(r));
            let first_col = (cols.0 + start as i64) as f64;
            out.tri_id[run.clone()].fill(id as i32);
            out.depth[run.clone()].copy_from_slice(&depths[run.clone()]);
            resolve_run(&planes, row_parts, first_col, &mut out.bary[run.clone()], &mut out.w[run.clone()]);
            // Centers beyond the horizon (module doc) are rare: find them in a second pass over
            // the staged run, so that the pass above stays branch-free and vectorized.
            let bad = out.w[run.clone()].iter().zip(&out.bary[run.clone()]).any(|(w, b)| beyond_horizon(*w, b));
            if bad {
                blank_beyond_horizon(&mut out, run.clone());
            }
        }
        start = end;
    }
    stores.copy(image.tri_id, &stage.tri_id[..n]);
    stores.copy(image.bary, &stage.bary[..n]);
    stores.copy(image.depth, &stage.depth[..n]);
    stores.copy(image.w, &stage.w[..n]);
}

/// The weights and `w` of a run of pixels of one triangle: the vectorized heart of resolve.
/// Computed into separate arrays first (they vectorize 4 doubles wide), then interleaved.
#[inline(always)]
fn resolve_run(planes: &[Plane; 3], row_parts: [f64; 3], first_col: f64, bary: &mut [[f32; 3]], w: &mut [f32]) {
    let n = w.len();
    let mut b = [[0.0f32; TILE_W]; 3];
    for i in 0..n {
        let c = first_col + i as f64;
        let q = [0, 1, 2].map(|k| planes[k].at(c, row_parts[k]));
        let inv = 1.0 / (q[0] + q[1] + q[2]);
        for k in 0..3 {
            b[k][i] = (q[k] * inv) as f32;
        }
        w[i] = inv as f32;
    }
    for (i, out) in bary.iter_mut().enumerate() {
        *out = [b[0][i], b[1][i], b[2][i]];
    }
}

/// Whether resolved weights say the center is beyond the triangle's horizon: `1/w <= 0` there
/// (w negative, infinite or NaN), or weights outside `[-1, 2]`.
#[inline]
fn beyond_horizon(w: f32, bary: &[f32; 3]) -> bool {
    !(w > 0.0 && w < f32::INFINITY) || bary.iter().any(|b| !(-1.0..=2.0).contains(b))
}

/// Empties the pixels of `run` whose weights say the center is beyond the triangle's horizon.
#[cold]
fn blank_beyond_horizon(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    for p in run {
        if beyond_horizon(out.w[p], &out.bary[p]) {
            out.tri_id[p] = -1;
            out.bary[p] = [0.0; 3];
            out.depth[p] = f32::INFINITY;
            out.w[p] = f32::INFINITY;
        }
    }
}

/// The weight planes of recently seen triangles, so that a small triangle spanning several rows
/// (or tiles) is set up once per worker rather than once per run. Entries are pure functions of
/// the triangle, so hits and misses give the same bytes.
pub struct PlaneCache {
    keys: Box<[u32; PLANE_CACHE]>,
    planes: Box<[[Plane; 3]; PLANE_CACHE]>,
}

/// Entries of a [`PlaneCache`] (direct-mapped by triangle index): 36 KiB.
const PLANE_CACHE: usize = 512;

impl Default for PlaneCache {
    fn default() -> Self {
        PlaneCache { keys: Box::new([EMPTY; PLANE_CACHE]), planes: Box::new([[Plane::default(); 3]; PLANE_CACHE]) }
    }
}

impl PlaneCache {
    #[inline]
    fn get(&mut self, id: u32, mesh: &ClipMesh, viewport: &Viewport) -> [Plane; 3] {
        let slot = id as usize % PLANE_CACHE;
        if self.keys[slot] != id {
            // Setup produced coverage for this triangle, so its planes exist (it is not edge-on).
            self.planes[slot] = WeightPlanes::new(viewport, &mesh.corners(id as usize)).map_or([Plane::default(); 3], |p| p.q);
            self.keys[slot] = id;
        }
        self.planes[slot]
    }
}

/// One tile row of output, resolved before it is streamed to the image.
struct Staging {
    tri_id: [i32; TILE_W],
    bary: [[f32; 3]; TILE_W],
    depth: [f32; TILE_W],
    w: [f32; TILE_W],
}
