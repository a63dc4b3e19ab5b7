"""The meshes a dataset is made from: a folder (searched recursively), a glob, a text file of
paths (one a line, ``#`` comments), or one mesh file; each with a key naming its output folder.

>>> import os, tempfile
>>> from persp.dataset.inputs import find_meshes
>>> root = tempfile.mkdtemp()
>>> for name in ("a/chair.obj", "a/chair.mtl", "b/cup.glb", "notes.txt"):
...     os.makedirs(os.path.dirname(os.path.join(root, name)), exist_ok=True)
...     open(os.path.join(root, name), "w").close()
>>> [m.key for m in find_meshes(root)]
['a/chair_obj', 'b/cup_glb']
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from typing import Dict, List

__all__ = ["MESH_EXTENSIONS", "MeshInput", "find_meshes"]

#: What ``persp.load_mesh`` reads (lower-case).
MESH_EXTENSIONS = (".obj", ".ply", ".gltf", ".glb", ".stl")


@dataclass(frozen=True)
class MeshInput:
    """A mesh file and its key: the path relative to the inputs' common folder, with the
    extension's dot made ``_`` (``a/chair.obj`` -> ``a/chair_obj``, so files differing only in
    extension get different folders), ``/``-separated on every OS."""

    path: str
    key: str


def _is_mesh(path: str) -> bool:
    return os.path.isfile(path) and os.path.splitext(path)[1].lower() in MESH_EXTENSIONS


def _paths(spec: str) -> List[str]:
    if os.path.isdir(spec):
        found = []
        for folder, dirs, files in os.walk(spec):
            dirs.sort()
            found += [os.path.join(folder, f) for f in sorted(files)]
        return [p for p in found if _is_mesh(p)]
    if os.path.isfile(spec) and os.path.splitext(spec)[1].lower() in MESH_EXTENSIONS:
        return [spec]
    if os.path.isfile(spec):  # a list of paths, relative to the list's folder
        base = os.path.dirname(spec)
        with open(spec, encoding="utf-8") as f:
            lines = [ln.strip() for ln in f]
        return [os.path.join(base, ln) for ln in lines if ln and not ln.startswith("#")]
    matches = sorted(glob.glob(spec, recursive=True))
    if not matches and not glob.has_magic(spec):
        raise FileNotFoundError(f"input: {spec!r} is not a file, a folder or a glob that matches anything")
    return [p for p in matches if _is_mesh(p)]


def find_meshes(spec: str) -> List[MeshInput]:
    """Every mesh ``spec`` names, sorted by key (the order of the manifest). A path listed in a
    text file is kept even if it does not exist (its load fails: an error row)."""
    paths = [os.path.normpath(p) for p in _paths(str(spec))]
    if not paths:
        return []
    root = os.path.commonpath([os.path.dirname(os.path.abspath(p)) for p in paths])
    out: Dict[str, MeshInput] = {}
    for p in paths:
        rel = os.path.relpath(os.path.abspath(p), root)
        stem, ext = os.path.splitext(rel)
        key = (stem + "_" + ext[1:].lower()).replace(os.sep, "/")
        out.setdefault(key, MeshInput(p, key))
    return [out[k] for k in sorted(out)]
