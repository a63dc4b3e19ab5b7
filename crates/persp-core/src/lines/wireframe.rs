//! **Wireframes**: a mesh's edges drawn over its own G-buffer, for `persp render --wireframe`.
//!
//! An edge pixel's center lies up to half the line width off the edge, where the surface is at a
//! different depth than the edge point it stands for (its nearest point on the edge). Within one
//! triangle the difference is at most `|grad(z/w)| * width / 2 <= sqrt(2) m width / 2`, with `m =
//! max(|d(z/w)/dx|, |d(z/w)/dy|)` that triangle's depth slope per pixel (constant: `z/w` is
//! linear in screen space). So the existing pixels get that slope-scaled bias (as OpenGL's
//! `glPolygonOffset` factor), plus [`ROUNDING_BIAS`] for the f32 rounding of stored depths, plus
//! `opts.depth_bias`: an edge on the surface stays visible, an edge behind another surface stays
//! hidden.

use std::f64::consts::SQRT_2;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fixed::ONE_PIXEL;
use crate::fragments::{GBufferMut, TriangleData};
use crate::input::{ClipMesh, Resolution};

use super::{ClipSegments, LineOptions, draw_segments};
use crate::pipeline::{Over, Target};

/// Bias (NDC depth) that covers the rounding of stored depths to f32: 16 ulps at depth 1.
pub const ROUNDING_BIAS: f64 = 16.0 * f32::EPSILON as f64;

/// The distinct edges of `tri`, each once (as first met: `[i, j]` from the triangle's corners in
/// order), in the order they are first met. Degenerate edges (`i == j`) are left out. Sorted on
/// the current rayon pool (call it inside a pool's `install`).
///
/// ```
/// use persp_core::lines::mesh_edges;
/// // Two triangles sharing the edge 1-2: five edges.
/// assert_eq!(mesh_edges(&[[0, 1, 2], [2, 1, 3]]), vec![[0, 1], [1, 2], [2, 0], [1, 3], [3, 2]]);
/// ```
pub fn mesh_edges(tri: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut keyed: Vec<(u64, usize)> = tri
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .enumerate()
        .filter(|(_, [i, j])| i != j)
        .map(|(order, [i, j])| ((u64::from(i.min(j)) << 32) | u64::from(i.max(j)), order))
        .collect();
    keyed.par_sort_unstable();
    keyed.dedup_by_key(|(key, _)| *key);
    keyed.par_sort_unstable_by_key(|&(_, order)| order);
    keyed
        .into_iter()
        .map(|(_, order)| {
            let t = tri[order / 3];
            let k = order % 3;
            [t[k], t[(k + 1) % 3]]
        })
        .collect()
}

/// Draws the edges of `mesh` over its own rasterization (planes `out` and data `prims`, before
/// any other drawing over them): edge pixels get ids `T + e` for edge `e` of [`mesh_edges`] (`T`
/// = the mesh's triangle count), so `tri_id >= T` marks the wireframe. Shade the triangles first,
/// then paint the pixels with `tri_id >= T`.
///
/// ```
/// use persp_core::{ClipMesh, RasterOptions, Resolution, rasterize, lines::*};
/// // A tilted quad, seen in perspective.
/// let pos = [[-0.8, -0.8, 0.2, 1.0], [0.8, -0.8, 0.9, 2.0], [0.8, 0.8, 0.9, 2.0], [-0.8, 0.8, 0.2, 1.0]];
/// let tri = [[0u32, 1, 2], [0, 2, 3]];
/// let mesh = ClipMesh::new(&pos, &tri)?;
/// let res = Resolution::new(32, 32)?;
/// let mut frags = rasterize(&mesh, res, &RasterOptions::default())?;
/// let (out, prims) = frags.split_mut();
/// draw_wireframe(&mesh, res, &LineOptions::default(), out, prims)?;
/// let wire = frags.tri_id.iter().filter(|&&t| t >= 2).count();
/// assert!(wire > 60); // the outline and the diagonal
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn draw_wireframe(mesh: &ClipMesh, res: Resolution, opts: &LineOptions, out: GBufferMut, prims: &mut TriangleData) -> Result<()> {
    let triangles = mesh.triangles().len();
    if prims.count() != triangles {
        return Err(Error::Shape {
            arg: "frags",
            expected: format!("the fragments of this mesh's {triangles} triangles"),
            got: format!("fragments of {} primitives", prims.count()),
        });
    }
    let reach = SQRT_2 * (opts.width.max(1.0) / 2.0 + 1.0 / ONE_PIXEL as f64);
    let (segs, per_id) = crate::threads::pool(crate::threads::thread_count(opts.threads)?)?.install(|| {
        let segs = ClipSegments { pos: mesh.positions(), seg: mesh_edges(mesh.triangles()) };
        let per_id: Vec<f64> = (0..triangles)
            .into_par_iter()
            .map(|t| {
                let Some(planes) = prims.planes_of(t as u32) else { return 0.0 };
                let z = mesh.triangles()[t].map(|v| f64::from(mesh.positions()[v as usize][2]));
                // z/w = sum_i z_i q_i: its slopes per column and per row.
                let dz_dcol: f64 = (0..3).map(|i| z[i] * planes.q[i].a).sum();
                let dz_drow: f64 = (0..3).map(|i| z[i] * planes.q[i].b).sum();
                reach * dz_dcol.abs().max(dz_drow.abs())
            })
            .collect();
        (segs, per_id)
    });
    let over = Over { bias: opts.depth_bias + ROUNDING_BIAS, per_id: &per_id };
    draw_segments(&segs, res, opts, out, Target::Over(over), triangles)?.append_to(prims, mesh.positions());
    Ok(())
}
