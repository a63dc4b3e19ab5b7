//! Figures drawn by the CLI itself (the demo's panels and labels), written through `persp_io`.

use std::path::Path;

use anyhow::{Context, Result};
use persp_io::{Array, ArrayData};

/// An 8-bit RGB image, row-major, row 0 on top.
pub struct Rgb8 {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[u8; 3]>,
}

impl Rgb8 {
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> Self {
        Rgb8 { width, height, data: vec![fill; width * height] }
    }

    pub fn put(&mut self, x: usize, y: usize, rgb: [u8; 3]) {
        if x < self.width && y < self.height {
            self.data[y * self.width + x] = rgb;
        }
    }

    /// Copies `src` with its top-left corner at (x, y).
    pub fn blit(&mut self, src: &Rgb8, x: usize, y: usize) {
        for row in 0..src.height {
            for col in 0..src.width {
                self.put(x + col, y + row, src.data[row * src.width + col]);
            }
        }
    }
}

/// Writes `image` as an 8-bit RGB PNG at `path` (through `persp_io`, which writes to a
/// temporary file and renames it).
pub fn write_png(path: &Path, image: &Rgb8) -> Result<()> {
    let data = ArrayData::U8(image.data.as_flattened().to_vec());
    let array = Array::new("image", vec![image.height, image.width, 3], data)?;
    persp_io::save_array(path, &array).with_context(|| format!("cannot write {}", path.display()))
}
