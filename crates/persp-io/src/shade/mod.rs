//! Shading: per-pixel colors from the G-buffer and the interpolated surface attributes.
//!
//! | mode | color |
//! |------|-------|
//! | `albedo` | material diffuse x texture (at the pixel's uv, if the material has one and the mesh has uvs) x vertex color |
//! | `normals` | world-space shading normal, `n / 2 + 1/2` |
//! | `normals-camera` | the same in the camera frame (x right, y up, z toward the viewer) |
//! | `depth` | distance along the view axis, viridis from far (dark) to near (yellow), or gray from near (0) to far (1) |
//! | `uv` | `(fract u, fract v, 0)` |
//! | `triangle` | a distinct color per triangle id |
//! | `bary` | the perspective-correct barycentrics as RGB |
//! | `lambert` | albedo x (ambient + (1 - ambient) n.l), light at the camera |
//! | `phong` | lambert + Blinn-Phong highlight (the half vector is l: light and eye coincide) |
//!
//! Colour: the lit modes (`albedo`, `lambert`, `phong`) compute in linear light (material
//! colors and vertex colors are linear, as glTF defines them; textures are sRGB-decoded by
//! [`sample`]) and give sRGB-encoded values, ready for an 8-bit image and a display; the other
//! modes show data, not light, and give it as it is.
//!
//! The shading normal is the interpolated vertex normal where the mesh has normals, else the
//! triangle's face normal. Lighting is two-sided: a normal facing away from the camera is
//! flipped, so back faces (visible without culling) are lit like front faces.

pub mod color;
pub mod legend;
pub mod sample;

use glam::{DVec3, Vec3};
use persp_core::texture::linear_to_srgb_in_place;

use crate::camera::Camera;
use crate::error::{IoError, Result};
use crate::mesh::Mesh;
use crate::par;

/// What the image shows (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shade {
    Albedo,
    Normals,
    NormalsCamera,
    Depth,
    Uv,
    Triangle,
    Bary,
    #[default]
    Lambert,
    Phong,
}

impl Shade {
    pub const NAMES: [&'static str; 9] = ["albedo", "normals", "normals-camera", "depth", "uv", "triangle", "bary", "lambert", "phong"];
    const ALL: [Shade; 9] = [
        Shade::Albedo,
        Shade::Normals,
        Shade::NormalsCamera,
        Shade::Depth,
        Shade::Uv,
        Shade::Triangle,
        Shade::Bary,
        Shade::Lambert,
        Shade::Phong,
    ];
    pub fn all() -> [Shade; 9] {
        Self::ALL
    }
    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL.iter().position(|&s| s == self).unwrap_or(0)]
    }
}

impl std::str::FromStr for Shade {
    type Err = IoError;
    /// ```
    /// use persp_io::Shade;
    /// assert_eq!("normals-camera".parse::<Shade>().unwrap(), Shade::NormalsCamera);
    /// assert!("toon".parse::<Shade>().unwrap_err().to_string().contains("\"lambert\""));
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        match Self::NAMES.iter().position(|&n| n == s) {
            Some(i) => Ok(Self::ALL[i]),
            None => Err(IoError::argument("shade", format!("expected one of {:?}, got {s:?}", Self::NAMES))),
        }
    }
}

/// How depth is mapped to color.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Colormap {
    #[default]
    Viridis,
    /// One channel, near 0 to far 1 (saved as a 16-bit PNG).
    Gray,
}

impl std::str::FromStr for Colormap {
    type Err = IoError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "viridis" => Ok(Colormap::Viridis),
            "gray" | "grey" => Ok(Colormap::Gray),
            _ => Err(IoError::argument("colormap", format!("expected \"viridis\" or \"gray\", got {s:?}"))),
        }
    }
}

/// Light left where the light does not reach (a share of the albedo).
pub const AMBIENT: f32 = 0.15;
/// Blinn-Phong exponent and highlight strength.
pub const SHININESS: i32 = 48;
pub const SPECULAR: f32 = 0.35;

/// The interpolated surface at every pixel, row-major; values at empty pixels are unused.
pub struct Surface<'a> {
    pub tri_id: &'a [i32],
    pub bary: &'a [[f32; 3]],
    /// World position, 3 per pixel (empty where the render needs none: [`needs_position`]).
    pub position: &'a [f32],
    /// Unit world-space shading normal, 3 per pixel (empty where the render needs none:
    /// [`needs_normal`]).
    pub normal: &'a [f32],
    /// 2 per pixel, where the mesh has uvs.
    pub uv: Option<&'a [f32]>,
    /// 4 per pixel, where the mesh has vertex colors.
    pub color: Option<&'a [f32]>,
    /// Per material: its texture sampled at every covered pixel, RGBA (`sample::fragments_into`), where
    /// it has one, the mesh has uvs and the shade reads texels ([`reads_texels`]).
    pub texels: &'a [Option<Vec<f32>>],
}

/// Checks that the mesh has what `shade` needs.
pub fn check(shade: Shade, mesh: &Mesh) -> Result<()> {
    if shade == Shade::Uv && mesh.uvs().is_none() {
        return Err(IoError::argument("shade", "\"uv\" needs texture coordinates, and the mesh has none"));
    }
    Ok(())
}

/// Distance along the view axis of every covered pixel (0 elsewhere) into `out`, and its range.
pub fn view_depth(s: &Surface, camera: &Camera, threads: Option<usize>, out: &mut [f32]) -> Result<Option<(f32, f32)>> {
    let (eye, fwd) = (camera.eye(), camera.forward());
    let ranges = par::map_pixels(threads, out, 1, |first, depth| {
        let mut range: Option<(f32, f32)> = None;
        for (i, d) in depth.iter_mut().enumerate() {
            let p = first + i;
            if s.tri_id[p] < 0 {
                *d = 0.0;
                continue;
            }
            *d = (point(s.position, p) - eye).dot(fwd) as f32;
            range = Some(widen(range, *d, *d));
        }
        range
    })?;
    // min and max are exact, so the chunks' ranges combine to the whole image's.
    Ok(ranges.into_iter().flatten().fold(None, |range, (lo, hi)| Some(widen(range, lo, hi))))
}

fn widen(range: Option<(f32, f32)>, lo: f32, hi: f32) -> (f32, f32) {
    range.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi)))
}

fn point(v: &[f32], p: usize) -> DVec3 {
    DVec3::new(v[3 * p] as f64, v[3 * p + 1] as f64, v[3 * p + 2] as f64)
}

/// Whether `shade` reads the material textures (the lit modes and albedo; the others show data).
pub fn reads_texels(shade: Shade) -> bool {
    matches!(shade, Shade::Albedo | Shade::Lambert | Shade::Phong)
}

/// Whether `shade` reads the world position (the lit modes: the light is at the eye).
pub fn needs_position(shade: Shade) -> bool {
    matches!(shade, Shade::Lambert | Shade::Phong)
}

/// Whether `shade` reads the shading normal.
pub fn needs_normal(shade: Shade) -> bool {
    matches!(shade, Shade::Normals | Shade::NormalsCamera | Shade::Lambert | Shade::Phong)
}

/// The RGBA image (alpha 1 where covered, 0 elsewhere) for one of the color modes into `out`
/// (4 values a pixel), the lit ones sRGB-encoded (module doc); depth goes through
/// [`depth_image`]. Pixels are independent, so they are shaded in parallel on `threads`.
pub fn shade(s: &Surface, mesh: &Mesh, camera: &Camera, shade: Shade, threads: Option<usize>, out: &mut [f32]) -> Result<()> {
    let rotation = camera.view;
    let (eye, fwd) = (camera.eye(), camera.forward());
    // The modes computed in linear light (the arm below), encoded to sRGB.
    let lit = matches!(shade, Shade::Albedo | Shade::Lambert | Shade::Phong | Shade::Depth);
    let lights = matches!(shade, Shade::Lambert | Shade::Phong | Shade::Depth) && !camera.is_orthographic();
    par::pixels(threads, out, 4, |first, chunk| {
        let mut to_eye = Vec::new();
        if lights {
            towards_eye(s.position, eye, first..first + chunk.len() / 4, &mut to_eye);
        }
        for (i, px) in chunk.chunks_exact_mut(4).enumerate() {
            let p = first + i;
            let t = s.tri_id[p];
            if t < 0 {
                px.fill(0.0);
                continue;
            }
            let normal = || point(s.normal, p).as_vec3();
            let rgb: [f32; 3] = match shade {
                Shade::Normals => (normal() * 0.5 + 0.5).to_array(),
                Shade::NormalsCamera => (rotation.transform_vector3(normal().as_dvec3()).as_vec3() * 0.5 + 0.5).to_array(),
                Shade::Uv => {
                    let uv = &s.uv.expect("checked by `check`")[2 * p..2 * p + 2];
                    [uv[0] - uv[0].floor(), uv[1] - uv[1].floor(), 0.0]
                }
                Shade::Triangle => color::id_color(t as u32),
                Shade::Bary => s.bary[p],
                Shade::Albedo | Shade::Lambert | Shade::Phong | Shade::Depth => {
                    let a = albedo(s, mesh, p, t as usize);
                    let a = Vec3::new(a[0], a[1], a[2]);
                    let linear = if shade == Shade::Albedo {
                        a
                    } else {
                        let n = normal();
                        let l = if lights { to_eye[i] } else { (-fwd).as_vec3() };
                        let n = if n.dot(l) < 0.0 { -n } else { n };
                        let ndl = n.dot(l).max(0.0);
                        let mut c = a * (AMBIENT + (1.0 - AMBIENT) * ndl);
                        if shade == Shade::Phong {
                            c += Vec3::splat(SPECULAR * ndl.powi(SHININESS));
                        }
                        c
                    };
                    linear.to_array()
                }
            };
            if lit {
                // Encoded below with the chunk (the encoding clamps to 0..1).
                px.copy_from_slice(&[rgb[0], rgb[1], rgb[2], 1.0]);
            } else {
                // Weights may stray a few 1e-4 outside 0..1 at edges (coverage uses snapped
                // vertices, weights the exact ones): keep colors in range.
                px.copy_from_slice(&[rgb[0].clamp(0.0, 1.0), rgb[1].clamp(0.0, 1.0), rgb[2].clamp(0.0, 1.0), 1.0]);
            }
        }
        if lit {
            encode_covered(chunk);
        }
    })
}

/// The unit vector from each pixel of `pixels` to `eye` (zero where there is none) into `out`:
/// `(eye - position).normalize_or_zero().as_vec3()`, the same operations as glam's in the same
/// order, with the square roots and divisions of a batch in one plain loop (it vectorizes).
fn towards_eye(position: &[f32], eye: DVec3, pixels: std::ops::Range<usize>, out: &mut Vec<Vec3>) {
    const BATCH: usize = 64;
    out.clear();
    for start in pixels.clone().step_by(BATCH) {
        let n = BATCH.min(pixels.end - start);
        let (mut x, mut y, mut z, mut rcp) = ([0.0f64; BATCH], [0.0f64; BATCH], [0.0f64; BATCH], [0.0f64; BATCH]);
        for k in 0..n {
            let d = eye - point(position, start + k);
            (x[k], y[k], z[k]) = (d.x, d.y, d.z);
        }
        for k in 0..BATCH {
            rcp[k] = 1.0 / (x[k] * x[k] + y[k] * y[k] + z[k] * z[k]).sqrt();
        }
        out.extend((0..n).map(|k| {
            let r = rcp[k];
            if r.is_finite() && r > 0.0 { DVec3::new(x[k] * r, y[k] * r, z[k] * r).as_vec3() } else { Vec3::ZERO }
        }));
    }
}

/// The RGB of the covered pixels (alpha 1) of `rgba` sRGB-encoded, all at once (the encoding is
/// vectorized); empty pixels, all zeros, encode to themselves and are left alone.
fn encode_covered(rgba: &mut [f32]) {
    let mut rgb = vec![0.0f32; rgba.len() / 4 * 3];
    let mut n = 0;
    for px in rgba.chunks_exact(4).filter(|px| px[3] != 0.0) {
        rgb[n..n + 3].copy_from_slice(&px[..3]);
        n += 3;
    }
    linear_to_srgb_in_place(&mut rgb[..n]);
    for (px, encoded) in rgba.chunks_exact_mut(4).filter(|px| px[3] != 0.0).zip(rgb.chunks_exact(3)) {
        px[..3].copy_from_slice(encoded);
    }
}

/// Material diffuse x texture x vertex color at pixel `p` of triangle `t`.
fn albedo(s: &Surface, mesh: &Mesh, p: usize, t: usize) -> [f32; 4] {
    let material = mesh.material_ids()[t] as usize;
    let mut c = mesh.materials()[material].diffuse;
    if let Some(Some(texels)) = s.texels.get(material) {
        let texel = &texels[4 * p..4 * p + 4];
        c = std::array::from_fn(|k| c[k] * texel[k]);
    }
    if let Some(col) = s.color {
        c = std::array::from_fn(|k| c[k] * col[4 * p + k]);
    }
    c
}

/// The depth image into `out`: RGBA viridis (near bright) or one gray channel plus alpha
/// (near 0), with `depth` from [`view_depth`].
pub fn depth_image(
    tri_id: &[i32],
    depth: &[f32],
    range: Option<(f32, f32)>,
    map: Colormap,
    threads: Option<usize>,
    out: &mut [f32],
) -> Result<()> {
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let channels = depth_channels(map);
    par::pixels(threads, out, channels, |first, chunk| {
        for (i, px) in chunk.chunks_exact_mut(channels).enumerate() {
            let p = first + i;
            if tri_id[p] < 0 {
                px.fill(0.0);
                continue;
            }
            let t = (depth[p] - lo) / span;
            match map {
                Colormap::Gray => px.copy_from_slice(&[t, 1.0]),
                Colormap::Viridis => {
                    let c = color::viridis(1.0 - t);
                    px.copy_from_slice(&[c[0], c[1], c[2], 1.0]);
                }
            }
        }
    })
}

/// The channels of a depth image in `map` (alpha included).
pub fn depth_channels(map: Colormap) -> usize {
    if map == Colormap::Gray { 2 } else { 4 }
}
