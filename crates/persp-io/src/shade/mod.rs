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
use persp_core::texture::linear_to_srgb;

use crate::camera::Camera;
use crate::error::{IoError, Result};
use crate::mesh::Mesh;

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
    /// World position, 3 per pixel.
    pub position: &'a [f32],
    /// Unit world-space shading normal, 3 per pixel.
    pub normal: &'a [f32],
    /// 2 per pixel, where the mesh has uvs.
    pub uv: Option<&'a [f32]>,
    /// 4 per pixel, where the mesh has vertex colors.
    pub color: Option<&'a [f32]>,
    /// Per material: its texture sampled at every pixel (`sample::sample_all`), where it has
    /// one, the mesh has uvs and the shade reads texels ([`reads_texels`]).
    pub texels: &'a [Option<Vec<[f32; 4]>>],
}

/// Checks that the mesh has what `shade` needs.
pub fn check(shade: Shade, mesh: &Mesh) -> Result<()> {
    if shade == Shade::Uv && mesh.uvs().is_none() {
        return Err(IoError::argument("shade", "\"uv\" needs texture coordinates, and the mesh has none"));
    }
    Ok(())
}

/// Distance along the view axis of every covered pixel (0 elsewhere) and its range.
pub fn view_depth(s: &Surface, camera: &Camera) -> (Vec<f32>, Option<(f32, f32)>) {
    let (eye, fwd) = (camera.eye(), camera.forward());
    let mut range: Option<(f32, f32)> = None;
    let depth = (0..s.tri_id.len())
        .map(|p| {
            if s.tri_id[p] < 0 {
                return 0.0;
            }
            let d = (point(s.position, p) - eye).dot(fwd) as f32;
            range = Some(range.map_or((d, d), |(lo, hi)| (lo.min(d), hi.max(d))));
            d
        })
        .collect();
    (depth, range)
}

fn point(v: &[f32], p: usize) -> DVec3 {
    DVec3::new(v[3 * p] as f64, v[3 * p + 1] as f64, v[3 * p + 2] as f64)
}

/// Whether `shade` reads the material textures (the lit modes and albedo; the others show data).
pub fn reads_texels(shade: Shade) -> bool {
    matches!(shade, Shade::Albedo | Shade::Lambert | Shade::Phong)
}

/// The RGBA image (alpha 1 where covered, 0 elsewhere) for one of the color modes, the lit ones
/// sRGB-encoded (module doc); depth goes through [`depth_image`].
pub fn shade(s: &Surface, mesh: &Mesh, camera: &Camera, shade: Shade) -> Vec<f32> {
    let rotation = camera.view;
    let (eye, fwd) = (camera.eye(), camera.forward());
    let mut out = vec![0.0f32; s.tri_id.len() * 4];
    for (p, px) in out.chunks_exact_mut(4).enumerate() {
        let t = s.tri_id[p];
        if t < 0 {
            continue;
        }
        let n = point(s.normal, p).as_vec3();
        let rgb: [f32; 3] = match shade {
            Shade::Normals => (n * 0.5 + 0.5).to_array(),
            Shade::NormalsCamera => (rotation.transform_vector3(n.as_dvec3()).as_vec3() * 0.5 + 0.5).to_array(),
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
                    let pos = point(s.position, p);
                    let l = if camera.is_orthographic() { -fwd } else { (eye - pos).normalize_or_zero() }.as_vec3();
                    let n = if n.dot(l) < 0.0 { -n } else { n };
                    let ndl = n.dot(l).max(0.0);
                    let mut c = a * (AMBIENT + (1.0 - AMBIENT) * ndl);
                    if shade == Shade::Phong {
                        c += Vec3::splat(SPECULAR * ndl.powi(SHININESS));
                    }
                    c
                };
                linear.to_array().map(linear_to_srgb)
            }
        };
        // Weights may stray a few 1e-4 outside 0..1 at edges (coverage uses snapped vertices,
        // weights the exact ones): keep colors in range.
        px.copy_from_slice(&[rgb[0].clamp(0.0, 1.0), rgb[1].clamp(0.0, 1.0), rgb[2].clamp(0.0, 1.0), 1.0]);
    }
    out
}

/// Material diffuse x texture x vertex color at pixel `p` of triangle `t`.
fn albedo(s: &Surface, mesh: &Mesh, p: usize, t: usize) -> [f32; 4] {
    let material = mesh.material_ids()[t] as usize;
    let mut c = mesh.materials()[material].diffuse;
    if let Some(Some(texels)) = s.texels.get(material) {
        let texel = texels[p];
        c = std::array::from_fn(|k| c[k] * texel[k]);
    }
    if let Some(col) = s.color {
        c = std::array::from_fn(|k| c[k] * col[4 * p + k]);
    }
    c
}

/// The depth image: RGBA viridis (near bright) or one gray channel plus alpha (near 0), with
/// `depth` from [`view_depth`].
pub fn depth_image(tri_id: &[i32], depth: &[f32], range: Option<(f32, f32)>, map: Colormap) -> Vec<f32> {
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let channels = if map == Colormap::Gray { 2 } else { 4 };
    let mut out = vec![0.0f32; tri_id.len() * channels];
    for (p, px) in out.chunks_exact_mut(channels).enumerate() {
        if tri_id[p] < 0 {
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
    out
}
