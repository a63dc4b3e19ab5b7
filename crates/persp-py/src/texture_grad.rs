//! `texture_backward`, mirroring `persp_core::grad::texture`. The Python layer
//! (`python/persp/texture_grad.py`) hands every array over as C-contiguous float64 and casts the
//! results back to float32 when no input was float64; here the shapes are checked again, naming
//! the argument.

use numpy::{PyArray2, PyArray3, PyReadonlyArray2};
use persp_core::grad::texture_backward as backward;
use pyo3::prelude::*;

use crate::convert::{rows, to_numpy};
use crate::errors::{self, renamed};
use crate::texture::{Texture, sampler};

/// The four gradients: `(grad_tex (H, W, C), grad_uv (N, 2), grad_d_dx, grad_d_dy)`.
type Gradients<'py> =
    (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyArray2<f64>>>, Option<Bound<'py, PyArray2<f64>>>);

#[pyfunction]
#[pyo3(signature = (grad_out, tex, uv, d_dx, d_dy, filter, wrap_u, wrap_v, border, max_anisotropy, threads))]
#[allow(clippy::too_many_arguments)]
fn texture_backward<'py>(
    py: Python<'py>,
    grad_out: PyReadonlyArray2<'py, f64>,
    tex: &Bound<'py, Texture>,
    uv: PyReadonlyArray2<'py, f64>,
    d_dx: Option<PyReadonlyArray2<'py, f64>>,
    d_dy: Option<PyReadonlyArray2<'py, f64>>,
    filter: &str,
    wrap_u: &str,
    wrap_v: &str,
    border: [f32; 4],
    max_anisotropy: u32,
    threads: Option<usize>,
) -> PyResult<Gradients<'py>> {
    let sampler = sampler(filter, wrap_u, wrap_v, border, max_anisotropy)?;
    let coords = rows::<f64, 2>(&uv, "uv")?;
    let derivatives = match (&d_dx, &d_dy) {
        (Some(dx), Some(dy)) => Some((rows::<f64, 2>(dx, "d_dx")?, rows::<f64, 2>(dy, "d_dy")?)),
        (None, None) => None,
        _ => return Err(errors::value("d_dx, d_dy", "give both derivatives or neither")),
    };
    let tex = &tex.get().inner;
    let g = grad_out.as_slice().map_err(|_| errors::not_contiguous("grad_out"))?;
    let grads = py.detach(|| backward(g, tex, coords, derivatives, &sampler, threads)).map_err(|e| {
        // The core names the derivatives as `sample` does; Python's names are d_dx and d_dy.
        let axis = if e.to_string().starts_with("uv_dy") { "y" } else { "x" };
        renamed(e, &format!("uv_d{axis}"), &format!("d_d{axis}"))
    })?;
    let pairs = |v: Vec<[f64; 2]>| to_numpy(py, (v.len(), 2), v.into_flattened());
    let base = to_numpy(py, (tex.height(), tex.width(), tex.channels()), grads.tex)?;
    Ok((base, pairs(grads.uv)?, grads.uv_dx.map(pairs).transpose()?, grads.uv_dy.map(pairs).transpose()?))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(texture_backward, m)?)?;
    Ok(())
}
