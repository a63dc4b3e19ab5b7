//! **Setup** of segments and points: the same [`CoverageTri`] pieces that triangles produce, so
//! that the core's binning and tile rasterizer (depth test and tie rule included) run unchanged on
//! them, and per primitive the [`LinePlanes`] that `lines::resolve` resolves pixels with.
//!
//! ## A segment's planes
//! For a visible piece from `a` to `b` (continuous pixel coordinates, unsnapped), the screen
//! parameter of a pixel center `c` is its orthogonal projection onto the piece,
//! `s = (c - a) . (b - a) / |b - a|^2` (OpenGL's `t` for line fragments): linear in `(col, row)`.
//! The paper's eq. 12 and 16 make `(1 - s) / w_a` and `s / w_b` linear too, summing to `1 / w`.
//! Weighting them by the ends' parent weights `(1 - t, t)` gives the planes of `q_0 = (1 - t) / w`
//! and `q_1 = t / w` for the *parent* segment (`q_2 = 0`), from which resolve gets the weights
//! `(1 - t, t, 0)` and `w`, and `z / w = z_a (1 - s) / w_a + z_b s / w_b` is the depth plane. All in f64.
//!
//! Past the ends of the piece (`s < 0` or `s > 1`, at the end pixels of width-1 segments) those
//! planes extrapolate, and `1 / w` can even turn negative when `w` varies a lot along the
//! piece. [`LinePlanes`] keeps what `lines::resolve` needs to give such pixels the values of the
//! nearest end instead: the nearest point *of the segment*.
//!
//! ## A point's planes
//! Constant: `q = (1 / w, 0, 0)` and `z / w`, so the weights are `(1, 0, 0)`.

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::clip::ClipVertex;
use crate::edge::Edge;
use crate::fixed::snap;
use crate::input::{CullMode, Resolution};
use crate::setup::{ClippedPiece, CoverageTri, Plane, SetupBatch, SetupContext};
use crate::viewport::Viewport;

use super::clip::SegmentPiece;
use super::diamond::diamond_line;
use super::{points, wide};

/// An edge function that holds everywhere, for the third edge of a diamond-rule strip.
const ALWAYS: Edge = Edge { a: 0, b: 0, c: 0 };

/// The values a fragment takes at one end of a segment piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct End {
    pub bary: [f32; 3],
    pub depth: f32,
    pub w: f32,
}

/// What resolve needs of one segment or point that covers pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinePlanes {
    /// `q_0 = (1 - t) / w` and `q_1 = t / w` of the parent (`q_2 = 0`); a point has `(1 / w, 0)`.
    pub q: [Plane; 2],
    /// The screen parameter along the piece (module doc); zero for points.
    pub s: Plane,
    /// The values where `s < 0` and where `s > 1`.
    pub ends: [End; 2],
    /// The output id.
    pub parent: u32,
}

/// Where setup puts one chunk of [`CHUNK`] segments or points, in their order: coverage pieces
/// and clipped pieces in `setup`, and the planes of the primitives that cover pixels. A piece's
/// `parent` is the id of its planes: `base + index in planes`.
pub struct PrimChunk<'a> {
    pub base: u32,
    pub setup: &'a mut SetupBatch,
    pub planes: &'a mut Vec<LinePlanes>,
}

/// Primitives per chunk: a setup batch of the driver, at most two pieces each, so a chunk holds
/// no more pieces than a batch may.
pub const CHUNK: usize = BATCH_PRIMITIVES;

impl PrimChunk<'_> {
    /// The id the next primitive's planes get.
    fn next_id(&self) -> u32 {
        self.base + self.planes.len() as u32
    }
}

/// The planes with this id (`PrimChunk`).
pub fn planes_of(chunks: &[Vec<LinePlanes>], id: u32) -> &LinePlanes {
    &chunks[id as usize / CHUNK][id as usize % CHUNK]
}

/// The per-call constants of setup for segments and points.
#[derive(Debug, Clone, Copy)]
pub struct PrimContext {
    pub setup: SetupContext,
    /// Added to every primitive index to make its output id (non-zero when drawing over an
    /// existing G-buffer whose ids come first).
    pub id_offset: u32,
}

impl PrimContext {
    pub fn new(res: Resolution, id_offset: u32) -> Self {
        let setup = SetupContext { viewport: Viewport::new(res), res, cull: CullMode::None };
        PrimContext { setup, id_offset }
    }

    /// Sets up the visible `piece` of segment `seg`, `width` pixels wide (1: the diamond rule).
    pub fn segment(&self, seg: u32, piece: &SegmentPiece, width: f64, out: &mut PrimChunk<'_>) {
        let [a, b] = &piece.ends;
        let px = |v: &ClipVertex| self.setup.viewport.to_pixel(v.pos[0], v.pos[1], v.pos[3]);
        let (pa, pb) = (px(a), px(b));
        let d = [pb[0] - pa[0], pb[1] - pa[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if !(len2 > 0.0 && len2.is_finite()) {
            return;
        }
        // s at pixel (col, row), whose center is (col + 0.5, row + 0.5).
        let s = Plane { a: d[0] / len2, b: d[1] / len2, k: ((0.5 - pa[0]) * d[0] + (0.5 - pa[1]) * d[1]) / len2 };
        let (wa, wb) = (a.pos[3], b.pos[3]);
        let piece_q =
            [Plane { a: -s.a / wa, b: -s.b / wa, k: (1.0 - s.k) / wa }, Plane { a: s.a / wb, b: s.b / wb, k: s.k / wb }, Plane::default()];
        let q = [0, 1].map(|i| Plane::scaled_sum(&piece_q, [a.bary[i], b.bary[i], 0.0]));
        let depth = Plane::scaled_sum(&piece_q, [a.pos[2], b.pos[2], 0.0]);
        let id = out.next_id();
        let covered = if width == 1.0 {
            self.push_diamond(pa, pb, depth, id, out.setup)
        } else {
            wide::push_quad(&self.setup, pa, pb, width, depth, id, out.setup)
        };
        let parent = self.id_offset + seg;
        if covered && piece.clipped {
            // A third corner at right angles, as far from `a` as `b` is: the piece's screen-space
            // barycentrics are then (1 - s - l, s, l), and its corners' weights make the affine
            // (screen-linear) parameter `s` along the piece whatever `l` is.
            let pixel = [pa, pb, [pa[0] - d[1], pa[1] + d[0]]];
            out.setup.clipped.push(ClippedPiece { parent, pixel, bary: [a.bary, b.bary, a.bary] });
        }
        if covered {
            let end = |v: &ClipVertex| End { bary: v.bary.map(|b| b as f32), depth: (v.pos[2] / v.pos[3]) as f32, w: v.pos[3] as f32 };
            out.planes.push(LinePlanes { q, s, ends: [end(a), end(b)], parent });
        }
    }

    /// Sets up point `point`, visible (`clip::point_visible`), as a square `size` pixels wide.
    pub fn point(&self, point: u32, p: &[f32; 4], size: f64, out: &mut PrimChunk<'_>) {
        let [x, y, z, w] = p.map(f64::from);
        let center = self.setup.viewport.to_pixel(x, y, w);
        let depth = Plane { a: 0.0, b: 0.0, k: z / w };
        if points::push_square(&self.setup, center, size, depth, out.next_id(), out.setup) {
            let end = End { bary: [1.0, 0.0, 0.0], depth: depth.k as f32, w: w as f32 };
            let q = [Plane { a: 0.0, b: 0.0, k: 1.0 / w }, Plane::default()];
            // s == 0 everywhere: a point never takes an end's values.
            let parent = self.id_offset + point;
            out.planes.push(LinePlanes { q, s: Plane::default(), ends: [end, end], parent });
        }
    }

    /// The diamond-rule strip of a width-1 piece, clamped to the image.
    fn push_diamond(&self, pa: [f64; 2], pb: [f64; 2], depth: Plane, id: u32, out: &mut SetupBatch) -> bool {
        let Some(line) = diamond_line(pa.map(snap), pb.map(snap)) else { return false };
        let [r0, r1, c0, c1] = line.bbox;
        let (h, w) = (self.setup.res.height() as i64, self.setup.res.width() as i64);
        let bbox = [r0.max(0), r1.min(h - 1), c0.max(0), c1.min(w - 1)];
        if bbox[0] > bbox[1] || bbox[2] > bbox[3] {
            return false;
        }
        let [e0, e1] = line.edges;
        out.coverage.push(CoverageTri { edges: [e0, e1, ALWAYS], bbox: bbox.map(|v| v as i32), depth, parent: id });
        true
    }
}

/// Snaps one triangle of a quad with the core's triangle setup (orientation, top-left rule,
/// bounding box) and pushes it with planes `id`; returns whether it can cover a pixel center.
pub fn push_triangle(ctx: &SetupContext, pixel: [[f64; 2]; 3], depth: Plane, id: u32, out: &mut SetupBatch) -> bool {
    let Some(piece) = ctx.snap(pixel) else { return false };
    out.coverage.push(piece.with(depth, id));
    true
}
