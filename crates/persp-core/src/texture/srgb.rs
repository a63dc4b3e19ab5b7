//! The sRGB encoding of linear light, exact and fast: the `f32` that `1.055 x^(1/2.4) - 0.055`
//! computed with `f64::powf` rounds to, from a table and a short polynomial, falling back to
//! `powf` only where the approximation is too close to a rounding boundary of `f32` to be sure.
//!
//! Rule: `x` in `(0.0031308, 1]` lies in one of 128 segments per binade, each with its centre
//! `c`, `1 / c` and `c^(1/2.4)` tabulated; `x^(1/2.4) = c^(1/2.4) (1 + d)^(1/2.4)` with
//! `d = (x - c) / c`, `|d| < 2^-8`, where the binomial series to `d^4` leaves an error below
//! `3e-14`. Every value within [`GUARD`] of the approximation rounding to the same `f32` means
//! the `powf` formula's value (within a few `f64` ulps of the true one) does too; otherwise
//! (about one input in a few thousand) the formula itself is evaluated.

use std::sync::LazyLock;

/// Segments per binade (the top mantissa bits that index the table).
const SEGMENT_BITS: u32 = 7;
/// Binades of `(0.0031308, 1]`: exponents -9 to 0 (the last only for 1 itself).
const LOWEST_EXPONENT: i32 = -9;
const BINADES: usize = 10;
/// Half-width of the interval around the approximation that must round to one `f32`: far above
/// the approximation's error and that of `powf`, far below an `f32` ulp of the results (>= 2^-28).
const GUARD: f64 = 1.0 / (1u64 << 40) as f64;

const EXPONENT: f64 = 1.0 / 2.4;

/// The segments' centres `c`, their reciprocals and `c^(1/2.4)`, as three columns (the vector
/// path gathers from each).
struct Segments {
    centre: Vec<f64>,
    inverse: Vec<f64>,
    power: Vec<f64>,
}

static SEGMENTS: LazyLock<Segments> = LazyLock::new(|| {
    let per_binade = 1usize << SEGMENT_BITS;
    let centre: Vec<f64> = (0..BINADES * per_binade)
        .map(|i| {
            let (binade, j) = (i / per_binade, i % per_binade);
            let scale = 2f64.powi(LOWEST_EXPONENT + binade as i32);
            (1.0 + (j as f64 + 0.5) / per_binade as f64) * scale
        })
        .collect();
    let inverse = centre.iter().map(|c| 1.0 / c).collect();
    let power = centre.iter().map(|c| c.powf(EXPONENT)).collect();
    Segments { centre, inverse, power }
});

/// The binomial series' coefficients of `(1 + d)^(1/2.4)` to `d^4`.
const C1: f64 = EXPONENT;
const C2: f64 = EXPONENT * (EXPONENT - 1.0) / 2.0;
const C3: f64 = EXPONENT * (EXPONENT - 1.0) * (EXPONENT - 2.0) / 6.0;
const C4: f64 = EXPONENT * (EXPONENT - 1.0) * (EXPONENT - 2.0) * (EXPONENT - 3.0) / 24.0;

/// The encoding by the formula (the reference the fast path must reproduce; rarely taken, so
/// kept out of line).
#[cold]
#[inline(never)]
fn by_formula(x: f64) -> f32 {
    (1.055 * x.powf(EXPONENT) - 0.055) as f32
}

/// The segment of `x` in `(0.0031308, 1]`: its exponent and top mantissa bits.
#[inline(always)]
fn segment_index(x: f64) -> usize {
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let j = ((bits >> (52 - SEGMENT_BITS)) & ((1 << SEGMENT_BITS) - 1)) as usize;
    (exponent - LOWEST_EXPONENT) as usize * (1 << SEGMENT_BITS) + j
}

/// The encoding of `x` in `(0.0031308, 1]` (or NaN) rounded to `f32`, as [`by_formula`] gives it.
#[inline]
pub(super) fn encode_upper(x: f64) -> f32 {
    let s = &*SEGMENTS;
    let index = segment_index(x);
    // NaN (exponent 1024) and anything out of the range go to the formula.
    if index >= s.centre.len() {
        return by_formula(x);
    }
    let d = (x - s.centre[index]) * s.inverse[index];
    let series = 1.0 + d * (C1 + d * (C2 + d * (C3 + d * C4)));
    let r = 1.055 * (s.power[index] * series) - 0.055;
    let (lo, hi) = ((r - GUARD) as f32, (r + GUARD) as f32);
    if lo == hi { lo } else { by_formula(x) }
}

/// [`super::linear_to_srgb`] of every value of `values`, in place, the same bits: four at a time
/// in AVX2 where the CPU has it (the same operations in the same order, no FMA), the inputs near
/// an `f32` rounding boundary and NaN one by one.
pub fn linear_to_srgb_in_place(values: &mut [f32]) {
    #[cfg(all(target_arch = "x86_64", feature = "simd"))]
    if let Some(avx2) = crate::simd::Avx2::detect() {
        // SAFETY: `avx2` proves that the CPU has AVX2.
        return unsafe { encode_avx2(avx2, values) };
    }
    values.iter_mut().for_each(|v| *v = super::linear_to_srgb(*v));
}

/// [`linear_to_srgb_in_place`]'s AVX2 instance: lanes clamped as `f64::clamp` does (`-0.0` kept),
/// the linear segment and the series both evaluated, the lane's one selected.
#[cfg(all(target_arch = "x86_64", feature = "simd"))]
#[target_feature(enable = "avx2")]
fn encode_avx2(_: crate::simd::Avx2, values: &mut [f32]) {
    use std::arch::x86_64::*;
    let s = &*SEGMENTS;
    let mut quads = values.chunks_exact_mut(4);
    for quad in &mut quads {
        // SAFETY: `quad` holds four f32; every gather index is below the tables' length (the
        // lanes outside the power segment read the segment of 1.0).
        unsafe {
            let v = _mm_loadu_ps(quad.as_ptr());
            let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
            // max(0, x) returns x for a pair of zeros and for NaN, as clamp keeps -0.0 and NaN.
            let x = _mm256_min_pd(one, _mm256_max_pd(zero, _mm256_cvtps_pd(v)));
            let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(x, x);
            let upper = _mm256_cmp_pd::<_CMP_GT_OQ>(x, _mm256_set1_pd(0.0031308));
            let xi = _mm256_blendv_pd(one, x, upper);
            let bits = _mm256_castpd_si256(xi);
            let exponent = _mm256_sub_epi64(
                _mm256_and_si256(_mm256_srli_epi64::<52>(bits), _mm256_set1_epi64x(0x7ff)),
                _mm256_set1_epi64x(1023 + LOWEST_EXPONENT as i64),
            );
            let j = _mm256_and_si256(_mm256_srli_epi64::<{ 52 - SEGMENT_BITS as i32 }>(bits), _mm256_set1_epi64x((1 << SEGMENT_BITS) - 1));
            let index = _mm256_add_epi64(_mm256_slli_epi64::<{ SEGMENT_BITS as i32 }>(exponent), j);
            let centre = _mm256_i64gather_pd::<8>(s.centre.as_ptr(), index);
            let inverse = _mm256_i64gather_pd::<8>(s.inverse.as_ptr(), index);
            let power = _mm256_i64gather_pd::<8>(s.power.as_ptr(), index);
            let set = |c: f64| _mm256_set1_pd(c);
            let (add, mul) = (|a, b| _mm256_add_pd(a, b), |a, b| _mm256_mul_pd(a, b));
            let d = mul(_mm256_sub_pd(xi, centre), inverse);
            let series = add(one, mul(d, add(set(C1), mul(d, add(set(C2), mul(d, add(set(C3), mul(d, set(C4)))))))));
            let r = _mm256_sub_pd(mul(set(1.055), mul(power, series)), set(0.055));
            let lo = _mm256_cvtpd_ps(_mm256_sub_pd(r, set(GUARD)));
            let hi = _mm256_cvtpd_ps(add(r, set(GUARD)));
            let linear = mul(set(12.92), x);
            let out = _mm256_cvtpd_ps(_mm256_blendv_pd(linear, _mm256_sub_pd(r, set(GUARD)), upper));
            let sure = _mm_movemask_ps(_mm_cmp_ps::<_CMP_EQ_OQ>(lo, hi));
            let redo = _mm256_movemask_pd(nan) | (_mm256_movemask_pd(upper) & !sure);
            _mm_storeu_ps(quad.as_mut_ptr(), out);
            if redo != 0 {
                let mut original = [0.0f32; 4];
                _mm_storeu_ps(original.as_mut_ptr(), v);
                for k in (0..4).filter(|k| redo >> k & 1 == 1) {
                    quad[k] = super::linear_to_srgb(original[k]);
                }
            }
        }
    }
    quads.into_remainder().iter_mut().for_each(|v| *v = super::linear_to_srgb(*v));
}

#[cfg(test)]
mod tests {
    use super::super::linear_to_srgb;

    /// IEC 61966-2-1's encoding, evaluated in `f64` with `powf` and rounded once to `f32`.
    fn reference(v: f32) -> f32 {
        let x = (v as f64).clamp(0.0, 1.0);
        let e = if x <= 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
        e as f32
    }

    /// Every `f32` from the linear segment's end to 1 (the inputs the table path takes), bit for
    /// bit.
    #[test]
    fn every_input_of_the_power_segment_matches_the_formula() {
        let (first, last) = ((0.0031308f32).to_bits() - 2, 1f32.to_bits());
        let mut wrong = Vec::new();
        for bits in first..=last {
            let v = f32::from_bits(bits);
            if linear_to_srgb(v).to_bits() != reference(v).to_bits() {
                wrong.push(v);
            }
        }
        assert!(wrong.is_empty(), "{} inputs differ, first {:?}", wrong.len(), &wrong[..wrong.len().min(5)]);
    }

    /// The in-place batch (four lanes at a time in AVX2) against the one-value path, bit for bit:
    /// every `f32` from just below the linear segment's end to just above 1, the specials, a
    /// sample of the whole line, and slices whose last quad is partial.
    #[test]
    fn the_batch_matches_the_one_value_path() {
        let check = |inputs: &[f32]| {
            let mut batch = inputs.to_vec();
            super::linear_to_srgb_in_place(&mut batch);
            let wrong = batch.iter().zip(inputs).filter(|(b, v)| b.to_bits() != linear_to_srgb(**v).to_bits()).count();
            assert_eq!(wrong, 0, "{wrong} of {} values differ, from {:e}", inputs.len(), inputs[0]);
        };
        let (first, last) = ((0.0031308f32).to_bits() - 4096, 1f32.to_bits() + 4096);
        let block: Vec<u32> = (first..=last).collect();
        for bits in block.chunks(1 << 16) {
            check(&bits.iter().map(|&b| f32::from_bits(b)).collect::<Vec<_>>());
        }
        let specials = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, 1.0, 1.5, -1e-30, f32::MIN_POSITIVE, 0.5];
        let mut sample: Vec<f32> = specials.to_vec();
        sample.extend((0..u32::MAX).step_by(99991).map(f32::from_bits));
        for len in 0..specials.len() {
            check(&sample[..len.max(1)]);
        }
        check(&sample);
    }

    /// Full coverage and no coverage encode to themselves, so an RGBA pixel may be encoded whole.
    #[test]
    fn zero_and_one_encode_to_themselves() {
        assert_eq!(linear_to_srgb(1.0).to_bits(), 1f32.to_bits());
        assert_eq!(linear_to_srgb(0.0).to_bits(), 0f32.to_bits());
    }

    /// The rest of the `f32` line (linear segment, clamped, NaN, infinities), sampled.
    #[test]
    fn inputs_outside_the_power_segment_match_the_formula() {
        let specials = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, 1.0, 1.5, -1e-30, f32::MIN_POSITIVE];
        for v in specials.into_iter().chain((0..u32::MAX).step_by(9973).map(f32::from_bits)) {
            assert_eq!(linear_to_srgb(v).to_bits(), reference(v).to_bits(), "{v:e}");
        }
    }
}
