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
//!
//! The level of detail is kept as a [`Lod`], its integer part and fraction. The integer part,
//! which picks the levels and so the texel addresses, comes straight from the exponent bits of
//! `rho^2` (exact, a few integer operations); only the fraction, the blend weight, needs a
//! logarithm, so the texel reads do not wait for it. The logarithm is inline ([`Lod::half_log2`]):
//! exact at powers of two, within `1e-12` of the true value elsewhere.

/// A level of detail `lambda = level + frac`, `0 <= frac <= 1` (`frac` reaches 1 only by rounding
/// just below an integer `lambda`, where both splits give the same blend).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lod {
    /// `floor(lambda)`; [`Lod::ZERO_FOOTPRINT`]'s `i32::MIN` for `lambda = -inf`.
    pub level: i32,
    pub frac: f64,
}

impl Lod {
    /// `lambda = -inf`: no footprint (a zero derivative, or no derivatives at all).
    pub const ZERO_FOOTPRINT: Lod = Lod { level: i32::MIN, frac: 0.0 };

    /// `lambda` as one number (`-inf` for a zero footprint, NaN for a NaN one).
    ///
    /// ```
    /// use persp_core::texture::lod::Lod;
    /// assert_eq!(Lod::half_log2(64.0).value(), 3.0); // log2(sqrt(64))
    /// assert!((Lod::half_log2(10.0).value() - 10f64.sqrt().log2()).abs() < 1e-12);
    /// assert_eq!(Lod::half_log2(0.0).value(), f64::NEG_INFINITY);
    /// ```
    pub fn value(self) -> f64 {
        if self.level == i32::MIN { f64::NEG_INFINITY } else { self.level as f64 + self.frac }
    }

    /// `log2(sqrt(r2))` for `r2 >= 0`, the level of detail of a footprint whose squared length is
    /// `r2` texels. With `r2 = m 2^e`, `m` moved into `[1/sqrt 2, sqrt 2)`: `lambda = (e + log2 m)
    /// / 2`, where `floor` follows from `e` and the side of 1 that `m` is on, and `log2 m = 2 atanh
    /// (s) / ln 2`, `s = (m - 1)/(m + 1)`, `|s| < 0.172`, by its series cut after `s^11` (the next
    /// term is below `4e-11 |s|`). `r2 = 0` (and below the normal range, which f32 derivatives
    /// cannot reach) is a zero footprint; NaN gives a NaN fraction.
    #[inline(always)]
    pub fn half_log2(r2: f64) -> Lod {
        if r2.is_nan() {
            return Lod { level: 0, frac: f64::NAN };
        }
        if r2 < f64::MIN_POSITIVE {
            return Lod::ZERO_FOOTPRINT;
        }
        let bits = r2.min(f64::MAX).to_bits();
        let e = (bits >> 52) as i32 - 1023; // r2 is positive and normal
        let m = f64::from_bits((bits & ((1 << 52) - 1)) | (1023 << 52)); // [1, 2)
        let below = m > std::f64::consts::SQRT_2; // m / 2 < 1: log2 m < 0
        let (m, e) = if below { (0.5 * m, e + 1) } else { (m, e) };
        let s = (m - 1.0) / (m + 1.0);
        let s2 = s * s;
        let series = 1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0 + s2 * (1.0 / 11.0)))));
        let log2_m = 2.0 * std::f64::consts::LOG2_E * s * series; // (-1/2, 1/2)
        // lambda = floor(e / 2) + (e mod 2 + log2 m) / 2, and the second part is negative only
        // for an even e with m below 1.
        let (half, odd) = (e.div_euclid(2), e.rem_euclid(2));
        if odd == 0 && below {
            Lod { level: half - 1, frac: 1.0 + 0.5 * log2_m }
        } else {
            Lod { level: half, frac: 0.5 * (odd as f64 + log2_m) }
        }
    }
}

/// The anisotropic footprint of one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Level of detail for each probe.
    pub lod: Lod,
    /// How many probes, `1..=max_anisotropy`.
    pub probes: u32,
    /// The derivative along the major axis, in texture coordinates per pixel: probe `i` of `N`
    /// sits at `uv + (i / (N + 1) - 1/2) major` for `i = 1..=N`.
    pub major: [f64; 2],
}

/// The squared length of a derivative in texels of level 0.
#[inline(always)]
fn texel_length2(d: [f32; 2], width: usize, height: usize) -> f64 {
    let (x, y) = (d[0] as f64 * width as f64, d[1] as f64 * height as f64);
    x * x + y * y // f32 derivatives times sizes can neither overflow nor underflow f64 when squared
}

/// `lambda = log2(rho)` (module doc) for a level-0 size of `width x height` texels.
///
/// ```
/// use persp_core::texture::lod::isotropic_lod;
/// // 4 texels per pixel along x on a 256-texel texture: level 2.
/// assert_eq!(isotropic_lod([4.0 / 256.0, 0.0], [0.0, 1.0 / 256.0], 256, 256).value(), 2.0);
/// ```
#[inline(always)]
pub fn isotropic_lod(dx: [f32; 2], dy: [f32; 2], width: usize, height: usize) -> Lod {
    Lod::half_log2(texel_length2(dx, width, height).max(texel_length2(dy, width, height)))
}

/// The anisotropic footprint (module doc) for `max_anisotropy >= 1`.
///
/// ```
/// use persp_core::texture::lod::anisotropic_footprint;
/// // 8 texels along y, 1 along x: 8 probes at level 0.
/// let f = anisotropic_footprint([1.0 / 64.0, 0.0], [0.0, 8.0 / 64.0], 64, 64, 16);
/// assert_eq!((f.probes, f.lod.value()), (8, 0.0));
/// ```
#[inline(always)]
pub fn anisotropic_footprint(dx: [f32; 2], dy: [f32; 2], width: usize, height: usize, max_anisotropy: u32) -> Footprint {
    let (px, py) = (texel_length2(dx, width, height).sqrt(), texel_length2(dy, width, height).sqrt());
    let (p_max, p_min, major) = if px >= py { (px, py, dx) } else { (py, px, dy) };
    let ratio = (p_max / p_min).ceil(); // +inf when p_min == 0, NaN when both are
    let probes = if ratio.is_nan() { 1.0 } else { ratio.min(max_anisotropy as f64) };
    let each = p_max / probes;
    Footprint { lod: Lod::half_log2(each * each), probes: probes as u32, major: major.map(f64::from) }
}
