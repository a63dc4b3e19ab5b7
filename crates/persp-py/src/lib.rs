//! Python bindings of persp, built by maturin as `persp._persp`. The typed, documented API is the
//! `persp` package in `python/persp`; this module mirrors the core crate area by area:
//!
//! | file | wraps |
//! |------|-------|
//! | [`fragments`] | `persp_core::fragments`: the `Fragments` G-buffer every drawing call returns or draws over |
//! | [`pipeline`] | `persp_core::pipeline`: `rasterize` |
//! | [`interpolate`] | `persp_core::interpolate` and `derivatives` |
//! | [`texture`] | `persp_core::texture` |
//! | [`texture_grad`] | `persp_core::grad::texture`: `texture_backward` |
//! | [`grad`] | `persp_core::grad`: `rasterize_backward`, `interpolate_backward` |
//! | [`gl_layout`] | `persp_core::gl_layout`: nvdiffrast's `rast`/`rast_db` and the backward passes in that layout |
//! | [`lines`] | `persp_core::lines` |
//! | [`antialias`] | `persp_core::antialias`: `Topology`, `antialias`, `antialias_backward` |
//! | [`camera`] | the camera model |
//! | [`io`] | `persp_io`: loading, meshes, rendering, saving |
//! | [`tools`] | the command line and the benchmark's write floor |
//!
//! Shared by them: [`convert`] (numpy arrays in and out, the index-dtype dispatch), [`errors`]
//! (every Python exception) and [`pool`] (the recycled memory of the planes plain calls return).

mod antialias;
mod camera;
mod convert;
mod errors;
mod fragments;
mod gl_layout;
mod grad;
mod interpolate;
mod io;
mod lines;
mod pipeline;
mod pool;
mod texture;
mod texture_grad;
mod tools;

use pyo3::prelude::*;

#[pymodule]
fn _persp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<camera::Camera>()?;
    pipeline::register(m)?;
    interpolate::register(m)?;
    lines::register(m)?;
    texture::register(m)?;
    texture_grad::register(m)?;
    grad::register(m)?;
    gl_layout::register(m)?;
    antialias::register(m)?;
    io::register(m)?;
    tools::register(m)?;
    Ok(())
}
