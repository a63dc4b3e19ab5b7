"""Small meshes the tests write to disk in every format persp reads (numpy only, plus zlib for
the PNG texture), so that no binary asset has to ship with the repository."""

from __future__ import annotations

import base64
import json
import struct
import zlib
from pathlib import Path

import numpy as np


def uv_sphere(n_lat: int = 16, n_lon: int = 32, radius: float = 1.0):
    """A UV sphere: positions, outward normals, uvs (bottom-left origin) and CCW triangles.
    The seam column is duplicated so that uvs are continuous."""
    lat = np.linspace(0.0, np.pi, n_lat + 1)
    lon = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)
    th, ph = np.meshgrid(lat, lon, indexing="ij")
    normals = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], -1).reshape(-1, 3)
    uvs = np.stack([ph / (2 * np.pi), 1.0 - th / np.pi], -1).reshape(-1, 2)
    idx = np.arange((n_lat + 1) * (n_lon + 1)).reshape(n_lat + 1, n_lon + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    # Drop the degenerate triangles at the poles.
    p = normals * radius
    area = np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
    tris = tris[area > 1e-12]
    return p.astype(np.float32), normals.astype(np.float32), uvs.astype(np.float32), tris.astype(np.int64)


def torus(n_major: int = 32, n_minor: int = 16, major: float = 1.0, minor: float = 0.35):
    """A torus around +y with per-vertex colors that vary around it (RGB in 0..1)."""
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    r = major + minor * np.cos(vv)
    pos = np.stack([r * np.cos(uu), minor * np.sin(vv), r * np.sin(uu)], -1).reshape(-1, 3)
    colors = np.stack([0.5 + 0.5 * np.cos(uu), 0.5 + 0.5 * np.cos(uu + 2.1), 0.5 + 0.5 * np.cos(uu + 4.2)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    tris = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)])
    return pos.astype(np.float32), colors.astype(np.float32), tris.astype(np.int64)


def cube():
    """A unit cube as 6 quads over 8 shared corners (outward CCW)."""
    pos = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], np.float32)
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
    return pos, quads


def checker_png(path: Path, n: int = 8, size: int = 64) -> np.ndarray:
    """Writes an n x n checkerboard (orange and blue) PNG and returns its RGBA8 texels."""
    cell = size // n
    y, x = np.mgrid[0:size, 0:size]
    odd = ((x // cell + y // cell) % 2).astype(bool)
    img = np.where(odd[..., None], np.array([240, 140, 40, 255], np.uint8), np.array([40, 90, 200, 255], np.uint8))
    write_png_rgba(path, img)
    return img


def write_png_rgba(path: Path, img: np.ndarray) -> None:
    """A minimal RGBA8 PNG writer (zlib only), so the fixtures need no imaging library."""
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def write_obj_sphere(folder: Path, texture: bool = True) -> Path:
    """sphere.obj + mat/sphere.mtl (+ mat/tex/checker.png): separate v/vt/vn index streams
    (positions deduplicated at the seam, so the streams really differ)."""
    pos, nrm, uv, tri = uv_sphere()
    folder = Path(folder)
    (folder / "mat" / "tex").mkdir(parents=True, exist_ok=True)
    if texture:
        checker_png(folder / "mat" / "tex" / "checker.png")
    mtl = "newmtl checker\nKd 1 1 1\n" + ("map_Kd tex/checker.png\n" if texture else "")
    (folder / "mat" / "sphere.mtl").write_text(mtl)
    # Deduplicate positions: the seam and pole vertices share a position but not a uv.
    keys = np.round(pos, 6)
    _, pidx, pinv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    pinv = pinv.reshape(-1)
    lines = ["mtllib mat/sphere.mtl", "o sphere"]
    lines += [f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in pos[pidx]]
    lines += [f"vt {t[0]:.9g} {t[1]:.9g}" for t in uv]
    lines += [f"vn {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}" for n in nrm]
    lines.append("usemtl checker")
    for t in tri:
        lines.append("f " + " ".join(f"{pinv[i] + 1}/{i + 1}/{i + 1}" for i in t))
    path = folder / "sphere.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_obj_cube_quads(path: Path) -> Path:
    pos, quads = cube()
    lines = [f"v {p[0]} {p[1]} {p[2]}" for p in pos] + ["f " + " ".join(str(i + 1) for i in q) for q in quads]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_ply(path: Path, pos, tris, colors=None, normals=None, fmt: str = "ascii") -> Path:
    """PLY in 'ascii', 'binary_little_endian' or 'binary_big_endian', colors as uchar."""
    n, m = len(pos), len(tris)
    props = ["property float x", "property float y", "property float z"]
    if normals is not None:
        props += ["property float nx", "property float ny", "property float nz"]
    if colors is not None:
        props += ["property uchar red", "property uchar green", "property uchar blue"]
    header = "\n".join(["ply", f"format {fmt} 1.0", f"element vertex {n}", *props, f"element face {m}", "property list uchar int vertex_indices", "end_header"]) + "\n"
    cols = None if colors is None else np.round(np.asarray(colors) * 255).astype(np.uint8)
    if fmt == "ascii":
        rows = []
        for i in range(n):
            row = [f"{v:.9g}" for v in pos[i]]
            if normals is not None:
                row += [f"{v:.9g}" for v in normals[i]]
            if cols is not None:
                row += [str(v) for v in cols[i]]
            rows.append(" ".join(row))
        rows += [f"{len(t)} " + " ".join(str(int(i)) for i in t) for t in tris]
        Path(path).write_text(header + "\n".join(rows) + "\n")
    else:
        e = "<" if fmt == "binary_little_endian" else ">"
        fields = [("p", e + "f4", 3)] + ([("n", e + "f4", 3)] if normals is not None else []) + ([("c", "u1", 3)] if cols is not None else [])
        v = np.zeros(n, dtype=[(k, t, (s,)) for k, t, s in fields])
        v["p"] = pos
        if normals is not None:
            v["n"] = normals
        if cols is not None:
            v["c"] = cols
        f = np.zeros(m, dtype=[("k", "u1"), ("i", e + "i4", (3,))])
        f["k"] = 3
        f["i"] = tris
        Path(path).write_bytes(header.encode() + v.tobytes() + f.tobytes())
    return Path(path)


def write_stl(path: Path, pos, tris, binary: bool = True) -> Path:
    tri = np.asarray(pos, np.float32)[np.asarray(tris)]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
    if binary:
        rec = np.zeros(len(tri), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["n"], rec["v"] = nrm, tri
        # A binary header that starts with "solid", as many exporters write: persp must not
        # take it for ASCII.
        Path(path).write_bytes(b"solid persp binary".ljust(80, b" ") + struct.pack("<I", len(tri)) + rec.tobytes())
    else:
        out = ["solid persp"]
        for n, t in zip(nrm, tri):
            out += [f"facet normal {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}", "outer loop"]
            out += [f"vertex {v[0]:.9g} {v[1]:.9g} {v[2]:.9g}" for v in t]
            out += ["endloop", "endfacet"]
        out.append("endsolid persp")
        Path(path).write_text("\n".join(out) + "\n")
    return Path(path)


def write_gltf(path: Path, glb: bool = False, texture_png: Path | None = None, index_type: int = 5123) -> Path:
    """Two nodes: a textured sphere (child of a translated, scaled parent; uint16/uint8/uint32
    indices by `index_type`) and a vertex-colored torus with a rotation, in one scene."""
    sp, sn, suv, st = uv_sphere(8, 16, 0.5)
    tp, tc, tt = torus(16, 8, 0.8, 0.25)
    dtype = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[index_type]
    if index_type == 5121:
        sp, sn, suv, st = uv_sphere(6, 8, 0.5)  # fewer than 256 vertices
    blobs, views, accessors = [], [], []

    def add(arr: np.ndarray, kind: str, comp: int, target: int | None = None, minmax: bool = False) -> int:
        data = np.ascontiguousarray(arr).tobytes()
        offset = sum(len(b) for b in blobs)
        blobs.append(data + b"\0" * (-len(data) % 4))
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target:
            view["target"] = target
        views.append(view)
        acc = {"bufferView": len(views) - 1, "componentType": comp, "count": len(arr), "type": kind}
        if minmax:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    # glTF uv origin is top-left.
    guv = suv.copy()
    guv[:, 1] = 1.0 - guv[:, 1]
    s_attr = {"POSITION": add(sp, "VEC3", 5126, 34962, True), "NORMAL": add(sn, "VEC3", 5126, 34962), "TEXCOORD_0": add(guv, "VEC2", 5126, 34962)}
    s_idx = add(st.reshape(-1).astype(dtype), "SCALAR", index_type, 34963)
    t_attr = {"POSITION": add(tp, "VEC3", 5126, 34962, True), "COLOR_0": add(tc, "VEC3", 5126, 34962)}
    t_idx = add(tt.reshape(-1).astype(np.uint32), "SCALAR", 5125, 34963)
    blob = b"".join(blobs)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"translation": [0.0, 0.6, 0.0], "scale": [1.0, 1.0, 1.0], "children": [1]},
            {"mesh": 0, "translation": [0.0, 0.2, 0.0]},
            {"mesh": 1, "rotation": [0.2588190451, 0.0, 0.0, 0.9659258263]},
        ],
        "meshes": [
            {"primitives": [{"attributes": s_attr, "indices": s_idx, "material": 0}]},
            {"primitives": [{"attributes": t_attr, "indices": t_idx, "material": 1}]},
        ],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], **({"baseColorTexture": {"index": 0}} if texture_png else {})}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1]}},
        ],
        "accessors": accessors,
        "bufferViews": views,
    }
    if texture_png:
        doc["textures"] = [{"source": 0}]
        doc["images"] = [{"uri": Path(texture_png).name}]
    if glb:
        doc["buffers"] = [{"byteLength": len(blob)}]
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + blob
        Path(path).write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    else:
        doc["buffers"] = [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]
        Path(path).write_text(json.dumps(doc))
    return Path(path)
