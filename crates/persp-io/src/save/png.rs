//! PNG via the `png` crate: 8-bit for color, 16-bit for one- or two-channel float data (depth).

use std::io::BufWriter;
use std::path::Path;

use crate::array::{Array, ArrayData};
use crate::error::{IoError, Result};

pub(super) fn write(path: &Path, tmp: &Path, array: &Array) -> Result<()> {
    let (h, w, c) = super::image_shape(path, array, 1..=4)?;
    let color = [png::ColorType::Grayscale, png::ColorType::GrayscaleAlpha, png::ColorType::Rgb, png::ColorType::Rgba][c - 1];
    let (depth, bytes): (png::BitDepth, Vec<u8>) = match array.data() {
        ArrayData::U8(v) => (png::BitDepth::Eight, v.clone()),
        ArrayData::U16(v) => (png::BitDepth::Sixteen, v.iter().flat_map(|x| x.to_be_bytes()).collect()),
        ArrayData::F32(v) if c <= 2 => {
            (png::BitDepth::Sixteen, v.iter().flat_map(|&x| ((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_be_bytes()).collect())
        }
        ArrayData::F32(v) => (png::BitDepth::Eight, v.iter().map(|&x| (x.clamp(0.0, 1.0) * 255.0).round() as u8).collect()),
        ArrayData::I32(_) => {
            return Err(IoError::unsupported(
                path,
                format!("PNG cannot hold int32 array {:?}; save it as .npy, .npz or .exr", array.name()),
            ));
        }
    };
    if let ArrayData::F32(v) = array.data()
        && let Some(i) = v.iter().position(|x| x.is_nan())
    {
        return Err(IoError::argument("array", format!("{}: value {i} is NaN; PNG needs values in 0..=1", array.name())));
    }
    let file = std::fs::File::create(tmp).map_err(|e| IoError::io(path, e))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), w as u32, h as u32);
    enc.set_color(color);
    enc.set_depth(depth);
    let io = |e: png::EncodingError| IoError::io(path, std::io::Error::other(e));
    let mut writer = enc.write_header().map_err(io)?;
    writer.write_image_data(&bytes).map_err(io)?;
    writer.finish().map_err(io)
}
