"""persp.render, persp.save and `persp render` against a float64 numpy ray cast and independent
readers (PIL, numpy)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

import persp
from persp import _persp

sys.path.insert(0, str(Path(__file__).parent))
import meshgen  # noqa: E402

AMBIENT = 0.15  # persp_io::shade::AMBIENT


def srgb_encode(x):
    """Linear light to sRGB (IEC 61966-2-1) in float64: the lit shades' output encoding."""
    x = np.clip(np.asarray(x, np.float64), 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def ray_cast(pos, tri, cam, h, w):
    """Per pixel: nearest hit triangle (-1 for none), barycentrics, smallest barycentric and
    hit point, by Moller-Trumbore in float64 from the camera through each pixel center."""
    inv = np.linalg.inv(cam.clip_from_world((h, w), points=pos))
    c, r = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    ndc = np.stack([2 * c / w - 1, 1 - 2 * r / h], -1).reshape(-1, 2)
    near = np.column_stack([ndc, -np.ones(len(ndc)), np.ones(len(ndc))]) @ inv.T
    far = np.column_stack([ndc, np.ones(len(ndc)), np.ones(len(ndc))]) @ inv.T
    o = near[:, :3] / near[:, 3:]
    d = far[:, :3] / far[:, 3:] - o
    p = np.asarray(pos, np.float64)
    a, b, cc = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    e1, e2 = b - a, cc - a
    best = np.full(len(o), np.inf)
    ids = np.full(len(o), -1)
    bary = np.zeros((len(o), 3))
    for k in range(len(tri)):
        pv = np.cross(d, e2[k])
        det = pv @ e1[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            tv = o - a[k]
            u = np.einsum("ij,ij->i", tv, pv) / det
            qv = np.cross(tv, e1[k])
            v = np.einsum("ij,ij->i", d, qv) / det
            t = qv @ e2[k] / det
        hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < best)
        best[hit], ids[hit] = t[hit], k
        bary[hit] = np.column_stack([1 - u - v, u, v])[hit]
    return ids.reshape(h, w), bary.reshape(h, w, 3), (o + best[:, None] * d).reshape(h, w, 3)


def test_lambert_sphere_matches_the_ray_cast(tmp_path):
    path = meshgen.write_obj_sphere(tmp_path, texture=False)
    (tmp_path / "mat" / "sphere.mtl").write_text("newmtl checker\nKd 0.9 0.6 0.3\n")
    mesh = persp.load_mesh(path)
    h, w = 40, 48
    cam = persp.Camera.look_at((0.8, 0.6, 3.0), (0, 0, 0))
    # Pixel centres against the ray cast: without antialiasing, which blends them at silhouettes.
    img, g = persp.render(mesh, cam, (h, w), gbuffer=True, aa=False)
    ids, bary, hit = ray_cast(mesh.positions, mesh.triangles, cam, h, w)
    # Centers well inside a triangle: coverage snaps vertices to 1/256 pixel, so centers within
    # that of an edge may go to the neighbor (a few 1e-3 in barycentric units near a vertex).
    clear = (ids >= 0) & (bary.min(-1) > 1e-2)
    assert clear.sum() > 500
    assert np.array_equal(g["tri_id"][clear], ids[clear])
    assert np.abs(g["bary"][clear] - bary[clear]).max() < 1e-4
    assert np.abs(g["position"][clear] - hit[clear]).max() < 1e-4
    assert np.all(g["tri_id"][ids < 0] == -1) or (g["tri_id"][ids < 0] >= 0).sum() < 40  # silhouette pixels only
    n = np.einsum("hwk,hwkc->hwc", bary, mesh.normals[mesh.triangles[np.maximum(ids, 0)]])
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    light = cam.eye - hit
    light /= np.linalg.norm(light, axis=-1, keepdims=True)
    ndl = np.abs(np.sum(n * light, -1))
    # Linear-light shading of the linear Kd, sRGB-encoded (docs/conventions.md, colour).
    want = srgb_encode(np.array([0.9, 0.6, 0.3]) * (AMBIENT + (1 - AMBIENT) * ndl)[..., None])
    assert np.abs(img[clear] - want[clear]).max() < 1e-4
    assert np.all(img[ids < 0][g["tri_id"][ids < 0] < 0] == 1.0)  # white background


def meshes(folder: Path):
    """Every generated mesh, through every loader."""
    pos, colors, tri = meshgen.torus()
    cpos, quads = meshgen.cube()
    ctri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tex = folder / "checker.png"
    meshgen.checker_png(tex)
    return {
        "sphere_obj": meshgen.write_obj_sphere(folder / "obj"),
        "torus_ply": meshgen.write_ply(folder / "torus.ply", pos, tri, colors=colors, fmt="binary_big_endian"),
        "cube_stl": meshgen.write_stl(folder / "cube.stl", cpos, ctri),
        "scene_glb": meshgen.write_gltf(folder / "scene.glb", glb=True, texture_png=tex),
    }


@pytest.mark.parametrize("shade", persp.SHADES)
def test_every_shade_mode_on_every_mesh(tmp_path, shade):
    out = Path(os.environ.get("PERSP_TEST_IMAGES", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    for name, path in meshes(tmp_path).items():
        mesh = persp.load_mesh(path)
        if shade == "uv" and mesh.uvs is None:
            with pytest.raises(ValueError, match="needs texture coordinates"):
                persp.render(mesh, size=(8, 8), shade=shade)
            continue
        img, g = persp.render(mesh, size=(96, 128), shade=shade, legend=True, gbuffer=True)
        assert img.shape == (96, 128, 3) and img.dtype == np.float32
        assert 0 <= img.min() and img.max() <= 1
        covered = g["tri_id"] >= 0
        assert 0.1 < covered.mean() < 0.95, "the default framing shows the whole mesh"
        if (name, shade) != ("cube_stl", "albedo"):  # one gray material: flat is right
            assert img[covered].std() > 0.01, f"{name}/{shade} is flat"
        persp.save(out / f"{name}_{shade}.png", img)


def test_triangle_ids_and_transparent_background():
    pos, colors, tri = meshgen.torus()
    img, g = persp.render((pos, tri), size=(64, 64), shade="triangle", background="transparent", gbuffer=True, aa=False)
    assert img.shape == (64, 64, 4)
    assert np.array_equal(img[..., 3] > 0, g["tri_id"] >= 0)
    # One color per triangle id, and different ids look different.
    ids = g["tri_id"]
    for t in np.unique(ids[ids >= 0])[:50]:
        assert np.ptp(img[ids == t][:, :3], axis=0).max() == 0
    a, b = img[ids == ids[ids >= 0][0]][0, :3], img[ids == ids[ids >= 0][0] + 1]
    if len(b):
        assert np.abs(a - b[0, :3]).max() > 0.05


def test_depth_gray_is_the_view_depth():
    pos, _, tri = meshgen.torus()
    img, g = persp.render((pos, tri), size=(48, 48), shade="depth", colormap="gray", gbuffer=True, aa=False)
    vd, cov = g["view_depth"], g["tri_id"] >= 0
    lo, hi = vd[cov].min(), vd[cov].max()
    assert img.shape == (48, 48)
    assert np.allclose(img[cov], (vd[cov] - lo) / (hi - lo), atol=1e-6)
    # view depth = distance along the camera's axis
    cam = persp.Camera.fit((pos, tri))
    assert np.allclose(vd[cov], (g["position"][cov] - cam.eye) @ cam.forward, atol=1e-4)


def test_save_png_npz_and_no_partial_files(tmp_path):
    PIL = pytest.importorskip("PIL.Image")
    rgb = np.random.default_rng(0).random((5, 7, 3)).astype(np.float32)
    persp.save(tmp_path / "a.png", rgb)
    assert np.array_equal(np.asarray(PIL.open(tmp_path / "a.png")), np.round(rgb * 255).astype(np.uint8))
    depth = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4)
    persp.save(tmp_path / "d.png", depth)
    back = PIL.open(tmp_path / "d.png")
    assert back.mode.startswith("I;16") or back.mode == "I"
    assert np.array_equal(np.asarray(back).astype(np.int64), np.round(depth * 65535).astype(np.int64))
    persp.save(tmp_path / "g.npz", {"a": rgb, "ids": np.arange(12, dtype=np.int64).reshape(3, 4)})
    z = np.load(tmp_path / "g.npz")
    assert np.array_equal(z["a"], rgb) and z["ids"].dtype == np.int32
    persp.save(tmp_path / "x.npy", depth)
    assert np.array_equal(np.load(tmp_path / "x.npy"), depth)
    with pytest.raises(ValueError, match="NaN"):
        persp.save(tmp_path / "n.png", np.full((2, 2, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="unsupported: output format"):
        persp.save(tmp_path / "x.jpg", rgb)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "d.png", "g.npz", "x.npy"]


def cli(*args):
    return _persp.cli_main(["persp", *map(str, args)])


def test_cli_render_views_and_gbuffer(tmp_path, capfd):
    path = meshes(tmp_path)["sphere_obj"]
    assert cli("render", path, "-o", tmp_path / "one.png", "--size", "40x30", "--shade", "normals", "--gbuffer", tmp_path / "g.npz") == 0
    PIL = pytest.importorskip("PIL.Image")
    assert PIL.open(tmp_path / "one.png").size == (40, 30)
    g = np.load(tmp_path / "g.npz")
    mesh = persp.load_mesh(path)
    img = persp.render(mesh, persp.Camera.fit(mesh, aspect=40 / 30), (30, 40), shade="normals")
    assert np.array_equal(g["image"], img), "CLI and Python render the same pixels"
    assert cli("render", path, "-o", tmp_path / "orbit.png", "--size", "16x16", "--orbit", "4") == 0
    assert sorted(p.name for p in tmp_path.glob("orbit_*.png")) == [f"orbit_00{i}.png" for i in range(4)]
    cams = tmp_path / "cams.json"
    cams.write_text('[{"eye": [0, 0, 4]}, {"fx": 20, "fy": 20, "cx": 7.5, "cy": 7.5, "width": 16, "height": 16, "t": [0, 0, 4]}]')
    assert cli("render", path, "-o", tmp_path / "c.exr", "--size", "16x16", "--cameras", cams) == 0
    assert (tmp_path / "c_000.exr").exists() and (tmp_path / "c_001.exr").exists()
    assert cli("render", path, "-o", tmp_path / "cv.png", "--size", "32x24", "--intrinsics", "30,30,15.5,11.5", "--extrinsics", "1,0,0,0,0,-1,0,0,0,0,-1,3") == 0
    capfd.readouterr()
    assert cli("info", path) == 0
    info = capfd.readouterr().out
    assert "triangles  960" in info and "checker.png (64 x 64)" in info


def test_cli_errors_are_one_line(tmp_path, capfd):
    bad = tmp_path / "bad.ply"
    bad.write_text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n")
    assert cli("render", bad, "-o", tmp_path / "o.png") == 1
    err = capfd.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.ply: the vertex element has no `y` property" in err
    assert cli("render", tmp_path / "none.obj", "-o", tmp_path / "o.png") == 1
    assert "none.obj: No such file" in capfd.readouterr().err
    assert cli("render", bad, "-o", tmp_path / "o.jpg") == 1
    assert not list(tmp_path.glob("o.*"))


def test_antialiased_coverage_is_the_exact_area_and_only_edges_change():
    """The image-sum identity: over a transparent background, the antialiased alpha sums to the
    quad's exact projected area (shoelace formula on its corners projected in float64)."""
    pos = np.array([[-0.7, -0.6, 0.2], [0.8, -0.5, -0.3], [0.6, 0.7, -0.1], [-0.5, 0.6, 0.3]], np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    size = (60, 80)
    cam = persp.Camera.look_at((0.3, 0.2, 3.0), (0, 0, 0))
    smooth, g = persp.render((pos, tri), cam, size, shade="normals", background="transparent", gbuffer=True)
    aliased = persp.render((pos, tri), cam, size, shade="normals", background="transparent", aa=False)
    m = cam.clip_from_world(size, points=pos)
    clip = np.c_[pos.astype(np.float64), np.ones(4)] @ m.T
    x = (clip[:, 0] / clip[:, 3] + 1) * size[1] / 2
    y = (1 - clip[:, 1] / clip[:, 3]) * size[0] / 2
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    assert abs(smooth[..., 3].sum() - area) < 0.002 * area
    assert abs(smooth[..., 3].sum() - area) < 0.5 * abs(aliased[..., 3].sum() - area)
    # Pixels whose 4-neighbours all see the same triangle as they do are left as they were.
    ids = g["tri_id"]
    same = np.ones(ids.shape, bool)
    same[1:-1, 1:-1] = (ids[1:-1, 1:-1] == ids[:-2, 1:-1]) & (ids[1:-1, 1:-1] == ids[2:, 1:-1]) & (ids[1:-1, 1:-1] == ids[1:-1, :-2]) & (ids[1:-1, 1:-1] == ids[1:-1, 2:])
    assert np.array_equal(smooth[same], aliased[same])
    assert not np.array_equal(smooth, aliased)


def test_albedo_of_several_textured_materials_is_each_ones_texture():
    """Three materials (two with textures of one colour each, one without) over three bands of
    a plane: each covered pixel's albedo is its own material's diffuse x texel, sRGB-encoded
    (the first textured material's texels are read as they are sampled, the second's from an
    image sampled first: both paths are checked)."""
    # Three quads side by side, each two triangles, facing the camera, of three heights (so that
    # a texel read from another row than its pixel's meets an empty pixel somewhere).
    pos, tri, uv, mid = [], [], [], []
    for k in range(3):
        x0, top = -1.5 + k, -1 + 0.6 * (k + 1)
        base = len(pos)
        pos += [[x0, -1, 0], [x0 + 1, -1, 0], [x0 + 1, top, 0], [x0, top, 0]]
        uv += [[0, 1], [1, 1], [1, 0], [0, 0]]
        tri += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
        mid += [k, k]
    texel = lambda rgb: np.broadcast_to(np.array([*rgb, 255], np.uint8), (4, 4, 4)).copy()  # noqa: E731
    materials = [
        persp.Material(diffuse=(1, 1, 1, 1), texture=texel((200, 40, 10))),
        persp.Material(diffuse=(0.5, 0.25, 1.0, 1.0)),
        persp.Material(diffuse=(1, 0.5, 1, 1), texture=texel((30, 180, 90))),
    ]
    mesh = persp.Mesh(np.array(pos, np.float32), np.array(tri), uvs=np.array(uv, np.float32),
                      material_ids=np.array(mid, np.int32), materials=materials)
    cam = persp.Camera.look_at((0, 0, 4), (0, 0, 0), fov=60)
    img, g = persp.render(mesh, cam, (96, 192), shade="albedo", gbuffer=True, aa=False)
    decode = lambda v: np.where(v / 255 <= 0.04045, v / 255 / 12.92, ((v / 255 + 0.055) / 1.055) ** 2.4)  # noqa: E731
    want = [decode(np.array([200, 40, 10])), np.array([0.5, 0.25, 1.0]), np.array([1, 0.5, 1]) * decode(np.array([30, 180, 90]))]
    ids = g["tri_id"]
    for k in range(3):
        band = (ids == 2 * k) | (ids == 2 * k + 1)
        assert band.sum() > 100, k
        np.testing.assert_allclose(img[band], np.broadcast_to(srgb_encode(want[k]), (band.sum(), 3)), atol=2e-6, err_msg=f"material {k}")
