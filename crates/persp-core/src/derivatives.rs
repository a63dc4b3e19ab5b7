//! Screen-space derivatives of interpolated attributes, **analytic** (no finite differences).
//!
//! Takes the G-buffer and the per-triangle data of [`TriangleData`]; gives, per pixel, the
//! derivatives of the interpolation weights (and so of any attribute) along the image axes.
//!
//! ## Sign convention
//! | name | meaning |
//! |------|---------|
//! | `d_dx` | change per +1 pixel **column** (to the right) |
//! | `d_dy` | change per +1 pixel **row** (downward: image y, row 0 on top) |
//!
//! GLSL's `dFdx` equals `d_dx`; its `dFdy` is `-d_dy` where window y points up. Level-of-detail
//! selection only uses lengths, so it is unaffected.
//!
//! ## The math
//! Setup's planes give `q_i = b_i / w` linear in pixel indices, `q_i = a_i col + c_i row + k_i`
//! (paper eq. 16, numerator), and `S = sum_j q_j = 1/w` (eq. 12). With `b_i = q_i / S`, the
//! quotient rule gives
//!
//! `d b_i / d col = (a_i S - q_i A) / S^2 = w (a_i - b_i A)`, with `A = sum_j a_j`,
//!
//! and the same with the row slopes `c_i` for `d / d row`. Then `d attr / dx = sum_i (d b_i / dx)
//! attr_i`. Everything is evaluated in f64 from the planes, then rounded once to f32.
//!
//! - `Affine`: the screen-space weights `lambda_i = w_i q_i` (because `sum_j w_j q_j = 1`, the
//!   last row of the corner matrix) are linear, so their slopes `w_i a_i`, `w_i c_i` are constant
//!   per triangle. On a near- or far-clipped triangle they are constant per clipped piece (the
//!   piece whose screen triangle contains the pixel center, picked by the same rule as
//!   `interpolate`).
//! - `Flat`: zero.
//! - Empty pixels: zero.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fragments::{FragmentsRef, PlaneCache, TriangleData};
use crate::input::{VertexIndex, validate_indices};
use crate::interpolate::{Attributes, InterpMode, interpolate, interpolate_into};
use crate::setup::{ClippedPiece, WeightPlanes};
use crate::threads::{self, Execution};

/// The derivatives of one pixel's three interpolation weights (see the module doc for signs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WeightGradients {
    /// `d weight_k / d col`: per pixel to the right.
    pub dx: [f64; 3],
    /// `d weight_k / d row`: per pixel downward.
    pub dy: [f64; 3],
}

impl WeightGradients {
    /// The derivatives `(d/dx, d/dy)` of an attribute channel whose values at the triangle's
    /// corners are `a`: `sum_k (d weight_k) a_k` in f64, rounded once to f32.
    #[inline(always)]
    pub fn apply(&self, a: [f64; 3]) -> (f32, f32) {
        let (dx, dy) = (self.dx, self.dy);
        ((dx[0] * a[0] + dx[1] * a[1] + dx[2] * a[2]) as f32, (dy[0] * a[0] + dy[1] * a[1] + dy[2] * a[2]) as f32)
    }
}

/// Perspective-correct weight derivatives at pixel `(row, col)` from its triangle's planes.
#[inline]
pub fn perspective_gradients(planes: &WeightPlanes, row: usize, col: usize) -> WeightGradients {
    let (r, c) = (row as f64, col as f64);
    let q = planes.q.map(|p| p.at(c, p.row_part(r)));
    let w = 1.0 / (q[0] + q[1] + q[2]);
    let b = q.map(|q| q * w);
    let sum_a: f64 = planes.q.iter().map(|p| p.a).sum();
    let sum_c: f64 = planes.q.iter().map(|p| p.b).sum();
    WeightGradients { dx: [0, 1, 2].map(|i| w * (planes.q[i].a - b[i] * sum_a)), dy: [0, 1, 2].map(|i| w * (planes.q[i].b - b[i] * sum_c)) }
}

/// The perspective-correct derivatives of a two-channel attribute whose corner values are
/// `(a[k], b[k])`, at the pixels `cols` of row `row`: `dx[i] = [da/dx, db/dx]` and `dy[i] =
/// [da/dy, db/dy]` of pixel `cols.start + i`, as [`perspective_gradients`] then
/// [`WeightGradients::apply`] give them. A loop of its own over one triangle's pixels, apart
/// from the loop that blends the coordinates: alone, its iterations are independent and
/// overlap, where inside that loop they would lengthen each pixel's chain of dependent work.
#[inline(always)]
pub(crate) fn perspective_pair_gradients(
    planes: &WeightPlanes,
    row: usize,
    cols: std::ops::Range<usize>,
    a: [f64; 3],
    b: [f64; 3],
    dx: &mut [[f32; 2]],
    dy: &mut [[f32; 2]],
) {
    for ((col, dx), dy) in cols.zip(dx).zip(dy) {
        let g = perspective_gradients(planes, row, col);
        let ((ax, ay), (bx, by)) = (g.apply(a), g.apply(b));
        (*dx, *dy) = ([ax, bx], [ay, by]);
    }
}

/// Screen-space (affine) weight derivatives at pixel `(row, col)` of triangle `t`, whose weight
/// planes are `planes`.
pub fn affine_gradients(triangles: &TriangleData, planes: &WeightPlanes, t: u32, row: usize, col: usize) -> WeightGradients {
    let pieces = triangles.affine_pieces_of(t);
    if pieces.is_empty() {
        let w = triangles.vertex_w(t).map(f64::from);
        return WeightGradients { dx: [0, 1, 2].map(|i| w[i] * planes.q[i].a), dy: [0, 1, 2].map(|i| w[i] * planes.q[i].b) };
    }
    let (piece, _) = ClippedPiece::containing(pieces, [col as f64 + 0.5, row as f64 + 0.5]);
    let (lx, ly) = screen_barycentric_slopes(piece);
    let mut g = WeightGradients::default();
    for k in 0..3 {
        for i in 0..3 {
            g.dx[i] += lx[k] * piece.bary[k][i];
            g.dy[i] += ly[k] * piece.bary[k][i];
        }
    }
    g
}

/// The weight derivatives of pixel `(row, col)`, covered by triangle `t` whose weight planes are
/// `planes` (`TriangleData::planes_of`; `None` for an edge-on triangle, which covers nothing).
#[inline]
pub fn weight_gradients(
    triangles: &TriangleData,
    planes: Option<&WeightPlanes>,
    t: u32,
    row: usize,
    col: usize,
    mode: InterpMode,
) -> WeightGradients {
    match (mode, planes) {
        (InterpMode::Flat, _) | (_, None) => WeightGradients::default(),
        (InterpMode::Perspective, Some(planes)) => perspective_gradients(planes, row, col),
        (InterpMode::Affine, Some(planes)) => affine_gradients(triangles, planes, t, row, col),
    }
}

/// The constant slopes of a piece's screen barycentrics `l_k` along pixel x and y.
fn screen_barycentric_slopes(piece: &ClippedPiece) -> ([f64; 3], [f64; 3]) {
    let [a, b, c] = piece.pixel;
    let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    let l1 = [(c[1] - a[1]) / area, -(c[0] - a[0]) / area];
    let l2 = [-(b[1] - a[1]) / area, (b[0] - a[0]) / area];
    ([-l1[0] - l2[0], l1[0], l2[0]], [-l1[1] - l2[1], l1[1], l2[1]])
}

/// Interpolated values and their screen-space derivatives, each `(H, W, C)` row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Interpolated {
    pub values: Vec<f32>,
    /// Per +1 pixel column.
    pub d_dx: Vec<f32>,
    /// Per +1 pixel row (downward).
    pub d_dy: Vec<f32>,
}

/// [`interpolate`] plus the analytic derivatives of the result (module doc).
///
/// ```
/// use persp_core::*;
/// // A plane receding from the camera: u = 0 at the near edge, 1 at the far edge.
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [4.0, 4.0, 0.9, 4.0], [-4.0, 4.0, 0.9, 4.0]];
/// let tri = [[0u32, 1, 2], [0, 2, 3]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(16, 16)?, &RasterOptions::default())?;
/// let u = Attributes::new(&[0.0, 0.0, 1.0, 1.0], 1)?;
/// let out = interpolate_with_derivatives(frags.view(), &tri, u, InterpMode::Perspective, None)?;
/// // u falls going down the image (d_dy < 0), slowest near the bottom (closest to the camera).
/// assert!(out.d_dy[8 * 16 + 8] < out.d_dy[15 * 16 + 8] && out.d_dy[15 * 16 + 8] < 0.0);
/// assert!(out.d_dx[8 * 16 + 8].abs() < 1e-6);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn interpolate_with_derivatives<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: impl Into<Execution>,
) -> Result<Interpolated> {
    let exec = exec.into();
    // `interpolate` checks every argument; after it, `tri` and `tri_id` are known valid.
    let values = interpolate(frags, tri, attr, mode, exec)?;
    let mut d_dx = vec![0.0f32; values.len()];
    let mut d_dy = vec![0.0f32; values.len()];
    derivatives_into(frags, tri, attr, mode, exec, &mut d_dx, &mut d_dy)?;
    Ok(Interpolated { values, d_dx, d_dy })
}

/// [`interpolate_with_derivatives`] into existing `(H, W, C)` buffers `[values, d_dx, d_dy]`
/// (every value written), so that repeated frames reuse their memory.
pub fn interpolate_with_derivatives_into<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: impl Into<Execution>,
    [values, d_dx, d_dy]: [&mut [f32]; 3],
) -> Result<()> {
    let exec = exec.into();
    // `interpolate_into` checks every argument and `values`; after it, `tri` and `tri_id` are known valid.
    interpolate_into(frags, tri, attr, mode, exec, values)?;
    for (arg, d) in [("d_dx", &d_dx), ("d_dy", &d_dy)] {
        if d.len() != values.len() {
            return Err(Error::Shape { arg, expected: format!("{} values, as values", values.len()), got: format!("{} values", d.len()) });
        }
    }
    derivatives_into(frags, tri, attr, mode, exec, d_dx, d_dy)
}

/// The derivatives of the interpolated `attr` (zero at empty pixels), `tri` and `tri_id` checked.
fn derivatives_into<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    exec: Execution,
    d_dx: &mut [f32],
    d_dy: &mut [f32],
) -> Result<()> {
    let tri = validate_indices("tri", "triangle", tri, attr.vertices())?;
    let c = attr.channels;
    for_each_covered(frags, mode, c, exec.threads, d_dx, d_dy, |t, g, dx, dy| {
        let corners = tri[t as usize];
        for ch in 0..c {
            let a = corners.map(|v| attr.values[v as usize * c + ch] as f64);
            (dx[ch], dy[ch]) = g.apply(a);
        }
    })
}

/// Calls `f(t, g, dx, dy)` at every covered pixel (none for "flat"), with its triangle `t`, its
/// weight derivatives `g` and its `c` values of `d_dx` and `d_dy`; rows in parallel, the planes
/// computed once per run of pixels of one triangle. `tri_id` must name valid triangles.
fn for_each_covered(
    frags: FragmentsRef,
    mode: InterpMode,
    c: usize,
    threads: Option<usize>,
    d_dx: &mut [f32],
    d_dy: &mut [f32],
    f: impl Fn(u32, &WeightGradients, &mut [f32], &mut [f32]) + Sync,
) -> Result<()> {
    let width = frags.res.width();
    let pool = threads::pool(threads::thread_count(threads)?)?;
    pool.install(|| {
        let rows = d_dx.par_chunks_mut(width * c).zip(d_dy.par_chunks_mut(width * c)).enumerate();
        rows.for_each_init(PlaneCache::new, |cache, (row, (dx_row, dy_row))| {
            for col in 0..width {
                let t = frags.tri_id[row * width + col];
                if t < 0 || mode == InterpMode::Flat {
                    dx_row[col * c..][..c].fill(0.0);
                    dy_row[col * c..][..c].fill(0.0);
                    continue;
                }
                let planes = cache.planes_of(frags.triangles, t as u32);
                let g = weight_gradients(frags.triangles, planes, t as u32, row, col, mode);
                f(t as u32, &g, &mut dx_row[col * c..][..c], &mut dy_row[col * c..][..c]);
            }
        });
    });
    Ok(())
}
