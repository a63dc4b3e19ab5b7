//! A depth legend drawn into the image's bottom-left corner: the color bar from near to far
//! with the two values printed above its ends, in an 8 x 8 pixel font scaled with the image.

use font8x8::UnicodeFonts;

/// The 8 x 8 glyph of `c` from the public-domain `font8x8` (row bits, bit 0 leftmost).
fn glyph(c: char) -> Option<[u8; 8]> {
    font8x8::BASIC_FONTS.get(c)
}

/// A number in at most about 8 characters: fixed with 3 decimals in a readable range, else
/// scientific.
pub fn label(v: f32) -> String {
    if v == 0.0 || (1e-2..1e4).contains(&v.abs()) { format!("{v:.3}") } else { format!("{v:.2e}") }
}

/// An RGBA f32 image being drawn on.
pub struct Canvas<'a> {
    pub rgba: &'a mut [f32],
    pub width: usize,
    pub height: usize,
}

impl Canvas<'_> {
    fn fill(&mut self, x0: usize, y0: usize, w: usize, h: usize, color: [f32; 3]) {
        for y in y0..(y0 + h).min(self.height) {
            for x in x0..(x0 + w).min(self.width) {
                let p = (y * self.width + x) * 4;
                self.rgba[p..p + 4].copy_from_slice(&[color[0], color[1], color[2], 1.0]);
            }
        }
    }

    fn text(&mut self, x0: usize, y0: usize, s: usize, text: &str) {
        for (i, rows) in text.chars().filter_map(glyph).enumerate() {
            for (r, bits) in rows.iter().enumerate() {
                for c in 0..8 {
                    if bits >> c & 1 == 1 {
                        self.fill(x0 + i * 8 * s + c * s, y0 + r * s, s, s, [1.0; 3]);
                    }
                }
            }
        }
    }

    /// Draws the legend for `near..far` colored by `map`; skipped when the image is too small
    /// to hold it (returns whether it was drawn).
    pub fn depth_legend(&mut self, near: f32, far: f32, map: impl Fn(f32) -> [f32; 3]) -> bool {
        let s = (self.height / 240).max(1);
        let (near_label, far_label) = (label(near), label(far));
        let text_w = |t: &str| t.chars().filter(|&c| glyph(c).is_some()).count() * 8 * s;
        let bar_w = (text_w(&near_label) + text_w(&far_label) + 4 * s).max(self.width / 3);
        let (m, bar_h) = (2 * s, 3 * s);
        let (box_w, box_h) = (bar_w + 2 * m, 2 * m + 8 * s + 2 * s + bar_h);
        if box_w > self.width || 3 * box_h > self.height {
            return false;
        }
        let (x0, y0) = (0, self.height - box_h);
        self.fill(x0, y0, box_w, box_h, [0.0; 3]);
        self.text(x0 + m, y0 + m, s, &near_label);
        self.text(x0 + m + bar_w - text_w(&far_label), y0 + m, s, &far_label);
        let bar_y = y0 + m + 10 * s;
        for i in 0..bar_w {
            // Left end is near (t = 1 in the shading map), right end far (t = 0).
            let color = map(1.0 - i as f32 / (bar_w - 1).max(1) as f32);
            self.fill(x0 + m + i, bar_y, 1, bar_h, color);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_stay_short_and_render_every_character() {
        for v in [0.0, 1.5, -12.25, 12345.0, 1e-5, -3e7] {
            let l = label(v);
            assert!(l.len() <= 9 && l.chars().all(|c| glyph(c).is_some()), "{l}");
        }
        assert_eq!(label(2.0), "2.000");
    }

    #[test]
    fn legend_draws_bar_from_near_to_far_color() {
        let (w, h) = (200, 120);
        let mut rgba = vec![0.5; w * h * 4];
        let mut canvas = Canvas { rgba: &mut rgba, width: w, height: h };
        assert!(canvas.depth_legend(1.0, 2.0, |t| [t, 0.0, 1.0 - t]));
        // s = 1, box_h = 2 + 8 + 2 + 3 + 2 = 17: the bar's first row is 120 - 17 + 2 + 10 = 115;
        // bar_w = max(2 labels * 5 chars * 8 + 4, 200 / 3) = 84; its left end is near (t = 1).
        let px = |x: usize, y: usize| &rgba[(y * w + x) * 4..][..3];
        assert_eq!(px(2, 115), &[1.0, 0.0, 0.0]);
        assert_eq!(px(2 + 84 - 1, 115), &[0.0, 0.0, 1.0]);
        assert_eq!(px(1, 115), &[0.0, 0.0, 0.0], "the box's margin");
        assert_eq!(px(150, 50), &[0.5, 0.5, 0.5], "the rest of the image is untouched");
        let mut tiny = vec![0.0; 10 * 10 * 4];
        assert!(!Canvas { rgba: &mut tiny, width: 10, height: 10 }.depth_legend(1.0, 2.0, |_| [0.0; 3]));
    }
}
