//! Texture sampling for shading, through `persp_core::texture` (mip-mapped, with analytic uv
//! derivatives). Mesh uvs and the core share the top-left origin, so uvs go in as they are.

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

/// How a mesh texture is read: `filter`, repeating on both axes (the usual for mesh uvs). Mesh
/// textures go through `persp_core::texture::texture_fragments_into` or `texture_fragments_rows`
/// with it: linear-light RGBA at every covered pixel, from the uvs and their analytic derivatives.
pub fn sampler(filter: Filter) -> Sampler {
    Sampler { filter, wrap: [Wrap::Repeat; 2], ..Sampler::default() }
}
