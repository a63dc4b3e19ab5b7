//! Shared edges are watertight: a mesh split into two complementary sets of triangles, rendered
//! separately, covers no pixel twice and leaves no pixel inside the mesh uncovered.

mod common;

use common::*;
use persp_core::*;

/// A jittered grid in perspective, larger than the screen, as clip-space vertices and triangles
/// with diagonals in both directions.
fn jittered_grid(n: usize, rng: &mut Rng) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let mut pos = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let jitter = |rng: &mut Rng| if i == 0 || j == 0 || i == n || j == n { 0.0 } else { rng.uniform(-0.35, 0.35) };
            let x = -6.0 + 12.0 * (j as f64 + jitter(rng)) / n as f64;
            let z = -1.0 - 20.0 * (i as f64 + jitter(rng)) / n as f64;
            // A floor receding from the camera, so w varies strongly (flat, so that no part of it
            // hides another and every pixel has one owner).
            let y = -1.5 + 0.05 * x;
            pos.push(project([x, y, z], 1.0, 0.5, 40.0));
        }
    }
    let mut tri = Vec::new();
    let s = (n + 1) as u32;
    for i in 0..n as u32 {
        for j in 0..n as u32 {
            let a = i * s + j;
            if (i + j) % 2 == 0 {
                tri.push([a, a + 1, a + s + 1]);
                tri.push([a, a + s + 1, a + s]);
            } else {
                tri.push([a, a + 1, a + s]);
                tri.push([a + 1, a + s + 1, a + s]);
            }
        }
    }
    (pos, tri)
}

#[test]
fn complementary_halves_cover_each_pixel_exactly_once() {
    let res = Resolution::new(240, 320).unwrap();
    let mut rng = Rng::new(3);
    let (pos, tri) = jittered_grid(40, &mut rng);
    let whole = render(&pos, &tri, res, CullMode::None, 2);
    let pick: Vec<bool> = (0..tri.len()).map(|_| rng.next_u64().is_multiple_of(2)).collect();
    let half = |want: bool| -> Vec<[u32; 3]> { tri.iter().zip(&pick).map(|(t, &p)| if p == want { *t } else { [0, 0, 0] }).collect() };
    let (a, b) = (render(&pos, &half(true), res, CullMode::None, 2), render(&pos, &half(false), res, CullMode::None, 1));
    let mut inside = 0;
    for p in 0..res.pixels() {
        let (ca, cb) = (a.tri_id[p] >= 0, b.tri_id[p] >= 0);
        assert!(!(ca && cb), "pixel {p} covered by both halves");
        assert_eq!(ca || cb, whole.tri_id[p] >= 0, "pixel {p}: halves and whole disagree");
        inside += (ca || cb) as usize;
    }
    assert!(inside > res.pixels() / 3, "the grid should cover much of the image ({inside})");
}

#[test]
fn shared_edges_crossing_the_near_plane_stay_watertight() {
    // The grid runs from behind the camera to far in front, so many shared edges are clipped.
    let res = Resolution::new(200, 200).unwrap();
    let n = 30;
    let mut pos = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let x = -10.0 + 20.0 * j as f64 / n as f64;
            let z = 5.0 - 30.0 * i as f64 / n as f64;
            pos.push(project([x + 0.1 * z, -1.0 + 0.03 * x, z], 1.0, 0.5, 40.0));
        }
    }
    let s = (n + 1) as u32;
    let mut tri = Vec::new();
    for i in 0..n as u32 {
        for j in 0..n as u32 {
            let a = i * s + j;
            tri.push([a, a + 1, a + s + 1]);
            tri.push([a, a + s + 1, a + s]);
        }
    }
    let even: Vec<[u32; 3]> = tri.iter().enumerate().map(|(i, t)| if i % 3 == 0 { *t } else { [0, 0, 0] }).collect();
    let odd: Vec<[u32; 3]> = tri.iter().enumerate().map(|(i, t)| if i % 3 != 0 { *t } else { [0, 0, 0] }).collect();
    let whole = render(&pos, &tri, res, CullMode::None, 2);
    let (a, b) = (render(&pos, &even, res, CullMode::None, 2), render(&pos, &odd, res, CullMode::None, 2));
    let mut covered = 0;
    for p in 0..res.pixels() {
        let (ca, cb) = (a.tri_id[p] >= 0, b.tri_id[p] >= 0);
        assert!(!(ca && cb), "pixel {p} covered twice");
        assert_eq!(ca || cb, whole.tri_id[p] >= 0, "pixel {p}: a crack or an extra pixel");
        covered += (ca || cb) as usize;
    }
    assert!(covered > 5000);
}

#[test]
fn pixel_centers_exactly_on_shared_edges_have_one_owner() {
    // Vertices on pixel centers, with diagonals through centers: every shared edge passes
    // exactly through pixel centers, so only the fill rule decides them. w varies per vertex
    // (the NDC position stays put), so the projective path is exercised too.
    let res = Resolution::new(64, 64).unwrap();
    let n = 16;
    let mut pos = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let (px, py) = (4.0 * j as f64 - 0.5, 4.0 * i as f64 - 0.5);
            let (x, y) = (2.0 * px / 64.0 - 1.0, 1.0 - 2.0 * py / 64.0);
            let w = 1.0 + ((i * 7 + j * 3) % 5) as f64 * 0.25; // exact in binary
            pos.push([(x * w) as f32, (y * w) as f32, 0.0, w as f32]);
        }
    }
    let s = (n + 1) as u32;
    let mut tri = Vec::new();
    for i in 0..n as u32 {
        for j in 0..n as u32 {
            let a = i * s + j;
            tri.push([a, a + s + 1, a + 1]);
            tri.push([a, a + s, a + s + 1]);
        }
    }
    let mut count = vec![0u32; res.pixels()];
    for t in 0..tri.len() {
        let one: Vec<[u32; 3]> = tri.iter().enumerate().map(|(k, v)| if k == t { *v } else { [0, 0, 0] }).collect();
        let f = render(&pos, &one, res, CullMode::None, 1);
        for (c, &id) in count.iter_mut().zip(&f.tri_id) {
            *c += (id >= 0) as u32;
        }
    }
    // The grid spans pixel coordinates -0.5..63.5: centers of rows and columns 0..=62 are inside
    // it; those of row and column 63 lie exactly on its bottom and right edges, which the fill
    // rule excludes.
    for (p, &c) in count.iter().enumerate() {
        let (row, col) = (p / 64, p % 64);
        let want = u32::from(row < 63 && col < 63);
        assert_eq!(c, want, "pixel ({row}, {col}) covered {c} times");
    }
}
