//! `texture_backward` against identities that do not use its code: texture sampling is linear in
//! the texels (and the mip chain linear in the base), so for any texel perturbation `d`,
//! `<grad_out, sample(d)> = <grad_tex, d>`, where `sample(d)` is the forward's own f32 read of a
//! texture holding `d` (its chain built by the forward's downsample). Plus determinism across
//! thread counts and runs, and the errors.

use persp_core::grad::texture_backward;
use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, Wrap, sample};

/// A small deterministic generator of uniform values in `[0, 1)`.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// uv, d/dx and d/dy per point.
type Points = (Vec<[f32; 2]>, Vec<[f32; 2]>, Vec<[f32; 2]>);

/// Coordinates over a few periods, and derivatives whose footprints span magnification to beyond
/// the last level, anisotropic ones included.
fn points(rng: &mut Lcg, n: usize, side: usize) -> Points {
    let uv = (0..n).map(|_| [(rng.next() * 4.0 - 1.5) as f32, (rng.next() * 4.0 - 1.5) as f32]).collect();
    let mut deriv = |_| {
        let len = 2f64.powf(rng.next() * 6.0 - 2.0) / side as f64;
        let angle = rng.next() * std::f64::consts::TAU;
        [(len * angle.cos()) as f32, (len * angle.sin()) as f32]
    };
    let dx = (0..n).map(&mut deriv).collect();
    let dy = (0..n).map(|i| if i % 3 == 0 { [0.0, 0.0] } else { deriv(i) }).collect();
    (uv, dx, dy)
}

fn wide(v: &[[f32; 2]]) -> Vec<[f64; 2]> {
    v.iter().map(|p| p.map(f64::from)).collect()
}

#[test]
fn texel_gradients_satisfy_the_adjoint_identity() {
    let mut rng = Lcg(3);
    for (w, h, c) in [(8, 8, 1), (7, 5, 3), (16, 4, 4), (9, 13, 2), (1, 1, 1)] {
        let (uv, dx, dy) = points(&mut rng, 600, w.max(h));
        let d: Vec<f32> = (0..w * h * c).map(|_| (rng.next() * 2.0 - 1.0) as f32).collect();
        let perturbation = Texture::from_f32(&d, w, h, c).unwrap();
        let base = Texture::from_f32(&vec![0.25; w * h * c], w, h, c).unwrap();
        let g: Vec<f64> = (0..uv.len() * c).map(|_| rng.next() * 2.0 - 1.0).collect();
        for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
            for wrap in [[Wrap::Repeat; 2], [Wrap::ClampToEdge; 2], [Wrap::Mirror; 2], [Wrap::Border; 2], [Wrap::Mirror, Wrap::Border]] {
                let s = Sampler { filter, wrap, border: [0.75, -0.5, 2.0, 1.0], max_anisotropy: 8 };
                for derivatives in [None, Some((&dx[..], &dy[..]))] {
                    let out = sample(&perturbation, &uv, derivatives, &s, Some(2)).unwrap();
                    // The border color is a constant: take its part out with a zero texture's read.
                    let zero = sample(&Texture::from_f32(&vec![0.0; w * h * c], w, h, c).unwrap(), &uv, derivatives, &s, Some(2)).unwrap();
                    let lhs: f64 = g.iter().zip(out.iter().zip(&zero)).map(|(g, (o, z))| g * (*o as f64 - *z as f64)).sum();
                    let scale: f64 = g.iter().map(|g| g.abs()).sum();
                    let d64 = derivatives.map(|_| (wide(&dx), wide(&dy)));
                    let grads = texture_backward(&g, &base, &wide(&uv), d64.as_ref().map(|(a, b)| (&a[..], &b[..])), &s, Some(2)).unwrap();
                    let rhs: f64 = grads.tex.iter().zip(&d).map(|(g, &d)| g * d as f64).sum();
                    assert!(
                        (lhs - rhs).abs() <= 2e-6 * scale,
                        "{w} x {h} x {c} {filter:?} {wrap:?} derivatives {}: {lhs} vs {rhs}",
                        derivatives.is_some()
                    );
                }
            }
        }
    }
}

#[test]
fn gradients_are_the_same_bytes_for_any_thread_count_and_run() {
    let mut rng = Lcg(11);
    let (w, h, c) = (37, 29, 3);
    let texels: Vec<f32> = (0..w * h * c).map(|_| rng.next() as f32).collect();
    let tex = Texture::from_f32(&texels, w, h, c).unwrap();
    // More than one wave of units (64 x 1024 samples), so the wave boundary is crossed.
    let (uv, dx, dy) = points(&mut rng, 70_000, w);
    let (uv, dx, dy) = (wide(&uv), wide(&dx), wide(&dy));
    let g: Vec<f64> = (0..uv.len() * c).map(|_| rng.next() - 0.5).collect();
    for filter in [Filter::Trilinear, Filter::Anisotropic] {
        let s = Sampler { filter, ..Default::default() };
        let run = |threads| texture_backward(&g, &tex, &uv, Some((&dx, &dy)), &s, Some(threads)).unwrap();
        let bits = |v: &persp_core::TextureGradients| {
            let pairs = |p: &Vec<[f64; 2]>| p.iter().flat_map(|x| x.map(f64::to_bits)).collect::<Vec<_>>();
            (
                v.tex.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                pairs(&v.uv),
                pairs(v.uv_dx.as_ref().unwrap()),
                pairs(v.uv_dy.as_ref().unwrap()),
            )
        };
        let one = bits(&run(1));
        for threads in [2, 3, 1, 2] {
            assert!(bits(&run(threads)) == one, "{filter:?} at {threads} threads");
        }
    }
}

#[test]
fn bad_input_names_the_argument() {
    let tex = Texture::from_f32(&[0.0; 12], 2, 2, 3).unwrap();
    let s = Sampler::default();
    let uv = [[0.5, 0.5]; 2];
    let err = |e: persp_core::Error| e.to_string();
    let srgb = Texture::from_u8(&[0; 12], 2, 2, 3, ColorSpace::Srgb).unwrap();
    let msg = err(texture_backward(&[0.0; 6], &srgb, &uv, None, &s, None).unwrap_err());
    assert!(msg.starts_with("tex:") && msg.contains("color_space=\"linear\""), "{msg}");
    let levels = Texture::from_levels(tex.levels().to_vec(), 3).unwrap();
    assert!(err(texture_backward(&[0.0; 6], &levels, &uv, None, &s, None).unwrap_err()).starts_with("tex:"));
    assert!(err(texture_backward(&[0.0; 5], &tex, &uv, None, &s, None).unwrap_err()).starts_with("grad_out:"));
    let mut g = [0.0; 6];
    g[4] = f64::NAN;
    assert!(err(texture_backward(&g, &tex, &uv, None, &s, None).unwrap_err()).starts_with("grad_out:"));
    let short = [[0.0; 2]; 1];
    assert!(err(texture_backward(&[0.0; 6], &tex, &uv, Some((&short, &uv)), &s, None).unwrap_err()).starts_with("uv_dx:"));
    let inf = [[0.0, f64::INFINITY]; 2];
    assert!(err(texture_backward(&[0.0; 6], &tex, &inf, None, &s, None).unwrap_err()).starts_with("uv:"));
    assert!(err(texture_backward(&[0.0; 6], &tex, &uv, Some((&uv, &inf)), &s, None).unwrap_err()).starts_with("uv_dy:"));
}
