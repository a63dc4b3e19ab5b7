//! The per-pixel output of rasterization: a plain buffer that independent operations consume
//! (`interpolate`, and texturing and shading after it), as nvdiffrast splits its ops.

use rayon::prelude::*;

use crate::alloc;
use crate::error::{Error, Result};

use crate::input::{ClipMesh, Resolution, VertexIndex, validate_indices};
use crate::setup::{ClippedPiece, WeightPlanes};
use crate::viewport::Viewport;

/// The G-buffer, row-major `(height, width)` planes; row 0 is the top of the image.
///
/// | plane    | per pixel  | empty pixel |
/// |----------|------------|-------------|
/// | `tri_id` | `i32`, index into the triangles | `-1` |
/// | `bary`   | `[f32; 3]`, perspective-correct weights of `tri[tri_id]`'s corners | `[0, 0, 0]` |
/// | `depth`  | `f32`, NDC `z/w` | `+inf` |
/// | `w`      | `f32`, clip-space `w` | `+inf` |
#[derive(Debug, Clone, PartialEq)]
pub struct Fragments {
    pub res: Resolution,
    pub tri_id: Vec<i32>,
    pub bary: Vec<[f32; 3]>,
    pub depth: Vec<f32>,
    pub w: Vec<f32>,
    /// What the operations after rasterization need per triangle (they receive no positions).
    pub triangles: TriangleData,
}

/// Per-triangle data for the operations that consume a G-buffer (which receive no positions):
/// a copy of the clip-space vertices and triangles that were rasterized, and the pieces of the
/// clipped triangles.
///
/// - Affine (screen-space linear) interpolation: for a triangle that was not clipped, the
///   screen-space weights follow from the perspective ones and the corners' `w`:
///   `lambda_i = b_i w_i / sum_j b_j w_j`. A near- or far-clipped triangle is interpolated as
///   OpenGL does: linearly in screen space over each piece of its clipped polygon, with the true
///   (perspective-correct) values at the polygon's new corners; `clipped` keeps those pieces,
///   sorted by parent.
/// - Screen-space derivatives: [`planes_of`](Self::planes_of) gives the planes of `q_i = b_i / w`,
///   whose constant slopes give `d b_i / dx = w (dq_i/dx - b_i sum_j dq_j/dx)`.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleData {
    pub pos: Vec<[f32; 4]>,
    pub tri: Vec<[u32; 3]>,
    pub viewport: Viewport,
    pub clipped: Vec<ClippedPiece>,
}

impl TriangleData {
    /// No triangles, for an image of this size.
    pub fn empty(res: Resolution) -> Self {
        TriangleData { pos: Vec::new(), tri: Vec::new(), viewport: Viewport::new(res), clipped: Vec::new() }
    }

    /// Replaces the contents with `mesh`'s, reusing the memory (the two big copies side by side,
    /// on the current rayon pool).
    pub fn refill(&mut self, mesh: &ClipMesh, res: Resolution, clipped: &[ClippedPiece]) {
        rayon::join(
            || {
                self.pos.clear();
                self.pos.extend_from_slice(mesh.positions());
            },
            || {
                self.tri.clear();
                self.tri.extend_from_slice(mesh.triangles());
            },
        );
        self.viewport = Viewport::new(res);
        self.clipped.clear();
        self.clipped.extend_from_slice(clipped);
    }

    /// The number of triangles that were rasterized.
    pub fn count(&self) -> usize {
        self.tri.len()
    }

    /// The clip-space corners of triangle `t`.
    pub fn corners(&self, t: u32) -> [[f32; 4]; 3] {
        self.tri[t as usize].map(|i| self.pos[i as usize])
    }

    /// The clip-space `w` of triangle `t`'s corners.
    pub fn vertex_w(&self, t: u32) -> [f32; 3] {
        self.corners(t).map(|c| c[3])
    }

    /// The weight planes of triangle `t` (`None` if it is edge-on), exactly as resolve used them.
    pub fn planes_of(&self, t: u32) -> Option<WeightPlanes> {
        WeightPlanes::new(&self.viewport, &self.corners(t))
    }

    /// The pieces affine interpolation follows on triangle `t`: its clipped pieces if the near or
    /// far plane cut it, none otherwise. The guard band's cuts (for fixed point) are no clip in
    /// OpenGL's sense, so affine stays linear over the whole triangle there.
    pub fn affine_pieces_of(&self, t: u32) -> &[ClippedPiece] {
        let cut = self.corners(t).iter().any(|&[_, _, z, w]| !(w > 0.0 && -w <= z && z <= w));
        if cut { self.pieces_of(t) } else { &[] }
    }

    /// The pieces of triangle `t` if it was clipped (empty otherwise).
    pub fn pieces_of(&self, t: u32) -> &[ClippedPiece] {
        let first = self.clipped.partition_point(|piece| piece.parent < t);
        let rest = &self.clipped[first..];
        &rest[..rest.partition_point(|piece| piece.parent == t)]
    }
}

/// The weight planes of recently met triangles ([`TriangleData::planes_of`]), kept by triangle
/// id in a small direct-mapped table: a triangle of a dense mesh has short runs in many
/// consecutive rows, which one worker mostly takes in turn, and rebuilding its planes for each
/// run costs about as much as sampling it.
pub(crate) struct PlaneCache {
    /// Per slot, 1 + the triangle whose planes it holds; 0 for an empty slot. Zeroed memory,
    /// which costs nothing until touched: each worker of each call makes a cache.
    keys: Vec<u32>,
    /// Per slot, the planes of its triangle; written before its key, so initialized wherever
    /// the key is not 0 (left uninitialized elsewhere, for the same reason).
    planes: Box<[std::mem::MaybeUninit<Option<WeightPlanes>>]>,
}

impl PlaneCache {
    /// Slots (about 400 KB, within a core's L2): a row of a dense mesh meets a few hundred
    /// triangles whose ids lie a ring or a meridian apart, so their slots (id modulo the count)
    /// collide often in a table much smaller than the mesh's visible part.
    const SLOTS: usize = 4096;

    pub(crate) fn new() -> Self {
        PlaneCache { keys: vec![0; Self::SLOTS], planes: Box::new_uninit_slice(Self::SLOTS) }
    }

    /// [`TriangleData::planes_of`]`(t)`, computed only if `t`'s slot holds another triangle.
    #[inline]
    pub(crate) fn planes_of(&mut self, triangles: &TriangleData, t: u32) -> Option<&WeightPlanes> {
        let slot = t as usize % Self::SLOTS;
        // Ids are `i32` (tri_id), so `t + 1` neither wraps nor is 0.
        let key = t + 1;
        if self.keys[slot] != key {
            self.planes[slot].write(triangles.planes_of(t));
            self.keys[slot] = key;
        }
        // SAFETY: the key is not 0, so the planes of this slot were written (above or before).
        unsafe { self.planes[slot].assume_init_ref() }.as_ref()
    }
}

/// Mutable G-buffer planes to render into (for reusing buffers across frames).
#[derive(Debug)]
pub struct GBufferMut<'a> {
    pub tri_id: &'a mut [i32],
    pub bary: &'a mut [[f32; 3]],
    pub depth: &'a mut [f32],
    pub w: &'a mut [f32],
}

impl<'a> GBufferMut<'a> {
    /// Runs `body(band, state, planes)` over the planes cut into bands of `rows` image rows of
    /// `width` pixels (the last band may be shorter), in parallel: each band is the disjoint
    /// slices of the planes one worker owns, so no locking is needed. `init` makes each
    /// worker's reusable state.
    pub fn for_each_band<S>(
        self,
        width: usize,
        rows: usize,
        init: impl Fn() -> S + Sync + Send,
        body: impl Fn(usize, &mut S, GBufferMut<'_>) + Sync + Send,
    ) {
        let band = rows * width;
        self.tri_id
            .par_chunks_mut(band)
            .zip(self.bary.par_chunks_mut(band))
            .zip(self.depth.par_chunks_mut(band))
            .zip(self.w.par_chunks_mut(band))
            .enumerate()
            .for_each_init(init, |state, (i, (((tri_id, bary), depth), w))| {
                body(i, state, GBufferMut { tri_id, bary, depth, w });
            });
    }

    /// Checks that every plane holds exactly `res.pixels()` elements.
    pub fn check(&self, res: Resolution) -> Result<()> {
        let n = res.pixels();
        let lens = [("tri_id", self.tri_id.len()), ("bary", self.bary.len()), ("depth", self.depth.len()), ("w", self.w.len())];
        for (arg, len) in lens {
            if len != n {
                return Err(Error::Shape {
                    arg,
                    expected: format!("{n} pixels ({} x {})", res.height(), res.width()),
                    got: format!("{len}"),
                });
            }
        }
        Ok(())
    }
}

/// One image row of the G-buffer (or a span of it), as slices of the output planes.
pub struct GBufferRow<'a> {
    pub tri_id: &'a mut [i32],
    pub bary: &'a mut [[f32; 3]],
    pub depth: &'a mut [f32],
    pub w: &'a mut [f32],
}

impl<'a> GBufferRow<'a> {
    /// The rows of `band`, a band of output planes `width` wide, top to bottom.
    pub fn rows_of(band: GBufferMut<'a>, width: usize) -> impl Iterator<Item = GBufferRow<'a>> {
        let GBufferMut { tri_id, bary, depth, w } = band;
        tri_id
            .chunks_mut(width)
            .zip(bary.chunks_mut(width))
            .zip(depth.chunks_mut(width))
            .zip(w.chunks_mut(width))
            .map(|(((tri_id, bary), depth), w)| GBufferRow { tri_id, bary, depth, w })
    }

    /// Columns `cols` of the row.
    pub fn span(&mut self, cols: std::ops::Range<usize>) -> GBufferRow<'_> {
        GBufferRow { tri_id: self.tri_id, bary: self.bary, depth: self.depth, w: self.w }.into_span(cols)
    }

    /// Columns `cols` of the row, keeping its borrow.
    pub fn into_span(self, cols: std::ops::Range<usize>) -> GBufferRow<'a> {
        GBufferRow {
            tri_id: &mut self.tri_id[cols.clone()],
            bary: &mut self.bary[cols.clone()],
            depth: &mut self.depth[cols.clone()],
            w: &mut self.w[cols],
        }
    }

    /// The four planes as bytes, in the order `tri_id`, `bary`, `depth`, `w`.
    pub fn into_bytes(self) -> [&'a mut [u8]; 4] {
        use bytemuck::cast_slice_mut;
        [cast_slice_mut(self.tri_id), cast_slice_mut(self.bary), cast_slice_mut(self.depth), cast_slice_mut(self.w)]
    }

    /// Columns `cols.0..=cols.1` of row `local_row` of `band`, a band of output planes `width`
    /// wide (the slices a worker owns).
    pub fn in_band(band: &'a mut GBufferMut<'_>, width: usize, local_row: usize, cols: (i64, i64)) -> Self {
        let span = local_row * width + cols.0 as usize..local_row * width + cols.1 as usize + 1;
        GBufferRow { tri_id: band.tri_id, bary: band.bary, depth: band.depth, w: band.w }.into_span(span)
    }
}

/// Read-only view of fragments, for `interpolate` (the planes may live in host-language arrays).
#[derive(Clone, Copy)]
pub struct FragmentsRef<'a> {
    pub res: Resolution,
    pub tri_id: &'a [i32],
    pub bary: &'a [[f32; 3]],
    pub triangles: &'a TriangleData,
}

impl FragmentsRef<'_> {
    /// `tri` as u32 corners, checked for what reads the G-buffer with per-vertex data `arg` of
    /// `vertices` rows: every index names a row (else `arg` is what is short: the same `tri` was
    /// rasterized), and `tri` holds the very indices that were rasterized, since the weights and
    /// derivative planes come from the stored copy and the attribute rows from `tri`.
    pub(crate) fn rasterized_triangles<I: VertexIndex>(&self, arg: &'static str, tri: &[[I; 3]], vertices: usize) -> Result<Vec<[u32; 3]>> {
        let tri = validate_indices(arg, "triangle", tri, vertices)?;
        let triangles = self.triangles.count();
        if tri.len() != triangles {
            return Err(Error::Shape {
                arg: "tri",
                expected: format!("the {triangles} triangles that were rasterized"),
                got: format!("{} triangles", tri.len()),
            });
        }
        if let Some(t) = tri.iter().zip(&self.triangles.tri).position(|(a, b)| a != b) {
            return Err(Error::argument(
                "tri",
                format!(
                    "triangle {t} is {:?}, but {:?} was rasterized: pass the triangles that were rasterized",
                    tri[t], self.triangles.tri[t]
                ),
            ));
        }
        Ok(tri)
    }

    /// Checks that every `tri_id` is -1 or names a triangle (else the error names the first bad
    /// pixel), in parallel on the current pool, since every frame's G-buffer is checked.
    pub(crate) fn check_tri_ids(&self) -> Result<()> {
        let count = self.triangles.count().min(i32::MAX as usize) as i32;
        crate::threads::position_first(self.tri_id, |_, &t| t < -1 || t >= count).map_or(Ok(()), |p| Err(self.bad_tri_id(p)))
    }

    /// The error for pixel `p`, whose `tri_id` names no triangle.
    pub(crate) fn bad_tri_id(&self, p: usize) -> Error {
        Error::IndexOutOfRange {
            arg: "frags.tri_id",
            what: "pixel",
            element: p,
            target: "triangle",
            index: self.tri_id[p] as i64,
            count: self.triangles.count(),
        }
    }
}

impl Fragments {
    /// Planes of this size to rasterize into, zero-filled: the allocator hands out zeroed pages
    /// lazily, so there is no extra pass over memory (rasterization writes every pixel). A plane
    /// that cannot be allocated is an `OutOfMemory` error naming it.
    pub fn zeroed(res: Resolution) -> Result<Self> {
        let n = res.pixels();
        Ok(Fragments {
            res,
            tri_id: alloc::zeroed("frags.tri_id", n)?,
            bary: alloc::zeroed("frags.bary", n)?,
            depth: alloc::zeroed("frags.depth", n)?,
            w: alloc::zeroed("frags.w", n)?,
            triangles: TriangleData::empty(res),
        })
    }

    /// The planes and the per-triangle data, to render into with `rasterize_into`.
    pub fn split_mut(&mut self) -> (GBufferMut<'_>, &mut TriangleData) {
        let gbuf = GBufferMut { tri_id: &mut self.tri_id, bary: &mut self.bary, depth: &mut self.depth, w: &mut self.w };
        (gbuf, &mut self.triangles)
    }

    pub fn view(&self) -> FragmentsRef<'_> {
        FragmentsRef { res: self.res, tri_id: &self.tri_id, bary: &self.bary, triangles: &self.triangles }
    }
}

/// The runs of equal ids in `ids[cols]`, left to right: `(id, columns)`. Pixels of one run share
/// their triangle's data, which the per-pixel passes over a row of ids (a G-buffer's, or a
/// tile's in resolve) look up once a run.
pub(crate) fn id_runs<T: Copy + PartialEq>(ids: &[T], cols: std::ops::Range<usize>) -> IdRuns<'_, T> {
    IdRuns { ids, start: cols.start, end: cols.end }
}

/// [`id_runs`]' iterator: a type of its own, so that its `next` inlines into the vector builds of
/// the loops that call it (a closure did not, and was compiled without AVX2).
pub(crate) struct IdRuns<'a, T> {
    ids: &'a [T],
    start: usize,
    end: usize,
}

impl<T: Copy + PartialEq> Iterator for IdRuns<'_, T> {
    type Item = (T, std::ops::Range<usize>);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        let (start, end) = (self.start, self.end);
        if start >= end {
            return None;
        }
        let t = self.ids[start];
        self.start = start + run_length(&self.ids[start..end], t);
        Some((t, start..self.start))
    }
}

/// How many ids at the start of `ids` equal `t`: eight at a time, each eight compared at once
/// into a bit mask of the ids that differ (one vector compare), whose lowest set bit ends the
/// run. Runs are long on large triangles, where a one-by-one scan costs a texturing pass a
/// noticeable share of its time; and the run's end is found in one branch, where short runs
/// (resolve's tile rows on dense meshes) would pay a misprediction for every extra loop that
/// ends on it.
#[inline(always)]
fn run_length<T: Copy + PartialEq>(ids: &[T], t: T) -> usize {
    let mut chunks = ids.chunks_exact(8);
    let mut n = 0;
    for chunk in &mut chunks {
        let differ = chunk.iter().enumerate().fold(0u32, |mask, (k, &v)| mask | ((v != t) as u32) << k);
        if differ != 0 {
            return n + differ.trailing_zeros() as usize;
        }
        n += 8;
    }
    let rest = chunks.remainder();
    n + rest.iter().position(|&v| v != t).unwrap_or(rest.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cache gives each triangle's own planes, whatever the order of asking: ids that share
    /// a slot (a multiple of the slot count apart) in turn, repeats, and edge-on triangles (no
    /// planes), against `planes_of` without it.
    #[test]
    fn plane_cache_gives_each_triangles_planes() {
        let n = 3 * PlaneCache::SLOTS + 5;
        let pos: Vec<[f32; 4]> =
            (0..n + 2).map(|i| [(i % 7) as f32 * 0.1 - 0.3, (i % 5) as f32 * 0.2 - 0.4, 0.5, 1.0 + (i % 3) as f32]).collect();
        // Triangle t uses corners t, t + 1, t + 2; every 11th is edge-on (a repeated corner).
        let tri: Vec<[u32; 3]> = (0..n as u32).map(|t| if t % 11 == 0 { [t, t, t + 1] } else { [t, t + 1, t + 2] }).collect();
        let data = TriangleData { pos, tri, viewport: Viewport::new(Resolution::new(40, 60).unwrap()), clipped: Vec::new() };
        let mut cache = PlaneCache::new();
        let (mut state, mut edge_on) = (1u32, 0);
        for k in 0..20_000u32 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let t = match k % 3 {
                0 => (state >> 8) % n as u32,
                1 => (k / 3) % 4 * PlaneCache::SLOTS as u32 % n as u32,
                _ => (k / 3) % n as u32,
            };
            let expected = data.planes_of(t);
            edge_on += usize::from(expected.is_none());
            assert_eq!(cache.planes_of(&data, t), expected.as_ref(), "triangle {t}, request {k}");
        }
        assert!(edge_on > 100, "only {edge_on} edge-on requests");
    }

    /// Runs of every length around the eight-at-a-time step, against a one-by-one grouping.
    #[test]
    fn id_runs_match_a_one_by_one_grouping() {
        let mut state = 7u32;
        let mut ids = Vec::new();
        while ids.len() < 5000 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let (len, id) = ((state >> 8) % 27, (state >> 20) % 3);
            ids.extend(std::iter::repeat_n(id as i32 - 1, len as usize));
        }
        for cols in [0..ids.len(), 3..ids.len() - 5, 100..109, 8..8] {
            let mut expected: Vec<(i32, std::ops::Range<usize>)> = Vec::new();
            for col in cols.clone() {
                match expected.last_mut() {
                    Some((id, run)) if *id == ids[col] => run.end = col + 1,
                    _ => expected.push((ids[col], col..col + 1)),
                }
            }
            assert_eq!(id_runs(&ids, cols.clone()).collect::<Vec<_>>(), expected, "{cols:?}");
        }
    }
}
