//! `persp dataset`: implemented by the Python package (`persp.dataset`, which writes Parquet and
//! drives Ray); the `persp` console script of the package runs it before reaching this crate,
//! so here it only says where it is.

use anyhow::{Result, bail};

/// Render many meshes from many cameras into a dataset with a Parquet manifest.
///
/// This subcommand is part of the Python package: `pip install 'persp[dataset]'`, then run
/// `persp dataset --help` with the package's `persp` console script.
#[derive(clap::Args)]
pub struct Args {
    /// The arguments of `persp dataset` (see its --help in the Python package).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<String>,
}

pub fn run(_args: Args) -> Result<()> {
    bail!(
        "`persp dataset` is part of the Python package: install it with `pip install 'persp[dataset]'` and run its `persp` command (or `python -m persp.dataset`)"
    )
}
