//! `rasterize_lines`, `rasterize_points`, `draw_wireframe` and `mesh_edges`, mirroring
//! `persp_core::lines`. They return (or draw over) the same `Fragments` class as `rasterize`.

use numpy::{PyArray2, PyReadonlyArray2};
use persp_core::ClipMesh;
use persp_core::lines::{ClipSegments, LineOptions, PointOptions};
use pyo3::prelude::*;

use crate::convert::{Indices, rows, to_numpy, with_index_rows};
use crate::errors::to_py;
use crate::fragments::{Fragments, new_or_over, resolution};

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
    let segs = with_index_rows!(&seg, "seg", 2, |s| ClipSegments::new(pos, s)).map_err(to_py)?;
    let opts = LineOptions { width: line_width, depth_bias, threads, simd };
    new_or_over(
        py,
        res,
        over.map(|o| ("over", o)),
        || persp_core::rasterize_lines(&segs, res, &opts),
        |gbuf, prims| persp_core::rasterize_lines_into(&segs, res, &opts, gbuf, prims),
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
        over.map(|o| ("over", o)),
        || persp_core::rasterize_points(pos, res, &opts),
        |gbuf, prims| persp_core::rasterize_points_into(pos, res, &opts, gbuf, prims),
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
    let mesh = with_index_rows!(&tri, "tri", 3, |t| ClipMesh::new(pos, t)).map_err(to_py)?;
    let opts = LineOptions { width: line_width, depth_bias, threads, simd };
    let res = Fragments::res_of(&frags, "frags")?;
    Fragments::draw_over(&frags, py, res, "frags", |gbuf, prims| persp_core::draw_wireframe(&mesh, res, &opts, gbuf, prims))?;
    Ok(frags.unbind())
}

#[pyfunction]
fn mesh_edges<'py>(py: Python<'py>, tri: Indices<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
    // Indices only need to be non-negative and fit in u32 here: no vertex array to check against.
    let count = u32::MAX as usize;
    let tri = with_index_rows!(&tri, "tri", 3, |t| persp_core::input::validate_indices("tri", "triangle", t, count)).map_err(to_py)?;
    let edges = py
        .detach(|| -> persp_core::Result<_> {
            let pool = persp_core::threads::pool(persp_core::threads::thread_count(None)?)?;
            Ok(pool.install(|| persp_core::mesh_edges(&tri)))
        })
        .map_err(to_py)?;
    let flat: Vec<i64> = edges.iter().flat_map(|e| e.map(i64::from)).collect();
    to_numpy(py, (edges.len(), 2), flat)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rasterize_lines, m)?)?;
    m.add_function(wrap_pyfunction!(rasterize_points, m)?)?;
    m.add_function(wrap_pyfunction!(draw_wireframe, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_edges, m)?)?;
    Ok(())
}
