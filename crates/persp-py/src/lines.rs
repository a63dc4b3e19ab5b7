//! `rasterize_lines`, `rasterize_points`, `draw_wireframe` and `mesh_edges`, mirroring
//! `persp_core::lines`. They return (or draw over) the same `Fragments` class as `rasterize`.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use persp_core::lines::{ClipSegments, LineOptions, PointOptions};
use persp_core::{ClipMesh, Resolution};
use pyo3::prelude::*;

use crate::convert::rows;
use crate::errors::to_py;
use crate::raster::{Fragments, Indices, resolution};

/// Renders into `over` with `draw_over`, or into a new buffer with `draw_new`.
fn new_or_over<'py>(
    py: Python<'py>,
    res: Resolution,
    over: Option<Bound<'py, Fragments>>,
    draw_new: impl FnOnce() -> persp_core::Result<persp_core::Fragments> + Send,
    draw_over: impl FnOnce(persp_core::GBufferMut<'_>, &mut persp_core::TriangleData) -> persp_core::Result<()> + Send,
) -> PyResult<Py<Fragments>> {
    match over {
        Some(over) => {
            over.borrow_mut().render_into(py, res, "over", draw_over)?;
            Ok(over.unbind())
        }
        None => {
            let frags = py.detach(draw_new).map_err(to_py)?;
            Py::new(py, Fragments::from_core(py, frags)?)
        }
    }
}

#[pyfunction]
#[pyo3(signature = (pos, seg, height, width, line_width, depth_bias, threads, simd, over))]
#[allow(clippy::too_many_arguments)]
fn rasterize_lines<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f32>,
    seg: Indices<'py>,
    height: i64,
    width: i64,
    line_width: f64,
    depth_bias: f64,
    threads: Option<usize>,
    simd: bool,
    over: Option<Bound<'py, Fragments>>,
) -> PyResult<Py<Fragments>> {
    let res = resolution(height, width)?;
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let segs = match &seg {
        Indices::I32(s) => ClipSegments::new(pos, rows::<i32, 2>(s, "seg")?),
        Indices::I64(s) => ClipSegments::new(pos, rows::<i64, 2>(s, "seg")?),
    }
    .map_err(to_py)?;
    let opts = LineOptions { width: line_width, depth_bias, threads, simd };
    new_or_over(
        py,
        res,
        over,
        || persp_core::rasterize_lines(&segs, res, &opts),
        |gbuf, prims| persp_core::rasterize_lines_over(&segs, res, &opts, gbuf, prims),
    )
}

#[pyfunction]
#[pyo3(signature = (pos, height, width, size, depth_bias, threads, simd, over))]
#[allow(clippy::too_many_arguments)]
fn rasterize_points<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f32>,
    height: i64,
    width: i64,
    size: f64,
    depth_bias: f64,
    threads: Option<usize>,
    simd: bool,
    over: Option<Bound<'py, Fragments>>,
) -> PyResult<Py<Fragments>> {
    let res = resolution(height, width)?;
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let opts = PointOptions { size, depth_bias, threads, simd };
    new_or_over(
        py,
        res,
        over,
        || persp_core::rasterize_points(pos, res, &opts),
        |gbuf, prims| persp_core::rasterize_points_over(pos, res, &opts, gbuf, prims),
    )
}

#[pyfunction]
#[pyo3(signature = (pos, tri, frags, line_width, depth_bias, threads, simd))]
#[allow(clippy::too_many_arguments)]
fn draw_wireframe<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f32>,
    tri: Indices<'py>,
    frags: Bound<'py, Fragments>,
    line_width: f64,
    depth_bias: f64,
    threads: Option<usize>,
    simd: bool,
) -> PyResult<Py<Fragments>> {
    let pos = rows::<f32, 4>(&pos, "pos")?;
    let mesh = match &tri {
        Indices::I32(t) => ClipMesh::new(pos, rows::<i32, 3>(t, "tri")?),
        Indices::I64(t) => ClipMesh::new(pos, rows::<i64, 3>(t, "tri")?),
    }
    .map_err(to_py)?;
    let opts = LineOptions { width: line_width, depth_bias, threads, simd };
    let res = frags.borrow().res();
    frags
        .borrow_mut()
        .render_into(py, res, "frags", |gbuf, prims| persp_core::draw_wireframe(&mesh, res, &opts, gbuf, prims))?;
    Ok(frags.unbind())
}

#[pyfunction]
fn mesh_edges<'py>(py: Python<'py>, tri: Indices<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
    // Indices only need to be non-negative and fit in u32 here: no vertex array to check against.
    let count = u32::MAX as usize;
    let tri = match &tri {
        Indices::I32(t) => persp_core::input::validate_indices("tri", "triangle", rows::<i32, 3>(t, "tri")?, count),
        Indices::I64(t) => persp_core::input::validate_indices("tri", "triangle", rows::<i64, 3>(t, "tri")?, count),
    }
    .map_err(to_py)?;
    let edges = py.detach(|| persp_core::mesh_edges(&tri));
    let flat: Vec<i64> = edges.iter().flat_map(|e| e.map(i64::from)).collect();
    Ok(Array2::from_shape_vec((edges.len(), 2), flat)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?
        .into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rasterize_lines, m)?)?;
    m.add_function(wrap_pyfunction!(rasterize_points, m)?)?;
    m.add_function(wrap_pyfunction!(draw_wireframe, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_edges, m)?)?;
    m.add("MAX_LINE_SIZE", persp_core::lines::MAX_SIZE_PIXELS)?;
    Ok(())
}
