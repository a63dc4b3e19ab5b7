//! Stage 4, **setup**: everything per triangle that the inner loops need, computed once.
//!
//! Takes a parent triangle's clip-space corners and what `clip` kept of it. Computes the
//! [`WeightPlanes`]: the screen-space planes of `q_i = b_i / w` (paper eq. 16, numerator) from the
//! *unsnapped* corners in f64, so that weights stay within a few float32 ulps of a float64 ray
//! cast. Produces one [`CoverageTri`] per piece (a fan triangle of the clipped polygon, or the
//! triangle itself): snapped corners turned into three integer [`Edge`]s with the fill rule folded
//! in, a pixel bounding box, and the depth plane `z/w`. The weight planes themselves are not kept:
//! `resolve` recomputes them for the triangles that win pixels (most triangles of a dense mesh
//! win none, and 72 bytes a triangle of memory traffic cost more than the arithmetic).
//!
//! ## The planes (2D homogeneous form)
//! With corners `v_i = (x_i, y_i, w_i)` as the columns of `M`, a point of the triangle projecting
//! to NDC `(X, Y)` has homogeneous weights `mu = M^-1 (X, Y, 1)`: linear in screen space, and
//! `mu_i = b_i / w` where `b` are the perspective-correct barycentrics. Summing, `sum mu_i = 1/w`
//! (eq. 12), and `b_i = mu_i / sum mu_j` (eq. 16). The rows of `M^-1` are `(v1 x v2, v2 x v0,
//! v0 x v1) / det M`, which needs no division by `w_i`, so it holds for triangles whose corners are
//! behind the camera as well (only the clipped part is ever covered). `z/w = sum z_i mu_i` is a
//! plane too, used for the depth test. The viewport map is folded in, so the planes are evaluated
//! at integer pixel indices `(col, row)`.
//!
//! ## Winding and culling
//! `det M > 0` exactly when the triangle is counter-clockwise in NDC (for corners in front of the
//! camera `det M = w0 w1 w2 * 2 area_ndc`), i.e. front-facing. `det M == 0` means the triangle's
//! plane passes through the eye: it is edge-on and covers nothing. For coverage each piece is
//! re-ordered so that its interior has `E >= 0` (one case for the rest of the pipeline); pieces
//! whose snapped area is zero cover nothing and are dropped.

use std::ops::Range;

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::clip::{ClipPlanes, ClipVertex, Clipped, Polygon};
use crate::edge::Edge;
use crate::fixed::{first_center_at_or_after, last_center_at_or_before, snap};
use crate::input::{ClipMesh, CullMode, Resolution};
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
use crate::simd::Avx2;
use crate::viewport::Viewport;

#[cfg(all(target_arch = "x86_64", feature = "simd"))]
mod four;

/// A function `a col + b row + k` of pixel indices.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Plane {
    pub a: f64,
    pub b: f64,
    pub k: f64,
}

impl Plane {
    /// The part that depends on the row only. Every caller evaluates `at(col, row_part(row))`,
    /// in this order, so a value never depends on the tile or thread it was computed in.
    #[inline(always)]
    pub fn row_part(&self, row: f64) -> f64 {
        self.b * row + self.k
    }

    #[inline(always)]
    pub fn at(&self, col: f64, row_part: f64) -> f64 {
        self.a * col + row_part
    }

    pub(crate) fn scaled_sum(planes: &[Plane; 3], s: [f64; 3]) -> Plane {
        let mut p = Plane::default();
        for (q, s) in planes.iter().zip(s) {
            p.a += s * q.a;
            p.b += s * q.b;
            p.k += s * q.k;
        }
        p
    }
}

/// The planes of `q_i = b_i / w` of one triangle (module doc), and `det M`, whose sign is the
/// triangle's winding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightPlanes {
    pub q: [Plane; 3],
    pub det: f64,
}

impl WeightPlanes {
    /// The planes of the triangle with these clip-space corners, or `None` if it is edge-on
    /// (`det M == 0`: its plane passes through the eye). Setup, resolve and derivatives all call
    /// this one function, so they agree bit for bit.
    #[inline]
    pub fn new(viewport: &Viewport, corners: &[[f32; 4]; 3]) -> Option<Self> {
        let v = corners.map(|c| [c[0] as f64, c[1] as f64, c[3] as f64]);
        let rows = [cross(v[1], v[2]), cross(v[2], v[0]), cross(v[0], v[1])];
        let det = dot(v[0], rows[0]);
        if !Self::usable(det) {
            return None;
        }
        let t = viewport.pixel_index_to_ndc();
        let inv = 1.0 / det;
        let q = rows.map(|r| Plane { a: r[0] * t[0][0] * inv, b: r[1] * t[1][1] * inv, k: (r[0] * t[0][2] + r[1] * t[1][2] + r[2]) * inv });
        Some(WeightPlanes { q, det })
    }

    /// Whether a triangle whose `det M` is `det` has planes: not edge-on, and finite.
    #[inline(always)]
    pub(crate) fn usable(det: f64) -> bool {
        det != 0.0 && det.is_finite()
    }
}

/// One piece to cover: integer edges, bounding box and depth plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverageTri {
    pub edges: [Edge; 3],
    /// Inclusive pixel bounds, clamped to the image: `[row_min, row_max, col_min, col_max]`.
    pub bbox: [i32; 4],
    /// `z/w` at pixel indices.
    pub depth: Plane,
    /// The triangle this piece belongs to.
    pub parent: u32,
}

/// A fan piece of a clipped triangle in continuous pixel coordinates, with the parent barycentrics
/// of its corners: what affine interpolation needs on clipped triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClippedPiece {
    pub parent: u32,
    pub pixel: [[f64; 2]; 3],
    pub bary: [[f64; 3]; 3],
}

impl ClippedPiece {
    /// Barycentric coordinates of pixel-space point `p` in the piece's screen triangle.
    pub fn screen_barycentrics(&self, p: [f64; 2]) -> [f64; 3] {
        let [a, b, c] = self.pixel;
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / area;
        let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / area;
        [1.0 - l1 - l2, l1, l2]
    }

    /// The piece of a clipped triangle that contains `center` best (largest smallest screen
    /// barycentric), with those barycentrics: the one rule affine values and their derivatives
    /// both use. On a fan edge shared by two pieces either gives the same value, the affine
    /// interpolant being continuous there.
    pub fn containing(pieces: &[ClippedPiece], center: [f64; 2]) -> (&ClippedPiece, [f64; 3]) {
        let min3 = |v: [f64; 3]| v[0].min(v[1]).min(v[2]);
        pieces
            .iter()
            .map(|piece| (piece, piece.screen_barycentrics(center)))
            .max_by(|a, b| min3(a.1).total_cmp(&min3(b.1)))
            .expect("a clipped triangle has at least one piece")
    }
}

/// What setup produced for a run of parent triangles, in their order.
#[derive(Debug, Default)]
pub struct SetupBatch {
    pub coverage: Vec<CoverageTri>,
    pub clipped: Vec<ClippedPiece>,
    /// The weight planes of the batch's triangles, by index within the batch (`parent %
    /// BATCH_PRIMITIVES`), written for each triangle that has coverage: resolve reads them
    /// there instead of computing them again for every triangle it shows.
    pub planes: Vec<[Plane; 3]>,
}

impl SetupBatch {
    /// Empties the batch, keeping its memory.
    pub fn clear(&mut self) {
        self.coverage.clear();
        self.clipped.clear();
    }
}

/// The per-call constants of setup.
#[derive(Debug, Clone, Copy)]
pub struct SetupContext {
    pub viewport: Viewport,
    pub res: Resolution,
    pub cull: CullMode,
}

impl SetupContext {
    /// Sets up triangles `range` of `mesh` in order (clipping each against `clip`), appending to
    /// `out`. With `simd` on an AVX2 CPU, runs of four triangles that are all inside the clip
    /// volume take `four::setup4`: the same bits, four triangles' floating-point work in one pass
    /// of vector instructions.
    pub(crate) fn setup_triangles(&self, mesh: &ClipMesh, clip: &ClipPlanes, range: Range<usize>, simd: bool, out: &mut SetupBatch) {
        #[cfg(all(target_arch = "x86_64", feature = "simd"))]
        if let Some(avx2) = simd.then(Avx2::detect).flatten() {
            // SAFETY: `avx2` proves that the CPU has AVX2.
            unsafe { self.setup_triangles_avx2(avx2, mesh, clip, range, out) };
            return;
        }
        let _ = simd; // the portable build has one path
        for t in range {
            let corners = mesh.corners(t);
            self.setup(t as u32, &corners, &clip.clip(&corners), out);
        }
    }

    /// [`SetupContext::setup_triangles`] on AVX2: four triangles at a time, one by one where
    /// `four::setup4` declines a run of four (one of them is not inside the clip volume).
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    #[target_feature(enable = "avx2")]
    fn setup_triangles_avx2(&self, avx2: Avx2, mesh: &ClipMesh, clip: &ClipPlanes, range: Range<usize>, out: &mut SetupBatch) {
        let one_by_one = |range: Range<usize>, out: &mut SetupBatch| {
            for t in range {
                let corners = mesh.corners(t);
                self.setup(t as u32, &corners, &clip.clip(&corners), out);
            }
        };
        let mut t = range.start;
        while t + 4 <= range.end {
            if !four::setup4(avx2, self, clip, mesh, t, out) {
                one_by_one(t..t + 4, out);
            }
            t += 4;
        }
        one_by_one(t..range.end, out);
    }

    /// Sets up parent triangle `parent` (its corners, and what clipping kept), appending to `out`.
    ///
    /// Pieces are snapped first: in a dense mesh most triangles cover no pixel center and are
    /// dropped before their planes are computed.
    pub fn setup(&self, parent: u32, corners: &[[f32; 4]; 3], clipped: &Clipped, out: &mut SetupBatch) {
        match clipped {
            Clipped::Outside => {}
            Clipped::Inside => {
                let pixel = corners.map(|c| self.viewport.to_pixel(c[0] as f64, c[1] as f64, c[3] as f64));
                if self.culled_early(&pixel) {
                    return;
                }
                if let Some(piece) = self.snap(pixel)
                    && let Some(depth) = self.depth_plane(parent, corners, out)
                {
                    out.coverage.push(piece.with(depth, parent));
                }
            }
            Clipped::Polygon(poly) => self.setup_polygon(parent, corners, poly, out),
        }
    }

    /// The fan pieces of a clipped triangle: rare, and kept out of line so that the path every
    /// other triangle takes stays small.
    #[cold]
    #[inline(never)]
    fn setup_polygon(&self, parent: u32, corners: &[[f32; 4]; 3], poly: &Polygon, out: &mut SetupBatch) {
        let verts = poly.vertices();
        let px = |v: &ClipVertex| self.viewport.to_pixel(v.pos[0], v.pos[1], v.pos[3]);
        let mut depth = None;
        for i in 1..verts.len() - 1 {
            let fan = [&verts[0], &verts[i], &verts[i + 1]];
            let pixel = fan.map(px);
            let Some(piece) = self.snap(pixel) else { continue };
            let Some(depth) = *depth.get_or_insert_with(|| self.depth_plane(parent, corners, out)) else { return };
            out.coverage.push(piece.with(depth, parent));
            out.clipped.push(ClippedPiece { parent, pixel, bary: fan.map(|v| v.bary) });
        }
    }

    /// Culling of a triangle in front of the camera from its projected corners, before any other
    /// work. With every `w_i > 0`, `det M = w0 w1 w2 * 2 area_ndc`, so the sign of the pixel-space
    /// area (y down, hence negated) is the sign `depth_plane` tests; the two can differ only for a
    /// triangle of area ~0, which covers nothing either way.
    fn culled_early(&self, px: &[[f64; 2]; 3]) -> bool {
        self.culled_by_area((px[1][0] - px[0][0]) * (px[2][1] - px[0][1]) - (px[2][0] - px[0][0]) * (px[1][1] - px[0][1]))
    }

    /// [`SetupContext::culled_early`] from the pixel-space area (y down, twice the area).
    #[inline(always)]
    fn culled_by_area(&self, area_y_down: f64) -> bool {
        match self.cull {
            CullMode::None => false,
            CullMode::Back => area_y_down > 0.0,
            CullMode::Front => area_y_down < 0.0,
        }
    }

    /// The `z/w` plane of triangle `parent`, or `None` if it is culled or edge-on; its weight
    /// planes go to `out.planes`.
    fn depth_plane(&self, parent: u32, corners: &[[f32; 4]; 3], out: &mut SetupBatch) -> Option<Plane> {
        let planes = WeightPlanes::new(&self.viewport, corners)?;
        self.kept_depth(parent, &planes, || Plane::scaled_sum(&planes.q, corners.map(|c| c[2] as f64)), out)
    }

    /// The depth plane (from `depth`) of triangle `parent`, whose weight planes are `planes`,
    /// or `None` if it is culled; its weight planes go to `out.planes`.
    #[inline(always)]
    fn kept_depth(&self, parent: u32, planes: &WeightPlanes, depth: impl FnOnce() -> Plane, out: &mut SetupBatch) -> Option<Plane> {
        let culled = match self.cull {
            CullMode::None => false,
            CullMode::Back => planes.det < 0.0,
            CullMode::Front => planes.det > 0.0,
        };
        if culled {
            return None;
        }
        out.planes[parent as usize % BATCH_PRIMITIVES] = planes.q;
        Some(depth())
    }

    /// Snaps one piece; `None` if it can cover no pixel center.
    pub(crate) fn snap(&self, pixel: [[f64; 2]; 3]) -> Option<SnappedPiece> {
        self.cover(pixel.map(|p| [snap(p[0]), snap(p[1])]))
    }

    /// The coverage of a piece with these snapped corners; `None` if it can cover no pixel
    /// center.
    #[inline(always)]
    fn cover(&self, mut s: [[i64; 2]; 3]) -> Option<SnappedPiece> {
        let (w, h) = (self.res.width() as i64, self.res.height() as i64);
        let min = |k: usize| s[0][k].min(s[1][k]).min(s[2][k]);
        let max = |k: usize| s[0][k].max(s[1][k]).max(s[2][k]);
        let c0 = first_center_at_or_after(min(0)).max(0);
        let c1 = last_center_at_or_before(max(0)).min(w - 1);
        let r0 = first_center_at_or_after(min(1)).max(0);
        let r1 = last_center_at_or_before(max(1)).min(h - 1);
        if c0 > c1 || r0 > r1 {
            return None;
        }
        let area2 = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
        if area2 == 0 {
            return None;
        }
        if area2 > 0 {
            s.swap(1, 2);
        }
        Some(SnappedPiece {
            edges: [Edge::new(s[0], s[1]), Edge::new(s[1], s[2]), Edge::new(s[2], s[0])],
            bbox: [r0 as i32, r1 as i32, c0 as i32, c1 as i32],
        })
    }
}

/// A piece's coverage before its depth plane is known.
pub(crate) struct SnappedPiece {
    edges: [Edge; 3],
    bbox: [i32; 4],
}

impl SnappedPiece {
    pub(crate) fn with(self, depth: Plane, parent: u32) -> CoverageTri {
        CoverageTri { edges: self.edges, bbox: self.bbox, depth, parent }
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
