//! `Fragments`, the G-buffer every drawing call returns or draws over, mirroring
//! `persp_core::fragments`: its numpy planes, and the two ways the other calls use it (read, as
//! `interpolate` does, or written in place, as `out=` / `over=` do).
//!
//! A `Fragments` may be shared between threads, and the drawing calls release the GIL: every
//! borrow here is a `try_` borrow, so that a second call on a buffer another thread is using
//! gets a `ValueError` naming the argument, never a panic.

use numpy::{PyArray2, PyArray3, PyArrayMethods};
use persp_core::{FragmentsRef, GBufferMut, Resolution, TriangleData};
use pyo3::prelude::*;

use crate::errors::{self, to_py};
use crate::pool::lend;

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
        format!("Fragments(resolution=({}, {}), triangles={})", self.res.height(), self.res.width(), self.triangles.count())
    }
}

/// `res` checked by the core (the limits of `persp_core::limits`).
pub fn resolution(height: i64, width: i64) -> PyResult<Resolution> {
    Resolution::new(height, width).map_err(to_py)
}

/// `draw_over` run on the planes of `target` (named `arg` in errors), which is returned; without
/// a target, a new `Fragments` ([`new`]). Each runs with the GIL released.
pub fn new_or_over<'py>(
    py: Python<'py>,
    res: Resolution,
    target: Option<(&str, Bound<'py, Fragments>)>,
    draw: impl FnOnce() -> persp_core::Result<persp_core::Fragments> + Send,
    draw_into: impl FnOnce(GBufferMut<'_>, &mut TriangleData) -> persp_core::Result<()> + Send,
    draw_over: impl FnOnce(GBufferMut<'_>, &mut TriangleData) -> persp_core::Result<()> + Send,
) -> PyResult<Py<Fragments>> {
    match target {
        Some((arg, target)) => {
            Fragments::draw_over(&target, py, res, arg, draw_over)?;
            Ok(target.unbind())
        }
        None => new(py, res, draw, draw_into),
    }
}

/// A new `Fragments`: `draw_into` renders into a recycled G-buffer of the output pool (`pool`)
/// when it has one of this size, memory already faulted in, as `out=` does (it must write every
/// pixel); else `draw` into fresh memory. Both run with the GIL released.
fn new<'py>(
    py: Python<'py>,
    res: Resolution,
    draw: impl FnOnce() -> persp_core::Result<persp_core::Fragments> + Send,
    draw_into: impl FnOnce(GBufferMut<'_>, &mut TriangleData) -> persp_core::Result<()> + Send,
) -> PyResult<Py<Fragments>> {
    let frags = match crate::pool::take_gbuffer(res.pixels()) {
        Some(mut planes) => {
            let mut triangles = TriangleData::empty(res);
            let gbuf =
                GBufferMut { tri_id: &mut planes.0, bary: bytemuck::cast_slice_mut(&mut planes.1), depth: &mut planes.2, w: &mut planes.3 };
            py.detach(|| draw_into(gbuf, &mut triangles)).map_err(to_py)?;
            Fragments::from_planes(py, res, planes, triangles)?
        }
        None => Fragments::from_core(py, py.detach(draw).map_err(to_py)?)?,
    };
    Py::new(py, frags)
}

impl Fragments {
    /// Moves core fragments into numpy arrays (no copy), lent from the output pool (`pool`).
    fn from_core(py: Python<'_>, frags: persp_core::Fragments) -> PyResult<Self> {
        let planes = (frags.tri_id, frags.bary.into_flattened(), frags.depth, frags.w);
        Fragments::from_planes(py, frags.res, planes, frags.triangles)
    }

    /// A `Fragments` of planes `(tri_id, bary flat, depth, w)`, lent to numpy from the pool.
    fn from_planes(
        py: Python<'_>,
        res: Resolution,
        (tri_id, bary, depth, w): crate::pool::GBufferPlanes,
        triangles: TriangleData,
    ) -> PyResult<Self> {
        let (h, wd) = (res.height(), res.width());
        Ok(Fragments {
            res,
            tri_id: lend(py, (h, wd), tri_id)?.unbind(),
            bary: lend(py, (h, wd, 3), bary)?.unbind(),
            depth: lend(py, (h, wd), depth)?.unbind(),
            w: lend(py, (h, wd), w)?.unbind(),
            triangles,
        })
    }

    /// The resolution of `frags` (named `arg` in errors).
    pub fn res_of(frags: &Bound<'_, Fragments>, arg: &str) -> PyResult<Resolution> {
        Ok(frags.try_borrow().map_err(|_| errors::in_use(arg))?.res)
    }

    /// Runs `f` on a read-only view of the G-buffer `frags` (named `arg` in errors), for the
    /// operations that consume it (`interpolate`, `texture_fragments`).
    pub fn with_view<R>(frags: &Bound<'_, Fragments>, arg: &str, f: impl FnOnce(FragmentsRef) -> PyResult<R>) -> PyResult<R> {
        let py = frags.py();
        let this = frags.try_borrow().map_err(|_| errors::in_use(arg))?;
        let borrowed = |e| errors::array_borrow(arg, "its arrays are in use", e);
        let tri_id = this.tri_id.bind(py).try_readonly().map_err(borrowed)?;
        let bary = this.bary.bind(py).try_readonly().map_err(borrowed)?;
        let stay = |plane: &str| errors::value(&format!("{arg}.{plane}"), "must stay C-contiguous");
        f(FragmentsRef {
            res: this.res,
            tri_id: tri_id.as_slice().map_err(|_| stay("tri_id"))?,
            bary: bytemuck::cast_slice(bary.as_slice().map_err(|_| stay("bary"))?),
            triangles: &this.triangles,
        })
    }

    /// Runs `render` on the planes and per-primitive data of `target` (named `arg` in errors)
    /// with the GIL released, after checking that it has resolution `res`.
    pub fn draw_over(
        target: &Bound<'_, Fragments>,
        py: Python<'_>,
        res: Resolution,
        arg: &str,
        render: impl FnOnce(GBufferMut<'_>, &mut TriangleData) -> persp_core::Result<()> + Send,
    ) -> PyResult<()> {
        let mut this = target.try_borrow_mut().map_err(|_| errors::in_use(arg))?;
        if this.res != res {
            return Err(errors::value(
                arg,
                format!(
                    "expected Fragments of resolution ({}, {}), got ({}, {})",
                    res.height(),
                    res.width(),
                    this.res.height(),
                    this.res.width()
                ),
            ));
        }
        let writable = |e| errors::array_borrow(arg, "its arrays must be writable", e);
        let mut tri_id = this.tri_id.bind(py).try_readwrite().map_err(writable)?;
        let mut bary = this.bary.bind(py).try_readwrite().map_err(writable)?;
        let mut depth = this.depth.bind(py).try_readwrite().map_err(writable)?;
        let mut w = this.w.bind(py).try_readwrite().map_err(writable)?;
        let contiguous = |_| errors::value(arg, "its arrays must stay C-contiguous");
        let gbuf = GBufferMut {
            tri_id: tri_id.as_slice_mut().map_err(contiguous)?,
            bary: bytemuck::cast_slice_mut(bary.as_slice_mut().map_err(contiguous)?),
            depth: depth.as_slice_mut().map_err(contiguous)?,
            w: w.as_slice_mut().map_err(contiguous)?,
        };
        let mut triangles = std::mem::replace(&mut this.triangles, TriangleData::empty(res));
        let result = py.detach(|| render(gbuf, &mut triangles));
        drop((tri_id, bary, depth, w));
        this.triangles = triangles;
        result.map_err(to_py)
    }
}
