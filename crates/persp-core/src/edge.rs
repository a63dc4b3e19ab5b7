//! Integer edge functions with the top-left fill rule folded into their constant.
//!
//! For a directed edge from `p0` to `p1` (sub-pixel units, x right, y down), the edge function is
//! `E(P) = a X + b Y + c` with `a = y1 - y0`, `b = -(x1 - x0)`, `c = -(a x0 + b y0)`. `setup`
//! orders every triangle so that its interior has `E >= 0` for all three edges.
//!
//! Top-left rule, in image space (y down), as Direct3D and OpenGL define it: a pixel center exactly
//! on an edge belongs to the triangle only if the edge is a *left* edge (the interior is to its
//! right: `a > 0`) or a *top* edge (horizontal with the interior below it: `a == 0 && b > 0`).
//! Since `E` is an integer, excluding the others is one subtraction at setup: `c -= 1`, after which
//! every test is `E >= 0`.

use crate::fixed::{HALF_PIXEL, ONE_PIXEL, pixel_center};

/// One edge function `E(X, Y) = a X + b Y + c`; inside (or owned) where `E >= 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    pub a: i64,
    pub b: i64,
    pub c: i64,
}

impl Edge {
    /// The edge from `p0` to `p1`, with the top-left bias applied.
    pub fn new(p0: [i64; 2], p1: [i64; 2]) -> Edge {
        let a = p1[1] - p0[1];
        let b = -(p1[0] - p0[0]);
        let top_left = a > 0 || (a == 0 && b > 0);
        let c = -(a * p0[0] + b * p0[1]) - if top_left { 0 } else { 1 };
        Edge { a, b, c }
    }

    /// `E` at a point in sub-pixel units.
    pub fn eval(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }

    /// `E` at the center of pixel (row, column).
    pub fn at_pixel(&self, row: i64, col: i64) -> i64 {
        self.eval(pixel_center(col), pixel_center(row))
    }

    /// The bound this edge puts on the columns of row `row` and of each row below it, stepped
    /// row by row (see [`RowBound`]): the columns whose centers have `E >= 0`. Exact: `E` along
    /// a row is `S col + K` with integers `S`, `K`, solved by floor division, so the span equals
    /// the per-pixel test bit for bit.
    pub fn row_bound(&self, row: i64) -> RowBound {
        let step = self.a * ONE_PIXEL;
        let k = self.a * HALF_PIXEL + self.b * pixel_center(row) + self.c;
        let row_step = self.b * ONE_PIXEL;
        if step == 0 {
            return RowBound { kind: BoundKind::Constant, q: k, rem: 0, d: 1, dq: row_step, dr: 0 };
        }
        // S col + K >= 0 <=> col >= ceil(-K / S) = -floor(K / S) for S > 0, and
        // col <= floor(K / -S) for S < 0: both a floor division of K by |S|.
        let kind = if step > 0 { BoundKind::First } else { BoundKind::Last };
        let d = step.abs();
        RowBound { kind, q: k.div_euclid(d), rem: k.rem_euclid(d), d, dq: row_step.div_euclid(d), dr: row_step.rem_euclid(d) }
    }

    /// The largest value of `E` over the pixel centers of a rectangle of pixels (inclusive).
    pub fn max_over(&self, rows: (i64, i64), cols: (i64, i64)) -> i64 {
        let col = if self.a > 0 { cols.1 } else { cols.0 };
        let row = if self.b > 0 { rows.1 } else { rows.0 };
        self.at_pixel(row, col)
    }

    /// The smallest value of `E` over the pixel centers of a rectangle of pixels (inclusive).
    pub fn min_over(&self, rows: (i64, i64), cols: (i64, i64)) -> i64 {
        let col = if self.a > 0 { cols.0 } else { cols.1 };
        let row = if self.b > 0 { rows.0 } else { rows.1 };
        self.at_pixel(row, col)
    }
}

/// What an edge allows of one row's columns, stepped exactly to the next row: `E` along row `r`
/// is `S col + K(r)`, with `K` growing by `b` pixels a row, so the floor division `K / |S|` that
/// bounds the span is carried as a quotient and a remainder and updated by an addition and a
/// compare per row. A piece pays two divisions per edge per tile instead of one per edge per
/// row.
#[derive(Debug, Clone, Copy)]
pub struct RowBound {
    kind: BoundKind,
    /// `floor(K / d)` (for `Constant`: `K` itself).
    q: i64,
    /// `K - q d`, in `[0, d)`.
    rem: i64,
    d: i64,
    /// The per-row change of `K`, as `dq d + dr` with `dr` in `[0, d)`.
    dq: i64,
    dr: i64,
}

#[derive(Debug, Clone, Copy)]
enum BoundKind {
    /// Columns from `-q` on.
    First,
    /// Columns up to `q`.
    Last,
    /// A horizontal edge: every column if `q = K >= 0`, none otherwise.
    Constant,
}

impl RowBound {
    /// Narrows the inclusive column range `[lo, hi]` of the current row.
    #[inline(always)]
    pub fn clip(&self, lo: &mut i64, hi: &mut i64) {
        match self.kind {
            BoundKind::First => *lo = (*lo).max(-self.q),
            BoundKind::Last => *hi = (*hi).min(self.q),
            BoundKind::Constant if self.q < 0 => *hi = *lo - 1,
            BoundKind::Constant => {}
        }
    }

    /// Moves to the next row down.
    #[inline(always)]
    pub fn next_row(&mut self) {
        self.q += self.dq;
        self.rem += self.dr;
        if self.rem >= self.d {
            self.rem -= self.d;
            self.q += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_span(e: &Edge, row: i64, lo: i64, hi: i64) -> (i64, i64) {
        let inside: Vec<i64> = (lo..=hi).filter(|&c| e.at_pixel(row, c) >= 0).collect();
        match (inside.first(), inside.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (0, -1),
        }
    }

    #[test]
    fn stepped_row_bounds_match_the_per_pixel_test() {
        let pts = [[-300i64, 77], [5000, 1234], [130, 4000], [130, -50], [1024, 1024], [9, 9000], [-7, 1024]];
        for &p0 in &pts {
            for &p1 in &pts {
                if p0 == p1 {
                    continue;
                }
                let e = Edge::new(p0, p1);
                let mut bound = e.row_bound(-5);
                for row in -5..60 {
                    let (mut lo, mut hi) = (-3, 40);
                    bound.clip(&mut lo, &mut hi);
                    bound.next_row();
                    let (blo, bhi) = brute_span(&e, row, -3, 40);
                    if blo > bhi {
                        assert!(lo > hi, "edge {p0:?}->{p1:?} row {row}: expected empty, got {lo}..={hi}");
                    } else {
                        assert_eq!((lo, hi), (blo, bhi), "edge {p0:?}->{p1:?} row {row}");
                    }
                }
            }
        }
    }

    #[test]
    fn bias_excludes_right_and_bottom_edges_only() {
        // A vertical edge going down (a > 0): left edge, keeps E == 0.
        let left = Edge::new([256, 0], [256, 512]);
        assert_eq!(left.eval(256, 100), 0);
        // The same edge going up (a < 0): right edge, E == 0 becomes -1.
        let right = Edge::new([256, 512], [256, 0]);
        assert_eq!(right.eval(256, 100), -1);
        // Horizontal edge going left (a == 0, b = -(dx) > 0): top edge.
        let top = Edge::new([512, 256], [0, 256]);
        assert_eq!(top.eval(100, 256), 0);
        let bottom = Edge::new([0, 256], [512, 256]);
        assert_eq!(bottom.eval(100, 256), -1);
    }
}
