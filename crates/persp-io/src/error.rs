//! Errors of file input and output, each naming the file and, for a parse error, where in it.
//!
//! Grouped by whose fault they are (as the `image` crate does): the operating system's
//! ([`IoError::Io`]), the file's ([`IoError::Parse`], [`IoError::Limit`]), a feature persp
//! does not read ([`IoError::Unsupported`]), and the caller's ([`IoError::Core`],
//! [`IoError::Argument`]).

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a parse error is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line of a text file.
    Line(usize),
    /// A 0-based byte offset into a binary file.
    Byte(u64),
    /// The file as a whole (a missing section, say).
    File,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}: "),
            Location::Byte(n) => write!(f, "byte {n}: "),
            Location::File => Ok(()),
        }
    }
}

/// What went wrong reading or writing a file.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused (missing file, permissions, disk full).
    /// (`err`, not `source`: the message already includes it, so error chains don't repeat it.)
    #[error("{}: {err}", path.display())]
    Io { path: PathBuf, err: std::io::Error },
    /// The file is malformed or truncated.
    #[error("{}: {at}{msg}", path.display())]
    Parse { path: PathBuf, at: Location, msg: String },
    /// The file uses a feature persp does not read or write.
    #[error("{}: unsupported: {what}", path.display())]
    Unsupported { path: PathBuf, what: String },
    /// The file claims more data than it holds or than persp accepts; refused before allocating.
    #[error("{}: {msg}", path.display())]
    Limit { path: PathBuf, msg: String },
    /// An argument of the call is unusable (an array of the wrong shape, say).
    #[error("{arg}: {msg}")]
    Argument { arg: &'static str, msg: String },
    /// The data failed one of the core pipeline's checks.
    #[error(transparent)]
    Core(#[from] persp_core::Error),
}

impl IoError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        IoError::Io { path: path.to_owned(), err: source }
    }

    pub(crate) fn parse(path: &Path, at: Location, msg: impl Into<String>) -> Self {
        IoError::Parse { path: path.to_owned(), at, msg: msg.into() }
    }

    pub(crate) fn unsupported(path: &Path, what: impl Into<String>) -> Self {
        IoError::Unsupported { path: path.to_owned(), what: what.into() }
    }

    pub(crate) fn limit(path: &Path, msg: impl Into<String>) -> Self {
        IoError::Limit { path: path.to_owned(), msg: msg.into() }
    }

    pub(crate) fn argument(arg: &'static str, msg: impl Into<String>) -> Self {
        IoError::Argument { arg, msg: msg.into() }
    }
}

/// Results of persp-io's fallible operations.
pub type Result<T, E = IoError> = std::result::Result<T, E>;
