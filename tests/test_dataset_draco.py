"""Draco-compressed glTF: a GLB whose mesh is written by DracoPy's encoder (Google's Draco) with
``KHR_draco_mesh_compression``, built here, loads with the positions, uvs, normals and
triangles that went in (positions to the 14-bit quantization's error)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

DracoPy = pytest.importorskip("DracoPy")

import meshgen  # noqa: E402
import persp  # noqa: E402


def draco_glb(path, pos, nrm, uv, tri, texture_png=None):
    data = DracoPy.encode(pos, tri.astype(np.uint32), tex_coord=uv.astype(np.float64), normals=nrm.astype(np.float64),
                          preserve_order=True, quantization_bits=14)
    blob = data + b"\0" * (-len(data) % 4)
    n = len(pos)
    ext = {"bufferView": 0, "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}
    # The fallback accessors a Draco glTF carries (counts and types, no buffer view).
    accessors = [
        {"componentType": 5126, "count": n, "type": "VEC3", "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"componentType": 5126, "count": n, "type": "VEC3"},
        {"componentType": 5126, "count": n, "type": "VEC2"},
        {"componentType": 5125, "count": tri.size, "type": "SCALAR"},
    ]
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0,
                                    "extensions": {"KHR_draco_mesh_compression": ext}}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], **({"baseColorTexture": {"index": 0}} if texture_png else {})}}],
        "accessors": accessors,
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(data)}],
        "buffers": [{"byteLength": len(blob)}],
    }
    if texture_png:
        doc["textures"], doc["images"] = [{"source": 0}], [{"uri": texture_png.name}]
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return path


def test_a_draco_glb_loads_what_was_encoded(tmp_path):
    pos, nrm, uv, tri = meshgen.uv_sphere(8, 16)
    tex = meshgen.checker_png(tmp_path / "checker.png")
    mesh = persp.load_mesh(draco_glb(tmp_path / "ball.glb", pos, nrm, uv, tri, tmp_path / "checker.png"))
    assert np.array_equal(mesh.triangles, tri)
    step = (pos.max() - pos.min()) / (2**14 - 1)
    assert np.abs(mesh.positions - pos).max() <= step
    assert np.abs(mesh.uvs - uv).max() < 1e-3 and np.abs(mesh.normals - nrm).max() < 1e-2
    assert np.array_equal(mesh.materials[0].texture, tex)  # the external image still resolves
    image = persp.render(mesh, persp.Camera.look_at(eye=(0, 0, 3)), (32, 32), "albedo")
    assert image.std() > 0.05  # the checker shows


def test_a_broken_draco_buffer_is_an_error_naming_draco(tmp_path):
    pos, nrm, uv, tri = meshgen.uv_sphere(4, 8)
    path = draco_glb(tmp_path / "bad.glb", pos, nrm, uv, tri)
    raw = bytearray(path.read_bytes())
    raw[-40:] = b"\xff" * 40
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match=r"bad\.glb: the Draco data of buffer view 0 could not be decoded"):
        persp.load_mesh(path)
