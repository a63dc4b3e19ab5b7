//! The weight kernel of [`super::weights`] four pixels at a time in AVX2 registers.

use std::arch::x86_64::*;

use super::weights::{Weights, resolve_run, run_resolvable};
use crate::setup::Plane;

/// [`resolve_run`] four pixels at a time in AVX2 registers (the compiler's own vectorization of
/// it spends most of its instructions converting and shuffling), weights interleaved in
/// registers, then the rest through `resolve_run`. The same operations in the same order,
/// without FMA, so the same bits.
#[target_feature(enable = "avx2")]
pub(super) fn resolve_run_avx2(
    planes: &[Plane; 3],
    row_parts: [f64; 3],
    first_col: f64,
    depth: &[f32],
    b: &mut Weights,
    bary: &mut [[f32; 3]],
    w: &mut [f32],
) -> bool {
    let n = w.len();
    if n < 4 {
        return resolve_run(planes, row_parts, first_col, depth, b, bary, w);
    }
    let vectors = n / 4 * 4;
    let kernel = Weights4::new(planes, row_parts);
    // Long runs test their weights once, at their ends (short ones would spend more on it).
    let (depth_v, bary_v, w_v) = (&depth[..vectors], &mut bary[..vectors], &mut w[..vectors]);
    let ok = if n >= 16 && run_resolvable(planes, row_parts, first_col, first_col + (n - 1) as f64) {
        weights_run4::<false>(&kernel, first_col, depth_v, bary_v, w_v)
    } else {
        weights_run4::<true>(&kernel, first_col, depth_v, bary_v, w_v)
    };
    let tail = resolve_run(planes, row_parts, first_col + vectors as f64, &depth[vectors..], b, &mut bary[vectors..], &mut w[vectors..]);
    tail | !ok
}

/// [`resolve_run_avx2`]'s loop over a run of `w.len()` pixels (a multiple of 4) from column
/// `first_col`; returns whether every pixel was resolvable.
#[target_feature(enable = "avx2")]
#[inline]
fn weights_run4<const TEST_WEIGHTS: bool>(kernel: &Weights4, first_col: f64, depth: &[f32], bary: &mut [[f32; 3]], w: &mut [f32]) -> bool {
    assert!(w.len().is_multiple_of(4) && depth.len() == w.len() && bary.len() == w.len());
    let four = _mm256_set1_pd(4.0);
    let mut col = _mm256_add_pd(_mm256_set1_pd(first_col), _mm256_set_pd(3.0, 2.0, 1.0, 0.0));
    let mut ok = _mm_castsi128_ps(_mm_set1_epi32(-1));
    for i in (0..w.len()).step_by(4) {
        // SAFETY: i + 4 <= the length of `w`, `depth` and `bary` (3 floats a pixel), asserted.
        unsafe {
            let (aos, wv, good) = kernel.at::<TEST_WEIGHTS>(col, _mm_loadu_ps(depth.as_ptr().add(i)));
            _mm_storeu_ps(w.as_mut_ptr().add(i), wv);
            let dst = bary.as_mut_ptr().add(i).cast::<f32>();
            for (j, v) in aos.iter().enumerate() {
                _mm_storeu_ps(dst.add(4 * j), *v);
            }
            ok = _mm_and_ps(ok, good);
        }
        col = _mm256_add_pd(col, four);
    }
    _mm_movemask_ps(ok) == 0xF
}

/// The weights and `w` of four pixels of a row of one triangle in AVX2 registers: what
/// [`resolve_run`] computes per pixel (paper eqs. 12 and 16), the same operations in the same
/// order without FMA, so the same bits.
#[derive(Clone, Copy)]
pub(super) struct Weights4 {
    a: [__m256d; 3],
    row_parts: [__m256d; 3],
}

impl Weights4 {
    #[target_feature(enable = "avx2")]
    pub(super) fn new(planes: &[Plane; 3], row_parts: [f64; 3]) -> Self {
        Weights4 { a: planes.map(|p| _mm256_set1_pd(p.a)), row_parts: row_parts.map(|r| _mm256_set1_pd(r)) }
    }

    /// At columns `col` (four lanes), whose depths are `z`: the weights interleaved as
    /// `[[f32; 3]; 4]` (`x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3`), `w`, and the lanes that are
    /// not [`unresolvable`] (all ones); with `TEST_WEIGHTS` false, where [`run_resolvable`] has
    /// ruled out the weights and `w`, only the depths are tested.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn at<const TEST_WEIGHTS: bool>(&self, col: __m256d, z: __m128) -> ([__m128; 3], __m128, __m128) {
        // Plane::at: a * col + row_part.
        let q = [0, 1, 2].map(|j| _mm256_add_pd(_mm256_mul_pd(self.a[j], col), self.row_parts[j]));
        let inv = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_add_pd(_mm256_add_pd(q[0], q[1]), q[2]));
        let [x, y, zw] = q.map(|q| _mm256_cvtpd_ps(_mm256_mul_pd(q, inv)));
        let w = _mm256_cvtpd_ps(inv);
        let (t0, t1) = (_mm_unpacklo_ps(x, y), _mm_unpackhi_ps(x, y)); // x0 y0 x1 y1, x2 y2 x3 y3
        let u = _mm_shuffle_ps::<0xE4>(zw, t0); // z0 z1 x1 y1
        let v = _mm_shuffle_ps::<0xEE>(zw, t1); // z2 z3 x3 y3
        let bary = [_mm_shuffle_ps::<0x84>(t0, u), _mm_shuffle_ps::<0x47>(u, t1), _mm_shuffle_ps::<0x78>(v, v)];
        // unresolvable(), lane by lane: ordered compares are false for NaN, as Rust's are.
        let (lo, hi, inf) = (_mm_set1_ps(-1.0), _mm_set1_ps(2.0), _mm_set1_ps(f32::INFINITY));
        let mut good = _mm_cmp_ps::<_CMP_LT_OQ>(z, inf);
        if !TEST_WEIGHTS {
            return (bary, w, good);
        }
        good = _mm_and_ps(good, _mm_cmp_ps::<_CMP_GT_OQ>(w, _mm_setzero_ps()));
        good = _mm_and_ps(good, _mm_cmp_ps::<_CMP_LT_OQ>(w, inf));
        for v in [x, y, zw] {
            good = _mm_and_ps(good, _mm_and_ps(_mm_cmp_ps::<_CMP_GE_OQ>(v, lo), _mm_cmp_ps::<_CMP_LE_OQ>(v, hi)));
        }
        (bary, w, good)
    }
}
