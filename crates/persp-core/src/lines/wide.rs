//! **Coverage of wide segments**: a rectangle in screen space, `width` pixels across whatever the
//! depth, covered like two triangles.
//!
//! End-cap rule: *butt* caps, as Vulkan's rectangular lines: the rectangle's short sides pass
//! through the segment's ends at right angles to it, so it neither stops short of nor runs past
//! its ends. Its corners `a +- n, b +- n` (`n` the half-width normal) are snapped like triangle
//! corners, and the two triangles `(a+n, b+n, b-n)` and `(a+n, b-n, a-n)` go through the core's
//! triangle setup: pixel centers inside are covered, the top-left rule settles centers on the
//! border (and on the shared diagonal, so no pixel is covered twice). Two segments that continue
//! each other in a straight line share their cap edge and tile without overlap; at a bend the
//! outer side of the joint is left open (no joins are drawn).

use crate::setup::{Plane, SetupBatch, SetupContext};

use super::setup::push_triangle;

/// Pushes the two triangles of the rectangle around `a`-`b` (continuous pixel coordinates, `a !=
/// b`); returns whether any can cover a pixel.
pub fn push_quad(ctx: &SetupContext, a: [f64; 2], b: [f64; 2], width: f64, depth: Plane, id: u32, out: &mut SetupBatch) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let scale = 0.5 * width / d[0].hypot(d[1]);
    let n = [-d[1] * scale, d[0] * scale];
    let corner = |p: [f64; 2], sign: f64| [p[0] + sign * n[0], p[1] + sign * n[1]];
    let quad = [corner(a, 1.0), corner(b, 1.0), corner(b, -1.0), corner(a, -1.0)];
    let first = push_triangle(ctx, [quad[0], quad[1], quad[2]], depth, id, out);
    let second = push_triangle(ctx, [quad[0], quad[2], quad[3]], depth, id, out);
    first | second
}
