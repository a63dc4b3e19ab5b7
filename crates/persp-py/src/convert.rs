//! numpy arrays to core slices. dtype coercion of array-likes happens in `python/persp/_convert.py`
//! (naming the argument); here the arrays arrive C-contiguous with the right dtype, and only their
//! shape is checked, again naming the argument.

use numpy::{Element, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::PyResult;
use pyo3::exceptions::PyValueError;

/// A C-contiguous `(N, K)` array as a slice of `[T; K]`.
pub fn rows<'a, T: Element + bytemuck::Pod, const K: usize>(
    arr: &'a PyReadonlyArray2<'_, T>,
    arg: &str,
) -> PyResult<&'a [[T; K]]> {
    let shape = arr.shape();
    if shape[1] != K {
        return Err(PyValueError::new_err(format!("{arg}: expected an (N, {K}) array, got shape {shape:?}")));
    }
    let flat = arr
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{arg}: expected a C-contiguous array")))?;
    Ok(bytemuck::cast_slice(flat))
}
