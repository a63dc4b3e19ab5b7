//! Times a textured 1920 x 1080 ground plane: rasterize, interpolate the texture coordinates
//! with their analytic derivatives, and sample a 1024 x 1024 RGBA sRGB texture, trilinear and
//! anisotropic (16x), on 1 and 2 threads; then the same sampling straight from the G-buffer
//! (`texture_fragments`, fresh and into a reused buffer). Wall time: best of 7 runs each (the least disturbed by
//! other load); CPU time: the process's user + system time over the 7 runs divided by 7 (Linux
//! `/proc/self/stat`, 10 ms ticks), which other processes on a shared machine do not inflate.
//!
//! `cargo run --release -p persp-core --example texture_bench`

use std::time::Instant;

use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, sample, texture_fragments, texture_fragments_into};
use persp_core::{Attributes, ClipMesh, InterpMode, RasterOptions, Resolution, interpolate_with_derivatives, rasterize};

const RUNS: usize = 7;

/// Best wall time and mean CPU time (if readable) of `RUNS` runs, in ms.
fn time(mut f: impl FnMut()) -> (f64, Option<f64>) {
    let cpu0 = cpu_seconds();
    let best = (0..RUNS)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .min()
        .expect("at least one run");
    let cpu = cpu0.zip(cpu_seconds()).map(|(a, b)| (b - a) / RUNS as f64 * 1e3);
    (best.as_secs_f64() * 1e3, cpu)
}

/// User + system CPU seconds of this process so far (Linux; clock ticks of 1/100 s).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn ms(t: (f64, Option<f64>)) -> String {
    match t.1 {
        Some(cpu) => format!("{:.1} ms (cpu {cpu:.0} ms)", t.0),
        None => format!("{:.1} ms", t.0),
    }
}

/// Clip space of a camera-space point (camera at the origin looking down -z, 60 degrees vertical
/// field of view, near 0.1, far 1000).
fn project(p: [f64; 3], aspect: f64) -> [f32; 4] {
    let (near, far, f) = (0.1, 1000.0, 1.0 / 30f64.to_radians().tan());
    let z = (far + near) / (near - far) * p[2] + 2.0 * far * near / (near - far);
    [(f / aspect * p[0]) as f32, (f * p[1]) as f32, z as f32, -p[2] as f32]
}

fn main() -> persp_core::Result<()> {
    let (w, h) = (1920, 1080);
    let res = Resolution::new(h, w)?;
    let aspect = w as f64 / h as f64;
    // A ground plane 1.7 units below the eye, from under the camera to 500 units away.
    let corners = [[-400.0, -1.7, 0.5], [400.0, -1.7, 0.5], [400.0, -1.7, -500.0], [-400.0, -1.7, -500.0]];
    let pos: Vec<[f32; 4]> = corners.iter().map(|&p| project(p, aspect)).collect();
    let tri = [[0u32, 1, 2], [0, 2, 3]];
    let uv: Vec<f32> = corners.iter().flat_map(|p| [(p[0] / 4.0) as f32, (p[2] / 4.0) as f32]).collect();
    let side = 1024;
    let texels: Vec<u8> = (0..side * side)
        .flat_map(|i| {
            let (r, c) = (i / side, i % side);
            let v = if (r / 64 + c / 64) % 2 == 0 { 220 } else { 40 };
            [v, (r % 256) as u8, (c % 256) as u8, 255]
        })
        .collect();
    let t = Instant::now();
    let tex = Texture::from_u8(&texels, side, side, 4, ColorSpace::Srgb)?;
    println!("texture 1024x1024 RGBA sRGB + mip chain ({} levels): {:.1} ms", tex.levels().len(), t.elapsed().as_secs_f64() * 1e3);
    for threads in [1, 2] {
        let opts = RasterOptions { threads: Some(threads), ..Default::default() };
        let mesh = ClipMesh::new(&pos, &tri)?;
        let frags = rasterize(&mesh, res, &opts)?;
        let covered = frags.tri_id.iter().filter(|&&t| t >= 0).count();
        let t_raster = time(|| drop(rasterize(&mesh, res, &opts).unwrap()));
        let attr = Attributes::new(&uv, 2)?;
        let run = || interpolate_with_derivatives(frags.view(), &tri, attr, InterpMode::Perspective, Some(threads));
        let out = run()?;
        let t_interp = time(|| drop(run().unwrap()));
        let pairs = |v: &[f32]| v.as_chunks::<2>().0.to_vec();
        let (uv_px, dx, dy) = (pairs(&out.values), pairs(&out.d_dx), pairs(&out.d_dy));
        println!(
            "{threads} thread(s): rasterize {}, uv + derivatives {} ({covered} of {} pixels on the plane)",
            ms(t_raster),
            ms(t_interp),
            res.pixels()
        );
        for filter in [Filter::Trilinear, Filter::Anisotropic] {
            let sampler = Sampler { filter, ..Default::default() };
            let t_sample = time(|| drop(sample(&tex, &uv_px, Some((&dx, &dy)), &sampler, Some(threads)).unwrap()));
            println!("  sample {filter:?}: {}; frame {:.1} ms", ms(t_sample), t_raster.0 + t_interp.0 + t_sample.0);
            let fused = || texture_fragments(&tex, frags.view(), &tri, uv.as_chunks::<2>().0, &sampler, Some(threads));
            let t_fused = time(|| drop(fused().unwrap()));
            let mut out = fused()?;
            let t_into = time(|| {
                texture_fragments_into(&tex, frags.view(), &tri, uv.as_chunks::<2>().0, &sampler, Some(threads), &mut out).unwrap()
            });
            println!(
                "  texture_fragments {filter:?} (uv, derivatives and sampling in one pass): {}, into a reused buffer {}; frame {:.1} ms",
                ms(t_fused),
                ms(t_into),
                t_raster.0 + t_into.0
            );
        }
    }
    Ok(())
}
