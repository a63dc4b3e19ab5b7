//! Errors of the whole pipeline, grouped by whose fault they are.
//!
//! Every check happens once, at the boundary (`input`, `interpolate`'s argument check); the stages
//! after validation are infallible. Each variant names the argument and the element at fault so
//! that a user can find it without a debugger. [`Error::kind`] tells bindings which exception to
//! raise (one match in `persp-py`).

/// What went wrong, with enough context to find the culprit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// An array has the wrong shape or length.
    #[error("{arg}: expected {expected}, got {got}")]
    Shape { arg: &'static str, expected: String, got: String },
    /// A value is NaN or infinite where a finite one is needed.
    #[error("{arg}: {what} {index} is not finite ({value})")]
    NonFinite { arg: &'static str, what: &'static str, index: usize, value: String },
    /// An index points outside the array it indexes (a vertex index, a triangle id).
    #[error("{arg}: {what} {element} refers to {target} {index}, but there are {count} {} (valid: 0..{count})", plural(target))]
    IndexOutOfRange { arg: &'static str, what: &'static str, element: usize, target: &'static str, index: i64, count: usize },
    /// An output that cannot be allocated.
    #[error("{arg}: the output needs {bytes} bytes, which cannot be allocated")]
    OutOfMemory { arg: &'static str, bytes: u128 },
    /// A size is zero, negative or larger than the documented limits (`limits`).
    #[error("{arg}: {msg}")]
    Limit { arg: &'static str, msg: String },
    /// Any other argument whose value is unusable (an unknown mode name, say).
    #[error("{arg}: {msg}")]
    Argument { arg: &'static str, msg: String },
    /// A valid request that persp does not implement (yet), such as the gradient of affine
    /// interpolation over a clipped triangle.
    #[error("{arg}: {msg}")]
    Unsupported { arg: &'static str, msg: String },
}

fn plural(noun: &str) -> String {
    match noun {
        "vertex" => "vertices".into(),
        other => format!("{other}s"),
    }
}

/// Which kind of mistake an [`Error`] is, for mapping to a host language's exception types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// A value that is wrong (Python `ValueError`).
    Value,
    /// An index out of range (Python `IndexError`).
    Index,
    /// An output too large to allocate (Python `MemoryError`).
    Memory,
    /// Not implemented for these inputs (Python `NotImplementedError`).
    Unsupported,
}

impl Error {
    /// The kind of mistake, so that bindings can pick an exception type in one place.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::IndexOutOfRange { .. } => ErrorKind::Index,
            Error::OutOfMemory { .. } => ErrorKind::Memory,
            Error::Unsupported { .. } => ErrorKind::Unsupported,
            _ => ErrorKind::Value,
        }
    }

    pub(crate) fn argument(arg: &'static str, msg: impl Into<String>) -> Self {
        Error::Argument { arg, msg: msg.into() }
    }
}

/// Results of persp's fallible operations.
pub type Result<T, E = Error> = std::result::Result<T, E>;
