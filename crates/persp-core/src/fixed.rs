//! Fixed-point pixel coordinates for coverage (never for weights).
//!
//! Vertices are snapped to 1/256 pixel, as Direct3D 11 does. Bit budget, for the limits in
//! `limits` and the guard band below:
//! - a snapped coordinate is at most `GUARD_BAND_PIXELS * 2^SUBPIXEL_BITS = 2^17 * 2^8 = 2^25`
//!   in magnitude (26 bits with the sign);
//! - an edge's coefficients `a = dy`, `b = -dx` are differences of two such: `|a|, |b| <= 2^26`;
//! - its constant `c = -(a x0 + b y0)` is at most `2 * 2^26 * 2^25 = 2^52`;
//! - an evaluation at a pixel center inside the image (`|X|, |Y| <= MAX_SIDE * 2^8 = 2^22`) is
//!   at most `2 * 2^26 * 2^22 + 2^52 < 2^54`, and a whole-pixel step `256 a` at most `2^34`.
//!
//! Everything fits in `i64` with 9 bits to spare, so edge functions are exact: a pixel center on
//! an edge shared by two triangles gets `E = 0` in both, and the top-left bias decides it.

/// Bits of sub-pixel precision: coordinates are in units of 1/256 pixel.
pub const SUBPIXEL_BITS: u32 = 8;

/// One pixel, in sub-pixel units.
pub const ONE_PIXEL: i64 = 1 << SUBPIXEL_BITS;

/// Half a pixel, in sub-pixel units: pixel centers sit at `index * ONE_PIXEL + HALF_PIXEL`.
pub const HALF_PIXEL: i64 = ONE_PIXEL / 2;

/// Vertices are kept within `[-GUARD_BAND_PIXELS, GUARD_BAND_PIXELS]` pixels by `clip` (2^17
/// pixels: 8x the largest image side), so that the bit budget above holds.
pub const GUARD_BAND_PIXELS: f64 = (1u32 << 17) as f64;

/// Snaps a continuous pixel coordinate to the sub-pixel grid (round half away from zero).
/// Written as add-and-truncate because `f64::round` is a library call on baseline x86_64.
#[inline]
pub fn snap(pixel: f64) -> i64 {
    let v = pixel * ONE_PIXEL as f64;
    (v + 0.5f64.copysign(v)) as i64
}

/// The sub-pixel coordinate of the center of pixel `index` (a column or a row).
pub fn pixel_center(index: i64) -> i64 {
    index * ONE_PIXEL + HALF_PIXEL
}

/// The first pixel index whose center is `>= sub` (sub-pixel units).
pub fn first_center_at_or_after(sub: i64) -> i64 {
    (sub - HALF_PIXEL + ONE_PIXEL - 1).div_euclid(ONE_PIXEL)
}

/// The last pixel index whose center is `<= sub` (sub-pixel units).
pub fn last_center_at_or_before(sub: i64) -> i64 {
    (sub - HALF_PIXEL).div_euclid(ONE_PIXEL)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centers_bracket_subpixel_positions() {
        // Pixel 3's center is at 3.5 px = 896 sub-pixel units.
        assert_eq!(pixel_center(3), 896);
        assert_eq!(first_center_at_or_after(896), 3);
        assert_eq!(first_center_at_or_after(897), 4);
        assert_eq!(last_center_at_or_before(896), 3);
        assert_eq!(last_center_at_or_before(895), 2);
        assert_eq!(last_center_at_or_before(-1), -1);
        assert_eq!(snap(3.5), 896);
        // Half-way cases round away from zero, on both sides.
        assert_eq!(snap(1.0 / 512.0), 1);
        assert_eq!(snap(-1.0 / 512.0), -1);
        assert_eq!(snap(0.9 / 512.0), 0);
        assert_eq!(snap(-3.0 / 512.0), -2);
    }
}
