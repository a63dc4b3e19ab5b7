//! Writing images: to a temporary file beside the target, then renamed, so a failed run never
//! leaves a half-written file.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::{Context, Result};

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

/// Writes `image` as a PNG at `path`, atomically.
pub fn write_png(path: &Path, image: &Rgb8) -> Result<()> {
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("out"),
        std::process::id()
    ));
    let write = || -> Result<()> {
        let file = File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut encoder = png::Encoder::new(BufWriter::new(file), image.width as u32, image.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(image.data.as_flattened())?;
        writer.finish()?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    };
    write().inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
