//! The one place where core errors become Python exceptions.

use persp_core::{Error, ErrorKind};
use pyo3::PyErr;
use pyo3::exceptions::{PyIndexError, PyMemoryError, PyValueError};

/// A core error as the Python exception its kind calls for.
pub fn to_py(err: Error) -> PyErr {
    match err.kind() {
        ErrorKind::Index => PyIndexError::new_err(err.to_string()),
        ErrorKind::Value => PyValueError::new_err(err.to_string()),
        ErrorKind::Memory => PyMemoryError::new_err(err.to_string()),
    }
}
