//! Analytic derivatives against float64 central differences of the exact ray-cast attribute
//! (`common::ray_hit`, which does not use persp's planes).
//!
//! Reference: `d a/dx ~ (a(X + 2h/W) - a(X - 2h/W)) / 2h` at NDC offsets of `h` pixels, and the
//! same downward in y for `d a/dy`, with `h = 1e-3` pixel. Truncation (`h^2 a''' / 6`) and f64
//! rounding (`1e-16 |a| / h`) are both far below the bar. Bar: per pixel,
//! `|persp - reference| <= TOL * max(|reference|, 1e-3 * max |reference| over the image)`:
//! the derivatives come from f32 corners through f64 planes, rounded once to f32.
//!
//! Only pixels whose centers are 0.01 pixel inside their triangle are compared, so that both
//! offsets hit the same triangle.

mod common;

use common::*;
use persp_core::{
    Attributes, ClipMesh, Fragments, InterpMode, RasterOptions, Resolution, gl_layout::gl_rast_into, interpolate_with_derivatives,
    rasterize,
};

const H: f64 = 1e-3;
const TOL: f64 = 1e-5;

/// The exact attribute of triangle `t` at NDC (x, y), if the ray hits it.
fn attribute(pos: &[[f32; 4]], tri: &[[u32; 3]], attr: &[f32], c: usize, t: usize, x: f64, y: f64) -> Option<Vec<f64>> {
    let corners = tri[t].map(|i| pos[i as usize]);
    let hit = ray_hit(&corners, x, y, t)?;
    Some((0..c).map(|ch| (0..3).map(|k| hit.bary[k] * attr[tri[t][k] as usize * c + ch] as f64).sum()).collect())
}

struct Stats {
    compared: usize,
    max_rel: f64,
}

fn check(name: &str, pos: &[[f32; 4]], tri: &[[u32; 3]], attr: &[f32], c: usize, res: Resolution) -> Stats {
    let frags: Fragments = rasterize(&ClipMesh::new(pos, tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let out = interpolate_with_derivatives(frags.view(), tri, Attributes::new(attr, c).unwrap(), InterpMode::Perspective, Some(2)).unwrap();
    check_against(name, &frags, pos, tri, attr, c, (&out.d_dx, &out.d_dy))
}

/// Compares persp's `(d_dx, d_dy)` of `attr` interpolated over `frags` with central differences.
fn check_against(
    name: &str,
    frags: &Fragments,
    pos: &[[f32; 4]],
    tri: &[[u32; 3]],
    attr: &[f32],
    c: usize,
    got: (&[f32], &[f32]),
) -> Stats {
    let res = frags.res;
    let (w, h) = (res.width() as f64, res.height() as f64);
    let mut refs = Vec::new();
    for (row, col) in all_pixels(res) {
        let p = row * res.width() + col;
        let t = frags.tri_id[p];
        if t < 0 {
            continue;
        }
        let (x, y) = pixel_ndc(res, row, col);
        let (ex, ey) = (2.0 * 1e-2 / w, 2.0 * 1e-2 / h);
        let inside = [(ex, 0.0), (-ex, 0.0), (0.0, ey), (0.0, -ey)]
            .iter()
            .all(|&(ox, oy)| ray_hit(&tri[t as usize].map(|i| pos[i as usize]), x + ox, y + oy, t as usize).is_some());
        if !inside {
            continue;
        }
        let a = |ox: f64, oy: f64| attribute(pos, tri, attr, c, t as usize, x + ox, y + oy).unwrap();
        let (dx_ndc, dy_ndc) = (2.0 * H / w, 2.0 * H / h);
        let (r, l) = (a(dx_ndc, 0.0), a(-dx_ndc, 0.0));
        let (down, up) = (a(0.0, -dy_ndc), a(0.0, dy_ndc)); // +1 row is -2/H in NDC y
        for ch in 0..c {
            refs.push((p * c + ch, (r[ch] - l[ch]) / (2.0 * H), (down[ch] - up[ch]) / (2.0 * H)));
        }
    }
    let scale = refs.iter().map(|r| r.1.abs().max(r.2.abs())).fold(0.0, f64::max);
    let mut stats = Stats { compared: refs.len() / c, max_rel: 0.0 };
    for &(i, rx, ry) in &refs {
        for (got, want) in [(got.0[i], rx), (got.1[i], ry)] {
            let rel = (got as f64 - want).abs() / want.abs().max(1e-3 * scale);
            stats.max_rel = stats.max_rel.max(rel);
        }
    }
    println!("{name}: {} pixels compared, max relative derivative error {:.2e} (bar {TOL:.0e})", stats.compared, stats.max_rel);
    assert!(stats.max_rel <= TOL, "{name}: derivative error {:.3e}", stats.max_rel);
    stats
}

fn random_attr(rng: &mut Rng, vertices: usize, c: usize) -> Vec<f32> {
    (0..vertices * c).map(|_| rng.uniform(-5.0, 5.0) as f32).collect()
}

#[test]
fn random_soup_derivatives_match_central_differences() {
    let mut rng = Rng::new(11);
    let (pos, tri) = random_soup(&mut rng, 120, 1.25);
    let attr = random_attr(&mut rng, pos.len(), 3);
    let s = check("random soup", &pos, &tri, &attr, 3, Resolution::new(160, 200).unwrap());
    assert!(s.compared > 10_000);
}

#[test]
fn rast_db_matches_central_differences() {
    // Unshared corners, each carrying the one-hot attribute of its place in its triangle (first
    // two places): the interpolated attribute is (b_0, b_1), nvdiffrast's (u, v), so the reference
    // differentiates the ray cast's barycentrics. rast_db is bottom-up with Y up, so its rows are
    // read back reversed and its dY negated to compare per +1 row downward.
    let mut rng = Rng::new(12);
    let (pos, tri) = random_soup(&mut rng, 80, 1.25);
    assert!(tri.iter().enumerate().all(|(t, c)| *c == [0, 1, 2].map(|k| (3 * t + k) as u32)));
    let attr: Vec<f32> = (0..pos.len()).flat_map(|v| [0, 1].map(|k| (v % 3 == k) as u32 as f32)).collect();
    let res = Resolution::new(120, 150).unwrap();
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let (mut rast, mut db) = (vec![[0.0f32; 4]; res.pixels()], vec![[0.0f32; 4]; res.pixels()]);
    gl_rast_into(frags.view(), &frags.depth, 0, &mut rast, Some(&mut db), Some(2)).unwrap();
    let (mut d_dx, mut d_dy) = (vec![0.0f32; 2 * res.pixels()], vec![0.0f32; 2 * res.pixels()]);
    for (row, col) in all_pixels(res) {
        let (p, gl) = (row * res.width() + col, (res.height() - 1 - row) * res.width() + col);
        for k in 0..2 {
            (d_dx[2 * p + k], d_dy[2 * p + k]) = (db[gl][2 * k], -db[gl][2 * k + 1]);
        }
        let t = frags.tri_id[p];
        let want = if t < 0 { [0.0; 4] } else { [frags.bary[p][0], frags.bary[p][1], frags.depth[p], (t + 1) as f32] };
        assert_eq!(rast[gl], want, "rast at row {row}, column {col}");
    }
    let s = check_against("rast_db", &frags, &pos, &tri, &attr, 2, (&d_dx, &d_dy));
    assert!(s.compared > 5_000);
}

#[test]
fn grazing_ground_plane_and_near_clipped_triangles() {
    let aspect = 1.5;
    let p = |x, y, z| project([x, y, z], aspect, 0.5, 200.0);
    // A ground plane from behind the camera to far away (clipped by the near plane), and a wall
    // seen almost edge-on.
    let pos =
        vec![p(-30.0, -1.0, 5.0), p(30.0, -1.0, 5.0), p(0.0, -1.0, -150.0), p(2.0, -1.0, -2.0), p(2.2, 3.0, -40.0), p(2.0, 3.0, -2.0)];
    let tri = vec![[0, 1, 2], [3, 4, 5]];
    let attr = vec![0.0, 0.0, 30.0, 0.0, 0.0, 150.0, 1.0, 2.0, 3.0, 4.0, -1.0, 0.5];
    let s = check("ground plane + grazing wall", &pos, &tri, &attr, 2, Resolution::new(120, 180).unwrap());
    assert!(s.compared > 5_000);
}

#[test]
fn affine_derivatives_are_the_slopes_of_screen_space_weights() {
    // Reference: the screen-space barycentric slopes of the projected corners, computed
    // from the 2D corner positions in pixels (no planes, no w).
    let res = Resolution::new(64, 80).unwrap();
    let pos = [[-0.9, -0.8, 0.1, 1.0], [2.4, -1.5, 0.5, 3.0], [-0.5, 1.8, 0.3, 2.0]];
    let tri = [[0u32, 1, 2]];
    let attr = [1.0, -2.0, 7.0];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let out = interpolate_with_derivatives(frags.view(), &tri, Attributes::new(&attr, 1).unwrap(), InterpMode::Affine, None).unwrap();
    let px = pos.map(|v| {
        let (x, y) = (v[0] as f64 / v[3] as f64, v[1] as f64 / v[3] as f64);
        [(x + 1.0) * 0.5 * res.width() as f64, (1.0 - y) * 0.5 * res.height() as f64]
    });
    // Solve a(x, y) = g0 + gx x + gy y through the three corners (Cramer's rule).
    let det = (px[1][0] - px[0][0]) * (px[2][1] - px[0][1]) - (px[2][0] - px[0][0]) * (px[1][1] - px[0][1]);
    let (d1, d2) = ((attr[1] - attr[0]) as f64, (attr[2] - attr[0]) as f64);
    let gx = (d1 * (px[2][1] - px[0][1]) - d2 * (px[1][1] - px[0][1])) / det;
    let gy = ((px[1][0] - px[0][0]) * d2 - (px[2][0] - px[0][0]) * d1) / det;
    let covered: Vec<usize> = (0..res.pixels()).filter(|&p| frags.tri_id[p] == 0).collect();
    assert!(covered.len() > 500);
    for p in covered {
        assert!((out.d_dx[p] as f64 - gx).abs() <= 1e-5 * gx.abs().max(gy.abs()), "pixel {p}: {} vs {gx}", out.d_dx[p]);
        assert!((out.d_dy[p] as f64 - gy).abs() <= 1e-5 * gx.abs().max(gy.abs()), "pixel {p}: {} vs {gy}", out.d_dy[p]);
    }
}

#[test]
fn flat_and_empty_pixels_have_zero_derivatives() {
    let res = Resolution::new(16, 16).unwrap();
    let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 2.0], [0.0, 0.5, 0.0, 1.0]];
    let tri = [[0u32, 1, 2]];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let attr = Attributes::new(&[1.0, 5.0, 9.0], 1).unwrap();
    let flat = interpolate_with_derivatives(frags.view(), &tri, attr, InterpMode::Flat, None).unwrap();
    assert!(flat.d_dx.iter().chain(&flat.d_dy).all(|&d| d == 0.0));
    let persp = interpolate_with_derivatives(frags.view(), &tri, attr, InterpMode::Perspective, None).unwrap();
    assert!(persp.d_dx.iter().any(|&d| d != 0.0));
    for p in (0..res.pixels()).filter(|&p| frags.tri_id[p] < 0) {
        assert_eq!((persp.d_dx[p], persp.d_dy[p]), (0.0, 0.0));
    }
}

#[test]
fn affine_derivatives_on_a_near_clipped_triangle_match_the_affine_values() {
    // Affine values are linear in screen space over each clipped piece, so where three pixels in
    // a row are collinear in value (no fan edge between them), the central difference of
    // `interpolate`'s values is the exact slope. This checks the derivatives against a second
    // method (values, not derivatives) on the piece-wise path.
    let res = Resolution::new(90, 120).unwrap();
    let p = |x, y, z| project([x, y, z], 120.0 / 90.0, 0.5, 100.0);
    let pos = vec![p(-6.0, -1.0, 3.0), p(6.0, -1.0, -2.0), p(0.5, -1.0, -30.0)];
    let tri = [[0u32, 1, 2]];
    let attr = [0.0f32, 4.0, 20.0, 3.0, -5.0, 11.0];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    assert_eq!(frags.triangles.pieces_of(0).len(), 2, "one corner behind the near plane: a quad, two pieces");
    let out = interpolate_with_derivatives(frags.view(), &tri, Attributes::new(&attr, 2).unwrap(), InterpMode::Affine, None).unwrap();
    let (w, c) = (res.width(), 2);
    let scale = out.d_dx.iter().chain(&out.d_dy).fold(0.0f32, |m, d| m.max(d.abs())) as f64;
    let (mut compared, mut max_err) = (0, 0.0f64);
    for row in 1..res.height() - 1 {
        for col in 1..w - 1 {
            let p = row * w + col;
            for (step, d) in [(1, &out.d_dx), (w, &out.d_dy)] {
                if [p - step, p, p + step].iter().any(|&q| frags.tri_id[q] != 0) {
                    continue;
                }
                for ch in 0..c {
                    let v = |q: usize| out.values[q * c + ch] as f64;
                    let (prev, mid, next) = (v(p - step), v(p), v(p + step));
                    if (next - 2.0 * mid + prev).abs() > 1e-4 * scale {
                        continue; // a fan edge between the three pixels
                    }
                    compared += 1;
                    max_err = max_err.max((d[p * c + ch] as f64 - (next - prev) / 2.0).abs() / scale);
                }
            }
        }
    }
    println!("near-clipped affine: {compared} slopes compared, max error {max_err:.2e} of the largest slope");
    assert!(compared > 5_000);
    assert!(max_err < 1e-4, "affine derivative error {max_err:.3e}");
}
