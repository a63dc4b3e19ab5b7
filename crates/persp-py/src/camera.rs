//! `persp.Camera`: a view and a lens whose depth planes may be left to fit the mesh rendered.

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use persp_core::Resolution;
use persp_io::camera::{self, Lens};
use persp_io::glam::{DMat4, DVec3};
use persp_io::views;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::rows;
use crate::errors::{io_to_py, to_py};

/// A camera (see `persp.Camera` in `python/persp/camera.py` for the documentation): the view and
/// lens of `persp_io::camera`, and the depth planes, each `None` until fitted to what is drawn.
#[pyclass(module = "persp._persp", frozen)]
#[derive(Clone, Debug)]
pub struct Camera {
    /// World to camera, OpenGL frame (x right, y up, looking down -z).
    view: DMat4,
    lens: Lens,
    near: Option<f64>,
    far: Option<f64>,
}

fn mat(m: [[f64; 4]; 4]) -> DMat4 {
    DMat4::from_cols_array_2d(&m).transpose()
}

impl Camera {
    /// The camera, depth planes fitted to `sphere` where not given.
    pub fn resolve(&self, sphere: (DVec3, f64)) -> PyResult<camera::Camera> {
        views::fitted(self.view, self.lens, sphere, (self.near, self.far)).map_err(io_to_py)
    }

    fn new(view: DMat4, lens: Lens, near: Option<f64>, far: Option<f64>) -> PyResult<Camera> {
        let cam = Camera { view, lens, near, far };
        // Check the planes now (with stand-ins where they are left to fit), so that a bad
        // argument fails where it is given.
        let probe = Camera {
            near: near.or(far.map(|f| f * 0.5)).or(Some(0.5)),
            far: far.or(near.map(|n| n * 2.0 + 1.0)).or(Some(2.0)),
            ..cam.clone()
        };
        probe.resolve((DVec3::ZERO, 1.0))?;
        Ok(cam)
    }
}

/// A perspective lens, or an orthographic one `ortho` high, with the aspect fixed if given.
fn look_at_lens(fov: f64, ortho: Option<f64>, aspect: Option<f64>) -> PyResult<Lens> {
    let lens = match ortho {
        Some(height) => Lens::orthographic(height),
        None => Lens::perspective(fov),
    };
    let lens = match aspect {
        Some(a) => lens.and_then(|l| l.with_aspect(a)),
        None => lens,
    };
    lens.map_err(io_to_py)
}

fn points_sphere(points: &[[f32; 3]]) -> (DVec3, f64) {
    let mesh = persp_io::Mesh::new(persp_io::MeshData { positions: points.to_vec(), ..Default::default() });
    mesh.map_or((DVec3::ZERO, 1.0), |m| views::sphere(&m))
}

/// The points (N, 3) as a mesh of no triangles, for the framing functions of `views`.
fn points_mesh(points: &PyReadonlyArray2<'_, f32>) -> PyResult<persp_io::Mesh> {
    let pts: &[[f32; 3]] = rows(points, "points")?;
    persp_io::Mesh::new(persp_io::MeshData { positions: pts.to_vec(), ..Default::default() }).map_err(io_to_py)
}

/// Framed cameras with their depth planes left to fit what is rendered.
fn unfitted(cams: persp_io::Result<Vec<camera::Camera>>) -> PyResult<Vec<Camera>> {
    cams.map_err(io_to_py)?.into_iter().map(|c| Camera::new(c.view, c.projection.lens(), None, None)).collect()
}

#[pymethods]
impl Camera {
    #[staticmethod]
    #[pyo3(signature = (eye, target, up, fov, ortho, aspect, near, far))]
    #[allow(clippy::too_many_arguments)]
    fn look_at(
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
        fov: f64,
        ortho: Option<f64>,
        aspect: Option<f64>,
        near: Option<f64>,
        far: Option<f64>,
    ) -> PyResult<Camera> {
        let view = camera::look_at_view(eye.into(), target.into(), up.into()).map_err(io_to_py)?;
        Camera::new(view, look_at_lens(fov, ortho, aspect)?, near, far)
    }

    #[staticmethod]
    #[pyo3(signature = (view, fov, ortho, aspect, near, far))]
    fn from_view(
        view: [[f64; 4]; 4],
        fov: f64,
        ortho: Option<f64>,
        aspect: Option<f64>,
        near: Option<f64>,
        far: Option<f64>,
    ) -> PyResult<Camera> {
        let view = mat(view);
        camera::check_rigid(&view, "view").map_err(io_to_py)?;
        Camera::new(view, look_at_lens(fov, ortho, aspect)?, near, far)
    }

    #[staticmethod]
    #[pyo3(signature = (fx, fy, cx, cy, width, height, extrinsics, near, far))]
    #[allow(clippy::too_many_arguments)]
    fn from_intrinsics(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        width: usize,
        height: usize,
        extrinsics: [[f64; 4]; 4],
        near: Option<f64>,
        far: Option<f64>,
    ) -> PyResult<Camera> {
        let view = camera::view_from_opencv(mat(extrinsics)).map_err(io_to_py)?;
        Camera::new(view, Lens::pinhole(fx, fy, cx, cy, width, height).map_err(io_to_py)?, near, far)
    }

    /// The default framing of `points` (the whole set in view).
    #[staticmethod]
    #[pyo3(signature = (points, direction, fov, ortho, aspect))]
    fn fit(points: PyReadonlyArray2<'_, f32>, direction: Option<[f64; 3]>, fov: f64, ortho: bool, aspect: f64) -> PyResult<Camera> {
        let cam = views::framed(&points_mesh(&points)?, direction.map(Into::into), ortho, fov, aspect).map_err(io_to_py)?;
        Camera::new(cam.view, cam.projection.lens(), None, None)
    }

    /// `n` cameras framing `points` from around the vertical axis (`persp_io::views::orbit`).
    #[staticmethod]
    #[pyo3(signature = (points, n, direction, fov, ortho, aspect))]
    fn orbit(
        points: PyReadonlyArray2<'_, f32>,
        n: usize,
        direction: Option<[f64; 3]>,
        fov: f64,
        ortho: bool,
        aspect: f64,
    ) -> PyResult<Vec<Camera>> {
        let mesh = points_mesh(&points)?;
        unfitted(views::orbit(&mesh, n, direction.map(Into::into), ortho, fov, aspect))
    }

    /// `n` cameras framing `points` from seeded uniform directions (`persp_io::views::sphere_views`).
    #[staticmethod]
    #[pyo3(signature = (points, n, seed, fov, ortho, aspect))]
    fn sphere(points: PyReadonlyArray2<'_, f32>, n: usize, seed: u64, fov: f64, ortho: bool, aspect: f64) -> PyResult<Vec<Camera>> {
        let mesh = points_mesh(&points)?;
        unfitted(views::sphere_views(&mesh, n, seed, ortho, fov, aspect))
    }

    /// The cameras of a camera file (`persp_io::views::read_cameras`: the format `persp render
    /// --cameras` reads), `points` giving the default target and checking the planes; planes the
    /// file leaves out stay unset.
    #[staticmethod]
    #[pyo3(signature = (path, points))]
    fn load(py: Python<'_>, path: PathBuf, points: PyReadonlyArray2<'_, f32>) -> PyResult<Vec<Camera>> {
        let mesh = points_mesh(&points)?;
        let entries = py.detach(|| views::read_cameras(&path, &mesh)).map_err(io_to_py)?;
        entries.into_iter().map(|e| Camera::new(e.view, e.lens, e.near, e.far)).collect()
    }

    /// Clip-space positions (N, 4) of world points (N, 3); `size` = (height, width) supplies the
    /// aspect when the camera has none; unset depth planes fit the points.
    #[pyo3(signature = (points, height, width))]
    fn project<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        height: Option<i64>,
        width: Option<i64>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let pts: &[[f32; 3]] = rows(&points, "points")?;
        let res = size(height, width)?;
        let cam = self.resolve(points_sphere(pts))?;
        let clip = cam.project(pts, res).map_err(io_to_py)?;
        Ok(Array2::from_shape_vec((clip.len(), 4), clip.into_flattened())
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py))
    }

    /// The 4x4 world-to-clip matrix (row-major); `points` fit unset depth planes.
    #[pyo3(signature = (height, width, points))]
    fn clip_from_world<'py>(
        &self,
        py: Python<'py>,
        height: Option<i64>,
        width: Option<i64>,
        points: Option<PyReadonlyArray2<'py, f32>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let sphere = match &points {
            Some(p) => points_sphere(rows(p, "points")?),
            None if self.near.is_some() && self.far.is_some() => (DVec3::ZERO, 1.0),
            None => return Err(PyValueError::new_err("near/far: not set; give them to the camera, or pass the points to fit them to")),
        };
        let m = self.resolve(sphere)?.clip_from_world(size(height, width)?).map_err(io_to_py)?;
        Ok(to_np(py, m))
    }

    /// World to camera (OpenGL frame: x right, y up, looking down -z), 4x4 row-major.
    #[getter]
    fn view_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_np(py, self.view)
    }

    #[getter]
    fn eye(&self) -> [f64; 3] {
        self.view.inverse().transform_point3(DVec3::ZERO).to_array()
    }

    #[getter]
    fn forward(&self) -> [f64; 3] {
        self.view.inverse().transform_vector3(DVec3::NEG_Z).normalize().to_array()
    }

    #[getter]
    fn near(&self) -> Option<f64> {
        self.near
    }

    #[getter]
    fn far(&self) -> Option<f64> {
        self.far
    }

    #[getter]
    fn kind(&self) -> &'static str {
        match self.lens {
            Lens::Perspective { .. } => "perspective",
            Lens::Orthographic { .. } => "orthographic",
            Lens::Pinhole { .. } => "pinhole",
        }
    }

    /// The pinhole image size (height, width), if any.
    #[getter]
    fn image_size(&self) -> Option<(usize, usize)> {
        match self.lens {
            Lens::Pinhole { width, height, .. } => Some((height, width)),
            _ => None,
        }
    }

    fn __repr__(&self) -> String {
        let e = self.eye();
        let py = |v: Option<f64>| v.map_or_else(|| "None".to_owned(), |v| format!("{v}"));
        format!("Camera({}, eye=({:.4}, {:.4}, {:.4}), near={}, far={})", self.kind(), e[0], e[1], e[2], py(self.near), py(self.far))
    }
}

fn size(height: Option<i64>, width: Option<i64>) -> PyResult<Option<Resolution>> {
    match (height, width) {
        (Some(h), Some(w)) => Ok(Some(Resolution::new(h, w).map_err(to_py)?)),
        (None, None) => Ok(None),
        _ => Err(PyValueError::new_err("size: expected (height, width)")),
    }
}

fn to_np(py: Python<'_>, m: DMat4) -> Bound<'_, PyArray2<f64>> {
    let rows: Vec<f64> = m.transpose().to_cols_array().to_vec();
    Array2::from_shape_vec((4, 4), rows).expect("16 values").into_pyarray(py)
}
