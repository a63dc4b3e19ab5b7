//! Meshes, cameras, rendering and saving: `persp_io` and `persp_core::camera` for Python.
//! The typed wrappers are in `python/persp/mesh.py`.

mod camera;

use std::collections::HashMap;
use std::sync::Arc;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use persp_core::{CullMode, Resolution};
use persp_io::{Array, ArrayData, Background, Colormap, Filter, IoError, Material, Mesh, MeshData, RenderOptions, Shade, Texture};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::rows;

pub use camera::Camera;

/// An I/O error as the Python exception it calls for.
pub fn io_to_py(err: IoError) -> PyErr {
    match err {
        IoError::Io { err: ref e, .. } if e.kind() == std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(err.to_string()),
        IoError::Io { .. } => PyOSError::new_err(err.to_string()),
        IoError::Core(core) => crate::errors::to_py(core),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn array_to_py<'py>(py: Python<'py>, a: Array) -> PyResult<Bound<'py, PyAny>> {
    let shape = IxDyn(a.shape());
    let bad = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
    Ok(match a.into_data() {
        ArrayData::F32(v) => ArrayD::from_shape_vec(shape, v).map_err(bad)?.into_pyarray(py).into_any(),
        ArrayData::I32(v) => ArrayD::from_shape_vec(shape, v).map_err(bad)?.into_pyarray(py).into_any(),
        ArrayData::U8(v) => ArrayD::from_shape_vec(shape, v).map_err(bad)?.into_pyarray(py).into_any(),
        ArrayData::U16(v) => ArrayD::from_shape_vec(shape, v).map_err(bad)?.into_pyarray(py).into_any(),
    })
}

fn vec_to_py<'py, T: numpy::Element>(py: Python<'py>, shape: &[usize], v: Vec<T>) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    Ok(ArrayD::from_shape_vec(IxDyn(shape), v).map_err(|e| PyValueError::new_err(e.to_string()))?.into_pyarray(py))
}

/// Loads a mesh file; returns a dict of numpy arrays, `materials` and `warnings`.
#[pyfunction]
fn load_mesh(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Py<PyDict>> {
    let loaded = py.detach(|| persp_io::load_mesh(&path)).map_err(io_to_py)?;
    let (warnings, data) = (loaded.warnings, loaded.mesh.into_data());
    let n = data.positions.len();
    let d = PyDict::new(py);
    d.set_item("positions", vec_to_py(py, &[n, 3], data.positions.into_flattened())?)?;
    d.set_item("normals", data.normals.map(|v| vec_to_py(py, &[n, 3], v.into_flattened())).transpose()?)?;
    d.set_item("uvs", data.uvs.map(|v| vec_to_py(py, &[n, 2], v.into_flattened())).transpose()?)?;
    d.set_item("colors", data.colors.map(|v| vec_to_py(py, &[n, 4], v.into_flattened())).transpose()?)?;
    let m = data.triangles.len();
    let tri: Vec<i64> = data.triangles.into_flattened().into_iter().map(i64::from).collect();
    d.set_item("triangles", vec_to_py(py, &[m, 3], tri)?)?;
    d.set_item("material_ids", vec_to_py(py, &[m], data.material_ids.into_iter().map(|i| i as i32).collect())?)?;
    let mut materials = Vec::new();
    for mat in data.materials {
        let md = PyDict::new(py);
        md.set_item("name", mat.name)?;
        md.set_item("diffuse", mat.diffuse.to_vec())?;
        md.set_item("texture_path", mat.texture_path.map(|p| p.display().to_string()))?;
        let tex = mat.texture.map(|t| vec_to_py(py, &[t.height as usize, t.width as usize, 4], t.texels.as_flattened().to_vec())).transpose()?;
        md.set_item("texture", tex)?;
        materials.push(md);
    }
    d.set_item("materials", materials)?;
    d.set_item("warnings", warnings)?;
    Ok(d.unbind())
}

/// One material from Python: name, RGBA diffuse, optional (H, W, 4) uint8 texture.
type PyMaterial<'py> = (String, [f32; 4], Option<PyReadonlyArray3<'py, u8>>);

/// The mesh arrays of `persp.Mesh` (converted by `python/persp/mesh.py`) as a checked Mesh.
#[allow(clippy::too_many_arguments)]
fn mesh_from_arrays(
    positions: &PyReadonlyArray2<f32>,
    triangles: &PyReadonlyArray2<i64>,
    normals: Option<&PyReadonlyArray2<f32>>,
    uvs: Option<&PyReadonlyArray2<f32>>,
    colors: Option<&PyReadonlyArray2<f32>>,
    material_ids: Option<&PyReadonlyArray1<i64>>,
    materials: Vec<PyMaterial>,
) -> PyResult<Mesh> {
    let pos: &[[f32; 3]] = rows(positions, "positions")?;
    let tri: &[[i64; 3]] = rows(triangles, "triangles")?;
    let tri = persp_core::input::validate_indices("triangles", "triangle", tri, pos.len()).map_err(crate::errors::to_py)?;
    let ids = match material_ids {
        Some(ids) => {
            let ids = ids.as_slice().map_err(|_| PyValueError::new_err("material_ids: expected a C-contiguous array"))?;
            let count = materials.len().max(1);
            ids.iter()
                .enumerate()
                .map(|(t, &m)| {
                    u32::try_from(m).ok().filter(|&m| (m as usize) < count).ok_or_else(|| {
                        pyo3::exceptions::PyIndexError::new_err(format!("material_ids: triangle {t} uses material {m}, but there are {count} materials"))
                    })
                })
                .collect::<PyResult<Vec<u32>>>()?
        }
        None => Vec::new(),
    };
    let materials = materials
        .into_iter()
        .map(|(name, diffuse, tex)| {
            let texture = tex
                .map(|t| -> PyResult<Arc<Texture>> {
                    let shape = t.shape();
                    if shape[2] != 4 {
                        return Err(PyValueError::new_err(format!("materials: texture of {name:?}: expected (H, W, 4) uint8, got shape {shape:?}")));
                    }
                    let texels: &[[u8; 4]] = bytemuck::cast_slice(t.as_slice().map_err(|_| PyValueError::new_err("materials: texture must be C-contiguous"))?);
                    Ok(Arc::new(Texture { width: shape[1] as u32, height: shape[0] as u32, texels: texels.to_vec() }))
                })
                .transpose()?;
            Ok(Material { name, diffuse, texture_path: None, texture })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let opt = |a: Option<&PyReadonlyArray2<f32>>, arg: &'static str, k: usize| -> PyResult<Option<Vec<f32>>> {
        a.map(|a| {
            let shape = a.shape();
            if shape[1] != k {
                return Err(PyValueError::new_err(format!("{arg}: expected an (N, {k}) array, got shape {shape:?}")));
            }
            Ok(a.as_slice().map_err(|_| PyValueError::new_err(format!("{arg}: expected a C-contiguous array")))?.to_vec())
        })
        .transpose()
    };
    let chunk3 = |v: Vec<f32>| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
    let data = MeshData {
        positions: pos.to_vec(),
        normals: opt(normals, "normals", 3)?.map(chunk3),
        uvs: opt(uvs, "uvs", 2)?.map(|v| v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()),
        colors: opt(colors, "colors", 4)?.map(|v| v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()),
        triangles: tri,
        material_ids: ids,
        materials,
    };
    Mesh::new(data).map_err(io_to_py)
}

fn parse<T: std::str::FromStr<Err = E>, E: std::fmt::Display>(s: &str) -> PyResult<T> {
    s.parse::<T>().map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Renders mesh arrays; returns every G-buffer array (`image` among them) and the depth range.
#[pyfunction]
#[pyo3(signature = (positions, triangles, normals, uvs, colors, material_ids, materials, camera, height, width, shade, filter, colormap, legend, cull, background, threads))]
#[allow(clippy::too_many_arguments)]
fn render<'py>(
    py: Python<'py>,
    positions: PyReadonlyArray2<'py, f32>,
    triangles: PyReadonlyArray2<'py, i64>,
    normals: Option<PyReadonlyArray2<'py, f32>>,
    uvs: Option<PyReadonlyArray2<'py, f32>>,
    colors: Option<PyReadonlyArray2<'py, f32>>,
    material_ids: Option<PyReadonlyArray1<'py, i64>>,
    materials: Vec<PyMaterial<'py>>,
    camera: PyRef<'py, Camera>,
    height: i64,
    width: i64,
    shade: &str,
    filter: &str,
    colormap: &str,
    legend: bool,
    cull: &str,
    background: &str,
    threads: Option<usize>,
) -> PyResult<(Bound<'py, PyDict>, Option<(f32, f32)>)> {
    let mesh = mesh_from_arrays(&positions, &triangles, normals.as_ref(), uvs.as_ref(), colors.as_ref(), material_ids.as_ref(), materials)?;
    let res = Resolution::new(height, width).map_err(crate::errors::to_py)?;
    let opts = RenderOptions {
        shade: parse::<Shade, _>(shade)?,
        filter: parse::<Filter, _>(filter)?,
        colormap: parse::<Colormap, _>(colormap)?,
        legend,
        cull: parse::<CullMode, _>(cull)?,
        background: parse::<Background, _>(background)?,
        threads,
    };
    let cam = camera.resolve(persp_io::views::sphere(&mesh))?;
    let out = py.detach(|| persp_io::render(&mesh, &cam, res, &opts)).map_err(io_to_py)?;
    let d = PyDict::new(py);
    for a in out.gbuffer {
        d.set_item(a.name().to_string(), array_to_py(py, a)?)?;
    }
    Ok((d, out.depth_range))
}

/// A numpy array (float32, int32, uint8 or uint16, as `mesh.py` converts them) as an Array.
fn array_from_py(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Array> {
    macro_rules! try_dtype {
        ($t:ty, $variant:ident) => {
            if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<$t>>() {
                let data = a.as_slice().map_err(|_| PyValueError::new_err(format!("{name}: expected a C-contiguous array")))?.to_vec();
                return Array::new(name, a.shape().to_vec(), ArrayData::$variant(data)).map_err(io_to_py);
            }
        };
    }
    try_dtype!(f32, F32);
    try_dtype!(i32, I32);
    try_dtype!(u8, U8);
    try_dtype!(u16, U16);
    Err(PyTypeError::new_err(format!("{name}: expected a float32, int32, uint8 or uint16 array")))
}

/// Saves one array (`save_array`) or a dict of them (`save_arrays`), by extension.
#[pyfunction]
fn save(py: Python<'_>, path: std::path::PathBuf, arrays: HashMap<String, Bound<'_, PyAny>>, several: bool) -> PyResult<()> {
    let mut list: Vec<Array> = arrays.iter().map(|(k, v)| array_from_py(k, v)).collect::<PyResult<_>>()?;
    // Dict order is lost in the HashMap; write arrays sorted by name for reproducible files.
    list.sort_by(|a, b| a.name().cmp(b.name()));
    py.detach(|| if several { persp_io::save_arrays(&path, &list) } else { persp_io::save_array(&path, &list[0]) }).map_err(io_to_py)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Camera>()?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(save, m)?)?;
    Ok(())
}
