//! Perspective, affine and flat interpolation against independent references.

mod common;

use common::*;
use persp_core::*;

/// A per-vertex attribute that is an affine function of the clip-space position, so its true
/// value at any point of a triangle is known in closed form (`true_value`).
fn attribute(pos: &[[f32; 4]]) -> Vec<f32> {
    pos.iter().map(|p| 0.3 + 0.7 * p[0] - 0.2 * p[1] + 0.05 * p[3]).collect()
}

fn screen_barycentrics(p: [[f64; 2]; 3], x: f64, y: f64) -> [f64; 3] {
    let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    let l1 = ((x - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (y - p[0][1])) / area;
    let l2 = ((p[1][0] - p[0][0]) * (y - p[0][1]) - (x - p[0][0]) * (p[1][1] - p[0][1])) / area;
    [1.0 - l1 - l2, l1, l2]
}

fn run(pos: &[[f32; 4]], tri: &[[u32; 3]], res: Resolution, mode: InterpMode) -> (Fragments, Vec<f32>) {
    let frags = render(pos, tri, res, CullMode::None, 2);
    let attr = attribute(pos);
    let out = interpolate(frags.view(), tri, Attributes::new(&attr, 1).unwrap(), mode, Some(2)).unwrap();
    (frags, out)
}

#[test]
fn perspective_matches_the_ray_cast_value() {
    let res = Resolution::new(96, 128).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(21), 80, 128.0 / 96.0);
    let (frags, out) = run(&pos, &tri, res, InterpMode::Perspective);
    let attr = attribute(&pos);
    let mut max_err = 0.0f64;
    for (p, &t) in frags.tri_id.iter().enumerate() {
        if t < 0 {
            assert_eq!(out[p], 0.0);
            continue;
        }
        let (x, y) = pixel_ndc(res, p / 128, p % 128);
        let corners = tri[t as usize].map(|i| pos[i as usize]);
        // Near an edge the reference may miss by a rounding; those pixels are skipped.
        let Some(hit) = ray_hit(&corners, x, y, t as usize) else { continue };
        let want: f64 = (0..3).map(|k| hit.bary[k] * attr[tri[t as usize][k] as usize] as f64).sum();
        // Relative to the value's magnitude (the attribute reaches ~30 here; f32 holds ~7 digits).
        max_err = max_err.max((out[p] as f64 - want).abs() / (1.0 + want.abs()));
    }
    println!("perspective interpolation: max relative error {max_err:.2e}");
    assert!(max_err < 1e-6, "{max_err}");
}

#[test]
fn affine_is_linear_in_screen_space_and_differs_from_perspective_where_w_varies() {
    let res = Resolution::new(80, 80).unwrap();
    let p = |x, y, z| project([x, y, z], 1.0, 0.5, 50.0);
    let pos = vec![p(-3.0, -1.0, -2.0), p(3.0, -1.0, -2.0), p(0.0, -1.0, -30.0)];
    let tri = [[0u32, 1, 2]];
    let (frags, affine) = run(&pos, &tri, res, InterpMode::Affine);
    let (_, perspective) = run(&pos, &tri, res, InterpMode::Perspective);
    let attr = attribute(&pos);
    let ndc = pos.clone().iter().map(|v| [v[0] as f64 / v[3] as f64, v[1] as f64 / v[3] as f64]).collect::<Vec<_>>();
    let (mut max_err, mut max_diff) = (0.0f64, 0.0f64);
    for (i, &t) in frags.tri_id.iter().enumerate() {
        if t < 0 {
            continue;
        }
        let (x, y) = pixel_ndc(res, i / 80, i % 80);
        let l = screen_barycentrics([ndc[0], ndc[1], ndc[2]], x, y);
        let want: f64 = (0..3).map(|k| l[k] * attr[k] as f64).sum();
        max_err = max_err.max((affine[i] as f64 - want).abs());
        max_diff = max_diff.max((affine[i] - perspective[i]).abs() as f64);
    }
    println!("affine vs screen-space reference: max error {max_err:.2e}; affine vs perspective: max difference {max_diff:.3}");
    assert!(max_err < 1e-5);
    assert!(max_diff > 0.05, "a receding triangle must show the perspective difference");
}

#[test]
fn affine_equals_perspective_where_w_is_constant() {
    let res = Resolution::new(64, 64).unwrap();
    let w = 2.5f32;
    let pos = vec![[-0.9 * w, -0.8 * w, 0.1, w], [0.8 * w, -0.9 * w, 0.3, w], [0.1 * w, 0.9 * w, -0.2, w]];
    let tri = [[0u32, 1, 2]];
    let (frags, affine) = run(&pos, &tri, res, InterpMode::Affine);
    let (_, perspective) = run(&pos, &tri, res, InterpMode::Perspective);
    let covered = frags.tri_id.iter().filter(|&&t| t == 0).count();
    assert!(covered > 1000);
    let max_diff = affine.iter().zip(&perspective).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert!(max_diff < 1e-6, "{max_diff}");
}

#[test]
fn affine_on_a_near_clipped_triangle_is_linear_over_the_visible_part() {
    // Two corners behind the camera: the visible part is a triangle whose new corners lie on the
    // near plane. OpenGL's noperspective interpolates linearly between the true values there.
    let res = Resolution::new(100, 100).unwrap();
    let (near, far) = (0.5, 50.0);
    let p = |x, y, z| project([x, y, z], 1.0, near, far);
    let pos = vec![p(0.0, -0.3, -6.0), p(-2.0, -0.6, 3.0), p(2.5, 0.4, 2.0)];
    let tri = [[0u32, 1, 2]];
    let (frags, affine) = run(&pos, &tri, res, InterpMode::Affine);
    let attr = attribute(&pos);
    // The visible triangle: corner 0 and the near-plane cuts of edges 0-1 and 0-2, computed here
    // from the plane distance d = z + w (linear along an edge in clip space).
    let cut = |a: usize, b: usize| -> ([f64; 2], f64) {
        let (va, vb) = (pos[a].map(f64::from), pos[b].map(f64::from));
        let (da, db) = (va[2] + va[3], vb[2] + vb[3]);
        let s = da / (da - db);
        let v: Vec<f64> = (0..4).map(|k| va[k] + s * (vb[k] - va[k])).collect();
        ([v[0] / v[3], v[1] / v[3]], attr[a] as f64 + s * (attr[b] as f64 - attr[a] as f64))
    };
    let v0 = pos[0].map(f64::from);
    let corners = [([v0[0] / v0[3], v0[1] / v0[3]], attr[0] as f64), cut(0, 1), cut(0, 2)];
    let mut max_err = 0.0f64;
    let mut count = 0;
    for (i, &t) in frags.tri_id.iter().enumerate() {
        if t < 0 {
            continue;
        }
        count += 1;
        let (x, y) = pixel_ndc(res, i / 100, i % 100);
        let l = screen_barycentrics([corners[0].0, corners[1].0, corners[2].0], x, y);
        let want: f64 = (0..3).map(|k| l[k] * corners[k].1).sum();
        max_err = max_err.max((affine[i] as f64 - want).abs());
    }
    println!("affine on a near-clipped triangle: {count} px, max error {max_err:.2e}");
    assert!(count > 500);
    assert!(max_err < 1e-5, "{max_err}");
}

#[test]
fn flat_takes_the_first_corner() {
    let res = Resolution::new(64, 64).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(4), 40, 1.0);
    let (frags, flat) = run(&pos, &tri, res, InterpMode::Flat);
    let attr = attribute(&pos);
    let mut covered = 0;
    for (i, &t) in frags.tri_id.iter().enumerate() {
        if t >= 0 {
            covered += 1;
            assert_eq!(flat[i], attr[tri[t as usize][0] as usize]);
        } else {
            assert_eq!(flat[i], 0.0);
        }
    }
    assert!(covered > 500);
}

#[test]
fn reused_outputs_get_the_same_values_as_fresh_ones() {
    // interpolate_into fills bands of rows through staging rows copied a slice at a time; the
    // image is wider than one slice of columns and its height is no multiple of a band.
    let res = Resolution::new(203, 700).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(11), 400, 700.0 / 203.0);
    let frags = render(&pos, &tri, res, CullMode::None, 2);
    for channels in [1, 3, 4, 5] {
        let attr: Vec<f32> = (0..pos.len() * channels).map(|i| (i as f32 * 0.37).sin()).collect();
        let attr = Attributes::new(&attr, channels).unwrap();
        for mode in [InterpMode::Perspective, InterpMode::Affine, InterpMode::Flat] {
            let fresh = interpolate(frags.view(), &tri, attr, mode, Some(2)).unwrap();
            assert!(fresh.iter().any(|&v| v != 0.0));
            let mut reused = vec![f32::NAN; fresh.len()];
            interpolate_into(frags.view(), &tri, attr, mode, Some(2), &mut reused).unwrap();
            let same = fresh.iter().zip(&reused).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{channels} channels, {mode:?}: reused output differs");
        }
    }
}
