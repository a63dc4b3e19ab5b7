//! Property tests (proptest) for clipping and setup. The seed is fixed so that CI runs the same
//! cases every time; set `PROPTEST_CASES` to explore more locally.

// Coordinate k of several arrays at once (in proptest! bodies): clearest by index.
#![allow(clippy::needless_range_loop)]

use persp_core::clip::{ClipPlanes, Clipped};
use persp_core::edge::Edge;
use persp_core::viewport::Viewport;
use persp_core::*;
use proptest::prelude::*;

fn corner() -> impl Strategy<Value = [f32; 4]> {
    (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0, -2.0f32..3.0).prop_map(|(x, y, z, w)| [x, y, z, w])
}

fn inside(v: &[f64; 4]) -> bool {
    v[2] >= -v[3] && v[2] <= v[3]
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: prop::test_runner::RngSeed::Fixed(0x9e3779b97f4a7c15),
        cases: 512,
        ..ProptestConfig::default()
    })]

    /// Clipped vertices lie in the clip volume, their barycentrics reproduce them, and
    /// "inside" / "outside" are decided right.
    #[test]
    fn clipping_keeps_vertices_in_the_volume(c in prop::array::uniform3(corner())) {
        let planes = ClipPlanes::new(&Viewport::new(Resolution::new(64, 64).unwrap()));
        let pos = c.map(|v| v.map(f64::from));
        match planes.clip(&c) {
            Clipped::Inside => prop_assert!(pos.iter().all(|v| inside(v) && v[3] > 0.0)),
            Clipped::Outside => {}
            Clipped::Polygon(poly) => {
                prop_assert!(poly.vertices().len() >= 3);
                for v in poly.vertices() {
                    let tol = 1e-9 * (1.0 + v.pos[3].abs());
                    prop_assert!(v.pos[2] >= -v.pos[3] - tol && v.pos[2] <= v.pos[3] + tol);
                    prop_assert!(v.pos[3] > 0.0);
                    prop_assert!((v.bary.iter().sum::<f64>() - 1.0).abs() < 1e-9);
                    for k in 0..4 {
                        let b: f64 = (0..3).map(|i| v.bary[i] * pos[i][k]).sum();
                        prop_assert!((b - v.pos[k]).abs() < 1e-9 * (1.0 + v.pos[k].abs()));
                    }
                }
            }
        }
        // A triangle with a corner strictly inside the volume (w > 0) is never dropped.
        if pos.iter().any(|v| v[3] > 1e-3 && v[2] > -v[3] + 1e-6 && v[2] < v[3] - 1e-6) {
            prop_assert!(!matches!(planes.clip(&c), Clipped::Outside));
        }
    }

    /// The exact row spans, stepped from row to row, equal the per-pixel edge test for any edge.
    #[test]
    fn row_spans_match_the_per_pixel_test(
        p0 in prop::array::uniform2(-40_000i64..40_000),
        p1 in prop::array::uniform2(-40_000i64..40_000),
        first in -5i64..200,
        rows in 1i64..40,
    ) {
        prop_assume!(p0 != p1);
        let e = Edge::new(p0, p1);
        let mut bound = e.row_bound(first);
        for row in first..first + rows {
            let (mut lo, mut hi) = (-3i64, 150i64);
            bound.clip(&mut lo, &mut hi);
            bound.next_row();
            for col in -3..=150 {
                prop_assert_eq!(col >= lo && col <= hi, e.at_pixel(row, col) >= 0, "row {} col {}", row, col);
            }
        }
    }

    /// Splitting a triangle at a point on one edge gives two triangles covering exactly the same
    /// pixels, each once (shared edges are watertight), in either winding.
    #[test]
    fn a_split_triangle_covers_the_same_pixels_once(
        c in prop::array::uniform3(prop::array::uniform2(-1.2f32..1.2)),
        w in prop::array::uniform3(0.5f32..4.0),
        s in 0.1f32..0.9,
    ) {
        let res = Resolution::new(24, 32).unwrap();
        let v = |i: usize| [c[i][0] * w[i], c[i][1] * w[i], 0.0, w[i]];
        let m = [(1.0 - s) * v(1)[0] + s * v(2)[0], (1.0 - s) * v(1)[1] + s * v(2)[1], 0.0, (1.0 - s) * w[1] + s * w[2]];
        let pos = [v(0), v(1), v(2), m];
        let ids = |tri: &[[u32; 3]]| {
            rasterize(&ClipMesh::new(&pos, tri).unwrap(), res, &RasterOptions { threads: Some(1), ..Default::default() })
                .unwrap()
                .tri_id
        };
        let whole = ids(&[[0, 1, 2]]);
        let halves = ids(&[[0, 1, 3], [0, 3, 2]]);
        let first = ids(&[[0, 1, 3], [0, 0, 0]]);
        let second = ids(&[[0, 0, 0], [0, 3, 2]]);
        // The split point snaps to the 1/256-pixel grid, so it can leave edge 1-2 by up to ~1/256
        // pixel: the union must equal the whole except at centers that close to that edge.
        let px = |v: [f32; 4]| [(v[0] / v[3] + 1.0) as f64 * 16.0, (1.0 - v[1] / v[3]) as f64 * 12.0];
        let (a, b) = (px(v(1)), px(v(2)));
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        for p in 0..res.pixels() {
            prop_assert!(!(first[p] >= 0 && second[p] >= 0), "pixel {} covered twice", p);
            let (x, y) = ((p % 32) as f64 + 0.5, (p / 32) as f64 + 0.5);
            let dist = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])).abs() / len;
            if dist > 0.01 {
                prop_assert_eq!(whole[p] >= 0, halves[p] >= 0, "pixel {}", p);
            }
        }
    }
}
