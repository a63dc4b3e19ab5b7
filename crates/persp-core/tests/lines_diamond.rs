//! Width-1 coverage: the diamond-exit rule case by case, against the brute-force reference of
//! `lines_common` (the specification's wording with a concrete `eps`), and on polylines.

mod common;
mod lines_common;

use std::collections::HashMap;

use common::Rng;
use lines_common::*;
use persp_core::lines::*;
use persp_core::{Fragments, Resolution};

fn res64() -> Resolution {
    Resolution::new(64, 64).unwrap()
}

fn draw(res: Resolution, a: [i64; 2], b: [i64; 2]) -> Fragments {
    let pos = [at_subpixel(res, a, 0.0), at_subpixel(res, b, 0.0)];
    let segs = ClipSegments::new(&pos, &[[0u32, 1]]).unwrap();
    rasterize_lines(&segs, res, &LineOptions { threads: Some(1), ..Default::default() }).unwrap()
}

/// persp's pixels for the segment between two points given in pixels (multiples of 1/256),
/// checked against the reference.
fn covered(a: [f64; 2], b: [f64; 2]) -> Vec<(usize, usize)> {
    let res = res64();
    let sub = |p: [f64; 2]| p.map(|v| (v * UNIT as f64) as i64);
    let got = pixels_of(&draw(res, sub(a), sub(b)).tri_id, res, 0);
    assert_eq!(got, diamond_pixels(sub(a), sub(b), res), "segment {a:?} -> {b:?}: persp differs from the reference");
    got
}

fn row(r: usize, cols: std::ops::RangeInclusive<usize>) -> Vec<(usize, usize)> {
    cols.map(|c| (r, c)).collect()
}

#[test]
fn horizontal_through_pixel_centers_is_half_open() {
    // From the center of (0, 0) to the center of (0, 5): the last pixel is left out.
    assert_eq!(covered([0.5, 0.5], [5.5, 0.5]), row(0, 0..=4));
}

#[test]
fn horizontal_on_a_pixel_border_takes_the_row_above() {
    // y = 1 lies between rows 0 and 1; the rule's -eps^2 shift moves it up, into row 0's diamonds.
    assert_eq!(covered([0.5, 1.0], [4.5, 1.0]), row(0, 0..=3));
}

#[test]
fn vertical_through_pixel_centers() {
    assert_eq!(covered([2.5, 0.5], [2.5, 6.5]), (0..6).map(|r| (r, 2)).collect::<Vec<_>>());
}

#[test]
fn vertical_on_a_pixel_border_takes_the_column_on_the_left() {
    // x = 2 lies between columns 1 and 2; the -eps shift moves it left.
    assert_eq!(covered([2.0, 0.5], [2.0, 4.5]), (0..4).map(|r| (r, 1)).collect::<Vec<_>>());
}

#[test]
fn diagonal_through_pixel_centers() {
    // Slope 1 counts as x-major (the specification's closed interval [-1, 1]).
    assert_eq!(covered([0.5, 0.5], [4.5, 4.5]), vec![(0, 0), (1, 1), (2, 2), (3, 3)]);
    assert_eq!(covered([4.5, 0.5], [0.5, 4.5]), vec![(0, 4), (1, 3), (2, 2), (3, 1)]);
}

#[test]
fn diagonal_through_pixel_corners() {
    // y = 4 - x passes through the centers (c + 0.5, 3.5 - c) and starts and ends on pixel
    // corners, which lie in no diamond.
    assert_eq!(covered([0.0, 4.0], [4.0, 0.0]), vec![(0, 3), (1, 2), (2, 1), (3, 0)]);
}

#[test]
fn steep_segment_on_a_column_border_takes_the_left_column() {
    // y-major: at row 2's center x = 1.0 exactly, the border of columns 0 and 1.
    assert_eq!(covered([0.5, 0.5], [1.5, 4.5]), vec![(0, 0), (1, 0), (2, 0), (3, 1)]);
}

#[test]
fn start_inside_its_diamond_past_the_center_is_covered() {
    // Starts at x = 0.7, inside pixel 0's diamond but past its center; ends inside pixel 3's.
    assert_eq!(covered([0.7, 0.5], [3.7, 0.5]), row(0, 0..=2));
}

#[test]
fn start_outside_every_diamond_is_not_covered() {
    // (0.9, 0.1) is in the corner of pixel (0, 0), outside its diamond: the segment never meets it.
    assert_eq!(covered([0.9, 0.1], [4.9, 0.1]), row(0, 1..=4));
}

#[test]
fn end_inside_a_diamond_is_left_out_before_or_after_its_center() {
    assert_eq!(covered([0.5, 0.5], [3.3, 0.5]), row(0, 0..=2));
    assert_eq!(covered([0.5, 0.5], [3.7, 0.5]), row(0, 0..=2));
}

#[test]
fn end_outside_every_diamond_keeps_the_last_pixel_it_crossed() {
    assert_eq!(covered([0.5, 0.5], [3.9, 0.1]), row(0, 0..=3));
}

#[test]
fn segments_inside_one_diamond_cover_nothing() {
    assert!(covered([0.4, 0.5], [0.6, 0.5]).is_empty());
    assert!(covered([0.3, 0.4], [0.9, 0.5]).is_empty());
    assert!(covered([3.5, 3.5], [3.5, 3.5]).is_empty()); // zero length
    // Leaving the first diamond into the next one: only the first pixel.
    assert_eq!(covered([0.4, 0.5], [1.2, 0.5]), row(0, 0..=0));
}

#[test]
fn reversed_segment_swaps_which_end_is_left_out() {
    assert_eq!(covered([3.5, 0.5], [0.5, 0.5]), row(0, 1..=3));
}

#[test]
fn ends_on_diamond_borders_in_every_direction() {
    // Ends exactly on the borders of pixel (4, 4)'s diamond (center 4.5, 4.5), from all sides.
    let center = [4.5, 4.5];
    let borders = [[4.0, 4.5], [5.0, 4.5], [4.5, 4.0], [4.5, 5.0], [4.25, 4.25], [4.75, 4.25], [4.25, 4.75], [4.75, 4.75]];
    for &p in &borders {
        for far in [[0.5, 4.5], [9.5, 9.0], [4.5, 0.25], [8.0, 0.5], [1.0, 8.75]] {
            covered(p, far);
            covered(far, p);
        }
        covered(p, center);
        covered(center, p);
    }
}

#[test]
fn random_segments_match_the_reference() {
    let res = Resolution::new(32, 64).unwrap();
    let mut rng = Rng::new(99);
    let mut covered_total = 0;
    for i in 0..1500 {
        // Mix arbitrary grid points with pixel centers, corners and half-way points, and with
        // axis-parallel and diagonal directions, where the rule's ties live.
        let point = |rng: &mut Rng| -> [i64; 2] {
            let base = [int(rng, -8 * UNIT, 72 * UNIT), int(rng, -8 * UNIT, 40 * UNIT)];
            match int(rng, 0, 4) {
                0 => base,
                1 => base.map(|v| v.div_euclid(UNIT) * UNIT + UNIT / 2),
                2 => base.map(|v| v.div_euclid(UNIT) * UNIT),
                _ => base.map(|v| v.div_euclid(UNIT / 4) * (UNIT / 4)),
            }
        };
        let a = point(&mut rng);
        let mut b = point(&mut rng);
        match i % 5 {
            0 => b[1] = a[1],
            1 => b[0] = a[0],
            2 => b[1] = a[1] + (b[0] - a[0]),
            _ => {}
        }
        let got = pixels_of(&draw(res, a, b).tri_id, res, 0);
        let want = diamond_pixels(a, b, res);
        assert_eq!(got, want, "segment {a:?} -> {b:?} (sub-pixel units)");
        covered_total += got.len();
    }
    assert!(covered_total > 5000, "the segments should cover many pixels, got {covered_total}");
}

/// How many times each pixel is covered by the segments of a closed polyline through `verts`
/// (pixel coordinates), each rasterized on its own, after checking each against the reference.
fn coverage_counts(res: Resolution, verts: &[[i64; 2]]) -> HashMap<(usize, usize), usize> {
    let mut counts = HashMap::new();
    for i in 0..verts.len() {
        let (a, b) = (verts[i], verts[(i + 1) % verts.len()]);
        let got = pixels_of(&draw(res, a, b).tri_id, res, 0);
        assert_eq!(got, diamond_pixels(a, b, res));
        for p in got {
            *counts.entry(p).or_insert(0) += 1;
        }
    }
    counts
}

/// Whether the pixels form one 8-connected set (a polyline drawn without gaps).
fn connected(pixels: &[(usize, usize)]) -> bool {
    let set: std::collections::HashSet<_> = pixels.iter().copied().collect();
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![pixels[0]];
    while let Some((r, c)) = stack.pop() {
        if !seen.insert((r, c)) {
            continue;
        }
        for dr in -1i64..=1 {
            for dc in -1i64..=1 {
                let n = ((r as i64 + dr) as usize, (c as i64 + dc) as usize);
                if set.contains(&n) && !seen.contains(&n) {
                    stack.push(n);
                }
            }
        }
    }
    seen.len() == set.len()
}

#[test]
fn closed_polylines_through_pixel_centers_cover_each_pixel_once_without_gaps() {
    let res = Resolution::new(64, 64).unwrap();
    let center = |c: i64, r: i64| [c * UNIT + UNIT / 2, r * UNIT + UNIT / 2];
    let square = vec![center(10, 10), center(30, 10), center(30, 30), center(10, 30)];
    let diamond = vec![center(32, 4), center(52, 24), center(32, 44), center(12, 24)];
    // A 40-gon, with its vertices rounded to pixel centers: turns of 9 degrees, all slopes.
    let ngon: Vec<[i64; 2]> = (0..40)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 40.0;
            center((32.0 + 25.0 * a.cos()).round() as i64, (32.0 + 25.0 * a.sin()).round() as i64)
        })
        .collect();
    for (name, verts) in [("square", square), ("diamond", diamond), ("40-gon", ngon)] {
        let counts = coverage_counts(res, &verts);
        let doubled: Vec<_> = counts.iter().filter(|&(_, &n)| n > 1).collect();
        assert!(doubled.is_empty(), "{name}: pixels covered twice: {doubled:?}");
        for v in &verts {
            let joint = ((v[1] / UNIT) as usize, (v[0] / UNIT) as usize);
            assert_eq!(counts.get(&joint), Some(&1), "{name}: the joint pixel {joint:?} is drawn once");
        }
        let pixels: Vec<_> = counts.keys().copied().collect();
        assert!(connected(&pixels), "{name}: the outline has a gap");
    }
}

#[test]
fn closed_polylines_through_arbitrary_points_draw_each_joint_pixel_once() {
    // Convex polygons with vertices anywhere on the 1/256 grid. Where a vertex lies in a pixel's
    // diamond, that pixel is drawn exactly once (by the segment leaving the vertex); and the
    // outline has no gaps. (Two segments meeting at a shallow angle can both cross one diamond
    // next to the joint, as in OpenGL; those are counted and printed, not forbidden.)
    let res = Resolution::new(64, 64).unwrap();
    let mut rng = Rng::new(5);
    let (mut joints_in_diamonds, mut near_joint_doubles) = (0, 0);
    for _ in 0..40 {
        let n = int(&mut rng, 5, 24) as usize;
        let radius = int(&mut rng, 8, 28) as f64;
        let phase = int(&mut rng, 0, 1000) as f64 / 1000.0;
        let verts: Vec<[i64; 2]> = (0..n)
            .map(|k| {
                let a = (k as f64 + phase) * std::f64::consts::TAU / n as f64;
                [((32.0 + radius * a.cos()) * UNIT as f64) as i64, ((32.0 + radius * a.sin()) * UNIT as f64) as i64]
            })
            .collect();
        let counts = coverage_counts(res, &verts);
        for v in &verts {
            let (c, r) = (v[0].div_euclid(UNIT), v[1].div_euclid(UNIT));
            let in_own_diamond = (v[0] - (c * UNIT + UNIT / 2)).abs() + (v[1] - (r * UNIT + UNIT / 2)).abs() < UNIT / 2;
            if in_own_diamond {
                joints_in_diamonds += 1;
                assert_eq!(counts.get(&(r as usize, c as usize)), Some(&1), "joint {v:?} of {verts:?}");
            }
        }
        near_joint_doubles += counts.values().filter(|&&k| k > 1).count();
        let pixels: Vec<_> = counts.keys().copied().collect();
        assert!(connected(&pixels), "polygon {verts:?} has a gap");
    }
    println!("joints inside a diamond: {joints_in_diamonds}; pixels drawn twice next to a joint: {near_joint_doubles}");
    assert!(joints_in_diamonds > 100);
}

/// Uniform in [lo, hi).
fn int(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    lo + (rng.next_u64() % (hi - lo) as u64) as i64
}
