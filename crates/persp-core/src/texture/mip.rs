//! The mip chain: each level the previous one filtered to half size, in linear light.
//!
//! Sizes follow OpenGL: level `l` is `max(1, floor(W / 2^l)) x max(1, floor(H / 2^l))`, down to
//! `1 x 1`, for any `W x H` (not only powers of two).
//!
//! The filter is an exact **area average** (a box the size of the new texel): new texel `j` of a
//! side going from `n` to `m` texels covers source interval `[j n/m, (j+1) n/m)` and averages
//! the source texels weighted by how much of each it overlaps. For even sizes that is the usual
//! 2 x 2 box; for odd ones the footprint is slightly over 2 texels and the weights are fractional,
//! so no source texel is skipped or counted twice and the mean of the image is kept, which the
//! naive "every other texel" or "2 x 2 from the top-left" schemes of odd sizes do not. The filter
//! is separable: columns first, then rows.

use rayon::prelude::*;

use super::Level;
use crate::alloc;
use crate::error::Result;

/// The `(width, height)` of every level of a chain on a `width x height` base.
pub fn chain_sizes(width: usize, height: usize) -> Vec<(usize, usize)> {
    let mut sizes = vec![(width, height)];
    while let Some(&(w, h)) = sizes.last().filter(|&&(w, h)| w > 1 || h > 1) {
        sizes.push(((w / 2).max(1), (h / 2).max(1)));
    }
    sizes
}

/// The full chain on `base`, or `OutOfMemory` if a level cannot be allocated.
pub fn build_chain(base: Level, channels: usize) -> Result<Vec<Level>> {
    let mut levels = vec![base];
    for &(w, h) in &chain_sizes(levels[0].width, levels[0].height)[1..] {
        let next = downsample(levels.last().expect("the base level"), channels, w, h)?;
        levels.push(next);
    }
    Ok(levels)
}

/// For each of `m` new texels along a side of `n`, the source texels it covers and their weights
/// (summing to 1). Also read by the gradient's transpose of this filter (`grad::texture`).
pub(crate) fn footprints(n: usize, m: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = n as f64 / m as f64;
    (0..m)
        .map(|j| {
            let (lo, hi) = (j as f64 * scale, (j + 1) as f64 * scale);
            (lo.floor() as usize..(hi.ceil() as usize).min(n))
                .map(|i| (i, ((hi.min(i as f64 + 1.0) - lo.max(i as f64)) / scale) as f32))
                .filter(|&(_, w)| w > 0.0)
                .collect()
        })
        .collect()
}

/// `src` area-averaged to `width x height` (module doc).
fn downsample(src: &Level, channels: usize, width: usize, height: usize) -> Result<Level> {
    let c = channels;
    let cols = footprints(src.width, width);
    let rows = footprints(src.height, height);
    // Columns: every source row to `width` texels.
    let mut narrow: Vec<f32> = alloc::zeroed("mip chain", src.height * width * c)?;
    narrow.par_chunks_mut(width * c).zip(src.data.par_chunks(src.width * c)).for_each(|(out, row)| {
        for (texel, taps) in out.chunks_exact_mut(c).zip(&cols) {
            for &(i, w) in taps {
                for (o, v) in texel.iter_mut().zip(&row[i * c..(i + 1) * c]) {
                    *o += w * v;
                }
            }
        }
    });
    // Rows: `height` output rows from the narrowed source rows.
    let mut data: Vec<f32> = alloc::zeroed("mip chain", height * width * c)?;
    data.par_chunks_mut(width * c).zip(&rows).for_each(|(out, taps)| {
        for &(j, w) in taps {
            for (o, v) in out.iter_mut().zip(&narrow[j * width * c..(j + 1) * width * c]) {
                *o += w * v;
            }
        }
    });
    Ok(Level { width, height, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_sizes_follow_the_opengl_rule() {
        assert_eq!(chain_sizes(5, 3), vec![(5, 3), (2, 1), (1, 1)]);
        assert_eq!(chain_sizes(1, 1), vec![(1, 1)]);
        assert_eq!(chain_sizes(8, 1).len(), 4);
    }

    #[test]
    fn odd_footprints_cover_each_source_texel_exactly_once() {
        let f = footprints(5, 2);
        let mut per_source = [0.0f64; 5];
        for taps in &f {
            let sum: f32 = taps.iter().map(|t| t.1).sum();
            assert!((sum - 1.0).abs() < 1e-6);
            for &(i, w) in taps {
                per_source[i] += w as f64 * 2.5; // back to source-texel area
            }
        }
        assert!(per_source.iter().all(|&a| (a - 1.0).abs() < 1e-6), "{per_source:?}");
    }
}
