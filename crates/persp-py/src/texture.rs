//! `Texture`, `texture` and `texture_fragments`, mirroring `persp_core::texture`. Array dtypes and
//! shapes are coerced in `python/persp/texture.py`; sizes and values are the core's to check.

use numpy::{PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use persp_core::texture::{
    ColorSpace, Filter, Level, Sampler, Wrap, sample, sample_into, texture_fragments as fused, texture_fragments_into,
};
use persp_core::threads::Execution;
use pyo3::prelude::*;

use crate::convert::{Indices, rows, to_numpy, with_index_rows};
use crate::errors::{self, to_py};
use crate::fragments::Fragments;
use crate::pool::{self, lend};

/// A texture with its mip chain (linear f32 texels), built once and sampled many times.
#[pyclass(frozen, name = "Texture", module = "persp._persp")]
pub struct Texture {
    pub(crate) inner: persp_core::Texture,
}

/// Either image dtype the Python layer hands over, `(H, W, C)`.
#[derive(FromPyObject)]
pub enum Image<'py> {
    U8(PyReadonlyArray3<'py, u8>),
    F32(PyReadonlyArray3<'py, f32>),
}

fn contiguous<'a, T: numpy::Element>(arr: &'a PyReadonlyArray3<'_, T>, arg: &str) -> PyResult<&'a [T]> {
    arr.as_slice().map_err(|_| errors::not_contiguous(arg))
}

#[pymethods]
impl Texture {
    #[new]
    fn new(py: Python<'_>, image: Image<'_>, color_space: &str) -> PyResult<Self> {
        let space = color_space.parse::<ColorSpace>().map_err(to_py)?;
        let inner = match &image {
            Image::U8(a) => {
                let (s, data) = (a.shape(), contiguous(a, "image")?);
                py.detach(|| persp_core::Texture::from_u8(data, s[1], s[0], s[2], space))
            }
            Image::F32(a) => {
                if space == ColorSpace::Srgb {
                    return Err(errors::value("color_space", "float images are linear; \"srgb\" applies to uint8 images only"));
                }
                let (s, data) = (a.shape(), contiguous(a, "image")?);
                py.detach(|| persp_core::Texture::from_f32(data, s[1], s[0], s[2]))
            }
        }
        .map_err(to_py)?;
        Ok(Texture { inner })
    }

    /// A texture from a complete, pre-filtered mip chain of `(H, W, C)` float32 arrays.
    #[staticmethod]
    fn from_levels(levels: Vec<PyReadonlyArray3<'_, f32>>) -> PyResult<Self> {
        let channels = levels.first().map_or(1, |l| l.shape()[2]);
        let levels = levels
            .iter()
            .map(|a| {
                let s = a.shape();
                Ok(Level { width: s[1], height: s[0], data: contiguous(a, "levels")?.to_vec() })
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Texture { inner: persp_core::Texture::from_levels(levels, channels).map_err(to_py)? })
    }

    #[getter]
    fn width(&self) -> usize {
        self.inner.width()
    }

    #[getter]
    fn height(&self) -> usize {
        self.inner.height()
    }

    #[getter]
    fn channels(&self) -> usize {
        self.inner.channels()
    }

    #[getter]
    fn level_count(&self) -> usize {
        self.inner.levels().len()
    }

    /// A copy of mip level `i` as an `(H, W, C)` float32 array.
    fn level<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let level =
            self.inner.levels().get(i).ok_or_else(|| {
                errors::index("level", format!("{i} is out of range, the texture has {} levels", self.inner.levels().len()))
            })?;
        to_numpy(py, (level.height, level.width, self.inner.channels()), level.data.clone())
    }
}

/// The sampler named by the Python arguments.
pub(crate) fn sampler(filter: &str, wrap_u: &str, wrap_v: &str, border: [f32; 4], max_anisotropy: u32) -> PyResult<Sampler> {
    Ok(Sampler {
        filter: filter.parse::<Filter>().map_err(to_py)?,
        wrap: [wrap_u.parse::<Wrap>().map_err(to_py)?, wrap_v.parse::<Wrap>().map_err(to_py)?],
        border,
        max_anisotropy,
    })
}

#[pyfunction]
#[pyo3(signature = (tex, uv, uv_dx, uv_dy, filter, wrap_u, wrap_v, border, max_anisotropy, threads, simd))]
#[allow(clippy::too_many_arguments)]
fn texture<'py>(
    py: Python<'py>,
    tex: &Bound<'py, Texture>,
    uv: PyReadonlyArray2<'py, f32>,
    uv_dx: Option<PyReadonlyArray2<'py, f32>>,
    uv_dy: Option<PyReadonlyArray2<'py, f32>>,
    filter: &str,
    wrap_u: &str,
    wrap_v: &str,
    border: [f32; 4],
    max_anisotropy: u32,
    threads: Option<usize>,
    simd: bool,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let exec = Execution { threads, simd };
    let sampler = sampler(filter, wrap_u, wrap_v, border, max_anisotropy)?;
    let coords = rows::<f32, 2>(&uv, "uv")?;
    let derivatives = match (&uv_dx, &uv_dy) {
        (Some(dx), Some(dy)) => Some((rows::<f32, 2>(dx, "uv_dx")?, rows::<f32, 2>(dy, "uv_dy")?)),
        (None, None) => None,
        _ => return Err(errors::value("uv_dx, uv_dy", "give both derivatives or neither")),
    };
    let tex = &tex.get().inner;
    // Recycled memory from the output pool (`pool`) when it has a buffer of this length.
    let len = coords.len() * tex.channels();
    let values = py
        .detach(|| {
            pool::recycled_or(
                len,
                |out| sample_into(tex, coords, derivatives, &sampler, exec, out),
                || sample(tex, coords, derivatives, &sampler, exec),
            )
        })
        .map_err(to_py)?;
    lend(py, (coords.len(), tex.channels()), values)
}

/// `persp_core::texture::texture_fragments`: `(H, W, C)`, fresh or into `out`.
#[pyfunction]
#[pyo3(signature = (tex, uv, frags, tri, filter, wrap_u, wrap_v, border, max_anisotropy, threads, simd, out))]
#[allow(clippy::too_many_arguments)]
fn texture_fragments<'py>(
    py: Python<'py>,
    tex: &Bound<'py, Texture>,
    uv: PyReadonlyArray2<'py, f32>,
    frags: Bound<'py, Fragments>,
    tri: Indices<'py>,
    filter: &str,
    wrap_u: &str,
    wrap_v: &str,
    border: [f32; 4],
    max_anisotropy: u32,
    threads: Option<usize>,
    simd: bool,
    out: Option<Bound<'py, PyArray3<f32>>>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let exec = Execution { threads, simd };
    let sampler = sampler(filter, wrap_u, wrap_v, border, max_anisotropy)?;
    let uv = rows::<f32, 2>(&uv, "uv")?;
    let tex = &tex.get().inner;
    Fragments::with_view(&frags, "frags", |view| {
        let shape = (view.res.height(), view.res.width(), tex.channels());
        let Some(out) = out else {
            // A recycled buffer from the output pool (`pool`), else one calloc'd by the core; lent
            // to numpy without a copy either way.
            let len = shape.0 * shape.1 * shape.2;
            let values = with_index_rows!(&tri, "tri", 3, |t| py.detach(|| pool::recycled_or(
                len,
                |out| texture_fragments_into(tex, view, t, uv, &sampler, exec, out),
                || fused(tex, view, t, uv, &sampler, exec)
            )))
            .map_err(to_py)?;
            return lend(py, shape, values);
        };
        if out.shape() != [shape.0, shape.1, shape.2] {
            return Err(errors::value("out", format!("expected a float32 array of shape {shape:?}, got {:?}", out.shape())));
        }
        {
            let mut target = out.try_readwrite().map_err(|e| errors::array_borrow("out", "must be a writable array", e))?;
            let target = target.as_slice_mut().map_err(|_| errors::not_contiguous("out"))?;
            with_index_rows!(&tri, "tri", 3, |t| py.detach(|| texture_fragments_into(tex, view, t, uv, &sampler, exec, target)))
                .map_err(to_py)?;
        }
        Ok(out)
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Texture>()?;
    m.add_function(wrap_pyfunction!(texture, m)?)?;
    m.add_function(wrap_pyfunction!(texture_fragments, m)?)?;
    Ok(())
}
