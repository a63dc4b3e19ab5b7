//! Values at covered pixels against the float64 reference of `lines_common`: for each pixel a
//! segment covers, the parameter `t` of the segment's point that projects closest to the pixel
//! center along the segment's screen direction, and `z/w` and `w` there. Each case prints its
//! figures (`-- --nocapture`).

mod common;
mod lines_common;

use common::{Rng, project};
use lines_common::*;
use persp_core::lines::*;
use persp_core::{Fragments, Resolution};

/// Bars: a few float32 roundings. Rounding a value in [0, 1] to f32 is off by up to 3e-8, and `w`
/// by up to 6e-8 relative; measured, the worst errors are those (2.98e-8, 2.98e-8, 5.94e-8).
const T_TOL: f64 = 1e-7;
const DEPTH_TOL: f64 = 1e-7;
const W_TOL: f64 = 2e-7;

fn draw_each(pos: &[[f32; 4]], res: Resolution, width: f64) -> Vec<(Fragments, [f32; 4], [f32; 4])> {
    (0..pos.len() / 2)
        .map(|s| {
            let ends = [pos[2 * s], pos[2 * s + 1]];
            let segs = ClipSegments::new(&ends, &[[0u32, 1]]).unwrap();
            let opts = LineOptions { width, threads: Some(2), ..Default::default() };
            (rasterize_lines(&segs, res, &opts).unwrap(), ends[0], ends[1])
        })
        .collect()
}

/// Checks every segment of `pos` (consecutive pairs), each drawn alone, and returns the worst
/// figures over all of them.
fn check(name: &str, pos: &[[f32; 4]], res: Resolution, width: f64) -> LineReport {
    let mut all = LineReport::default();
    for (frags, a, b) in draw_each(pos, res, width) {
        let rep = compare_segment(&frags, 0, a, b);
        all.pixels += rep.pixels;
        all.max_t_err = all.max_t_err.max(rep.max_t_err);
        all.max_depth_err = all.max_depth_err.max(rep.max_depth_err);
        all.max_w_rel_err = all.max_w_rel_err.max(rep.max_w_rel_err);
        all.max_affine_gap = all.max_affine_gap.max(rep.max_affine_gap);
    }
    println!(
        "{name}: {} px; max |t err| {:.2e}, max |depth err| {:.2e}, max w rel err {:.2e}; affine t differs by up to {:.3}",
        all.pixels, all.max_t_err, all.max_depth_err, all.max_w_rel_err, all.max_affine_gap
    );
    assert!(all.max_t_err <= T_TOL, "{name}: t error {:.3e}", all.max_t_err);
    assert!(all.max_depth_err <= DEPTH_TOL, "{name}: depth error {:.3e}", all.max_depth_err);
    assert!(all.max_w_rel_err <= W_TOL, "{name}: w error {:.3e}", all.max_w_rel_err);
    all
}

/// Random camera-space segments in front of the camera, projected (60 degree fov).
fn random_segments(rng: &mut Rng, count: usize, aspect: f64, near: f64) -> Vec<[f32; 4]> {
    let mut pos = Vec::new();
    for _ in 0..count {
        for _ in 0..2 {
            let z = -rng.uniform(near * 1.5, 40.0);
            let half = -z * 0.6;
            pos.push(project([rng.uniform(-half, half) * aspect, rng.uniform(-half, half), z], aspect, near, 50.0));
        }
    }
    pos
}

#[test]
fn random_segments_in_perspective() {
    let res = Resolution::new(180, 320).unwrap();
    let pos = random_segments(&mut Rng::new(3), 300, 320.0 / 180.0, 0.5);
    let rep = check("random segments 320x180", &pos, res, 1.0);
    assert!(rep.pixels > 10_000);
}

#[test]
fn wide_segments_in_perspective() {
    let res = Resolution::new(160, 120).unwrap();
    for width in [1.5, 3.0, 7.25] {
        let pos = random_segments(&mut Rng::new(width as u64 + 10), 120, 0.75, 0.5);
        check(&format!("wide segments, width {width}"), &pos, res, width);
    }
}

#[test]
fn perspective_correct_t_differs_from_affine_as_in_figure_1() {
    // A segment running away from the camera: equal steps on screen are unequal steps in 3D.
    let res = Resolution::new(64, 256).unwrap();
    let p = |x, z| project([x, 0.3, z], 4.0, 0.5, 100.0);
    let pos = [p(-3.0, -1.5), p(30.0, -60.0)];
    let rep = check("receding segment", &pos, res, 1.0);
    assert!(rep.max_affine_gap > 0.3, "a receding segment's affine t should be far off: {:.3}", rep.max_affine_gap);
    // Halfway across the screen the 3D point is much nearer the far end... in screen terms the
    // near half of the segment covers most of the image.
    let (frags, ..) = draw_each(&pos, res, 1.0).remove(0);
    let mid = pixels_of(&frags.tri_id, res, 0).into_iter().find(|&(_, c)| c == 128).expect("covers the middle column");
    let t = frags.bary[mid.0 * 256 + mid.1][1];
    assert!(t < 0.2, "at mid screen t should be small (perspective), got {t}");
}

#[test]
fn segments_with_one_end_behind_the_camera_are_clipped_at_the_near_plane() {
    let res = Resolution::new(128, 128).unwrap();
    let (near, far) = (0.5, 50.0);
    let p = |x, y, z| project([x, y, z], 1.0, near, far);
    // Camera-space z > -near is in front of the near plane; z > 0 is behind the camera.
    let cases = [
        (p(-2.0, -1.0, -6.0), p(3.0, 1.0, 4.0)),  // far end behind the camera
        (p(1.0, 2.0, 3.0), p(-1.0, -0.5, -10.0)), // first end behind the camera
        (p(0.2, -3.0, 0.2), p(0.1, 2.0, -3.0)),   // behind, just past the eye's plane
        (p(-0.5, 0.1, -1.5), p(0.6, 0.15, 1.0)),  // from just in front to behind
    ];
    for (i, &(a, b)) in cases.iter().enumerate() {
        let rep = check(&format!("near-plane case {i}"), &[a, b], res, 1.0);
        assert!(rep.pixels > 10, "case {i} should cover some pixels");
        // The cut: z_clip = -w_clip, linear in t.
        let (da, db) = (f64::from(a[2]) + f64::from(a[3]), f64::from(b[2]) + f64::from(b[3]));
        let t_near = da / (da - db);
        let (frags, ..) = draw_each(&[a, b], res, 1.0).remove(0);
        let ts: Vec<f64> = pixels_of(&frags.tri_id, res, 0).iter().map(|&(r, c)| frags.bary[r * 128 + c][1] as f64).collect();
        let in_front = |t: f64| if da >= 0.0 { t <= t_near + 1e-7 } else { t >= t_near - 1e-7 };
        assert!(ts.iter().all(|&t| in_front(t)), "case {i}: every t on the visible side of {t_near}");
        assert!(frags.w.iter().zip(&frags.tri_id).all(|(&w, &id)| id < 0 || w > 0.0), "case {i}: w > 0");
        assert!(frags.depth.iter().zip(&frags.tri_id).all(|(&d, &id)| id < 0 || (-1.0..=1.0).contains(&d)));
    }
    // Wholly behind the camera, or behind the near plane: nothing.
    for (a, b) in [(p(-1.0, 0.0, 1.0), p(1.0, 0.5, 3.0)), (p(-1.0, 0.0, -0.3), p(1.0, 0.5, -0.2))] {
        let (frags, ..) = draw_each(&[a, b], res, 1.0).remove(0);
        assert!(frags.tri_id.iter().all(|&t| t == -1));
    }
}

#[test]
fn clipping_keeps_unclipped_ends_bit_exact_and_cuts_on_the_plane() {
    use persp_core::{clip::ClipPlanes, viewport::Viewport};
    let planes = ClipPlanes::new(&Viewport::new(Resolution::new(64, 64).unwrap()));
    let a = [0.25f32, -0.5, 0.1, 1.5];
    let b = [0.5f32, 0.5, -3.0, 1.0]; // z < -w: behind the near plane
    let piece = clip_segment(&planes, &a, &b).unwrap();
    assert!(piece.clipped);
    assert_eq!(piece.ends[0].pos, a.map(f64::from));
    assert_eq!(piece.t()[0], 0.0);
    let cut = piece.ends[1].pos;
    assert!((cut[2] + cut[3]).abs() < 1e-12, "the cut lies on z = -w");
    let (da, db) = (f64::from(a[2]) + f64::from(a[3]), f64::from(b[2]) + f64::from(b[3]));
    assert!((piece.t()[1] - da / (da - db)).abs() < 1e-12);
    // Reversed, the same cut point.
    let back = clip_segment(&planes, &b, &a).unwrap();
    assert_eq!(back.ends[0].pos, cut);
    assert!((back.t()[0] - (1.0 - piece.t()[1])).abs() < 1e-12);
    // Crossing both planes: two cuts.
    let both = clip_segment(&planes, &[0.0, 0.0, -5.0, 1.0], &[0.0, 0.0, 9.0, 2.0]).unwrap();
    let [p, q] = both.ends.map(|e| e.pos);
    assert!((p[2] + p[3]).abs() < 1e-12 && (q[3] - q[2]).abs() < 1e-12);
    // Wholly beyond the far plane, or wholly behind: dropped.
    assert!(clip_segment(&planes, &[0.0, 0.0, 2.0, 1.0], &[0.5, 0.0, 3.0, 1.0]).is_none());
    assert!(clip_segment(&planes, &[0.0, 0.0, 0.0, -1.0], &[0.5, 0.0, 0.0, -2.0]).is_none());
    // From the eye outward: seen end-on, dropped.
    assert!(clip_segment(&planes, &[0.0, 0.0, 0.0, 0.0], &[0.5, 0.0, 0.0, 1.0]).is_none());
}

#[test]
fn segments_crossing_the_far_plane() {
    let res = Resolution::new(96, 96).unwrap();
    let p = |x, y, z| project([x, y, z], 1.0, 1.0, 20.0);
    let pos = [p(-2.0, -1.0, -5.0), p(8.0, 4.0, -45.0), p(3.0, 2.0, -30.0), p(-1.0, -2.0, -8.0)];
    let rep = check("far plane", &pos, res, 1.0);
    assert!(rep.pixels > 40);
}

#[test]
fn end_pixels_take_the_end_values_where_the_planes_would_extrapolate() {
    // From far away (w = 900) to very near (w = 0.05), leftwards. The start lies in pixel
    // (30, 200)'s diamond short of its center, so that pixel is covered although its center
    // projects before the start (s < 0); there the planes would give 1/w = 1.001/900 - 0.001/0.05
    // < 0. It must take the start's values instead: t = 0 and w = 900.
    let res = Resolution::new(64, 256).unwrap();
    let at = |px: [f64; 2], w: f32, z: f32| {
        let p = at_pixel(res, px, 0.0);
        [p[0] * w, p[1] * w, z * w, w]
    };
    let pos = [at([200.25, 30.5], 900.0, 0.99), at([10.5, 30.5], 0.05, -0.5)];
    check("steep w gradient", &pos, res, 1.0);
    let (frags, ..) = draw_each(&pos, res, 1.0).remove(0);
    let start = 30 * 256 + 200;
    assert_eq!(frags.tri_id[start], 0, "the start pixel is covered");
    assert_eq!((frags.bary[start], frags.w[start]), ([1.0, 0.0, 0.0], 900.0));
    for (r, c) in pixels_of(&frags.tri_id, res, 0) {
        let p = r * 256 + c;
        let t = frags.bary[p][1];
        assert!((0.0..=1.0).contains(&t) && frags.w[p] > 0.0, "pixel ({r}, {c}): t {t}, w {}", frags.w[p]);
    }
}

#[test]
fn wide_segments_cover_their_rectangle_with_butt_caps() {
    let res = Resolution::new(64, 64).unwrap();
    // A named case: width 3 along row 4's centers, from x = 0.5 to 10.5: rows 3..=5, columns
    // 0..=9 (the left cap is in, by the top-left rule; the right cap is out).
    let pos = [at_pixel(res, [0.5, 4.5], 0.0), at_pixel(res, [10.5, 4.5], 0.0)];
    let (frags, ..) = draw_each(&pos, res, 3.0).remove(0);
    let want: Vec<_> = (3..=5).flat_map(|r| (0..=9).map(move |c| (r, c))).collect();
    assert_eq!(pixels_of(&frags.tri_id, res, 0), want);
    // Random rectangles: every pixel center clearly inside is covered, every one clearly
    // outside is not (snapping moves the sides by up to 1/256 pixel).
    let mut rng = Rng::new(17);
    let mut inside = 0;
    for _ in 0..200 {
        let a = [rng.uniform(-5.0, 69.0), rng.uniform(-5.0, 69.0)];
        let b = [rng.uniform(-5.0, 69.0), rng.uniform(-5.0, 69.0)];
        let width = rng.uniform(1.2, 9.0);
        let grid = |p: [f64; 2]| p.map(|v| (v * 256.0).round() / 256.0);
        let (a, b) = (grid(a), grid(b));
        let pos = [at_pixel(res, a, 0.0), at_pixel(res, b, 0.0)];
        let (frags, ..) = draw_each(&pos, res, width).remove(0);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        for r in 0..64 {
            for c in 0..64 {
                let v = [c as f64 + 0.5 - a[0], r as f64 + 0.5 - a[1]];
                let along = (v[0] * d[0] + v[1] * d[1]) / len;
                let across = (v[0] * d[1] - v[1] * d[0]).abs() / len;
                let margin = 0.01;
                let clearly_in = along > margin && along < len - margin && across < width / 2.0 - margin;
                let clearly_out = along < -margin || along > len + margin || across > width / 2.0 + margin;
                let got = frags.tri_id[r * 64 + c] == 0;
                assert!(got || !clearly_in, "{a:?} -> {b:?} width {width}: ({r}, {c}) inside but not covered");
                assert!(!got || !clearly_out, "{a:?} -> {b:?} width {width}: ({r}, {c}) outside but covered");
                inside += usize::from(clearly_in);
            }
        }
    }
    assert!(inside > 10_000);
}

#[test]
fn points_are_half_open_squares_with_exact_values() {
    let res = Resolution::new(64, 64).unwrap();
    let mut rng = Rng::new(23);
    for size in [1.0, 2.0, 3.0, 4.0] {
        for _ in 0..100 {
            let px = [rng.uniform(8.0, 56.0), rng.uniform(8.0, 56.0)].map(|v| (v * 256.0).round() / 256.0);
            let w = rng.uniform(0.5, 20.0) as f32;
            let z = (rng.uniform(-0.9, 0.9) as f32) * w;
            let mut p = at_pixel(res, px, 0.0);
            p = [p[0] * w, p[1] * w, z, w];
            let frags = rasterize_points(&[p], res, &PointOptions { size, threads: Some(1), ..Default::default() }).unwrap();
            let got = pixels_of(&frags.tri_id, res, 0);
            // The square's snapped sides: centers c + 0.5 in [x - size/2, x + size/2).
            let snapped = to_pixel(res, p.map(f64::from)).map(|v| (v * 256.0).round() / 256.0);
            let range = |v: f64| {
                let lo = (v - size / 2.0 - 0.5).ceil() as usize;
                lo..lo + size as usize
            };
            let want: Vec<_> = range(snapped[1]).flat_map(|r| range(snapped[0]).map(move |c| (r, c))).collect();
            assert_eq!(got, want, "point at {px:?}, size {size}");
            for (r, c) in got {
                let i = r * 64 + c;
                assert_eq!(frags.bary[i], [1.0, 0.0, 0.0]);
                assert_eq!(frags.w[i], w);
                assert!((frags.depth[i] as f64 - z as f64 / w as f64).abs() < 1e-7);
            }
        }
    }
    // Outside the near or far plane, or behind the camera: not drawn.
    let hidden = [[0.0, 0.0, -2.0, 1.0], [0.0, 0.0, 1.5, 1.0], [0.0, 0.0, 0.5, -1.0], [0.0, 0.0, 0.0, 0.0]];
    let frags = rasterize_points(&hidden, res, &PointOptions::default()).unwrap();
    assert!(frags.tri_id.iter().all(|&t| t == -1));
}

#[test]
fn nearer_points_and_segments_win_and_ties_keep_the_lower_id() {
    let res = Resolution::new(32, 32).unwrap();
    let c = |x: f64, y: f64, z: f32| at_pixel(res, [x, y], z);
    // Two crossing segments at different depths, then the same two at equal depth.
    let pos = [c(2.5, 10.5, 0.5), c(28.5, 10.5, 0.5), c(10.5, 2.5, 0.2), c(10.5, 28.5, 0.2)];
    let segs = ClipSegments::new(&pos, &[[0u32, 1], [2, 3]]).unwrap();
    let frags = rasterize_lines(&segs, res, &LineOptions::default()).unwrap();
    assert_eq!(frags.tri_id[10 * 32 + 10], 1, "the nearer segment wins the crossing");
    let flat = [c(2.5, 10.5, 0.3), c(28.5, 10.5, 0.3), c(10.5, 2.5, 0.3), c(10.5, 28.5, 0.3)];
    let frags = rasterize_lines(&ClipSegments::new(&flat, &[[0u32, 1], [2, 3]]).unwrap(), res, &LineOptions::default()).unwrap();
    assert_eq!(frags.tri_id[10 * 32 + 10], 0, "a tie keeps the lower id");
    let points = [c(5.0, 5.0, 0.4), c(5.0, 5.0, 0.4), c(5.0, 5.0, 0.1)];
    let frags = rasterize_points(&points[..2], res, &PointOptions::default()).unwrap();
    assert_eq!(frags.tri_id[4 * 32 + 4], 0);
    let frags = rasterize_points(&points, res, &PointOptions::default()).unwrap();
    assert_eq!(frags.tri_id[4 * 32 + 4], 2);
}
