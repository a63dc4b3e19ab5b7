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
