//! The forward pass: each pixel's colour plus the blends of the pairs that target it.

use rayon::prelude::*;

use super::band::{BAND_ROWS, BandHits};
use super::{Real, Scene, Silhouettes};
use crate::error::Result;
use crate::input::VertexIndex;
use crate::threads;

/// The antialiased image of `color` (`(H, W, channels)` values, row-major): every pixel's colour,
/// plus `alpha (c_B - c_A)` for each neighbour pair that targets it, in the order right, down,
/// left, up (summed in `f64`, rounded once).
///
/// ```
/// use persp_core::*;
/// use persp_core::antialias::{Silhouettes, antialias};
/// use persp_core::gl_layout::RowOrder;
/// let pos = [[-0.9f32, -0.9, 0.0, 1.0], [0.8, -0.9, 0.0, 1.0], [-0.9, 0.85, 0.0, 1.0]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(16, 16)?, &RasterOptions::default())?;
/// let color: Vec<f32> = frags.tri_id.iter().map(|&t| if t >= 0 { 1.0 } else { 0.0 }).collect();
/// let input = Silhouettes { frags: frags.view(), depth: &frags.depth, pos: &pos, tri: &tri, topology: None, image_rows: RowOrder::TopDown };
/// let out = antialias(input, &color, 1, None)?;
/// assert!(out.iter().any(|&v| v > 0.0 && v < 1.0)); // the hypotenuse is blended
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn antialias<C: Real, P: Real, I: VertexIndex>(
    input: Silhouettes<'_, P, I>,
    color: &[C],
    channels: usize,
    threads: Option<usize>,
) -> Result<Vec<C>> {
    // Zeroed memory is mapped lazily, and the blend writes every value once.
    let mut out = vec![C::from_f64(0.0); color.len()];
    antialias_into(input, color, channels, threads, &mut out)?;
    Ok(out)
}

/// [`antialias`] into `out` (as many values as `color`, every one written), so that repeated
/// frames reuse its memory.
pub fn antialias_into<C: Real, P: Real, I: VertexIndex>(
    input: Silhouettes<'_, P, I>,
    color: &[C],
    channels: usize,
    threads: Option<usize>,
    out: &mut [C],
) -> Result<()> {
    let pool = threads::pool(threads::thread_count(threads)?)?;
    pool.install(|| {
        let scene = Scene::new(input)?;
        scene.check_image("color", color, channels)?;
        scene.check_image("out", out, channels)?;
        blend(&scene, color, channels, out);
        Ok(())
    })
}

/// [`antialias`] in place: `image` (`(H, W, channels)`) gets the blends of the pairs that target
/// its pixels, the same values [`antialias`] returns. The targeted pixels, a small share of an
/// image, are worked out from the image as it is and written once all are known, so a caller
/// that needs no copy of its image pays for no second one.
///
/// ```
/// use persp_core::*;
/// use persp_core::antialias::{Silhouettes, antialias, antialias_in_place};
/// use persp_core::gl_layout::RowOrder;
/// let pos = [[-0.9f32, -0.9, 0.0, 1.0], [0.8, -0.9, 0.0, 1.0], [-0.9, 0.85, 0.0, 1.0]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri)?, Resolution::new(16, 16)?, &RasterOptions::default())?;
/// let mut image: Vec<f32> = frags.tri_id.iter().map(|&t| if t >= 0 { 1.0 } else { 0.0 }).collect();
/// let input = Silhouettes { frags: frags.view(), depth: &frags.depth, pos: &pos, tri: &tri, topology: None, image_rows: RowOrder::TopDown };
/// let copy = antialias(input, &image, 1, None)?;
/// antialias_in_place(input, &mut image, 1, None)?;
/// assert_eq!(image, copy);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn antialias_in_place<C: Real, P: Real, I: VertexIndex>(
    input: Silhouettes<'_, P, I>,
    image: &mut [C],
    channels: usize,
    threads: Option<usize>,
) -> Result<()> {
    let pool = threads::pool(threads::thread_count(threads)?)?;
    pool.install(|| {
        let scene = Scene::new(input)?;
        scene.check_image("image", image, channels)?;
        let (width, height) = (scene.width, scene.height);
        let color: &[C] = image;
        // Per band: the image index of each targeted pixel, and its values.
        let changes: Vec<(Vec<usize>, Vec<C>)> = (0..height.div_ceil(BAND_ROWS))
            .into_par_iter()
            .map_init(<(BandHits, Vec<f64>)>::default, |(hits, sum), band| {
                hits.fill(&scene, band * BAND_ROWS);
                let rows = band * BAND_ROWS..(band * BAND_ROWS + BAND_ROWS).min(height);
                let (mut at, mut values) = (Vec::new(), Vec::new());
                for p in rows.start * width..rows.end * width {
                    if blended(&scene, hits, color, channels, p, sum) {
                        at.push(scene.image_pixel(p));
                        values.extend(sum.iter().map(|&s| C::from_f64(s)));
                    }
                }
                (at, values)
            })
            .collect();
        for (at, values) in changes {
            for (&i, v) in at.iter().zip(values.chunks_exact(channels)) {
                image[i * channels..][..channels].copy_from_slice(v);
            }
        }
        Ok(())
    })
}

/// Writes each pixel of `out`: its colour in `color` plus the blends of the pairs that target it
/// (band by band on the current pool, each band's rows copied as it starts, so the image is
/// read and written in one parallel pass).
fn blend<C: Real>(scene: &Scene, color: &[C], channels: usize, out: &mut [C]) {
    let width = scene.width;
    let mut rows = scene.rows_of(out, channels);
    rows.par_chunks_mut(BAND_ROWS).enumerate().for_each_init(<(BandHits, Vec<f64>)>::default, |(hits, sum), (band, band_rows)| {
        hits.fill(scene, band * BAND_ROWS);
        for (r, dst) in band_rows.iter_mut().enumerate() {
            let first = (band * BAND_ROWS + r) * width;
            dst.copy_from_slice(&color[scene.image_pixel(first) * channels..][..width * channels]);
            for (i, px) in dst.chunks_exact_mut(channels).enumerate() {
                if blended(scene, hits, color, channels, first + i, sum) {
                    for (d, &s) in px.iter_mut().zip(sum.iter()) {
                        *d = C::from_f64(s);
                    }
                }
            }
        }
    });
}

/// Whether pairs target G-buffer pixel `p` (in the band of `hits`); if so `sum` holds its colour
/// plus their blends, `alpha (c_B - c_A)` in the order right, down, left, up, in `f64`.
#[inline]
fn blended<C: Real>(scene: &Scene, hits: &BandHits, color: &[C], channels: usize, p: usize, sum: &mut Vec<f64>) -> bool {
    let width = scene.width;
    if !hits.any_around(p, width) {
        return false;
    }
    let mut targeted = hits.around(p, width).filter(|seen| seen.is_target()).peekable();
    if targeted.peek().is_none() {
        return false;
    }
    let own = &color[scene.image_pixel(p) * channels..][..channels];
    sum.clear();
    sum.extend(own.iter().map(|c| c.to_f64()));
    for seen in targeted {
        let other = &color[scene.image_pixel(seen.other) * channels..][..channels];
        // out += alpha (c_B - c_A), where this pixel is A or B.
        let alpha = if seen.is_a { seen.hit.alpha } else { -seen.hit.alpha };
        for ((s, o), c) in sum.iter_mut().zip(other).zip(own) {
            *s += alpha * (o.to_f64() - c.to_f64());
        }
    }
    true
}
