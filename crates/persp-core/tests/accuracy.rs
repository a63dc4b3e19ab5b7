//! persp against the float64 ray-cast reference (`common`), case by case. Each case prints its
//! figures (`cargo test -- --nocapture` shows them) and asserts the bars of the core issue: on
//! pixels away from edges and depth ties, the same triangle, barycentrics within 1e-5 and depth
//! within 1e-6.

mod common;

use common::*;
use persp_core::{CullMode, Resolution};

const BARY_TOL: f64 = 1e-5;
const DEPTH_TOL: f64 = 1e-6;

fn check(name: &str, pos: &[[f32; 4]], tri: &[[u32; 3]], res: Resolution, cull: CullMode) -> Report {
    let frags = render(pos, tri, res, cull, 2);
    let rep = compare(pos, tri, cull, &frags, all_pixels(res));
    println!(
        "{name}: {} px compared, {} interior; max |bary err| {:.2e}, max |depth err| {:.2e}, max w rel err {:.2e}; \
         interior id mismatches {}, edge/tie mismatches {}",
        rep.compared, rep.interior, rep.max_bary_err, rep.max_depth_err, rep.max_w_rel_err, rep.id_mismatch, rep.edge_mismatch
    );
    assert_eq!(rep.id_mismatch, 0, "{name}: persp picked another triangle than the reference away from edges");
    assert!(rep.max_bary_err <= BARY_TOL, "{name}: barycentric error {:.3e}", rep.max_bary_err);
    assert!(rep.max_depth_err <= DEPTH_TOL, "{name}: depth error {:.3e}", rep.max_depth_err);
    assert!(rep.max_w_rel_err <= 1e-6, "{name}: w error {:.3e}", rep.max_w_rel_err);
    rep
}

#[test]
fn random_soup_1024_with_depth_complexity() {
    let res = Resolution::new(1024, 1024).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(1), 300, 1.0);
    let rep = check("random soup 1024x1024", &pos, &tri, res, CullMode::None);
    assert!(rep.interior > 500_000, "the soup should cover most of the image");
}

#[test]
fn random_soup_with_back_face_culling() {
    let res = Resolution::new(256, 320).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(2), 200, 320.0 / 256.0);
    check("soup, cull back", &pos, &tri, res, CullMode::Back);
    check("soup, cull front", &pos, &tri, res, CullMode::Front);
}

#[test]
fn triangles_crossing_the_near_plane_and_partly_behind_the_camera() {
    let res = Resolution::new(200, 300).unwrap();
    let aspect = 1.5;
    // A ground plane running under and behind the camera, and slanted walls through the near plane.
    let p = |x, y, z| project([x, y, z], aspect, 0.5, 100.0);
    let pos = vec![
        p(-20.0, -1.0, 10.0),
        p(20.0, -1.0, 10.0),
        p(0.0, -1.0, -60.0),
        p(-3.0, -2.0, 4.0),
        p(1.0, 3.0, -8.0),
        p(2.0, -1.5, -3.0),
        p(0.5, 0.5, 1.0),
        p(-1.0, 1.5, 2.0),
        p(0.3, 0.2, -2.0),
    ];
    let tri = vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]];
    let rep = check("near-plane crossing", &pos, &tri, res, CullMode::None);
    assert!(rep.interior > 10_000);
}

#[test]
fn triangles_wholly_behind_the_camera_cover_nothing() {
    let res = Resolution::new(64, 64).unwrap();
    let p = |x, y, z| project([x, y, z], 1.0, 0.5, 100.0);
    let pos = vec![p(-1.0, -1.0, 3.0), p(1.0, -1.0, 3.0), p(0.0, 1.0, 3.0)];
    let frags = render(&pos, &[[0, 1, 2]], res, CullMode::None, 1);
    assert!(frags.tri_id.iter().all(|&t| t == -1));
}

#[test]
fn huge_triangles_far_outside_the_viewport() {
    let res = Resolution::new(128, 160).unwrap();
    let pos = vec![
        [-1.0e6, -1.0e6, 0.2, 1.0],
        [1.0e6, -1.0e6, 0.3, 1.0],
        [0.0, 1.0e6, 0.1, 1.0],
        [-5.0e4, 3.0e4, -0.5, 2.0],
        [4.0e4, 3.5e4, 0.9, 1.0],
        [0.0, -9.0e4, 0.0, 3.0],
    ];
    check("huge triangles", &pos, &[[0, 1, 2], [3, 4, 5]], res, CullMode::None);
}

#[test]
fn sub_pixel_triangles_far_from_the_origin_at_4096() {
    // Small, far-away triangles near the image corner: the case where per-pixel f32 planes
    // anchored at the origin lose the barycentric bar.
    let res = Resolution::new(4096, 4096).unwrap();
    let mut rng = Rng::new(7);
    let (mut pos, mut tri) = (Vec::new(), Vec::new());
    for t in 0..400u32 {
        let cx = rng.uniform(0.9, 0.999);
        let cy = rng.uniform(-0.999, -0.9);
        let w = rng.uniform(20.0, 200.0);
        let size = rng.uniform(0.2, 6.0) * 2.0 / 4096.0;
        for _ in 0..3 {
            let x = cx + rng.uniform(-size, size);
            let y = cy + rng.uniform(-size, size);
            pos.push([(x * w) as f32, (y * w) as f32, (rng.uniform(0.9, 0.99) * w) as f32, w as f32]);
        }
        tri.push([3 * t, 3 * t + 1, 3 * t + 2]);
    }
    let frags = render(&pos, &tri, res, CullMode::None, 2);
    // Only the corner region holds geometry.
    let pixels = (3686..4096).flat_map(|r| (3686..4096).map(move |c| (r, c)));
    let rep = compare(&pos, &tri, CullMode::None, &frags, pixels);
    println!("small far triangles at 4096: {rep:?}");
    assert!(rep.interior > 1000);
    assert_eq!(rep.id_mismatch, 0);
    assert!(rep.max_bary_err <= BARY_TOL, "bary err {:.3e}", rep.max_bary_err);
    assert!(rep.max_depth_err <= DEPTH_TOL, "depth err {:.3e}", rep.max_depth_err);
}

#[test]
fn nearly_edge_on_triangles() {
    let res = Resolution::new(256, 256).unwrap();
    let mut rng = Rng::new(11);
    let (mut pos, mut tri) = (Vec::new(), Vec::new());
    for t in 0..60u32 {
        // Long thin slivers: a plane seen almost edge-on, spanning much of the image.
        let z0 = rng.uniform(-8.0, -3.0);
        let y = rng.uniform(-1.5, 1.5);
        let tilt = rng.uniform(1e-3, 2e-2);
        let p = |x: f64, z: f64| project([x, y + tilt * (z - z0), z], 1.0, 0.5, 50.0);
        pos.push(p(rng.uniform(-4.0, -1.0), z0));
        pos.push(p(rng.uniform(1.0, 4.0), z0 + rng.uniform(-1.0, 1.0)));
        pos.push(p(rng.uniform(-1.0, 1.0), z0 - rng.uniform(2.0, 10.0)));
        tri.push([3 * t, 3 * t + 1, 3 * t + 2]);
    }
    let rep = check("nearly edge-on", &pos, &tri, res, CullMode::None);
    assert!(rep.interior > 100, "the slivers should cover some pixels: {rep:?}");
}

#[test]
fn triangles_crossing_the_far_plane() {
    let res = Resolution::new(120, 90).unwrap();
    let aspect = 0.75;
    let p = |x, y, z| project([x, y, z], aspect, 1.0, 20.0);
    let pos =
        vec![p(-3.0, -2.0, -5.0), p(3.0, -1.0, -40.0), p(0.0, 3.0, -12.0), p(-9.0, 9.0, -19.0), p(9.0, 9.0, -25.0), p(0.0, -9.0, -21.0)];
    let rep = check("far plane", &pos, &[[0, 1, 2], [3, 4, 5]], res, CullMode::None);
    assert!(rep.interior > 1000);
}

#[test]
fn extreme_resolutions() {
    for (h, w) in [(1, 777), (777, 1), (1, 1), (3, 2048)] {
        let res = Resolution::new(h, w).unwrap();
        let (pos, tri) = random_soup(&mut Rng::new(h as u64 * 31 + w as u64), 60, w as f64 / h as f64);
        check(&format!("{h} x {w}"), &pos, &tri, res, CullMode::None);
    }
}
