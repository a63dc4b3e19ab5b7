//! Bad files give errors naming the file and the place, or warnings where the issue says so.

use std::path::{Path, PathBuf};

use persp_io::{IoError, load_mesh};

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn err(path: &Path) -> String {
    let e = load_mesh(path).unwrap_err().to_string();
    assert!(e.starts_with(&path.display().to_string()), "error does not name the file: {e}");
    e
}

const QUAD_OBJ: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl red\nf 1/1 2/2 3/3 4/4\n";

#[test]
fn obj_missing_mtl_and_texture_are_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let obj = write(dir.path(), "q.obj", QUAD_OBJ);
    let loaded = load_mesh(&obj).unwrap();
    assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
    assert!(loaded.warnings[0].contains("m.mtl"), "{:?}", loaded.warnings);
    assert_eq!(loaded.mesh.triangles().len(), 2);

    std::fs::create_dir(dir.path().join("tex")).unwrap();
    write(dir.path(), "m.mtl", "newmtl red\nKd 1 0 0\nmap_Kd tex/missing.png\n");
    let loaded = load_mesh(&obj).unwrap();
    assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
    assert!(loaded.warnings[0].contains("missing.png"), "{:?}", loaded.warnings);
    let m = &loaded.mesh.materials()[0];
    assert_eq!(m.diffuse, [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(m.texture_path.as_deref(), Some(dir.path().join("tex/missing.png").as_path()));
    assert!(m.texture.is_none());
}

#[test]
fn obj_mtl_parse_error_names_the_mtl_line() {
    let dir = tempfile::tempdir().unwrap();
    let obj = write(dir.path(), "q.obj", QUAD_OBJ);
    let mtl = write(dir.path(), "m.mtl", "newmtl red\n\nKd 1 zero 0\n");
    let e = load_mesh(&obj).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: line 3: ", mtl.display())), "{e}");
}

#[test]
fn obj_texture_relative_to_the_mtl_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("mat/tex")).unwrap();
    write(dir.path(), "q.obj", QUAD_OBJ.replace("mtllib m.mtl", "mtllib mat/m.mtl"));
    write(dir.path(), "mat/m.mtl", "newmtl red\nKd 1 0 0\nmap_Kd tex/t.png\n");
    image::RgbaImage::from_pixel(2, 1, image::Rgba([10, 20, 30, 255])).save(dir.path().join("mat/tex/t.png")).unwrap();
    let loaded = load_mesh(dir.path().join("q.obj")).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let tex = loaded.mesh.materials()[0].texture.as_ref().unwrap();
    assert_eq!((tex.width, tex.height, tex.texels[1]), (2, 1, [10, 20, 30, 255]));
}

const PLY_HEADER: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn ply_ascii_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "a.ply", format!("{PLY_HEADER}0 0 0\n1 0 0\n0 one 0\n3 0 1 2\n"));
    assert!(err(&p).contains(": line 12: element vertex 2 of 3"), "{}", err(&p));
    let p = write(dir.path(), "b.ply", format!("{PLY_HEADER}0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"));
    assert!(err(&p).contains(": line 13: face 0 refers to vertex 3, but there are 3 vertices"), "{}", err(&p));
    let p = write(dir.path(), "c.ply", PLY_HEADER.replace("format ascii 1.0", "format ascii one"));
    assert!(err(&p).contains(": line 2: "), "{}", err(&p));
}

fn binary_ply(big_endian: bool, faces: u32, claimed_vertices: u64) -> Vec<u8> {
    let order = if big_endian { "binary_big_endian" } else { "binary_little_endian" };
    let mut out = PLY_HEADER
        .replace("format ascii", &format!("format {order}"))
        .replace("element vertex 3", &format!("element vertex {claimed_vertices}"))
        .into_bytes();
    let f = |v: f32| {
        if big_endian { v.to_be_bytes() } else { v.to_le_bytes() }
    };
    let i = |v: i32| {
        if big_endian { v.to_be_bytes() } else { v.to_le_bytes() }
    };
    for p in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        p.iter().for_each(|&c| out.extend(f(c)));
    }
    for _ in 0..faces {
        out.extend([3u8]);
        [0, 1, 2].iter().for_each(|&v| out.extend(i(v)));
    }
    out
}

#[test]
fn ply_binary_both_endians_and_truncation_offset() {
    let dir = tempfile::tempdir().unwrap();
    for big in [false, true] {
        let p = write(dir.path(), "ok.ply", binary_ply(big, 1, 3));
        let mesh = load_mesh(&p).unwrap().mesh;
        assert_eq!(mesh.positions(), &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(mesh.triangles(), &[[0, 1, 2]]);
        let mut bytes = binary_ply(big, 1, 3);
        bytes.truncate(bytes.len() - 5);
        let header = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let p = write(dir.path(), "cut.ply", bytes);
        let e = err(&p);
        assert!(e.contains(&format!(": byte {}: element face 0 of 1: the file ends", header + 36)), "{e}");
    }
}

#[test]
fn ply_absurd_count_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "huge.ply", binary_ply(false, 1, 1 << 40));
    let e = load_mesh(&p).unwrap_err();
    assert!(matches!(e, IoError::Limit { .. }), "{e}");
    assert!(e.to_string().contains("declares 1099511627776 `vertex` elements"), "{e}");
}

#[test]
fn stl_truncated_binary_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = vec![0u8; 84 + 50 * 2 - 7];
    bytes[80] = 2;
    let p = write(dir.path(), "t.stl", bytes);
    assert!(err(&p).contains("declares 2 triangles (184 bytes), but the file has 177 bytes"), "{}", err(&p));
}

const GLTF: &str = r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
"bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"uri":"b.bin","byteLength":36}]}"#;

#[test]
fn gltf_missing_or_short_buffer_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "t.gltf", GLTF);
    assert!(err(&p).contains("buffer 0 ("), "{}", err(&p));
    assert!(err(&p).contains("b.bin"), "{}", err(&p));
    write(dir.path(), "b.bin", [0u8; 24]);
    assert!(err(&p).contains("declares 36 bytes but holds 24"), "{}", err(&p));
    let floats: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.].iter().flat_map(|f| f.to_le_bytes()).collect();
    write(dir.path(), "b.bin", floats);
    let mesh = load_mesh(&p).unwrap().mesh;
    assert_eq!(mesh.triangles(), &[[0, 1, 2]]);
    let p = write(dir.path(), "bad.gltf", &GLTF[..GLTF.len() - 10]);
    assert!(err(&p).contains("line 4 column"), "{}", err(&p));
}

#[test]
fn unknown_extension_and_missing_file() {
    let e = load_mesh("nowhere/x.obj").unwrap_err();
    assert!(matches!(e, IoError::Io { .. }) && e.to_string().starts_with("nowhere/x.obj: "), "{e}");
    assert!(load_mesh("x.fbx").unwrap_err().to_string().contains("unsupported: mesh format \"fbx\""));
}
