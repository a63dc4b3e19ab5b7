//! The top-left fill rule, case by case. Triangles are given in pixel coordinates (x right,
//! y down; pixel (r, c) has its center at (c + 0.5, r + 0.5)) and placed in clip space with
//! w = 1 and with w = 3 (same image), in both windings.

mod common;

use common::render;
use persp_core::*;

const SIZE: i64 = 10;

/// Whether pixel (row, col) is covered by the triangle with pixel-space corners `pts`, checked
/// for both windings and two values of w, which must all agree.
fn covers(pts: [[f64; 2]; 3], row: usize, col: usize) -> bool {
    let res = Resolution::new(SIZE, SIZE).unwrap();
    let mut answers = Vec::new();
    for w in [1.0, 3.0] {
        let pos: Vec<[f32; 4]> = pts
            .iter()
            .map(|p| {
                let x = 2.0 * p[0] / SIZE as f64 - 1.0;
                let y = 1.0 - 2.0 * p[1] / SIZE as f64;
                [(x * w) as f32, (y * w) as f32, 0.0, w as f32]
            })
            .collect();
        for tri in [[0u32, 1, 2], [0, 2, 1]] {
            let f = render(&pos, &[tri], res, CullMode::None, 1);
            answers.push(f.tri_id[row * SIZE as usize + col] == 0);
        }
    }
    assert!(answers.iter().all(|&a| a == answers[0]), "windings or w disagree: {answers:?}");
    answers[0]
}

#[test]
fn center_on_a_top_edge_is_covered() {
    // Horizontal edge y = 2.5 with the triangle below it.
    assert!(covers([[1.5, 2.5], [7.5, 2.5], [4.0, 8.0]], 2, 3));
}

#[test]
fn center_on_a_bottom_edge_is_not_covered() {
    // Horizontal edge y = 6.5 with the triangle above it.
    assert!(!covers([[1.5, 6.5], [7.5, 6.5], [4.0, 1.0]], 6, 3));
    assert!(covers([[1.5, 6.5], [7.5, 6.5], [4.0, 1.0]], 5, 3));
}

#[test]
fn center_on_a_left_edge_is_covered() {
    // Vertical edge x = 2.5 with the triangle to its right.
    assert!(covers([[2.5, 0.5], [2.5, 9.5], [8.0, 5.0]], 4, 2));
}

#[test]
fn center_on_a_right_edge_is_not_covered() {
    // Vertical edge x = 7.5 with the triangle to its left.
    assert!(!covers([[7.5, 0.5], [7.5, 9.5], [2.0, 5.0]], 4, 7));
    assert!(covers([[7.5, 0.5], [7.5, 9.5], [2.0, 5.0]], 4, 6));
}

#[test]
fn center_on_a_sloped_left_edge_is_covered_and_on_a_sloped_right_edge_is_not() {
    // The edge from (1.5, 1.5) to (5.5, 5.5) passes through the center of pixel (3, 3). With the
    // triangle to its right (upper right) it is a left edge: covered.
    assert!(covers([[1.5, 1.5], [5.5, 5.5], [8.5, 1.5]], 3, 3));
    // Triangle to the left of the same edge (lower left): a right edge: not covered.
    assert!(!covers([[1.5, 1.5], [5.5, 5.5], [1.5, 8.5]], 3, 3));
}

#[test]
fn a_shared_vertex_on_a_pixel_center_has_exactly_one_owner() {
    // Eight triangles fanned around the center of pixel (5, 5) at (5.5, 5.5).
    let c = [5.5, 5.5];
    let ring = [[9.5, 5.5], [9.5, 9.5], [5.5, 9.5], [1.5, 9.5], [1.5, 5.5], [1.5, 1.5], [5.5, 1.5], [9.5, 1.5]];
    let owners = (0..8).filter(|&i| covers([c, ring[i], ring[(i + 1) % 8]], 5, 5)).count();
    assert_eq!(owners, 1);
}

#[test]
fn a_triangle_with_zero_area_after_snapping_covers_nothing() {
    let res = Resolution::new(SIZE, SIZE).unwrap();
    // Three collinear points through pixel centers.
    let pos = [[-0.9, -0.9, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.9, 0.9, 0.0, 1.0]];
    let f = render(&pos, &[[0, 1, 2]], res, CullMode::None, 1);
    assert!(f.tri_id.iter().all(|&t| t == -1));
}
