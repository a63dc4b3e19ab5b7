//! Where a silhouette edge crosses the segment between two neighbouring pixel centres, and the
//! derivative of that crossing with respect to the edge's clip-space vertices.

use std::sync::atomic::Ordering;

use super::Scene;

/// The direction from a pixel to the neighbour it is paired with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Axis {
    Right,
    Down,
}

/// A silhouette crossing between the pixels of a pair `(first, second)`, `second` to the right of
/// or below `first`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Hit {
    /// The crossing from A's centre (0) towards B's (1), before clamping.
    pub t: f64,
    /// `1/2 - clamp(t, 0, 1)`: the blend weight of `c_B - c_A` at the target.
    pub alpha: f64,
    /// The occluder's triangle and the corner its silhouette edge starts at.
    pub tri: u32,
    pub corner: u8,
    /// Whether A (the occluder) is the pair's first pixel.
    pub a_first: bool,
}

/// The band of `t` around `[0, 1]` where a crossing still blends (clamped to the segment): an edge
/// just outside a pixel centre still antialiases the pair, as the published method does.
const T_MIN: f64 = -1.0 / 16.0;
const T_MAX: f64 = 17.0 / 16.0;

impl Hit {
    /// Whether A is the target (`alpha > 0`); else B is.
    pub fn targets_a(&self) -> bool {
        self.alpha > 0.0
    }

    /// Whether `t` was clamped (then `alpha`, and the image, do not depend on the vertices).
    pub fn clamped(&self) -> bool {
        !(0.0..=1.0).contains(&self.t)
    }
}

/// Pixel `a`'s centre and the orientation of the `(xi, eta)` frame at it, `xi` pointing to B.
struct Frame {
    col: f64,
    row: f64,
    axis: Axis,
    sign: f64,
}

impl Frame {
    /// `(xi, eta)` of a point at pixel-index coordinates `(x, y)`.
    fn local(&self, [x, y]: [f64; 2]) -> (f64, f64) {
        match self.axis {
            Axis::Right => (self.sign * (x - self.col), y - self.row),
            Axis::Down => (self.sign * (y - self.row), x - self.col),
        }
    }

    /// The derivative of `t` with respect to `(X, Y)` from the one with respect to `(xi, eta)`.
    fn to_screen(&self, d_xi: f64, d_eta: f64) -> [f64; 2] {
        match self.axis {
            Axis::Right => [self.sign * d_xi, d_eta],
            Axis::Down => [d_eta, self.sign * d_xi],
        }
    }
}

impl Scene<'_> {
    /// The pair of pixel `p` and its neighbour along `axis` (which must exist): its silhouette
    /// crossing, if the ids differ and A's triangle has a silhouette edge crossing the segment
    /// within the blend band.
    pub fn pair(&self, p: usize, axis: Axis) -> Option<Hit> {
        let q = self.neighbour(p, axis);
        let (ip, iq) = (self.tri_id[p], self.tri_id[q]);
        if ip == iq {
            return None;
        }
        let a_first = match (ip < 0, iq < 0) {
            (true, _) => false,
            (_, true) => true,
            _ => (self.depth[p], ip) < (self.depth[q], iq),
        };
        let (a, t_a) = if a_first { (p, ip as u32) } else { (q, iq as u32) };
        // Most triangles have no silhouette edge: their pairs end here.
        let silhouettes = self.silhouette_edges(t_a);
        if silhouettes == 0 {
            return None;
        }
        let frame = self.frame(a, axis, a_first);
        let mut best: Option<(f64, u8)> = None;
        for k in 0..3 {
            if silhouettes >> k & 1 == 1
                && let Some(t) = self.crossing(&frame, t_a, k)
                && best.is_none_or(|(b, _)| t > b)
            {
                best = Some((t, k as u8));
            }
        }
        let (t, corner) = best?;
        if !(T_MIN < t && t < T_MAX) {
            return None;
        }
        Some(Hit { t, alpha: 0.5 - t.clamp(0.0, 1.0), tri: t_a, corner, a_first })
    }

    /// The pixel next to `p` along `axis`.
    pub fn neighbour(&self, p: usize, axis: Axis) -> usize {
        match axis {
            Axis::Right => p + 1,
            Axis::Down => p + self.width,
        }
    }

    fn frame(&self, a: usize, axis: Axis, a_first: bool) -> Frame {
        let (row, col) = (a / self.width, a % self.width);
        Frame { col: col as f64, row: row as f64, axis, sign: if a_first { 1.0 } else { -1.0 } }
    }

    /// The endpoints of edge `k` of triangle `t` in `frame`, if both are in front of the eye.
    fn endpoints(&self, frame: &Frame, t: u32, k: usize) -> Option<[(f64, f64); 2]> {
        let c = self.tri[t as usize];
        let (v1, v2) = (c[k] as usize, c[(k + 1) % 3] as usize);
        if self.clip[v1][2] <= 0.0 || self.clip[v2][2] <= 0.0 {
            return None;
        }
        Some([frame.local(self.screen[v1]), frame.local(self.screen[v2])])
    }

    /// Where edge `k` of triangle `t` (a silhouette edge) crosses the `xi` axis, if it is a
    /// candidate: its endpoints straddle `eta = 0` (half-open, so an edge through a vertex counts
    /// once) and it runs more across the pair than along it (`|d eta| >= |d xi|`, so each edge is
    /// met by the pairs of one axis only).
    fn crossing(&self, frame: &Frame, t: u32, k: usize) -> Option<f64> {
        let [(x1, e1), (x2, e2)] = self.endpoints(frame, t, k)?;
        if (e1 >= 0.0) == (e2 >= 0.0) || (e2 - e1).abs() < (x2 - x1).abs() {
            return None;
        }
        Some((x1 * e2 - x2 * e1) / (e2 - e1))
    }

    /// Bit `k` set where edge `k` of triangle `t` is a silhouette ([`Scene::is_silhouette`]):
    /// worked out the first time a pair asks for `t`, and kept for the image's other pairs, since
    /// a triangle is the occluder of many (threads racing on one store the same value).
    fn silhouette_edges(&self, t: u32) -> u8 {
        const KNOWN: u8 = 1 << 3;
        let cell = &self.silhouette_edges[t as usize];
        let known = cell.load(Ordering::Relaxed);
        if known & KNOWN != 0 {
            return known & !KNOWN;
        }
        let edges = (0..3).fold(0, |m, k| m | u8::from(self.is_silhouette(t, k)) << k);
        cell.store(edges | KNOWN, Ordering::Relaxed);
        edges
    }

    /// Whether edge `k` of triangle `t` is a silhouette: it has one triangle; or two, and the
    /// other's opposite vertex lies on the same side of the edge as `t`'s own (the surface folds
    /// over, so the edge bounds what is seen), or on the edge's line; or three or more (a
    /// non-manifold edge, always a silhouette: a fixed rule where the choice of partner would be
    /// arbitrary).
    fn is_silhouette(&self, t: u32, k: usize) -> bool {
        let faces = self.topology.faces(self.topology.edge_of(t, k));
        let [f, g] = faces else {
            return true;
        };
        let other = if f.tri == t { g } else { f };
        let c = self.tri[t as usize];
        let (v1, v2, own) = (c[k], c[(k + 1) % 3], c[(k + 2) % 3]);
        self.side(v1, v2, own) * self.side(v1, v2, other.opposite) >= 0.0
    }

    /// A number whose sign is the side of vertex `p`'s projection relative to the screen line
    /// through `v1`'s and `v2`'s (both in front of the eye): the clip-space determinant of the
    /// three `(x, y, w)` is `w1 w2 wp` times the screen-space one, so multiplying by `wp` leaves
    /// the screen side, also for a `p` behind the eye.
    fn side(&self, v1: u32, v2: u32, p: u32) -> f64 {
        let [a, b, c] = [v1, v2, p].map(|v| self.clip[v as usize]);
        let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
        det * c[2]
    }

    /// The derivative of `hit.t` with respect to the clip-space `(x, y, w)` of the edge's two
    /// vertices, for the pair of pixel `p` along `axis`:
    /// `t = (xi1 eta2 - xi2 eta1) / D`, `D = eta2 - eta1`, so `dt/dxi1 = eta2 / D`,
    /// `dt/dxi2 = -eta1 / D`, `dt/deta1 = (t - xi2) / D`, `dt/deta2 = (xi1 - t) / D`; then through
    /// `X = (x/w + 1) W/2 - 1/2`, `Y = (1 - y/w) H/2 - 1/2`.
    pub fn t_gradient(&self, p: usize, axis: Axis, hit: &Hit) -> [(u32, [f64; 3]); 2] {
        let a = if hit.a_first { p } else { self.neighbour(p, axis) };
        let frame = self.frame(a, axis, hit.a_first);
        let k = hit.corner as usize;
        let c = self.tri[hit.tri as usize];
        let (v1, v2) = (c[k], c[(k + 1) % 3]);
        let [(x1, e1), (x2, e2)] = [v1, v2].map(|v| frame.local(self.screen[v as usize]));
        let d = e2 - e1;
        let t = hit.t;
        let local = [(e2 / d, (t - x2) / d), (-e1 / d, (x1 - t) / d)];
        let (half_w, half_h) = (0.5 * self.width as f64, 0.5 * self.height as f64);
        [(v1, local[0]), (v2, local[1])].map(|(v, (d_xi, d_eta))| {
            let [d_x, d_y] = frame.to_screen(d_xi, d_eta);
            let [x, y, w] = self.clip[v as usize];
            let (dx_dx, dx_dw) = (half_w / w, -x * half_w / (w * w));
            let (dy_dy, dy_dw) = (-half_h / w, y * half_h / (w * w));
            (v, [d_x * dx_dx, d_y * dy_dy, d_x * dx_dw + d_y * dy_dw])
        })
    }
}
