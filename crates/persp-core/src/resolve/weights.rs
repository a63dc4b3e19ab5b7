//! The weight formula of resolve (module doc of [`super`]): per run of one triangle's pixels
//! along a row, the weights, `w` and the blanking of unresolvable centers, portable, with the
//! AVX2 kernel of [`super::weights4`] taking the runs where the caller's build has it.

use crate::bin_entry::BATCH_PRIMITIVES;
use crate::binning::TILE_W;
use crate::fragments::GBufferRow;
use crate::setup::{Plane, SetupBatch};
use crate::simd::Isa;

/// Per weight, one value per pixel of a run.
pub(super) type Weights = [[f32; TILE_W]; 3];

/// Empties `run` of `out`.
pub(super) fn clear(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    out.tri_id[run.clone()].fill(-1);
    out.bary[run.clone()].fill([0.0; 3]);
    out.depth[run.clone()].fill(f32::INFINITY);
    out.w[run].fill(f32::INFINITY);
}

/// Resolves `run` of `out` (whose depths are already there), pixels of triangle `id` in image
/// row `row`; `out` starts at image column `first_col`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn resolve_triangle<S: Isa>(
    isa: S,
    id: u32,
    row: i64,
    first_col: i64,
    batches: &[SetupBatch],
    out: &mut GBufferRow<'_>,
    weights: &mut Weights,
    run: std::ops::Range<usize>,
) {
    let planes = batches[id as usize / BATCH_PRIMITIVES].planes[id as usize % BATCH_PRIMITIVES];
    let r = row as f64;
    let row_parts = planes.map(|p| p.row_part(r));
    out.tri_id[run.clone()].fill(id as i32);
    let run_col = (first_col + run.start as i64) as f64;
    let (depth, bary, w) = (&out.depth[run.clone()], &mut out.bary[run.clone()], &mut out.w[run.clone()]);
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    let bad = match isa.avx2() {
        // SAFETY: `_avx2` proves that the CPU has AVX2.
        Some(_avx2) => unsafe { super::weights4::resolve_run_avx2(&planes, row_parts, run_col, depth, weights, bary, w) },
        None => resolve_run(&planes, row_parts, run_col, depth, weights, bary, w),
    };
    #[cfg(not(all(target_arch = "x86_64", feature = "simd")))]
    let bad = {
        let _ = isa;
        resolve_run(&planes, row_parts, run_col, depth, weights, bary, w)
    };
    // Unresolvable centers (module doc) are rare: blank them in a second pass over the staged
    // run, so that the pass above stays branch-free and vectorized.
    if bad {
        blank_unresolvable(out, run);
    }
}

/// The weights and `w` of a run of pixels of one triangle, whose `depth`s are given: the
/// vectorized heart of resolve. Computed into the separate arrays of `b` first (they vectorize 4
/// doubles wide), then interleaved. Returns whether some pixel is [`unresolvable`], found in the same
/// branch-free pass.
#[inline(always)]
pub(super) fn resolve_run(
    planes: &[Plane; 3],
    row_parts: [f64; 3],
    first_col: f64,
    depth: &[f32],
    b: &mut Weights,
    bary: &mut [[f32; 3]],
    w: &mut [f32],
) -> bool {
    let n = w.len();
    let mut bad = false;
    for i in 0..n {
        let c = first_col + (i as i32) as f64;
        let q = [0, 1, 2].map(|k| planes[k].at(c, row_parts[k]));
        let inv = 1.0 / (q[0] + q[1] + q[2]);
        for k in 0..3 {
            b[k][i] = (q[k] * inv) as f32;
        }
        w[i] = inv as f32;
        bad |= unresolvable(depth[i], w[i], [b[0][i], b[1][i], b[2][i]]);
    }
    for (i, out) in bary.iter_mut().enumerate() {
        *out = [b[0][i], b[1][i], b[2][i]];
    }
    bad
}

/// Whether no pixel of a run of one triangle's pixels, columns `first..=last` of a row, can be
/// [`unresolvable`] through its weights or `w` (its depths are left to test), decided at the
/// run's two ends. Along a row each `q_k` and their sum `s = 1/w` are linear in the column, so
/// `s` positive at both ends is positive between them, and each weight `q_k / s`, a
/// linear-fractional function of the column, takes its extremes at the ends. The margins (`s`
/// a millionth of the `q` it sums, weights 0.001 inside `[-1, 2]`, `1/s` far below f32's
/// largest) are many orders above the relative 1e-15 by which the per-pixel f64 arithmetic can
/// differ from these values, so where this holds the per-pixel test cannot fail.
// Used by the AVX2 kernels only, and tested in every build.
#[cfg_attr(not(all(target_arch = "x86_64", feature = "simd")), allow(dead_code))]
pub(super) fn run_resolvable(planes: &[Plane; 3], row_parts: [f64; 3], first: f64, last: f64) -> bool {
    const MARGIN: f64 = 1e-3;
    let end = |col: f64| {
        let q = [0, 1, 2].map(|k| planes[k].at(col, row_parts[k]));
        (q, q[0] + q[1] + q[2], q[0].abs() + q[1].abs() + q[2].abs())
    };
    let ((q0, s0, m0), (q1, s1, m1)) = (end(first), end(last));
    let floor = (1e-6 * m0.max(m1)).max(1e-30);
    // -1 + MARGIN <= q / s <= 2 - MARGIN, for s > 0 (tested first).
    let weights_inside = |q: [f64; 3], s: f64| q.iter().all(|&q| ((-1.0 + MARGIN) * s..=(2.0 - MARGIN) * s).contains(&q));
    // Written so that NaN anywhere fails.
    s0 > floor && s1 > floor && weights_inside(q0, s0) && weights_inside(q1, s1)
}

/// Whether a covered center cannot be resolved: beyond the triangle's horizon (`1/w <= 0` there:
/// w negative, infinite or NaN, or weights outside `[-1, 2]`), or at a depth that is not below
/// `+inf` (which the depth test never lets in; only a sole piece's depths reach here unchecked).
/// Branch-free (`&`, not `&&`), so that loops calling it vectorize.
#[inline(always)]
pub(super) fn unresolvable(depth: f32, w: f32, bary: [f32; 3]) -> bool {
    // `&`, not a range's `&&`: no branch, so that the loops calling this vectorize.
    #[allow(clippy::manual_range_contains)]
    let weight_ok = |b: f32| (b >= -1.0) & (b <= 2.0);
    let ok = (depth < f32::INFINITY) & (w > 0.0) & (w < f32::INFINITY);
    !(ok & weight_ok(bary[0]) & weight_ok(bary[1]) & weight_ok(bary[2]))
}

/// Empties the pixels of `run` that cannot be resolved.
#[cold]
fn blank_unresolvable(out: &mut GBufferRow<'_>, run: std::ops::Range<usize>) {
    for p in run {
        if unresolvable(out.depth[p], out.w[p], out.bary[p]) {
            clear(out, p..p + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where `run_resolvable` says a run is safe, the per-pixel test passes at every pixel of it
    /// (the same arithmetic as `resolve_run`). Runs straddling a horizon (`1/w` crossing zero)
    /// and weights grazing -1 and 2 are among the cases, and both answers must occur often.
    #[test]
    fn resolvable_runs_have_no_unresolvable_pixel() {
        struct Lcg(u64);
        impl Lcg {
            fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
                self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                lo + (hi - lo) * (self.0 >> 11) as f64 / (1u64 << 53) as f64
            }
            /// A weight: sometimes right at (or just inside) -1 or 2.
            fn weight(&mut self, grazing: bool) -> f64 {
                let u = self.uniform(0.0, 1.0);
                if grazing { [-1.0, 2.0, -0.999, 1.999][(u * 4.0) as usize % 4] } else { -1.2 + 3.4 * u }
            }
        }
        let mut rng = Lcg(99);
        let (mut safe, mut unsafe_) = (0, 0);
        for case in 0..20_000 {
            let (first, len) = (rng.uniform(0.0, 4000.0).floor(), rng.uniform(2.0, 300.0).floor());
            // 1/w = s0 + ds * (col - first), zero somewhere near the run for some cases.
            let s0 = if case % 3 == 0 { rng.uniform(-1e-3, 1e-3) } else { rng.uniform(1e-6, 2.0) };
            let ds = rng.uniform(-1.0, 1.0) * s0.abs() / len * rng.uniform(0.0, 3.0);
            // Weights: two chosen at the run's ends, the third what makes them sum to one.
            let grazing = case % 5 == 0;
            let b_first = [rng.weight(grazing), rng.weight(grazing)];
            let b_last = [rng.weight(grazing), rng.weight(grazing)];
            let s_last = s0 + ds * (len - 1.0);
            let planes: [Plane; 3] = std::array::from_fn(|k| {
                let at = |b: [f64; 2], s: f64| if k < 2 { b[k] * s } else { (1.0 - b[0] - b[1]) * s };
                let (q0, q1) = (at(b_first, s0), at(b_last, s_last));
                let a = (q1 - q0) / (len - 1.0).max(1.0);
                Plane { a, b: 0.0, k: q0 - a * first }
            });
            let row_parts = planes.map(|p| p.row_part(0.0));
            let last = first + len - 1.0;
            let resolvable = run_resolvable(&planes, row_parts, first, last);
            if resolvable {
                safe += 1;
                for c in 0..len as usize {
                    let col = first + c as f64;
                    let q = [0, 1, 2].map(|k| planes[k].at(col, row_parts[k]));
                    let inv = 1.0 / (q[0] + q[1] + q[2]);
                    let b = q.map(|q| (q * inv) as f32);
                    assert!(!unresolvable(0.5, inv as f32, b), "case {case}: column {col} of {first}..={last}");
                }
            } else {
                unsafe_ += 1;
            }
        }
        assert!(safe > 2000 && unsafe_ > 2000, "{safe} resolvable, {unsafe_} not");
    }
}
