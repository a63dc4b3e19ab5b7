//! Stage 2, **clip**: triangles against the near and far planes, in homogeneous clip space.
//!
//! Takes a triangle's three clip-space corners; returns what of it may be visible:
//! - [`Clipped::Inside`]: every corner satisfies `-w <= z <= w` and lies within the guard band,
//!   so the triangle goes on unchanged (the common case; the corners stay bit-exact);
//! - [`Clipped::Outside`]: all corners are outside one plane, so nothing can be visible;
//! - [`Clipped::Polygon`]: the Sutherland-Hodgman clip of the triangle against the planes it
//!   crosses, a convex polygon of up to 9 vertices, each remembering its barycentric coordinates
//!   in the *parent* triangle (so output barycentrics always refer to `tri[tri_id]`).
//!
//! Cases, each tested by name in `tests/clip_cases.rs`: one corner behind the near plane (a
//! quadrilateral), two behind (a smaller triangle), all behind (dropped), crossing both near and
//! far (up to a pentagon), beyond the far plane (dropped).
//!
//! x and y are not clipped to the viewport: coverage is decided per pixel anyway. They are clipped
//! only against a guard band (`fixed::GUARD_BAND_PIXELS` around the image), where fixed point
//! would overflow.
//!
//! An intersection is always computed from the inside corner towards the outside one, so an edge
//! shared by two triangles is cut at the same point in both (no cracks after clipping).

use crate::fixed::GUARD_BAND_PIXELS;
use crate::viewport::Viewport;

/// A clip-space vertex with its barycentric coordinates in the parent triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipVertex {
    /// `(x, y, z, w)` in clip space.
    pub pos: [f64; 4],
    /// Weights of the parent's corners, summing to 1 (linear in clip space).
    pub bary: [f64; 3],
}

/// The most vertices a triangle clipped by 6 planes can have (3 + one per plane).
pub const MAX_POLYGON: usize = 9;

/// A convex polygon from clipping, with no heap allocation.
#[derive(Debug, Clone, Copy)]
pub struct Polygon {
    verts: [ClipVertex; MAX_POLYGON],
    len: usize,
}

impl Polygon {
    fn new() -> Self {
        let zero = ClipVertex { pos: [0.0; 4], bary: [0.0; 3] };
        Polygon { verts: [zero; MAX_POLYGON], len: 0 }
    }

    fn push(&mut self, v: ClipVertex) {
        self.verts[self.len] = v;
        self.len += 1;
    }

    pub fn vertices(&self) -> &[ClipVertex] {
        &self.verts[..self.len]
    }
}

/// What of a triangle survives clipping.
#[derive(Debug, Clone, Copy)]
// One lives on the stack per triangle being set up; boxing the polygon would allocate for each
// clipped triangle.
#[allow(clippy::large_enum_variant)]
pub enum Clipped {
    Inside,
    Outside,
    Polygon(Polygon),
}

/// The clip planes as linear functions `d(v) = n . (x, y, z, w)`; inside where `d >= 0`.
#[derive(Debug, Clone, Copy)]
pub struct ClipPlanes {
    planes: [[f64; 4]; 6],
}

impl ClipPlanes {
    /// Near (`z >= -w`), far (`z <= w`) and the guard band in x and y for this viewport.
    pub fn new(viewport: &Viewport) -> Self {
        // Pixel x = (x/w + 1) W / 2 stays within +-GUARD where |x/w| <= 2 GUARD / W - 1.
        let kx = 2.0 * GUARD_BAND_PIXELS / viewport.width - 1.0;
        let ky = 2.0 * GUARD_BAND_PIXELS / viewport.height - 1.0;
        ClipPlanes {
            planes: [
                [0.0, 0.0, 1.0, 1.0],  // near: z + w >= 0
                [0.0, 0.0, -1.0, 1.0], // far: w - z >= 0
                [-1.0, 0.0, 0.0, kx],  // kx w - x >= 0
                [1.0, 0.0, 0.0, kx],   // kx w + x >= 0
                [0.0, -1.0, 0.0, ky],
                [0.0, 1.0, 0.0, ky],
            ],
        }
    }

    /// The six planes, in the order they are clipped against (near, far, then the guard band).
    pub(crate) fn planes(&self) -> &[[f64; 4]; 6] {
        &self.planes
    }

    pub(crate) fn distance(plane: &[f64; 4], p: &[f64; 4]) -> f64 {
        plane[0] * p[0] + plane[1] * p[1] + plane[2] * p[2] + plane[3] * p[3]
    }

    /// The guard band's bounds `(kx, ky)` on `|x| / w` and `|y| / w`, rounded to f32: what the
    /// outcodes of [`ClipPlanes::clip`] compare `kx * w` and `ky * w` in f32 with.
    pub(crate) fn guard_band_f32(&self) -> (f32, f32) {
        (self.planes[2][3] as f32, self.planes[4][3] as f32)
    }

    /// Clips one triangle given by its clip-space corners.
    pub fn clip(&self, corners: &[[f32; 4]; 3]) -> Clipped {
        // Outcodes: bit p set where a corner is outside plane p, tested on the f32 corners, as
        // every triangle takes this path: exact for near and far (`z < -w`, `z > w`); for the
        // guard band, `kx * w` rounded to f32 may flag a corner a hair (2^-24 of the band) off
        // the f64 `distance` test, which is harmless either way: a corner flagged outside goes
        // through `clip_polygon` (which keeps it if `distance` says inside), and one that is a
        // hair outside is still far within the fixed-point budget.
        let (kx, ky) = self.guard_band_f32();
        let code = |&[x, y, z, w]: &[f32; 4]| -> u32 {
            let (xw, yw) = (kx * w, ky * w);
            (z < -w) as u32
                | ((z > w) as u32) << 1
                | ((x > xw) as u32) << 2
                | ((x < -xw) as u32) << 3
                | ((y > yw) as u32) << 4
                | ((y < -yw) as u32) << 5
        };
        let codes = corners.map(|v| code(&v));
        if codes[0] & codes[1] & codes[2] != 0 {
            return Clipped::Outside;
        }
        let outside_mask = codes[0] | codes[1] | codes[2];
        // w > 0 at every corner is implied by near and far (w >= |z|) except for w == z == 0.
        if outside_mask == 0 && corners.iter().all(|v| v[3] > 0.0) {
            return Clipped::Inside;
        }
        self.clip_polygon_of(corners, outside_mask)
    }

    /// The Sutherland-Hodgman clip of a triangle against the planes in `outside_mask`: rare, and
    /// kept out of line so that the test above stays small.
    #[cold]
    #[inline(never)]
    fn clip_polygon_of(&self, corners: &[[f32; 4]; 3], outside_mask: u32) -> Clipped {
        let pos = corners.map(|c| c.map(f64::from));
        let mut poly = Polygon::new();
        for (i, &p) in pos.iter().enumerate() {
            let mut bary = [0.0; 3];
            bary[i] = 1.0;
            poly.push(ClipVertex { pos: p, bary });
        }
        for (p, plane) in self.planes.iter().enumerate() {
            if outside_mask & (1 << p) != 0 {
                poly = clip_polygon(&poly, plane);
                if poly.len < 3 {
                    return Clipped::Outside;
                }
            }
        }
        // A vertex at the eye (w == 0) means the triangle's plane passes through it: edge-on.
        if poly.vertices().iter().any(|v| v[3] <= 0.0) {
            return Clipped::Outside;
        }
        Clipped::Polygon(poly)
    }
}

impl std::ops::Index<usize> for ClipVertex {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.pos[i]
    }
}

/// One Sutherland-Hodgman pass: keeps the part of `poly` where `plane . v >= 0`.
fn clip_polygon(poly: &Polygon, plane: &[f64; 4]) -> Polygon {
    let mut out = Polygon::new();
    let verts = poly.vertices();
    for (i, &cur) in verts.iter().enumerate() {
        let next = verts[(i + 1) % verts.len()];
        let d_cur = ClipPlanes::distance(plane, &cur.pos);
        let d_next = ClipPlanes::distance(plane, &next.pos);
        if d_cur >= 0.0 {
            out.push(cur);
        }
        if (d_cur >= 0.0) != (d_next >= 0.0) {
            // Always from the inside vertex outward, so shared edges are cut identically.
            let (inside, outside, d_in, d_out) = if d_cur >= 0.0 { (cur, next, d_cur, d_next) } else { (next, cur, d_next, d_cur) };
            out.push(cut(plane, &inside, &outside, d_in, d_out));
        }
    }
    out
}

/// The point where `plane` crosses the edge from `inside` (plane distance `d_in >= 0`) to
/// `outside` (`d_out < 0`): `p = (d_in * outside - d_out * inside) / (d_in - d_out)`.
///
/// Each coordinate is formed from 2 x 2 minors, `p_k = sum_j n_j (in_j out_k - out_j in_k) /
/// (d_in - d_out)` (the `j = k` term is zero), never from the rounded distances: a huge corner's
/// distance has lost the small corner's digits, and `in + t (out - in)` with `t` near 1 loses them
/// again, while a minor of float32 corners is one rounding from exact (their products are exact in
/// f64). So the point is accurate to its own size (a cut next to the eye keeps the sign of its w),
/// and it lies on near and far exactly (`p_z = -p_w` there, bit for bit). Its barycentrics take
/// the two weights `-d_out / span` and `d_in / span`, each to full relative precision.
pub(crate) fn cut(plane: &[f64; 4], inside: &ClipVertex, outside: &ClipVertex, d_in: f64, d_out: f64) -> ClipVertex {
    let span = d_in - d_out;
    let (a, b) = (&inside.pos, &outside.pos);
    let mut pos = [0.0; 4];
    for (k, p) in pos.iter_mut().enumerate() {
        let minors = (0..4).filter(|&j| j != k && plane[j] != 0.0).map(|j| plane[j] * (a[j] * b[k] - b[j] * a[k]));
        *p = minors.sum::<f64>() / span;
    }
    let (w_in, w_out) = (-d_out / span, d_in / span);
    let bary = [0, 1, 2].map(|k| w_in * inside.bary[k] + w_out * outside.bary[k]);
    ClipVertex { pos, bary }
}
