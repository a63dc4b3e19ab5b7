//! nvdiffrast's layout of the G-buffer and of its gradients, read and written in the passes that
//! need them, so that a caller working in that layout pays no extra pass over the image to
//! convert (`docs/torch.md`).
//!
//! The layout, as nvdiffrast documents it:
//! - rows bottom-up ([`RowOrder::BottomUp`]: row 0 is the bottom of the image, OpenGL's
//!   framebuffer order), where the G-buffer's rows are top-down;
//! - `rast` = `(u, v, z/w, triangle_id + 1)` per pixel, `u`, `v` the weights of the triangle's
//!   first two corners (`b_0`, `b_1`; `b_2 = 1 - u - v`), all 0 where empty;
//! - `rast_db` = `(du/dX, du/dY, dv/dX, dv/dY)` per pixel with `Y` up: `d/dX` is persp's per
//!   +1 column, `d/dY = -d/d row` (persp's rows go down).
//!
//! The values are the G-buffer's and [`perspective_gradients`]'s, rounded once to `f32` exactly
//! as the top-down functions round them; so a bottom-up image is the top-down one with its rows
//! reversed, bit for bit.

use rayon::prelude::*;

use crate::antialias::Real as Float;
use crate::derivatives::perspective_gradients;
use crate::error::{Error, Result};
use crate::fragments::FragmentsRef;
use crate::grad::rasterize::{PixelGrads, UpstreamGrads};
use crate::grad::{InterpolatedGrads, Real, check_pixels};
use crate::setup::WeightPlanes;
use crate::threads;

/// The order of an image's rows in memory, against the G-buffer's (top-down).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RowOrder {
    /// Row 0 at the top, as the G-buffer.
    #[default]
    TopDown,
    /// Row 0 at the bottom (OpenGL's framebuffer, nvdiffrast).
    BottomUp,
}

impl RowOrder {
    /// The row of an image of this order (`height` rows) that holds G-buffer row `row`.
    #[inline(always)]
    pub fn row(self, row: usize, height: usize) -> usize {
        match self {
            RowOrder::TopDown => row,
            RowOrder::BottomUp => height - 1 - row,
        }
    }
}

/// Writes `rast` (and `rast_db` if given), each `(H, W)` pixels of 4 values in nvdiffrast's layout
/// (module doc), from `frags` and its `depth` plane; `id_offset` is added to every triangle id
/// (range mode: the image's first row of the whole `tri`). Every value is written; rows in
/// parallel on `threads`.
///
/// ```
/// use persp_core::*;
/// use persp_core::gl_layout::gl_rast_into;
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [3.0, -1.0, 0.0, 1.0], [-1.0, 3.0, 0.0, 1.0]];
/// let frags = rasterize(&ClipMesh::new(&pos, &[[0u32, 1, 2]])?, Resolution::new(2, 2)?, &RasterOptions::default())?;
/// let (mut rast, mut db) = (vec![[9.0f32; 4]; 4], vec![[9.0f32; 4]; 4]);
/// gl_rast_into(frags.view(), &frags.depth, 0, &mut rast, Some(&mut db), None)?;
/// // Row 0 is the bottom: NDC (-0.5, -0.5), u = 1 - (x + y + 2) / 4, v = (x + 1) / 4, id 0 + 1.
/// assert_eq!(rast[0], [0.75, 0.125, 0.0, 1.0]);
/// // One pixel moves NDC by 1 here: du/dX = -1/4, du/dY = -1/4, dv/dX = 1/4, dv/dY = 0.
/// assert_eq!(db[0], [-0.25, -0.25, 0.25, 0.0]);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn gl_rast_into(
    frags: FragmentsRef,
    depth: &[f32],
    id_offset: u32,
    rast: &mut [[f32; 4]],
    mut rast_db: Option<&mut [[f32; 4]]>,
    threads: Option<usize>,
) -> Result<()> {
    let (height, width) = (frags.res.height(), frags.res.width());
    let count = frags.triangles.count();
    check_pixels("frags.depth", depth.len(), 1, &frags)?;
    check_pixels("rast", rast.len() * 4, 4, &frags)?;
    if let Some(db) = rast_db.as_deref() {
        check_pixels("rast_db", db.len() * 4, 4, &frags)?;
    }
    let pool = threads::pool(threads::thread_count(threads)?)?;
    pool.install(|| frags.check_tri_ids())?;
    if count as u64 + id_offset as u64 >= 1 << 24 {
        return Err(Error::argument("id_offset", format!("triangle ids up to {} + {id_offset} are not exact in float32", count)));
    }
    let mut db_rows = optional_rows(rast_db.take(), width, height);
    pool.install(|| {
        rast.par_chunks_mut(width).zip(db_rows.par_iter_mut()).enumerate().for_each(|(out_row, (dst, db))| {
            let row = RowOrder::BottomUp.row(out_row, height);
            let base = row * width;
            let mut planes: Option<(i32, Option<WeightPlanes>)> = None;
            for col in 0..width {
                let p = base + col;
                let t = frags.tri_id[p];
                if t < 0 {
                    dst[col] = [0.0; 4];
                    if let Some(db) = db.as_deref_mut() {
                        db[col] = [0.0; 4];
                    }
                    continue;
                }
                let b = frags.bary[p];
                dst[col] = [b[0], b[1], depth[p], (t as u32 + 1 + id_offset) as f32];
                if let Some(db) = db.as_deref_mut() {
                    if planes.is_none_or(|(last, _)| last != t) {
                        planes = Some((t, frags.triangles.planes_of(t as u32)));
                    }
                    db[col] = match planes.as_ref().and_then(|(_, p)| p.as_ref()) {
                        Some(planes) => {
                            let g = perspective_gradients(planes, row, col);
                            [g.dx[0] as f32, -(g.dy[0] as f32), g.dx[1] as f32, -(g.dy[1] as f32)]
                        }
                        None => [0.0; 4],
                    };
                }
            }
        });
    });
    Ok(())
}

/// Upstream gradients of `rast` and `rast_db` in nvdiffrast's layout (module doc), for
/// [`rasterize_backward`](crate::rasterize_backward): `u`, `v` reach the barycentrics `b_0`,
/// `b_1` (the gradient of `b_2` is 0: `u` and `v` are the free ones), `z/w` the depth, and the
/// derivatives those of `b_0`, `b_1` with the `Y` ones negated; the triangle id channel has none.
#[derive(Debug, Clone, Copy)]
pub struct GlRastGrads<'a, T> {
    /// `(H, W)` pixels of `rast`'s 4 channels, bottom-up.
    pub rast: Option<&'a [[T; 4]]>,
    /// `(H, W)` pixels of `rast_db`'s 4 channels, bottom-up.
    pub rast_db: Option<&'a [[T; 4]]>,
}

impl<T: Real> UpstreamGrads for GlRastGrads<'_, T> {
    fn check(&self, frags: &FragmentsRef) -> Result<()> {
        self.rast.map_or(Ok(()), |v| check_pixels("grad_rast", v.len() * 4, 4, frags))?;
        self.rast_db.map_or(Ok(()), |v| check_pixels("grad_db", v.len() * 4, 4, frags))
    }

    #[inline(always)]
    fn at(&self, row: usize, col: usize, height: usize, width: usize) -> PixelGrads {
        let q = RowOrder::BottomUp.row(row, height) * width + col;
        let r = self.rast.map(|r| r[q].map(T::to_f64));
        let d = self.rast_db.map(|d| d[q].map(T::to_f64));
        PixelGrads {
            bary: r.map(|r| [r[0], r[1], 0.0]),
            depth: r.map(|r| r[2]),
            w: None,
            dbary_dx: d.map(|d| [d[0], d[2], 0.0]),
            dbary_dy: d.map(|d| [-d[1], -d[3], 0.0]),
        }
    }
}

/// The gradients of `rast` and `rast_db` (nvdiffrast's layout, bottom-up) that
/// [`interpolate_backward`](crate::interpolate_backward)'s barycentric gradients `grads` make:
/// `u` gets `g_0 - g_2` and `v` gets `g_1 - g_2` (`b_2 = 1 - u - v`), the derivatives the same
/// with the `Y` ones negated, and `z/w` and the id channel 0. Each gradient is rounded to `G`
/// (the dtype `interpolate_backward` returns them in) before it is differenced in `G`, then
/// stored as `R` (the dtype of `rast`), so the result is the difference of the gradients the
/// top-down call returns. `rast_db` is written (all zeros without derivative gradients) if given.
pub fn gl_rast_grads_into<G: Float + std::ops::Sub<Output = G>, R: Float>(
    grads: &InterpolatedGrads,
    height: usize,
    width: usize,
    grad_rast: &mut [[R; 4]],
    mut grad_db: Option<&mut [[R; 4]]>,
    threads: Option<usize>,
) -> Result<()> {
    let pixels = height * width;
    if grads.bary.len() != pixels || grad_rast.len() != pixels || grad_db.as_deref().is_some_and(|d| d.len() != pixels) {
        return Err(Error::Shape {
            arg: "grad_rast",
            expected: format!("({height}, {width}) pixels"),
            got: format!("{} and {} pixels", grads.bary.len(), grad_rast.len()),
        });
    }
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let mut db_rows = optional_rows(grad_db.take(), width, height);
    let g = |v: f64| G::from_f64(v);
    let r = |v: G| R::from_f64(v.to_f64());
    pool.install(|| {
        grad_rast.par_chunks_mut(width).zip(db_rows.par_iter_mut()).enumerate().for_each(|(out_row, (dst, db))| {
            let base = RowOrder::BottomUp.row(out_row, height) * width;
            for col in 0..width {
                let b = grads.bary[base + col].map(g);
                dst[col] = [r(b[0] - b[2]), r(b[1] - b[2]), R::from_f64(0.0), R::from_f64(0.0)];
                if let Some(db) = db.as_deref_mut() {
                    db[col] = match (&grads.dbary_dx, &grads.dbary_dy) {
                        (Some(dx), Some(dy)) => {
                            let (dx, dy) = (dx[base + col].map(g), dy[base + col].map(g));
                            [r(dx[0] - dx[2]), r(dy[2] - dy[0]), r(dx[1] - dx[2]), r(dy[2] - dy[1])]
                        }
                        _ => [R::from_f64(0.0); 4],
                    };
                }
            }
        });
    });
    Ok(())
}

/// The rows (`width` pixels each) of an optional image, or `height` Nones, to zip with the rows of
/// the image every pass writes.
fn optional_rows<T>(image: Option<&mut [T]>, width: usize, height: usize) -> Vec<Option<&mut [T]>> {
    match image {
        Some(image) => image.chunks_mut(width).map(Some).collect(),
        None => (0..height).map(|_| None).collect(),
    }
}
