//! Bad input is an error that names the culprit, never a panic.

use persp_core::*;

const TRI: [[f32; 4]; 3] = [[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];

fn message<T: std::fmt::Debug>(r: Result<T>) -> String {
    r.expect_err("expected an error").to_string()
}

#[test]
fn a_non_finite_vertex_is_named() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut pos = TRI.to_vec();
        pos.push([0.0, 0.0, 0.0, 1.0]);
        pos[3][2] = bad;
        let m = message(ClipMesh::new(&pos, &[[0u32, 1, 2]]));
        assert!(m.contains("pos") && m.contains("vertex 3"), "{m}");
    }
}

#[test]
fn an_index_out_of_range_names_the_triangle() {
    let e = ClipMesh::new(&TRI, &[[0i64, 1, 2], [2, 1, 5]]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Index);
    let m = e.to_string();
    assert!(m.contains("triangle 1") && m.contains("vertex 5") && m.contains("3 vertices"), "{m}");
    let m = message(ClipMesh::new(&TRI, &[[0i32, -1, 2]]));
    assert!(m.contains("triangle 0") && m.contains("-1"), "{m}");
}

#[test]
fn resolutions_outside_the_limits_are_refused() {
    for (h, w) in [(0, 10), (10, 0), (-5, 10), (10, -1), (16_385, 10), (10, 1 << 40), (16_384, 16_384)] {
        let e = Resolution::new(h, w).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Value);
        assert!(e.to_string().starts_with("resolution:"), "{e}");
    }
    assert!(Resolution::new(16_384, 4096).is_ok());
}

#[test]
fn unknown_mode_names_are_refused() {
    assert!("Back".parse::<CullMode>().unwrap_err().to_string().contains("cull"));
    assert!("linear".parse::<InterpMode>().unwrap_err().to_string().contains("mode"));
}

#[test]
fn interpolate_checks_its_arguments() {
    let tri = [[0u32, 1, 2]];
    let frags = rasterize(&ClipMesh::new(&TRI, &tri).unwrap(), Resolution::new(8, 8).unwrap(), &RasterOptions::default()).unwrap();
    let attr = [1.0f32; 6];
    let a2 = Attributes::new(&attr, 2).unwrap();
    assert!(message(Attributes::new(&attr, 4)).contains("attr"));
    assert!(message(Attributes::new(&attr, 0)).contains("attr"));
    // tri of the wrong length.
    let m = message(interpolate(frags.view(), &[[0u32, 1, 2], [0, 1, 2]], a2, InterpMode::Perspective, None));
    assert!(m.contains("tri") && m.contains("1 triangles"), "{m}");
    // attr with too few rows for the indices.
    let short = Attributes::new(&attr[..4], 2).unwrap();
    let e = interpolate(frags.view(), &tri, short, InterpMode::Perspective, None).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Index);
    assert!(e.to_string().starts_with("attr:"), "{e}");
    // A G-buffer whose ids were tampered with.
    let mut bad = frags.clone();
    bad.tri_id[5] = 9;
    let m = message(interpolate(bad.view(), &tri, a2, InterpMode::Perspective, None));
    assert!(m.contains("pixel 5") && m.contains("triangle 9") && m.contains("1 triangles"), "{m}");
}

#[test]
fn output_buffers_of_the_wrong_size_are_refused() {
    let mesh = ClipMesh::new(&TRI, &[[0u32, 1, 2]]).unwrap();
    let mut frags = rasterize(&mesh, Resolution::new(8, 8).unwrap(), &RasterOptions::default()).unwrap();
    let (out, triangles) = frags.split_mut();
    let m = message(rasterize_into(&mesh, Resolution::new(8, 9).unwrap(), &RasterOptions::default(), out, triangles));
    assert!(m.contains("tri_id") && m.contains("72 pixels"), "{m}");
}

#[test]
fn thread_counts_are_checked() {
    let mesh = ClipMesh::new(&TRI, &[[0u32, 1, 2]]).unwrap();
    let opts = RasterOptions { threads: Some(0), ..Default::default() };
    assert!(message(rasterize(&mesh, Resolution::new(8, 8).unwrap(), &opts)).contains("threads"));
}

#[test]
fn empty_inputs_are_fine() {
    let mesh = ClipMesh::new(&[], &[] as &[[u32; 3]]).unwrap();
    let frags = rasterize(&mesh, Resolution::new(3, 5).unwrap(), &RasterOptions::default()).unwrap();
    assert!(frags.tri_id.iter().all(|&t| t == -1));
    assert!(frags.depth.iter().all(|&d| d == f32::INFINITY));
}
