//! Stage 8, **interpolate**: per-vertex attributes over the G-buffer.
//!
//! | mode | value at a pixel of triangle `t` with corners `i0, i1, i2` |
//! |------|------|
//! | `Perspective` | `sum_k b_k a[i_k]` with the perspective-correct `b` (paper eq. 16) |
//! | `Affine` | `sum_k lambda_k a[i_k]`, `lambda` linear in screen space (OpenGL `noperspective`) |
//! | `Flat` | `a[i0]`, the triangle's first corner (OpenGL's provoking vertex is the last; persp picks the first, as the issue asks) |
//!
//! Affine weights come from the perspective ones: `lambda_k = b_k w_k / sum_j b_j w_j` (and back:
//! `b_k = (lambda_k / w_k) / sum_j lambda_j / w_j`). On a triangle clipped by the near or far
//! plane, `affine` means what OpenGL does: linear in screen space over each piece of the clipped
//! polygon, whose new corners carry the true attribute values at the cut (see
//! [`TriangleData`](crate::TriangleData)). Empty pixels get 0.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fragments::FragmentsRef;
use crate::input::{VertexIndex, validate_indices_cow};
use crate::setup::ClippedPiece;
use crate::store::{self, Stores};
use crate::threads;

/// How attributes vary across a triangle's image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InterpMode {
    #[default]
    Perspective,
    Affine,
    Flat,
}

impl std::str::FromStr for InterpMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "perspective" => Ok(InterpMode::Perspective),
            "affine" => Ok(InterpMode::Affine),
            "flat" => Ok(InterpMode::Flat),
            _ => Err(Error::argument(
                "mode",
                format!("expected \"perspective\", \"affine\" or \"flat\", got {s:?}"),
            )),
        }
    }
}

/// Per-vertex attributes: `values.len() == vertices * channels`, row-major.
#[derive(Debug, Clone, Copy)]
pub struct Attributes<'a> {
    pub values: &'a [f32],
    pub channels: usize,
}

impl<'a> Attributes<'a> {
    pub fn new(values: &'a [f32], channels: usize) -> Result<Self> {
        if channels == 0 || values.len() % channels != 0 {
            return Err(Error::Shape {
                arg: "attr",
                expected: "an (N, C) array with C >= 1".into(),
                got: format!("{} values in rows of {channels}", values.len()),
            });
        }
        Ok(Attributes { values, channels })
    }

    pub fn vertices(&self) -> usize {
        self.values.len() / self.channels
    }

    fn row(&self, v: u32) -> &'a [f32] {
        &self.values[v as usize * self.channels..][..self.channels]
    }
}

/// Interpolates `attr` over `frags`, whose triangles are `tri` (the same array given to
/// rasterize). Returns `(H, W, C)` values, row-major.
///
/// ```
/// use persp_core::*;
/// let pos = [[-1.0, -1.0, 0.0, 1.0], [3.0, -1.0, 0.0, 1.0], [-1.0, 3.0, 0.0, 1.0]];
/// let tri = [[0u32, 1, 2]];
/// let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(2, 2).unwrap(),
///                       &RasterOptions::default()).unwrap();
/// // Color each vertex; the bottom-left pixel center is nearest vertex 0.
/// let attr = Attributes::new(&[1.0, 0.0, 0.0], 1).unwrap();
/// let out = interpolate(frags.view(), &tri, attr, InterpMode::Perspective, None).unwrap();
/// assert_eq!(out.len(), 4);
/// assert!((out[2] - 0.75).abs() < 1e-6); // pixel (row 1, col 0): NDC (-0.5, -0.5)
/// ```
pub fn interpolate<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    threads: Option<usize>,
) -> Result<Vec<f32>> {
    let mut out = zeroed_output(frags.res.pixels(), attr.channels)?;
    run(frags, tri, attr, mode, threads, &mut out, Stores::Cached)?;
    Ok(out)
}

/// [`interpolate`] into an existing `(H, W, C)` buffer (every value is written), so that repeated
/// frames reuse its memory; written with streaming stores (`store`), as `rasterize_into` does.
pub fn interpolate_into<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    threads: Option<usize>,
    out: &mut [f32],
) -> Result<()> {
    run(frags, tri, attr, mode, threads, out, Stores::Streaming)
}

fn run<I: VertexIndex>(
    frags: FragmentsRef,
    tri: &[[I; 3]],
    attr: Attributes,
    mode: InterpMode,
    threads: Option<usize>,
    out: &mut [f32],
    stores: Stores,
) -> Result<()> {
    // Indices beyond `attr`'s rows: `attr` is what is short (the same `tri` was rasterized).
    let tri = validate_indices_cow("attr", "triangle", tri, attr.vertices())?;
    let triangles = frags.triangles.count();
    if tri.len() != triangles {
        return Err(Error::Shape {
            arg: "tri",
            expected: format!("the {triangles} triangles that were rasterized"),
            got: format!("{} triangles", tri.len()),
        });
    }
    let pool = threads::pool(threads::thread_count(threads)?)?;
    let bad = pool.install(|| frags.tri_id.par_iter().position_first(|&t| t < -1 || t as i64 >= triangles as i64));
    if let Some(p) = bad {
        return Err(Error::IndexOutOfRange {
            arg: "frags.tri_id",
            what: "pixel",
            element: p,
            target: "triangle",
            index: frags.tri_id[p] as i64,
            count: triangles,
        });
    }
    let (width, c) = (frags.res.width(), attr.channels);
    if out.len() != frags.res.pixels() * c {
        return Err(Error::Shape {
            arg: "out",
            expected: format!("({}, {width}, {c}) values", frags.res.height()),
            got: format!("{} values", out.len()),
        });
    }
    let rows = Rows { frags, tri: &tri, attr, mode };
    pool.install(|| match stores {
        Stores::Cached => out.par_chunks_mut(width * c).enumerate().for_each(|(row, dst)| rows.fill(row, dst)),
        Stores::Streaming => {
            out.par_chunks_mut(width * c).enumerate().for_each_init(
                || vec![0.0f32; width * c],
                |stage, (row, dst)| {
                    rows.fill(row, stage);
                    stores.copy(dst, stage);
                },
            );
            store::fence();
        }
    });
    Ok(())
}

/// What every output row is computed from.
struct Rows<'a> {
    frags: FragmentsRef<'a>,
    tri: &'a [[u32; 3]],
    attr: Attributes<'a>,
    mode: InterpMode,
}

impl Rows<'_> {
    /// Writes image row `row` (`width * channels` values) into `dst`.
    fn fill(&self, row: usize, dst: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2_available() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            return unsafe { self.fill_avx2(row, dst) };
        }
        self.fill_generic(row, dst);
    }

    /// The same code compiled for AVX2 (no FMA, so the same bytes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn fill_avx2(&self, row: usize, dst: &mut [f32]) {
        self.fill_generic(row, dst);
    }

    #[inline(always)]
    fn fill_generic(&self, row: usize, out_row: &mut [f32]) {
        let Rows { frags, tri, attr, mode } = *self;
        let (width, c) = (frags.res.width(), attr.channels);
        let ids = &frags.tri_id[row * width..][..width];
        let bary = &frags.bary[row * width..][..width];
        // Runs of pixels of one triangle share its three attribute rows.
        let mut start = 0;
        while start < width {
            let t = ids[start];
            let end = start + ids[start..].iter().position(|&v| v != t).unwrap_or(width - start);
            let values = out_row[start * c..end * c].chunks_exact_mut(c);
            if t < 0 {
                out_row[start * c..end * c].fill(0.0);
                start = end;
                continue;
            }
            let [i0, i1, i2] = tri[t as usize];
            let (a0, a1, a2) = (attr.row(i0), attr.row(i1), attr.row(i2));
            for (col, value) in (start..end).zip(values) {
                let w = match mode {
                    InterpMode::Flat => {
                        value.copy_from_slice(a0);
                        continue;
                    }
                    InterpMode::Perspective => bary[col],
                    InterpMode::Affine => affine_weights(frags, t as u32, row * width + col, row, col),
                };
                for (((o, x0), x1), x2) in value.iter_mut().zip(a0).zip(a1).zip(a2) {
                    *o = w[0] * x0 + w[1] * x1 + w[2] * x2;
                }
            }
            start = end;
        }
    }
}

/// A zero-filled `pixels * channels` output, or an error if it cannot be allocated (a huge
/// channel count must not abort the process).
fn zeroed_output(pixels: usize, channels: usize) -> Result<Vec<f32>> {
    let n = pixels.checked_mul(channels).filter(|n| n.checked_mul(4).is_some_and(|b| b <= isize::MAX as usize));
    let too_big = || Error::OutOfMemory { arg: "attr", bytes: pixels as u128 * channels as u128 * 4 };
    let n = n.ok_or_else(too_big)?;
    // Ask first without touching the memory, then allocate zeroed pages lazily (calloc).
    Vec::<f32>::new().try_reserve_exact(n).map_err(|_| too_big())?;
    Ok(vec![0.0; n])
}

/// Screen-space weights of pixel `p` (module doc).
fn affine_weights(frags: FragmentsRef, t: u32, p: usize, row: usize, col: usize) -> [f32; 3] {
    let pieces = frags.triangles.pieces_of(t);
    if pieces.is_empty() {
        let b = frags.bary[p];
        let w = frags.triangles.vertex_w(t);
        let bw = [b[0] * w[0], b[1] * w[1], b[2] * w[2]];
        let sum = bw[0] + bw[1] + bw[2];
        return bw.map(|v| v / sum);
    }
    let (piece, l) = ClippedPiece::containing(pieces, [col as f64 + 0.5, row as f64 + 0.5]);
    let mut lambda = [0.0f64; 3];
    for (k, lk) in l.iter().enumerate() {
        for (out, b) in lambda.iter_mut().zip(piece.bary[k]) {
            *out += lk * b;
        }
    }
    lambda.map(|v| v as f32)
}

