//! The backward pass: the colour gradient (the transpose of the blends) and the visibility
//! gradient of the positions (through each unclamped crossing `t`).

use rayon::prelude::*;

use super::band::{BAND_ROWS, BandHits, Seen};
use super::{Real, Scene, Silhouettes};
use crate::error::Result;
use crate::input::VertexIndex;
use crate::threads;

/// The gradients of a loss with respect to [`antialias`](super::antialias)'s inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct AntialiasGrads<C, P> {
    /// `(H, W, channels)`, like `color`.
    pub color: Vec<C>,
    /// One `(x, y, z, w)` per vertex, like `pos` (`z` is always 0: the crossing does not depend on
    /// it; the occluder choice is not differentiable).
    pub pos: Vec<[P; 4]>,
}

/// The gradients of `sum(grad_out * antialias(color, ...))`.
///
/// - Colour: each pixel's upstream gradient, plus, for every pair that involves it, `-alpha
///   g_target` if it is A and `+alpha g_target` if it is B (gathered in the order right, down,
///   left, up).
/// - Positions: for every pair whose `t` was not clamped, `g_t = -g_target . (c_B - c_A)` times
///   `dt / d(x, y, w)` of the edge's two vertices. The contributions are listed per band of rows
///   (fixed, whatever the thread count) in image order, and summed per vertex in that order in
///   `f64`: the same bytes for every thread count and run.
///
/// NaN or infinity in `grad_out` or `color` propagates (it is not refused).
pub fn antialias_backward<C: Real, P: Real, I: VertexIndex>(
    input: Silhouettes<'_, P, I>,
    color: &[C],
    grad_out: &[C],
    channels: usize,
    threads: Option<usize>,
) -> Result<AntialiasGrads<C, P>> {
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let scene = pool.install(|| Scene::new(input))?;
    scene.check_image("color", color, channels)?;
    scene.check_image("grad_out", grad_out, channels)?;
    let width = scene.width;
    let mut grad_color = grad_out.to_vec();
    let mut rows = scene.rows_of(&mut grad_color, channels);
    let contributions: Vec<Vec<(u32, [f64; 3])>> = pool.install(|| {
        rows.par_chunks_mut(BAND_ROWS)
            .enumerate()
            .map_init(<(BandHits, Vec<Seen>)>::default, |(hits, seen), (band, band_rows)| {
                hits.fill(&scene, band * BAND_ROWS);
                for (r, dst) in band_rows.iter_mut().enumerate() {
                    color_row(&scene, hits, seen, (band * BAND_ROWS + r) * width, grad_out, channels, dst);
                }
                position_band(&scene, hits, color, grad_out, channels)
            })
            .collect()
    });
    let mut sums = vec![[0.0f64; 3]; scene.clip.len()];
    for band in &contributions {
        for (v, d) in band {
            let s = &mut sums[*v as usize];
            for (s, d) in s.iter_mut().zip(d) {
                *s += d;
            }
        }
    }
    let pos = sums.iter().map(|&[x, y, w]| [P::from_f64(x), P::from_f64(y), P::from_f64(0.0), P::from_f64(w)]).collect();
    Ok(AntialiasGrads { color: grad_color, pos })
}

/// The colour gradient of a row's pixels (`dst`, starting at G-buffer pixel `first`); `seen` holds
/// a pixel's pairs while its channels are summed (listed once per pixel, not once per channel).
fn color_row<C: Real>(scene: &Scene, hits: &BandHits, seen: &mut Vec<Seen>, first: usize, grad_out: &[C], channels: usize, dst: &mut [C]) {
    for (i, px) in dst.chunks_exact_mut(channels).enumerate() {
        let p = first + i;
        if !hits.any_around(p, scene.width) {
            continue;
        }
        seen.clear();
        seen.extend(hits.around(p, scene.width));
        let own = &grad_out[scene.image_pixel(p) * channels..][..channels];
        // Each channel's sum is short (at most four terms): accumulated in place, in f64.
        for (ch, d) in px.iter_mut().enumerate() {
            let mut sum = own[ch].to_f64();
            for s in seen.iter() {
                let target = if s.is_target() { own[ch] } else { grad_out[scene.image_pixel(s.other) * channels + ch] };
                let sign = if s.is_a { -1.0 } else { 1.0 };
                sum += sign * s.hit.alpha * target.to_f64();
            }
            *d = C::from_f64(sum);
        }
    }
}

/// The position contributions of the pairs a band owns, in image order.
fn position_band<C: Real>(scene: &Scene, hits: &BandHits, color: &[C], grad_out: &[C], channels: usize) -> Vec<(u32, [f64; 3])> {
    let mut out = Vec::new();
    hits.for_each_owned(scene.width, |p, axis, hit| {
        if hit.clamped() {
            return;
        }
        let q = scene.neighbour(p, axis);
        let (a, b) = if hit.a_first { (p, q) } else { (q, p) };
        let target = if hit.targets_a() { a } else { b };
        let px = |pixel: usize| {
            let i = scene.image_pixel(pixel);
            i * channels..(i + 1) * channels
        };
        let along: f64 = color[px(b)]
            .iter()
            .zip(&color[px(a)])
            .zip(&grad_out[px(target)])
            .map(|((cb, ca), g)| g.to_f64() * (cb.to_f64() - ca.to_f64()))
            .sum();
        let g_t = -along;
        if g_t == 0.0 {
            return;
        }
        for (v, d) in scene.t_gradient(p, axis, &hit) {
            out.push((v, d.map(|d| g_t * d)));
        }
    });
    out
}
