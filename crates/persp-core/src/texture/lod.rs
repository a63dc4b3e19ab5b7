//! Level of detail from screen-space derivatives of the texture coordinates, as the OpenGL 4.6
//! specification defines it (section 8.14.1), and the anisotropic footprint of
//! `EXT_texture_filter_anisotropic`.
//!
//! With `u = s W`, `v = t H` in texels of level 0 and the derivatives per pixel:
//! - isotropic: `rho = max(|(du/dx, dv/dx)|, |(du/dy, dv/dy)|)`, `lambda = log2(rho)` (eq. 8.7,
//!   8.9 with the exact lengths, not the spec's allowed approximations);
//! - anisotropic: `P_x = |(du/dx, dv/dx)|`, `P_y = |(du/dy, dv/dy)|`, `N = min(ceil(P_max /
//!   P_min), max_anisotropy)`, `lambda = log2(P_max / N)`, and `N` probes spread along the major
//!   axis of the footprint.
//!
//! `lambda <= 0` means magnification (level 0, linear), the `c = 0` of the spec for a linear
//! magnification filter.

/// The anisotropic footprint of one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Level of detail for each probe (`-inf` for a zero footprint).
    pub lambda: f64,
    /// How many probes, `1..=max_anisotropy`.
    pub probes: u32,
    /// The derivative along the major axis, in texture coordinates per pixel: probe `i` of `N`
    /// sits at `uv + (i / (N + 1) - 1/2) major` for `i = 1..=N`.
    pub major: [f64; 2],
}

#[inline(always)]
fn texel_length(d: [f32; 2], width: usize, height: usize) -> f64 {
    let (x, y) = (d[0] as f64 * width as f64, d[1] as f64 * height as f64);
    (x * x + y * y).sqrt() // f32 derivatives times sizes cannot overflow f64 when squared
}

/// `lambda = log2(rho)` (module doc) for a level-0 size of `width x height` texels.
///
/// ```
/// use persp_core::texture::lod::isotropic_lod;
/// // 4 texels per pixel along x on a 256-texel texture: level 2.
/// assert_eq!(isotropic_lod([4.0 / 256.0, 0.0], [0.0, 1.0 / 256.0], 256, 256), 2.0);
/// ```
#[inline(always)]
pub fn isotropic_lod(dx: [f32; 2], dy: [f32; 2], width: usize, height: usize) -> f64 {
    texel_length(dx, width, height).max(texel_length(dy, width, height)).log2()
}

/// The anisotropic footprint (module doc) for `max_anisotropy >= 1`.
///
/// ```
/// use persp_core::texture::lod::anisotropic_footprint;
/// // 8 texels along y, 1 along x: 8 probes at level 0.
/// let f = anisotropic_footprint([1.0 / 64.0, 0.0], [0.0, 8.0 / 64.0], 64, 64, 16);
/// assert_eq!((f.probes, f.lambda), (8, 0.0));
/// ```
#[inline(always)]
pub fn anisotropic_footprint(dx: [f32; 2], dy: [f32; 2], width: usize, height: usize, max_anisotropy: u32) -> Footprint {
    let (px, py) = (texel_length(dx, width, height), texel_length(dy, width, height));
    let (p_max, p_min, major) = if px >= py { (px, py, dx) } else { (py, px, dy) };
    let ratio = (p_max / p_min).ceil(); // +inf when p_min == 0, NaN when both are
    let probes = if ratio.is_nan() { 1.0 } else { ratio.min(max_anisotropy as f64) };
    Footprint { lambda: (p_max / probes).log2(), probes: probes as u32, major: major.map(f64::from) }
}
