//! Setup of four triangles at a time in AVX2 registers, one triangle a lane: the floating-point
//! work of [`SetupContext::setup`] for triangles inside the clip volume (projection, the area of
//! early culling, snapping, weight planes, depth plane), the same operations in the same order
//! without FMA, so the same bits. The decisions (culling, coverage, edges) stay per triangle, in
//! the functions the one-by-one path calls.

use std::arch::x86_64::*;

use super::{Plane, SetupBatch, SetupContext, WeightPlanes};
use crate::clip::ClipPlanes;
#[cfg(doc)]
use crate::clip::Clipped;
use crate::input::ClipMesh;
use crate::simd::Avx2;

/// Four `f64` lanes as an array.
#[target_feature(enable = "avx2")]
#[inline]
fn lanes(v: __m256d) -> [f64; 4] {
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four f64.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
    out
}

/// Corner `i` of triangles `first..first + 4` as `[x, y, z, w]` vectors of their four lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn corner_lanes(mesh: &ClipMesh, first: usize, i: usize) -> [__m128; 4] {
    let (pos, tri) = (mesh.positions(), &mesh.triangles()[first..first + 4]);
    let mut r = [_mm_setzero_ps(); 4];
    for j in 0..4 {
        // SAFETY: each position is four f32 (`ClipMesh` checked the indices).
        r[j] = unsafe { _mm_loadu_ps(pos[tri[j][i] as usize].as_ptr()) };
    }
    let (t0, t1) = (_mm_unpacklo_ps(r[0], r[1]), _mm_unpacklo_ps(r[2], r[3]));
    let (t2, t3) = (_mm_unpackhi_ps(r[0], r[1]), _mm_unpackhi_ps(r[2], r[3]));
    [_mm_movelh_ps(t0, t1), _mm_movehl_ps(t1, t0), _mm_movelh_ps(t2, t3), _mm_movehl_ps(t3, t2)]
}

/// Which of the four triangles whose corners are `c` are [`Clipped::Inside`] (bit `j` for
/// lane `j`): the outcode test of [`ClipPlanes::clip`], in f32 as there, and `w > 0`.
#[target_feature(enable = "avx2")]
#[inline]
fn inside(clip: &ClipPlanes, c: &[[__m128; 4]; 3]) -> i32 {
    let (kx, ky) = clip.guard_band_f32();
    let (kx, ky, sign, zero) = (_mm_set1_ps(kx), _mm_set1_ps(ky), _mm_set1_ps(-0.0), _mm_setzero_ps());
    let mut outside = zero;
    for &[x, y, z, w] in c {
        let (xw, yw) = (_mm_mul_ps(kx, w), _mm_mul_ps(ky, w));
        let tests = [
            _mm_cmplt_ps(z, _mm_xor_ps(w, sign)),
            _mm_cmpgt_ps(z, w),
            _mm_cmpgt_ps(x, xw),
            _mm_cmplt_ps(x, _mm_xor_ps(xw, sign)),
            _mm_cmpgt_ps(y, yw),
            _mm_cmplt_ps(y, _mm_xor_ps(yw, sign)),
            _mm_cmple_ps(w, zero),
            // w > 0 fails for NaN too, as `cmple` does not: `clip` tests `w > 0.0`.
            _mm_cmpunord_ps(w, w),
        ];
        for t in tests {
            outside = _mm_or_ps(outside, t);
        }
    }
    !_mm_movemask_ps(outside) & 0xF
}

/// Sets up triangles `first..first + 4` of `mesh`, appending to `out` what
/// [`SetupContext::setup`] appends for each in turn, if all four are inside the clip volume.
/// Returns `false`, having appended nothing, if one is not, or if a snapped coordinate would not
/// fit the 32-bit conversion (the guard band keeps them 6 bits clear of it): the caller then sets
/// the four up one by one. Plain loops, no closures: a closure keeps its intrinsics out of line
/// where the compiler does not inline it.
#[target_feature(enable = "avx2")]
pub(super) fn setup4(_avx2: Avx2, ctx: &SetupContext, clip: &ClipPlanes, mesh: &ClipMesh, first: usize, out: &mut SetupBatch) -> bool {
    let c32 = [corner_lanes(mesh, first, 0), corner_lanes(mesh, first, 1), corner_lanes(mesh, first, 2)];
    if inside(clip, &c32) != 0xF {
        return false;
    }
    // Corner i's x, y, z, w (f32 to f64 is exact).
    let zero = _mm256_setzero_pd();
    let mut c = [[zero; 4]; 3];
    for i in 0..3 {
        for k in 0..4 {
            c[i][k] = _mm256_cvtps_pd(c32[i][k]);
        }
    }
    let (one, half, sign) = (_mm256_set1_pd(1.0), _mm256_set1_pd(0.5), _mm256_set1_pd(-0.0));
    let (width, height) = (_mm256_set1_pd(ctx.viewport.width), _mm256_set1_pd(ctx.viewport.height));

    // Viewport::to_pixel.
    let mut pixel = [[zero; 2]; 3];
    for i in 0..3 {
        let [x, y, _, w] = c[i];
        let inv_w = _mm256_div_pd(one, w);
        pixel[i][0] = _mm256_mul_pd(_mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(x, inv_w), one), half), width);
        pixel[i][1] = _mm256_mul_pd(_mm256_mul_pd(_mm256_sub_pd(one, _mm256_mul_pd(y, inv_w)), half), height);
    }
    // The area of SetupContext::culled_early.
    let (d1x, d1y) = (_mm256_sub_pd(pixel[1][0], pixel[0][0]), _mm256_sub_pd(pixel[1][1], pixel[0][1]));
    let (d2x, d2y) = (_mm256_sub_pd(pixel[2][0], pixel[0][0]), _mm256_sub_pd(pixel[2][1], pixel[0][1]));
    let area = lanes(_mm256_sub_pd(_mm256_mul_pd(d1x, d2y), _mm256_mul_pd(d2x, d1y)));

    // fixed::snap: `v + copysign(0.5, v)`, truncated.
    let (scale, limit) = (_mm256_set1_pd(crate::fixed::ONE_PIXEL as f64), _mm256_set1_pd(2_147_483_648.0));
    let mut fits = _mm256_cmp_pd::<_CMP_EQ_OQ>(zero, zero);
    let mut snapped = [[[0i32; 4]; 2]; 3];
    for i in 0..3 {
        for k in 0..2 {
            let v = _mm256_mul_pd(pixel[i][k], scale);
            let rounded = _mm256_add_pd(v, _mm256_or_pd(_mm256_and_pd(v, sign), half));
            fits = _mm256_and_pd(fits, _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(sign, rounded), limit));
            // SAFETY: `snapped[i][k]` holds four i32.
            unsafe { _mm_storeu_si128(snapped[i][k].as_mut_ptr().cast(), _mm256_cvttpd_epi32(rounded)) };
        }
    }
    if _mm256_movemask_pd(fits) != 0xF {
        return false;
    }

    // WeightPlanes::new: the rows of M^-1, cross products of the corners' (x, y, w) (`v`), and
    // det M; the planes with the viewport folded in.
    let v = [[c[0][0], c[0][1], c[0][3]], [c[1][0], c[1][1], c[1][3]], [c[2][0], c[2][1], c[2][3]]];
    let mut rows = [[zero; 3]; 3];
    for (i, row) in rows.iter_mut().enumerate() {
        let (a, b) = (v[(i + 1) % 3], v[(i + 2) % 3]);
        for (m, r) in row.iter_mut().enumerate() {
            let (p, q) = ((m + 1) % 3, (m + 2) % 3);
            *r = _mm256_sub_pd(_mm256_mul_pd(a[p], b[q]), _mm256_mul_pd(a[q], b[p]));
        }
    }
    let det = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(v[0][0], rows[0][0]), _mm256_mul_pd(v[0][1], rows[0][1])),
        _mm256_mul_pd(v[0][2], rows[0][2]),
    );
    let inv = _mm256_div_pd(one, det);
    let t = ctx.viewport.pixel_index_to_ndc();
    let (t00, t02, t11, t12) = (_mm256_set1_pd(t[0][0]), _mm256_set1_pd(t[0][2]), _mm256_set1_pd(t[1][1]), _mm256_set1_pd(t[1][2]));
    let mut q = [[[0.0; 4]; 3]; 3];
    let mut depth = [zero; 3];
    for i in 0..3 {
        let r = rows[i];
        let planes = [
            _mm256_mul_pd(_mm256_mul_pd(r[0], t00), inv),
            _mm256_mul_pd(_mm256_mul_pd(r[1], t11), inv),
            _mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(r[0], t02), _mm256_mul_pd(r[1], t12)), r[2]), inv),
        ];
        // Plane::scaled_sum of the planes by the corners' z, corner after corner from 0.
        for m in 0..3 {
            depth[m] = _mm256_add_pd(depth[m], _mm256_mul_pd(c[i][2], planes[m]));
            q[i][m] = lanes(planes[m]);
        }
    }
    let (det, depth) = (lanes(det), [lanes(depth[0]), lanes(depth[1]), lanes(depth[2])]);

    for j in 0..4 {
        let parent = (first + j) as u32;
        if ctx.culled_by_area(area[j]) {
            continue;
        }
        // Indexed, not `map`ped: `map` would copy the arrays for every lane, and the copy's wide
        // reads of the just-stored lanes stall store forwarding.
        let s: [[i64; 2]; 3] = std::array::from_fn(|i| [i64::from(snapped[i][0][j]), i64::from(snapped[i][1][j])]);
        let Some(piece) = ctx.cover(s) else { continue };
        if !WeightPlanes::usable(det[j]) {
            continue;
        }
        let planes = WeightPlanes { q: std::array::from_fn(|i| Plane { a: q[i][0][j], b: q[i][1][j], k: q[i][2][j] }), det: det[j] };
        if let Some(depth) = ctx.kept_depth(parent, &planes, || Plane { a: depth[0][j], b: depth[1][j], k: depth[2][j] }, out) {
            out.coverage.push(piece.with(depth, parent));
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bin_entry::BATCH_PRIMITIVES;
    use crate::input::{CullMode, Resolution};
    use crate::viewport::Viewport;

    /// Every bit of what setup appended: pieces (edges, box, depth plane, parent), clipped
    /// pieces, and the weight planes of the batch.
    fn bits(batch: &SetupBatch) -> Vec<u64> {
        let plane = |p: &Plane| [p.a, p.b, p.k].map(f64::to_bits);
        let mut out = Vec::new();
        for piece in &batch.coverage {
            out.extend(piece.edges.iter().flat_map(|e| [e.a, e.b, e.c]).map(|v| v as u64));
            out.extend(piece.bbox.map(|v| v as u64));
            out.extend(plane(&piece.depth));
            out.push(u64::from(piece.parent));
        }
        for piece in &batch.clipped {
            out.push(u64::from(piece.parent));
            out.extend(piece.pixel.as_flattened().iter().chain(piece.bary.as_flattened()).map(|v| v.to_bits()));
        }
        out.extend(batch.planes.iter().flatten().flat_map(plane));
        out
    }

    /// Triangles of every kind setup meets, in runs that mix them: random ones of many sizes,
    /// sub-pixel ones, corners on snapping's half-way points and on pixel centers, repeated and
    /// collinear corners, edge-on ones (`det M == 0`), both windings, and ones that clipping cuts
    /// or drops: at the near and far planes and at each side of the guard band (so runs of four
    /// are broken at every position).
    fn triangles(res: Resolution) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
        let mut state = 0x2545_f491_u64;
        let mut next = move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (w_px, h_px) = (res.width() as f64, res.height() as f64);
        // Clip space of pixel (x, y) at depth z and w.
        let clip = |x: f64, y: f64, z: f64, w: f64| {
            [((2.0 * x / w_px - 1.0) * w) as f32, ((1.0 - 2.0 * y / h_px) * w) as f32, (z * w) as f32, w as f32]
        };
        let mut pos = Vec::new();
        for t in 0..6000 {
            let kind = t % 9;
            let (cx, cy) = (next() * 1.4 * w_px - 0.2 * w_px, next() * 1.4 * h_px - 0.2 * h_px);
            let size = [0.3, 2.0, 8.0, 60.0, 900.0][t % 5] * (0.5 + next());
            let mut corner = |_: usize| {
                let w = 0.05 + 6.0 * next();
                clip(cx + size * (next() - 0.5), cy + size * (next() - 0.5), 2.0 * next() - 1.0, w)
            };
            let mut c = [corner(0), corner(1), corner(2)];
            // Random, not periodic, so that clipped triangles fall at every place in runs of four.
            let (clipped, side) = (next() < 0.3, (next() * 4.0) as usize);
            match kind {
                // Corners on snapping's half-way points (k / 512 px) and on pixel centers.
                1 => c = [0, 1, 2].map(|i| clip(((cx * 512.0).floor() + i as f64 * 3.0) / 512.0, (cy.floor() + 0.5) + i as f64, 0.25, 1.0)),
                // A corner at the eye (w = z = 0: inside near and far, not in front).
                2 if clipped => c[1] = [0.0; 4],
                2 => c[2] = c[0],
                3 => c[2] = [0.5 * (c[0][0] + c[1][0]), 0.5 * (c[0][1] + c[1][1]), c[0][2], 0.5 * (c[0][3] + c[1][3])],
                // Edge-on: the three (x, y, w) are dependent.
                4 => c = [[0.0, 0.0, 0.1, 1.0], [0.5, 0.25, 0.2, 2.0], [0.25, 0.125, 0.3, 1.5]],
                5 => c.swap(1, 2),
                6 if clipped => c[1][2] = 2.0 * c[1][3], // beyond the far plane: clipped
                7 if clipped => c[0][3] = -c[0][3],      // behind the camera
                // Beyond each side of the guard band: clipped there.
                8 => c[t % 3] = clip(cx + [3.0e5, -3.0e5, 0.0, 0.0][side], cy + [0.0, 0.0, 3.0e5, -3.0e5][side], 0.5, 1.0 + (t % 2) as f64),
                _ => {}
            }
            pos.extend(c);
        }
        let tri = (0..pos.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        (pos, tri)
    }

    /// The four-lane setup appends the bits the one-by-one setup does, for every cull mode, at
    /// resolutions of both aspects, over batch ranges of every length modulo four.
    #[test]
    fn four_at_a_time_gives_the_bits_of_one_by_one() {
        if Avx2::detect().is_none() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        for (h, w) in [(37, 53), (1080, 1920)] {
            let res = Resolution::new(h, w).unwrap();
            let (pos, tri) = triangles(res);
            let mesh = ClipMesh::new(&pos, &tri).unwrap();
            let viewport = Viewport::new(res);
            let clip = ClipPlanes::new(&viewport);
            for cull in [CullMode::None, CullMode::Back, CullMode::Front] {
                let ctx = SetupContext { viewport, res, cull };
                let mut pieces = 0;
                for (first, end) in [(0, BATCH_PRIMITIVES), (BATCH_PRIMITIVES, tri.len() - 1), (BATCH_PRIMITIVES, tri.len() - 2), (0, 4091)]
                {
                    let run = |simd: bool| {
                        let mut batch = SetupBatch::default();
                        batch.planes.resize(BATCH_PRIMITIVES, [Plane::default(); 3]);
                        ctx.setup_triangles(&mesh, &clip, first..end, simd, &mut batch);
                        batch
                    };
                    let (four, one) = (run(true), run(false));
                    assert!(bits(&four) == bits(&one), "{h}x{w}, {cull:?}, triangles {first}..{end}: the four-lane setup differs");
                    pieces += one.coverage.len();
                    assert!(!one.clipped.is_empty());
                }
                assert!(pieces > 1000, "{h}x{w}, {cull:?}: only {pieces} pieces set up");
            }
        }
    }
}
