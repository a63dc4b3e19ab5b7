"""One convention per thing (docs/conventions.md): the uv origin every loader hands out, the
colour rule of textures and shading, and the `tri` that reads a G-buffer, each checked against
an independent reference (a float64 ray cast of the texel, the sRGB formula)."""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

import persp

sys.path.insert(0, str(Path(__file__).parent))
import meshgen  # noqa: E402

# A quad filling x, y in [-1, 1] at z = 0, seen from +z; corners counter-clockwise.
QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
QUAD_TRI = np.array([[0, 1, 2], [0, 2, 3]])
# 4 x 4 texels, every one a different mid-range colour (where sRGB and linear differ most).
TEXELS = np.array([[[40 + 10 * i + 40 * j, 200 - 12 * i - 20 * j, 60 + 45 * i, 255] for i in range(4)] for j in range(4)], np.uint8)
EYE, FOV, SIZE = 3.0, 45.0, (60, 80)


def top_left_uv(p):
    """The quad's uv with the origin at the texture's top-left: the image of the quad shows the
    texture upright (texel row 0 at the top, y = 1)."""
    p = np.asarray(p, np.float64)
    return np.stack([(p[..., 0] + 1) / 2, (1 - p[..., 1]) / 2], -1)


def srgb_encode(x):
    """Linear light to sRGB (IEC 61966-2-1), float64."""
    x = np.clip(np.asarray(x, np.float64), 0, 1)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def write_glb(path: Path) -> Path:
    """The textured quad as a GLB (uvs top-left, as glTF stores them) next to tex.png."""
    uv = top_left_uv(QUAD).astype(np.float32)
    idx = QUAD_TRI.reshape(-1).astype(np.uint16)
    blob = QUAD.tobytes() + uv.tobytes() + idx.tobytes()
    blob += b"\0" * (-len(blob) % 4)
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 32}, {"buffer": 0, "byteOffset": 80, "byteLength": 12}]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "tex.png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def write_obj(path: Path) -> Path:
    """The textured quad as OBJ + MTL: `vt` with OBJ's bottom-left origin (v up)."""
    uv = top_left_uv(QUAD) * [1, -1] + [0, 1]
    path.with_suffix(".mtl").write_text("newmtl quad\nKd 1 1 1\nmap_Kd tex.png\n")
    lines = [f"mtllib {path.with_suffix('.mtl').name}", "usemtl quad"]
    lines += [f"v {p[0]:g} {p[1]:g} {p[2]:g}" for p in QUAD] + [f"vt {t[0]:g} {t[1]:g}" for t in uv]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in t) for t in QUAD_TRI]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def quads(tmp_path):
    meshgen.write_png_rgba(tmp_path / "tex.png", TEXELS)
    return {"glb": write_glb(tmp_path / "quad.glb"), "obj": write_obj(tmp_path / "quad.obj")}


def ray_cast_texel(h, w):
    """Per pixel: the texel (RGB, 0..1) under the pixel center by a float64 ray cast onto the
    quad, and whether the center is safely inside one texel of the quad."""
    t = np.tan(np.radians(FOV) / 2)
    c, r = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    x, y = (2 * c / w - 1) * t * w / h * EYE, (1 - 2 * r / h) * t * EYE
    uv = top_left_uv(np.stack([x, y], -1))
    s = uv * 4
    safe = np.all((uv > 0.01) & (uv < 0.99), -1) & np.all(np.abs(s - np.round(s)) > 0.02, -1)
    i = np.clip(np.floor(s).astype(int), 0, 3)
    return TEXELS[i[..., 1], i[..., 0], :3] / 255.0, safe


def test_every_loader_hands_out_top_left_uvs(quads):
    for name, path in quads.items():
        mesh = persp.load_mesh(path)
        np.testing.assert_allclose(mesh.uvs, top_left_uv(mesh.positions), atol=1e-6, err_msg=name)


def test_a_textured_glb_and_obj_render_the_ray_cast_texel_both_ways(quads):
    h, w = SIZE
    want, safe = ray_cast_texel(h, w)
    assert safe.sum() > 1000
    cam = persp.Camera.look_at((0, 0, EYE), (0, 0, 0), fov=FOV)
    images = {}
    for name, path in quads.items():
        mesh = persp.load_mesh(path)
        img, g = persp.render(mesh, cam, SIZE, shade="albedo", filter="nearest", gbuffer=True)
        # The same texel by hand: the package's own uvs straight into persp.texture.
        frags = persp.rasterize(cam.project(mesh, SIZE), mesh.triangles, SIZE)
        uv = persp.interpolate(mesh.uvs, frags, mesh.triangles)
        linear = persp.texture(persp.Texture(mesh.materials[0].texture), uv, filter="nearest")[..., :3]
        assert np.array_equal(frags.tri_id, g["tri_id"]) and np.array_equal(uv, g["uv"])
        # render: sRGB-decoded texels, linear-light shading, an sRGB-encoded image.
        np.testing.assert_allclose(img[safe], srgb_encode(linear[safe]), atol=1e-5, err_msg=name)
        # Both: the texel the ray cast finds, as stored in the file (diffuse 1).
        np.testing.assert_allclose(img[safe], want[safe], atol=1e-5, err_msg=name)
        np.testing.assert_allclose(srgb_encode(linear[safe]), want[safe], atol=1e-5, err_msg=name)
        images[name] = img
    np.testing.assert_array_equal(images["glb"][safe], images["obj"][safe])


def test_trimesh_uvs_are_converted_to_the_top_left_origin(quads):
    trimesh = pytest.importorskip("trimesh")
    pytest.importorskip("PIL")
    h, w = SIZE
    want, safe = ray_cast_texel(h, w)
    cam = persp.Camera.look_at((0, 0, EYE), (0, 0, 0), fov=FOV)
    img = persp.render(trimesh.load(quads["obj"], force="mesh", process=False), cam, SIZE, shade="albedo", filter="nearest")
    np.testing.assert_allclose(img[safe], want[safe], atol=1e-5)


def test_lit_shading_is_linear_light_encoded_once():
    # A grey material 0.5 (linear) under albedo shading shows as sRGB 0.7354, not 0.5.
    mesh = persp.Mesh(QUAD, QUAD_TRI, materials=[persp.Material((0.5, 0.5, 0.5, 1.0))])
    cam = persp.Camera.look_at((0, 0, EYE), (0, 0, 0), fov=FOV)
    img = persp.render(mesh, cam, SIZE, shade="albedo")
    np.testing.assert_allclose(img[SIZE[0] // 2, SIZE[1] // 2], srgb_encode([0.5] * 3), atol=1e-6)
    # Data shades are values, not light: the uv shade shows uv as it is.
    textured = persp.Mesh(QUAD, QUAD_TRI, uvs=top_left_uv(QUAD).astype(np.float32))
    _, g = persp.render(textured, cam, SIZE, shade="uv", gbuffer=True)
    cov = g["tri_id"] >= 0
    np.testing.assert_allclose(g["image"][cov][:, :2], g["uv"][cov] - np.floor(g["uv"][cov]), atol=1e-6)


def test_interpolate_refuses_a_different_tri_of_the_same_length():
    pos = np.c_[QUAD[:, :2] * 0.5, np.zeros(4), np.ones(4)].astype(np.float32)
    frags = persp.rasterize(pos, QUAD_TRI, (16, 16))
    attr = np.arange(4.0, dtype=np.float32)
    ok = persp.interpolate(attr, frags, QUAD_TRI.astype(np.int32))
    assert np.array_equal(ok, persp.interpolate(attr, frags, QUAD_TRI))
    for other in (QUAD_TRI[::-1], np.roll(QUAD_TRI, 1, axis=1)):
        with pytest.raises(ValueError, match=r"tri: triangle 0 is \[\d+, \d+, \d+\], but \[0, 1, 2\] was rasterized"):
            persp.interpolate(attr, frags, other)
        with pytest.raises(ValueError, match="tri: "):
            persp.interpolate(attr, frags, other, derivatives=True)
        with pytest.raises(ValueError, match="tri: "):
            persp.texture_fragments(persp.Texture(TEXELS), top_left_uv(QUAD).astype(np.float32), frags, other)
