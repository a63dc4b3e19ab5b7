//! **Coverage of points**: an axis-aligned square of `size` pixels around the point's snapped
//! position, covered like two triangles with the top-left rule, so the square is half-open (its
//! left and top sides are in, its right and bottom sides out). A square of an integer size `n`
//! therefore covers exactly `n x n` pixels wherever it lies (away from the image border).

use crate::fixed::{HALF_PIXEL, ONE_PIXEL, snap};
use crate::setup::{Plane, SetupBatch, SetupContext};

use super::setup::push_triangle;

/// Pushes the two triangles of the square around `center` (continuous pixel coordinates);
/// returns whether any can cover a pixel.
///
/// The corners are put on the sub-pixel grid *before* setup (the center snapped, then moved by
/// `size / 2` rounded to 1/256 pixel), so the square's side is the same at every position.
pub fn push_square(ctx: &SetupContext, center: [f64; 2], size: f64, depth: Plane, id: u32, out: &mut SetupBatch) -> bool {
    let c = center.map(snap);
    let half = (size * HALF_PIXEL as f64).round() as i64;
    // Exact multiples of 1/256: setup snaps them back to the same integers.
    let px = |sub: i64| sub as f64 / ONE_PIXEL as f64;
    let (x0, x1, y0, y1) = (px(c[0] - half), px(c[0] + half), px(c[1] - half), px(c[1] + half));
    let first = push_triangle(ctx, [[x0, y0], [x1, y0], [x1, y1]], depth, id, out);
    let second = push_triangle(ctx, [[x0, y0], [x1, y1], [x0, y1]], depth, id, out);
    first | second
}
