//! numpy arrays to core slices and core outputs to numpy arrays. dtype coercion of array-likes
//! happens in `python/persp/_convert.py` (naming the argument); here the arrays arrive with the
//! right dtype, and only their shape and layout are checked, again naming the argument.

use numpy::ndarray::{Array, Dimension, ShapeBuilder};
use numpy::{Element, IntoPyArray, PyArray, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors;

/// A C-contiguous `(N, K)` array as a slice of `[T; K]`.
pub fn rows<'a, T: Element + bytemuck::Pod, const K: usize>(arr: &'a PyReadonlyArray2<'_, T>, arg: &str) -> PyResult<&'a [[T; K]]> {
    let shape = arr.shape();
    if shape[1] != K {
        return Err(errors::value(arg, format!("expected an (N, {K}) array, got shape {shape:?}")));
    }
    let flat = arr.as_slice().map_err(|_| errors::not_contiguous(arg))?;
    Ok(bytemuck::cast_slice(flat))
}

/// Either index dtype the Python layer hands over (`int32` borrowed as is, `int64` otherwise).
#[derive(FromPyObject)]
pub enum Indices<'py> {
    I32(PyReadonlyArray2<'py, i32>),
    I64(PyReadonlyArray2<'py, i64>),
}

/// Runs `$body` with `$rows` bound to the `(M, $k)` rows of `$indices` (an [`Indices`]) in
/// their own dtype, `$arg` naming them in errors: the one place the two index dtypes meet the
/// core's generic functions (a closure cannot be generic over the index type).
macro_rules! with_index_rows {
    ($indices:expr, $arg:expr, $k:literal, |$rows:ident| $body:expr) => {
        match $indices {
            $crate::convert::Indices::I32(a) => {
                let $rows = $crate::convert::rows::<i32, $k>(a, $arg)?;
                $body
            }
            $crate::convert::Indices::I64(a) => {
                let $rows = $crate::convert::rows::<i64, $k>(a, $arg)?;
                $body
            }
        }
    };
}
pub(crate) use with_index_rows;

/// A core output of `shape` as a numpy array, moved without a copy.
pub fn to_numpy<'py, T: Element, D: Dimension>(
    py: Python<'py>,
    shape: impl ShapeBuilder<Dim = D>,
    values: Vec<T>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    Ok(Array::from_shape_vec(shape, values).map_err(errors::shape)?.into_pyarray(py))
}
