//! `Topology`, `antialias` and `antialias_backward`, mirroring `persp_core::antialias`. dtypes are
//! coerced in `python/persp/antialias.py` (colours and upstream gradients share one float dtype,
//! positions are float32 or float64); here shapes are checked again, naming the argument.

use numpy::{PyArray2, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use persp_core::antialias::{Real, Silhouettes};
use persp_core::gl_layout::RowOrder;
use persp_core::{FragmentsRef, VertexIndex};
use pyo3::prelude::*;

use crate::convert::{Indices, rows, to_numpy, with_index_rows};
use crate::errors::{self, to_py};
use crate::fragments::Fragments;
use crate::gl_layout::row_order;
use crate::pool::{self, Pooled, lend};

/// The edge table of a triangle list (`persp_core::antialias::Topology`), built once.
#[pyclass(frozen, name = "Topology", module = "persp._persp")]
pub struct Topology {
    inner: persp_core::antialias::Topology,
}

#[pymethods]
impl Topology {
    #[new]
    fn new(py: Python<'_>, tri: Indices<'_>) -> PyResult<Self> {
        let inner = with_index_rows!(&tri, "tri", 3, |t| py.detach(|| persp_core::antialias::Topology::new(t))).map_err(to_py)?;
        Ok(Topology { inner })
    }

    #[getter]
    fn triangle_count(&self) -> usize {
        self.inner.triangle_count()
    }

    #[getter]
    fn edge_count(&self) -> usize {
        self.inner.edge_count()
    }

    /// `(E, 2)` int64: every distinct edge as (min, max) vertex ids, sorted.
    fn edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let flat: Vec<i64> = (0..self.inner.edge_count()).flat_map(|e| self.inner.edge(e).map(i64::from)).collect();
        to_numpy(py, (self.inner.edge_count(), 2), flat)
    }
}

/// Colours (or upstream gradients) of either float dtype, `(H, W, C)`.
#[derive(FromPyObject)]
pub enum Image<'py> {
    F32(PyReadonlyArray3<'py, f32>),
    F64(PyReadonlyArray3<'py, f64>),
}

/// Positions of either float dtype, `(N, 4)`.
#[derive(FromPyObject)]
pub enum Positions<'py> {
    F32(PyReadonlyArray2<'py, f32>),
    F64(PyReadonlyArray2<'py, f64>),
}

fn pixels<'a, T: numpy::Element>(arr: &'a PyReadonlyArray3<'_, T>, arg: &str) -> PyResult<&'a [T]> {
    arr.as_slice().map_err(|_| errors::not_contiguous(arg))
}

/// An `(H, W, C)` numpy array of `values`, lent from the output pool (`pool`): its memory goes
/// back there when numpy frees it.
fn image<'py, T: Pooled>(py: Python<'py>, shape: (usize, usize, usize), values: Vec<T>) -> PyResult<Bound<'py, PyAny>> {
    Ok(lend(py, shape, values)?.into_any())
}

/// An `(N, 4)` numpy array of `values`.
fn vectors<'py, T: numpy::Element>(py: Python<'py>, values: Vec<[T; 4]>) -> PyResult<Bound<'py, PyAny>> {
    Ok(to_numpy(py, (values.len(), 4), values.into_flattened())?.into_any())
}

/// Runs `f` on the borrowed inputs with the GIL released, after checking that the image of
/// `shape` fits `frags`.
#[allow(clippy::too_many_arguments)]
fn with_input<'py, R: Send>(
    py: Python<'py>,
    frags: &Bound<'py, Fragments>,
    shape: (usize, usize, usize),
    pos: &Positions<'py>,
    tri: &Indices<'py>,
    topology: Option<&Topology>,
    image_rows: RowOrder,
    f: impl FnOnce(Input<'_>) -> persp_core::Result<R> + Send,
) -> PyResult<R> {
    let res = Fragments::res_of(frags, "frags")?;
    if (shape.0, shape.1) != (res.height(), res.width()) {
        let msg = format!("expected an ({}, {}, C) image, the resolution of frags, got shape {shape:?}", res.height(), res.width());
        return Err(errors::value("color", msg));
    }
    let depth = frags.getattr("depth")?.extract::<PyReadonlyArray2<'py, f32>>()?;
    let depth = depth.as_slice().map_err(|_| errors::value("frags.depth", "must stay C-contiguous"))?;
    let pos = match pos {
        Positions::F32(p) => Pos::F32(rows::<f32, 4>(p, "pos")?),
        Positions::F64(p) => Pos::F64(rows::<f64, 4>(p, "pos")?),
    };
    let tri = match tri {
        Indices::I32(t) => Tri::I32(rows::<i32, 3>(t, "tri")?),
        Indices::I64(t) => Tri::I64(rows::<i64, 3>(t, "tri")?),
    };
    let topology = topology.map(|t| &t.inner);
    Fragments::with_view(frags, "frags", |view| py.detach(|| f(Input { view, depth, pos, tri, topology, image_rows })).map_err(to_py))
}

enum Pos<'a> {
    F32(&'a [[f32; 4]]),
    F64(&'a [[f64; 4]]),
}

enum Tri<'a> {
    I32(&'a [[i32; 3]]),
    I64(&'a [[i64; 3]]),
}

/// The borrowed inputs of either dtype, before the core checks them.
struct Input<'a> {
    view: FragmentsRef<'a>,
    depth: &'a [f32],
    pos: Pos<'a>,
    tri: Tri<'a>,
    topology: Option<&'a persp_core::antialias::Topology>,
    image_rows: RowOrder,
}

impl<'a> Input<'a> {
    fn silhouettes<P, I: VertexIndex>(&self, pos: &'a [[P; 4]], tri: &'a [[I; 3]]) -> Silhouettes<'a, P, I> {
        Silhouettes { frags: self.view, depth: self.depth, pos, tri, topology: self.topology, image_rows: self.image_rows }
    }
}

/// Calls `$body` with `$s` bound to the `Silhouettes` of `$input`'s dtypes.
macro_rules! dispatch {
    ($input:expr, |$s:ident| $body:expr) => {
        match (&$input.pos, &$input.tri) {
            (Pos::F32(p), Tri::I32(t)) => {
                let $s = $input.silhouettes(*p, *t);
                $body
            }
            (Pos::F32(p), Tri::I64(t)) => {
                let $s = $input.silhouettes(*p, *t);
                $body
            }
            (Pos::F64(p), Tri::I32(t)) => {
                let $s = $input.silhouettes(*p, *t);
                $body
            }
            (Pos::F64(p), Tri::I64(t)) => {
                let $s = $input.silhouettes(*p, *t);
                $body
            }
        }
    };
}

/// Gradients of positions in either dtype.
enum PosGrad {
    F32(Vec<[f32; 4]>),
    F64(Vec<[f64; 4]>),
}

/// Turns `pos`-typed gradients into the dtype-tagged result.
trait IntoPosGrad: Real {
    fn tag(v: Vec<[Self; 4]>) -> PosGrad;
}
impl IntoPosGrad for f32 {
    fn tag(v: Vec<[f32; 4]>) -> PosGrad {
        PosGrad::F32(v)
    }
}
impl IntoPosGrad for f64 {
    fn tag(v: Vec<[f64; 4]>) -> PosGrad {
        PosGrad::F64(v)
    }
}

/// The antialiased image, into a recycled buffer of the output pool (every value written) when it
/// has one of that length.
fn forward<C: Real + Pooled>(input: Input<'_>, color: &[C], channels: usize, threads: Option<usize>) -> persp_core::Result<Vec<C>> {
    pool::recycled_or(
        color.len(),
        |out| dispatch!(input, |s| persp_core::antialias::antialias_into(s, color, channels, threads, out)),
        || dispatch!(input, |s| persp_core::antialias::antialias(s, color, channels, threads)),
    )
}

fn backward<C: Real>(
    input: Input<'_>,
    color: &[C],
    grad: &[C],
    channels: usize,
    threads: Option<usize>,
) -> persp_core::Result<(Vec<C>, PosGrad)> {
    dispatch!(input, |s| persp_core::antialias::antialias_backward(s, color, grad, channels, threads)
        .map(|g| (g.color, IntoPosGrad::tag(g.pos))))
}

#[pyfunction]
#[pyo3(signature = (color, frags, pos, tri, topology, rows, threads))]
#[allow(clippy::too_many_arguments)]
pub fn antialias<'py>(
    py: Python<'py>,
    color: Image<'py>,
    frags: Bound<'py, Fragments>,
    pos: Positions<'py>,
    tri: Indices<'py>,
    topology: Option<PyRef<'py, Topology>>,
    rows: &str,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let topology = topology.as_deref();
    let image_rows = row_order(rows)?;
    match &color {
        Image::F32(c) => {
            let (shape, values) = (dims(c), pixels(c, "color")?);
            let out = with_input(py, &frags, shape, &pos, &tri, topology, image_rows, |i| forward(i, values, shape.2, threads))?;
            image(py, shape, out)
        }
        Image::F64(c) => {
            let (shape, values) = (dims(c), pixels(c, "color")?);
            let out = with_input(py, &frags, shape, &pos, &tri, topology, image_rows, |i| forward(i, values, shape.2, threads))?;
            image(py, shape, out)
        }
    }
}

#[pyfunction]
#[pyo3(signature = (grad_out, color, frags, pos, tri, topology, rows, threads))]
#[allow(clippy::too_many_arguments)]
pub fn antialias_backward<'py>(
    py: Python<'py>,
    grad_out: Image<'py>,
    color: Image<'py>,
    frags: Bound<'py, Fragments>,
    pos: Positions<'py>,
    tri: Indices<'py>,
    topology: Option<PyRef<'py, Topology>>,
    rows: &str,
    threads: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let topology = topology.as_deref();
    let image_rows = row_order(rows)?;
    let (grad_color, grad_pos) = match (&color, &grad_out) {
        (Image::F32(c), Image::F32(g)) => {
            let shape = same_shape(c, g)?;
            let (c, g) = (pixels(c, "color")?, pixels(g, "grad_out")?);
            let (gc, gp) = with_input(py, &frags, shape, &pos, &tri, topology, image_rows, |i| backward(i, c, g, shape.2, threads))?;
            (image(py, shape, gc)?, gp)
        }
        (Image::F64(c), Image::F64(g)) => {
            let shape = same_shape(c, g)?;
            let (c, g) = (pixels(c, "color")?, pixels(g, "grad_out")?);
            let (gc, gp) = with_input(py, &frags, shape, &pos, &tri, topology, image_rows, |i| backward(i, c, g, shape.2, threads))?;
            (image(py, shape, gc)?, gp)
        }
        _ => return Err(errors::value("grad_out", "expected the dtype of color")),
    };
    let grad_pos = match grad_pos {
        PosGrad::F32(v) => vectors(py, v)?,
        PosGrad::F64(v) => vectors(py, v)?,
    };
    Ok((grad_color, grad_pos))
}

fn dims<T: numpy::Element>(arr: &PyReadonlyArray3<'_, T>) -> (usize, usize, usize) {
    let s = arr.shape();
    (s[0], s[1], s[2])
}

/// The shape of `color`, which `grad_out` must have too.
fn same_shape<T: numpy::Element>(color: &PyReadonlyArray3<'_, T>, grad: &PyReadonlyArray3<'_, T>) -> PyResult<(usize, usize, usize)> {
    if color.shape() != grad.shape() {
        return Err(errors::value("grad_out", format!("expected the shape of color {:?}, got {:?}", color.shape(), grad.shape())));
    }
    Ok(dims(color))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Topology>()?;
    m.add_function(wrap_pyfunction!(antialias, m)?)?;
    m.add_function(wrap_pyfunction!(antialias_backward, m)?)?;
    Ok(())
}
