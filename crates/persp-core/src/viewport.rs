//! Stage 3, **viewport**: NDC to pixel coordinates (conventions in `docs/conventions.md`).
//!
//! Pixel (row r, column c) has its center at NDC `x = 2(c + 0.5)/W - 1`, `y = 1 - 2(r + 0.5)/H`:
//! row 0 is the top of the image. In continuous pixel coordinates (x right, y down) that center is
//! `(c + 0.5, r + 0.5)`.

use crate::input::Resolution;

/// The map from clip space to continuous pixel coordinates for one resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewport {
    pub width: f64,
    pub height: f64,
}

impl Viewport {
    pub fn new(res: Resolution) -> Self {
        Viewport { width: res.width() as f64, height: res.height() as f64 }
    }

    /// Continuous pixel coordinates (x right, y down) of a clip-space point with `w > 0`.
    pub fn to_pixel(&self, x: f64, y: f64, w: f64) -> [f64; 2] {
        let inv_w = 1.0 / w;
        [(x * inv_w + 1.0) * 0.5 * self.width, (1.0 - y * inv_w) * 0.5 * self.height]
    }

    /// The affine map from pixel indices `(c, r, 1)` to NDC `(x, y, 1)` at pixel centers, as a
    /// row-major 3x3 matrix. The weight planes fold it in so that they are evaluated directly
    /// at integer pixel indices.
    pub fn pixel_index_to_ndc(&self) -> [[f64; 3]; 3] {
        [[2.0 / self.width, 0.0, 1.0 / self.width - 1.0], [0.0, -2.0 / self.height, 1.0 - 1.0 / self.height], [0.0, 0.0, 1.0]]
    }
}
