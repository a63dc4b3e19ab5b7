//! `rasterize_backward` and `interpolate_backward`, mirroring `persp_core::grad`. The Python layer
//! (`python/persp/gradients.py`) checks shapes naming the argument and casts every float array of
//! one call to one dtype (float64 if any input is, else float32); the core checks sizes again.

use numpy::{Element, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use persp_core::gl_layout::RowOrder;
use persp_core::grad::Real;
use persp_core::{FragmentGrads, FragmentsRef, InterpMode, InterpolateGrads, UpstreamGrads, VertexIndex};
use pyo3::prelude::*;

use crate::convert::{Indices, rows, to_numpy, with_index_rows};
use crate::errors::{self, to_py};
use crate::fragments::Fragments;

/// A float array of either dtype.
#[derive(FromPyObject)]
pub enum Floats<'py> {
    F32(PyReadonlyArrayDyn<'py, f32>),
    F64(PyReadonlyArrayDyn<'py, f64>),
}

/// An element type the bindings take, with its arm of [`Floats`].
pub(crate) trait Float: Real + Element + bytemuck::Pod {
    fn pick<'a, 'py>(f: &'a Floats<'py>) -> Option<&'a PyReadonlyArrayDyn<'py, Self>>;
}

impl Float for f32 {
    fn pick<'a, 'py>(f: &'a Floats<'py>) -> Option<&'a PyReadonlyArrayDyn<'py, f32>> {
        match f {
            Floats::F32(a) => Some(a),
            Floats::F64(_) => None,
        }
    }
}

impl Float for f64 {
    fn pick<'a, 'py>(f: &'a Floats<'py>) -> Option<&'a PyReadonlyArrayDyn<'py, f64>> {
        match f {
            Floats::F64(a) => Some(a),
            Floats::F32(_) => None,
        }
    }
}

/// `arr` as a flat slice of `T` (the dtype every float input of the call has).
pub(crate) fn flat<'a, T: Float>(arr: &'a Floats<'_>, arg: &str) -> PyResult<&'a [T]> {
    let a = T::pick(arr).ok_or_else(|| errors::value(arg, "expected the dtype of the call's other float arrays"))?;
    a.as_slice().map_err(|_| errors::not_contiguous(arg))
}

/// `arr` as pixels of `K` values (an `(H, W, K)` array).
pub(crate) fn pixels_of<'a, T: Float, const K: usize>(arr: &'a Floats<'_>, arg: &str) -> PyResult<&'a [[T; K]]> {
    let v = flat::<T>(arr, arg)?;
    if v.len() % K != 0 {
        return Err(errors::value(arg, format!("expected an (H, W, {K}) array")));
    }
    Ok(bytemuck::cast_slice(v))
}

pub(crate) fn is_f64(arr: &Floats<'_>) -> bool {
    matches!(arr, Floats::F64(_))
}

#[pyfunction]
#[pyo3(signature = (frags, pos, tri, grad_bary, grad_depth, grad_w, grad_dbary_dx, grad_dbary_dy, threads))]
#[allow(clippy::too_many_arguments)]
pub fn rasterize_backward<'py>(
    py: Python<'py>,
    frags: Bound<'py, Fragments>,
    pos: numpy::PyReadonlyArray2<'py, f32>,
    tri: Indices<'py>,
    grad_bary: Option<Floats<'py>>,
    grad_depth: Option<Floats<'py>>,
    grad_w: Option<Floats<'py>>,
    grad_dbary_dx: Option<Floats<'py>>,
    grad_dbary_dy: Option<Floats<'py>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let grads = [&grad_bary, &grad_depth, &grad_w, &grad_dbary_dx, &grad_dbary_dy];
    let wide = grads.iter().any(|g| g.as_ref().is_some_and(is_f64));
    let out = Fragments::with_view(&frags, "frags", |view| {
        if wide {
            raster_grads::<f64>(py, view, pos, &tri, grads, threads)
        } else {
            raster_grads::<f32>(py, view, pos, &tri, grads, threads)
        }
    })?;
    Ok(to_numpy(py, (out.len(), 4), out.into_flattened())?.into_any())
}

fn raster_grads<T: Float>(
    py: Python<'_>,
    view: FragmentsRef,
    pos: &[[f32; 4]],
    tri: &Indices<'_>,
    [bary, depth, w, dx, dy]: [&Option<Floats<'_>>; 5],
    threads: Option<usize>,
) -> PyResult<Vec<[f64; 4]>> {
    let grads = FragmentGrads::<T> {
        bary: bary.as_ref().map(|a| pixels_of(a, "grad_bary")).transpose()?,
        depth: depth.as_ref().map(|a| flat(a, "grad_depth")).transpose()?,
        w: w.as_ref().map(|a| flat(a, "grad_w")).transpose()?,
        dbary_dx: dx.as_ref().map(|a| pixels_of(a, "grad_dbary_dx")).transpose()?,
        dbary_dy: dy.as_ref().map(|a| pixels_of(a, "grad_dbary_dy")).transpose()?,
    };
    positions_grad(py, view, pos, tri, &grads, threads)
}

/// `rasterize_backward` of `view` with the GIL released, upstream gradients read from `grads`.
pub(crate) fn positions_grad<G: UpstreamGrads>(
    py: Python<'_>,
    view: FragmentsRef,
    pos: &[[f32; 4]],
    tri: &Indices<'_>,
    grads: &G,
    threads: Option<usize>,
) -> PyResult<Vec<[f64; 4]>> {
    fn run<G: UpstreamGrads, I: VertexIndex + Sync>(
        py: Python<'_>,
        view: FragmentsRef,
        pos: &[[f32; 4]],
        tri: &[[I; 3]],
        grads: &G,
        threads: Option<usize>,
    ) -> PyResult<Vec<[f64; 4]>> {
        py.detach(|| persp_core::rasterize_backward(view, pos, tri, grads, threads)).map_err(to_py)
    }
    with_index_rows!(tri, "tri", 3, |t| run(py, view, pos, t, grads, threads))
}

#[pyfunction]
#[pyo3(signature = (grad_out, frags, attr, tri, mode, grad_d_dx, grad_d_dy, threads))]
#[allow(clippy::too_many_arguments)]
pub fn interpolate_backward<'py>(
    py: Python<'py>,
    grad_out: Floats<'py>,
    frags: Bound<'py, Fragments>,
    attr: Floats<'py>,
    tri: Indices<'py>,
    mode: &str,
    grad_d_dx: Option<Floats<'py>>,
    grad_d_dy: Option<Floats<'py>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let mode = mode.parse::<InterpMode>().map_err(to_py)?;
    let args = InterpArgs::new(&grad_out, &attr, grad_d_dx.as_ref(), grad_d_dy.as_ref(), mode, RowOrder::TopDown, threads)?;
    let (vertices, channels) = (args.vertices, args.channels);
    let g = args.compute(py, &frags, &tri)?;
    let res = Fragments::res_of(&frags, "frags")?;
    let (h, w) = (res.height(), res.width());
    let plane = |v: Vec<[f64; 3]>| -> PyResult<Bound<'py, PyAny>> { Ok(to_numpy(py, (h, w, 3), v.into_flattened())?.into_any()) };
    let attr = to_numpy(py, (vertices, channels), g.attr)?.into_any();
    let bary = plane(g.bary)?;
    let dx = g.dbary_dx.map(plane).transpose()?;
    let dy = g.dbary_dy.map(plane).transpose()?;
    Ok((attr, bary, dx, dy).into_pyobject(py)?.into_any())
}

/// The arguments of an `interpolate_backward` call, of either dtype.
pub(crate) struct InterpArgs<'a, 'py> {
    grad_out: &'a Floats<'py>,
    attr: &'a Floats<'py>,
    /// `attr`'s rows and columns.
    pub vertices: usize,
    pub channels: usize,
    d_dx: Option<&'a Floats<'py>>,
    d_dy: Option<&'a Floats<'py>>,
    mode: InterpMode,
    /// The row order of the upstream gradients.
    rows: RowOrder,
    threads: Option<usize>,
}

impl<'a, 'py> InterpArgs<'a, 'py> {
    /// The arguments, with `attr` checked to be an (N, C) array.
    pub(crate) fn new(
        grad_out: &'a Floats<'py>,
        attr: &'a Floats<'py>,
        d_dx: Option<&'a Floats<'py>>,
        d_dy: Option<&'a Floats<'py>>,
        mode: InterpMode,
        rows: RowOrder,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let shape = match attr {
            Floats::F32(a) => a.shape().to_vec(),
            Floats::F64(a) => a.shape().to_vec(),
        };
        if shape.len() != 2 {
            return Err(errors::value("attr", format!("expected an (N, C) array, got shape {shape:?}")));
        }
        Ok(InterpArgs { grad_out, attr, vertices: shape[0], channels: shape[1], d_dx, d_dy, mode, rows, threads })
    }

    /// The core's gradients over `frags`, in `attr`'s dtype.
    pub(crate) fn compute(
        &self,
        py: Python<'_>,
        frags: &Bound<'_, Fragments>,
        tri: &Indices<'_>,
    ) -> PyResult<persp_core::InterpolatedGrads> {
        Fragments::with_view(frags, "frags", |view| {
            if is_f64(self.attr) { self.run::<f64>(py, view, tri) } else { self.run::<f32>(py, view, tri) }
        })
    }

    fn run<T: Float>(&self, py: Python<'_>, view: FragmentsRef, tri: &Indices<'_>) -> PyResult<persp_core::InterpolatedGrads> {
        let attr = flat::<T>(self.attr, "attr")?;
        let grads = InterpolateGrads::<T> {
            out: flat(self.grad_out, "grad_out")?,
            d_dx: self.d_dx.map(|a| flat(a, "grad_d_dx")).transpose()?,
            d_dy: self.d_dy.map(|a| flat(a, "grad_d_dy")).transpose()?,
            rows: self.rows,
        };
        let (channels, mode, threads) = (self.channels, self.mode, self.threads);
        with_index_rows!(tri, "tri", 3, |t| py.detach(|| persp_core::interpolate_backward(view, t, attr, channels, mode, &grads, threads)))
            .map_err(to_py)
    }
}

/// Adds the functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rasterize_backward, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate_backward, m)?)?;
    Ok(())
}
