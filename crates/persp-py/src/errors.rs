//! The one place where Python exceptions are built: from core and I/O errors by their kind, and
//! from the few failures only the binding can meet (an array's layout, a borrow, a shape that
//! numpy refuses). Every message starts with the argument at fault, as the core's do.

use std::fmt::Display;

use persp_core::{Error, ErrorKind};
use persp_io::IoError;
use pyo3::PyErr;
use pyo3::exceptions::{PyFileNotFoundError, PyIndexError, PyMemoryError, PyNotImplementedError, PyOSError, PyTypeError, PyValueError};

/// A core error as the Python exception its kind calls for.
pub fn to_py(err: Error) -> PyErr {
    of_kind(err.kind(), err.to_string())
}

fn of_kind(kind: ErrorKind, msg: String) -> PyErr {
    match kind {
        ErrorKind::Index => PyIndexError::new_err(msg),
        ErrorKind::Value => PyValueError::new_err(msg),
        ErrorKind::Memory => PyMemoryError::new_err(msg),
        ErrorKind::Unsupported => PyNotImplementedError::new_err(msg),
    }
}

/// A core error about the core's argument `from`, reported under the name `to` the Python
/// function gives it (`render`'s `size` is the core's `resolution`).
pub fn renamed(err: Error, from: &str, to: &str) -> PyErr {
    let kind = err.kind();
    let msg = err.to_string();
    let msg = match msg.strip_prefix(from).and_then(|m| m.strip_prefix(": ")) {
        Some(rest) => format!("{to}: {rest}"),
        None => msg,
    };
    of_kind(kind, msg)
}

/// An I/O error as the Python exception it calls for: the OS's refusals are `OSError` (a missing
/// file `FileNotFoundError`), bad file contents `ValueError`, core errors as [`to_py`].
pub fn io_to_py(err: IoError) -> PyErr {
    match err {
        IoError::Io { err: ref e, .. } if e.kind() == std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(err.to_string()),
        IoError::Io { .. } => PyOSError::new_err(err.to_string()),
        IoError::Core(core) => to_py(core),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// `arg` has a value the binding cannot use (`ValueError`, "arg: msg").
pub fn value(arg: &str, msg: impl Display) -> PyErr {
    PyValueError::new_err(format!("{arg}: {msg}"))
}

/// `arg` indexes past what exists (`IndexError`, "arg: msg").
pub fn index(arg: &str, msg: impl Display) -> PyErr {
    PyIndexError::new_err(format!("{arg}: {msg}"))
}

/// `arg` has the wrong type (`TypeError`, "arg: msg").
pub fn type_error(arg: &str, msg: impl Display) -> PyErr {
    PyTypeError::new_err(format!("{arg}: {msg}"))
}

/// `arg` is a strided view where the core needs one contiguous block.
pub fn not_contiguous(arg: &str) -> PyErr {
    value(arg, "expected a C-contiguous array")
}

/// `arg` is an array numpy will not lend (read-only where it is written, or in use elsewhere);
/// `need` says what the call needs of it.
pub fn array_borrow(arg: &str, need: &str, err: numpy::BorrowError) -> PyErr {
    value(arg, format!("{need} ({err})"))
}

/// `arg` (a `Fragments`) is being written by another call (one running in another thread with
/// the GIL released): refused instead of waiting, so that no call can deadlock on another.
pub fn in_use(arg: &str) -> PyErr {
    value(arg, "in use by another call (a rasterize, draw or interpolate on it in another thread); wait for it or use another Fragments")
}

/// A core output that does not fill the numpy shape it is given: a binding bug, reported as such
/// rather than a panic across the FFI boundary.
pub fn shape(err: numpy::ndarray::ShapeError) -> PyErr {
    PyValueError::new_err(format!("internal error: an output array has the wrong length ({err}); please report it"))
}
