"""Draco-compressed glTF (``KHR_draco_mesh_compression``): decoded with DracoPy (Google's Draco
library; ``pip install 'persp[draco]'``) into a plain GLB that ``load_mesh`` then reads.

Each compressed primitive's buffer view is decoded, its positions, normals, first uv set and
colors (the attributes the extension names) and its triangles become ordinary accessors, and
the extension is dropped; everything else (nodes, materials, textures) is kept, external image
paths made absolute so that they still resolve from the temporary file.

>>> from persp.draco import uses_draco
>>> uses_draco({"extensionsUsed": ["KHR_materials_unlit"]})
False
"""

from __future__ import annotations

import base64
import json
import os
import struct
import tempfile
import urllib.parse
from typing import Any, Dict, List, Tuple

import numpy as np

__all__ = ["EXTENSION", "decompressed_glb", "read_gltf", "uses_draco"]

EXTENSION = "KHR_draco_mesh_compression"
_GLB_MAGIC, _JSON, _BIN = 0x46546C67, 0x4E4F534A, 0x004E4942


def read_gltf(path: str) -> Tuple[Dict[str, Any], List[bytes]]:
    """The JSON document and the bytes of every buffer of a .gltf or .glb file."""
    with open(path, "rb") as f:
        data = f.read()
    folder = os.path.dirname(os.path.abspath(path))
    if data[:4] == struct.pack("<I", _GLB_MAGIC):
        n = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + n])
        rest = data[20 + n:]
        bin_chunk = rest[8:8 + struct.unpack_from("<I", rest, 0)[0]] if len(rest) >= 8 else b""
    else:
        doc, bin_chunk = json.loads(data), b""
    buffers = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            buffers.append(bin_chunk)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(folder, urllib.parse.unquote(uri)), "rb") as f:
                buffers.append(f.read())
    return doc, buffers


def uses_draco(doc: Dict[str, Any]) -> bool:
    return EXTENSION in doc.get("extensionsUsed", []) or EXTENSION in doc.get("extensionsRequired", [])


def _decode(path: str, doc: Dict[str, Any], buffers: List[bytes], primitive: Dict[str, Any], blob: bytearray) -> None:
    try:
        import DracoPy  # type: ignore[import-not-found]
    except ImportError:
        raise ImportError("Draco-compressed glTF needs DracoPy: pip install 'persp[draco]'") from None
    ext = primitive["extensions"].pop(EXTENSION)
    if not primitive["extensions"]:
        del primitive["extensions"]
    view = doc["bufferViews"][ext["bufferView"]]
    start = view.get("byteOffset", 0)
    try:
        mesh = DracoPy.decode(bytes(buffers[view["buffer"]][start:start + view["byteLength"]]))
    except Exception as e:  # DracoPy's own exception types
        raise ValueError(f"{path}: the Draco data of buffer view {ext['bufferView']} could not be decoded ({e})") from None

    def put(index: int, arr: np.ndarray, kind: str, component: int, minmax: bool = False) -> None:
        """Accessor ``index`` (a Draco fallback, which has no data) now reads ``arr``."""
        raw = np.ascontiguousarray(arr).tobytes()
        blob.extend(b"\0" * (-len(blob) % 4))
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
        blob.extend(raw)
        acc: Dict[str, Any] = {"bufferView": len(doc["bufferViews"]) - 1, "componentType": component, "count": len(arr), "type": kind}
        if minmax:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        doc["accessors"][index] = acc

    decoded = {"POSITION": mesh.points, "NORMAL": getattr(mesh, "normals", None), "TEXCOORD_0": getattr(mesh, "tex_coord", None),
               "COLOR_0": getattr(mesh, "colors", None)}
    attributes = {}
    for name, index in primitive["attributes"].items():
        arr = decoded.get(name)
        if arr is None:  # an attribute persp does not read (tangents, a second uv set): zeros keep the file valid
            acc = doc["accessors"][index]
            width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}.get(acc["type"], 4)
            arr = np.zeros((len(mesh.points), width), np.float32)
        else:
            attributes[name] = index
        arr = np.asarray(arr)
        if name == "COLOR_0" and arr.dtype == np.uint8:
            arr = arr.astype(np.float32) / 255.0
        arr = arr.astype(np.float32).reshape(len(arr), -1)
        put(index, arr, {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}[arr.shape[1]], 5126, name == "POSITION")
    primitive["attributes"] = attributes
    faces = np.asarray(mesh.faces, np.uint32).reshape(-1)
    if "indices" not in primitive:
        doc["accessors"].append({})
        primitive["indices"] = len(doc["accessors"]) - 1
    put(primitive["indices"], faces, "SCALAR", 5125)
    primitive.pop("mode", None)  # Draco decodes triangles


def decompressed_glb(path: str) -> str:
    """A temporary GLB file (the caller removes it) holding ``path`` with every Draco primitive
    decoded."""
    doc, buffers = read_gltf(path)
    folder = os.path.dirname(os.path.abspath(path))
    blob = bytearray()
    offsets = []
    for b in buffers:
        blob.extend(b"\0" * (-len(blob) % 4))
        offsets.append(len(blob))
        blob.extend(b)
    for view in doc.get("bufferViews", []):
        view["byteOffset"] = view.get("byteOffset", 0) + offsets[view["buffer"]]
        view["buffer"] = 0
    for mesh in doc.get("meshes", []):
        for primitive in mesh.get("primitives", []):
            if EXTENSION in primitive.get("extensions", {}):
                _decode(path, doc, buffers, primitive, blob)
    for key in ("extensionsUsed", "extensionsRequired"):
        if key in doc:
            doc[key] = [e for e in doc[key] if e != EXTENSION]
    for image in doc.get("images", []):
        uri = image.get("uri")
        if uri is not None and not uri.startswith("data:"):
            image["uri"] = os.path.join(folder, urllib.parse.unquote(uri))
    blob.extend(b"\0" * (-len(blob) % 4))
    doc["buffers"] = [{"byteLength": len(blob)}]
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), _JSON) + js + struct.pack("<II", len(blob), _BIN) + bytes(blob)
    fd, out = tempfile.mkstemp(suffix=".glb", prefix="persp-draco-")
    with os.fdopen(fd, "wb") as f:
        f.write(struct.pack("<III", _GLB_MAGIC, 2, 12 + len(body)) + body)
    return out
