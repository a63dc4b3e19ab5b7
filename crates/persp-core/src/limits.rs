//! Documented size limits, checked once by `input` so that no later stage can overflow.
//!
//! The fixed-point bit budget in `fixed` is proven for these numbers; raising them means
//! re-checking it.

/// The largest image side, in pixels.
pub const MAX_SIDE: usize = 16_384;

/// The largest pixel count of one image (64 Mi pixels, e.g. 8192 x 8192): the G-buffer alone is
/// 24 bytes a pixel, so this caps it at 1.5 GiB.
pub const MAX_PIXELS: usize = 1 << 26;

/// The largest number of triangles (or segments, or points) in one call (2^28, 268 million): so
/// that a bin entry's batch number fits its bits (`bin_entry` asserts it at compile time).
pub const MAX_PRIMITIVES: usize = 1 << 28;

/// The largest number of vertices in one call (indices are validated into `u32`).
pub const MAX_VERTICES: usize = u32::MAX as usize;
