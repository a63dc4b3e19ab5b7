//! Texture sampling for shading, through `persp_core::texture` (mip-mapped, with analytic uv
//! derivatives). Mesh uvs and the core share the top-left origin, so uvs go in as they are.

use persp_core::FragmentsRef;
use persp_core::texture::{self, ColorSpace, Sampler, Wrap};

use crate::mesh::Texture;

/// How a texture is read: the core's filters (nearest, bilinear, trilinear, anisotropic).
pub type Filter = texture::Filter;

/// The core texture (linear light, full mip chain) of a mesh texture. Texels are sRGB-encoded
/// colour (glTF's rule for base color, MTL's `map_Kd` in practice), so RGB is decoded before
/// filtering and alpha is kept linear, as `persp.Texture` does by default.
pub fn prepare(tex: &Texture) -> crate::Result<texture::Texture> {
    Ok(texture::Texture::from_u8(tex.texels.as_flattened(), tex.width as usize, tex.height as usize, 4, ColorSpace::Srgb)?)
}

/// The texture's linear-light RGBA at every covered pixel of `frags` into `out` (4 values a
/// pixel, 0 at empty ones), the uvs (`uv`, one per vertex of `tri`) and their analytic derivatives
/// for the level of detail computed per pixel, none written out (`texture_fragments_into`).
pub fn fragments_into(
    tex: &texture::Texture,
    frags: FragmentsRef,
    tri: &[[u32; 3]],
    uv: &[[f32; 2]],
    filter: Filter,
    threads: Option<usize>,
    out: &mut [f32],
) -> crate::Result<()> {
    Ok(texture::texture_fragments_into(tex, frags, tri, uv, &sampler(filter), threads, out)?)
}

/// [`fragments_into`] handed over a row at a time to `each_row(row, texels)`, rows in parallel
/// (`texture_fragments_rows`).
pub fn fragments_rows(
    tex: &texture::Texture,
    frags: FragmentsRef,
    tri: &[[u32; 3]],
    uv: &[[f32; 2]],
    filter: Filter,
    threads: Option<usize>,
    each_row: &(dyn Fn(usize, &[f32]) + Sync),
) -> crate::Result<()> {
    Ok(texture::texture_fragments_rows(tex, frags, tri, uv, &sampler(filter), threads, each_row)?)
}

/// How a mesh texture is read: `filter`, repeating on both axes (the usual for mesh uvs).
fn sampler(filter: Filter) -> Sampler {
    Sampler { filter, wrap: [Wrap::Repeat; 2], ..Sampler::default() }
}
