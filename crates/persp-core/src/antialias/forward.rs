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
    let scene = Scene::new(input)?;
    scene.check_image("color", color, channels)?;
    let mut out = color.to_vec();
    blend(&scene, color, channels, threads, &mut out)?;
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
    let scene = Scene::new(input)?;
    scene.check_image("color", color, channels)?;
    scene.check_image("out", out, channels)?;
    out.copy_from_slice(color);
    blend(&scene, color, channels, threads, out)
}

/// Adds the blends of the pairs that target each pixel to `out`, a copy of `color`.
fn blend<C: Real>(scene: &Scene, color: &[C], channels: usize, threads: Option<usize>, out: &mut [C]) -> Result<()> {
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let width = scene.width;
    let mut rows = scene.rows_of(out, channels);
    pool.install(|| {
        rows.par_chunks_mut(BAND_ROWS).enumerate().for_each_init(<(BandHits, Vec<f64>)>::default, |(hits, sum), (band, band_rows)| {
            hits.fill(scene, band * BAND_ROWS);
            for (r, dst) in band_rows.iter_mut().enumerate() {
                let first = (band * BAND_ROWS + r) * width;
                for (i, px) in dst.chunks_exact_mut(channels).enumerate() {
                    let p = first + i;
                    if !hits.any_around(p, width) {
                        continue;
                    }
                    let mut targeted = hits.around(p, width).filter(|seen| seen.is_target()).peekable();
                    if targeted.peek().is_none() {
                        continue;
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
                    for (d, &s) in px.iter_mut().zip(sum.iter()) {
                        *d = C::from_f64(s);
                    }
                }
            }
        });
    });
    Ok(())
}
