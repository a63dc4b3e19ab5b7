//! `rasterize` and `interpolate`, mirroring `persp_core::pipeline` and `persp_core::interpolate`.

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2};
use persp_core::{
    TriangleData, Attributes, ClipMesh, CullMode, FragmentsRef, GBufferMut, InterpMode, RasterOptions, Resolution,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::rows;
use crate::errors::to_py;

/// The per-pixel output of `rasterize`: numpy arrays `tri_id`, `bary`, `depth`, `w`.
#[pyclass(module = "persp._persp")]
pub struct Fragments {
    res: Resolution,
    #[pyo3(get)]
    tri_id: Py<PyArray2<i32>>,
    #[pyo3(get)]
    bary: Py<PyArray3<f32>>,
    #[pyo3(get)]
    depth: Py<PyArray2<f32>>,
    #[pyo3(get)]
    w: Py<PyArray2<f32>>,
    triangles: TriangleData,
}

#[pymethods]
impl Fragments {
    /// `(height, width)`.
    #[getter]
    fn resolution(&self) -> (usize, usize) {
        (self.res.height(), self.res.width())
    }

    /// The number of triangles that were rasterized (the length `tri` must have in `interpolate`).
    #[getter]
    fn triangle_count(&self) -> usize {
        self.triangles.count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Fragments(resolution=({}, {}), triangles={})",
            self.res.height(),
            self.res.width(),
            self.triangles.count()
        )
    }
}

impl Fragments {
    /// Runs `f` on a read-only view of the G-buffer (for the operations that consume it, such as
    /// `texture_fragments`); an error if its arrays are in use or no longer C-contiguous.
    pub(crate) fn with_view<R>(&self, py: Python<'_>, f: impl FnOnce(FragmentsRef) -> PyResult<R>) -> PyResult<R> {
        let borrowed = |e: numpy::BorrowError| PyValueError::new_err(format!("frags: its arrays are in use ({e})"));
        let tri_id = self.tri_id.bind(py).try_readonly().map_err(borrowed)?;
        let bary = self.bary.bind(py).try_readonly().map_err(borrowed)?;
        f(FragmentsRef {
            res: self.res,
            tri_id: tri_id.as_slice().map_err(|_| PyValueError::new_err("frags.tri_id must stay C-contiguous"))?,
            bary: bytemuck::cast_slice(bary.as_slice().map_err(|_| PyValueError::new_err("frags.bary must stay C-contiguous"))?),
            triangles: &self.triangles,
        })
    }
}

/// Either index dtype the Python layer hands over.
#[derive(FromPyObject)]
pub enum Indices<'py> {
    I32(PyReadonlyArray2<'py, i32>),
    I64(PyReadonlyArray2<'py, i64>),
}

pub(crate) fn resolution(height: i64, width: i64) -> PyResult<Resolution> {
    Resolution::new(height, width).map_err(to_py)
}

#[pyfunction]
#[pyo3(signature = (pos, tri, height, width, cull, threads, simd, out))]
#[allow(clippy::too_many_arguments)]
pub fn rasterize<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f32>,
    tri: Indices<'py>,
    height: i64,
    width: i64,
    cull: &str,
    threads: Option<usize>,
    simd: bool,
    out: Option<Bound<'py, Fragments>>,
) -> PyResult<Py<Fragments>> {
    let res = resolution(height, width)?;
    let opts = RasterOptions { cull: cull.parse::<CullMode>().map_err(to_py)?, threads, simd };
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let mesh = match &tri {
        Indices::I32(t) => ClipMesh::new(pos, rows::<i32, 3>(t, "tri")?),
        Indices::I64(t) => ClipMesh::new(pos, rows::<i64, 3>(t, "tri")?),
    }
    .map_err(to_py)?;
    match out {
        Some(out) => {
            out.borrow_mut()
                .render_into(py, res, "out", |gbuf, triangles| persp_core::rasterize_into(&mesh, res, &opts, gbuf, triangles))?;
            Ok(out.unbind())
        }
        None => {
            let frags = py.detach(|| persp_core::rasterize(&mesh, res, &opts)).map_err(to_py)?;
            Py::new(py, Fragments::from_core(py, frags)?)
        }
    }
}

impl Fragments {
    pub(crate) fn res(&self) -> Resolution {
        self.res
    }

    /// Moves core fragments into numpy arrays (no copy).
    pub(crate) fn from_core(py: Python<'_>, frags: persp_core::Fragments) -> PyResult<Self> {
        let (h, w) = (frags.res.height(), frags.res.width());
        let shape_err = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
        Ok(Fragments {
            res: frags.res,
            tri_id: Array2::from_shape_vec((h, w), frags.tri_id).map_err(shape_err)?.into_pyarray(py).unbind(),
            bary: Array3::from_shape_vec((h, w, 3), frags.bary.into_flattened())
                .map_err(shape_err)?
                .into_pyarray(py)
                .unbind(),
            depth: Array2::from_shape_vec((h, w), frags.depth).map_err(shape_err)?.into_pyarray(py).unbind(),
            w: Array2::from_shape_vec((h, w), frags.w).map_err(shape_err)?.into_pyarray(py).unbind(),
            triangles: frags.triangles,
        })
    }

    /// Runs `render` on this buffer's planes and per-primitive data with the GIL released, after
    /// checking that it has resolution `res`; `arg` names the buffer in messages.
    pub(crate) fn render_into(
        &mut self,
        py: Python<'_>,
        res: Resolution,
        arg: &str,
        render: impl FnOnce(GBufferMut<'_>, &mut TriangleData) -> persp_core::Result<()> + Send,
    ) -> PyResult<()> {
        if self.res != res {
            return Err(PyValueError::new_err(format!(
                "{arg}: expected Fragments of resolution ({}, {}), got ({}, {})",
                res.height(),
                res.width(),
                self.res.height(),
                self.res.width()
            )));
        }
        let writable = |e: numpy::BorrowError| PyValueError::new_err(format!("{arg}: its arrays must be writable ({e})"));
        let mut tri_id = self.tri_id.bind(py).try_readwrite().map_err(writable)?;
        let mut bary = self.bary.bind(py).try_readwrite().map_err(writable)?;
        let mut depth = self.depth.bind(py).try_readwrite().map_err(writable)?;
        let mut w = self.w.bind(py).try_readwrite().map_err(writable)?;
        let contiguous = |_| PyValueError::new_err(format!("{arg}: its arrays must stay C-contiguous"));
        let gbuf = GBufferMut {
            tri_id: tri_id.as_slice_mut().map_err(contiguous)?,
            bary: bytemuck::cast_slice_mut(bary.as_slice_mut().map_err(contiguous)?),
            depth: depth.as_slice_mut().map_err(contiguous)?,
            w: w.as_slice_mut().map_err(contiguous)?,
        };
        let mut triangles = std::mem::replace(&mut self.triangles, TriangleData::empty(res));
        let result = py.detach(|| render(gbuf, &mut triangles));
        drop((tri_id, bary, depth, w));
        self.triangles = triangles;
        result.map_err(to_py)
    }
}

#[pyfunction]
#[pyo3(signature = (attr, frags, tri, mode, threads, out, derivatives=false))]
#[allow(clippy::too_many_arguments)]
pub fn interpolate<'py>(
    py: Python<'py>,
    attr: PyReadonlyArray2<'py, f32>,
    frags: PyRef<'py, Fragments>,
    tri: Indices<'py>,
    mode: &str,
    threads: Option<usize>,
    out: Option<Bound<'py, PyArray3<f32>>>,
    derivatives: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mode = mode.parse::<InterpMode>().map_err(to_py)?;
    let channels = attr.shape()[1];
    let values = attr.as_slice().map_err(|_| PyValueError::new_err("attr: expected a C-contiguous array"))?;
    let attr = Attributes::new(values, channels).map_err(to_py)?;
    frags.with_view(py, |view| interpolate_view(py, view, attr, &tri, mode, threads, out, derivatives))
}

/// [`interpolate`] once the G-buffer is borrowed.
#[allow(clippy::too_many_arguments)]
fn interpolate_view<'py>(
    py: Python<'py>,
    view: FragmentsRef,
    attr: Attributes,
    tri: &Indices<'py>,
    mode: InterpMode,
    threads: Option<usize>,
    out: Option<Bound<'py, PyArray3<f32>>>,
    derivatives: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let channels = attr.channels;
    let (h, w) = (view.res.height(), view.res.width());
    if derivatives {
        return crate::texture::interpolate_with_derivatives(py, view, tri, attr, mode, threads);
    }
    let Some(out) = out else {
        // A fresh output: calloc'd by the core (ordinary stores suit fresh pages), moved into
        // numpy without a copy; an impossible size is a MemoryError, not an abort.
        let values = match tri {
            Indices::I32(t) => {
                let t = rows::<i32, 3>(t, "tri")?;
                py.detach(|| persp_core::interpolate(view, t, attr, mode, threads))
            }
            Indices::I64(t) => {
                let t = rows::<i64, 3>(t, "tri")?;
                py.detach(|| persp_core::interpolate(view, t, attr, mode, threads))
            }
        }
        .map_err(to_py)?;
        return Ok(Array3::from_shape_vec((h, w, channels), values)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py)
            .into_any());
    };
    if out.shape() != [h, w, channels] {
        return Err(PyValueError::new_err(format!(
            "out: expected a float32 array of shape ({h}, {w}, {channels}), got {:?}",
            out.shape()
        )));
    }
    {
        let writable = |e: numpy::BorrowError| PyValueError::new_err(format!("out: must be a writable array ({e})"));
        let mut target = out.try_readwrite().map_err(writable)?;
        let target = target.as_slice_mut().map_err(|_| PyValueError::new_err("out: expected a C-contiguous array"))?;
        match tri {
            Indices::I32(t) => {
                let t = rows::<i32, 3>(t, "tri")?;
                py.detach(|| persp_core::interpolate_into(view, t, attr, mode, threads, target))
            }
            Indices::I64(t) => {
                let t = rows::<i64, 3>(t, "tri")?;
                py.detach(|| persp_core::interpolate_into(view, t, attr, mode, threads, target))
            }
        }
        .map_err(to_py)?;
    }
    Ok(out.into_any())
}

use numpy::PyUntypedArrayMethods;
