//! An 8-bit texture's samplers read level 0 as its bytes through a decode table
//! (`texture::level`); they must give the same bits as the float texture made from the decoded
//! level 0, which reads `f32`s (its mip chain is built from the same values, so every level but
//! the read of level 0 is the same). Both paths of each build: the per-sample reads (any size,
//! channel count and wrap) and the eight-sample reads (`quads8`: RGBA, powers of two, repeat).

mod common;

use common::*;
use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, Wrap, sample, texture_fragments};

/// `tex` and its float twin (level 0's decoded values, their own chain).
fn twins(rng: &mut Rng, w: usize, h: usize, channels: usize, space: ColorSpace) -> (Texture, Texture) {
    let data: Vec<u8> = (0..w * h * channels).map(|_| rng.uniform(0.0, 255.99) as u8).collect();
    let bytes = Texture::from_u8(&data, w, h, channels, space).unwrap();
    let float = Texture::from_f32(&bytes.levels()[0].data, w, h, channels).unwrap();
    assert_eq!(bytes.levels(), float.levels(), "the twins' chains");
    (bytes, float)
}

fn assert_same_bits(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.to_bits() == y.to_bits(), "{what}, value {i}: 8-bit level 0 {x}, float {y}");
    }
}

#[test]
fn eight_bit_level_0_samples_as_its_decoded_floats() {
    let mut rng = Rng::new(5);
    let n = 400;
    let uv: Vec<[f32; 2]> = (0..n).map(|_| [rng.uniform(-2.0, 3.0) as f32, rng.uniform(-2.0, 3.0) as f32]).collect();
    // Footprints from well under a texel (level 0) to many (the upper levels, with both levels
    // of a trilinear read and anisotropic probes).
    let d = |rng: &mut Rng| -> Vec<[f32; 2]> {
        (0..n).map(|_| [rng.uniform(-0.08, 0.08) as f32, rng.uniform(-0.08, 0.08) as f32].map(|v| v * v * 10.0)).collect()
    };
    let (dx, dy) = (d(&mut rng), d(&mut rng));
    let wraps = [[Wrap::Repeat; 2], [Wrap::ClampToEdge; 2], [Wrap::Mirror; 2], [Wrap::Border; 2], [Wrap::Repeat, Wrap::Border]];
    for space in [ColorSpace::Srgb, ColorSpace::Linear] {
        for channels in 1..=4 {
            for (w, h) in [(37, 23), (64, 32)] {
                let (bytes, float) = twins(&mut rng, w, h, channels, space);
                for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
                    for wrap in wraps {
                        let sampler = Sampler { filter, wrap, border: [0.25, 0.5, 0.75, 1.0], max_anisotropy: 8 };
                        let what = format!("{space:?}, {channels} channels, {w} x {h}, {sampler:?}");
                        let got = sample(&bytes, &uv, Some((&dx, &dy)), &sampler, Some(1)).unwrap();
                        let want = sample(&float, &uv, Some((&dx, &dy)), &sampler, Some(1)).unwrap();
                        assert_same_bits(&got, &want, &what);
                    }
                }
            }
        }
    }
}

#[test]
fn eight_bit_level_0_samples_as_its_decoded_floats_from_a_gbuffer() {
    let mut rng = Rng::new(9);
    let (frags, tri, uv) = textured_soup(&mut rng, 120, (70, 96));
    for (w, h) in [(64, 128), (29, 31)] {
        let (bytes, float) = twins(&mut rng, w, h, 4, ColorSpace::Srgb);
        for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
            let sampler = Sampler { filter, ..Sampler::default() };
            let got = texture_fragments(&bytes, frags.view(), &tri, &uv, &sampler, Some(2)).unwrap();
            let want = texture_fragments(&float, frags.view(), &tri, &uv, &sampler, Some(2)).unwrap();
            assert_same_bits(&got, &want, &format!("{w} x {h}, {filter:?}"));
        }
    }
}
