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

/// One segment: its centre, the centre's reciprocal and `c^(1/2.4)`.
#[derive(Clone, Copy)]
struct Segment {
    centre: f64,
    inverse: f64,
    power: f64,
}

static SEGMENTS: LazyLock<Vec<Segment>> = LazyLock::new(|| {
    let per_binade = 1usize << SEGMENT_BITS;
    (0..BINADES * per_binade)
        .map(|i| {
            let (binade, j) = (i / per_binade, i % per_binade);
            let scale = 2f64.powi(LOWEST_EXPONENT + binade as i32);
            let centre = (1.0 + (j as f64 + 0.5) / per_binade as f64) * scale;
            Segment { centre, inverse: 1.0 / centre, power: centre.powf(EXPONENT) }
        })
        .collect()
});

/// The encoding by the formula (the reference the fast path must reproduce; rarely taken, so
/// kept out of line).
#[cold]
#[inline(never)]
fn by_formula(x: f64) -> f32 {
    (1.055 * x.powf(EXPONENT) - 0.055) as f32
}

/// The encoding of `x` in `(0.0031308, 1]` (or NaN) rounded to `f32`, as [`by_formula`] gives it.
#[inline]
pub(super) fn encode_upper(x: f64) -> f32 {
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let j = ((bits >> (52 - SEGMENT_BITS)) & ((1 << SEGMENT_BITS) - 1)) as usize;
    let index = (exponent - LOWEST_EXPONENT) as usize * (1 << SEGMENT_BITS) + j;
    // NaN (exponent 1024) and anything out of the range go to the formula.
    let Some(s) = SEGMENTS.get(index) else { return by_formula(x) };
    let d = (x - s.centre) * s.inverse;
    let a = EXPONENT;
    let (c1, c2, c3, c4) = (a, a * (a - 1.0) / 2.0, a * (a - 1.0) * (a - 2.0) / 6.0, a * (a - 1.0) * (a - 2.0) * (a - 3.0) / 24.0);
    let series = 1.0 + d * (c1 + d * (c2 + d * (c3 + d * c4)));
    let r = 1.055 * (s.power * series) - 0.055;
    let (lo, hi) = ((r - GUARD) as f32, (r + GUARD) as f32);
    if lo == hi { lo } else { by_formula(x) }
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

    /// The rest of the `f32` line (linear segment, clamped, NaN, infinities), sampled.
    #[test]
    fn inputs_outside_the_power_segment_match_the_formula() {
        let specials = [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, 1.0, 1.5, -1e-30, f32::MIN_POSITIVE];
        for v in specials.into_iter().chain((0..u32::MAX).step_by(9973).map(f32::from_bits)) {
            assert_eq!(linear_to_srgb(v).to_bits(), reference(v).to_bits(), "{v:e}");
        }
    }
}
