//! The one mesh type every loader produces and every renderer consumes.
//!
//! Conventions (the same for every file format, converted at load time):
//! - `uvs` have their origin at the **top-left** of the texture, `v` growing down the image
//!   (glTF's convention and `persp_core::texture`'s; OBJ's and PLY's bottom-left `v` is flipped
//!   on load), so a mesh's uvs index its textures with no further flip;
//! - material and vertex colors are linear-light RGBA in `0..=1` (glTF's rule); texture images
//!   are sRGB-encoded color (decoded when sampled, `shade`'s module doc);
//! - front faces are counter-clockwise seen from outside (glTF nodes with a mirroring transform
//!   get their triangles reversed to keep this).

use std::path::PathBuf;
use std::sync::Arc;

use persp_core::Error;

use crate::error::Result;

/// An RGBA8 image as decoded from its file; row 0 is the top of the image. RGB is sRGB-encoded
/// color, alpha linear coverage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// `width * height` texels, row-major.
    pub texels: Vec<[u8; 4]>,
}

/// A surface's look: a diffuse color, optionally modulated by a texture.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    /// OBJ `Kd` with `d` as alpha, glTF `baseColorFactor`: linear RGBA in `0..=1`.
    pub diffuse: [f32; 4],
    /// Where the file says the diffuse texture is (resolved against the file that names it).
    pub texture_path: Option<PathBuf>,
    /// The decoded texture; `None` when there is no path or it could not be read (the loader
    /// then reported a warning, and shading falls back to `diffuse`).
    pub texture: Option<Arc<Texture>>,
}

impl Default for Material {
    /// Light grey, untextured: what a mesh without materials is shaded with.
    fn default() -> Self {
        Material { name: "default".into(), diffuse: [0.8, 0.8, 0.8, 1.0], texture_path: None, texture: None }
    }
}

/// The parts of a mesh, unchecked; [`Mesh::new`] checks them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshData {
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    pub colors: Option<Vec<[f32; 4]>>,
    pub triangles: Vec<[u32; 3]>,
    /// One per triangle; empty means every triangle uses material 0.
    pub material_ids: Vec<u32>,
    /// Empty means one [`Material::default`].
    pub materials: Vec<Material>,
}

/// A triangle mesh with per-vertex attributes and per-triangle materials.
///
/// # Guarantees
/// - every position is finite;
/// - `normals`, `uvs` and `colors`, where present, have one row per position;
/// - every triangle index is `< positions.len()`;
/// - `material_ids` has one entry per triangle, each `< materials.len()`, and `materials` is
///   never empty.
///
/// ```
/// use persp_io::{Mesh, MeshData};
/// let mesh = Mesh::new(MeshData {
///     positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
///     triangles: vec![[0, 1, 2]],
///     ..Default::default()
/// }).unwrap();
/// assert_eq!(mesh.material_ids(), &[0]);
/// assert_eq!(mesh.materials().len(), 1);
/// let bad = MeshData { positions: vec![[0.0; 3]], triangles: vec![[0, 0, 1]], ..Default::default() };
/// assert!(Mesh::new(bad).unwrap_err().to_string().contains("triangle 0 refers to vertex 1"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    data: MeshData,
}

impl Mesh {
    pub fn new(mut data: MeshData) -> Result<Mesh> {
        let n = data.positions.len();
        if let Some(index) = data.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(Error::NonFinite { arg: "positions", what: "vertex", index, value: format!("{:?}", data.positions[index]) }.into());
        }
        check_rows("normals", data.normals.as_ref().map(Vec::len), n)?;
        check_rows("uvs", data.uvs.as_ref().map(Vec::len), n)?;
        check_rows("colors", data.colors.as_ref().map(Vec::len), n)?;
        data.triangles = persp_core::input::validate_indices("triangles", "triangle", &data.triangles, n)?;
        if data.materials.is_empty() {
            data.materials.push(Material::default());
        }
        if data.material_ids.is_empty() {
            data.material_ids = vec![0; data.triangles.len()];
        }
        check_rows("material_ids", Some(data.material_ids.len()), data.triangles.len())?;
        let count = data.materials.len();
        if let Some(t) = data.material_ids.iter().position(|&m| m as usize >= count) {
            let msg = format!("triangle {t} uses material {}, but there are {count} materials", data.material_ids[t]);
            return Err(Error::Argument { arg: "material_ids", msg }.into());
        }
        Ok(Mesh { data })
    }

    pub fn positions(&self) -> &[[f32; 3]] {
        &self.data.positions
    }
    pub fn normals(&self) -> Option<&[[f32; 3]]> {
        self.data.normals.as_deref()
    }
    pub fn uvs(&self) -> Option<&[[f32; 2]]> {
        self.data.uvs.as_deref()
    }
    pub fn colors(&self) -> Option<&[[f32; 4]]> {
        self.data.colors.as_deref()
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.data.triangles
    }
    pub fn material_ids(&self) -> &[u32] {
        &self.data.material_ids
    }
    pub fn materials(&self) -> &[Material] {
        &self.data.materials
    }
    pub fn into_data(self) -> MeshData {
        self.data
    }

    /// The axis-aligned bounds `(min, max)` of the positions, `None` for no vertices.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.data.positions.first()?;
        Some(
            self.data
                .positions
                .iter()
                .fold((first, first), |(lo, hi), p| (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))),
        )
    }

    /// A sphere holding every vertex: centered on the bounds, radius to the farthest vertex
    /// (at most `sqrt(3)/2` of the bounds' diagonal larger than the smallest sphere; good enough
    /// for framing). `None` for no vertices.
    pub fn bounding_sphere(&self) -> Option<([f64; 3], f64)> {
        let (lo, hi) = self.bounds()?;
        let center: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] as f64 + hi[k] as f64));
        let radius =
            self.data.positions.iter().map(|p| (0..3).map(|k| (p[k] as f64 - center[k]).powi(2)).sum::<f64>()).fold(0.0, f64::max).sqrt();
        Some((center, radius))
    }
}

fn check_rows(arg: &'static str, rows: Option<usize>, expected: usize) -> Result<()> {
    match rows {
        Some(got) if got != expected => Err(Error::Shape {
            arg,
            expected: format!("{expected} rows (one per {})", if arg == "material_ids" { "triangle" } else { "vertex" }),
            got: format!("{got} rows"),
        }
        .into()),
        _ => Ok(()),
    }
}

/// The unit normal of triangle `(a, b, c)`, counter-clockwise front, computed in f64; zero for a
/// degenerate triangle.
pub fn face_normal(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [f32; 3] {
    normalize(cross_f64(a, b, c))
}

/// Area-weighted vertex normals (the sum of the un-normalized face normals around each vertex),
/// for mesh parts that have none when others do. An isolated vertex gets zero.
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sum = vec![[0.0f64; 3]; positions.len()];
    for t in triangles {
        let n = cross_f64(positions[t[0] as usize], positions[t[1] as usize], positions[t[2] as usize]);
        for &v in t {
            for k in 0..3 {
                sum[v as usize][k] += n[k];
            }
        }
    }
    sum.into_iter().map(normalize).collect()
}

/// `(b - a) x (c - a)` in f64: twice the area times the unit normal.
fn cross_f64(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [f64; 3] {
    let u: [f64; 3] = std::array::from_fn(|k| b[k] as f64 - a[k] as f64);
    let v: [f64; 3] = std::array::from_fn(|k| c[k] as f64 - a[k] as f64);
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

fn normalize(n: [f64; 3]) -> [f32; 3] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 { n.map(|c| (c / len) as f32) } else { [0.0; 3] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_normal_is_ccw_right_handed() {
        assert_eq!(face_normal([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(face_normal([0.0; 3], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]), [0.0, 0.0, -1.0]);
        assert_eq!(face_normal([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]), [0.0; 3]);
    }

    #[test]
    fn vertex_normals_weight_by_area() {
        // Two triangles sharing vertex 0: a big one facing +z, a small one facing +x.
        let p = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let n = vertex_normals(&p, &[[0, 1, 2], [0, 3, 4]]);
        // weights 4 (area 2, doubled) and 1: (1, 0, 4) / sqrt(17)
        let s = 17f32.sqrt();
        for (got, want) in n[0].iter().zip([1.0 / s, 0.0, 4.0 / s]) {
            assert!((got - want).abs() < 1e-6);
        }
    }

    #[test]
    fn new_rejects_bad_parts() {
        let base = || MeshData { positions: vec![[0.0; 3]; 3], triangles: vec![[0, 1, 2]], ..Default::default() };
        let err = |d: MeshData| Mesh::new(d).unwrap_err().to_string();
        assert!(err(MeshData { normals: Some(vec![[0.0; 3]; 2]), ..base() }).contains("normals: expected 3 rows"));
        assert!(
            err(MeshData { material_ids: vec![1], ..base() })
                .contains("material_ids: triangle 0 uses material 1, but there are 1 materials")
        );
        let mut nan = base();
        nan.positions[2][1] = f32::NAN;
        assert!(err(nan).contains("positions: vertex 2 is not finite"));
        assert!(err(MeshData { material_ids: vec![0, 0], ..base() }).contains("material_ids: expected 1 rows"));
    }
}
