//! Text labels on figures, drawn with the public-domain 8x8 bitmap font of the `font8x8` crate.

use font8x8::UnicodeFonts;

use crate::output::Rgb8;

/// Draws `text` with its top-left corner at (x, y), each font pixel `scale` x `scale` pixels.
pub fn draw_text(image: &mut Rgb8, text: &str, x: usize, y: usize, scale: usize, rgb: [u8; 3]) {
    for (i, ch) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS.get(ch).unwrap_or([0; 8]);
        for (gy, bits) in glyph.iter().enumerate() {
            for gx in 0..8 {
                if bits >> gx & 1 == 1 {
                    for sy in 0..scale {
                        for sx in 0..scale {
                            image.put(x + (i * 8 + gx) * scale + sx, y + gy * scale + sy, rgb);
                        }
                    }
                }
            }
        }
    }
}

/// The width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: usize) -> usize {
    text.chars().count() * 8 * scale
}
