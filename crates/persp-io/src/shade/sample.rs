//! Texture sampling for shading, through `persp_core::texture` (mip-mapped, with analytic uv
//! derivatives). Mesh uvs have their origin at the bottom-left (OBJ, and glTF's flipped on load);
//! the core's is the top-left, so `v` and its derivatives are flipped here, once.

use persp_core::texture::{self, ColorSpace, Sampler, Wrap};

use crate::mesh::Texture;

/// How a texture is read: the core's filters (nearest, bilinear, trilinear, anisotropic).
pub type Filter = texture::Filter;

/// The texture's RGBA (`0..=1`, as stored: no color management) at every pixel's uv, with the
/// uv derivatives for the level of detail. `uv`, `d_dx`, `d_dy` hold 2 values a pixel.
pub fn sample_all(
    tex: &Texture,
    uv: &[f32],
    d_dx: &[f32],
    d_dy: &[f32],
    filter: Filter,
    threads: Option<usize>,
) -> crate::Result<Vec<[f32; 4]>> {
    let flip = |v: &[f32], sign: f32, offset: f32| -> Vec<[f32; 2]> { v.chunks_exact(2).map(|p| [p[0], offset + sign * p[1]]).collect() };
    let (uv, dx, dy) = (flip(uv, -1.0, 1.0), flip(d_dx, -1.0, 0.0), flip(d_dy, -1.0, 0.0));
    let texels = tex.texels.as_flattened();
    let core = texture::Texture::from_u8(texels, tex.width as usize, tex.height as usize, 4, ColorSpace::Linear)?;
    let sampler = Sampler { filter, wrap: [Wrap::Repeat; 2], ..Sampler::default() };
    let rgba = texture::sample(&core, &uv, Some((&dx, &dy)), &sampler, threads)?;
    Ok(rgba.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
}
