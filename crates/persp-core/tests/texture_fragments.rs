//! `texture_fragments` (sampling straight from the G-buffer) against the two-step path it fuses:
//! `interpolate_with_derivatives` then `sample`. On covered pixels the two must agree bit for
//! bit (the fused op promises the same values); empty pixels must be 0. The two-step path is
//! itself checked against float64 references (`texture_derivatives.rs`,
//! `tests/test_texture.py`). Plus the fused op's argument checks.

mod common;

use common::*;
use persp_core::texture::{ColorSpace, Filter, Sampler, Texture, Wrap, sample, texture_fragments, texture_fragments_into};
use persp_core::{Attributes, ClipMesh, Error, Fragments, InterpMode, RasterOptions, Resolution, interpolate_with_derivatives, rasterize};

/// A texture of `channels` random 8-bit values, `w x h` (not powers of two).
fn random_texture(rng: &mut Rng, w: usize, h: usize, channels: usize) -> Texture {
    let data: Vec<u8> = (0..w * h * channels).map(|_| rng.uniform(0.0, 255.99) as u8).collect();
    Texture::from_u8(&data, w, h, channels, ColorSpace::Srgb).unwrap()
}

/// The fused result and the two-step one, compared pixel by pixel.
fn assert_same_as_two_steps(frags: &Fragments, tri: &[[u32; 3]], uv: &[[f32; 2]], tex: &Texture, sampler: &Sampler) {
    let c = tex.channels();
    let fused = texture_fragments(tex, frags.view(), tri, uv, sampler, Some(2)).unwrap();
    let attr = Attributes::new(uv.as_flattened(), 2).unwrap();
    let two = interpolate_with_derivatives(frags.view(), tri, attr, InterpMode::Perspective, Some(2)).unwrap();
    let pairs = |v: &[f32]| v.as_chunks::<2>().0.to_vec();
    let (at, dx, dy) = (pairs(&two.values), pairs(&two.d_dx), pairs(&two.d_dy));
    let reference = sample(tex, &at, Some((&dx, &dy)), sampler, Some(1)).unwrap();
    let mut covered = 0;
    for (p, &t) in frags.tri_id.iter().enumerate() {
        let (got, want) = (&fused[p * c..][..c], &reference[p * c..][..c]);
        if t < 0 {
            assert!(got.iter().all(|&v| v == 0.0), "empty pixel {p}: {got:?}");
            continue;
        }
        covered += 1;
        let same = got.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{sampler:?}, pixel {p}: fused {got:?}, two steps {want:?}");
    }
    assert!(covered > frags.tri_id.len() / 10, "the scene should cover a good part of the image");
    // Into a reused buffer (streaming stores): the same bytes.
    let mut reused = vec![f32::NAN; fused.len()];
    texture_fragments_into(tex, frags.view(), tri, uv, sampler, Some(1), &mut reused).unwrap();
    assert!(reused.iter().zip(&fused).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn fused_equals_interpolate_then_sample_on_a_soup() {
    let mut rng = Rng::new(11);
    let (frags, tri, uv) = textured_soup(&mut rng, 150, (90, 117));
    for channels in 1..=4 {
        let tex = random_texture(&mut rng, 37, 23, channels);
        for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
            for wrap in [[Wrap::Repeat; 2], [Wrap::ClampToEdge; 2], [Wrap::Mirror; 2], [Wrap::Border; 2], [Wrap::Repeat, Wrap::Border]] {
                let sampler = Sampler { filter, wrap, border: [0.25, 0.5, 0.75, 1.0], max_anisotropy: 8 };
                assert_same_as_two_steps(&frags, &tri, &uv, &tex, &sampler);
            }
        }
    }
}

#[test]
fn fused_equals_two_steps_on_a_near_clipped_ground_plane() {
    // From behind the camera to the horizon: every level of detail, near-clipped triangles.
    let aspect = 1.6;
    let p = |x, z| project([x, -1.5, z], aspect, 0.1, 1000.0);
    let pos = vec![p(-200.0, 5.0), p(200.0, 5.0), p(200.0, -400.0), p(-200.0, -400.0)];
    let tri = vec![[0, 1, 2], [0, 2, 3]];
    let uv = vec![[-50.0, 1.25], [50.0, 1.25], [50.0, -100.0], [-50.0, -100.0]];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(100, 160).unwrap(), &RasterOptions::default()).unwrap();
    assert!(!frags.triangles.pieces_of(0).is_empty(), "the plane should be near-clipped");
    let tex = random_texture(&mut Rng::new(3), 64, 64, 4);
    for filter in [Filter::Trilinear, Filter::Anisotropic] {
        assert_same_as_two_steps(&frags, &tri, &uv, &tex, &Sampler { filter, ..Default::default() });
    }
}

/// A small scene and its inputs, for the error cases.
fn small() -> (Fragments, Vec<[u32; 3]>, Vec<[f32; 2]>, Texture) {
    let pos = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
    let tri = vec![[0u32, 1, 2]];
    let frags = rasterize(&ClipMesh::new(&pos, &tri).unwrap(), Resolution::new(8, 8).unwrap(), &RasterOptions::default()).unwrap();
    let tex = Texture::from_u8(&[0, 64, 128, 255], 2, 2, 1, ColorSpace::Linear).unwrap();
    (frags, tri, vec![[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]], tex)
}

#[test]
fn bad_arguments_are_named() {
    let (frags, tri, uv, tex) = small();
    let s = Sampler::default();
    let arg = |e: Error| match e {
        Error::Shape { arg, .. }
        | Error::NonFinite { arg, .. }
        | Error::IndexOutOfRange { arg, .. }
        | Error::Argument { arg, .. }
        | Error::Unsupported { arg, .. }
        | Error::Limit { arg, .. }
        | Error::OutOfMemory { arg, .. } => arg,
    };
    // Fewer uv rows than the triangles index.
    let e = texture_fragments(&tex, frags.view(), &tri, &uv[..2], &s, None).unwrap_err();
    assert!(matches!(e, Error::IndexOutOfRange { arg: "uv", index: 2, .. }), "{e}");
    // Not the triangles that were rasterized.
    let two = vec![tri[0], tri[0]];
    assert_eq!(arg(texture_fragments(&tex, frags.view(), &two, &uv, &s, None).unwrap_err()), "tri");
    // A non-finite coordinate, and one whose interpolation overflows.
    let nan = vec![uv[0], [f32::NAN, 0.0], uv[2]];
    let e = texture_fragments(&tex, frags.view(), &tri, &nan, &s, None).unwrap_err();
    assert!(matches!(e, Error::NonFinite { arg: "uv", index: 1, .. }), "{e}");
    // A triangle about a pixel across whose u goes from -MAX to MAX: u changes by more than
    // f32::MAX per pixel.
    let tiny = [[-0.15, -0.15, 0.0, 1.0], [0.15, -0.15, 0.0, 1.0], [0.0, 0.15, 0.0, 1.0]];
    let small = rasterize(&ClipMesh::new(&tiny, &tri).unwrap(), Resolution::new(8, 8).unwrap(), &RasterOptions::default()).unwrap();
    assert!(small.tri_id.contains(&0));
    let huge = vec![[-f32::MAX, 0.0], [f32::MAX, 0.0], [0.0, 0.0]];
    let e = texture_fragments(&tex, small.view(), &tri, &huge, &s, None).unwrap_err();
    assert!(matches!(e, Error::NonFinite { arg: "uv", .. }), "{e}");
    assert!(e.to_string().contains("row"), "{e}");
    // A bad sampler and a short output.
    let bad = Sampler { max_anisotropy: 0, ..s };
    assert_eq!(arg(texture_fragments(&tex, frags.view(), &tri, &uv, &bad, None).unwrap_err()), "max_anisotropy");
    let mut short = vec![0.0; 63];
    assert_eq!(arg(texture_fragments_into(&tex, frags.view(), &tri, &uv, &s, None, &mut short).unwrap_err()), "out");
    assert_eq!(arg(texture_fragments(&tex, frags.view(), &tri, &uv, &s, Some(0)).unwrap_err()), "threads");
}

#[test]
fn a_tri_id_naming_no_triangle_is_reported_with_its_pixel() {
    let (mut frags, tri, uv, tex) = small();
    frags.tri_id[37] = 5;
    frags.tri_id[50] = -7;
    let e = texture_fragments(&tex, frags.view(), &tri, &uv, &Sampler::default(), Some(2)).unwrap_err();
    assert!(matches!(e, Error::IndexOutOfRange { arg: "frags.tri_id", element: 37, index: 5, count: 1, .. }), "{e}");
}
