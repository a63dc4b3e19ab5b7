//! **Texture backward**: the gradients of [`crate::texture::sample`] with respect to the base
//! level's texels, the texture coordinates and (trilinear) their screen-space derivatives.
//!
//! `docs/gradients.md` ("Texture") derives every rule; in short, per sample with upstream
//! gradient `g` (one value per channel):
//! - a bilinear read of level `l` at `x = u W_l - 1/2`, `y = v H_l - 1/2` (`a`, `b` their
//!   fractions) is `sum_k w_k T_k` with `w = ((1-a)(1-b), a(1-b), (1-a)b, ab)`: texel `k` gets
//!   `w_k g`, and `d/du = W_l ((1-b)(T10 - T00) + b(T11 - T01))`, `d/dv = H_l ((1-a)(T01 - T00) +
//!   a(T11 - T10))`, dotted with `g`. The taps are the wrap mode's texels (or the border color),
//!   so the wrap rules follow: clamped taps repeat a texel (zero difference), mirrored periods
//!   read texels in reverse (the sign flips), border taps take no texel gradient;
//! - nearest reads one texel (gradient `g`) and is piecewise constant in `uv` (no `uv` gradient);
//! - trilinear blends levels `l` and `l + 1` by `f = frac(lambda)`: the weights scale by `1 - f`
//!   and `f`, and while `0 <= lambda < q` (not magnified, not clamped to the last level) `lambda`
//!   gets `g . (B_{l+1} - B_l)`, which flows to the derivative of the longer of `J_x = (W du/dx,
//!   H dv/dx)` and `J_y` (ties: `J_x`) as `(W^2 du/dx, H^2 dv/dx) / (ln 2 |J_x|^2)`;
//! - anisotropic averages its probes' trilinear reads: exact texel and `uv` gradients, with the
//!   footprint (probe count, offsets along the major axis, `lambda`) held constant;
//! - every level's texel gradient is pulled down to the base through the transpose of the mip
//!   filter ([`crate::texture::mip`], an exact area average `D_l`): `G = g_0 + D_1^T (g_1 + D_2^T
//!   (g_2 + ...))`, from the coarsest level down.
//!
//! Only textures built from linear floats ([`Origin::Float`]) have these gradients: 8-bit values
//! are quantized (and sRGB ones decoded through a curve), and a chain given level by level is not
//! a function of its base.
//!
//! ## Determinism
//! Texel gradients are scattered without atomics: the samples are cut into units of [`UNIT`]
//! samples (independent of the thread count); each unit lists its `(texel, weight)` taps, sorts
//! them stably by texel (so a texel's taps keep sample order) and sums each texel's run in f64;
//! the units' runs are added into the texel sums in unit order (in parallel over disjoint texel
//! ranges). Every float addition then happens in an order fixed by the data alone, so the result
//! is the same bytes for any thread count and every run. Per-sample gradients (`uv`, derivatives)
//! need no scatter.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::texture::lod::{Lod, anisotropic_footprint};
use crate::texture::mip::footprints;
use crate::texture::{Filter, Origin, Sampler, Texture, Wrap};
use crate::threads;

/// Per-sample texture coordinate derivatives `(uv_dx, uv_dy)` in f64: per pixel right and down.
pub type UvDerivatives64<'a> = (&'a [[f64; 2]], &'a [[f64; 2]]);

/// What [`texture_backward`] returns, all in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureGradients {
    /// The base level's gradient, `height * width * channels` values, row-major like its texels.
    pub tex: Vec<f64>,
    /// Per sample, the gradient with respect to `uv` (zero for the nearest filter).
    pub uv: Vec<[f64; 2]>,
    /// Per sample, with respect to `uv_dx` and `uv_dy` when derivatives were given (non-zero only
    /// for the trilinear filter, through the level of detail).
    pub uv_dx: Option<Vec<[f64; 2]>>,
    pub uv_dy: Option<Vec<[f64; 2]>>,
}

/// Samples per unit of the texel scatter (module doc).
pub const UNIT: usize = 1024;

/// Units whose runs are held at once before they are added in (bounds the memory of the scatter).
const WAVE: usize = 64;

/// Texels per range of the parallel merge.
const RANGE: usize = 4096;

/// The gradients of `sample(tex, uv, derivatives, sampler)` for the upstream gradient `grad_out`
/// (`uv.len() * tex.channels()` values, one per output value), as the module doc states.
///
/// # Errors
/// `tex` not built from linear floats ([`Origin::Float`]); `grad_out`, `uv_dx` or `uv_dy` of a
/// length that does not match `uv`; a non-finite value in any of them or in `uv`; a bad sampler
/// or thread count.
///
/// ```
/// use persp_core::grad::texture::texture_backward;
/// use persp_core::texture::{Filter, Sampler, Texture, Wrap};
/// // A 2 x 1 texture read halfway between its texel centers: half the gradient to each texel,
/// // and d/du = W (T1 - T0) = 2 * (3 - 1).
/// let tex = Texture::from_f32(&[1.0, 3.0], 2, 1, 1)?;
/// let s = Sampler { filter: Filter::Bilinear, wrap: [Wrap::ClampToEdge; 2], ..Default::default() };
/// let g = texture_backward(&[1.0], &tex, &[[0.5, 0.5]], None, &s, None)?;
/// assert_eq!(g.tex, vec![0.5, 0.5]);
/// assert_eq!(g.uv, vec![[4.0, 0.0]]);
/// # Ok::<(), persp_core::Error>(())
/// ```
pub fn texture_backward(
    grad_out: &[f64],
    tex: &Texture,
    uv: &[[f64; 2]],
    derivatives: Option<UvDerivatives64>,
    sampler: &Sampler,
    threads: Option<usize>,
) -> Result<TextureGradients> {
    check(grad_out, tex, uv, derivatives, sampler)?;
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let chain = Chain::new(tex, sampler);
    Ok(pool.install(|| chain.backward(grad_out, uv, derivatives)))
}

fn check(grad_out: &[f64], tex: &Texture, uv: &[[f64; 2]], derivatives: Option<UvDerivatives64>, sampler: &Sampler) -> Result<()> {
    match tex.origin() {
        Origin::Float => {}
        Origin::Decoded8 => {
            return Err(Error::argument(
                "tex",
                "gradients need a linear float texture (Texture(float_array, color_space=\"linear\")); this one holds decoded 8-bit values",
            ));
        }
        Origin::Levels => {
            return Err(Error::argument(
                "tex",
                "gradients need a linear float texture whose mip chain is built from its base (Texture(float_array, color_space=\"linear\")); this one's levels were given one by one",
            ));
        }
    }
    sampler.check()?;
    let c = tex.channels();
    if grad_out.len() != uv.len() * c {
        return Err(Error::Shape {
            arg: "grad_out",
            expected: format!("{} x {c} values (one per sampled value)", uv.len()),
            got: format!("{}", grad_out.len()),
        });
    }
    check_finite_pairs("uv", uv)?;
    if let Some((dx, dy)) = derivatives {
        for (arg, d) in [("uv_dx", dx), ("uv_dy", dy)] {
            if d.len() != uv.len() {
                return Err(Error::Shape { arg, expected: format!("{} coordinates, as uv", uv.len()), got: format!("{}", d.len()) });
            }
            check_finite_pairs(arg, d)?;
        }
    }
    if let Some(i) = grad_out.iter().position(|g| !g.is_finite()) {
        return Err(Error::NonFinite { arg: "grad_out", what: "value", index: i, value: format!("{}", grad_out[i]) });
    }
    Ok(())
}

fn check_finite_pairs(arg: &'static str, v: &[[f64; 2]]) -> Result<()> {
    match v.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        Some(index) => Err(Error::NonFinite { arg, what: "coordinate", index, value: format!("{:?}", v[index]) }),
        None => Ok(()),
    }
}

/// One level as the backward reads it.
struct LevelRef<'a> {
    texels: &'a [f32],
    width: usize,
    height: usize,
    /// The key of its first texel: levels are numbered one after another, base first.
    first: usize,
}

/// The texture and sampler, ready for the per-sample rules.
struct Chain<'a> {
    levels: Vec<LevelRef<'a>>,
    channels: usize,
    filter: Filter,
    wrap: [Wrap; 2],
    border: [f64; 4],
    max_anisotropy: u32,
}

/// Per-sample gradients: `uv`, `uv_dx`, `uv_dy`.
type SampleGrad = [[f64; 2]; 3];

/// A unit's texel gradients: sorted texel keys and `channels` sums per key.
struct Runs {
    keys: Vec<u32>,
    sums: Vec<f64>,
}

/// A tap to scatter: `weight * g[sample]` to texel `key`.
#[derive(Clone, Copy)]
struct Tap {
    key: u32,
    sample: u32,
    weight: f64,
}

/// How a trilinear read blends its levels: `level` with `1 - frac`, `level + 1` with `frac`;
/// `blends` is false where the level of detail is magnified or clamped (no `lambda` gradient and
/// no second level), as `sample`'s `Blend::settled`.
#[derive(Clone, Copy)]
struct Blend {
    level: usize,
    frac: f64,
    blends: bool,
}

impl Blend {
    const LEVEL_0: Blend = Blend { level: 0, frac: 0.0, blends: false };

    fn settled(lod: Lod, last: usize) -> Blend {
        let level = lod.level.clamp(0, last as i32) as usize;
        let blends = lod.level >= 0 && !lod.frac.is_nan() && level < last;
        Blend { level, frac: if blends { lod.frac } else { 0.0 }, blends }
    }
}

impl<'a> Chain<'a> {
    fn new(tex: &'a Texture, sampler: &Sampler) -> Self {
        let mut first = 0;
        let levels = tex
            .levels()
            .iter()
            .map(|l| {
                let level = LevelRef { texels: &l.data, width: l.width, height: l.height, first };
                first += l.width * l.height;
                level
            })
            .collect();
        Chain {
            levels,
            channels: tex.channels(),
            filter: sampler.filter,
            wrap: sampler.wrap,
            border: sampler.border.map(f64::from),
            max_anisotropy: sampler.max_anisotropy,
        }
    }

    /// Every texel of every level.
    fn texel_count(&self) -> usize {
        self.levels.last().map_or(0, |l| l.first + l.width * l.height)
    }

    fn backward(&self, grad_out: &[f64], uv: &[[f64; 2]], derivatives: Option<UvDerivatives64>) -> TextureGradients {
        let c = self.channels;
        let mut per_sample = vec![[[0.0; 2]; 3]; uv.len()];
        let mut sums = vec![0.0f64; self.texel_count() * c];
        for (wave, outs) in per_sample.chunks_mut(UNIT * WAVE).enumerate() {
            let runs: Vec<Runs> = outs
                .par_chunks_mut(UNIT)
                .enumerate()
                .map(|(k, out)| {
                    let first = (wave * WAVE + k) * UNIT;
                    let points = first..first + out.len();
                    let derivatives = derivatives.map(|(dx, dy)| (&dx[points.clone()], &dy[points.clone()]));
                    self.unit(&grad_out[points.start * c..points.end * c], &uv[points], derivatives, out)
                })
                .collect();
            sums.par_chunks_mut(RANGE * c).enumerate().for_each(|(r, sums)| {
                let (lo, hi) = ((r * RANGE) as u32, (r * RANGE + sums.len() / c) as u32);
                for run in &runs {
                    let (start, end) = (run.keys.partition_point(|&k| k < lo), run.keys.partition_point(|&k| k < hi));
                    for (n, &key) in run.keys[start..end].iter().enumerate() {
                        let at = (key - lo) as usize * c;
                        for (s, v) in sums[at..at + c].iter_mut().zip(&run.sums[(start + n) * c..(start + n + 1) * c]) {
                            *s += v;
                        }
                    }
                }
            });
        }
        let tex = self.pull_to_base(sums);
        let uv_grad = per_sample.iter().map(|g| g[0]).collect();
        let (uv_dx, uv_dy) = match derivatives {
            Some(_) => (Some(per_sample.iter().map(|g| g[1]).collect()), Some(per_sample.iter().map(|g| g[2]).collect())),
            None => (None, None),
        };
        TextureGradients { tex, uv: uv_grad, uv_dx, uv_dy }
    }

    /// One unit of samples: their per-sample gradients into `out`, and their texel runs.
    fn unit(&self, grad_out: &[f64], uv: &[[f64; 2]], derivatives: Option<UvDerivatives64>, out: &mut [SampleGrad]) -> Runs {
        let c = self.channels;
        let mut taps = Vec::new();
        for (s, (uv, out)) in uv.iter().zip(out.iter_mut()).enumerate() {
            let d = derivatives.map(|(dx, dy)| (dx[s], dy[s]));
            let g = &grad_out[s * c..(s + 1) * c];
            *out = self.sample(*uv, d, g, &mut |key, weight| taps.push(Tap { key, sample: s as u32, weight }));
        }
        taps.sort_by_key(|t| t.key); // stable: a texel's taps stay in sample order
        let mut runs = Runs { keys: Vec::new(), sums: Vec::new() };
        for tap in taps {
            if runs.keys.last() != Some(&tap.key) {
                runs.keys.push(tap.key);
                runs.sums.resize(runs.sums.len() + c, 0.0);
            }
            let at = runs.sums.len() - c;
            for (s, g) in runs.sums[at..].iter_mut().zip(&grad_out[tap.sample as usize * c..]) {
                *s += tap.weight * g;
            }
        }
        runs
    }

    /// One sample's gradients (`uv`, `uv_dx`, `uv_dy`), its texel taps given to `emit`.
    fn sample(&self, uv: [f64; 2], d: Option<([f64; 2], [f64; 2])>, g: &[f64], emit: &mut impl FnMut(u32, f64)) -> SampleGrad {
        let (u, v) = (self.wrap[0].reduce(uv[0]), self.wrap[1].reduce(uv[1]));
        let last = self.levels.len() - 1;
        let mut out = [[0.0; 2]; 3];
        match self.filter {
            Filter::Nearest => {
                let level = &self.levels[0];
                let i = self.wrap[0].index(floor(u * level.width as f64).0, level.width);
                let j = self.wrap[1].index(floor(v * level.height as f64).0, level.height);
                if let Some(key) = key(level, i, j) {
                    emit(key, 1.0);
                }
            }
            Filter::Bilinear => out[0] = self.bilinear(0, u, v, 1.0, g, emit).0,
            Filter::Trilinear => {
                let (blend, d_lambda) = match d {
                    Some((dx, dy)) => {
                        let (lod, d_lambda) = self.isotropic_lod(dx, dy);
                        (Blend::settled(lod, last), d_lambda)
                    }
                    None => (Blend::LEVEL_0, [[0.0; 2]; 2]),
                };
                let (g_uv, g_lambda) = self.trilinear(blend, u, v, 1.0, g, emit);
                out[0] = g_uv;
                for (o, dl) in out[1..].iter_mut().zip(d_lambda) {
                    *o = dl.map(|x| g_lambda * x);
                }
            }
            Filter::Anisotropic => {
                let (blend, probes, major) = match d {
                    Some((dx, dy)) => {
                        // The forward's footprint, from the same f32 derivatives (held constant).
                        let f = anisotropic_footprint(
                            dx.map(|x| x as f32),
                            dy.map(|x| x as f32),
                            self.levels[0].width,
                            self.levels[0].height,
                            self.max_anisotropy,
                        );
                        (Blend::settled(f.lod, last), f.probes, f.major)
                    }
                    None => (Blend::LEVEL_0, 1, [0.0; 2]),
                };
                let n = probes as f64;
                for i in 1..=probes {
                    let t = if probes == 1 { 0.0 } else { i as f64 / (n + 1.0) - 0.5 };
                    let (g_uv, _) = self.trilinear(blend, u + t * major[0], v + t * major[1], 1.0 / n, g, emit);
                    out[0] = [out[0][0] + g_uv[0] / n, out[0][1] + g_uv[1] / n];
                }
            }
        }
        out
    }

    /// `lambda` (as `lod::isotropic_lod`, in f64) and its gradient with respect to `uv_dx` and
    /// `uv_dy` (zero for a zero footprint).
    fn isotropic_lod(&self, dx: [f64; 2], dy: [f64; 2]) -> (Lod, [[f64; 2]; 2]) {
        let (w, h) = (self.levels[0].width as f64, self.levels[0].height as f64);
        let length2 = |d: [f64; 2]| {
            let (x, y) = (d[0] * w, d[1] * h);
            x * x + y * y
        };
        let (jx, jy) = (length2(dx), length2(dy));
        let r2 = jx.max(jy);
        let lod = Lod::half_log2(r2);
        let mut d_lambda = [[0.0; 2]; 2];
        if lod.level != Lod::ZERO_FOOTPRINT.level {
            let (axis, d) = if jx >= jy { (0, dx) } else { (1, dy) };
            let scale = 1.0 / (std::f64::consts::LN_2 * r2);
            d_lambda[axis] = [w * w * d[0] * scale, h * h * d[1] * scale];
        }
        (lod, d_lambda)
    }

    /// A trilinear read with weight `scale`: its taps to `emit`, and `(d/duv, d/dlambda)` of the
    /// read dotted with `g` (not scaled).
    fn trilinear(&self, blend: Blend, u: f64, v: f64, scale: f64, g: &[f64], emit: &mut impl FnMut(u32, f64)) -> ([f64; 2], f64) {
        let f = blend.frac;
        let (g0, b0) = self.bilinear(blend.level, u, v, scale * (1.0 - f), g, emit);
        if !blend.blends {
            return (g0, 0.0);
        }
        let (g1, b1) = self.bilinear(blend.level + 1, u, v, scale * f, g, emit);
        ([(1.0 - f) * g0[0] + f * g1[0], (1.0 - f) * g0[1] + f * g1[1]], b1 - b0)
    }

    /// A bilinear read of level `l` with weight `scale`: its taps to `emit` (zero weights left
    /// out), and `(d/duv, value)` of the read dotted with `g` (not scaled).
    fn bilinear(&self, l: usize, u: f64, v: f64, scale: f64, g: &[f64], emit: &mut impl FnMut(u32, f64)) -> ([f64; 2], f64) {
        let level = &self.levels[l];
        let (w, h) = (level.width as f64, level.height as f64);
        let ((i, a), (j, b)) = (floor(u * w - 0.5), floor(v * h - 0.5));
        let cols = [self.wrap[0].index(i, level.width), self.wrap[0].index(i + 1, level.width)];
        let rows = [self.wrap[1].index(j, level.height), self.wrap[1].index(j + 1, level.height)];
        // Corners 00, 10, 01, 11 (column, row): weights and their derivatives in u and v.
        let weights = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
        let du = [-(1.0 - b) * w, (1.0 - b) * w, -b * w, b * w];
        let dv = [-(1.0 - a) * h, -a * h, (1.0 - a) * h, a * h];
        let (mut g_uv, mut value) = ([0.0; 2], 0.0);
        for k in 0..4 {
            let key = key(level, cols[k & 1], rows[k >> 1]);
            let dot = match key {
                Some(key) => {
                    let at = (key as usize - level.first) * self.channels;
                    level.texels[at..at + self.channels].iter().zip(g).map(|(&t, g)| t as f64 * g).sum::<f64>()
                }
                None => self.border.iter().zip(g).map(|(t, g)| t * g).sum(),
            };
            if let (Some(key), true) = (key, scale * weights[k] != 0.0) {
                emit(key, scale * weights[k]);
            }
            g_uv = [g_uv[0] + du[k] * dot, g_uv[1] + dv[k] * dot];
            value += weights[k] * dot;
        }
        (g_uv, value)
    }

    /// Every level's texel sums (`sums`, levels one after another) pulled down to the base level
    /// through the transposed mip filter, coarsest first (module doc).
    fn pull_to_base(&self, mut sums: Vec<f64>) -> Vec<f64> {
        let c = self.channels;
        for l in (1..self.levels.len()).rev() {
            let (fine, coarse) = (&self.levels[l - 1], &self.levels[l]);
            let (head, tail) = sums.split_at_mut(coarse.first * c);
            let coarse_sums = &tail[..coarse.width * coarse.height * c];
            downsample_transpose_add(coarse_sums, (coarse.width, coarse.height), &mut head[fine.first * c..], (fine.width, fine.height), c);
        }
        sums.truncate(self.levels[0].width * self.levels[0].height * c);
        sums
    }
}

/// `fine += D^T coarse`, where `D` is the mip filter from `fine`'s size to `coarse`'s (columns
/// first, then rows, as `mip::downsample`): the transpose does rows first, then columns. Each
/// fine row is summed in a fixed order, rows in parallel.
pub(crate) fn downsample_transpose_add(coarse: &[f64], (cw, ch): (usize, usize), fine: &mut [f64], (fw, fh): (usize, usize), c: usize) {
    let cols = footprints(fw, cw);
    let rows = footprints(fh, ch);
    // Rows: each coarse row back to the fine rows it averaged (still `cw` texels wide).
    let mut narrow = vec![0.0f64; fh * cw * c];
    for (coarse_row, taps) in coarse.chunks_exact(cw * c).zip(&rows) {
        for &(j, w) in taps {
            for (n, g) in narrow[j * cw * c..(j + 1) * cw * c].iter_mut().zip(coarse_row) {
                *n += w as f64 * g;
            }
        }
    }
    // Columns: each narrowed row back to the fine texels, row by row.
    fine[..fh * fw * c].par_chunks_mut(fw * c).zip(narrow.par_chunks(cw * c)).for_each(|(out, row)| {
        for (texel, taps) in row.chunks_exact(c).zip(&cols) {
            for &(i, w) in taps {
                for (o, g) in out[i * c..(i + 1) * c].iter_mut().zip(texel) {
                    *o += w as f64 * g;
                }
            }
        }
    });
}

/// The key of the texel at wrapped indices `(i, j)` of `level`, or `None` for the border color.
fn key(level: &LevelRef, i: Option<usize>, j: Option<usize>) -> Option<u32> {
    Some((level.first + j? * level.width + i?) as u32)
}

/// `floor(x)` as an integer and `x - floor(x)`, with `x` clamped to `+-2^52` first (as the forward
/// does: coordinates that far out read the same edge or border texels either way).
fn floor(x: f64) -> (i64, f64) {
    const LIMIT: f64 = (1u64 << 52) as f64;
    let x = x.clamp(-LIMIT, LIMIT);
    let whole = x.floor();
    (whole as i64, x - whole)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `<D x, y> = <x, D^T y>` for the mip filter on odd and even sizes, `D x` from the forward's
    /// own downsample (`mip::build_chain`).
    #[test]
    fn the_transpose_is_the_adjoint_of_the_mip_filter() {
        let mut state = 7u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f64 / (1 << 24) as f64 - 0.5
        };
        for (w, h, c) in [(5, 3, 1), (8, 8, 2), (7, 9, 3), (1, 6, 4), (13, 1, 1)] {
            let x: Vec<f32> = (0..w * h * c).map(|_| next() as f32).collect();
            let tex = Texture::from_f32(&x, w, h, c).unwrap();
            let coarse = &tex.levels()[1];
            let y: Vec<f64> = (0..coarse.data.len()).map(|_| next()).collect();
            let dx: f64 = coarse.data.iter().zip(&y).map(|(&a, b)| a as f64 * b).sum();
            let mut dty = vec![0.0; w * h * c];
            downsample_transpose_add(&y, (coarse.width, coarse.height), &mut dty, (w, h), c);
            let xdty: f64 = x.iter().zip(&dty).map(|(&a, b)| a as f64 * b).sum();
            assert!((dx - xdty).abs() < 1e-6 * (1.0 + dx.abs()), "{w} x {h} x {c}: {dx} vs {xdty}");
        }
    }
}
