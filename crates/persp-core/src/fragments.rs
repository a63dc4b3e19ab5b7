//! The per-pixel output of rasterization: a plain buffer that independent operations consume
//! (`interpolate`, and texturing and shading after it), as nvdiffrast splits its ops.

use crate::error::{Error, Result};
use crate::input::Resolution;
use crate::setup::ClippedPiece;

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
    /// What affine interpolation needs besides the planes (it receives no positions).
    pub affine: AffineSupport,
}

/// Per-triangle data for affine (screen-space linear) interpolation.
///
/// For a triangle that was not clipped, the screen-space weights follow from the perspective ones
/// and the corners' `w`: `lambda_i = b_i w_i / sum_j b_j w_j`. A near- or far-clipped triangle is
/// interpolated as OpenGL does: linearly in screen space over each piece of its clipped polygon,
/// with the true (perspective-correct) values at the polygon's new corners; `clipped` keeps those
/// pieces, sorted by parent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AffineSupport {
    pub vertex_w: Vec<[f32; 3]>,
    pub clipped: Vec<ClippedPiece>,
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
    pub affine: &'a AffineSupport,
}

impl Fragments {
    /// An empty G-buffer of this size.
    pub fn new(res: Resolution) -> Self {
        let n = res.pixels();
        Fragments {
            res,
            tri_id: vec![-1; n],
            bary: vec![[0.0; 3]; n],
            depth: vec![f32::INFINITY; n],
            w: vec![f32::INFINITY; n],
            affine: AffineSupport::default(),
        }
    }

    pub fn gbuffer_mut(&mut self) -> GBufferMut<'_> {
        GBufferMut { tri_id: &mut self.tri_id, bary: &mut self.bary, depth: &mut self.depth, w: &mut self.w }
    }

    pub fn view(&self) -> FragmentsRef<'_> {
        FragmentsRef { res: self.res, tri_id: &self.tri_id, bary: &self.bary, affine: &self.affine }
    }
}
