//! Clipping against the near and far planes, case by case (the list in `clip`'s module doc).

use persp_core::Resolution;
use persp_core::clip::{ClipPlanes, ClipVertex, Clipped};
use persp_core::viewport::Viewport;

fn planes() -> ClipPlanes {
    ClipPlanes::new(&Viewport::new(Resolution::new(100, 100).unwrap()))
}

fn polygon(corners: [[f32; 4]; 3]) -> Vec<ClipVertex> {
    match planes().clip(&corners) {
        Clipped::Polygon(p) => p.vertices().to_vec(),
        other => panic!("expected a clipped polygon, got {other:?}"),
    }
}

/// Every clipped vertex is within the near and far planes, its barycentrics sum to 1, and they
/// reproduce its position from the parent's corners.
// Coordinate k of several arrays at once: clearest by index.
#[allow(clippy::needless_range_loop)]
fn check_vertices(corners: &[[f32; 4]; 3], verts: &[ClipVertex]) {
    for v in verts {
        let [_, _, z, w] = v.pos;
        assert!(z >= -w - 1e-9 * w.abs() && z <= w + 1e-9 * w.abs(), "vertex outside near/far: {v:?}");
        assert!((v.bary.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for k in 0..4 {
            let from_bary: f64 = (0..3).map(|i| v.bary[i] * corners[i][k] as f64).sum();
            assert!((from_bary - v.pos[k]).abs() < 1e-9 * (1.0 + v.pos[k].abs()), "bary does not reproduce {v:?}");
        }
    }
}

// Corners: z = -w is the near plane, z = w the far plane.
const IN_A: [f32; 4] = [-0.5, -0.5, 0.0, 1.0];
const IN_B: [f32; 4] = [0.5, -0.5, 0.2, 1.0];
const IN_C: [f32; 4] = [0.0, 0.5, 0.4, 1.0];
// Behind the camera, as a perspective matrix maps it: w < 0 and z < -|w| (outside near only).
const BEHIND: [f32; 4] = [0.2, 0.1, -1.2, -1.0];
const BEHIND_2: [f32; 4] = [-0.3, 0.4, -0.8, -0.5];
const BEYOND: [f32; 4] = [0.1, 0.2, 5.0, 2.0]; // past the far plane: z > w

#[test]
fn a_triangle_inside_is_passed_on_unchanged() {
    assert!(matches!(planes().clip(&[IN_A, IN_B, IN_C]), Clipped::Inside));
}

#[test]
fn one_corner_behind_the_near_plane_gives_a_quadrilateral() {
    let corners = [IN_A, IN_B, BEHIND];
    let verts = polygon(corners);
    assert_eq!(verts.len(), 4);
    check_vertices(&corners, &verts);
    // The two corners in front are kept bit-exact.
    assert_eq!(verts[0].pos, IN_A.map(f64::from));
    assert_eq!(verts[1].pos, IN_B.map(f64::from));
    // The two new corners are on the near plane.
    for v in &verts[2..] {
        assert!((v.pos[2] + v.pos[3]).abs() < 1e-12);
    }
}

#[test]
fn two_corners_behind_the_near_plane_give_a_smaller_triangle() {
    let corners = [IN_A, BEHIND, BEHIND_2];
    let verts = polygon(corners);
    assert_eq!(verts.len(), 3);
    check_vertices(&corners, &verts);
}

#[test]
fn all_corners_behind_are_dropped() {
    let corners = [BEHIND, BEHIND_2, [0.0, 0.0, -3.0, -2.0]];
    assert!(matches!(planes().clip(&corners), Clipped::Outside));
}

#[test]
fn all_corners_beyond_the_far_plane_are_dropped() {
    let corners = [BEYOND, [0.0, 0.0, 3.0, 1.0], [0.5, 0.0, 9.0, 8.0]];
    assert!(matches!(planes().clip(&corners), Clipped::Outside));
}

#[test]
fn crossing_both_near_and_far_gives_a_pentagon() {
    let corners = [IN_A, BEHIND, BEYOND];
    let verts = polygon(corners);
    assert_eq!(verts.len(), 5);
    check_vertices(&corners, &verts);
    assert!(verts.iter().any(|v| (v.pos[2] + v.pos[3]).abs() < 1e-12), "a vertex on the near plane");
    assert!(verts.iter().any(|v| (v.pos[2] - v.pos[3]).abs() < 1e-12), "a vertex on the far plane");
}

#[test]
fn a_shared_edge_is_cut_at_the_same_point_in_both_triangles() {
    // Edge IN_A - BEHIND shared by two triangles listing it in opposite directions.
    let first = polygon([IN_A, BEHIND, IN_B]);
    let second = polygon([BEHIND, IN_A, IN_C]);
    let on_near =
        |verts: &[ClipVertex]| -> Vec<[f64; 4]> { verts.iter().filter(|v| (v.pos[2] + v.pos[3]).abs() < 1e-12).map(|v| v.pos).collect() };
    let shared: Vec<_> = on_near(&first).into_iter().filter(|p| on_near(&second).contains(p)).collect();
    assert_eq!(shared.len(), 1, "the cut of the shared edge must be bit-identical");
}

#[test]
fn huge_coordinates_are_clipped_to_the_guard_band_only() {
    // Far outside in x (1e7 NDC units) but within near/far.
    let corners = [[-1.0e7, 0.0, 0.0, 1.0], [1.0e7, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
    let verts = polygon(corners);
    check_vertices(&corners, &verts);
    for v in &verts {
        let px = (v.pos[0] / v.pos[3] + 1.0) * 50.0;
        assert!(px.abs() <= persp_core::fixed::GUARD_BAND_PIXELS * 1.000001, "x {px} beyond the guard band");
    }
}
