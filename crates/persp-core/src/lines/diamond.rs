//! **Coverage of width-1 segments**: the diamond-exit rule, exactly, in integer arithmetic.
//!
//! The rule, as the OpenGL specification words it (4.6 core, section 14.5.1; Direct3D 11's aliased
//! lines use the same diamond-exit test with their own border conventions): each pixel center `f` owns the open diamond `|x - x_f| + |y - y_f| <
//! 1/2`; a segment from `a` to `b` covers `f` when it meets `f`'s diamond and `b` is not inside
//! it, both taken after moving the segment by `-(eps, eps^2)` for an infinitely small `eps`
//! (which settles every point that lies exactly on a diamond's border). So each segment is
//! half-open: it leaves out the pixel its end lies in, which the next segment of a polyline
//! starts with.
//!
//! Here, with the ends snapped to 1/256 pixel (`fixed`), every test of the rule is an exact
//! integer comparison with the `eps` terms as tie-breakers. What it comes to, for an *x-major*
//! segment (`|dy| <= |dx|`, the specification's classes; y-major swaps the roles of x and y):
//!
//! 1. **Middle.** For a center whose x lies between the ends (`x_a <= x_f < x_b` if `dx > 0`),
//!    the nearest point of the segment in the L1 sense is the one straight above or below it
//!    (slope at most 1), so `f` is covered iff the segment's y at `x_f` is within 1/2 pixel:
//!    `-R m <= E <= R m` with the integer `E = |dx| (y_f - y_a) - sign(dx) dy (x_f - x_a)`,
//!    `m = |dx|` and `R` half a pixel. The `eps` terms make one side strict: the lower one if
//!    `sign(dx) dy > 0`, else the upper one (for y-major segments always the upper one). That is a
//!    strip one pixel high: exactly one center per column.
//! 2. **Start.** Before `x_a`, the nearest point is `a` itself: the one pixel whose diamond holds
//!    `a` is covered (unless `b` is in it too). It lies in the strip (the strip's height at most
//!    grows by the slope, at most 1), one column before the middle ones.
//! 3. **End.** Past `x_b` only `b`'s own diamond could be met, and that pixel is left out. When
//!    that pixel is a middle one it is the last middle column (and in the strip, by the same
//!    argument as 2), so the column range loses that column.
//!
//! The coverage of a segment is therefore *the strip, within an exact range of columns*: two
//! integer [`Edge`]s and an inclusive range, which the core's tile rasterizer handles as it
//! handles triangles. `tests/lines_diamond.rs` checks it pixel by pixel against a brute-force
//! reference that intersects the segment with every diamond using a concrete small `eps`.

use crate::edge::Edge;
use crate::fixed::{HALF_PIXEL, ONE_PIXEL, first_center_at_or_after, last_center_at_or_before, pixel_center};

/// A diamond's L1 radius, in sub-pixel units (half a pixel).
const R: i64 = HALF_PIXEL;

/// The pixels a width-1 segment covers: centers with both `edges >= 0`, in the rows and columns
/// of `bbox`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiamondLine {
    pub edges: [Edge; 2],
    /// Inclusive `[row_min, row_max, col_min, col_max]`, not clamped to the image. Exact along
    /// the major axis, within a pixel along the other.
    pub bbox: [i64; 4],
}

/// Whether the moved end `p - (eps, eps^2)` lies in the open diamond of the center `f`
/// (sub-pixel units): `|X| + |Y| < R`, and on the border exactly when `X = x_f - x_p < 0`, since
/// the `eps` term outweighs the `eps^2` one.
fn in_diamond(p: [i64; 2], f: [i64; 2]) -> bool {
    let (x, y) = (f[0] - p[0], f[1] - p[1]);
    let l1 = x.abs() + y.abs();
    l1 < R || (l1 == R && x < 0)
}

/// The pixel `[col, row]` whose diamond holds the moved `p`, if any (the diamonds are disjoint).
/// Only `p`'s own pixel and its four neighbours reach into `p`'s pixel square.
fn diamond_pixel(p: [i64; 2]) -> Option<[i64; 2]> {
    let (col, row) = (p[0].div_euclid(ONE_PIXEL), p[1].div_euclid(ONE_PIXEL));
    [[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]]
        .into_iter()
        .map(|[dc, dr]| [col + dc, row + dr])
        .find(|&[c, r]| in_diamond(p, [pixel_center(c), pixel_center(r)]))
}

/// The coverage of the segment from `a` to `b` (snapped, sub-pixel units), or `None` if it covers
/// no pixel (zero length, or too short to leave a diamond).
///
/// ```
/// use persp_core::fixed::pixel_center;
/// use persp_core::lines::diamond::diamond_line;
/// // From the center of pixel (row 0, col 0) to the center of (0, 3): columns 0..=2 of row 0.
/// let line = diamond_line([pixel_center(0), pixel_center(0)], [pixel_center(3), pixel_center(0)]).unwrap();
/// assert_eq!(line.bbox[2..], [0, 2]);
/// assert!(line.edges.iter().all(|e| e.at_pixel(0, 1) >= 0));
/// assert!(line.edges.iter().any(|e| e.at_pixel(1, 1) < 0));
/// ```
pub fn diamond_line(a: [i64; 2], b: [i64; 2]) -> Option<DiamondLine> {
    let x_major = (b[0] - a[0]).abs() >= (b[1] - a[1]).abs();
    // Major axis u, minor axis v, as indices into [x, y].
    let (u, v) = if x_major { (0, 1) } else { (1, 0) };
    let (du, dv) = (b[u] - a[u], b[v] - a[v]);
    if du == 0 {
        return None; // zero length (a non-zero segment has a non-zero major extent)
    }
    let s = du.signum();
    let m = du.abs();
    // E = m (V - a_v) - s dv (U - a_u), as a X + b Y + k.
    let mut coef = [0i64; 2];
    coef[v] = m;
    coef[u] = -s * dv;
    let k = -m * a[v] + s * dv * a[u];
    let (lower_strict, upper_strict) = if x_major { (s * dv > 0, s * dv <= 0) } else { (false, true) };
    let lower = Edge { a: coef[0], b: coef[1], c: k + R * m - i64::from(lower_strict) };
    let upper = Edge { a: -coef[0], b: -coef[1], c: -k + R * m - i64::from(upper_strict) };

    // 1. Middle: centers in [a_u, b_u) (or [b_u, a_u) going backwards).
    let (mut lo, mut hi) = if s > 0 {
        (first_center_at_or_after(a[u]), last_center_at_or_before(b[u] - 1))
    } else {
        (first_center_at_or_after(b[u]), last_center_at_or_before(a[u] - 1))
    };
    let middle = |f: i64| if s > 0 { a[u] <= f && f < b[u] } else { b[u] <= f && f < a[u] };
    let (start, end) = (diamond_pixel(a), diamond_pixel(b));
    // 2. Start: `a`'s pixel when it lies before the middle range.
    if let Some(p) = start {
        let f = pixel_center(p[u]);
        if start != end && (if s > 0 { f < a[u] } else { f >= a[u] }) {
            if s > 0 { lo -= 1 } else { hi += 1 }
        }
    }
    // 3. End: `b`'s pixel is left out.
    if let Some(p) = end
        && middle(pixel_center(p[u]))
    {
        if s > 0 { hi -= 1 } else { lo += 1 }
    }
    if lo > hi {
        return None;
    }
    // Along the minor axis the strip reaches less than R beyond the segment's line over the
    // first and last major centers (the line's minor coordinate there, rounded outwards).
    let line_at = |f: i64| {
        let num = (f - a[u]) * dv;
        (a[v] + floor_div(num, du), a[v] - floor_div(-num, du))
    };
    let (first, last) = (line_at(pixel_center(lo)), line_at(pixel_center(hi)));
    let minor = [first_center_at_or_after(first.0.min(last.0) - R), last_center_at_or_before(first.1.max(last.1) + R)];
    let bbox = if x_major { [minor[0], minor[1], lo, hi] } else { [lo, hi, minor[0], minor[1]] };
    Some(DiamondLine { edges: [lower, upper], bbox })
}

/// `floor(n / d)` for `d != 0`.
fn floor_div(n: i64, d: i64) -> i64 {
    if d < 0 { (-n).div_euclid(-d) } else { n.div_euclid(d) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diamonds_are_disjoint_and_settle_their_borders() {
        // The left corner of pixel (0, 1)'s diamond is the right corner of (0, 0)'s: moved left
        // by eps it is inside (0, 0)'s.
        let p = [ONE_PIXEL, HALF_PIXEL];
        assert_eq!(diamond_pixel(p), Some([0, 0]));
        // The top corner of (1, 0)'s diamond (= bottom corner of (0, 0)'s): moved left, it is
        // outside both.
        assert_eq!(diamond_pixel([HALF_PIXEL, ONE_PIXEL]), None);
        // A pixel center is in its own diamond; a pixel corner in none.
        assert_eq!(diamond_pixel([pixel_center(5), pixel_center(-2)]), Some([5, -2]));
        assert_eq!(diamond_pixel([0, 0]), None);
    }
}
