//! Stage 1, **validate**: user arrays become types whose guarantees every later stage relies on.
//!
//! Nothing after this module checks its input again, so each type documents what it guarantees.

use std::borrow::Cow;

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

    /// The same indices as `u32`, without a copy, where the bits are the same (for indices
    /// already checked to be in `0..2^31`).
    fn as_u32<const K: usize>(_indices: &[[Self; K]]) -> Option<&[[u32; K]]> {
        None
    }
}
impl VertexIndex for i32 {
    fn to_i64(self) -> i64 {
        self as i64
    }
    fn as_u32<const K: usize>(indices: &[[Self; K]]) -> Option<&[[u32; K]]> {
        Some(bytemuck::cast_slice(indices))
    }
}
impl VertexIndex for i64 {
    fn to_i64(self) -> i64 {
        self
    }
}
impl VertexIndex for u32 {
    fn to_i64(self) -> i64 {
        self as i64
    }
    fn as_u32<const K: usize>(indices: &[[Self; K]]) -> Option<&[[u32; K]]> {
        Some(indices)
    }
}

/// Checks that every index of every primitive is in `0..vertex_count` and converts them to `u32`.
/// `what` names one primitive in messages ("triangle", "segment").
pub fn validate_indices<I: VertexIndex, const K: usize>(
    arg: &'static str,
    what: &'static str,
    indices: &[[I; K]],
    vertex_count: usize,
) -> Result<Vec<[u32; K]>> {
    check_indices(arg, what, indices, vertex_count)?;
    Ok(indices.iter().map(|prim| prim.map(|i| i.to_i64() as u32)).collect())
}

/// [`validate_indices`] without a copy where the index type allows it (`i32`, `u32`).
pub fn validate_indices_cow<'a, I: VertexIndex, const K: usize>(
    arg: &'static str,
    what: &'static str,
    indices: &'a [[I; K]],
    vertex_count: usize,
) -> Result<Cow<'a, [[u32; K]]>> {
    match I::as_u32(indices) {
        Some(same_bits) => {
            check_indices(arg, what, indices, vertex_count)?;
            Ok(Cow::Borrowed(same_bits))
        }
        None => validate_indices(arg, what, indices, vertex_count).map(Cow::Owned),
    }
}

/// The checks of [`validate_indices`], allocating nothing.
fn check_indices<I: VertexIndex, const K: usize>(
    arg: &'static str,
    what: &'static str,
    indices: &[[I; K]],
    vertex_count: usize,
) -> Result<()> {
    if indices.len() > MAX_PRIMITIVES {
        return Err(Error::Limit { arg, msg: format!("{} {what}s is more than the limit of {MAX_PRIMITIVES}", indices.len()) });
    }
    let count = vertex_count.min(MAX_VERTICES) as u64;
    // One branch-free pass (the largest index, negative ones wrapped to huge: it vectorizes),
    // and the search for the culprit only if there is one: a million triangles are checked on
    // every frame.
    let largest = indices.as_flattened().iter().fold(0u64, |m, &i| m.max(i.to_i64() as u64));
    if largest < count {
        return Ok(());
    }
    let bad = |prim: &[I; K]| prim.iter().any(|&i| i.to_i64() < 0 || i.to_i64() as u64 >= count);
    match indices.iter().position(bad) {
        None => Ok(()),
        Some(element) => {
            let index = indices[element].iter().map(|i| i.to_i64()).find(|&i| i < 0 || i as u64 >= count).unwrap_or(-1);
            Err(Error::IndexOutOfRange { arg, what, element, target: "vertex", index, count: vertex_count })
        }
    }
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
    /// Borrowed from the caller's `i32`/`u32` array, copied only from other index types.
    tri: Cow<'a, [[u32; 3]]>,
}

impl<'a> ClipMesh<'a> {
    pub fn new<I: VertexIndex>(pos: &'a [[f32; 4]], tri: &'a [[I; 3]]) -> Result<Self> {
        validate_positions("pos", pos)?;
        let tri = validate_indices_cow("tri", "triangle", tri, pos.len())?;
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
