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
use persp_core::FragmentsRef;
use persp_core::interpolate::blend;
use persp_core::texture::{self, linear_to_srgb_in_place};

use crate::buffers::{self, Buffers};
use crate::camera::Camera;
use crate::error::{IoError, Result};
use crate::mesh::Mesh;
use crate::par;
use sample::Filter;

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

/// What shading reads: the G-buffer and the mesh's per-vertex values, which each pixel blends on
/// the spot (`persp_core::interpolate::blend`: the values `interpolate` gives, bit for bit)
/// instead of reading interpolated images back (one pass over the image, not one per attribute).
pub struct Surface<'a> {
    pub frags: FragmentsRef<'a>,
    pub mesh: &'a Mesh,
    /// Per triangle, for a mesh without vertex normals (empty where the shade reads no normal:
    /// [`needs_normal`]).
    pub face_normals: &'a [[f32; 3]],
}

impl Surface<'_> {
    /// `values` (one per vertex) at pixel `p` of triangle `t`.
    #[inline]
    fn blend<const C: usize>(&self, values: &[[f32; C]], p: usize, t: usize) -> [f32; C] {
        let [a, b, c] = self.mesh.triangles()[t].map(|v| &values[v as usize]);
        let mut out = [0.0; C];
        blend(self.frags.bary[p], a, b, c, &mut out);
        out
    }

    /// The world position at pixel `p` of triangle `t`.
    #[inline]
    fn position(&self, p: usize, t: usize) -> [f32; 3] {
        self.blend(self.mesh.positions(), p, t)
    }

    /// The unit world-space shading normal at pixel `p` of triangle `t` (module doc).
    #[inline]
    fn normal(&self, p: usize, t: usize) -> Vec3 {
        match self.mesh.normals() {
            Some(n) => {
                let mut v = self.blend(n, p, t);
                normalize(&mut v);
                Vec3::from_array(v)
            }
            None => Vec3::from_array(self.face_normals[t]),
        }
    }
}

/// `v` scaled to unit length (left alone if zero).
pub(crate) fn normalize(v: &mut [f32]) {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len > 0.0 {
        v.iter_mut().for_each(|c| *c /= len);
    }
}

/// The textures the lit shades read (where the mesh has uvs): per material its prepared
/// texture, `None` where it has none, sampled at the vertices' `uv` with `filter`.
pub struct Textures<'a> {
    pub per_material: Vec<Option<&'a texture::Texture>>,
    pub uv: &'a [[f32; 2]],
    pub filter: Filter,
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
            let t = s.frags.tri_id[p];
            if t < 0 {
                *d = 0.0;
                continue;
            }
            *d = (Vec3::from_array(s.position(p, t as usize)).as_dvec3() - eye).dot(fwd) as f32;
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

/// Whether `shade` reads the material textures (the lit modes and albedo; the others show data).
pub fn reads_texels(shade: Shade) -> bool {
    matches!(shade, Shade::Albedo | Shade::Lambert | Shade::Phong)
}

/// Whether `shade` reads the shading normal.
pub fn needs_normal(shade: Shade) -> bool {
    matches!(shade, Shade::Normals | Shade::NormalsCamera | Shade::Lambert | Shade::Phong)
}

/// The RGBA image (alpha 1 where covered, 0 elsewhere) for one of the color modes into `out`
/// (4 values a pixel), the lit ones sRGB-encoded (module doc); depth goes through
/// [`depth_image`]. Rows are independent, so they are shaded in parallel on `threads`; the lit
/// modes read the first textured material's texels row by row as they are sampled
/// (`texture_fragments_rows`: no image of them is written and read back), any other material's
/// from an image sampled beforehand into a buffer of `pool`.
#[allow(clippy::too_many_arguments)]
pub fn shade(
    s: &Surface,
    camera: &Camera,
    shade: Shade,
    textures: Option<&Textures>,
    threads: Option<usize>,
    pool: &dyn Buffers,
    out: &mut [f32],
) -> Result<()> {
    let frags = s.frags;
    let width = 4 * frags.res.width();
    let lighting = Lighting::new(camera, shade);
    let textured: Vec<(usize, &texture::Texture)> = match textures {
        Some(t) if reads_texels(shade) => t.per_material.iter().enumerate().filter_map(|(k, tex)| Some((k, (*tex)?))).collect(),
        _ => Vec::new(),
    };
    let mut planes: Vec<Option<Vec<f32>>> = vec![None; s.mesh.materials().len()];
    let result = (|| {
        // The first textured material streams its rows; the others are sampled first.
        for &(k, tex) in textured.iter().skip(1) {
            let textures = textures.expect("textured materials come from `textures`");
            let mut plane = buffers::f32s(pool, "texels", 4 * frags.res.pixels())?;
            texture::texture_fragments_into(
                tex,
                frags,
                s.mesh.triangles(),
                textures.uv,
                &sample::sampler(textures.filter),
                threads,
                &mut plane,
            )?;
            planes[k] = Some(plane);
        }
        match (textured.first(), textures) {
            (Some(&(k, tex)), Some(textures)) => {
                let sampler = sample::sampler(textures.filter);
                Ok(texture::texture_fragments_rows(
                    tex,
                    frags,
                    s.mesh.triangles(),
                    textures.uv,
                    &sampler,
                    threads,
                    out,
                    &|row, texels, dst| shade_row(s, &lighting, row, &row_texels(&planes, row, width, Some((k, texels))), dst),
                )?)
            }
            _ => par::rows(threads, out, width, |row, dst| shade_row(s, &lighting, row, &row_texels(&planes, row, width, None), dst)),
        }
    })();
    planes.into_iter().flatten().for_each(|p| pool.give_f32(p));
    result
}

/// Image row `row` (`width` values) of each material's texel image in `planes`, and of the
/// streamed texels `(material, row)`.
fn row_texels<'a>(
    planes: &'a [Option<Vec<f32>>],
    row: usize,
    width: usize,
    streamed: Option<(usize, &'a [f32])>,
) -> Vec<Option<&'a [f32]>> {
    let mut texels: Vec<Option<&[f32]>> = planes.iter().map(|p| p.as_deref().map(|p| &p[row * width..][..width])).collect();
    if let Some((k, row)) = streamed {
        texels[k] = Some(row);
    }
    texels
}

/// What the shading of every pixel shares: the mode and the camera's light.
struct Lighting {
    shade: Shade,
    rotation: glam::DMat4,
    eye: DVec3,
    /// The light direction of an orthographic camera (towards it).
    backward: Vec3,
    /// Whether the mode computes in linear light (and is sRGB-encoded).
    lit: bool,
    /// Whether the light is at the eye of a perspective camera (its direction varies per pixel).
    lights: bool,
}

impl Lighting {
    fn new(camera: &Camera, shade: Shade) -> Lighting {
        Lighting {
            shade,
            rotation: camera.view,
            eye: camera.eye(),
            backward: (-camera.forward()).as_vec3(),
            lit: matches!(shade, Shade::Albedo | Shade::Lambert | Shade::Phong | Shade::Depth),
            lights: matches!(shade, Shade::Lambert | Shade::Phong | Shade::Depth) && !camera.is_orthographic(),
        }
    }
}

/// Image row `row` of [`shade`] into `out` (4 values a pixel), with `texels[k]` the row's texels
/// of material `k` where it has a texture the mode reads.
fn shade_row(s: &Surface, light: &Lighting, row: usize, texels: &[Option<&[f32]>], out: &mut [f32]) {
    let width = s.frags.res.width();
    let first = row * width;
    let ids = &s.frags.tri_id[first..first + width];
    let mut to_eye = Vec::new();
    if light.lights {
        let mut position = vec![0.0f32; 3 * width];
        for (col, &t) in ids.iter().enumerate().filter(|(_, t)| **t >= 0) {
            position[3 * col..3 * col + 3].copy_from_slice(&s.position(first + col, t as usize));
        }
        towards_eye(&position, light.eye, 0..width, &mut to_eye);
    }
    for (col, (px, &t)) in out.chunks_exact_mut(4).zip(ids).enumerate() {
        if t < 0 {
            px.fill(0.0);
            continue;
        }
        let (p, t) = (first + col, t as usize);
        let rgb: [f32; 3] = match light.shade {
            Shade::Normals => (s.normal(p, t) * 0.5 + 0.5).to_array(),
            Shade::NormalsCamera => (light.rotation.transform_vector3(s.normal(p, t).as_dvec3()).as_vec3() * 0.5 + 0.5).to_array(),
            Shade::Uv => {
                let uv = s.blend(s.mesh.uvs().expect("checked by `check`"), p, t);
                [uv[0] - uv[0].floor(), uv[1] - uv[1].floor(), 0.0]
            }
            Shade::Triangle => color::id_color(t as u32),
            Shade::Bary => s.frags.bary[p],
            Shade::Albedo | Shade::Lambert | Shade::Phong | Shade::Depth => {
                let a = albedo(s, p, t, texels, col);
                let a = Vec3::new(a[0], a[1], a[2]);
                let linear = if light.shade == Shade::Albedo {
                    a
                } else {
                    let n = s.normal(p, t);
                    let l = if light.lights { to_eye[col] } else { light.backward };
                    let n = if n.dot(l) < 0.0 { -n } else { n };
                    let ndl = n.dot(l).max(0.0);
                    let mut c = a * (AMBIENT + (1.0 - AMBIENT) * ndl);
                    if light.shade == Shade::Phong {
                        c += Vec3::splat(SPECULAR * ndl.powi(SHININESS));
                    }
                    c
                };
                linear.to_array()
            }
        };
        if light.lit {
            // Encoded below with the row (the encoding clamps to 0..1).
            px.copy_from_slice(&[rgb[0], rgb[1], rgb[2], 1.0]);
        } else {
            // Weights may stray a few 1e-4 outside 0..1 at edges (coverage uses snapped
            // vertices, weights the exact ones): keep colors in range.
            px.copy_from_slice(&[rgb[0].clamp(0.0, 1.0), rgb[1].clamp(0.0, 1.0), rgb[2].clamp(0.0, 1.0), 1.0]);
        }
    }
    if light.lit {
        encode_covered(out);
    }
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

fn point(v: &[f32], p: usize) -> DVec3 {
    DVec3::new(v[3 * p] as f64, v[3 * p + 1] as f64, v[3 * p + 2] as f64)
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

/// Material diffuse x texture x vertex color at pixel `p` (column `col` of its row, whose texels
/// per material are `texels`) of triangle `t`.
fn albedo(s: &Surface, p: usize, t: usize, texels: &[Option<&[f32]>], col: usize) -> [f32; 4] {
    let mesh = s.mesh;
    let material = mesh.material_ids()[t] as usize;
    let mut c = mesh.materials()[material].diffuse;
    if let Some(Some(texels)) = texels.get(material) {
        let texel = &texels[4 * col..4 * col + 4];
        c = std::array::from_fn(|k| c[k] * texel[k]);
    }
    if let Some(colors) = mesh.colors() {
        let v = s.blend(colors, p, t);
        c = std::array::from_fn(|k| c[k] * v[k]);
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
