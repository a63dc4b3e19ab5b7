//! `rasterize_backward` against central differences of an independent float64 ray cast (this
//! file's own code, not persp's planes): at each covered pixel, with persp's triangle held fixed,
//! the ray cast solves for the barycentrics, z/w and w, and gets the barycentrics' screen
//! derivatives by implicit differentiation of its own linear system. The loss is a random linear
//! functional of those per-pixel values; its central differences with respect to every vertex
//! coordinate are compared with persp's gradient, relative to the vertex's gradient norm.

use persp_core::*;

/// Barycentrics, z/w, w and d b / d col, d b / d row of the triangle `v` (f64 clip corners) at the
/// center of pixel (row, col), by solving `[x_i - X w_i; y_i - Y w_i; 1] mu = e3` with Cramer's
/// rule, and `d mu / dX = -M^-1 (dM/dX) mu` (row 0 of dM/dX is `-w_i`, row 1 of dM/dY is `-w_i`).
fn cast(v: &[[f64; 4]; 3], res: Resolution, row: usize, col: usize) -> ([f64; 3], f64, f64, [f64; 3], [f64; 3]) {
    let (width, height) = (res.width() as f64, res.height() as f64);
    let x = 2.0 * (col as f64 + 0.5) / width - 1.0;
    let y = 1.0 - 2.0 * (row as f64 + 0.5) / height;
    let m = [[0, 1, 2].map(|i| v[i][0] - x * v[i][3]), [0, 1, 2].map(|i| v[i][1] - y * v[i][3]), [1.0; 3]];
    let solve = |rhs: [f64; 3]| {
        let det3 = |a: [[f64; 3]; 3]| {
            a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
        };
        let d = det3(m);
        [0, 1, 2].map(|k| {
            let mut a = m;
            for r in 0..3 {
                a[r][k] = rhs[r];
            }
            det3(a) / d
        })
    };
    let mu = solve([0.0, 0.0, 1.0]);
    let p = |k: usize| mu[0] * v[0][k] + mu[1] * v[1][k] + mu[2] * v[2][k];
    let (z, w) = (p(2), p(3));
    let wmu = mu[0] * v[0][3] + mu[1] * v[1][3] + mu[2] * v[2][3];
    // dM/dX mu = (-sum w_i mu_i, 0, 0); d mu/dX = -M^-1 of that.
    let dmu_dx = solve([wmu, 0.0, 0.0]);
    let dmu_dy = solve([0.0, wmu, 0.0]);
    (mu, z / w, w, dmu_dx.map(|d| d * 2.0 / width), dmu_dy.map(|d| d * -2.0 / height))
}

struct Upstream {
    bary: Vec<[f64; 3]>,
    depth: Vec<f64>,
    w: Vec<f64>,
    dx: Vec<[f64; 3]>,
    dy: Vec<[f64; 3]>,
}

fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn upstream(n: usize, seed: u64) -> Upstream {
    let mut s = seed;
    let mut v3 = || [lcg(&mut s), lcg(&mut s), lcg(&mut s)];
    let bary = (0..n).map(|_| v3()).collect();
    let dx = (0..n).map(|_| v3()).collect();
    let dy = (0..n).map(|_| v3()).collect();
    let depth = (0..n).map(|_| lcg(&mut s)).collect();
    let w = (0..n).map(|_| lcg(&mut s)).collect();
    Upstream { bary, depth, w, dx, dy }
}

/// The loss over the pixels of triangles that use vertex `only` (all if `None`), each pixel's
/// triangle fixed as in `frags`.
fn loss(pos: &[[f64; 4]], tri: &[[u32; 3]], frags: &Fragments, g: &Upstream, only: Option<u32>) -> f64 {
    let (h, w) = (frags.res.height(), frags.res.width());
    let mut sum = 0.0;
    for row in 0..h {
        for col in 0..w {
            let p = row * w + col;
            let t = frags.tri_id[p];
            if t < 0 || only.is_some_and(|v| !tri[t as usize].contains(&v)) {
                continue;
            }
            let corners = tri[t as usize].map(|i| pos[i as usize]);
            let (b, depth, wp, dx, dy) = cast(&corners, frags.res, row, col);
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            sum += dot(g.bary[p], b) + g.depth[p] * depth + g.w[p] * wp + dot(g.dx[p], dx) + dot(g.dy[p], dy);
        }
    }
    sum
}

/// The largest error of persp's gradient against central differences, relative to each vertex's
/// gradient norm, over the vertices that some pixel depends on.
fn check(pos32: &[[f32; 4]], tri: &[[u32; 3]], res: Resolution, seed: u64) -> f64 {
    let frags = rasterize(&ClipMesh::new(pos32, tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let n = res.pixels();
    let g = upstream(n, seed);
    let grads = FragmentGrads { bary: Some(&g.bary), depth: Some(&g.depth), w: Some(&g.w), dbary_dx: Some(&g.dx), dbary_dy: Some(&g.dy) };
    let got = rasterize_backward(frags.view(), pos32, tri, &grads, Some(2)).unwrap();
    let pos: Vec<[f64; 4]> = pos32.iter().map(|p| p.map(f64::from)).collect();
    let mut worst = 0.0f64;
    let mut checked = 0;
    for v in 0..pos.len() {
        let used = frags.tri_id.iter().any(|&t| t >= 0 && tri[t as usize].contains(&(v as u32)));
        if !used {
            assert_eq!(got[v], [0.0; 4], "vertex {v} shows on no pixel");
            continue;
        }
        let mut fd = [0.0; 4];
        for j in 0..4 {
            let step = 1e-6 * pos[v][j].abs().max(pos[v].iter().map(|c| c.abs()).fold(0.0, f64::max)).max(1e-3);
            let mut plus = pos.clone();
            plus[v][j] += step;
            let mut minus = pos.clone();
            minus[v][j] -= step;
            fd[j] = (loss(&plus, tri, &frags, &g, Some(v as u32)) - loss(&minus, tri, &frags, &g, Some(v as u32))) / (2.0 * step);
        }
        let norm = fd.iter().map(|x| x * x).sum::<f64>().sqrt();
        let err = (0..4).map(|j| (got[v][j] - fd[j]).abs()).fold(0.0, f64::max) / norm.max(1e-300);
        assert!(err < 1e-5, "vertex {v}: persp {:?}, central differences {fd:?} (relative error {err:.2e})", got[v]);
        worst = worst.max(err);
        checked += 1;
    }
    assert!(checked > 0, "no vertex was checked");
    worst
}

fn soup(count: usize, seed: u64, size: f64) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let mut s = seed;
    let mut pos = Vec::new();
    for _ in 0..count {
        let (cx, cy) = (lcg(&mut s) * 0.8, lcg(&mut s) * 0.8);
        for _ in 0..3 {
            let w = 1.5 + lcg(&mut s);
            let (x, y) = (cx + size * lcg(&mut s), cy + size * lcg(&mut s));
            pos.push([(x * w) as f32, (y * w) as f32, (lcg(&mut s) * 0.9 * w) as f32, w as f32]);
        }
    }
    let tri = (0..count as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    (pos, tri)
}

#[test]
fn random_soup_matches_central_differences() {
    let (pos, tri) = soup(25, 1, 0.4);
    let worst = check(&pos, &tri, Resolution::new(40, 48).unwrap(), 7);
    eprintln!("random soup: worst relative error {worst:.2e}");
}

#[test]
fn shared_vertices_of_a_mesh_match_central_differences() {
    // A 4 x 4 grid of quads receding from the camera, vertices shared by up to six triangles.
    let mut pos = Vec::new();
    for j in 0..5 {
        for i in 0..5 {
            let (x, depth) = (-1.0 + 0.5 * i as f32, 1.0 + 0.6 * j as f32);
            pos.push([x * 0.9 + 0.03 * j as f32, -0.8 + 0.4 * j as f32, depth * 0.5, depth]);
        }
    }
    let mut tri = Vec::new();
    for j in 0..4u32 {
        for i in 0..4u32 {
            let a = j * 5 + i;
            tri.push([a, a + 1, a + 6]);
            tri.push([a, a + 6, a + 5]);
        }
    }
    let worst = check(&pos, &tri, Resolution::new(36, 44).unwrap(), 3);
    eprintln!("mesh: worst relative error {worst:.2e}");
}

#[test]
fn near_plane_crossings_match_central_differences() {
    // A ground plane from behind the eye (w < 0) to far away, and a triangle with one corner
    // behind the eye: both are clipped, their gradients go to the parent's corners.
    let pos = vec![
        [-2.0, -1.0, -3.0, -1.0],
        [2.0, -1.0, -1.0, 1.0],
        [0.3, 0.6, 4.0, 5.0],
        [-1.5, 0.5, 0.2, 0.8],
        [1.0, 0.9, -1.2, -0.7],
        [0.2, -0.6, 0.5, 1.3],
    ];
    let tri = vec![[0u32, 1, 2], [3, 4, 5]];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(32, 32).unwrap(), &RasterOptions::default()).unwrap();
    assert!(!frags.triangles.pieces_of(0).is_empty() && !frags.triangles.pieces_of(1).is_empty(), "both triangles are clipped");
    let worst = check(&pos, &tri, Resolution::new(32, 32).unwrap(), 11);
    eprintln!("near plane: worst relative error {worst:.2e}");
}

#[test]
fn grazing_tiny_and_huge_triangles_match_central_differences() {
    let (mut pos, mut tri) = soup(6, 5, 0.03); // tiny: a few pixels each
    let first = pos.len() as u32;
    // Nearly edge-on: the plane through the eye is missed by a small margin.
    pos.extend([[-0.8, -0.1, 0.1, 1.0], [0.8, 0.1, 0.5, 1.0], [0.0, 0.0, 0.3, 1.0 + 1e-3]]);
    // Huge: corners far outside the image (and the guard band), at different depths.
    pos.extend([[-900.0, -700.0, 0.5, 2.0], [1100.0, -600.0, 0.7, 3.0], [-50.0, 800.0, 0.9, 1.5]]);
    tri.extend([[first, first + 1, first + 2], [first + 3, first + 4, first + 5]]);
    let worst = check(&pos, &tri, Resolution::new(30, 34).unwrap(), 13);
    eprintln!("grazing, tiny, huge: worst relative error {worst:.2e}");
}

/// The same bits at 1, 2 and 3 threads and across runs.
#[test]
fn gradients_are_the_same_bits_for_any_thread_count() {
    let (pos, tri) = soup(200, 9, 0.3);
    let res = Resolution::new(120, 97).unwrap();
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let g = upstream(res.pixels(), 4);
    let grads = FragmentGrads { bary: Some(&g.bary), depth: Some(&g.depth), w: Some(&g.w), dbary_dx: Some(&g.dx), dbary_dy: Some(&g.dy) };
    let bits = |t| {
        rasterize_backward(frags.view(), &pos, &tri, &grads, Some(t)).unwrap().iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>()
    };
    let one = bits(1);
    assert!(one.iter().any(|&b| b != 0));
    for t in [2, 3, 1] {
        assert_eq!(bits(t), one, "{t} threads");
    }
}

#[test]
fn bad_arguments_are_errors_naming_them() {
    let (pos, tri) = soup(3, 2, 0.4);
    let res = Resolution::new(8, 8).unwrap();
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let short = vec![[0.0f32; 3]; 63];
    let e = rasterize_backward(frags.view(), &pos, &tri, &FragmentGrads { bary: Some(&short), ..Default::default() }, None).unwrap_err();
    assert!(e.to_string().starts_with("grad_bary:"), "{e}");
    let depth = vec![0.0f32; 65];
    let e = rasterize_backward(frags.view(), &pos, &tri, &FragmentGrads { depth: Some(&depth), ..Default::default() }, None).unwrap_err();
    assert!(e.to_string().starts_with("grad_depth:"), "{e}");
    let mut moved = pos.clone();
    moved[4][1] += 0.5;
    let e = rasterize_backward(frags.view(), &moved, &tri, &FragmentGrads::<f32>::default(), None).unwrap_err();
    assert!(e.to_string().starts_with("pos: vertex 4"), "{e}");
    let e = rasterize_backward(frags.view(), &pos[..8], &tri, &FragmentGrads::<f32>::default(), None).unwrap_err();
    assert!(e.to_string().starts_with("pos:"), "{e}");
    let swapped = vec![tri[0], tri[2], tri[1]];
    let e = rasterize_backward(frags.view(), &pos, &swapped, &FragmentGrads::<f32>::default(), None).unwrap_err();
    assert!(e.to_string().starts_with("tri: triangle 1"), "{e}");
    // A segment buffer is refused.
    let segs = ClipSegments::new(&pos, &[[0u32, 1], [2, 3]]).unwrap();
    let lines = rasterize_lines(&segs, res, &LineOptions::default()).unwrap();
    let padded: Vec<[u32; 3]> = lines.triangles.tri.clone();
    let e = rasterize_backward(lines.view(), &pos, &padded, &FragmentGrads::<f32>::default(), None).unwrap_err();
    assert!(e.to_string().contains("segment or point"), "{e}");
}

/// A NaN upstream gradient at a covered pixel propagates to that triangle's vertices (and only
/// there); at an empty pixel it is ignored.
#[test]
fn non_finite_upstream_gradients_propagate_from_covered_pixels_only() {
    let pos = vec![
        [-1.0, -1.0, 0.0, 1.0],
        [0.0, -1.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0, 1.0],
        [0.5, 0.5, 0.0, 1.0],
        [0.9, 0.5, 0.0, 1.0],
        [0.5, 0.9, 0.0, 1.0],
    ];
    let tri = vec![[0u32, 1, 2], [3, 4, 5]];
    let res = Resolution::new(16, 16).unwrap();
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), res, &RasterOptions::default()).unwrap();
    let covered = frags.tri_id.iter().position(|&t| t == 0).unwrap();
    let empty = frags.tri_id.iter().position(|&t| t == -1).unwrap();
    let mut g = vec![[0.5f64; 3]; res.pixels()];
    g[empty] = [f64::NAN; 3];
    let clean = rasterize_backward(frags.view(), &pos, &tri, &FragmentGrads { bary: Some(&g), ..Default::default() }, None).unwrap();
    assert!(clean.iter().flatten().all(|v| v.is_finite()));
    g[covered] = [f64::NAN, 0.0, 0.0];
    let dirty = rasterize_backward(frags.view(), &pos, &tri, &FragmentGrads { bary: Some(&g), ..Default::default() }, None).unwrap();
    assert!(dirty[..3].iter().all(|v| v[0].is_nan() && v[1].is_nan() && v[3].is_nan()));
    assert_eq!(dirty[3..], clean[3..]);
}
