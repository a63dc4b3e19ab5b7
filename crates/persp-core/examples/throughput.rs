//! Rough throughput of the core pipeline on the benchmark's scene shapes, 1 and 2 threads:
//! `cargo run --release -p persp-core --example throughput`. (The side-by-side comparison with
//! llvmpipe is `scripts/bench.sh`.)

use std::time::Instant;

use persp_core::*;

/// A sphere of `rings x segments x 2` triangles in front of the camera, in clip space.
fn sphere(rings: usize, segments: usize, aspect: f64) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..=segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let (x, y, z) = (theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin() - 3.0);
            let f = 1.0 / 30f64.to_radians().tan();
            let (near, far) = (0.1, 100.0);
            pos.push([
                (f / aspect * x) as f32,
                (f * y) as f32,
                ((far + near) / (near - far) * z + 2.0 * far * near / (near - far)) as f32,
                -z as f32,
            ]);
        }
    }
    let mut tri = Vec::new();
    let stride = (segments + 1) as u32;
    for i in 0..rings as u32 {
        for j in 0..segments as u32 {
            let a = i * stride + j;
            tri.push([a, a + stride, a + stride + 1]);
            tri.push([a, a + stride + 1, a + 1]);
        }
    }
    (pos, tri)
}

fn time(name: &str, pos: &[[f32; 4]], tri: &[[u32; 3]], res: Resolution, cull: CullMode, attrs: usize) {
    let mesh = ClipMesh::new(pos, tri).unwrap();
    let attr: Vec<f32> = (0..pos.len() * attrs).map(|i| i as f32).collect();
    let mut line = format!("{name:<28}");
    for threads in [1, 2] {
        let opts = RasterOptions { cull, threads: Some(threads), simd: true };
        let mut frags = rasterize(&mesh, res, &opts).unwrap();
        let mut best = f64::INFINITY;
        let mut best_reuse = f64::INFINITY;
        for _ in 0..std::env::var("FRAMES").map_or(5, |v| v.parse().unwrap()) {
            let t0 = Instant::now();
            let fresh = rasterize(&mesh, res, &opts).unwrap();
            if attrs > 0 {
                interpolate(fresh.view(), tri, Attributes::new(&attr, attrs).unwrap(), InterpMode::Perspective, Some(threads)).unwrap();
            }
            best = best.min(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            let (out, triangles) = frags.split_mut();
            rasterize_into(&mesh, res, &opts, out, triangles).unwrap();
            best_reuse = best_reuse.min(t0.elapsed().as_secs_f64());
        }
        line += &format!(
            "  {threads}T: {:7.2} ms fresh, {:7.2} ms reused ({:6.1} Mtri/s, {:6.1} Mpx/s)",
            best * 1e3,
            best_reuse * 1e3,
            tri.len() as f64 / best_reuse / 1e6,
            res.pixels() as f64 / best_reuse / 1e6
        );
    }
    println!("{line}");
}

fn main() {
    // Optional filter: `throughput S2` runs only the scenes whose name starts with it.
    let only = std::env::args().nth(1).unwrap_or_default();
    let time = |name: &str, pos: &[[f32; 4]], tri: &[[u32; 3]], res, cull, attrs| {
        if name.starts_with(&only) {
            time(name, pos, tri, res, cull, attrs)
        }
    };
    let full = |aspect: f64| -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
        let _ = aspect;
        let pos = vec![[-1.0, -1.0, 0.1, 1.0], [1.0, -1.0, 0.2, 1.0], [1.0, 1.0, 0.3, 1.0], [-1.0, 1.0, 0.2, 1.0]];
        (pos, vec![[0, 1, 2], [0, 2, 3]])
    };
    if "floor".starts_with(&only) || only.is_empty() {
        // The memory-write floor for the 4K G-buffer's 24 bytes a pixel, pre-faulted.
        let mut buf = vec![1u8; 3840 * 2160 * 24];
        for threads in [1, 2] {
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t0 = Instant::now();
                threads::parallel_fill(&mut buf, 7, threads).unwrap();
                best = best.min(t0.elapsed().as_secs_f64());
            }
            println!(
                "floor: {} MB streaming write, {threads}T: {:.2} ms ({:.1} GB/s)",
                buf.len() / 1_000_000,
                best * 1e3,
                buf.len() as f64 / best / 1e9
            );
        }
    }
    let (pos, tri) = full(16.0 / 9.0);
    time("S1 fill 3840x2160 (+4 attr)", &pos, &tri, Resolution::new(2160, 3840).unwrap(), CullMode::None, 4);
    time("S1 fill 3840x2160 (gbuf)", &pos, &tri, Resolution::new(2160, 3840).unwrap(), CullMode::None, 0);
    let (pos, tri) = sphere(500, 1000, 16.0 / 9.0);
    let res = Resolution::new(1080, 1920).unwrap();
    time("S2 sphere 1M tri", &pos, &tri, res, CullMode::None, 0);
    time("S2 sphere 1M tri cull back", &pos, &tri, res, CullMode::Back, 0);
}
