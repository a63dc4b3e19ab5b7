//! `antialias` and `antialias_backward` against independent references: the exact coverage of a
//! straight edge, central differences of the forward in f64, the adjoint identity of the colour
//! gradient, identical bytes at every thread count, and errors that name the argument.

mod common;

use common::*;
use persp_core::antialias::{Silhouettes, Topology, antialias, antialias_backward, antialias_in_place};
use persp_core::gl_layout::RowOrder;
use persp_core::*;

/// Clip space (w = 1) of pixel-index coordinates `(X, Y)` (pixel `(r, c)`'s centre is `(c, r)`).
fn clip_of(res: Resolution, x: f64, y: f64) -> [f64; 4] {
    let (w, h) = (res.width() as f64, res.height() as f64);
    [2.0 * (x + 0.5) / w - 1.0, 1.0 - 2.0 * (y + 0.5) / h, 0.5, 1.0]
}

fn to_f32(pos: &[[f64; 4]]) -> Vec<[f32; 4]> {
    pos.iter().map(|p| p.map(|c| c as f32)).collect()
}

fn input<'a, P>(frags: &'a Fragments, pos: &'a [[P; 4]], tri: &'a [[u32; 3]]) -> Silhouettes<'a, P, u32> {
    Silhouettes { frags: frags.view(), depth: &frags.depth, pos, tri, topology: None, image_rows: RowOrder::TopDown }
}

/// A quad of two triangles (a shared diagonal) from far outside the image up to a straight edge at
/// `X = e` (`vertical`) or `Y = e`, the only silhouette inside the image.
fn quad_to_edge(res: Resolution, e: f64, vertical: bool) -> (Vec<[f32; 4]>, Vec<[u32; 3]>) {
    let corners = [(-10.0, -10.0), (e, -10.0), (e, 50.0), (-10.0, 50.0)];
    let pos: Vec<[f64; 4]> = corners.iter().map(|&(a, b)| if vertical { clip_of(res, a, b) } else { clip_of(res, b, a) }).collect();
    (to_f32(&pos), vec![[0, 1, 2], [0, 2, 3]])
}

#[test]
fn a_straight_edge_blends_to_the_exact_coverage_of_each_pixel() {
    let res = Resolution::new(32, 32).unwrap();
    for vertical in [true, false] {
        for e in [15.3, 15.5, 15.7, 16.0, 9.05, 20.95] {
            let (pos, tri) = quad_to_edge(res, e, vertical);
            let frags = render(&pos, &tri, res, CullMode::None, 1);
            // Channel 0: the quad's coverage; channel 1: which of its triangles (the diagonal is
            // no silhouette, so it must not blend).
            let color: Vec<f32> = frags.tri_id.iter().flat_map(|&t| [(t >= 0) as u8 as f32, (t == 1) as u8 as f32]).collect();
            let out = antialias(input(&frags, &pos, &tri), &color, 2, Some(1)).unwrap();
            let mut worst = 0.0f64;
            for (r, c) in all_pixels(res) {
                let along = if vertical { c } else { r } as f64;
                let coverage = (e - (along - 0.5)).clamp(0.0, 1.0);
                let p = r * res.width() + c;
                worst = worst.max((out[2 * p] as f64 - coverage).abs());
                assert_eq!(out[2 * p + 1], color[2 * p + 1], "pixel ({r}, {c}) blended across the diagonal");
            }
            assert!(worst < 2e-6, "vertical {vertical}, e = {e}: coverage off by {worst}");
        }
    }
}

/// Two overlapping triangles, one behind the other, over a background, in pixel-index units.
fn overlapping(res: Resolution) -> (Vec<[f64; 4]>, Vec<[u32; 3]>) {
    let mut pos = [
        clip_of(res, 6.3, 7.1),
        clip_of(res, 40.2, 11.7),
        clip_of(res, 17.6, 38.4),
        clip_of(res, 20.1, 3.3),
        clip_of(res, 44.7, 30.2),
        clip_of(res, 9.2, 27.9),
    ];
    // The second triangle is nearer, and its w differs per vertex (perspective).
    for (p, w) in pos[3..].iter_mut().zip([1.3, 0.8, 1.1]) {
        *p = [p[0] * w, p[1] * w, 0.1 * w, w];
    }
    // Round to f32 (what is rasterized), keeping f64 for the geometry.
    let pos = pos.iter().map(|p| p.map(|c| c as f32 as f64)).collect();
    (pos, vec![[0, 1, 2], [3, 4, 5]])
}

/// A smooth colour image with distinct values per pixel, and a random upstream gradient.
fn smooth_image(res: Resolution, channels: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let coeffs: Vec<f64> = (0..channels * 3).map(|_| rng.uniform(-1.0, 1.0)).collect();
    all_pixels(res)
        .flat_map(|(r, c)| (0..channels).map(move |ch| (r as f64, c as f64, ch)).collect::<Vec<_>>())
        .map(|(r, c, ch)| 0.5 + coeffs[3 * ch] * (0.1 * r).sin() + coeffs[3 * ch + 1] * (0.13 * c).cos() + coeffs[3 * ch + 2])
        .collect()
}

#[test]
fn position_gradients_match_central_differences_of_the_forward() {
    let res = Resolution::new(48, 52).unwrap();
    let (pos, tri) = overlapping(res);
    let pos32 = to_f32(&pos);
    let frags = render(&pos32, &tri, res, CullMode::None, 1);
    let channels = 3;
    let color = smooth_image(res, channels, 1);
    let grad: Vec<f64> = smooth_image(res, channels, 2).iter().map(|g| g - 0.5).collect();
    let image = |p: &[[f64; 4]]| antialias(input(&frags, p, &tri), &color, channels, Some(1)).unwrap();
    // <grad, out(+h) - out(-h)>, differenced per pixel before summing (a difference of two large
    // sums would cancel to noise at this step).
    let loss_difference = |plus: &[[f64; 4]], minus: &[[f64; 4]]| -> f64 {
        image(plus).iter().zip(image(minus)).zip(&grad).map(|((a, b), g)| (a - b) * g).sum()
    };
    let grads = antialias_backward(input(&frags, &pos, &tri), &color, &grad, channels, Some(1)).unwrap();
    let h = 1e-9;
    let mut nonzero = 0;
    for v in 0..pos.len() {
        let norm = grads.pos[v].iter().map(|g| g * g).sum::<f64>().sqrt();
        for k in [0, 1, 3] {
            let mut plus = pos.clone();
            let mut minus = pos.clone();
            plus[v][k] += h;
            minus[v][k] -= h;
            let fd = loss_difference(&plus, &minus) / (2.0 * h);
            let err = (fd - grads.pos[v][k]).abs();
            assert!(err <= 1e-5 * norm.max(1.0), "vertex {v}, coordinate {k}: analytic {} vs central difference {fd}", grads.pos[v][k]);
            nonzero += (grads.pos[v][k].abs() > 1.0) as usize;
        }
        assert_eq!(grads.pos[v][2], 0.0);
    }
    assert!(nonzero >= 12, "only {nonzero} coordinates have a visible gradient");
}

#[test]
fn the_colour_gradient_is_the_adjoint_of_the_linear_forward() {
    let res = Resolution::new(48, 52).unwrap();
    let (pos, tri) = overlapping(res);
    let frags = render(&to_f32(&pos), &tri, res, CullMode::None, 1);
    let channels = 2;
    let (c0, c1) = (smooth_image(res, channels, 3), smooth_image(res, channels, 4));
    let grad = smooth_image(res, channels, 5);
    let aa = |c: &[f64]| antialias(input(&frags, &pos, &tri), c, channels, None).unwrap();
    let (out0, out1) = (aa(&c0), aa(&c1));
    let lhs: f64 = out1.iter().zip(&out0).zip(&grad).map(|((a, b), g)| (a - b) * g).sum();
    let grads = antialias_backward(input(&frags, &pos, &tri), &c0, &grad, channels, None).unwrap();
    let rhs: f64 = grads.color.iter().zip(c1.iter().zip(&c0)).map(|(g, (a, b))| g * (a - b)).sum();
    assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0), "<g, AA(dc)> = {lhs}, <AA^T g, dc> = {rhs}");
    let blended = out0.iter().zip(&c0).filter(|(a, b)| a != b).count();
    assert!(blended > 50, "only {blended} values blended");
}

#[test]
fn identical_bytes_for_every_thread_count() {
    let res = Resolution::new(133, 217).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(9), 800, 217.0 / 133.0);
    let frags = render(&pos, &tri, res, CullMode::None, 2);
    let topology = Topology::new(&tri).unwrap();
    let color: Vec<f32> = smooth_image(res, 3, 6).iter().map(|&v| v as f32).collect();
    let grad: Vec<f32> = smooth_image(res, 3, 7).iter().map(|&v| v as f32 - 0.5).collect();
    let with_topology = Silhouettes { topology: Some(&topology), ..input(&frags, &pos, &tri) };
    let reference_out = antialias(with_topology, &color, 3, Some(1)).unwrap();
    let reference = antialias_backward(with_topology, &color, &grad, 3, Some(1)).unwrap();
    assert!(reference.pos.iter().filter(|g| g.iter().any(|&c| c != 0.0)).count() > 500);
    for threads in [1, 2, 3, 8] {
        for topo in [None, Some(&topology)] {
            let inp = Silhouettes { topology: topo, ..input(&frags, &pos, &tri) };
            let out = antialias(inp, &color, 3, Some(threads)).unwrap();
            assert!(out.iter().zip(&reference_out).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads: forward differs");
            let g = antialias_backward(inp, &color, &grad, 3, Some(threads)).unwrap();
            let bits = |v: &[[f32; 4]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
            assert!(bits(&g.pos) == bits(&reference.pos), "{threads} threads: grad_pos differs");
            assert!(g.color.iter().zip(&reference.color).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads: grad_color differs");
        }
    }
}

/// The in-place pass writes the values the copying one returns, in either row order and at any
/// thread count (the targeted pixels are read before any is written).
#[test]
fn in_place_gives_the_copying_pass_values() {
    let res = Resolution::new(77, 91).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(23), 300, 91.0 / 77.0);
    let frags = render(&pos, &tri, res, CullMode::None, 2);
    let color: Vec<f32> = smooth_image(res, 4, 10).iter().map(|&v| v as f32).collect();
    for rows in [RowOrder::TopDown, RowOrder::BottomUp] {
        let inp = Silhouettes { image_rows: rows, ..input(&frags, &pos, &tri) };
        let copy = antialias(inp, &color, 4, Some(2)).unwrap();
        assert!(copy.iter().zip(&color).filter(|(a, b)| a != b).count() > 100);
        for threads in [1, 3] {
            let mut image = color.clone();
            antialias_in_place(inp, &mut image, 4, Some(threads)).unwrap();
            assert!(image.iter().zip(&copy).all(|(a, b)| a.to_bits() == b.to_bits()), "{rows:?}, {threads} threads");
        }
    }
}

/// `image` (rows of `row_len` values) with its rows in reverse order.
fn reversed_rows(image: &[f32], row_len: usize) -> Vec<f32> {
    image.chunks(row_len).rev().flatten().copied().collect()
}

#[test]
fn bottom_up_images_are_the_top_down_ones_with_their_rows_reversed() {
    // A height that is not a multiple of the 16-row bands, so that bands of the two orders differ.
    let res = Resolution::new(77, 91).unwrap();
    let (pos, tri) = random_soup(&mut Rng::new(21), 300, 91.0 / 77.0);
    let frags = render(&pos, &tri, res, CullMode::None, 2);
    let row = 3 * res.width();
    let color: Vec<f32> = smooth_image(res, 3, 8).iter().map(|&v| v as f32).collect();
    let grad: Vec<f32> = smooth_image(res, 3, 9).iter().map(|&v| v as f32 - 0.5).collect();
    let top = input(&frags, &pos, &tri);
    let bottom = Silhouettes { image_rows: RowOrder::BottomUp, ..top };
    let (out, flipped) = (antialias(top, &color, 3, Some(2)).unwrap(), antialias(bottom, &reversed_rows(&color, row), 3, Some(2)).unwrap());
    assert!(out.iter().zip(&color).filter(|(a, b)| a != b).count() > 100);
    assert_eq!(reversed_rows(&flipped, row), out);
    let g = antialias_backward(top, &color, &grad, 3, Some(2)).unwrap();
    let h = antialias_backward(bottom, &reversed_rows(&color, row), &reversed_rows(&grad, row), 3, Some(2)).unwrap();
    assert!(g.pos.iter().filter(|p| p.iter().any(|&c| c != 0.0)).count() > 100);
    assert_eq!(reversed_rows(&h.color, row), g.color);
    assert_eq!(h.pos, g.pos);
}

#[test]
fn inputs_that_are_not_the_rasterized_ones_are_refused_by_name() {
    let res = Resolution::new(20, 24).unwrap();
    let (pos, tri) = quad_to_edge(res, 11.3, true);
    let frags = render(&pos, &tri, res, CullMode::None, 1);
    let color = vec![0.5f32; res.pixels()];
    let arg = |r: Result<Vec<f32>>| match r.unwrap_err() {
        Error::Shape { arg, .. } | Error::Argument { arg, .. } | Error::IndexOutOfRange { arg, .. } => arg,
        other => panic!("unexpected {other}"),
    };
    let mut moved = pos.clone();
    moved[2][0] += 0.01;
    assert_eq!(arg(antialias(input(&frags, &moved, &tri), &color, 1, None)), "pos");
    assert_eq!(arg(antialias(input(&frags, &pos[..3], &tri), &color, 1, None)), "pos");
    let swapped = [tri[1], tri[0]];
    assert_eq!(arg(antialias(input(&frags, &pos, &swapped), &color, 1, None)), "tri");
    assert_eq!(arg(antialias(input(&frags, &pos, &tri[..1]), &color, 1, None)), "tri");
    let other = Topology::new(&[[0u32, 1, 3], [0, 2, 3]]).unwrap();
    let wrong_topology = Silhouettes { topology: Some(&other), ..input(&frags, &pos, &tri) };
    assert_eq!(arg(antialias(wrong_topology, &color, 1, None)), "topology");
    assert_eq!(arg(antialias(input(&frags, &pos, &tri), &color[1..], 1, None)), "color");
    let short_depth = Silhouettes { depth: &frags.depth[1..], ..input(&frags, &pos, &tri) };
    assert_eq!(arg(antialias(short_depth, &color, 1, None)), "frags.depth");
    let g = antialias_backward(input(&frags, &pos, &tri), &color, &color[1..], 1, None).unwrap_err();
    assert!(g.to_string().starts_with("grad_out"), "{g}");
}
