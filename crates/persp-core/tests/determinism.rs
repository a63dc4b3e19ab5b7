//! The output is the same bytes for any thread count and for the vector and portable builds.

mod common;

use common::*;
use persp_core::*;

#[test]
fn identical_bytes_for_every_thread_count_and_both_builds() {
    let res = Resolution::new(333, 517).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(5), 3000, 517.0 / 333.0);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let reference = rasterize(&mesh, res, &RasterOptions { cull: CullMode::None, threads: Some(1), simd: false }).unwrap();
    assert!(reference.tri_id.iter().filter(|&&t| t >= 0).count() > 100_000);
    let want = bytes(&reference);
    for threads in [1, 2, 3, 8] {
        for simd in [false, true] {
            let opts = RasterOptions { cull: CullMode::None, threads: Some(threads), simd };
            let got = rasterize(&mesh, res, &opts).unwrap();
            assert!(bytes(&got) == want, "{threads} threads, simd {simd}: output differs");
            // Rendering into reused (dirty) buffers gives the same bytes too.
            let mut reused = got.clone();
            reused.tri_id.fill(12345);
            reused.depth.fill(-7.0);
            let (out, triangles) = reused.split_mut();
            rasterize_into(&mesh, res, &opts, out, triangles).unwrap();
            assert!(bytes(&reused) == want, "{threads} threads, simd {simd}, reused buffers: output differs");
            assert_eq!(reused.triangles, reference.triangles);
        }
    }
}

#[test]
fn exact_depth_ties_go_to_the_lower_triangle_index() {
    // The same triangle twice (coplanar duplicates): every pixel must show the first.
    let pos = [[-0.9, -0.9, 0.25, 1.0], [0.9, -0.9, 0.25, 1.0], [0.0, 0.9, 0.25, 1.0]];
    let tri = [[0u32, 1, 2], [0, 1, 2], [2, 0, 1]];
    let frags = render(&pos, &tri, Resolution::new(64, 64).unwrap(), CullMode::None, 2);
    let covered: Vec<i32> = frags.tri_id.iter().copied().filter(|&t| t >= 0).collect();
    assert!(covered.len() > 1000);
    assert!(covered.iter().all(|&t| t == 0), "ties must keep triangle 0");
}

#[test]
fn tiles_covered_by_one_triangle_alone_match_the_general_path() {
    // A tilted, perspective (non-planar) quad covering the image: most tiles hold one triangle that covers
    // them wholly, which rasterization shortcuts. Adding a small triangle far behind in every
    // tile forces the general path (coverage and depth test per pixel) everywhere; the quad's
    // pixels must come out the same bytes either way.
    let (w, h) = (250usize, 190usize);
    let res = Resolution::new(h as i64, w as i64).unwrap();
    let near = |x: f64, y: f64, depth: f64| project([x * depth, y * depth, -depth], w as f64 / h as f64, 0.5, 100.0);
    let mut pos = vec![near(-3.0, -3.0, 2.0), near(3.0, -3.0, 4.0), near(3.0, 3.0, 9.0), near(-3.0, 3.0, 6.0)];
    let mut tri = vec![[0u32, 1, 2], [0, 2, 3]];
    let alone = render(&pos, &tri, res, CullMode::None, 2);
    assert!(alone.tri_id.iter().all(|&t| t == 0 || t == 1));
    for tile_row in 0..h.div_ceil(32) {
        for tile_col in 0..w.div_ceil(64) {
            // NDC of a point inside the tile, and a tiny triangle there at depth 90.
            let x = ((tile_col * 64 + 8) as f64 + 0.5) / w as f64 * 2.0 - 1.0;
            let y = 1.0 - ((tile_row * 32 + 8) as f64 + 0.5) / h as f64 * 2.0;
            let first = pos.len() as u32;
            let aspect = w as f64 / h as f64;
            for (dx, dy) in [(0.0, 0.0), (0.01, 0.0), (0.0, 0.01)] {
                // Undo the projection's scale: project() maps x/depth * f / aspect to NDC.
                let f = 1.0 / 30f64.to_radians().tan();
                pos.push(project([(x + dx) * aspect / f * 90.0, (y + dy) / f * 90.0, -90.0], aspect, 0.5, 100.0));
            }
            tri.push([first, first + 1, first + 2]);
        }
    }
    let shared = render(&pos, &tri, res, CullMode::None, 2);
    assert!(shared.tri_id.iter().all(|&t| t == 0 || t == 1), "the triangles behind must lose everywhere");
    assert_eq!(alone.tri_id, shared.tri_id);
    let same = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(same(&alone.depth, &shared.depth), "depth differs");
    assert!(same(&alone.w, &shared.w), "w differs");
    assert!(same(alone.bary.as_flattened(), shared.bary.as_flattened()), "bary differs");
}
