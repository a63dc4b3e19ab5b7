//! Stage 1, **validate**: user arrays become types whose guarantees every later stage relies on.
//!
//! Nothing after this module checks its input again, so each type documents what it guarantees.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::limits::{MAX_PIXELS, MAX_PRIMITIVES, MAX_SIDE, MAX_VERTICES};
use crate::threads;

/// An image size in pixels.
///
/// # Guarantees
/// `1 <= height, width <= MAX_SIDE` and `height * width <= MAX_PIXELS`.
///
/// ```
/// use persp_core::Resolution;
/// let res = Resolution::new(1080, 1920).unwrap();
/// assert_eq!(res.pixels(), 1080 * 1920);
/// assert!(Resolution::new(0, 10).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Resolution {
    height: usize,
    width: usize,
}

impl Resolution {
    /// Checks a (height, width) pair against the limits. Takes `i64` so that negative sizes from
    /// a host language arrive here and get a clear message.
    pub fn new(height: i64, width: i64) -> Result<Self> {
        let side = |v: i64, name: &str| -> Result<usize> {
            if v <= 0 || v as u64 > MAX_SIDE as u64 {
                return Err(Error::Limit { arg: "resolution", msg: format!("{name} must be between 1 and {MAX_SIDE} pixels, got {v}") });
            }
            Ok(v as usize)
        };
        let (height, width) = (side(height, "height")?, side(width, "width")?);
        if height * width > MAX_PIXELS {
            return Err(Error::Limit {
                arg: "resolution",
                msg: format!("{height} x {width} is {} pixels, more than the limit of {MAX_PIXELS}", height * width),
            });
        }
        Ok(Resolution { height, width })
    }

    pub fn height(self) -> usize {
        self.height
    }

    pub fn width(self) -> usize {
        self.width
    }

    pub fn pixels(self) -> usize {
        self.height * self.width
    }
}

/// Which triangles to discard by winding. Front faces are counter-clockwise in NDC (x right,
/// y up), as OpenGL's default `glFrontFace(GL_CCW)`.
///
/// ```
/// use persp_core::CullMode;
/// assert_eq!("back".parse::<CullMode>().unwrap(), CullMode::Back);
/// assert!("sideways".parse::<CullMode>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CullMode {
    #[default]
    None,
    Back,
    Front,
}

impl std::str::FromStr for CullMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(CullMode::None),
            "back" => Ok(CullMode::Back),
            "front" => Ok(CullMode::Front),
            _ => Err(Error::argument("cull", format!("expected \"none\", \"back\" or \"front\", got {s:?}"))),
        }
    }
}

/// An index type that vertex indices may arrive in (host languages hand over `int32` or `int64`).
pub trait VertexIndex: Copy + Send + Sync {
    fn to_i64(self) -> i64;

    /// The index as `u32`, any value outside `0..=u32::MAX` becoming `u32::MAX` (never a valid
    /// vertex, as there are at most `MAX_VERTICES = u32::MAX` of them), so a range check of the
    /// result is a range check of the index.
    fn to_u32_or_max(self) -> u32;
}
impl VertexIndex for i32 {
    fn to_i64(self) -> i64 {
        self as i64
    }
    fn to_u32_or_max(self) -> u32 {
        // Negative values wrap to `2^31..`, beyond `MAX_VERTICES` too; a bit cast vectorizes.
        self as u32
    }
}
impl VertexIndex for i64 {
    fn to_i64(self) -> i64 {
        self
    }
    fn to_u32_or_max(self) -> u32 {
        u32::try_from(self).unwrap_or(u32::MAX)
    }
}
impl VertexIndex for u32 {
    fn to_i64(self) -> i64 {
        self as i64
    }
    fn to_u32_or_max(self) -> u32 {
        self
    }
}

/// Copies the indices to `u32`, then checks that every index of every primitive of the copy is in
/// `0..vertex_count`. `what` names one primitive in messages ("triangle", "segment").
///
/// The caller's array is read once, before the check: a host language may let another thread
/// write it while a call runs, and the values checked must be the values used, so such a write
/// can give a wrong picture but never an index out of range.
pub fn validate_indices<I: VertexIndex, const K: usize>(
    arg: &'static str,
    what: &'static str,
    indices: &[[I; K]],
    vertex_count: usize,
) -> Result<Vec<[u32; K]>> {
    checked_indices(arg, what, indices, vertex_count, Pass::Serial)
}

/// Where the checks run: on the calling thread, or split over the rayon pool the caller
/// installed (the call's own workers). Either way the copy and the verdict are the same, and a
/// culprit is searched for in index order, so errors name the same one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    Serial,
    Parallel,
}

/// Values per piece of a parallel check: large enough that splitting costs nothing.
const PIECE: usize = 1 << 16;

impl Pass {
    /// `f` of `values`; if parallel, `f` of pieces of them on the pool, combined with `join`
    /// (whose identity is `none`).
    fn fold<T: Sync, R: Copy + Send + Sync>(
        self,
        values: &[T],
        f: impl Fn(&[T]) -> R + Sync + Send,
        join: impl Fn(R, R) -> R + Sync + Send,
        none: R,
    ) -> R {
        match self {
            Pass::Serial => f(values),
            Pass::Parallel => values.par_chunks(PIECE).map(f).reduce(|| none, join),
        }
    }
}

fn checked_indices<I: VertexIndex, const K: usize>(
    arg: &'static str,
    what: &'static str,
    indices: &[[I; K]],
    vertex_count: usize,
    pass: Pass,
) -> Result<Vec<[u32; K]>> {
    if indices.len() > MAX_PRIMITIVES {
        return Err(Error::Limit { arg, msg: format!("{} {what}s is more than the limit of {MAX_PRIMITIVES}", indices.len()) });
    }
    let mut copy = Vec::new();
    copy.try_reserve_exact(indices.len()).map_err(|_| Error::OutOfMemory { arg, bytes: indices.len() as u128 * K as u128 * 4 })?;
    let to_u32 = |prim: &[I; K]| prim.map(I::to_u32_or_max);
    match pass {
        Pass::Serial => copy.extend(indices.iter().map(to_u32)),
        Pass::Parallel => copy.par_extend(indices.par_iter().map(to_u32)),
    }
    let count = vertex_count.min(MAX_VERTICES) as u64;
    // One branch-free pass (the largest index: it vectorizes), and the search for the culprit
    // only if there is one: a million triangles are checked on every frame.
    let largest = pass.fold(copy.as_flattened(), |c| c.iter().fold(0u32, |m, &i| m.max(i)), u32::max, 0);
    if (largest as u64) < count {
        return Ok(copy);
    }
    // (With no vertices and no primitives, `largest` is 0 and there is no culprit.)
    let Some((element, k)) = copy.iter().enumerate().find_map(|(e, prim)| Some((e, prim.iter().position(|&i| i as u64 >= count)?))) else {
        return Ok(copy);
    };
    // The caller's value for the message (it shows negative and huge indices as given), unless
    // another thread has since written a valid one there.
    let given = indices[element][k].to_i64();
    let index = if given < 0 || given as u64 >= count { given } else { copy[element][k] as i64 };
    Err(Error::IndexOutOfRange { arg, what, element, target: "vertex", index, count: vertex_count })
}

/// Checks that every clip-space vertex is finite.
pub fn validate_positions(arg: &'static str, pos: &[[f32; 4]]) -> Result<()> {
    checked_positions(arg, pos, Pass::Serial)
}

fn checked_positions(arg: &'static str, pos: &[[f32; 4]], pass: Pass) -> Result<()> {
    if pos.len() > MAX_VERTICES {
        return Err(Error::Limit { arg, msg: format!("{} vertices is more than the limit of {MAX_VERTICES}", pos.len()) });
    }
    // As for indices: one branch-free pass, then the search only if some value is not finite.
    if pass.fold(pos.as_flattened(), |c| c.iter().fold(true, |ok, c| ok & c.is_finite()), |a, b| a & b, true) {
        return Ok(());
    }
    match pos.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        Some(index) => Err(Error::NonFinite { arg, what: "vertex", index, value: format!("{:?}", pos[index]) }),
        None => Ok(()),
    }
}

/// Clip-space triangles, validated.
///
/// # Guarantees
/// - every position is finite (`x, y, z, w` of `pos`);
/// - every index of `tri` is `< pos.len()`;
/// - at most `MAX_PRIMITIVES` triangles.
///
/// ```
/// use persp_core::ClipMesh;
/// let pos = [[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
/// let mesh = ClipMesh::new(&pos, &[[0i64, 1, 2]]).unwrap();
/// assert_eq!(mesh.triangles().len(), 1);
/// let err = ClipMesh::new(&pos, &[[0i64, 1, 3]]).unwrap_err();
/// assert!(err.to_string().contains("triangle 0 refers to vertex 3"));
/// ```
#[derive(Debug, Clone)]
pub struct ClipMesh<'a> {
    pos: &'a [[f32; 4]],
    /// Copied from the caller's array when validated (`validate_indices` says why).
    tri: Vec<[u32; 3]>,
}

impl<'a> ClipMesh<'a> {
    pub fn new<I: VertexIndex>(pos: &'a [[f32; 4]], tri: &[[I; 3]]) -> Result<Self> {
        Self::checked(pos, tri, Pass::Serial)
    }

    /// [`ClipMesh::new`], its checks split over the pool of `threads` workers (the one
    /// `rasterize` then draws on, so no other threads start; `None`: as `RasterOptions`). The
    /// same mesh, and the same error: the first bad vertex or triangle in index order.
    pub fn new_parallel<I: VertexIndex>(pos: &'a [[f32; 4]], tri: &[[I; 3]], threads: Option<usize>) -> Result<Self> {
        threads::pool(threads::thread_count(threads)?)?.install(|| Self::checked(pos, tri, Pass::Parallel))
    }

    fn checked<I: VertexIndex>(pos: &'a [[f32; 4]], tri: &[[I; 3]], pass: Pass) -> Result<Self> {
        checked_positions("pos", pos, pass)?;
        let tri = checked_indices("tri", "triangle", tri, pos.len(), pass)?;
        Ok(ClipMesh { pos, tri })
    }

    pub fn positions(&self) -> &'a [[f32; 4]] {
        self.pos
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.tri
    }

    /// The clip-space corners of triangle `t`.
    pub(crate) fn corners(&self, t: usize) -> [[f32; 4]; 3] {
        self.tri[t].map(|i| self.pos[i as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Split over two workers, the checks give the serial mesh, and errors name the first
    /// culprit in index order even when a later piece holds another.
    #[test]
    fn parallel_checks_name_the_first_culprit() {
        let n = 5 * PIECE + 17;
        let pos: Vec<[f32; 4]> = (0..n).map(|i| [i as f32, 1.0, 0.5, 2.0]).collect();
        let tri: Vec<[i64; 3]> = (0..n as i64).map(|t| [t, (t + 1) % n as i64, (t + 2) % n as i64]).collect();
        let serial = ClipMesh::new(&pos, &tri).unwrap();
        let parallel = ClipMesh::new_parallel(&pos, &tri, Some(2)).unwrap();
        assert_eq!(parallel.triangles(), serial.triangles());
        assert_eq!(parallel.triangles()[n - 1], [n as u32 - 1, 0, 1]);

        let mut bad_tri = tri.clone();
        bad_tri[4 * PIECE + 3][2] = -7;
        bad_tri[PIECE + 5][1] = n as i64;
        let err = ClipMesh::new_parallel(&pos, &bad_tri, Some(2)).unwrap_err().to_string();
        assert!(err.contains(&format!("triangle {} refers to vertex {n}", PIECE + 5)), "{err}");

        let mut bad_pos = pos.clone();
        bad_pos[3 * PIECE + 1][3] = f32::INFINITY;
        bad_pos[PIECE / 2][0] = f32::NAN;
        let err = ClipMesh::new_parallel(&bad_pos, &tri, Some(2)).unwrap_err().to_string();
        assert!(err.contains(&format!("pos: vertex {} is not finite", PIECE / 2)), "{err}");
        assert!(ClipMesh::new_parallel(&pos, &tri, Some(0)).is_err());
    }
}
