//! Shared test helpers: an independent float64 ray-cast reference, seeded random scenes.
//!
//! The reference does not use persp's planes: for a pixel center (X, Y) in NDC it solves the
//! 3x3 linear system  sum mu_i (x_i - X w_i) = 0,  sum mu_i (y_i - Y w_i) = 0,  sum mu_i = 1
//! by Gaussian elimination with partial pivoting: `mu` are the weights of the 3D (clip-space)
//! point of the triangle that projects onto the center, i.e. the ray through the pixel hits the
//! triangle at sum mu_i V_i. The pixel is covered iff all mu >= 0, w > 0 and -w <= z <= w there.
#![allow(dead_code)]

use persp_core::{ClipMesh, CullMode, Fragments, RasterOptions, Resolution, rasterize};

/// The reference's answer for one triangle at one pixel center.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub tri: usize,
    pub bary: [f64; 3],
    pub depth: f64,
    pub w: f64,
}

/// NDC of the center of pixel (row, col).
pub fn pixel_ndc(res: Resolution, row: usize, col: usize) -> (f64, f64) {
    let x = 2.0 * (col as f64 + 0.5) / res.width() as f64 - 1.0;
    let y = 1.0 - 2.0 * (row as f64 + 0.5) / res.height() as f64;
    (x, y)
}

// Gaussian elimination reads clearest with the row and column indices written out.
#[allow(clippy::needless_range_loop)]
fn solve3(mut a: [[f64; 4]; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let pivot = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col] == 0.0 {
            return None;
        }
        a.swap(col, pivot);
        for r in col + 1..3 {
            let f = a[r][col] / a[col][col];
            for c in col..4 {
                a[r][c] -= f * a[col][c];
            }
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let mut s = a[r][3];
        for c in r + 1..3 {
            s -= a[r][c] * x[c];
        }
        x[r] = s / a[r][r];
    }
    Some(x)
}

/// Where the ray through NDC (x, y) meets triangle `corners`, if it does within the clip volume.
pub fn ray_hit(corners: &[[f32; 4]; 3], x: f64, y: f64, tri: usize) -> Option<Hit> {
    let v = corners.map(|c| c.map(f64::from));
    let mut m = [[0.0; 4]; 3];
    for i in 0..3 {
        m[0][i] = v[i][0] - x * v[i][3];
        m[1][i] = v[i][1] - y * v[i][3];
        m[2][i] = 1.0;
    }
    m[2][3] = 1.0;
    let mu = solve3(m)?;
    if mu.iter().any(|&m| m < 0.0 || !m.is_finite()) {
        return None;
    }
    let p = |k: usize| mu[0] * v[0][k] + mu[1] * v[1][k] + mu[2] * v[2][k];
    let (z, w) = (p(2), p(3));
    if w <= 0.0 || z < -w || z > w {
        return None;
    }
    Some(Hit { tri, bary: mu, depth: z / w, w })
}

/// Signed NDC area orientation of a triangle as seen: > 0 counter-clockwise (front).
pub fn facing(corners: &[[f32; 4]; 3]) -> f64 {
    let v = corners.map(|c| [c[0] as f64, c[1] as f64, c[3] as f64]);
    let cross = [v[1][1] * v[2][2] - v[1][2] * v[2][1], v[1][2] * v[2][0] - v[1][0] * v[2][2], v[1][0] * v[2][1] - v[1][1] * v[2][0]];
    v[0][0] * cross[0] + v[0][1] * cross[1] + v[0][2] * cross[2]
}

/// The NDC bounding box of a triangle whose corners are all in front of the camera (a
/// conservative pre-filter for the reference; `None` when some corner has w <= 0).
fn ndc_bounds(corners: &[[f32; 4]; 3]) -> Option<[f64; 4]> {
    if corners.iter().any(|c| c[3] <= 0.0) {
        return None;
    }
    let ndc = corners.map(|c| [c[0] as f64 / c[3] as f64, c[1] as f64 / c[3] as f64]);
    let lo = |k: usize| ndc.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| ndc.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
    Some([lo(0), hi(0), lo(1), hi(1)])
}

/// All hits at NDC (x, y), nearest first (ties: lower index first).
pub fn hits_at(pos: &[[f32; 4]], tri: &[[u32; 3]], cull: CullMode, x: f64, y: f64) -> Vec<Hit> {
    let mut hits: Vec<Hit> = tri
        .iter()
        .enumerate()
        .filter_map(|(t, idx)| {
            let corners = idx.map(|i| pos[i as usize]);
            let margin = 1e-6;
            if let Some([x0, x1, y0, y1]) = ndc_bounds(&corners)
                && (x < x0 - margin || x > x1 + margin || y < y0 - margin || y > y1 + margin)
            {
                return None;
            }
            let f = facing(&corners);
            let culled = match cull {
                CullMode::None => false,
                CullMode::Back => f < 0.0,
                CullMode::Front => f > 0.0,
            };
            if culled { None } else { ray_hit(&corners, x, y, t) }
        })
        .collect();
    hits.sort_by(|a, b| a.depth.total_cmp(&b.depth).then(a.tri.cmp(&b.tri)));
    hits
}

/// Comparison of persp against the reference over a set of pixels.
#[derive(Debug, Default)]
pub struct Report {
    pub compared: usize,
    pub interior: usize,
    pub max_bary_err: f64,
    pub max_depth_err: f64,
    pub max_w_rel_err: f64,
    /// Interior pixels where persp's triangle differs from the reference's.
    pub id_mismatch: usize,
    /// Pixels near an edge or a depth tie where the two differ (allowed, reported).
    pub edge_mismatch: usize,
}

/// Offsets (in pixels) probed around a center to decide that it is away from every edge: snapping
/// corners to 1/256 pixel moves an edge by up to ~1/256 pixel, so "away" means beyond 1/100.
const PROBE: f64 = 1e-2;

/// Compares `frags` with the reference at every pixel of `pixels` (row, col).
pub fn compare(
    pos: &[[f32; 4]],
    tri: &[[u32; 3]],
    cull: CullMode,
    frags: &Fragments,
    pixels: impl Iterator<Item = (usize, usize)>,
) -> Report {
    let res = frags.res;
    let mut rep = Report::default();
    let (dx, dy) = (2.0 * PROBE / res.width() as f64, 2.0 * PROBE / res.height() as f64);
    for (row, col) in pixels {
        rep.compared += 1;
        let p = row * res.width() + col;
        let (x, y) = pixel_ndc(res, row, col);
        let hits = hits_at(pos, tri, cull, x, y);
        let want = hits.first().map_or(-1, |h| h.tri as i32);
        let stable = [(dx, 0.0), (-dx, 0.0), (0.0, dy), (0.0, -dy)]
            .iter()
            .all(|&(ox, oy)| hits_at(pos, tri, cull, x + ox, y + oy).first().map_or(-1, |h| h.tri as i32) == want);
        let separated = hits.len() < 2 || hits[1].depth - hits[0].depth > 1e-5;
        let got = frags.tri_id[p];
        if !(stable && separated) {
            if got != want {
                rep.edge_mismatch += 1;
            }
            continue;
        }
        rep.interior += 1;
        if got != want {
            rep.id_mismatch += 1;
            eprintln!("interior mismatch at pixel ({row}, {col}): persp {got}, reference {want}; hits {hits:?}");
            continue;
        }
        if let Some(h) = hits.first() {
            for k in 0..3 {
                rep.max_bary_err = rep.max_bary_err.max((frags.bary[p][k] as f64 - h.bary[k]).abs());
            }
            rep.max_depth_err = rep.max_depth_err.max((frags.depth[p] as f64 - h.depth).abs());
            rep.max_w_rel_err = rep.max_w_rel_err.max(((frags.w[p] as f64 - h.w) / h.w).abs());
        } else {
            assert!(frags.bary[p] == [0.0; 3] && frags.depth[p] == f32::INFINITY && frags.w[p] == f32::INFINITY);
        }
    }
    rep
}

/// The G-buffer's planes as bytes, for comparing outputs bit for bit.
pub fn bytes(f: &Fragments) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend(f.tri_id.iter().flat_map(|v| v.to_le_bytes()));
    out.extend(f.bary.iter().flatten().flat_map(|v| v.to_le_bytes()));
    out.extend(f.depth.iter().flat_map(|v| v.to_le_bytes()));
    out.extend(f.w.iter().flat_map(|v| v.to_le_bytes()));
    out
}

/// Rasterizes with default options but for `cull` and `threads`.
pub fn render(pos: &[[f32; 4]], tri: &[[u32; 3]], res: Resolution, cull: CullMode, threads: usize) -> Fragments {
    let mesh = ClipMesh::new(pos, tri).expect("valid test mesh");
    rasterize(&mesh, res, &RasterOptions { cull, threads: Some(threads), simd: true }).expect("rasterize")
}

/// A small deterministic generator (SplitMix64) so scenes are the same on every machine.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A clip-space vertex from a camera-space point (x, y, z; camera looks down -z), with a
/// standard OpenGL perspective of 60 degrees vertical fov.
pub fn project(p: [f64; 3], aspect: f64, near: f64, far: f64) -> [f32; 4] {
    let f = 1.0 / (30f64.to_radians()).tan();
    let x = f / aspect * p[0];
    let y = f * p[1];
    let z = (far + near) / (near - far) * p[2] + 2.0 * far * near / (near - far);
    let w = -p[2];
    [x as f32, y as f32, z as f32, w as f32]
}

/// A soup of random camera-space triangles of mixed sizes with depth complexity, projected.
pub fn random_soup(rng: &mut Rng, count: usize, aspect: f64) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    let mut tri = Vec::new();
    for t in 0..count {
        let depth = rng.uniform(1.5, 40.0);
        let half = depth * 0.6;
        let center = [rng.uniform(-half, half) * aspect, rng.uniform(-half, half), -depth];
        let size = depth * [0.02, 0.1, 0.4][t % 3] * rng.uniform(0.3, 1.5);
        for _ in 0..3 {
            let p = [center[0] + rng.uniform(-size, size), center[1] + rng.uniform(-size, size), center[2] + rng.uniform(-size, size)];
            pos.push(project(p, aspect, 1.0, 50.0));
        }
        tri.push([3 * t as u32, 3 * t as u32 + 1, 3 * t as u32 + 2]);
    }
    (pos, tri)
}

/// [`random_soup`] of `count` triangles rasterized at `h x w` (aspect `w / h`), with random uvs per
/// vertex in `[-3, 4)` (several periods of a texture, so every wrap mode matters).
pub fn textured_soup(rng: &mut Rng, count: usize, (h, w): (usize, usize)) -> (Fragments, Vec<[u32; 3]>, Vec<[f32; 2]>) {
    let (pos, tri) = random_soup(rng, count, w as f64 / h as f64);
    let frags =
        rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(h as i64, w as i64).unwrap(), &RasterOptions::default()).unwrap();
    let uv = (0..pos.len()).map(|_| [rng.uniform(-3.0, 4.0) as f32, rng.uniform(-3.0, 4.0) as f32]).collect();
    (frags, tri, uv)
}

/// Every pixel of an image.
pub fn all_pixels(res: Resolution) -> impl Iterator<Item = (usize, usize)> {
    (0..res.height()).flat_map(move |r| (0..res.width()).map(move |c| (r, c)))
}
