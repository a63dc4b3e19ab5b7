//! Stage 1, **validate**: user arrays become types whose guarantees every later stage relies on.
//!
//! Nothing after this module checks its input again, so each type documents what it guarantees.

use crate::error::{Error, Result};
use crate::limits::{MAX_PIXELS, MAX_PRIMITIVES, MAX_SIDE, MAX_VERTICES};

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
pub trait VertexIndex: Copy {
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
    if indices.len() > MAX_PRIMITIVES {
        return Err(Error::Limit { arg, msg: format!("{} {what}s is more than the limit of {MAX_PRIMITIVES}", indices.len()) });
    }
    let mut copy = Vec::new();
    copy.try_reserve_exact(indices.len()).map_err(|_| Error::OutOfMemory { arg, bytes: indices.len() as u128 * K as u128 * 4 })?;
    copy.extend(indices.iter().map(|prim| prim.map(I::to_u32_or_max)));
    let count = vertex_count.min(MAX_VERTICES) as u64;
    // One branch-free pass (the largest index: it vectorizes), and the search for the culprit
    // only if there is one: a million triangles are checked on every frame.
    let largest = copy.as_flattened().iter().fold(0u32, |m, &i| m.max(i));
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
    if pos.len() > MAX_VERTICES {
        return Err(Error::Limit { arg, msg: format!("{} vertices is more than the limit of {MAX_VERTICES}", pos.len()) });
    }
    // As for indices: one branch-free pass, then the search only if some value is not finite.
    if pos.as_flattened().iter().fold(true, |ok, c| ok & c.is_finite()) {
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
        validate_positions("pos", pos)?;
        let tri = validate_indices("tri", "triangle", tri, pos.len())?;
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
