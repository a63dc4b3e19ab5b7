//! The per-pixel output of rasterization: a plain buffer that independent operations consume
//! (`interpolate`, and texturing and shading after it), as nvdiffrast splits its ops.

use crate::error::{Error, Result};
use crate::input::Resolution;
use crate::setup::{ClippedPiece, WeightPlanes};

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

/// Per-triangle data for the operations that consume a G-buffer.
///
/// - Affine (screen-space linear) interpolation: for a triangle that was not clipped, the
///   screen-space weights follow from the perspective ones and the corners' `w`:
///   `lambda_i = b_i w_i / sum_j b_j w_j`. A near- or far-clipped triangle is interpolated as
///   OpenGL does: linearly in screen space over each piece of its clipped polygon, with the true
///   (perspective-correct) values at the polygon's new corners; `clipped` keeps those pieces.
/// - Screen-space derivatives: the planes of `q_i = b_i / w` of every triangle that covers a pixel
///   (`planes`), whose constant slopes give `d b_i / dx = w (dq_i/dx - b_i sum_j dq_j/dx)`.
///
/// `planes` and `clipped` are sorted by parent triangle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleData {
    pub vertex_w: Vec<[f32; 3]>,
    pub planes: Vec<WeightPlanes>,
    pub clipped: Vec<ClippedPiece>,
}

impl TriangleData {
    /// The number of triangles that were rasterized.
    pub fn count(&self) -> usize {
        self.vertex_w.len()
    }

    /// The weight planes of triangle `t`, if it survived clipping and culling.
    pub fn planes_of(&self, t: u32) -> Option<&WeightPlanes> {
        self.planes.binary_search_by_key(&t, |p| p.parent).ok().map(|i| &self.planes[i])
    }

    /// The pieces of triangle `t` if it was clipped (empty otherwise).
    pub fn pieces_of(&self, t: u32) -> &[ClippedPiece] {
        let first = self.clipped.partition_point(|piece| piece.parent < t);
        let rest = &self.clipped[first..];
        &rest[..rest.partition_point(|piece| piece.parent == t)]
    }
}

/// Mutable G-buffer planes to render into (for reusing buffers across frames).
pub struct GBufferMut<'a> {
    pub tri_id: &'a mut [i32],
    pub bary: &'a mut [[f32; 3]],
    pub depth: &'a mut [f32],
    pub w: &'a mut [f32],
}

impl GBufferMut<'_> {
    /// Checks that every plane holds exactly `res.pixels()` elements.
    pub fn check(&self, res: Resolution) -> Result<()> {
        let n = res.pixels();
        let lens = [
            ("tri_id", self.tri_id.len()),
            ("bary", self.bary.len()),
            ("depth", self.depth.len()),
            ("w", self.w.len()),
        ];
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

/// Read-only view of fragments, for `interpolate` (the planes may live in host-language arrays).
#[derive(Clone, Copy)]
pub struct FragmentsRef<'a> {
    pub res: Resolution,
    pub tri_id: &'a [i32],
    pub bary: &'a [[f32; 3]],
    pub triangles: &'a TriangleData,
}

impl Fragments {
    /// Planes of this size to rasterize into, zero-filled: the allocator hands out zeroed pages
    /// lazily, so there is no extra pass over memory (rasterization writes every pixel).
    pub fn zeroed(res: Resolution) -> Self {
        let n = res.pixels();
        Fragments {
            res,
            tri_id: vec![0; n],
            bary: vec![[0.0; 3]; n],
            depth: vec![0.0; n],
            w: vec![0.0; n],
            triangles: TriangleData::default(),
        }
    }

    pub fn gbuffer_mut(&mut self) -> GBufferMut<'_> {
        GBufferMut { tri_id: &mut self.tri_id, bary: &mut self.bary, depth: &mut self.depth, w: &mut self.w }
    }

    pub fn view(&self) -> FragmentsRef<'_> {
        FragmentsRef { res: self.res, tri_id: &self.tri_id, bary: &self.bary, triangles: &self.triangles }
    }
}
