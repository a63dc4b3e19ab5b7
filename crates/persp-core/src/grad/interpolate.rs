//! `interpolate_backward`: upstream gradients of interpolated values (and of their screen-space
//! derivatives) to the attributes and to the barycentrics (and their derivatives), which
//! [`rasterize_backward`](crate::rasterize_backward) takes (`docs/gradients.md`, section
//! "Interpolate backward").
//!
//! | mode | `grad_attr[i_k]` gets, per pixel | `grad_bary_k` |
//! |------|------|------|
//! | `Perspective` | `b_k g_out + (d b_k/d col) g_dx + (d b_k/d row) g_dy` | `A_k . g_out` |
//! | `Affine`, unclipped triangle | `lambda_k g_out`, `lambda_k = b_k w_k / D`, `D = sum_j b_j w_j` | `w_k (A_k . g_out - sum_j lambda_j A_j . g_out) / D` |
//! | `Flat` | corner 0: `g_out` | 0 |
//!
//! and `grad_dbary_dx_k = A_k . g_dx`, `grad_dbary_dy_k = A_k . g_dy` (perspective). `b` is the
//! fragments' `bary` (what the forward blended), the weight derivatives the forward's
//! ([`perspective_gradients`]). Not implemented (an [`Error::Unsupported`]): affine mode on a
//! near- or far-clipped triangle (its weights follow the clipped polygon), and derivative
//! gradients in affine mode. Flat mode has no derivatives (the forward's are 0), so derivative
//! gradients add nothing there.

use std::ops::Range;

use crate::derivatives::perspective_gradients;
use crate::error::{Error, Result};
use crate::fragments::{FragmentsRef, id_runs};
use crate::gl_layout::RowOrder;
use crate::grad::accumulate::{Partial, UNIT_ROWS, per_triangle, row_units};
use crate::grad::{FirstBad, Real, check_pixels};
use crate::input::VertexIndex;
use crate::interpolate::InterpMode;
use crate::setup::WeightPlanes;
use crate::threads;

/// Upstream gradients of `interpolate`'s `(H, W, C)` outputs, row-major.
#[derive(Debug, Clone, Copy)]
pub struct InterpolateGrads<'a, T> {
    pub out: &'a [T],
    /// Of the derivatives per +1 column.
    pub d_dx: Option<&'a [T]>,
    /// Of the derivatives per +1 row (downward).
    pub d_dy: Option<&'a [T]>,
    /// The order of these images' rows (bottom-up: nvdiffrast's layout, read in place).
    pub rows: RowOrder,
}

/// What `interpolate_backward` gives, in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct InterpolatedGrads {
    /// `(N, C)` row-major, like the attributes.
    pub attr: Vec<f64>,
    /// `(H, W, 3)`: the gradient of the fragments' barycentrics.
    pub bary: Vec<[f64; 3]>,
    /// `(H, W, 3)`: of the barycentrics' derivatives per +1 column, when `d_dx` was given.
    pub dbary_dx: Option<Vec<[f64; 3]>>,
    /// Per +1 row (downward), when `d_dy` was given.
    pub dbary_dy: Option<Vec<[f64; 3]>>,
}

/// The gradients of `interpolate(frags, tri, attr, mode)` (and of its derivatives) with respect
/// to `attr` (`channels` per vertex) and the barycentrics (module doc). The same bits for every
/// `threads`.
pub fn interpolate_backward<T: Real, I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: &[T],
    channels: usize,
    mode: InterpMode,
    grads: &InterpolateGrads<T>,
    threads: Option<usize>,
) -> Result<InterpolatedGrads> {
    if channels == 0 || !attr.len().is_multiple_of(channels) {
        return Err(Error::Shape {
            arg: "attr",
            expected: "an (N, C) array with C >= 1".into(),
            got: format!("{} values in rows of {channels}", attr.len()),
        });
    }
    let vertices = attr.len() / channels;
    let tri = frags.rasterized_triangles("attr", tri, vertices)?;
    check_pixels("grad_out", grads.out.len(), channels, &frags)?;
    grads.d_dx.map_or(Ok(()), |v| check_pixels("grad_d_dx", v.len(), channels, &frags))?;
    grads.d_dy.map_or(Ok(()), |v| check_pixels("grad_d_dy", v.len(), channels, &frags))?;
    if mode == InterpMode::Affine && (grads.d_dx.is_some() || grads.d_dy.is_some()) {
        return Err(Error::Unsupported { arg: "grad_d_dx", msg: "derivative gradients in affine mode are not implemented".into() });
    }
    let n = frags.res.pixels();
    let width = frags.res.width();
    let mut g_bary = vec![[0.0f64; 3]; n];
    let mut g_dx = grads.d_dx.map(|_| vec![[0.0f64; 3]; n]);
    let mut g_dy = grads.d_dy.map(|_| vec![[0.0f64; 3]; n]);
    let band = UNIT_ROWS * width;
    let mut dx_bands = g_dx.as_mut().map(|v| v.chunks_mut(band));
    let mut dy_bands = g_dy.as_mut().map(|v| v.chunks_mut(band));
    let units: Vec<Unit> = row_units(frags.res.height())
        .into_iter()
        .zip(g_bary.chunks_mut(band))
        .map(|(rows, bary)| Unit {
            rows,
            bary,
            dx: dx_bands.as_mut().and_then(Iterator::next),
            dy: dy_bands.as_mut().and_then(Iterator::next),
        })
        .collect();
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let (bad_id, clipped) = (FirstBad::new(), FirstBad::new());
    let pass = Pass { frags, tri: &tri, attr, channels, mode, grads, bad_id: &bad_id, clipped: &clipped };
    let attr_grad = pool.install(|| {
        let sums = per_triangle(3 * channels, units, |_, unit, partial| pass.unit(unit, partial));
        sums.to_vertices(&tri, vertices)
    });
    if let Some(p) = bad_id.get() {
        return Err(frags.bad_tri_id(p));
    }
    if let Some(p) = clipped.get() {
        return Err(Error::Unsupported {
            arg: "mode",
            msg: format!(
                "the gradient of affine interpolation over a near- or far-clipped triangle is not implemented (pixel {p}, triangle {})",
                frags.tri_id[p]
            ),
        });
    }
    Ok(InterpolatedGrads { attr: attr_grad, bary: g_bary, dbary_dx: g_dx, dbary_dy: g_dy })
}

/// A work unit: its rows and its bands of the per-pixel outputs.
struct Unit<'a> {
    rows: Range<usize>,
    bary: &'a mut [[f64; 3]],
    dx: Option<&'a mut [[f64; 3]]>,
    dy: Option<&'a mut [[f64; 3]]>,
}

struct Pass<'a, T> {
    frags: FragmentsRef<'a>,
    tri: &'a [[u32; 3]],
    attr: &'a [T],
    channels: usize,
    mode: InterpMode,
    grads: &'a InterpolateGrads<'a, T>,
    bad_id: &'a FirstBad,
    clipped: &'a FirstBad,
}

impl<T: Real> Pass<'_, T> {
    fn unit(&self, mut unit: Unit, partial: &mut Partial) {
        let (height, width, c) = (self.frags.res.height(), self.frags.res.width(), self.channels);
        let first = unit.rows.start * width;
        // The run's three corners' attributes, as f64, gathered once per run of pixels.
        let mut corner_attr = vec![0.0f64; 3 * c];
        for row in unit.rows.clone() {
            let base = row * width;
            let upstream_base = self.grads.rows.row(row, height) * width;
            let mut planes: Option<(u32, Option<WeightPlanes>)> = None;
            for (t, cols) in id_runs(&self.frags.tri_id[base..base + width], 0..width) {
                if t == -1 {
                    continue;
                }
                if t < 0 || t as usize >= self.tri.len() {
                    self.bad_id.report(base + cols.start);
                    continue;
                }
                let t = t as u32;
                if self.mode == InterpMode::Affine && !self.frags.triangles.affine_pieces_of(t).is_empty() {
                    self.clipped.report(base + cols.start);
                    continue;
                }
                for (k, &v) in self.tri[t as usize].iter().enumerate() {
                    for (dst, a) in corner_attr[k * c..(k + 1) * c].iter_mut().zip(&self.attr[v as usize * c..][..c]) {
                        *dst = a.to_f64();
                    }
                }
                let slot = partial.slot(t);
                let derivatives = self.mode == InterpMode::Perspective && (self.grads.d_dx.is_some() || self.grads.d_dy.is_some());
                if derivatives && planes.is_none_or(|(last, _)| last != t) {
                    planes = Some((t, self.frags.triangles.planes_of(t)));
                }
                let vertex_w = if self.mode == InterpMode::Affine { self.frags.triangles.vertex_w(t).map(f64::from) } else { [0.0; 3] };
                for col in cols {
                    let (p, q) = (base + col, upstream_base + col);
                    let g = &self.grads.out[q * c..][..c];
                    let a_dot = |g: &[T]| corner_dots(&corner_attr, g);
                    match self.mode {
                        InterpMode::Flat => add_scaled(&mut slot[..c], 1.0, g),
                        InterpMode::Perspective => {
                            let b = self.frags.bary[p].map(f64::from);
                            for k in 0..3 {
                                add_scaled(&mut slot[k * c..(k + 1) * c], b[k], g);
                            }
                            unit.bary[p - first] = a_dot(g);
                        }
                        InterpMode::Affine => {
                            let b = self.frags.bary[p].map(f64::from);
                            let bw = [0, 1, 2].map(|k| b[k] * vertex_w[k]);
                            let d = bw[0] + bw[1] + bw[2];
                            let lambda = bw.map(|v| v / d);
                            for k in 0..3 {
                                add_scaled(&mut slot[k * c..(k + 1) * c], lambda[k], g);
                            }
                            let g_lambda = a_dot(g);
                            let mean = lambda[0] * g_lambda[0] + lambda[1] * g_lambda[1] + lambda[2] * g_lambda[2];
                            unit.bary[p - first] = [0, 1, 2].map(|k| vertex_w[k] * (g_lambda[k] - mean) / d);
                        }
                    }
                    let Some((_, Some(planes))) = planes.as_ref().filter(|_| derivatives) else { continue };
                    let wg = perspective_gradients(planes, row, col);
                    if let (Some(gdx), Some(dst)) = (self.grads.d_dx, unit.dx.as_deref_mut()) {
                        let g = &gdx[q * c..][..c];
                        for k in 0..3 {
                            add_scaled(&mut slot[k * c..(k + 1) * c], wg.dx[k], g);
                        }
                        dst[p - first] = a_dot(g);
                    }
                    if let (Some(gdy), Some(dst)) = (self.grads.d_dy, unit.dy.as_deref_mut()) {
                        let g = &gdy[q * c..][..c];
                        for k in 0..3 {
                            add_scaled(&mut slot[k * c..(k + 1) * c], wg.dy[k], g);
                        }
                        dst[p - first] = a_dot(g);
                    }
                }
            }
        }
    }
}

/// `A_k . g` per corner `k`, from the corners' attributes laid out corner after corner.
#[inline(always)]
fn corner_dots<T: Real>(corner_attr: &[f64], g: &[T]) -> [f64; 3] {
    let c = g.len();
    let dot = |k: usize| corner_attr[k * c..(k + 1) * c].iter().zip(g).map(|(a, g)| a * g.to_f64()).sum::<f64>();
    [dot(0), dot(1), dot(2)]
}

#[inline(always)]
fn add_scaled<T: Real>(dst: &mut [f64], s: f64, g: &[T]) {
    for (d, g) in dst.iter_mut().zip(g) {
        *d += s * g.to_f64();
    }
}
