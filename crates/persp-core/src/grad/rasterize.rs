//! `rasterize_backward`: upstream gradients of each covered pixel's barycentrics, `z/w`, `w` and
//! barycentric derivatives to the clip-space coordinates of its triangle's corners, the
//! triangle held fixed (`docs/gradients.md`, section "Rasterize backward").
//!
//! With `P` the 3x3 matrix whose row `k` is corner `k`'s clip `(x_k, y_k, w_k)` and `f` the pixel
//! center in NDC, setup's planes are `q = P^-T f` (`q_k = b_k / w`), `S = sum q = 1/w`,
//! `b = q / S`, `z/w = z . q`, and their slopes per column and row are `q_c = P^-T f_c`,
//! `q_r = P^-T f_r` with constant `f_c = (2/W, 0, 0)`, `f_r = (0, -2/H, 0)`. The derivatives of
//! the barycentrics are the forward's (`derivatives.rs`): `d b_i / d col = (q_c,i - b_i sum q_c) / S`
//! per +1 column, and the same per +1 row (downward). Per pixel the upstream gradients become
//! `g_q`, `g_qc`, `g_qr`; since each of `q`, `q_c`, `q_r` is `P^-T` times a constant,
//! `dL/dP_kj = -sum_v v_k (P^-1 g_v)_j`, and `dL/dz_k = g_depth q_k`. `P^-1` is constant per
//! triangle, so pixels add `H_k = sum_v v_k g_v` (3 values a corner) and `g_depth q_k`; the
//! triangle's sums are multiplied by `-P^-1` once.
//!
//! Clipped triangles need nothing special: persp's barycentrics always refer to the parent
//! triangle. Pixels with `tri_id == -1` (empty, or unresolvable) contribute nothing. Buffers of
//! segments or points are refused (their primitives are edge-on triangles, which no triangle
//! pixel can have).

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fragments::{FragmentsRef, id_runs};
use crate::grad::accumulate::{Partial, per_triangle, row_units};
use crate::grad::{FirstBad, Real, check_pixels, rasterized_tri};
use crate::input::VertexIndex;
use crate::setup::WeightPlanes;
use crate::threads;

/// Upstream gradients of the fragments' planes, each per pixel in the G-buffer's row-major
/// order; `None` is all zeros. `dbary_dx` / `dbary_dy` are the gradients of the barycentrics'
/// derivatives per +1 column and per +1 row (downward), the convention of
/// [`interpolate_with_derivatives`](crate::interpolate_with_derivatives).
#[derive(Debug, Clone, Copy)]
pub struct FragmentGrads<'a, T> {
    pub bary: Option<&'a [[T; 3]]>,
    pub depth: Option<&'a [T]>,
    pub w: Option<&'a [T]>,
    pub dbary_dx: Option<&'a [[T; 3]]>,
    pub dbary_dy: Option<&'a [[T; 3]]>,
}

impl<T> Default for FragmentGrads<'_, T> {
    fn default() -> Self {
        FragmentGrads { bary: None, depth: None, w: None, dbary_dx: None, dbary_dy: None }
    }
}

/// One pixel's upstream gradients, widened to `f64`; `None` is zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct PixelGrads {
    pub bary: Option<[f64; 3]>,
    pub depth: Option<f64>,
    pub w: Option<f64>,
    pub dbary_dx: Option<[f64; 3]>,
    pub dbary_dy: Option<[f64; 3]>,
}

/// Where [`rasterize_backward`] reads the upstream gradients: [`FragmentGrads`] (the G-buffer's
/// layout) or [`GlRastGrads`](crate::gl_layout::GlRastGrads) (nvdiffrast's), read in place.
pub trait UpstreamGrads: Sync {
    /// Checks the sizes against `frags` (errors name the argument).
    fn check(&self, frags: &FragmentsRef) -> Result<()>;
    /// The gradients of the pixel at G-buffer `row` and `col` (of `height` x `width`).
    fn at(&self, row: usize, col: usize, height: usize, width: usize) -> PixelGrads;
}

impl<T: Real> UpstreamGrads for FragmentGrads<'_, T> {
    fn check(&self, frags: &FragmentsRef) -> Result<()> {
        self.bary.map_or(Ok(()), |v| check_pixels("grad_bary", v.len() * 3, 3, frags))?;
        self.depth.map_or(Ok(()), |v| check_pixels("grad_depth", v.len(), 1, frags))?;
        self.w.map_or(Ok(()), |v| check_pixels("grad_w", v.len(), 1, frags))?;
        self.dbary_dx.map_or(Ok(()), |v| check_pixels("grad_dbary_dx", v.len() * 3, 3, frags))?;
        self.dbary_dy.map_or(Ok(()), |v| check_pixels("grad_dbary_dy", v.len() * 3, 3, frags))
    }

    #[inline(always)]
    fn at(&self, row: usize, col: usize, _height: usize, width: usize) -> PixelGrads {
        let p = row * width + col;
        let load3 = |v: Option<&[[T; 3]]>| v.map(|v| v[p].map(T::to_f64));
        PixelGrads {
            bary: load3(self.bary),
            depth: self.depth.map(|v| v[p].to_f64()),
            w: self.w.map(|v| v[p].to_f64()),
            dbary_dx: load3(self.dbary_dx),
            dbary_dy: load3(self.dbary_dy),
        }
    }
}

/// The gradient of the loss with respect to every clip-space vertex coordinate `(x, y, z, w)`,
/// `pos.len()` rows, in f64. `pos` and `tri` must be the arrays `frags` were rasterized from
/// (checked against the copy the fragments keep). The same bits for every `threads`.
///
/// ```
/// use persp_core::*;
/// let pos = [[-1.0, -1.0, 0.2, 1.0], [1.0, -1.0, 0.4, 2.0], [0.0, 1.0, 0.6, 1.5]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(8, 8)?, &RasterOptions::default())?;
/// // The loss "sum of depth over covered pixels" (x, y and w move it too, through q).
/// let ones = vec![1.0f32; 64];
/// let grads = FragmentGrads { depth: Some(&ones), ..Default::default() };
/// let g = rasterize_backward(frags.view(), &pos, &tri, &grads, None)?;
/// let covered = frags.tri_id.iter().filter(|&&t| t == 0).count() as f64;
/// // dL/dz_k = sum over pixels of q_k, and sum_k w_k q_k = 1 at every pixel.
/// let weighted: f64 = g.iter().zip(&pos).map(|(g, p)| g[2] * p[3] as f64).sum();
/// assert!((weighted - covered).abs() < 1e-9);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn rasterize_backward<G: UpstreamGrads, I: VertexIndex>(
    frags: FragmentsRef,
    pos: &[[f32; 4]],
    tri: &[[I; 3]],
    grads: &G,
    threads: Option<usize>,
) -> Result<Vec<[f64; 4]>> {
    check_positions(&frags, pos)?;
    let tri = rasterized_tri(&frags, tri, pos.len())?;
    let g = grads;
    g.check(&frags)?;
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let (bad_id, not_triangle) = (FirstBad::new(), FirstBad::new());
    let width = frags.res.width();
    let per_vertex = pool.install(|| {
        let mut sums = per_triangle(12, row_units(frags.res.height()), |_, rows, partial| {
            for row in rows {
                backward_row(&frags, g, row, partial, &bad_id, &not_triangle);
            }
        });
        let triangles = frags.triangles;
        sums.values.par_chunks_mut(12).zip(&sums.ids).for_each(|(v, &t)| to_clip(&triangles.corners(t), v));
        sums.to_vertices(&tri, pos.len())
    });
    if let Some(p) = bad_id.get() {
        return Err(frags.bad_tri_id(p));
    }
    if let Some(p) = not_triangle.get() {
        return Err(Error::argument(
            "frags",
            format!(
                "pixel {p} (row {}, column {}) shows primitive {}, which is a segment or point: rasterize_backward differentiates triangles only",
                p / width,
                p % width,
                frags.tri_id[p]
            ),
        ));
    }
    Ok(per_vertex.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
}

/// `pos` must be the vertices that were rasterized (the gradient refers to them).
fn check_positions(frags: &FragmentsRef, pos: &[[f32; 4]]) -> Result<()> {
    let kept = &frags.triangles.pos;
    if pos.len() != kept.len() {
        return Err(Error::Shape {
            arg: "pos",
            expected: format!("the {} vertices that were rasterized", kept.len()),
            got: format!("{} vertices", pos.len()),
        });
    }
    if let Some(v) = pos.iter().zip(kept).position(|(a, b)| a.map(f32::to_bits) != b.map(f32::to_bits)) {
        return Err(Error::argument("pos", format!("vertex {v} is not the one the fragments were rasterized from")));
    }
    Ok(())
}

/// One triangle's data for its runs of pixels.
struct Run {
    t: u32,
    planes: WeightPlanes,
    z: [f64; 3],
    slope_sums: [f64; 2],
}

/// Adds row `row`'s pixels to `partial` (module doc); reports bad ids and non-triangle pixels.
fn backward_row<G: UpstreamGrads>(
    frags: &FragmentsRef,
    g: &G,
    row: usize,
    partial: &mut Partial,
    bad_id: &FirstBad,
    not_triangle: &FirstBad,
) {
    let (height, width) = (frags.res.height(), frags.res.width());
    let base = row * width;
    let mut cached: Option<Run> = None;
    for (t, cols) in id_runs(&frags.tri_id[base..base + width], 0..width) {
        if t == -1 {
            continue;
        }
        if t < 0 || t as usize >= frags.triangles.count() {
            bad_id.report(base + cols.start);
            continue;
        }
        let t = t as u32;
        if cached.as_ref().is_none_or(|run| run.t != t) {
            let Some(planes) = frags.triangles.planes_of(t) else {
                not_triangle.report(base + cols.start);
                continue;
            };
            let z = frags.triangles.corners(t).map(|c| c[2] as f64);
            let slope_sums = [planes.q.iter().map(|p| p.a).sum(), planes.q.iter().map(|p| p.b).sum()];
            cached = Some(Run { t, planes, z, slope_sums });
        }
        let run = cached.as_ref().expect("just cached");
        let slot = partial.slot(t);
        let row_part = run.planes.q.map(|p| p.row_part(row as f64));
        for col in cols {
            pixel(run, &g.at(row, col, height, width), col as f64, row_part, slot);
        }
    }
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// One pixel's contribution: `slot[4k..4k+3] += H_k`, `slot[4k+3] += g_depth q_k`.
#[inline(always)]
fn pixel(run: &Run, g: &PixelGrads, col: f64, row_part: [f64; 3], slot: &mut [f64]) {
    let planes = &run.planes.q;
    let q = [0, 1, 2].map(|i| planes[i].at(col, row_part[i]));
    let s = q[0] + q[1] + q[2];
    let b = q.map(|q| q / s);
    let mut g_b = g.bary.unwrap_or([0.0; 3]);
    let mut g_s = 0.0;
    // The derivative terms, per axis: d_i = (slope_i - b_i A) / S.
    let mut g_slopes = [[0.0f64; 3]; 2];
    for (axis, upstream) in [g.dbary_dx, g.dbary_dy].into_iter().enumerate() {
        let Some(g_d) = upstream else { continue };
        let slope = [0, 1, 2].map(|i| if axis == 0 { planes[i].a } else { planes[i].b });
        let a = run.slope_sums[axis];
        let d = [0, 1, 2].map(|i| (slope[i] - b[i] * a) / s);
        let g_d_b = dot(g_d, b);
        g_slopes[axis] = [0, 1, 2].map(|i| (g_d[i] - g_d_b) / s);
        for i in 0..3 {
            g_b[i] -= g_d[i] * a / s;
        }
        g_s -= dot(g_d, d) / s;
    }
    let g_b_b = dot(g_b, b);
    let mut g_q = [0, 1, 2].map(|i| (g_b[i] - g_b_b) / s + g_s);
    if let Some(g_depth) = g.depth {
        for k in 0..3 {
            g_q[k] += g_depth * run.z[k];
            slot[4 * k + 3] += g_depth * q[k];
        }
    }
    if let Some(g_w) = g.w {
        let g_w = g_w / (s * s);
        for g_q in &mut g_q {
            *g_q -= g_w;
        }
    }
    let slopes = [planes.map(|p| p.a), planes.map(|p| p.b)];
    for k in 0..3 {
        for j in 0..3 {
            slot[4 * k + j] += q[k] * g_q[j] + slopes[0][k] * g_slopes[0][j] + slopes[1][k] * g_slopes[1][j];
        }
    }
}

/// Turns a triangle's sums `[H_k (3), g_z,k]` per corner into `dL/d(x, y, z, w)_k`:
/// `dL/dP_kj = -(P^-1 H_k)_j`, with `P^-1`'s column `i` the cross product of the other two corners
/// over `det P` (setup's module doc).
fn to_clip(corners: &[[f32; 4]; 3], v: &mut [f64]) {
    let c = corners.map(|c| [c[0] as f64, c[1] as f64, c[3] as f64]);
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let rows = [cross(c[1], c[2]), cross(c[2], c[0]), cross(c[0], c[1])];
    let det = dot(c[0], rows[0]);
    for k in 0..3 {
        let h = [v[4 * k], v[4 * k + 1], v[4 * k + 2]];
        let u = [0, 1, 2].map(|j| -(rows[0][j] * h[0] + rows[1][j] * h[1] + rows[2][j] * h[2]) / det);
        let gz = v[4 * k + 3];
        v[4 * k..4 * k + 4].copy_from_slice(&[u[0], u[1], gz, u[2]]);
    }
}
