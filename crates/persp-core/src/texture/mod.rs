//! **Textures**: images with a mip chain, sampled as OpenGL does (nearest, bilinear, trilinear,
//! anisotropic) with level of detail from analytic derivatives ([`crate::derivatives`]).
//!
//! ## Conventions (`docs/textures.md` has the long version)
//! | what | convention |
//! |------|------------|
//! | origin | `uv = (0, 0)` is the **top-left** corner of the image (its first row in memory), as glTF |
//! | axes | `u` to the right (columns), `v` **down** (rows) |
//! | texel centers | texel `(row j, col i)` of a `W x H` level has its center at `((i + 0.5)/W, (j + 0.5)/H)` |
//! | OBJ / OpenGL files | their `v` points up from the bottom-left: use [`flip_v`] (`v -> 1 - v`) |
//! | values | linear light, `f32`; sRGB 8-bit images are decoded on load, alpha stays linear |
//! | derivatives | `uv` change per pixel, as [`crate::derivatives`] gives them (sign does not matter) |
//!
//! Submodules: [`mip`] builds the chain, [`lod`] picks levels, [`wrap`] maps texel indices,
//! [`sample`](mod@sample) is the sampling API, whose filters (`filter`) read levels through
//! `level` and are compiled per sampler by `dispatch` (with `quads8`, eight AVX2 reads at a
//! time, on x86_64), and [`gbuffer`] samples straight from the G-buffer (coordinates and
//! derivatives computed per covered pixel, nothing in between written out); `srgb` encodes
//! linear light exactly without a `powf` per value.

mod dispatch;
mod filter;
pub mod gbuffer;
mod level;
pub mod lod;
pub mod mip;
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
mod quads8;
pub mod sample;
mod srgb;
pub mod wrap;

pub use gbuffer::{EachRow, texture_fragments, texture_fragments_into, texture_fragments_rows};
pub use sample::{Filter, Sampler, UvDerivatives, sample, sample_into};
pub use srgb::linear_to_srgb_in_place;
pub use wrap::Wrap;

use crate::alloc;
use crate::error::{Error, Result};
use crate::limits::{MAX_PIXELS, MAX_SIDE};

/// How 8-bit texel values are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorSpace {
    /// sRGB-encoded color (the usual for color images); decoded to linear on load. The alpha
    /// channel (the last of 2 or 4) is linear.
    #[default]
    Srgb,
    /// Values are linear already (normal maps, masks, roughness): `v / 255`.
    Linear,
}

impl std::str::FromStr for ColorSpace {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "srgb" => Ok(ColorSpace::Srgb),
            "linear" => Ok(ColorSpace::Linear),
            _ => Err(Error::argument("color_space", format!("expected \"srgb\" or \"linear\", got {s:?}"))),
        }
    }
}

/// One level of the mip chain: `height` rows of `width` texels of `channels` linear `f32`s.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// An image with its full mip chain, ready to sample.
///
/// # Guarantees
/// - `1 <= channels <= 4`; level 0 is `1..=MAX_SIDE` texels a side, at most `MAX_PIXELS`;
/// - level `l + 1` is `max(1, floor(size_l / 2))` a side (OpenGL's rule, any size allowed), down
///   to `1 x 1`; every value is finite.
///
/// ```
/// use persp_core::texture::{ColorSpace, Texture};
/// let tex = Texture::from_u8(&[0, 255, 255, 0, 128, 128], 3, 2, 1, ColorSpace::Linear).unwrap();
/// assert_eq!((tex.width(), tex.height(), tex.levels().len()), (3, 2, 2));
/// assert_eq!(tex.levels()[1].data.len(), 1); // 1 x 1
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    channels: usize,
    levels: Vec<Level>,
    origin: Origin,
    /// Level 0 of a texture made from 8-bit values, as those values: what the samplers read
    /// instead of level 0's f32s (the same values through the decode table, in a quarter of the
    /// memory, and a large texture's reads wait on memory).
    bytes: Option<Bytes8>,
}

/// A texture's 8-bit level 0 and its decode table: value `v` of channel `k` is
/// `decode[v + 256]` where `k` is an alpha channel ([`level::alpha_part`]), else `decode[v]`.
#[derive(Debug, Clone, PartialEq)]
struct Bytes8 {
    texels: Vec<u8>,
    decode: Box<[f32; 512]>,
}

/// Where a texture's texels came from, which decides whether gradients can flow to them
/// ([`crate::grad::texture`]): only a float base with a chain built from it is a linear function
/// of texels a caller owns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// 8-bit values decoded on load ([`Texture::from_u8`]).
    Decoded8,
    /// Linear floats, the chain built from the base ([`Texture::from_f32`]).
    Float,
    /// A chain given level by level ([`Texture::from_levels`]).
    Levels,
}

/// Checks a texture's size and channel count against the limits.
fn check_size(arg: &'static str, width: usize, height: usize, channels: usize, values: usize) -> Result<()> {
    if !(1..=4).contains(&channels) {
        return Err(Error::Shape { arg, expected: "1 to 4 channels".into(), got: format!("{channels} channels") });
    }
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > MAX_SIDE {
            return Err(Error::Limit { arg, msg: format!("{name} must be between 1 and {MAX_SIDE} texels, got {v}") });
        }
    }
    if width * height > MAX_PIXELS {
        return Err(Error::Limit { arg, msg: format!("{width} x {height} texels is more than the limit of {MAX_PIXELS}") });
    }
    if values != width * height * channels {
        return Err(Error::Shape {
            arg,
            expected: format!("{height} x {width} x {channels} = {} values", width * height * channels),
            got: format!("{values}"),
        });
    }
    Ok(())
}

impl Texture {
    /// An 8-bit image, `height` rows of `width` texels of `channels` values, row 0 on top.
    pub fn from_u8(data: &[u8], width: usize, height: usize, channels: usize, space: ColorSpace) -> Result<Self> {
        check_size("image", width, height, channels, data.len())?;
        let decode = Box::new(decode_table(space));
        let mut linear = alloc::with_capacity("image", data.len())?;
        linear.extend(
            data.chunks_exact(channels)
                .flat_map(|texel| texel.iter().enumerate().map(|(k, &v)| decode[v as usize + level::alpha_part(channels, k)])),
        );
        let mut tex = Self::with_chain(Level { width, height, data: linear }, channels, Origin::Decoded8)?;
        let mut texels = alloc::with_capacity("image", data.len())?;
        texels.extend_from_slice(data);
        tex.bytes = Some(Bytes8 { texels, decode });
        Ok(tex)
    }

    /// A linear float image, `height` rows of `width` texels of `channels` values, row 0 on top.
    pub fn from_f32(data: &[f32], width: usize, height: usize, channels: usize) -> Result<Self> {
        check_size("image", width, height, channels, data.len())?;
        check_finite("image", data, channels)?;
        let mut copy = alloc::with_capacity("image", data.len())?;
        copy.extend_from_slice(data);
        Self::with_chain(Level { width, height, data: copy }, channels, Origin::Float)
    }

    /// A texture with a mip chain given level by level (OpenGL allows uploading each level),
    /// for pre-filtered chains. Sizes must follow the chain rule down to `1 x 1`.
    ///
    /// ```
    /// use persp_core::texture::{Level, Texture};
    /// let levels = vec![
    ///     Level { width: 2, height: 1, data: vec![0.0, 1.0] },
    ///     Level { width: 1, height: 1, data: vec![7.0] },
    /// ];
    /// assert!(Texture::from_levels(levels, 1).is_ok());
    /// let too_short = vec![Level { width: 2, height: 1, data: vec![0.0, 1.0] }];
    /// assert!(Texture::from_levels(too_short, 1).is_err());
    /// ```
    pub fn from_levels(levels: Vec<Level>, channels: usize) -> Result<Self> {
        let Some(first) = levels.first() else {
            return Err(Error::argument("levels", "expected at least one level"));
        };
        let expected = mip::chain_sizes(first.width.max(1), first.height.max(1));
        if levels.len() != expected.len() {
            return Err(Error::Shape {
                arg: "levels",
                expected: format!("{} levels for a {} x {} base", expected.len(), first.height, first.width),
                got: format!("{} levels", levels.len()),
            });
        }
        for (l, (level, &(w, h))) in levels.iter().zip(&expected).enumerate() {
            check_size("levels", level.width, level.height, channels, level.data.len())?;
            if (level.width, level.height) != (w, h) {
                return Err(Error::Shape {
                    arg: "levels",
                    expected: format!("level {l} of {h} x {w} texels"),
                    got: format!("{} x {}", level.height, level.width),
                });
            }
            check_finite("levels", &level.data, channels)?;
        }
        Ok(Texture { channels, levels, origin: Origin::Levels, bytes: None })
    }

    /// The texture on `base` with its mip chain, built on the default pool
    /// ([`crate::threads::thread_count`] of `None`), as a texture takes no thread count.
    fn with_chain(base: Level, channels: usize, origin: Origin) -> Result<Self> {
        let pool = crate::threads::pool(crate::threads::thread_count(None)?)?;
        Ok(Texture { channels, levels: pool.install(|| mip::build_chain(base, channels))?, origin, bytes: None })
    }

    pub fn width(&self) -> usize {
        self.levels[0].width
    }

    pub fn height(&self) -> usize {
        self.levels[0].height
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    /// The mip chain, level 0 (full size) first.
    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// How the texels were given.
    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// Level 0 as the 8-bit values it was decoded from, with their decode table ([`Bytes8`]),
    /// for a texture made from them.
    fn level0_bytes(&self) -> Option<(&[u8], &[f32; 512])> {
        self.bytes.as_ref().map(|b| (b.texels.as_slice(), &*b.decode))
    }
}

fn check_finite(arg: &'static str, data: &[f32], channels: usize) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Error::NonFinite { arg, what: "texel", index: i / channels, value: format!("{}", data[i]) }),
        None => Ok(()),
    }
}

/// sRGB-encoded `[0, 1]` value to linear light (IEC 61966-2-1).
///
/// ```
/// use persp_core::texture::{srgb_to_linear, linear_to_srgb};
/// assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-5);
/// assert!((linear_to_srgb(srgb_to_linear(0.3)) - 0.3).abs() < 1e-6);
/// ```
pub fn srgb_to_linear(c: f32) -> f32 {
    let c = c as f64;
    (if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }) as f32
}

/// Linear light to sRGB encoding, clamped to `[0, 1]` (for writing images): `12.92 v` up to
/// `0.0031308`, else `1.055 v^(1/2.4) - 0.055`, in `f64` rounded once, the power by a table
/// that gives the same `f32` as `powf` (`srgb`: shading encodes millions of values a frame).
#[inline]
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = (v as f64).clamp(0.0, 1.0);
    if v <= 0.0031308 { (12.92 * v) as f32 } else { srgb::encode_upper(v) }
}

/// The linear value of each 8-bit colour value in `space` (`0..256`), then of each alpha value
/// (`256..512`: `v / 255`, alpha is linear).
fn decode_table(space: ColorSpace) -> [f32; 512] {
    std::array::from_fn(|i| match (i / 256, space) {
        (0, ColorSpace::Srgb) => srgb_to_linear(i as f32 / 255.0),
        _ => (i % 256) as f32 / 255.0,
    })
}

/// Converts texture coordinates between glTF's convention (persp's: `v` down from the top) and
/// OBJ's / OpenGL's (`v` up from the bottom): `v -> 1 - v`. Its own inverse.
///
/// ```
/// let mut uv = [[0.25f32, 0.0], [0.5, 0.75]];
/// persp_core::texture::flip_v(&mut uv);
/// assert_eq!(uv, [[0.25, 1.0], [0.5, 0.25]]);
/// ```
pub fn flip_v(uv: &mut [[f32; 2]]) {
    for t in uv {
        t[1] = 1.0 - t[1];
    }
}
