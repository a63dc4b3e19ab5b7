//! Lines and triangles in one G-buffer: drawing over a triangle raster with a depth bias,
//! wireframes, interpolation over the mixed buffer, determinism and errors.

mod common;
mod lines_common;

use common::{Rng, bytes, project};
use lines_common::*;
use persp_core::lines::*;
use persp_core::*;

fn opts1() -> RasterOptions {
    RasterOptions { threads: Some(2), ..Default::default() }
}

/// Clip-space positions, triangles and camera-space positions.
type Grid = (Vec<[f32; 4]>, Vec<[u32; 3]>, Vec<[f64; 3]>);

/// A plane tilted away from the camera (from z = -2 at the bottom to z = -12 at the top) as a
/// grid of `n x n` quads, projected.
fn tilted_grid(n: u32, aspect: f64) -> Grid {
    let mut cam = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            cam.push([-3.0 + 6.0 * u + 0.7 * v, -1.5 + 2.5 * v, -2.0 - 10.0 * v]);
        }
    }
    let pos = cam.iter().map(|&p| project(p, aspect, 0.5, 50.0)).collect();
    let mut tri = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let v = j * (n + 1) + i;
            tri.push([v, v + 1, v + n + 2]);
            tri.push([v, v + n + 2, v + n + 1]);
        }
    }
    (pos, tri, cam)
}

#[test]
fn segments_on_a_surface_show_through_with_a_bias_and_hide_behind_it() {
    let res = Resolution::new(120, 160).unwrap();
    let (mut pos, tri, cam) = tilted_grid(1, 160.0 / 120.0);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let base = rasterize(&mesh, res, &opts1()).unwrap();
    // Segments on the surface (clip-space interpolation of its corners stays on it), and one a
    // little behind it.
    let on = |u: f64, v: f64| {
        let p = [0, 1, 2].map(|k| cam[0][k] + u * (cam[1][k] - cam[0][k]) + v * (cam[2][k] - cam[0][k]));
        project(p, 160.0 / 120.0, 0.5, 50.0)
    };
    let first = pos.len() as u32;
    pos.extend([on(0.1, 0.2), on(0.9, 0.7), on(0.2, 0.9), on(0.8, 0.1)]);
    let mut behind = on(0.3, 0.5);
    let mut behind_end = on(0.7, 0.5);
    for p in [&mut behind, &mut behind_end] {
        p[2] += 0.05 * p[3]; // z/w + 0.05: farther
    }
    pos.extend([behind, behind_end]);
    let seg = [[first, first + 1], [first + 2, first + 3], [first + 4, first + 5]];
    let segs = ClipSegments::new(&pos, &seg).unwrap();
    let alone = rasterize_lines(&segs, res, &LineOptions::default()).unwrap();

    let draw = |bias: f64| {
        let mut frags = base.clone();
        let (gbuf, prims) = frags.split_mut();
        rasterize_lines_over(&segs, res, &LineOptions { depth_bias: bias, ..Default::default() }, gbuf, prims).unwrap();
        frags
    };
    // Without a bias a segment on the surface loses wherever the surface is nearer at the pixel
    // center than at the segment point (half the pixels, roughly).
    let unbiased = draw(0.0);
    let shown = |f: &Fragments, s: i32| pixels_of(&f.tri_id, res, 2 + s).len();
    let on_surface = [0, 1].map(|s| pixels_of(&alone.tri_id, res, s).len());
    assert!(shown(&unbiased, 0) < on_surface[0] && shown(&unbiased, 1) < on_surface[1]);
    // With a bias above the depth change across half a pixel (steep here: the surface recedes
    // fast near the camera), every pixel of them shows.
    let frags = draw(1e-2);
    for s in 0..2 {
        assert_eq!(pixels_of(&frags.tri_id, res, 2 + s), pixels_of(&alone.tri_id, res, s), "segment {s}");
    }
    assert_eq!(shown(&frags, 2), 0, "the segment behind the surface stays hidden");
    assert!(pixels_of(&alone.tri_id, res, 2).len() > 20);
    // Every other pixel keeps its triangle's planes, bit for bit; the ids follow the triangles'.
    for p in 0..res.pixels() {
        if frags.tri_id[p] < 2 {
            assert_eq!(
                (frags.tri_id[p], frags.bary[p], frags.depth[p], frags.w[p]),
                (base.tri_id[p], base.bary[p], base.depth[p], base.w[p])
            );
        } else {
            let s = (frags.tri_id[p] - 2) as usize;
            assert_eq!((frags.bary[p], frags.w[p], frags.depth[p]), (alone.bary[p], alone.w[p], alone.depth[p]), "segment {s}");
        }
    }
    assert_eq!(frags.triangles.count(), 2 + 3);
}

#[test]
fn interpolation_over_a_mixed_buffer_takes_triangles_and_padded_segments() {
    let res = Resolution::new(96, 128).unwrap();
    let (pos, tri, cam) = tilted_grid(2, 128.0 / 96.0);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let mut frags = rasterize(&mesh, res, &opts1()).unwrap();
    // Segments between grid vertices and two off the surface, one crossing the near plane.
    let mut all_pos = pos.clone();
    let extra = [project([-1.0, 1.0, -3.0], 128.0 / 96.0, 0.5, 50.0), project([1.5, 0.2, 1.0], 128.0 / 96.0, 0.5, 50.0)];
    all_pos.extend(extra);
    let v = pos.len() as u32;
    let seg = vec![[0u32, 8], [2, 6], [v, v + 1]];
    let segs = ClipSegments::new(&all_pos, &seg).unwrap();
    let (gbuf, prims) = frags.split_mut();
    rasterize_lines_over(&segs, res, &LineOptions { depth_bias: 1e-3, ..Default::default() }, gbuf, prims).unwrap();
    // An attribute linear in 3D: the camera-space position, so the exact answer is known.
    let mut attr: Vec<f32> = cam.iter().flat_map(|p| p.map(|v| v as f32)).collect();
    attr.extend([-1.0f32, 1.0, -3.0, 1.5, 0.2, 1.0]);
    let mut prims: Vec<[u32; 3]> = tri.clone();
    prims.extend(seg.iter().map(|s| [s[0], s[1], s[1]]));
    let attr = Attributes::new(&attr, 3).unwrap();
    for mode in [InterpMode::Perspective, InterpMode::Affine] {
        let values = interpolate(frags.view(), &prims, attr, mode, Some(2)).unwrap();
        let mut checked = 0;
        for (s, &[i, j]) in seg.iter().enumerate() {
            let (a, b) = (all_pos[i as usize], all_pos[j as usize]);
            for (r, c) in pixels_of(&frags.tri_id, res, (tri.len() + s) as i32) {
                let hit = reference_hit(res, a, b, r, c).unwrap();
                let t = if mode == InterpMode::Perspective { hit.t } else { hit.t_affine };
                let (pa, pb) = (attr.values[3 * i as usize..][..3].to_vec(), attr.values[3 * j as usize..][..3].to_vec());
                for k in 0..3 {
                    let want = (1.0 - t) * pa[k] as f64 + t * pb[k] as f64;
                    let got = values[(r * 128 + c) * 3 + k] as f64;
                    assert!((got - want).abs() < 2e-5 * (1.0 + want.abs()), "{mode:?}, segment {s}, pixel ({r}, {c}): {got} vs {want}");
                }
                checked += 1;
            }
        }
        assert!(checked > 100);
    }
}

#[test]
fn wireframes_show_every_edge_pixel_of_a_surface_and_hide_edges_behind_another() {
    let res = Resolution::new(150, 200).unwrap();
    let (pos, tri, _) = tilted_grid(6, 200.0 / 150.0);
    let mesh = ClipMesh::new(&pos, &tri).unwrap();
    let edges = mesh_edges(&tri);
    assert_eq!(edges.len(), 6 * 7 * 2 + 36); // grid lines and one diagonal per quad
    let alone = rasterize_lines(&ClipSegments::new(&pos, &edges).unwrap(), res, &LineOptions::default()).unwrap();
    let mut frags = rasterize(&mesh, res, &opts1()).unwrap();
    let (gbuf, prims) = frags.split_mut();
    draw_wireframe(&mesh, res, &LineOptions::default(), gbuf, prims).unwrap();
    let t = tri.len() as i32;
    let wire: Vec<usize> = (0..res.pixels()).filter(|&p| frags.tri_id[p] >= t).collect();
    let want: Vec<usize> = (0..res.pixels()).filter(|&p| alone.tri_id[p] >= 0).collect();
    assert_eq!(wire, want, "the wireframe of a single surface shows every edge pixel");
    // The same with a constant bias only loses pixels where the tilted surface is steep.
    let mut constant = rasterize(&mesh, res, &opts1()).unwrap();
    let (gbuf, prims) = constant.split_mut();
    rasterize_lines_over(
        &ClipSegments::new(&pos, &edges).unwrap(),
        res,
        &LineOptions { depth_bias: 1e-6, ..Default::default() },
        gbuf,
        prims,
    )
    .unwrap();
    let lost = want.len() - (0..res.pixels()).filter(|&p| constant.tri_id[p] >= t).count();
    println!("wireframe: {} edge pixels; a constant bias of 1e-6 loses {lost}", want.len());
    assert!(lost > 50);

    // A second surface in front of the left half: the grid's edges there are hidden.
    let mut both_pos = pos.clone();
    let v = pos.len() as u32;
    let front = [[-1.2, -1.2, -0.5], [0.0, -1.2, -0.5], [0.0, 1.2, -0.5], [-1.2, 1.2, -0.5]];
    both_pos.extend(front.map(|p| project([p[0] * 1.5, p[1] * 1.5, p[2] * 3.0], 200.0 / 150.0, 0.5, 50.0)));
    let mut both_tri = tri.clone();
    both_tri.extend([[v, v + 1, v + 2], [v, v + 2, v + 3]]);
    let both = ClipMesh::new(&both_pos, &both_tri).unwrap();
    let mut frags = rasterize(&both, res, &opts1()).unwrap();
    let under: Vec<usize> = (0..res.pixels()).filter(|&p| frags.tri_id[p] >= t).collect();
    assert!(under.len() > 1000, "the front quad covers part of the image");
    let (gbuf, prims) = frags.split_mut();
    draw_wireframe(&both, res, &LineOptions::default(), gbuf, prims).unwrap();
    let grid_edges = edges.len() as i32;
    let bt = both_tri.len() as i32;
    let hidden_grid = under.iter().filter(|&&p| (bt..bt + grid_edges).contains(&frags.tri_id[p])).count();
    assert_eq!(hidden_grid, 0, "no grid edge shows through the front quad");
    let front_outline = (0..res.pixels()).filter(|&p| frags.tri_id[p] >= bt + grid_edges).count();
    assert!(front_outline > 100, "the front quad's own edges are drawn");
}

#[test]
fn points_over_triangles() {
    let res = Resolution::new(64, 64).unwrap();
    let pos = [[-1.0, -1.0, 0.5, 1.0], [3.0, -1.0, 0.5, 1.0], [-1.0, 3.0, 0.5, 1.0]];
    let mut frags = rasterize(&ClipMesh::new(&pos, &[[0u32, 1, 2]]).unwrap(), res, &opts1()).unwrap();
    let points = [[0.0, 0.0, 0.4, 1.0], [0.5, 0.5, 0.6, 1.0], [-0.5, 0.5, 0.5, 1.0]];
    let (gbuf, prims) = frags.split_mut();
    rasterize_points_over(&points, res, &PointOptions { size: 2.0, depth_bias: 1e-6, ..Default::default() }, gbuf, prims).unwrap();
    let count = |id| frags.tri_id.iter().filter(|&&t| t == id).count();
    assert_eq!((count(1), count(2), count(3)), (4, 0, 4), "nearer and equal (biased) points show, farther ones not");
    assert_eq!(frags.triangles.count(), 4);
}

#[test]
fn identical_bytes_for_every_thread_count_and_both_builds() {
    let res = Resolution::new(200, 333).unwrap();
    let mut rng = Rng::new(8);
    let aspect = 333.0 / 200.0;
    let pos: Vec<[f32; 4]> = (0..20_000)
        .map(|_| {
            let z = -rng.uniform(0.2, 30.0);
            project([rng.uniform(z, -z) * aspect, rng.uniform(z, -z), z], aspect, 0.5, 50.0)
        })
        .collect();
    // Long and short, overlapping, some through the near plane: many depth ties across tiles.
    let seg: Vec<[u32; 2]> = (0..10_000u32).map(|i| [i, if i % 3 == 0 { i + 10_000 } else { i + 1 }]).collect();
    let segs = ClipSegments::new(&pos, &seg).unwrap();
    let (mesh_pos, tri, _) = tilted_grid(20, aspect);
    let mesh = ClipMesh::new(&mesh_pos, &tri).unwrap();
    let run = |threads: usize, simd: bool| {
        let lines =
            |width| rasterize_lines(&segs, res, &LineOptions { width, threads: Some(threads), simd, ..Default::default() }).unwrap();
        let points = rasterize_points(&pos, res, &PointOptions { size: 3.0, threads: Some(threads), simd, ..Default::default() }).unwrap();
        let mut wire = rasterize(&mesh, res, &RasterOptions { threads: Some(threads), simd, ..Default::default() }).unwrap();
        let (gbuf, prims) = wire.split_mut();
        draw_wireframe(&mesh, res, &LineOptions { threads: Some(threads), simd, ..Default::default() }, gbuf, prims).unwrap();
        [lines(1.0), lines(2.5), points, wire].map(|f| (bytes(&f), f.triangles))
    };
    let want = run(1, false);
    assert!(!want[0].0.is_empty());
    for threads in [2, 3, 8] {
        for simd in [false, true] {
            let got = run(threads, simd);
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(g.0 == w.0, "case {k}, {threads} threads, simd {simd}: bytes differ");
                assert_eq!(g.1, w.1, "case {k}: per-primitive data differs");
            }
        }
    }
}

#[test]
fn bad_arguments_name_what_is_wrong() {
    let res = Resolution::new(8, 8).unwrap();
    let pos = [[0.0, 0.0, 0.0, 1.0], [0.5, 0.5, 0.0, 1.0]];
    let segs = ClipSegments::new(&pos, &[[0u32, 1]]).unwrap();
    let msg = |e: Error| e.to_string();
    for width in [0.0, -1.0, f64::NAN, f64::INFINITY, 2000.0] {
        let e = rasterize_lines(&segs, res, &LineOptions { width, ..Default::default() }).unwrap_err();
        assert!(msg(e).starts_with("width:"), "width {width}");
    }
    let e = rasterize_lines(&segs, res, &LineOptions { depth_bias: f64::NAN, ..Default::default() }).unwrap_err();
    assert!(msg(e).starts_with("depth_bias:"));
    let e = rasterize_points(&pos, res, &PointOptions { size: 0.0, ..Default::default() }).unwrap_err();
    assert!(msg(e).starts_with("size:"));
    let e = ClipSegments::new(&pos, &[[0i64, -1]]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Index);
    assert!(msg(e).contains("seg: segment 0 refers to vertex -1"));
    let e = ClipSegments::new(&[[0.0, f32::NAN, 0.0, 1.0]], &[[0i32, 0]]).unwrap_err();
    assert!(msg(e).contains("pos: vertex 0 is not finite"));
    let e = rasterize_points(&[[0.0, 0.0, f32::INFINITY, 1.0]], res, &PointOptions::default()).unwrap_err();
    assert!(msg(e).contains("pos: vertex 0 is not finite"));
    // Drawing over planes of the wrong size, and a wireframe over another mesh's fragments.
    let mut frags = rasterize_lines(&segs, Resolution::new(4, 4).unwrap(), &LineOptions::default()).unwrap();
    let (gbuf, prims) = frags.split_mut();
    let e = rasterize_lines_over(&segs, res, &LineOptions::default(), gbuf, prims).unwrap_err();
    assert!(msg(e).starts_with("tri_id: expected 64 pixels"));
    let tri_pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
    let mesh = ClipMesh::new(&tri_pos, &[[0u32, 1, 2]]).unwrap();
    let mut other = rasterize(&ClipMesh::new(&tri_pos, &[[0u32, 1, 2], [0, 2, 1]]).unwrap(), res, &opts1()).unwrap();
    let (gbuf, prims) = other.split_mut();
    let e = draw_wireframe(&mesh, res, &LineOptions::default(), gbuf, prims).unwrap_err();
    assert!(msg(e).starts_with("frags: expected the fragments of this mesh's 1 triangles"));
}
