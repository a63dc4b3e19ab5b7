//! `interpolate`, with or without the analytic screen-space derivatives, mirroring
//! `persp_core::interpolate` and `persp_core::derivatives`.

use numpy::{PyArray3, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use persp_core::gl_layout::RowOrder;
use persp_core::threads::Execution;
use persp_core::{Attributes, FragmentsRef, InterpMode};
use pyo3::prelude::*;

use crate::convert::{Indices, with_index_rows};
use crate::errors::{self, to_py};
use crate::fragments::Fragments;
use crate::gl_layout::{plane, row_order};
use crate::pool::{self, lend};

/// `(H, W, C)` values, into `out` when given; with `derivatives`, the tuple
/// `(values, d_dx, d_dy)` (never into `out`: `python/persp/interpolation.py` copies).
#[pyfunction]
#[pyo3(signature = (attr, frags, tri, mode, threads, simd, out, derivatives, rows))]
#[allow(clippy::too_many_arguments)]
pub fn interpolate<'py>(
    py: Python<'py>,
    attr: PyReadonlyArray2<'py, f32>,
    frags: Bound<'py, Fragments>,
    tri: Indices<'py>,
    mode: &str,
    threads: Option<usize>,
    simd: bool,
    out: Option<Bound<'py, PyArray3<f32>>>,
    derivatives: bool,
    rows: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let exec = Execution { threads, simd };
    let rows = row_order(rows)?;
    if derivatives && rows != RowOrder::TopDown {
        return Err(errors::value("rows", "derivatives are per row downward: interpolate them top-down"));
    }
    let mode = mode.parse::<InterpMode>().map_err(to_py)?;
    let channels = attr.shape()[1];
    let values = attr.as_slice().map_err(|_| errors::not_contiguous("attr"))?;
    let attr = Attributes::new(values, channels).map_err(to_py)?;
    Fragments::with_view(&frags, "frags", |view| {
        if derivatives {
            return with_derivatives(py, view, &tri, attr, mode, exec);
        }
        match out {
            None => fresh(py, view, &tri, attr, mode, exec, rows),
            Some(out) => into(py, view, &tri, attr, mode, exec, out, rows),
        }
    })
}

/// A new output, lent to numpy from the output pool (`pool`): a recycled buffer written with the
/// streaming stores reused memory suits, else one calloc'd by the core (ordinary stores suit
/// fresh pages; an impossible size is a `MemoryError`, not an abort). Bottom-up rows are written
/// with ordinary stores.
fn fresh<'py>(
    py: Python<'py>,
    view: FragmentsRef,
    tri: &Indices<'py>,
    attr: Attributes,
    mode: InterpMode,
    exec: Execution,
    rows: RowOrder,
) -> PyResult<Bound<'py, PyAny>> {
    let n = view.res.pixels() * attr.channels;
    if rows != RowOrder::TopDown {
        let mut values = plane(n)?;
        with_index_rows!(tri, "tri", 3, |t| py.detach(|| persp_core::interpolate_rows_into(view, t, attr, mode, exec, &mut values, rows)))
            .map_err(to_py)?;
        return Ok(lend(py, (view.res.height(), view.res.width(), attr.channels), values)?.into_any());
    }
    let values = match pool::take::<f32>(n) {
        Some(mut values) => {
            with_index_rows!(tri, "tri", 3, |t| py.detach(|| persp_core::interpolate_into(view, t, attr, mode, exec, &mut values)))
                .map_err(to_py)?;
            values
        }
        None => with_index_rows!(tri, "tri", 3, |t| py.detach(|| persp_core::interpolate(view, t, attr, mode, exec))).map_err(to_py)?,
    };
    Ok(lend(py, (view.res.height(), view.res.width(), attr.channels), values)?.into_any())
}

/// Every value of `out` written, with the streaming stores a reused buffer suits.
#[allow(clippy::too_many_arguments)]
fn into<'py>(
    py: Python<'py>,
    view: FragmentsRef,
    tri: &Indices<'py>,
    attr: Attributes,
    mode: InterpMode,
    exec: Execution,
    out: Bound<'py, PyArray3<f32>>,
    rows: RowOrder,
) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (view.res.height(), view.res.width());
    if out.shape() != [h, w, attr.channels] {
        return Err(errors::value(
            "out",
            format!("expected a float32 array of shape ({h}, {w}, {}), got {:?}", attr.channels, out.shape()),
        ));
    }
    {
        let mut target = out.try_readwrite().map_err(|e| errors::array_borrow("out", "must be a writable array", e))?;
        let target = target.as_slice_mut().map_err(|_| errors::not_contiguous("out"))?;
        with_index_rows!(tri, "tri", 3, |t| py.detach(|| match rows {
            RowOrder::TopDown => persp_core::interpolate_into(view, t, attr, mode, exec, target),
            _ => persp_core::interpolate_rows_into(view, t, attr, mode, exec, target, rows),
        }))
        .map_err(to_py)?;
    }
    Ok(out.into_any())
}

/// `(values, d_dx, d_dy)`, each `(H, W, C)`: the derivatives texturing needs (the argument
/// checks are `persp_core::interpolate`'s). The three come from the output pool (`pool`) when it
/// has three buffers of their length (every value written), and go back to it when freed.
fn with_derivatives<'py>(
    py: Python<'py>,
    view: FragmentsRef,
    tri: &Indices<'py>,
    attr: Attributes,
    mode: InterpMode,
    exec: Execution,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = (view.res.height(), view.res.width(), attr.channels);
    let [values, d_dx, d_dy] = match pool::take_all::<f32, 3>(view.res.pixels() * attr.channels) {
        Some(mut planes) => {
            let [values, d_dx, d_dy] = &mut planes;
            with_index_rows!(tri, "tri", 3, |t| py.detach(|| persp_core::interpolate_with_derivatives_into(
                view,
                t,
                attr,
                mode,
                exec,
                [values, d_dx, d_dy]
            )))
            .map_err(to_py)?;
            planes
        }
        None => {
            let out = with_index_rows!(tri, "tri", 3, |t| py
                .detach(|| persp_core::interpolate_with_derivatives(view, t, attr, mode, exec)))
            .map_err(to_py)?;
            [out.values, out.d_dx, out.d_dy]
        }
    };
    Ok((lend(py, shape, values)?, lend(py, shape, d_dx)?, lend(py, shape, d_dy)?).into_pyobject(py)?.into_any())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(interpolate, m)?)?;
    Ok(())
}
