//! `rasterize`, mirroring `persp_core::pipeline`: clip-space triangles into a new `Fragments` or
//! into `out=`.

use numpy::PyReadonlyArray2;
use persp_core::{ClipMesh, CullMode, GBufferMut, RasterOptions, TriangleData};
use pyo3::prelude::*;

use crate::convert::{Indices, rows, with_index_rows};
use crate::errors::to_py;
use crate::fragments::{Fragments, new_or_over, resolution};
use crate::pool;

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
    // Checked on the call's workers. The GIL stays held until the draw, as for every check of a
    // call's arguments: a second thread's call on the same `out=` then meets this one's borrow.
    let mesh = with_index_rows!(&tri, "tri", 3, |t| ClipMesh::new_parallel(pos, t, threads)).map_err(to_py)?;
    let into = |gbuf: GBufferMut<'_>, triangles: &mut TriangleData| persp_core::rasterize_into(&mesh, res, &opts, gbuf, triangles);
    new_or_over(py, res, out.map(|o| ("out", o)), || persp_core::rasterize(&mesh, res, &opts), into, into)
}

/// Sets the output pool's limit in bytes (`pool`); returns the previous one.
#[pyfunction]
pub fn set_buffer_pool_limit(limit: usize) -> usize {
    pool::set_limit(limit)
}

/// Frees the output pool's buffers; returns the bytes released.
#[pyfunction]
pub fn release_buffers() -> usize {
    pool::release()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Fragments>()?;
    m.add_function(wrap_pyfunction!(rasterize, m)?)?;
    m.add_class::<pool::Lent>()?;
    m.add_function(wrap_pyfunction!(set_buffer_pool_limit, m)?)?;
    m.add_function(wrap_pyfunction!(release_buffers, m)?)?;
    Ok(())
}
