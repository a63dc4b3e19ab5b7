//! Every AVX2 path against its portable twin, through the public `simd` switches: the same bytes.
//! These tests fail on a CPU without AVX2 (rather than compare the portable code with itself);
//! the portable build (`--no-default-features`, or another architecture) has no twin to test
//! and compiles none of them.
#![cfg(all(target_arch = "x86_64", feature = "simd"))]

mod common;

use common::*;
use persp_core::simd::Avx2;
use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, Wrap, sample, texture_fragments, texture_fragments_into};
use persp_core::*;

fn needs_avx2() {
    Avx2::detect().expect("this test needs a CPU with AVX2: it compares the AVX2 paths with the portable ones");
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// A scene for every kernel: a soup of triangles of mixed sizes (narrow pieces, general tiles)
/// in the image's left half, over a receding ground plane the near plane clips (sole-piece
/// tiles, long runs, affine pieces) in its lower half, and the empty upper right quarter.
fn scene(aspect: f64) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let (mut pos, mut tri) = random_soup(&mut Rng::new(11), 600, aspect);
    for p in &mut pos {
        p[0] = (p[0] - p[3]) / 2.0; // x_ndc -> (x_ndc - 1) / 2
    }
    let first = pos.len() as u32;
    pos.extend([[-2.0, -1.0, -1.5, 0.5], [2.0, -1.0, -1.5, 0.5], [60.0, 0.2, 59.0, 60.0], [-60.0, 0.2, 59.0, 60.0]]);
    tri.extend([[first, first + 1, first + 2], [first, first + 2, first + 3]]);
    (pos, tri)
}

fn rasterized(res: Resolution) -> (Vec<[f32; 4]>, Vec<[u32; 3]>, Fragments) {
    let (pos, tri) = scene(res.width() as f64 / res.height() as f64);
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions { threads: Some(2), simd: false, ..Default::default() })
        .unwrap();
    assert!(frags.tri_id.contains(&-1) && frags.tri_id.iter().filter(|&&t| t >= 0).count() > res.pixels() / 3);
    (pos, tri, frags)
}

#[test]
fn rasterize_avx2_matches_portable() {
    needs_avx2();
    for (h, w) in [(200, 320), (97, 250)] {
        let res = Resolution::new(h, w).unwrap();
        let (pos, tri, portable) = rasterized(res);
        let mesh = ClipMesh::new(&pos, &tri).unwrap();
        let opts = RasterOptions { threads: Some(2), simd: true, ..Default::default() };
        let vector = rasterize(&mesh, res, &opts).unwrap();
        assert!(bytes(&vector) == bytes(&portable), "{h}x{w}: fresh G-buffer differs");
        // Reused buffers: streaming stores, in this CPU's pattern.
        let mut reused = vector.clone();
        reused.tri_id.fill(7);
        reused.depth.fill(f32::NAN);
        let (out, triangles) = reused.split_mut();
        rasterize_into(&mesh, res, &opts, out, triangles).unwrap();
        assert!(bytes(&reused) == bytes(&portable), "{h}x{w}: reused G-buffer differs");
    }
}

#[test]
fn interpolate_avx2_matches_portable() {
    needs_avx2();
    let res = Resolution::new(120, 196).unwrap();
    let (pos, tri, frags) = rasterized(res);
    for c in 1..=5 {
        let values: Vec<f32> = (0..pos.len() * c).map(|i| (i as f32 * 0.37).sin() * 10.0).collect();
        let attr = Attributes::new(&values, c).unwrap();
        for mode in [InterpMode::Perspective, InterpMode::Affine, InterpMode::Flat] {
            let portable = interpolate(frags.view(), &tri, attr, mode, Execution { threads: Some(2), simd: false }).unwrap();
            let vector = interpolate(frags.view(), &tri, attr, mode, Execution { threads: Some(2), simd: true }).unwrap();
            assert!(same_bits(&vector, &portable), "{c} channels, {mode:?}: fresh output differs");
            let mut reused = vec![f32::NAN; portable.len()];
            interpolate_into(frags.view(), &tri, attr, mode, Execution { threads: Some(2), simd: true }, &mut reused).unwrap();
            assert!(same_bits(&reused, &portable), "{c} channels, {mode:?}: reused output differs");
        }
    }
}

#[test]
fn texturing_avx2_matches_portable() {
    needs_avx2();
    let res = Resolution::new(90, 128).unwrap();
    let (pos, tri, frags) = rasterized(res);
    let uv: Vec<[f32; 2]> = pos.iter().map(|p| [p[0] * 3.0 / p[3].max(0.1), p[1] * 5.0 + p[2]]).collect();
    // RGBA with power-of-two sides (the eight-sample reads) and sides of any length, and RGB.
    for (c, (tw, th)) in [(4, (64, 32)), (4, (29, 31)), (3, (64, 32))] {
        let texels: Vec<u8> = (0..tw * th * c).map(|i| (i * 37 % 256) as u8).collect();
        let tex = Texture::from_u8(&texels, tw, th, c, ColorSpace::Srgb).unwrap();
        for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
            for wrap in [[Wrap::Repeat; 2], [Wrap::Mirror, Wrap::Repeat], [Wrap::ClampToEdge; 2]] {
                let sampler = Sampler { filter, wrap, ..Default::default() };
                let what = format!("{c} channels {tw}x{th}, {filter:?} {wrap:?}");
                let run = |simd: bool| texture_fragments(&tex, frags.view(), &tri, &uv, &sampler, Execution { threads: Some(2), simd });
                let portable = run(false).unwrap();
                assert!(same_bits(&run(true).unwrap(), &portable), "{what}: texture_fragments differs");
                let mut reused = vec![f32::NAN; portable.len()];
                texture_fragments_into(&tex, frags.view(), &tri, &uv, &sampler, Execution { threads: Some(2), simd: true }, &mut reused)
                    .unwrap();
                assert!(same_bits(&reused, &portable), "{what}: texture_fragments_into differs");
                // Free-standing coordinates, with derivatives from neighbours.
                let dx: Vec<[f32; 2]> = uv.iter().map(|t| [t[1] * 0.01, 0.02]).collect();
                let dy: Vec<[f32; 2]> = uv.iter().map(|t| [0.03, t[0] * -0.01]).collect();
                let points = |simd: bool| sample(&tex, &uv, Some((&dx, &dy)), &sampler, Execution { threads: Some(1), simd }).unwrap();
                assert!(same_bits(&points(true), &points(false)), "{what}: sample differs");
            }
        }
    }
}
