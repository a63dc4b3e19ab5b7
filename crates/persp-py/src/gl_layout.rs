//! nvdiffrast's layout, mirroring `persp_core::gl_layout`: `rast`/`rast_db` written from a batch's
//! G-buffers, and the two backward passes reading and writing that layout in place, for
//! `persp.torch`'s nvdiffrast API (which would otherwise flip and repack every image in numpy).

use numpy::{PyArray4, PyReadonlyArray2};
use persp_core::gl_layout::{GlRastGrads, RowOrder, gl_rast_grads_into, gl_rast_into};
use persp_core::{InterpMode, InterpolatedGrads};
use pyo3::prelude::*;

use crate::convert::{Indices, rows, to_numpy};
use crate::errors::{self, to_py};
use crate::fragments::Fragments;
use crate::grad::{Float, Floats, InterpArgs, is_f64, pixels_of, positions_grad};
use crate::pool::{lend, take};

/// The row order named `rows`: "top_down" (persp's) or "bottom_up" (OpenGL's, nvdiffrast's).
pub fn row_order(rows: &str) -> PyResult<RowOrder> {
    match rows {
        "top_down" => Ok(RowOrder::TopDown),
        "bottom_up" => Ok(RowOrder::BottomUp),
        _ => Err(errors::value("rows", format!("expected 'top_down' or 'bottom_up', got {rows:?}"))),
    }
}

/// An output plane of `n` values to write every value of: a recycled one from the pool, else a
/// new zeroed one (a `MemoryError` if it cannot be had).
pub fn plane(n: usize) -> PyResult<Vec<f32>> {
    if let Some(values) = take::<f32>(n) {
        return Ok(values);
    }
    let mut values = Vec::new();
    values
        .try_reserve_exact(n)
        .map_err(|_| pyo3::exceptions::PyMemoryError::new_err(format!("output: cannot allocate {n} float32 values")))?;
    values.resize(n, 0.0);
    Ok(values)
}

/// A `(B, H, W, C)` float32 array.
type Images<'py> = Bound<'py, PyArray4<f32>>;

/// `(rast, rast_db)` of the images `images` (one resolution), each `(B, H, W, 4)` float32 in
/// nvdiffrast's layout; image `b`'s triangle ids are offset by `id_offsets[b]`. Without `with_db`,
/// `rast_db` is `(B, H, W, 0)`.
#[pyfunction]
#[pyo3(signature = (images, id_offsets, with_db, threads))]
pub fn gl_rast<'py>(
    py: Python<'py>,
    images: Vec<Bound<'py, Fragments>>,
    id_offsets: Vec<u32>,
    with_db: bool,
    threads: Option<usize>,
) -> PyResult<(Images<'py>, Images<'py>)> {
    let Some(first) = images.first() else { return Err(errors::value("images", "expected at least one G-buffer")) };
    if id_offsets.len() != images.len() {
        return Err(errors::value("id_offsets", format!("expected {} offsets, one per image, got {}", images.len(), id_offsets.len())));
    }
    let res = Fragments::res_of(first, "images[0]")?;
    let (h, w, pixels) = (res.height(), res.width(), res.pixels());
    let batch = images.len();
    let mut rast = plane(batch * pixels * 4)?;
    let mut db = plane(if with_db { batch * pixels * 4 } else { 0 })?;
    for (b, (frags, &offset)) in images.iter().zip(&id_offsets).enumerate() {
        let arg = format!("images[{b}]");
        if Fragments::res_of(frags, &arg)? != res {
            return Err(errors::value(&arg, "expected the resolution of images[0]"));
        }
        let depth = frags.getattr("depth")?.extract::<PyReadonlyArray2<'py, f32>>()?;
        let depth = depth.as_slice().map_err(|_| errors::value(&format!("{arg}.depth"), "must stay C-contiguous"))?;
        let out: &mut [[f32; 4]] = bytemuck::cast_slice_mut(&mut rast[b * pixels * 4..][..pixels * 4]);
        let out_db: Option<&mut [[f32; 4]]> = with_db.then(|| bytemuck::cast_slice_mut(&mut db[b * pixels * 4..][..pixels * 4]));
        Fragments::with_view(frags, &arg, |view| py.detach(|| gl_rast_into(view, depth, offset, out, out_db, threads)).map_err(to_py))?;
    }
    let db_channels = if with_db { 4 } else { 0 };
    Ok((lend(py, (batch, h, w, 4), rast)?, lend(py, (batch, h, w, db_channels), db)?))
}

/// The gradient of `pos` ((N, 4), float64) through one image of `rasterize`, from upstream
/// gradients of its `rast` and `rast_db` in nvdiffrast's layout ((H, W, 4) each, one dtype; None
/// is zero).
#[pyfunction]
#[pyo3(signature = (frags, pos, tri, grad_rast, grad_db, threads))]
pub fn gl_rasterize_backward<'py>(
    py: Python<'py>,
    frags: Bound<'py, Fragments>,
    pos: numpy::PyReadonlyArray2<'py, f32>,
    tri: Indices<'py>,
    grad_rast: Option<Floats<'py>>,
    grad_db: Option<Floats<'py>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let wide = [&grad_rast, &grad_db].iter().any(|g| g.as_ref().is_some_and(is_f64));
    fn run<T: Float>(
        py: Python<'_>,
        view: persp_core::FragmentsRef,
        pos: &[[f32; 4]],
        tri: &Indices<'_>,
        [rast, db]: [&Option<Floats<'_>>; 2],
        threads: Option<usize>,
    ) -> PyResult<Vec<[f64; 4]>> {
        let grads = GlRastGrads::<T> {
            rast: rast.as_ref().map(|a| pixels_of(a, "grad_rast")).transpose()?,
            rast_db: db.as_ref().map(|a| pixels_of(a, "grad_db")).transpose()?,
        };
        positions_grad(py, view, pos, tri, &grads, threads)
    }
    let grads = [&grad_rast, &grad_db];
    let out = Fragments::with_view(&frags, "frags", |view| {
        if wide { run::<f64>(py, view, pos, &tri, grads, threads) } else { run::<f32>(py, view, pos, &tri, grads, threads) }
    })?;
    Ok(to_numpy(py, (out.len(), 4), out.into_flattened())?.into_any())
}

/// `interpolate_backward` (perspective mode) of one image whose upstream gradients `grad_out`,
/// `grad_d_dx`, `grad_d_dy` ((H, W, C), one dtype with `attr`) are bottom-up: `(grad_attr (N, C)
/// float64, grad_rast (H, W, 4), grad_db (H, W, 4) or None)`, the last two in nvdiffrast's layout
/// and float64 if `wide_rast` (the dtype of `rast`), else float32.
#[pyfunction]
#[pyo3(signature = (grad_out, frags, attr, tri, grad_d_dx, grad_d_dy, wide_rast, threads))]
#[allow(clippy::too_many_arguments)]
pub fn gl_interpolate_backward<'py>(
    py: Python<'py>,
    grad_out: Floats<'py>,
    frags: Bound<'py, Fragments>,
    attr: Floats<'py>,
    tri: Indices<'py>,
    grad_d_dx: Option<Floats<'py>>,
    grad_d_dy: Option<Floats<'py>>,
    wide_rast: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let args =
        InterpArgs::new(&grad_out, &attr, grad_d_dx.as_ref(), grad_d_dy.as_ref(), InterpMode::Perspective, RowOrder::BottomUp, threads)?;
    let (vertices, channels, wide) = (args.vertices, args.channels, is_f64(&attr));
    let g = args.compute(py, &frags, &tri)?;
    let res = Fragments::res_of(&frags, "frags")?;
    let (rast, db) = match (wide, wide_rast) {
        (false, false) => rast_grads::<f32, f32>(py, &g, res, threads)?,
        (false, true) => rast_grads::<f32, f64>(py, &g, res, threads)?,
        (true, false) => rast_grads::<f64, f32>(py, &g, res, threads)?,
        (true, true) => rast_grads::<f64, f64>(py, &g, res, threads)?,
    };
    let grad_attr = to_numpy(py, (vertices, channels), g.attr)?.into_any();
    Ok((grad_attr, rast, db).into_pyobject(py)?.into_any())
}

/// `grad_rast` and `grad_db` (or None) of `g` (`gl_rast_grads_into`), differenced in `G` and
/// stored as `R`.
fn rast_grads<'py, G, R>(
    py: Python<'py>,
    g: &InterpolatedGrads,
    res: persp_core::Resolution,
    threads: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)>
where
    G: persp_core::antialias::Real + std::ops::Sub<Output = G>,
    R: RastElement,
{
    let (h, w) = (res.height(), res.width());
    let mut rast = R::plane(4 * res.pixels())?;
    let mut db = g.dbary_dx.as_ref().map(|_| R::plane(4 * res.pixels())).transpose()?;
    let out: &mut [[R; 4]] = bytemuck::cast_slice_mut(&mut rast);
    let out_db: Option<&mut [[R; 4]]> = db.as_mut().map(|d| bytemuck::cast_slice_mut(d.as_mut_slice()));
    py.detach(|| gl_rast_grads_into::<G, R>(g, h, w, out, out_db, threads)).map_err(to_py)?;
    let rast = R::array(py, (h, w, 4), rast)?;
    let db = db.map(|d| R::array(py, (h, w, 4), d)).transpose()?;
    Ok((rast, db))
}

/// An element type of `grad_rast`: float32 planes come from the output pool (and go back to it
/// when freed, as the forward's do), float64 ones are new.
trait RastElement: persp_core::antialias::Real + numpy::Element + bytemuck::Pod {
    fn plane(n: usize) -> PyResult<Vec<Self>>;
    fn array<'py>(py: Python<'py>, shape: (usize, usize, usize), values: Vec<Self>) -> PyResult<Bound<'py, PyAny>>;
}

impl RastElement for f32 {
    fn plane(n: usize) -> PyResult<Vec<f32>> {
        plane(n)
    }
    fn array<'py>(py: Python<'py>, shape: (usize, usize, usize), values: Vec<f32>) -> PyResult<Bound<'py, PyAny>> {
        Ok(lend(py, shape, values)?.into_any())
    }
}

impl RastElement for f64 {
    fn plane(n: usize) -> PyResult<Vec<f64>> {
        Ok(vec![0.0; n])
    }
    fn array<'py>(py: Python<'py>, shape: (usize, usize, usize), values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        Ok(to_numpy(py, shape, values)?.into_any())
    }
}

/// Adds the functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(gl_rast, m)?)?;
    m.add_function(wrap_pyfunction!(gl_rasterize_backward, m)?)?;
    m.add_function(wrap_pyfunction!(gl_interpolate_backward, m)?)?;
    Ok(())
}
