//! Concatenates the parts of a file (OBJ objects, glTF primitives) into one [`Mesh`].
//!
//! Parts may differ in which attributes they carry; when some part has an attribute, the others
//! get a neutral fill so that every vertex has it: area-weighted normals computed from the part's
//! triangles, `uv = (0, 0)`, color = opaque white (which leaves the material color unchanged).

use crate::error::Result;
use crate::mesh::{Material, Mesh, MeshData, vertex_normals};

/// One part, with indices local to its own vertices.
#[derive(Debug, Default)]
pub(crate) struct Part {
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    pub colors: Option<Vec<[f32; 4]>>,
    pub triangles: Vec<[u32; 3]>,
    pub material: u32,
}

/// Joins `parts` into one mesh using `materials` (indexed by `Part::material`).
pub(crate) fn merge(parts: Vec<Part>, materials: Vec<Material>) -> Result<Mesh> {
    let any_normals = parts.iter().any(|p| p.normals.is_some());
    let any_uvs = parts.iter().any(|p| p.uvs.is_some());
    let any_colors = parts.iter().any(|p| p.colors.is_some());
    let mut data = MeshData { materials, ..Default::default() };
    let (mut normals, mut uvs, mut colors) = (Vec::new(), Vec::new(), Vec::new());
    for part in parts {
        let offset = data.positions.len() as u32;
        let n = part.positions.len();
        if any_normals {
            normals.extend(part.normals.unwrap_or_else(|| vertex_normals(&part.positions, &part.triangles)));
        }
        if any_uvs {
            uvs.extend(part.uvs.unwrap_or_else(|| vec![[0.0; 2]; n]));
        }
        if any_colors {
            colors.extend(part.colors.unwrap_or_else(|| vec![[1.0; 4]; n]));
        }
        data.positions.extend(part.positions);
        data.material_ids.extend(std::iter::repeat_n(part.material, part.triangles.len()));
        data.triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + offset)));
    }
    data.normals = any_normals.then_some(normals);
    data.uvs = any_uvs.then_some(uvs);
    data.colors = any_colors.then_some(colors);
    Mesh::new(data)
}

/// Splits a polygon into a fan of triangles around its first corner (how OBJ and PLY readers,
/// trimesh among them, triangulate; exact for convex polygons).
pub(crate) fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..polygon.len().saturating_sub(1) {
        out.push([polygon[0], polygon[k], polygon[k + 1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_offsets_indices_and_fills_missing_attributes() {
        let tri = || vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let a = Part { positions: tri(), uvs: Some(vec![[0.5, 0.5]; 3]), triangles: vec![[0, 1, 2]], ..Default::default() };
        let b = Part {
            positions: tri(),
            normals: Some(vec![[1.0, 0.0, 0.0]; 3]),
            triangles: vec![[0, 2, 1]],
            material: 1,
            ..Default::default()
        };
        let mesh = merge(vec![a, b], vec![Material::default(), Material::default()]).unwrap();
        assert_eq!(mesh.triangles(), &[[0, 1, 2], [3, 5, 4]]);
        assert_eq!(mesh.material_ids(), &[0, 1]);
        assert_eq!(mesh.uvs().unwrap()[3], [0.0, 0.0]);
        assert_eq!(mesh.normals().unwrap()[0], [0.0, 0.0, 1.0]);
        assert_eq!(mesh.normals().unwrap()[3], [1.0, 0.0, 0.0]);
        assert!(mesh.colors().is_none());
    }

    #[test]
    fn fan_triangulates_polygons() {
        let mut out = Vec::new();
        fan(&[4, 5, 6, 7, 8], &mut out);
        assert_eq!(out, vec![[4, 5, 6], [4, 6, 7], [4, 7, 8]]);
        fan(&[1, 2], &mut out);
        assert_eq!(out.len(), 3);
    }
}
