//! # Backward passes: exact, deterministic gradients of `rasterize` and `interpolate`
//!
//! Reverse-mode derivatives of the forward operations, in persp's own terms (the planes of
//! `b_i / w` that setup builds; `docs/gradients.md` derives every formula):
//!
//! - [`rasterize_backward`](fn@rasterize::rasterize_backward): upstream gradients of each covered
//!   pixel's barycentrics, `z/w`, `w` and the screen-space derivatives of the barycentrics, to
//!   every clip-space vertex coordinate, with each pixel's triangle held fixed.
//! - [`interpolate_backward`](fn@interpolate::interpolate_backward): upstream gradients of the
//!   interpolated values (and of their derivatives) to the attributes and to the barycentrics
//!   (and their derivatives), which `rasterize_backward` takes.
//! - [`texture_backward`](fn@texture::texture_backward): upstream gradients of sampled texture
//!   values to the base level's texels (through the mip chain), the coordinates and their
//!   derivatives.
//!
//! Scatters to triangles and vertices go through [`accumulate`]: fixed work units and a fixed
//! merge order, so gradients are the same bits for every thread count. Inputs may be `f32` or
//! `f64` ([`Real`]); everything is computed and accumulated in `f64`.

pub mod accumulate;
pub mod interpolate;
pub mod rasterize;
pub mod texture;

pub use interpolate::{InterpolateGrads, InterpolatedGrads, interpolate_backward};
pub use rasterize::{FragmentGrads, PixelGrads, UpstreamGrads, rasterize_backward};
pub use texture::{TextureGradients, texture_backward};

use crate::error::{Error, Result};
use crate::fragments::FragmentsRef;
use crate::input::VertexIndex;

/// An element type of upstream gradients and attributes: `f32` or `f64`, widened to `f64`.
pub trait Real: Copy + Send + Sync + 'static {
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

/// Checks that a per-pixel upstream gradient `arg` of `len` scalars has `per_pixel` for each of
/// `frags`'s pixels.
pub(crate) fn check_pixels(arg: &'static str, len: usize, per_pixel: usize, frags: &FragmentsRef) -> Result<()> {
    let (h, w) = (frags.res.height(), frags.res.width());
    if len != frags.res.pixels() * per_pixel {
        let shape = if per_pixel == 1 { format!("({h}, {w})") } else { format!("({h}, {w}, {per_pixel})") };
        return Err(Error::Shape { arg, expected: format!("{shape} values (the fragments' resolution)"), got: format!("{len} values") });
    }
    Ok(())
}

/// `tri` as u32 corners, checked to be the triangles `frags` were rasterized from (the copy the
/// fragments keep): the gradients refer to those.
pub(crate) fn rasterized_tri<I: VertexIndex>(frags: &FragmentsRef, tri: &[[I; 3]], vertices: usize) -> Result<Vec<[u32; 3]>> {
    let tri = frags.rasterized_triangles("tri", tri, vertices)?;
    if let Some(t) = tri.iter().zip(&frags.triangles.tri).position(|(a, b)| a != b) {
        return Err(Error::argument("tri", format!("triangle {t} is not the one the fragments were rasterized from")));
    }
    Ok(tri)
}

/// Finds the first bad pixel reported by the parallel passes (image order), as `interpolate` does.
pub(crate) struct FirstBad(std::sync::atomic::AtomicUsize);

impl FirstBad {
    pub(crate) fn new() -> Self {
        FirstBad(std::sync::atomic::AtomicUsize::new(usize::MAX))
    }

    pub(crate) fn report(&self, p: usize) {
        self.0.fetch_min(p, std::sync::atomic::Ordering::Relaxed);
    }

    pub(crate) fn get(self) -> Option<usize> {
        Some(self.0.into_inner()).filter(|&p| p != usize::MAX)
    }
}
