//! Rendered pixels against an analytic ray cast (f64) of simple scenes.

use persp_core::Resolution;
use persp_io::glam::DVec3;
use persp_io::shade::{AMBIENT, color::viridis};
use persp_io::*;

const FOV: f64 = 60.0;
const EYE: DVec3 = DVec3::new(0.0, 0.0, 3.0);
const N: usize = 48;

/// A square `[-s, s]^2` in the plane through the origin with unit normal `(0, sin a, cos a)`,
/// uv from its corners (0, 0) to (1, 1).
fn tilted_square(s: f32, a: f32) -> (Mesh, DVec3) {
    let (sa, ca) = (a.sin(), a.cos());
    let p = |x: f32, y: f32| [x, y * ca, -y * sa];
    let mesh = Mesh::new(MeshData {
        positions: vec![p(-s, -s), p(s, -s), p(s, s), p(-s, s)],
        uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    })
    .unwrap();
    (mesh, DVec3::new(0.0, sa as f64, ca as f64))
}

fn camera() -> Camera {
    Camera::look_at(EYE, DVec3::ZERO, DVec3::Y, Projection::perspective(FOV, 0.5, 10.0).unwrap()).unwrap()
}

/// The f64 ray through pixel (r, c)'s center and its hit on the plane through 0 with normal n.
fn hit(r: usize, c: usize, n: DVec3) -> (DVec3, DVec3) {
    let t = (0.5 * FOV.to_radians()).tan();
    let (x, y) = (2.0 * (c as f64 + 0.5) / N as f64 - 1.0, 1.0 - 2.0 * (r as f64 + 0.5) / N as f64);
    let dir = DVec3::new(x * t, y * t, -1.0).normalize();
    let s = -EYE.dot(n) / dir.dot(n);
    (EYE + s * dir, dir)
}

/// Renders without antialiasing: these tests compare pixel centres with the ray cast, and
/// antialiasing blends the pixels next to silhouettes (`antialiased_coverage_is_the_exact_area`).
fn run(mesh: &Mesh, opts: RenderOptions) -> Rendered {
    render(mesh, &camera(), Resolution::new(N as i64, N as i64).unwrap(), &RenderOptions { antialias: false, ..opts }).unwrap()
}

fn f32s(a: &Array) -> &[f32] {
    match a.data() {
        ArrayData::F32(v) => v,
        _ => panic!("{} is not f32", a.name()),
    }
}

fn plane(rendered: &Rendered, name: &str) -> Vec<f32> {
    f32s(rendered.gbuffer.iter().find(|a| a.name() == name).unwrap()).to_vec()
}

/// The sRGB encoding of linear light `x` (IEC 61966-2-1), the reference for the lit shades'
/// output (`docs/conventions.md`, colour).
fn srgb(x: f64) -> f64 {
    if x <= 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// Pixels whose centers are well inside the square (away from its edges by `margin` in uv).
fn inside(n: DVec3, a: f32, margin: f64) -> Vec<(usize, usize, DVec3, DVec3)> {
    let mut out = Vec::new();
    for r in 0..N {
        for c in 0..N {
            let (p, dir) = hit(r, c, n);
            let v = p.y / (a as f64).cos();
            if p.x.abs() < 1.0 - margin && v.abs() < 1.0 - margin {
                out.push((r, c, p, dir));
            }
        }
    }
    out
}

#[test]
fn lambert_matches_the_ray_cast() {
    let a = 0.6f32;
    let (mesh, n) = tilted_square(1.0, a);
    let out = run(&mesh, RenderOptions::default());
    let img = f32s(&out.image);
    let pixels = inside(n, a, 0.02);
    assert!(pixels.len() > 300);
    for (r, c, _, dir) in pixels {
        // Linear-light shading of the linear diffuse 0.8, sRGB-encoded.
        let ndl = n.dot(-dir).abs();
        let want = srgb(0.8 * (AMBIENT as f64 + (1.0 - AMBIENT as f64) * ndl)) as f32;
        let got = &img[(r * N + c) * 3..][..3];
        assert!(got.iter().all(|g| (g - want).abs() < 1e-4), "({r}, {c}): {got:?} vs {want}");
    }
    assert_eq!(&img[..3], &[1.0, 1.0, 1.0], "corner pixel is the white background");
}

#[test]
fn gbuffer_positions_depth_and_uv_match_the_ray_cast() {
    let a = 0.6f32;
    let (mesh, n) = tilted_square(1.0, a);
    let out = run(&mesh, RenderOptions { shade: Shade::Uv, ..Default::default() });
    let (pos, vd, uv, w) = (plane(&out, "position"), plane(&out, "view_depth"), plane(&out, "uv"), plane(&out, "w"));
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (r, c, p, _) in inside(n, a, 0.02) {
        let i = r * N + c;
        for k in 0..3 {
            assert!((pos[3 * i + k] as f64 - p[k]).abs() < 1e-5, "position ({r}, {c})");
        }
        let depth = EYE.z - p.z; // the camera looks down -z
        assert!((vd[i] as f64 - depth).abs() < 1e-5 && (w[i] as f64 - depth).abs() < 1e-5, "depth ({r}, {c})");
        let (u, v) = ((p.x + 1.0) / 2.0, (p.y / (a as f64).cos() + 1.0) / 2.0);
        assert!((uv[2 * i] as f64 - u).abs() < 1e-5 && (uv[2 * i + 1] as f64 - v).abs() < 1e-5, "uv ({r}, {c})");
        (lo, hi) = (lo.min(depth), hi.max(depth));
    }
    let (near, far) = out.depth_range.unwrap();
    assert!(near as f64 <= lo + 1e-5 && far as f64 >= hi - 1e-5);
}

#[test]
fn depth_colors_follow_the_range_and_gray_is_one_channel() {
    let (mesh, n) = tilted_square(1.0, 0.6);
    let out = run(&mesh, RenderOptions { shade: Shade::Depth, legend: false, ..Default::default() });
    let (near, far) = out.depth_range.unwrap();
    let img = f32s(&out.image);
    for (r, c, p, _) in inside(n, 0.6, 0.02) {
        let t = ((EYE.z - p.z) as f32 - near) / (far - near);
        let want = viridis(1.0 - t);
        let got = &img[(r * N + c) * 3..][..3];
        assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-3), "({r}, {c})");
    }
    let gray = run(
        &mesh,
        RenderOptions { shade: Shade::Depth, colormap: Colormap::Gray, background: Background::Transparent, ..Default::default() },
    );
    assert_eq!(gray.image.shape(), &[N, N, 2]);
}

#[test]
fn texture_nearest_reads_the_texel_at_the_ray_cast_uv() {
    let a = 0.3f32;
    let (mesh, n) = tilted_square(1.0, a);
    let mut data = mesh.into_data();
    // 4 x 4 texels with distinct colors.
    let texels: Vec<[u8; 4]> = (0..16u8).map(|i| [i * 16, 255 - i * 16, (i % 4) * 60, 255]).collect();
    let tex = Texture { width: 4, height: 4, texels: texels.clone() };
    data.materials = vec![Material { diffuse: [1.0; 4], texture: Some(tex.into()), ..Default::default() }];
    let mesh = Mesh::new(data).unwrap();
    let out = run(&mesh, RenderOptions { shade: Shade::Albedo, filter: Filter::Nearest, ..Default::default() });
    let img = f32s(&out.image);
    let mut checked = 0;
    for (r, c, p, _) in inside(n, a, 0.0) {
        let (u, v) = ((p.x + 1.0) / 2.0, (p.y / (a as f64).cos() + 1.0) / 2.0);
        // uv's origin is the texture's top-left: v = 0 (the square's bottom edge) is texel row 0.
        let (x, y) = (u * 4.0, v * 4.0);
        if (x - x.round()).abs() < 0.01 || (y - y.round()).abs() < 0.01 {
            continue; // too close to a texel edge to call
        }
        let want = texels[y.floor() as usize * 4 + x.floor() as usize];
        // sRGB-decoded, shaded with diffuse 1, encoded again: the texel as stored.
        let got = &img[(r * N + c) * 3..][..3];
        assert!(got.iter().zip(want).all(|(g, w)| (g - w as f32 / 255.0).abs() < 1e-5), "({r}, {c}): {got:?} vs {want:?}");
        checked += 1;
    }
    assert!(checked > 300);
}

#[test]
fn transparent_background_has_coverage_alpha() {
    let (mesh, _) = tilted_square(0.5, 0.0);
    let out = run(&mesh, RenderOptions { background: Background::Transparent, shade: Shade::Normals, ..Default::default() });
    assert_eq!(out.image.shape(), &[N, N, 4]);
    let img = f32s(&out.image);
    let ids = match out.gbuffer[0].data() {
        ArrayData::I32(v) => v.clone(),
        _ => unreachable!(),
    };
    for p in 0..N * N {
        assert_eq!(img[4 * p + 3], if ids[p] >= 0 { 1.0 } else { 0.0 });
        if ids[p] >= 0 {
            // Normal (0, 0, 1) maps to (0.5, 0.5, 1).
            assert_eq!(&img[4 * p..4 * p + 3], &[0.5, 0.5, 1.0]);
        }
    }
}

#[test]
fn uv_shading_without_uvs_is_an_error() {
    let (mesh, _) = tilted_square(1.0, 0.0);
    let mut data = mesh.into_data();
    data.uvs = None;
    let mesh = Mesh::new(data).unwrap();
    let e = render(&mesh, &camera(), Resolution::new(8, 8).unwrap(), &RenderOptions { shade: Shade::Uv, ..Default::default() });
    assert!(e.unwrap_err().to_string().contains("\"uv\" needs texture coordinates"));
}

#[test]
fn the_wireframe_follows_the_edges_and_only_them() {
    // A square facing the camera (a = 0): its outline and diagonal, projected here with the same
    // pinhole formula as `hit`, are the only places the wireframe may paint.
    let (mesh, _) = tilted_square(1.0, 0.0);
    let red = [1.0, 0.0, 0.0];
    let plain = run(&mesh, RenderOptions { shade: Shade::Albedo, ..Default::default() });
    let wired = run(&mesh, RenderOptions { shade: Shade::Albedo, wireframe: Some(red), ..Default::default() });
    let (a, b) = (f32s(&plain.image), f32s(&wired.image));
    let c = plain.image.shape()[2];
    let t = (0.5 * FOV.to_radians()).tan();
    let to_px = |x: f64, y: f64| {
        let (nx, ny) = (x / (EYE.z * t), y / (EYE.z * t));
        ((nx + 1.0) * N as f64 / 2.0, (1.0 - ny) * N as f64 / 2.0)
    };
    let corners = [to_px(-1.0, -1.0), to_px(1.0, -1.0), to_px(1.0, 1.0), to_px(-1.0, 1.0)];
    let edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)];
    let dist = |p: (f64, f64), (i, j): (usize, usize)| {
        let (q0, q1) = (corners[i], corners[j]);
        let (dx, dy) = (q1.0 - q0.0, q1.1 - q0.1);
        let s = (((p.0 - q0.0) * dx + (p.1 - q0.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        ((p.0 - q0.0 - s * dx).powi(2) + (p.1 - q0.1 - s * dy).powi(2)).sqrt()
    };
    let mut painted = 0;
    for p in 0..N * N {
        let (wa, wb) = (&a[p * c..p * c + 3], &b[p * c..p * c + 3]);
        if wb == red && wa != red {
            painted += 1;
            let center = ((p % N) as f64 + 0.5, (p / N) as f64 + 0.5);
            let near = edges.iter().map(|&e| dist(center, e)).fold(f64::INFINITY, f64::min);
            assert!(near <= 1.0, "pixel {p} painted {near:.2} px from every edge");
        } else {
            assert_eq!(wa, wb, "pixel {p} changed but not to the wire color");
        }
    }
    // The outline and the diagonal are each at least as many pixels as they are long.
    let side = corners[1].0 - corners[0].0;
    assert!(painted as f64 >= 3.0 * side, "only {painted} wire pixels for sides of {side:.1} px");
}

#[test]
fn textured_albedo_is_mip_mapped_when_minified() {
    // A 256 x 256 one-texel checker tiled 4 times over the square: about 20 texels per pixel at
    // this size. Trilinear sampling (the default) must average it to its mean in linear light
    // (the texels are sRGB-decoded first), 0.5, shown sRGB-encoded; nearest aliases to pure black
    // and white. The reference is that mean, known in closed form.
    let n = 256usize;
    let texels = (0..n * n).map(|i| if (i % n + i / n).is_multiple_of(2) { [255u8; 4] } else { [0, 0, 0, 255] }).collect();
    let texture = std::sync::Arc::new(Texture { width: n as u32, height: n as u32, texels });
    let (square, _) = tilted_square(1.0, 0.0);
    let data = MeshData {
        positions: square.positions().to_vec(),
        uvs: Some(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]),
        triangles: square.triangles().to_vec(),
        materials: vec![Material { diffuse: [1.0; 4], texture: Some(texture), ..Material::default() }],
        ..Default::default()
    };
    let mesh = Mesh::new(data).unwrap();
    let gray = |filter: Filter| {
        let out = run(&mesh, RenderOptions { shade: Shade::Albedo, filter, ..Default::default() });
        let ids = match out.gbuffer.iter().find(|a| a.name() == "tri_id").unwrap().data() {
            ArrayData::I32(v) => v.clone(),
            _ => unreachable!(),
        };
        let img = f32s(&out.image).to_vec();
        let c = out.image.shape()[2];
        ids.iter().enumerate().filter(|(_, t)| **t >= 0).map(|(p, _)| img[p * c]).collect::<Vec<f32>>()
    };
    let trilinear = gray(Filter::Trilinear);
    assert!(trilinear.len() > 200);
    let mean = srgb(0.5) as f32;
    let worst = trilinear.iter().map(|v| (v - mean).abs()).fold(0.0, f32::max);
    assert!(worst < 0.05, "trilinear should average the checker to srgb(0.5) = {mean}, off by {worst}");
    let nearest = gray(Filter::Nearest);
    assert!(nearest.iter().all(|&v| v == 0.0 || v == 1.0), "nearest reads single texels");
}

/// The image-sum identity of analytic antialiasing: over a transparent background, the sum of
/// the antialiased coverage alpha is the square's exact projected area (its four corners
/// projected in f64, the shoelace formula), far closer than the count of covered pixels.
#[test]
fn antialiased_coverage_is_the_exact_area() {
    let (mesh, _) = tilted_square(0.7, 0.5);
    let res = Resolution::new(N as i64, N as i64).unwrap();
    let opts = RenderOptions { shade: Shade::Normals, background: Background::Transparent, ..Default::default() };
    assert!(opts.antialias, "images are antialiased by default");
    let coverage = |opts: &RenderOptions| -> f64 {
        let out = render(&mesh, &camera(), res, opts).unwrap();
        f32s(&out.image).chunks_exact(4).map(|px| px[3] as f64).sum()
    };
    let cam = camera();
    let m = cam.clip_from_world(Some(res)).unwrap();
    let corners: Vec<(f64, f64)> = mesh
        .positions()
        .iter()
        .map(|p| {
            let c = m * persp_io::glam::DVec4::new(p[0] as f64, p[1] as f64, p[2] as f64, 1.0);
            ((c.x / c.w + 1.0) * N as f64 / 2.0, (1.0 - c.y / c.w) * N as f64 / 2.0)
        })
        .collect();
    let area = 0.5 * (0..4).map(|i| corners[i].0 * corners[(i + 1) % 4].1 - corners[(i + 1) % 4].0 * corners[i].1).sum::<f64>().abs();
    let smooth = coverage(&opts);
    let aliased = coverage(&RenderOptions { antialias: false, ..opts });
    assert!((smooth - area).abs() < 0.002 * area, "antialiased {smooth} vs exact {area}");
    assert!((smooth - area).abs() < 0.5 * (aliased - area).abs(), "antialiased {smooth}, aliased {aliased}, exact {area}");
}
