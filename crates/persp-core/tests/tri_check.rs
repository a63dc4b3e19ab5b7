//! `interpolate`, its derivatives and `texture_fragments` take the `tri` that was rasterized:
//! the weights come from the G-buffer's copy and the attribute rows from the argument, so other
//! indices of the same length are refused, naming `tri` and the first triangle that differs.

use persp_core::texture::{ColorSpace, Sampler, Texture, texture_fragments};
use persp_core::*;

const POS: [[f32; 4]; 4] = [[-1.0, -1.0, 0.0, 1.0], [1.0, -1.0, 0.0, 1.0], [1.0, 1.0, 0.5, 2.0], [-1.0, 1.0, 0.0, 1.0]];
const TRI: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

fn frags() -> Fragments {
    rasterize(&ClipMesh::new(&POS, &TRI).unwrap(), Resolution::new(8, 8).unwrap(), &RasterOptions::default()).unwrap()
}

#[test]
fn a_different_tri_of_the_same_length_is_refused() {
    let frags = frags();
    let values = [0.0f32, 1.0, 2.0, 3.0];
    let attr = Attributes::new(&values, 1).unwrap();
    // The same indices in another integer type are the same triangles.
    let wide: Vec<[i64; 3]> = TRI.iter().map(|t| t.map(i64::from)).collect();
    assert_eq!(
        interpolate(frags.view(), &wide, attr, InterpMode::Affine, None).unwrap(),
        interpolate(frags.view(), &TRI, attr, InterpMode::Affine, None).unwrap()
    );
    // Swapped triangles, rotated corners, another vertex: all valid indices, all refused.
    for (other, first) in [([[0u32, 2, 3], [0, 1, 2]], 0), ([[0, 1, 2], [2, 3, 0]], 1), ([[0, 1, 3], [0, 2, 3]], 0)] {
        for mode in [InterpMode::Perspective, InterpMode::Affine, InterpMode::Flat] {
            let e = interpolate(frags.view(), &other, attr, mode, None).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::Value);
            let m = e.to_string();
            assert!(m.starts_with("tri: ") && m.contains(&format!("triangle {first} is {:?}", other[first])), "{m}");
            let m = interpolate_with_derivatives(frags.view(), &other, attr, mode, None).unwrap_err().to_string();
            assert!(m.starts_with("tri: "), "{m}");
        }
        let tex = Texture::from_u8(&[0, 64, 128, 255], 2, 2, 1, ColorSpace::Linear).unwrap();
        let uv = [[0.0f32, 0.0]; 4];
        let m = texture_fragments(&tex, frags.view(), &other, &uv, &Sampler::default(), None).unwrap_err().to_string();
        assert!(m.starts_with("tri: "), "{m}");
    }
}
