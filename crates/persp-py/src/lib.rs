//! Python bindings of persp, built by maturin as `persp._persp`. The typed, documented API is the
//! `persp` package in `python/persp`; this module mirrors the core crate module by module.

mod convert;
mod errors;
mod lines;
mod mesh;
mod raster;
mod texture;
mod tools;

use pyo3::prelude::*;

#[pymodule]
fn _persp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_THREADS", persp_core::threads::MAX_THREADS)?;
    m.add_class::<raster::Fragments>()?;
    m.add_function(wrap_pyfunction!(raster::rasterize, m)?)?;
    m.add_function(wrap_pyfunction!(raster::interpolate, m)?)?;
    tools::register(m)?;
    mesh::register(m)?;
    lines::register(m)?;
    texture::register(m)?;
    Ok(())
}
