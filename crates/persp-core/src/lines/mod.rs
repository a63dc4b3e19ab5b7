//! # Lines and points: the paper's other primitives, as exact as triangles
//!
//! Segments (`pos` N x 4 clip space, `seg` S x 2 indices) and points go through the same stages
//! as triangles, each in its own file here, and then through the core's binning, tile raster
//! (the same depth test and tie rule) and resolve:
//!
//! 1. [`clip`]: near and far planes (and the guard band) in homogeneous space; a clipped segment
//!    keeps its parent's parameter `t` at its new ends.
//! 2. [`setup`]: the planes of `(1 - t) / w` and `t / w` along the parent (paper eq. 12 and 16,
//!    f64), the depth plane, and the coverage: [`diamond`] (width 1: the diamond-exit rule),
//!    [`wide`] (rectangles with butt caps), [`points`] (squares).
//! 3. [`resolve`](mod@resolve): their kind for the one driver (`pipeline`), which bins, rasters
//!    and depth-tests them as it does triangles, into fresh planes or over an existing G-buffer,
//!    and their per-pixel weight rule.
//!
//! Every covered pixel gets the same [`Fragments`] planes as a triangle pixel: `tri_id` is the
//! segment (or point) id, `bary` is `(1 - t, t, 0)` for segments and `(1, 0, 0)` for points,
//! `depth` is `z/w` and `w` is clip-space `w`. So [`interpolate`](fn@crate::interpolate) works on a
//! segment buffer with `seg` padded to three columns, `[i, j, j]`; on a point buffer with
//! `[i, i, i]`.
//!
//! Triangles and lines in one buffer: rasterize the triangles, then draw the lines *over* them
//! ([`rasterize_lines_over`], [`draw_wireframe`]); the lines' ids follow the triangles' (a segment
//! `s` gets id `T + s`), so `tri_id >= T` tells line pixels apart and interpolation takes the
//! triangles and the padded segments stacked.
//!
//! ```
//! use persp_core::*;
//! use persp_core::lines::*;
//! // A segment across an 8 x 8 image, from near (w = 1) to far (w = 4).
//! let pos = [[-1.0, 0.1, 0.0, 1.0], [4.0, 0.4, 3.0, 4.0]];
//! let segs = ClipSegments::new(&pos, &[[0u32, 1]])?;
//! let frags = rasterize_lines(&segs, Resolution::new(8, 8)?, &LineOptions::default())?;
//! let covered: Vec<usize> = (0..64).filter(|&p| frags.tri_id[p] == 0).collect();
//! assert_eq!(covered.len(), 8); // one pixel per column: an x-major segment, diamond rule
//! // t grows along the segment, faster in the (far) right half: perspective-correct.
//! let t: Vec<f32> = covered.iter().map(|&p| frags.bary[p][1]).collect();
//! assert!(t.windows(2).all(|p| p[0] < p[1]));
//! assert!(t[7] - t[6] > 2.0 * (t[1] - t[0]));
//! # Ok::<(), persp_core::Error>(())
//! ```

pub mod clip;
pub mod diamond;
pub mod points;
pub mod resolve;
pub mod setup;
pub mod wide;
pub mod wireframe;

pub use clip::{clip_segment, point_visible};
pub use wireframe::{draw_wireframe, mesh_edges};

use crate::clip::ClipPlanes;
use crate::error::{Error, Result};
use crate::fragments::{Fragments, GBufferMut, TriangleData};
use crate::input::{Resolution, VertexIndex, validate_indices, validate_positions};
use crate::limits::MAX_PRIMITIVES;
use crate::pipeline::{self, Over, Target};
use crate::setup::{ClippedPiece, SetupBatch};
use crate::viewport::Viewport;

use resolve::Lines;
use setup::PrimContext;

/// The widest line and the largest point, in pixels: keeps every corner within the fixed-point
/// bit budget (`fixed`) next to the guard band.
pub const MAX_SIZE_PIXELS: f64 = 1024.0;

/// Clip-space segments, validated.
///
/// # Guarantees
/// - every position is finite;
/// - every index of `seg` is `< pos.len()`;
/// - at most `MAX_PRIMITIVES` segments.
///
/// ```
/// use persp_core::lines::ClipSegments;
/// let pos = [[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0]];
/// assert_eq!(ClipSegments::new(&pos, &[[0i64, 1]]).unwrap().segments().len(), 1);
/// let err = ClipSegments::new(&pos, &[[0i64, 2]]).unwrap_err();
/// assert!(err.to_string().contains("segment 0 refers to vertex 2"));
/// ```
#[derive(Debug, Clone)]
pub struct ClipSegments<'a> {
    pos: &'a [[f32; 4]],
    seg: Vec<[u32; 2]>,
}

impl<'a> ClipSegments<'a> {
    pub fn new<I: VertexIndex>(pos: &'a [[f32; 4]], seg: &[[I; 2]]) -> Result<Self> {
        validate_positions("pos", pos)?;
        let seg = validate_indices("seg", "segment", seg, pos.len())?;
        Ok(ClipSegments { pos, seg })
    }

    pub fn positions(&self) -> &'a [[f32; 4]] {
        self.pos
    }

    pub fn segments(&self) -> &[[u32; 2]] {
        &self.seg
    }

    fn ends(&self, s: usize) -> [[f32; 4]; 2] {
        self.seg[s].map(|i| self.pos[i as usize])
    }
}

/// Options of the segment functions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOptions {
    /// In pixels, in `(0, MAX_SIZE_PIXELS]`. Exactly 1: the diamond-exit rule; otherwise a
    /// screen-space rectangle with butt caps ([`wide`]).
    pub width: f64,
    /// When drawing over a G-buffer: the segments win where their `z/w` is below the existing
    /// depth plus this (NDC units), so that an edge lying on a surface stays visible.
    pub depth_bias: f64,
    /// Worker threads; `None`: `PERSP_NUM_THREADS`, else all cores. Same bytes for every count.
    pub threads: Option<usize>,
    /// Use the AVX2 build of the hot loops where the CPU has it (identical bytes).
    pub simd: bool,
}

impl Default for LineOptions {
    fn default() -> Self {
        LineOptions { width: 1.0, depth_bias: 0.0, threads: None, simd: true }
    }
}

/// Options of the point functions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointOptions {
    /// The side of each point's square, in pixels, in `(0, MAX_SIZE_PIXELS]`.
    pub size: f64,
    /// As [`LineOptions::depth_bias`].
    pub depth_bias: f64,
    pub threads: Option<usize>,
    pub simd: bool,
}

impl Default for PointOptions {
    fn default() -> Self {
        PointOptions { size: 1.0, depth_bias: 0.0, threads: None, simd: true }
    }
}

fn check_size(arg: &'static str, v: f64) -> Result<()> {
    if v > 0.0 && v <= MAX_SIZE_PIXELS {
        Ok(())
    } else {
        Err(Error::argument(arg, format!("expected a size in pixels in (0, {MAX_SIZE_PIXELS}], got {v}")))
    }
}

fn check_bias(v: f64) -> Result<()> {
    if v.is_finite() { Ok(()) } else { Err(Error::argument("depth_bias", format!("expected a finite number, got {v}"))) }
}

/// Rasterizes segments into a new G-buffer (module doc for what each pixel holds).
///
/// ```
/// use persp_core::{Resolution, lines::*};
/// // A closed square outline through pixel centers: 4 segments of 4 pixels, each pixel once.
/// let c = |col: f32, row: f32| [(2.0 * col + 1.0) / 8.0 - 1.0, 1.0 - (2.0 * row + 1.0) / 8.0, 0.0, 1.0];
/// let pos = [c(2.0, 2.0), c(6.0, 2.0), c(6.0, 6.0), c(2.0, 6.0)];
/// let segs = ClipSegments::new(&pos, &[[0u32, 1], [1, 2], [2, 3], [3, 0]]).unwrap();
/// let frags = rasterize_lines(&segs, Resolution::new(8, 8).unwrap(), &LineOptions::default()).unwrap();
/// assert_eq!(frags.tri_id.iter().filter(|&&t| t >= 0).count(), 16);
/// assert_eq!(frags.tri_id[2 * 8 + 2], 0); // the first corner belongs to the segment leaving it
/// ```
pub fn rasterize_lines(segs: &ClipSegments, res: Resolution, opts: &LineOptions) -> Result<Fragments> {
    let mut frags = Fragments::zeroed(res)?;
    let (out, prims) = frags.split_mut();
    rasterize_lines_into(segs, res, opts, out, prims)?;
    Ok(frags)
}

/// [`rasterize_lines`] into existing planes (every pixel is written, whatever they held) and
/// per-primitive data (replaced), so that a caller can recycle a G-buffer's memory.
pub fn rasterize_lines_into(
    segs: &ClipSegments,
    res: Resolution,
    opts: &LineOptions,
    out: GBufferMut,
    prims: &mut TriangleData,
) -> Result<()> {
    *prims = draw_segments(segs, res, opts, out, Target::Clear, 0)?.into_data(segs.pos, res);
    Ok(())
}

/// Draws segments over an existing G-buffer `out` (a triangle raster, say) whose per-primitive
/// data is `prims`: where a segment's `z/w` is below the pixel's depth plus
/// `opts.depth_bias` it takes the pixel; the other pixels keep every plane. Segment `s` gets id
/// `prims.count() + s` (the count before the call), and its data is appended to `prims`.
///
/// ```
/// use persp_core::{ClipMesh, RasterOptions, Resolution, rasterize, lines::*};
/// let res = Resolution::new(8, 8)?;
/// // A triangle over the whole image at depth 0.5, and a segment lying on it along row 4, from
/// // the center of pixel (4, 0) to that of (4, 8), just outside.
/// let pos = [[-1.0, -1.0, 0.5, 1.0], [3.0, -1.0, 0.5, 1.0], [-1.0, 3.0, 0.5, 1.0], [-0.875, -0.125, 0.5, 1.0], [1.125, -0.125, 0.5, 1.0]];
/// let mut frags = rasterize(&ClipMesh::new(&pos, &[[0u32, 1, 2]])?, res, &RasterOptions::default())?;
/// let segs = ClipSegments::new(&pos, &[[3u32, 4]])?;
/// let opts = LineOptions { depth_bias: 1e-6, ..Default::default() };
/// let (gbuf, prims) = frags.split_mut();
/// rasterize_lines_over(&segs, res, &opts, gbuf, prims)?;
/// assert!((0..8).all(|col| frags.tri_id[4 * 8 + col] == 1)); // segment 0 has id 1 (+ 1 triangle)
/// assert_eq!(frags.tri_id.iter().filter(|&&t| t == 0).count(), 64 - 8);
/// assert_eq!(frags.triangles.count(), 2);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn rasterize_lines_over(
    segs: &ClipSegments,
    res: Resolution,
    opts: &LineOptions,
    out: GBufferMut,
    prims: &mut TriangleData,
) -> Result<()> {
    let over = Over { bias: opts.depth_bias, per_id: &[] };
    draw_segments(segs, res, opts, out, Target::Over(over), prims.count())?.append_to(prims, segs.pos);
    Ok(())
}

/// Rasterizes points (every vertex of `pos`, id = vertex index) as squares into a new G-buffer.
///
/// ```
/// use persp_core::{Resolution, lines::*};
/// // Centered on pixel corners (8, 8) and (9, 9), in pixel coordinates.
/// let pos = [[0.0, 0.0, 0.2, 1.0], [0.125, -0.125, 0.1, 1.0]];
/// let opts = PointOptions { size: 3.0, ..Default::default() };
/// let frags = rasterize_points(&pos, Resolution::new(16, 16).unwrap(), &opts).unwrap();
/// // Two overlapping 3 x 3 squares; point 1 is nearer and wins where they overlap.
/// assert_eq!(frags.tri_id.iter().filter(|&&t| t == 1).count(), 9);
/// assert_eq!(frags.tri_id.iter().filter(|&&t| t == 0).count(), 9 - 4);
/// assert!(frags.bary.iter().zip(&frags.tri_id).all(|(b, &t)| t < 0 || *b == [1.0, 0.0, 0.0]));
/// ```
pub fn rasterize_points(pos: &[[f32; 4]], res: Resolution, opts: &PointOptions) -> Result<Fragments> {
    let mut frags = Fragments::zeroed(res)?;
    let (out, prims) = frags.split_mut();
    rasterize_points_into(pos, res, opts, out, prims)?;
    Ok(frags)
}

/// [`rasterize_points`] into existing planes and per-primitive data, as [`rasterize_lines_into`].
pub fn rasterize_points_into(
    pos: &[[f32; 4]],
    res: Resolution,
    opts: &PointOptions,
    out: GBufferMut,
    prims: &mut TriangleData,
) -> Result<()> {
    *prims = draw_points(pos, res, opts, out, Target::Clear, 0)?.into_data(pos, res);
    Ok(())
}

/// Draws points over an existing G-buffer, as [`rasterize_lines_over`] draws segments: point `i`
/// gets id `prims.count() + i`.
pub fn rasterize_points_over(
    pos: &[[f32; 4]],
    res: Resolution,
    opts: &PointOptions,
    out: GBufferMut,
    prims: &mut TriangleData,
) -> Result<()> {
    let over = Over { bias: opts.depth_bias, per_id: &[] };
    draw_points(pos, res, opts, out, Target::Over(over), prims.count())?.append_to(prims, pos);
    Ok(())
}

/// What drawing produced besides the pixels: each primitive as a triangle (segment `[i, j]` as
/// `[i, j, j]`, point `i` as `[i, i, i]`, so that interpolation finds the corners' `w` for affine
/// mode), and the clipped pieces. Segments are edge-on triangles, so `TriangleData::planes_of`
/// gives none and derivatives do not apply to them.
struct Drawn {
    tri: Vec<[u32; 3]>,
    clipped: Vec<ClippedPiece>,
}

impl Drawn {
    /// The per-primitive data of a buffer of these primitives only.
    fn into_data(self, pos: &[[f32; 4]], res: Resolution) -> TriangleData {
        TriangleData { pos: pos.to_vec(), tri: self.tri, viewport: Viewport::new(res), clipped: self.clipped }
    }

    /// Appends to the data of the primitives drawn before (whose ids come first); `pos` are the
    /// vertices `tri` refers to. When `pos` extends `prims.pos` (the same vertices and more), only
    /// the new ones are appended and the indices kept, so the stored triangles are the indices
    /// the caller interpolates with (`interpolate` checks that they are); else all are appended.
    fn append_to(self, prims: &mut TriangleData, pos: &[[f32; 4]]) {
        let offset = if pos.starts_with(&prims.pos) {
            prims.pos.extend_from_slice(&pos[prims.pos.len()..]);
            0
        } else {
            let offset = prims.pos.len() as u32;
            prims.pos.extend_from_slice(pos);
            offset
        };
        prims.tri.extend(self.tri.iter().map(|t| t.map(|i| i + offset)));
        prims.clipped.extend(self.clipped);
    }
}

/// The first id of `count` new primitives drawn after `existing` ones, checked against the limit.
fn id_offset(existing: usize, count: usize) -> Result<u32> {
    if existing + count > MAX_PRIMITIVES {
        return Err(Error::Limit {
            arg: "out",
            msg: format!("{existing} primitives in the buffer and {count} new ones: more than the limit of {MAX_PRIMITIVES}"),
        });
    }
    Ok(existing as u32)
}

fn draw_segments(
    segs: &ClipSegments,
    res: Resolution,
    opts: &LineOptions,
    out: GBufferMut,
    target: Target,
    existing: usize,
) -> Result<Drawn> {
    check_size("width", opts.width)?;
    check_bias(opts.depth_bias)?;
    out.check(res)?;
    let n = segs.seg.len();
    let ctx = PrimContext::new(res, id_offset(existing, n)?);
    let planes = ClipPlanes::new(&ctx.setup.viewport);
    let setup_one = |s: usize, chunk: &mut setup::PrimChunk<'_>| {
        let [a, b] = segs.ends(s);
        if let Some(piece) = clip_segment(&planes, &a, &b) {
            ctx.segment(s as u32, &piece, opts.width, chunk);
        }
    };
    let mut clipped = Vec::new();
    pipeline::draw(&Lines { count: n, target, setup_one }, res, opts.threads, opts.simd, out, |chunks| clipped = clipped_pieces(chunks))?;
    Ok(Drawn { tri: segs.seg.iter().map(|&[i, j]| [i, j, j]).collect(), clipped })
}

fn draw_points(pos: &[[f32; 4]], res: Resolution, opts: &PointOptions, out: GBufferMut, target: Target, existing: usize) -> Result<Drawn> {
    validate_positions("pos", pos)?;
    check_size("size", opts.size)?;
    check_bias(opts.depth_bias)?;
    out.check(res)?;
    let ctx = PrimContext::new(res, id_offset(existing, pos.len())?);
    let planes = ClipPlanes::new(&ctx.setup.viewport);
    let setup_one = |i: usize, chunk: &mut setup::PrimChunk<'_>| {
        if point_visible(&planes, &pos[i]) {
            ctx.point(i as u32, &pos[i], opts.size, chunk);
        }
    };
    let mut clipped = Vec::new();
    pipeline::draw(&Lines { count: pos.len(), target, setup_one }, res, opts.threads, opts.simd, out, |chunks| {
        clipped = clipped_pieces(chunks)
    })?;
    Ok(Drawn { tri: (0..pos.len() as u32).map(|i| [i; 3]).collect(), clipped })
}

/// The clipped pieces of all chunks, in primitive order.
fn clipped_pieces(chunks: &[SetupBatch]) -> Vec<ClippedPiece> {
    chunks.iter().flat_map(|c| c.clipped.iter().copied()).collect()
}
