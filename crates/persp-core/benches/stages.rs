//! criterion benches of the hot stages, for a developer's loop (`cargo bench -p persp-core`):
//! setup-bound (many tiny triangles), coverage-and-resolve-bound (two full-screen triangles at
//! depth), interpolation per pixel, and trilinear texturing straight from the G-buffer (a
//! ground plane to the horizon, as S4). The side-by-side comparison with llvmpipe is
//! `scripts/bench.sh`.

use criterion::{Criterion, criterion_group, criterion_main};
use persp_core::texture::{ColorSpace, Sampler, Texture, texture_fragments_into};
use persp_core::*;

/// A grid of `n x n` quads (2 n^2 triangles) filling the view, tilted in depth.
fn grid(n: usize) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let (x, y) = (2.0 * j as f32 / n as f32 - 1.0, 2.0 * i as f32 / n as f32 - 1.0);
            let w = 1.0 + 0.5 * (x + y + 2.0);
            pos.push([x * w, y * w, 0.3 * w, w]);
        }
    }
    let s = (n + 1) as u32;
    let tri = (0..n as u32)
        .flat_map(|i| {
            (0..n as u32)
                .flat_map(move |j| [[i * s + j, i * s + j + 1, (i + 1) * s + j + 1], [i * s + j, (i + 1) * s + j + 1, (i + 1) * s + j]])
        })
        .collect();
    (pos, tri)
}

fn stages(c: &mut Criterion) {
    let res = Resolution::new(1080, 1920).unwrap();
    let opts = RasterOptions { threads: Some(1), ..Default::default() };
    let mut group = c.benchmark_group("stages");
    group.sample_size(10);

    // Setup per triangle: 500k triangles of ~4 pixels.
    let (pos, tri) = grid(500);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let mut frags = rasterize(&mesh, res, &opts).unwrap();
    group.bench_function("setup-bound: 500k triangles, 1080p", |b| {
        b.iter(|| {
            let (out, triangles) = frags.split_mut();
            rasterize_into(&mesh, res, &opts, out, triangles).unwrap()
        })
    });

    // Coverage and resolve per tile: two full-screen triangles.
    let (pos, tri) = grid(1);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let mut frags = rasterize(&mesh, res, &opts).unwrap();
    group.bench_function("coverage+resolve: 2 full-screen triangles, 1080p", |b| {
        b.iter(|| {
            let (out, triangles) = frags.split_mut();
            rasterize_into(&mesh, res, &opts, out, triangles).unwrap()
        })
    });

    // Interpolation per pixel: 4 channels.
    let attr: Vec<f32> = (0..pos.len() * 4).map(|i| i as f32).collect();
    let attr = Attributes::new(&attr, 4).unwrap();
    let mut out = vec![0.0; res.pixels() * 4];
    group.bench_function("interpolate: 4 channels, 1080p", |b| {
        b.iter(|| interpolate_into(frags.view(), &tri, attr, InterpMode::Perspective, Some(1), &mut out).unwrap())
    });

    // Texturing per pixel: a plane from the bottom edge to the horizon over the lower half, uv
    // repeating 40 times along it, a 1024 x 1024 RGBA checker (every level of detail).
    let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [400.0, 0.02, 0.999, 400.0], [-400.0, 0.02, 0.999, 400.0]];
    let tri = [[0u32, 1, 2], [0, 2, 3]];
    let uv = [[0.0, 0.0], [4.0, 0.0], [4.0, 40.0], [0.0, 40.0]];
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let frags = rasterize(&mesh, res, &opts).unwrap();
    let texels: Vec<u8> =
        (0..1024 * 1024).flat_map(|i| if (i % 1024 / 64 + i / 1024 / 64) % 2 == 0 { [230u8; 4] } else { [20; 4] }).collect();
    let tex = Texture::from_u8(&texels, 1024, 1024, 4, ColorSpace::Srgb).unwrap();
    let mut out = vec![0.0; res.pixels() * 4];
    group.bench_function("texture_fragments: trilinear RGBA 1024^2, ground plane, 1080p", |b| {
        b.iter(|| texture_fragments_into(&tex, frags.view(), &tri, &uv, &Sampler::default(), Some(1), &mut out).unwrap())
    });
    group.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
