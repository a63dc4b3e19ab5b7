"""Loaders cross-checked against trimesh on files the tests write (meshgen.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import persp

sys.path.insert(0, str(Path(__file__).parent))
import meshgen  # noqa: E402

trimesh = pytest.importorskip("trimesh")


def corner_sets(pos, tri, extra=None, digits=5):
    """Triangles as sorted tuples of rounded corners, each rotated to start at its smallest
    corner (keeping the cyclic order, so winding is compared too)."""
    pos = np.asarray(pos, np.float64)
    if extra is not None:
        pos = np.concatenate([pos, np.asarray(extra, np.float64)], axis=1)
    out = []
    for t in np.asarray(tri):
        c = [tuple(np.round(pos[i], digits)) for i in t]
        k = min(range(3), key=lambda j: c[j])
        out.append(tuple(c[k:] + c[:k]))
    return sorted(out)


def test_obj_unifies_index_streams_and_reads_the_texture(tmp_path):
    path = meshgen.write_obj_sphere(tmp_path)
    ours = persp.load_mesh(path)
    ref = trimesh.load(path, force="mesh", process=False)
    assert len(ours.triangles) == len(ref.faces)
    # Positions + uvs per corner agree (the v/vt streams really differ at the seam); trimesh keeps
    # OBJ's bottom-left uv origin, persp hands out the top-left one (v -> 1 - v).
    ref_uv = np.asarray(ref.visual.uv, np.float64) * [1, -1] + [0, 1]
    assert corner_sets(ours.positions, ours.triangles, ours.uvs) == corner_sets(ref.vertices, ref.faces, ref_uv)
    nrm = ours.normals[ours.triangles].reshape(-1, 3)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1, atol=1e-5)
    mat = ours.materials[ours.material_ids[0]]
    assert mat.texture_path == str(tmp_path / "mat" / "tex" / "checker.png")
    assert mat.texture.shape == (64, 64, 4)
    # (trimesh resolves map_Kd against the OBJ's folder, not the MTL's: read the PNG with PIL.)
    PIL = pytest.importorskip("PIL.Image")
    assert np.array_equal(mat.texture, np.asarray(PIL.open(mat.texture_path).convert("RGBA")))


def test_obj_polygons_are_triangulated(tmp_path):
    path = meshgen.write_obj_cube_quads(tmp_path / "cube.obj")
    ours = persp.load_mesh(path)
    ref = trimesh.load(path, force="mesh", process=False)
    assert len(ours.triangles) == 12
    assert corner_sets(ours.positions, ours.triangles) == corner_sets(ref.vertices, ref.faces)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_all_encodings(tmp_path, fmt):
    pos, colors, tri = meshgen.torus()
    _, normals, _, _ = meshgen.uv_sphere(15, 33)  # any unit vectors of the right count
    normals = normals[: len(pos)]
    path = meshgen.write_ply(tmp_path / f"t_{fmt}.ply", pos, tri, colors=colors, normals=normals, fmt=fmt)
    ours = persp.load_mesh(path)
    ref = trimesh.load(path, process=False)
    assert np.array_equal(ours.positions, np.asarray(ref.vertices, np.float32))
    assert np.array_equal(ours.triangles, ref.faces)
    assert np.array_equal(np.round(ours.colors * 255).astype(np.uint8), ref.visual.vertex_colors)
    assert np.allclose(ours.normals, normals, atol=1e-7)


@pytest.mark.parametrize("binary", [True, False])
def test_stl_binary_and_ascii(tmp_path, binary):
    pos, quads = meshgen.cube()
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    path = meshgen.write_stl(tmp_path / "c.stl", pos, tri, binary=binary)
    ours = persp.load_mesh(path)
    ref = trimesh.load(path)
    assert len(ours.positions) == 8  # corners merged
    assert ours.normals is None
    assert corner_sets(ours.positions, ours.triangles) == corner_sets(ref.vertices, ref.faces)


@pytest.mark.parametrize("glb", [False, True])
@pytest.mark.parametrize("index_type", [5121, 5123, 5125])
def test_gltf_scene_with_transforms(tmp_path, glb, index_type):
    tex = tmp_path / "checker.png"
    texels = meshgen.checker_png(tex)
    path = meshgen.write_gltf(tmp_path / ("s.glb" if glb else "s.gltf"), glb=glb, texture_png=tex, index_type=index_type)
    ours = persp.load_mesh(path)
    ref = trimesh.load(path).to_geometry()
    assert corner_sets(ours.positions, ours.triangles, digits=4) == corner_sets(ref.vertices, ref.faces, digits=4)
    # glTF's top-left uvs come back as stored: the generator's bottom-left uvs with v -> 1 - v
    # (the sphere is the first node in depth-first order, so its vertices come first).
    sphere = ours.material_ids == 0
    _, _, suv, _ = meshgen.uv_sphere(*((6, 8) if index_type == 5121 else (8, 16)), 0.5)
    assert np.allclose(ours.uvs[: len(suv)], suv * [1, -1] + [0, 1], atol=1e-6)
    assert np.array_equal(ours.materials[0].texture, texels)
    # COLOR_0 on the torus (RGB, alpha filled with 1).
    torus = np.unique(ours.triangles[~sphere])
    assert np.all(ours.colors[torus, 3] == 1) and ours.colors[torus, :3].std() > 0.1


def test_missing_texture_warns_and_falls_back(tmp_path):
    path = meshgen.write_obj_sphere(tmp_path, texture=False)
    (tmp_path / "mat" / "sphere.mtl").write_text("newmtl checker\nKd 0.2 0.4 0.6\nmap_Kd tex/gone.png\n")
    with pytest.warns(persp.PerspWarning, match="gone.png"):
        mesh = persp.load_mesh(path)
    assert mesh.materials[0].texture is None
    assert mesh.materials[0].diffuse == pytest.approx((0.2, 0.4, 0.6, 1.0))
    img = persp.render(mesh, size=(16, 16), shade="albedo", background="black")
    # The linear Kd, sRGB-encoded (IEC 61966-2-1; all three are above the linear segment).
    assert np.allclose(img[8, 8], 1.055 * np.array([0.2, 0.4, 0.6]) ** (1 / 2.4) - 0.055, atol=1e-6)


def test_bad_files_raise_with_the_place(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n")
    with pytest.raises(ValueError, match=r"bad.obj: line 3: "):
        persp.load_mesh(bad)
    pos, colors, tri = meshgen.torus()
    ply = meshgen.write_ply(tmp_path / "cut.ply", pos, tri, fmt="binary_little_endian")
    data = ply.read_bytes()
    ply.write_bytes(data[:-7])
    with pytest.raises(ValueError, match=r"cut.ply: byte \d+: element face 1023 of 1024"):
        persp.load_mesh(ply)
    huge = tmp_path / "huge.ply"
    huge.write_bytes(data.replace(b"element vertex 512", b"element vertex 99999999999", 1))
    with pytest.raises(ValueError, match="declares 99999999999 `vertex` elements"):
        persp.load_mesh(huge)
    with pytest.raises(FileNotFoundError):
        persp.load_mesh(tmp_path / "nope.stl")
    with pytest.raises(ValueError, match="unsupported: mesh format"):
        persp.load_mesh(tmp_path / "x.fbx")
