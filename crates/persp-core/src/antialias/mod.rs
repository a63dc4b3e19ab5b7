//! **Antialias**: analytic antialiasing of a shaded image at silhouette edges, and its backward
//! pass, the visibility gradient that makes silhouettes learnable (the method of Laine et al.
//! 2020, "Modular Primitives for High-Performance Differentiable Rendering", derived in persp's
//! terms in `docs/gradients.md`, section "Antialias").
//!
//! For every pair of 4-neighbour pixels whose triangle ids differ ([`crossing`]):
//! 1. the *occluder* A is the covered pixel if the other is empty, else the one with the smaller
//!    depth, ties to the lower triangle index (persp's depth rule); B is the other pixel;
//! 2. the silhouette edges of A's triangle come from a [`Topology`]: an edge with one triangle,
//!    an edge whose other triangle folds back over the same side (the fold test), or an edge
//!    with three or more triangles (non-manifold) is a silhouette;
//! 3. the crossing `t` of a silhouette edge with the segment from A's centre to B's (0 at A, 1 at
//!    B) gives the blend weight `alpha = 1/2 - clamp(t, 0, 1)` for `-1/16 < t < 17/16`;
//! 4. `out[target] += alpha (c_B - c_A)`, the target being A if `alpha > 0`, else B.
//!
//! Every pixel gathers the pairs that target it in a fixed order (right, down, left, up), and the
//! position gradients are summed in image order ([`backward`]), so both passes are the same bytes
//! for any thread count and every run.

mod backward;
mod band;
mod crossing;
mod forward;
mod topology;

use std::borrow::Cow;
use std::sync::atomic::AtomicU8;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fragments::FragmentsRef;
use crate::gl_layout::RowOrder;
use crate::input::VertexIndex;

pub use backward::{AntialiasGrads, antialias_backward};
pub use forward::{antialias, antialias_in_place, antialias_into};
pub use topology::{EdgeFace, Topology};

/// A floating-point element type of colours, positions and gradients (`f32` or `f64`); all
/// arithmetic is in `f64`, rounded once on output.
pub trait Real: Copy + Send + Sync + PartialEq + 'static {
    fn to_f64(self) -> f64;
    fn from_f64(v: f64) -> Self;
}

impl Real for f32 {
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn from_f64(v: f64) -> Self {
        v as f32
    }
}

impl Real for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(v: f64) -> Self {
        v
    }
}

/// What antialiasing reads: a G-buffer with its depth plane, and the clip-space positions and
/// triangles it was rasterized from (checked against the copy the G-buffer keeps).
///
/// `pos` may be `f64` for gradient checks: its values are used at full precision for the edge
/// geometry, and must round to the `f32` positions that were rasterized.
#[derive(Clone, Copy)]
pub struct Silhouettes<'a, P, I> {
    pub frags: FragmentsRef<'a>,
    /// The G-buffer's depth plane (`Fragments::depth`).
    pub depth: &'a [f32],
    pub pos: &'a [[P; 4]],
    pub tri: &'a [[I; 3]],
    /// The edge table of `tri`, built per call if `None`.
    pub topology: Option<&'a Topology>,
    /// The row order of the colour images and their gradients, read and written (the G-buffer's
    /// rows are top-down; bottom-up is nvdiffrast's layout, read in place).
    pub image_rows: RowOrder,
}

/// [`Silhouettes`] checked, with every vertex projected once.
pub(crate) struct Scene<'a> {
    pub width: usize,
    pub height: usize,
    pub tri_id: &'a [i32],
    pub depth: &'a [f32],
    pub tri: Vec<[u32; 3]>,
    /// Clip-space `(x, y, w)` of every vertex.
    pub clip: Vec<[f64; 3]>,
    /// Pixel-index coordinates `(X, Y)` of every vertex with `w > 0` (pixel `(r, c)`'s centre is
    /// `(c, r)`); unused where `w <= 0`.
    pub screen: Vec<[f64; 2]>,
    pub topology: Cow<'a, Topology>,
    pub image_rows: RowOrder,
    /// Per triangle, which of its edges are silhouettes in this view, filled as pairs ask
    /// (`Scene::silhouette_edges`).
    pub silhouette_edges: Vec<AtomicU8>,
}

impl<'a> Scene<'a> {
    /// Checks `input` (every mismatch names its argument) and projects the vertices, in parallel
    /// on the current pool (call it inside the call's `install`).
    pub fn new<P: Real, I: VertexIndex>(input: Silhouettes<'a, P, I>) -> Result<Self> {
        let Silhouettes { frags, depth, pos, tri, topology, image_rows } = input;
        let res = frags.res;
        let (width, height) = (res.width(), res.height());
        for (arg, len) in [("frags.tri_id", frags.tri_id.len()), ("frags.depth", depth.len())] {
            if len != res.pixels() {
                return Err(Error::Shape { arg, expected: format!("{} pixels ({height} x {width})", res.pixels()), got: format!("{len}") });
            }
        }
        let rasterized = frags.triangles;
        if pos.len() != rasterized.pos.len() {
            return Err(Error::Shape {
                arg: "pos",
                expected: format!("the {} vertices that were rasterized", rasterized.pos.len()),
                got: format!("{} vertices", pos.len()),
            });
        }
        let moved = crate::threads::position_first(pos, |v, p| p.iter().zip(&rasterized.pos[v]).any(|(&a, &b)| a.to_f64() as f32 != b));
        if let Some(v) = moved {
            return Err(Error::argument("pos", format!("vertex {v} is not the one that was rasterized (it must round to it in float32)")));
        }
        let tri = frags.rasterized_triangles("pos", tri, pos.len())?;
        // Equal lists (every render's) compare as memory; the search is for the error only.
        if tri[..] != rasterized.tri[..]
            && let Some(t) = tri.iter().zip(&rasterized.tri).position(|(a, b)| a != b)
        {
            return Err(Error::argument("tri", format!("triangle {t} is not the one that was rasterized")));
        }
        frags.check_tri_ids()?;
        let topology = match topology {
            Some(topo) => {
                topo.check(&tri)?;
                Cow::Borrowed(topo)
            }
            None => Cow::Owned(Topology::new(&tri[..])?),
        };
        let clip: Vec<[f64; 3]> = pos.par_iter().map(|p| [p[0].to_f64(), p[1].to_f64(), p[3].to_f64()]).collect();
        let viewport = rasterized.viewport;
        let screen = clip
            .par_iter()
            .map(|&[x, y, w]| {
                let [px, py] = viewport.to_pixel(x, y, w);
                [px - 0.5, py - 0.5]
            })
            .collect();
        let silhouette_edges = tri.iter().map(|_| AtomicU8::new(0)).collect();
        Ok(Scene { width, height, tri_id: frags.tri_id, depth, tri, clip, screen, topology, image_rows, silhouette_edges })
    }

    /// The index in the colour images of G-buffer pixel `p`.
    #[inline]
    pub fn image_pixel(&self, p: usize) -> usize {
        match self.image_rows {
            RowOrder::TopDown => p,
            RowOrder::BottomUp => self.image_rows.row(p / self.width, self.height) * self.width + p % self.width,
        }
    }

    /// `image`'s rows (`channels` values a pixel) in the G-buffer's order, so that bands of
    /// G-buffer rows write the image in either row order.
    pub fn rows_of<'i, C>(&self, image: &'i mut [C], channels: usize) -> Vec<&'i mut [C]> {
        let mut rows: Vec<&mut [C]> = image.chunks_mut(self.width * channels).collect();
        if self.image_rows == RowOrder::BottomUp {
            rows.reverse();
        }
        rows
    }

    /// Checks that `values` holds `channels` values for every pixel (`arg` names it).
    pub fn check_image<C>(&self, arg: &'static str, values: &[C], channels: usize) -> Result<()> {
        if channels == 0 || values.len() != self.width * self.height * channels {
            return Err(Error::Shape {
                arg,
                expected: format!("({}, {}, C) values with C >= 1", self.height, self.width),
                got: format!("{} values with C = {channels}", values.len()),
            });
        }
        Ok(())
    }
}
