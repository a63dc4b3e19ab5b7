"""The files of one view: which outputs exist, what each is, and the file each goes to.

| output | is | ``png`` | ``exr`` | ``npz`` |
|--------|----|---------|---------|---------|
| image | the shaded image (``render``'s) | 8-bit PNG | EXR (R G B [A]) | one NPZ per view, every output of the view as an entry |
| depth | distance along the view axis (OpenCV ``Z``; 0 where empty), float32 | NPY | EXR (``depth``) | |
| normals | world-space unit normals, float32 (0 where empty) | 8-bit PNG of ``n / 2 + 1/2`` | EXR (``normal.X/Y/Z``) | |
| mask | covered pixels | 8-bit PNG (0 / 255) | 8-bit PNG | (bool) |
| uv | interpolated uvs (top-left origin), float32; only for meshes with uvs | NPY | EXR (``uv.X/Y``) | |
| tri_id | triangle id, int32 (-1 where empty) | NPY | NPY | |

Files are ``OUT/<mesh key>/<view>_<output>.<ext>`` (``000_image.png``), or
``OUT/<mesh key>/<view>.npz``; every file is written to a temporary name and renamed
(``persp.save``), so a file under its final name is complete.
"""

from __future__ import annotations

import os
from typing import Dict, Optional, Sequence

import numpy as np

from ..files import save

__all__ = ["FORMATS", "OUTPUTS", "GBUFFER_NAMES", "relative_path", "write_view"]

OUTPUTS = ("image", "depth", "normals", "mask", "uv", "tri_id")
FORMATS = ("png", "exr", "npz")

#: The ``render_views`` G-buffer arrays each output is made from.
GBUFFER_NAMES = {"image": "image", "depth": "view_depth", "normals": "normal", "mask": "tri_id", "uv": "uv", "tri_id": "tri_id"}

_EXTENSIONS = {
    "png": {"image": "png", "depth": "npy", "normals": "png", "mask": "png", "uv": "npy", "tri_id": "npy"},
    "exr": {"image": "exr", "depth": "exr", "normals": "exr", "mask": "png", "uv": "exr", "tri_id": "npy"},
}


def relative_path(key: str, view: int, output: str, fmt: str) -> str:
    """Where ``output`` of ``view`` of the mesh ``key`` goes, relative to the dataset folder."""
    if fmt == "npz":
        return f"{key}/{view:03d}.npz"
    return f"{key}/{view:03d}_{output}.{_EXTENSIONS[fmt][output]}"


def _array(output: str, g: Dict[str, np.ndarray], fmt: str, ext: str) -> np.ndarray:
    a = g[GBUFFER_NAMES[output]]
    if output == "mask":
        return a >= 0
    if output == "normals" and ext == "png":
        return np.where((g["tri_id"] >= 0)[..., None], a * 0.5 + 0.5, 0.0).astype(np.float32)
    return a


def write_view(root: str, key: str, view: int, g: Dict[str, np.ndarray], outputs: Sequence[str], fmt: str) -> Dict[str, Optional[str]]:
    """Writes the ``outputs`` of one view from its G-buffer ``g`` (``render``'s arrays for one
    camera) and returns each output's relative path (None: the mesh has no such data, uv
    without uvs)."""
    paths: Dict[str, Optional[str]] = {}
    wanted = [o for o in outputs if GBUFFER_NAMES[o] in g]
    paths.update({o: None for o in outputs if o not in wanted})
    os.makedirs(os.path.join(root, key), exist_ok=True)
    if fmt == "npz":
        rel = relative_path(key, view, "", fmt)
        save(os.path.join(root, rel), {o: _array(o, g, fmt, "npz") for o in wanted})
        paths.update({o: rel for o in wanted})
        return paths
    for o in wanted:
        rel = relative_path(key, view, o, fmt)
        ext = _EXTENSIONS[fmt][o]
        a = _array(o, g, fmt, ext)
        name = "image" if o == "image" else GBUFFER_NAMES[o]
        save(os.path.join(root, rel), {name: a} if ext == "exr" else a)
        paths[o] = rel
    return paths
