//! OpenEXR via the `exr` crate: every channel as 32-bit float in one layer.
//!
//! Channel names: an array named `image` (or a lone array) gives `R G B [A]` (`Y [A]` for one
//! or two channels); another array gives `name` for one channel, else `name.X`, `name.Y`,
//! `name.Z`, `name.W` (EXR readers group channels by the prefix before the dot).

use std::path::Path;

use exr::prelude::*;

use crate::array::Array as PerspArray;
use crate::error::{IoError, Result};

pub(super) fn write(path: &Path, tmp: &Path, arrays: &[PerspArray], lone: bool) -> Result<()> {
    let mut size = None;
    let mut channels = SmallVec::<[AnyChannel<FlatSamples>; 4]>::new();
    for array in arrays {
        let (h, w, c) = super::image_shape(path, array, 1..=4)?;
        if *size.get_or_insert((h, w)) != (h, w) {
            return Err(IoError::unsupported(
                path,
                format!("array {:?} is {h} x {w}, unlike the arrays before it; one EXR layer has one size", array.name()),
            ));
        }
        let values = array.data().to_f32();
        for k in 0..c {
            let name = channel_name(array.name(), lone, c, k);
            let samples: Vec<f32> = values.iter().skip(k).step_by(c).copied().collect();
            channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(samples)));
        }
    }
    let Some((h, w)) = size else {
        return Err(IoError::argument("arrays", "nothing to write"));
    };
    let layer = Layer::new((w, h), LayerAttributes::named("persp"), Encoding::FAST_LOSSLESS, AnyChannels::sort(channels));
    Image::from_layer(layer).write().to_file(tmp).map_err(|e| IoError::io(path, std::io::Error::other(e)))
}

fn channel_name(array: &str, lone: bool, channels: usize, k: usize) -> String {
    if lone || array == "image" {
        let names: &[&str] = match channels {
            1 => &["Y"],
            2 => &["Y", "A"],
            3 => &["R", "G", "B"],
            _ => &["R", "G", "B", "A"],
        };
        names[k].to_string()
    } else if channels == 1 {
        array.to_string()
    } else {
        format!("{array}.{}", ["X", "Y", "Z", "W"][k])
    }
}
