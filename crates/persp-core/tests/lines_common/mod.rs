//! Shared helpers of the `lines_*` tests: independent references for segment coverage and for the
//! values at covered pixels, written from the definitions and sharing no code with persp.
//!
//! - [`diamond_covers`]: the diamond-exit rule of the OpenGL specification, literally: the
//!   segment moved by `-(eps, eps^2)` meets the pixel's open diamond and its end is not in it,
//!   with a concrete `eps = 2^-20` sub-pixel units, tested exactly in i128 by separating axes.
//!   (`eps` is small enough that no event of the rule falls in `(0, eps]` for coordinates below
//!   2^15 sub-pixel units = 128 pixels: every such event has `eps >= 2^-16`.)
//! - [`reference_hit`]: at a pixel center, the point of the segment whose projection is closest
//!   to the center along the segment's screen direction (clamped to the image of the visible
//!   part), found by solving one linear equation in clip space, after clipping by interval
//!   arithmetic on `t`.
#![allow(dead_code)]

use persp_core::Resolution;

/// One pixel in sub-pixel units.
pub const UNIT: i64 = 256;

/// Scale of the reference's fixed point: sub-pixel units times 2^40, so `eps = 2^20` and
/// `eps^2 = 1` in these units.
const SCALE: i128 = 1 << 40;
const EPS: i128 = 1 << 20;

/// The clip-space position (w = 1) of the point at sub-pixel coordinates `sub` (x right, y down)
/// in an image of `res`: exact in f32 for the small images these tests use, so persp snaps it
/// back to `sub` exactly.
pub fn at_subpixel(res: Resolution, sub: [i64; 2], z: f32) -> [f32; 4] {
    let (w, h) = (res.width() as f64, res.height() as f64);
    let x = 2.0 * sub[0] as f64 / (UNIT as f64 * w) - 1.0;
    let y = 1.0 - 2.0 * sub[1] as f64 / (UNIT as f64 * h);
    assert_eq!(x as f32 as f64, x, "not exact in f32");
    assert_eq!(y as f32 as f64, y, "not exact in f32");
    [x as f32, y as f32, z, 1.0]
}

/// The same, from pixel coordinates that are multiples of 1/256.
pub fn at_pixel(res: Resolution, px: [f64; 2], z: f32) -> [f32; 4] {
    let sub = px.map(|v| (v * UNIT as f64) as i64);
    assert_eq!(sub.map(|v| v as f64 / UNIT as f64), px, "not on the 1/256 grid");
    at_subpixel(res, sub, z)
}

/// Whether the width-1 segment from `a` to `b` (sub-pixel units) covers pixel (row, col) by the
/// diamond-exit rule.
pub fn diamond_covers(a: [i64; 2], b: [i64; 2], row: i64, col: i64) -> bool {
    let moved = |p: [i64; 2]| [p[0] as i128 * SCALE - EPS, p[1] as i128 * SCALE - 1];
    let (p, q) = (moved(a), moved(b));
    let f = [(col * UNIT + UNIT / 2) as i128 * SCALE, (row * UNIT + UNIT / 2) as i128 * SCALE];
    let r = (UNIT / 2) as i128 * SCALE;
    if (q[0] - f[0]).abs() + (q[1] - f[1]).abs() < r {
        return false; // the end lies in the diamond
    }
    // Separating axes of the open diamond and the closed segment: the diamond's two edge normals
    // and the segment's normal. Disjoint iff the projections do not overlap on one of them.
    for n in [[1i128, 1], [1, -1]] {
        let proj = |v: [i128; 2]| n[0] * v[0] + n[1] * v[1];
        let (lo, hi) = (proj(p).min(proj(q)), proj(p).max(proj(q)));
        if hi <= proj(f) - r || lo >= proj(f) + r {
            return false;
        }
    }
    let d = [q[0] - p[0], q[1] - p[1]];
    let n = [-d[1], d[0]];
    let offset = n[0] * (p[0] - f[0]) + n[1] * (p[1] - f[1]);
    offset.abs() < r * d[0].abs().max(d[1].abs())
}

/// Every pixel (row, col) of `res` the segment covers, by [`diamond_covers`].
pub fn diamond_pixels(a: [i64; 2], b: [i64; 2], res: Resolution) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for row in 0..res.height() {
        for col in 0..res.width() {
            if diamond_covers(a, b, row as i64, col as i64) {
                out.push((row, col));
            }
        }
    }
    out
}

/// The pixels (row, col) whose `tri_id` is `id`.
pub fn pixels_of(tri_id: &[i32], res: Resolution, id: i32) -> Vec<(usize, usize)> {
    (0..res.pixels()).filter(|&p| tri_id[p] == id).map(|p| (p / res.width(), p % res.width())).collect()
}

/// The reference's values at one pixel center.
#[derive(Debug, Clone, Copy)]
pub struct LineHit {
    /// Parameter along the parent segment, perspective-correct.
    pub t: f64,
    /// The screen-space (affine) parameter of the same pixel, mapped onto the parent's visible
    /// range: what linear interpolation in screen space would give (the paper's Figure 1).
    pub t_affine: f64,
    pub depth: f64,
    pub w: f64,
}

/// The range of `t` in [0, 1] where `a + t (b - a)` satisfies `-w <= z <= w` (and `w > 0`).
pub fn visible_range(a: [f64; 4], b: [f64; 4]) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    // Each constraint c0 + t (c1 - c0) >= 0.
    for (c0, c1) in [(a[2] + a[3], b[2] + b[3]), (a[3] - a[2], b[3] - b[2])] {
        let slope = c1 - c0;
        if slope == 0.0 {
            if c0 < 0.0 {
                return None;
            }
        } else if slope > 0.0 {
            lo = lo.max(-c0 / slope);
        } else {
            hi = hi.min(-c0 / slope);
        }
    }
    (lo < hi).then_some((lo, hi))
}

fn lerp4(a: [f64; 4], b: [f64; 4], t: f64) -> [f64; 4] {
    [0, 1, 2, 3].map(|k| a[k] + t * (b[k] - a[k]))
}

/// Continuous pixel coordinates (x right, y down) of a clip-space point.
pub fn to_pixel(res: Resolution, p: [f64; 4]) -> [f64; 2] {
    [(p[0] / p[3] + 1.0) * 0.5 * res.width() as f64, (1.0 - p[1] / p[3]) * 0.5 * res.height() as f64]
}

/// The reference at the center of pixel (row, col) for the segment `a`-`b` (clip space), or
/// `None` if no part of it is visible.
pub fn reference_hit(res: Resolution, a: [f32; 4], b: [f32; 4], row: usize, col: usize) -> Option<LineHit> {
    let (a, b) = (a.map(f64::from), b.map(f64::from));
    let (t0, t1) = visible_range(a, b)?;
    let (p0, p1) = (to_pixel(res, lerp4(a, b, t0)), to_pixel(res, lerp4(a, b, t1)));
    let d = [p1[0] - p0[0], p1[1] - p0[1]];
    let center = [col as f64 + 0.5, row as f64 + 0.5];
    // The closest point along d of the visible piece's image: clamped to its ends on screen.
    let s = (((center[0] - p0[0]) * d[0] + (center[1] - p0[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
    let c = [p0[0] + s * d[0], p0[1] + s * d[1]];
    // The segment's point that projects there: (pixel(t) - c) . d = 0, times w(t) > 0, is linear
    // in t, with pixel(t) w(t) = ((x + w) W / 2, (w - y) H / 2) at t.
    let (wf, hf) = (res.width() as f64 / 2.0, res.height() as f64 / 2.0);
    let g = |p: [f64; 4]| ((p[0] + p[3]) * wf - c[0] * p[3]) * d[0] + ((p[3] - p[1]) * hf - c[1] * p[3]) * d[1];
    let (g0, g1) = (g(a), g(b));
    let t = (g0 / (g0 - g1)).clamp(t0, t1);
    let p = lerp4(a, b, t);
    Some(LineHit { t, t_affine: t0 + s * (t1 - t0), depth: p[2] / p[3], w: p[3] })
}

/// The worst differences of persp's values from the reference over the pixels segment `id`
/// covers.
#[derive(Debug, Default)]
pub struct LineReport {
    pub pixels: usize,
    pub max_t_err: f64,
    pub max_depth_err: f64,
    pub max_w_rel_err: f64,
    /// The largest difference between the affine and the perspective-correct parameter.
    pub max_affine_gap: f64,
}

pub fn compare_segment(frags: &persp_core::Fragments, id: i32, a: [f32; 4], b: [f32; 4]) -> LineReport {
    let res = frags.res;
    let mut rep = LineReport::default();
    for (row, col) in pixels_of(&frags.tri_id, res, id) {
        let p = row * res.width() + col;
        let hit = reference_hit(res, a, b, row, col).expect("a covered pixel has a visible segment");
        let bary = frags.bary[p];
        assert_eq!(bary[2], 0.0, "the third weight of a segment pixel is 0");
        rep.pixels += 1;
        rep.max_t_err = rep.max_t_err.max((bary[1] as f64 - hit.t).abs()).max((bary[0] as f64 - (1.0 - hit.t)).abs());
        rep.max_depth_err = rep.max_depth_err.max((frags.depth[p] as f64 - hit.depth).abs());
        rep.max_w_rel_err = rep.max_w_rel_err.max(((frags.w[p] as f64 - hit.w) / hit.w).abs());
        rep.max_affine_gap = rep.max_affine_gap.max((hit.t_affine - hit.t).abs());
    }
    rep
}
