"""Triangle meshes as numpy arrays: ``Mesh``, ``Material``, and ``as_mesh`` for trimesh and
Open3D meshes and ``(vertices, faces)`` pairs.

Conventions (docs/conventions.md): counter-clockwise front faces; uvs with the origin at the
top-left of the texture, ``v`` down (glTF's and ``persp.texture``'s; ``load_mesh`` flips OBJ's
and PLY's ``v``, ``as_mesh`` trimesh's); material and vertex colors linear; textures (H, W, 4)
uint8, sRGB-encoded RGB with linear alpha, row 0 on top.

>>> import numpy as np, persp
>>> mesh = persp.Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]))
>>> [b.tolist() for b in mesh.bounds]
[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _convert
from . import _persp

__all__ = ["Mesh", "Material", "as_mesh"]


@dataclass
class Material:
    """A linear diffuse color (RGBA in 0..1) and an optional (H, W, 4) uint8 texture, sRGB-encoded
    RGB with linear alpha (row 0 on top)."""

    diffuse: Tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    texture: Optional[np.ndarray] = None
    name: str = ""
    texture_path: Optional[str] = None


@dataclass
class Mesh:
    """A triangle mesh as numpy arrays.

    Attributes:
        positions: (N, 3) float32.
        triangles: (M, 3) int64 vertex indices, counter-clockwise front faces.
        normals, uvs, colors: optional (N, 3), (N, 2) and (N, 4) float32 per-vertex attributes
            (uvs with the origin at the texture's top-left, as ``persp.texture`` takes them;
            colors linear).
        material_ids: (M,) int32 index into ``materials`` per triangle.
        materials: list of ``Material`` (at least one).
    """

    positions: np.ndarray
    triangles: np.ndarray
    normals: Optional[np.ndarray] = None
    uvs: Optional[np.ndarray] = None
    colors: Optional[np.ndarray] = None
    material_ids: Optional[np.ndarray] = None
    materials: List[Material] = field(default_factory=list)
    # The prepared native mesh and the objects it was built from (``native``).
    _prepared: Optional[Tuple[Tuple[Any, ...], "_persp.Mesh"]] = field(default=None, init=False, repr=False, compare=False)

    @property
    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        return self.positions.min(0), self.positions.max(0)

    def __getstate__(self) -> Dict[str, Any]:
        """The arrays without the prepared native mesh (which does not pickle; it is rebuilt)."""
        state = dict(self.__dict__)
        state["_prepared"] = None
        return state


def _optional_rows(value: Any, name: str, columns: int) -> Optional[np.ndarray]:
    return None if value is None else _convert.float_rows(value, name, columns)


def _texture(value: Any, name: str) -> Optional[np.ndarray]:
    if value is None:
        return None
    arr = np.asarray(value)
    if arr.ndim == 2:
        arr = arr[..., None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 3, 4):
        raise ValueError(f"{name}: expected an (H, W, 1|3|4) image, got shape {arr.shape}")
    if arr.dtype != np.uint8:
        if arr.dtype.kind != "f":
            raise TypeError(f"{name}: expected uint8 or float (0..1) texels, got {arr.dtype}")
        arr = np.round(np.clip(arr, 0, 1) * 255).astype(np.uint8)
    if arr.shape[2] == 1:
        arr = np.repeat(arr, 3, axis=2)
    if arr.shape[2] == 3:
        arr = np.concatenate([arr, np.full(arr.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return _convert.native(arr)


def _rgba(value: Any) -> Tuple[float, float, float, float]:
    c = np.asarray(value, np.float64).reshape(-1)
    if c.shape not in ((3,), (4,)):
        raise ValueError(f"materials.diffuse: expected RGB or RGBA, got {value!r}")
    return tuple(float(x) for x in (c if len(c) == 4 else np.append(c, 1.0)))


def _colors(value: Any) -> Optional[np.ndarray]:
    if value is None:
        return None
    arr = np.asarray(value)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise ValueError(f"colors: expected an (N, 3) or (N, 4) array, got shape {arr.shape}")
    arr = arr.astype(np.float32) / 255.0 if arr.dtype == np.uint8 else arr.astype(np.float32)
    if arr.shape[1] == 3:
        arr = np.concatenate([arr, np.ones((len(arr), 1), np.float32)], axis=1)
    return _convert.native(arr)


def _sources(m: Mesh) -> Tuple[Any, ...]:
    """Every object the native mesh of ``m`` is made from, material fields included."""
    parts: List[Any] = [m.positions, m.triangles, m.normals, m.uvs, m.colors, m.material_ids, m.materials]
    for mt in m.materials:
        parts += [mt, mt.diffuse, mt.texture, mt.name]
    return tuple(parts)


def native(m: Mesh) -> "_persp.Mesh":
    """The checked, prepared native mesh of ``m`` (its arrays converted as ``render`` documents
    them). It is built on first use and kept while ``m``'s arrays, material list and material
    fields are the same objects, so many renders share one conversion and one mip chain per
    texture; assigning any of them a new object rebuilds it (an array changed in place is not
    seen: assign a copy).

    >>> import numpy as np, persp
    >>> from persp.mesh import native
    >>> mesh = persp.Mesh(np.eye(3, dtype=np.float32), np.array([[0, 1, 2]]))
    >>> native(mesh) is native(mesh)
    True
    >>> before = native(mesh)
    >>> mesh.positions = 2 * mesh.positions
    >>> native(mesh) is before
    False
    """
    sources = _sources(m)
    kept = m._prepared
    if kept is not None and len(kept[0]) == len(sources) and all(a is b for a, b in zip(kept[0], sources)):
        return kept[1]
    built = _build(m)
    # The sources are held (not their ids), so that a replaced array cannot hand its id to a new one.
    m._prepared = (sources, built)
    return built


def _build(m: Mesh) -> "_persp.Mesh":
    mats = m.materials or [Material()]
    materials = [(str(mt.name), _rgba(mt.diffuse), _texture(mt.texture, "materials.texture")) for mt in mats]
    ids = None if m.material_ids is None else _convert.index_rows(np.asarray(m.material_ids).reshape(-1, 1), "material_ids", 1).astype(np.int64).reshape(-1)
    return _persp.Mesh(
        _convert.float_rows(m.positions, "positions", 3),
        _convert.index_rows(m.triangles, "triangles", 3).astype(np.int64, copy=False),
        normals=_optional_rows(m.normals, "normals", 3),
        uvs=_optional_rows(m.uvs, "uvs", 2),
        colors=_colors(m.colors),
        material_ids=ids,
        materials=materials,
    )


def as_mesh(obj: Any) -> Mesh:
    """A persp ``Mesh`` from a ``Mesh``, a trimesh ``Trimesh``, an Open3D ``TriangleMesh`` or a
    ``(vertices, faces)`` pair."""
    if isinstance(obj, Mesh):
        return obj
    if isinstance(obj, tuple) and len(obj) == 2:
        return Mesh(np.asarray(obj[0]), np.asarray(obj[1]))
    if hasattr(obj, "vertices") and hasattr(obj, "faces"):  # trimesh
        uvs, colors, mats = None, None, []
        visual = getattr(obj, "visual", None)
        kind = getattr(visual, "kind", None)
        if kind == "texture" and getattr(visual, "uv", None) is not None:
            uvs = np.asarray(visual.uv, np.float32).copy()
            uvs[:, 1] = 1.0 - uvs[:, 1]  # trimesh's origin is the bottom-left, persp's the top-left
            mat = getattr(visual, "material", None)
            image = getattr(mat, "image", None) if mat is not None else None
            if image is None and mat is not None:
                image = getattr(mat, "baseColorTexture", None)
            diffuse = getattr(mat, "diffuse", None) if mat is not None else None
            rgba = (np.asarray(diffuse, np.float64) / 255.0).tolist() if diffuse is not None else [1.0, 1.0, 1.0, 1.0]
            mats = [Material(tuple(rgba), None if image is None else np.asarray(image.convert("RGBA")))]
        elif kind == "vertex":
            colors = np.asarray(visual.vertex_colors)
        return Mesh(np.asarray(obj.vertices), np.asarray(obj.faces), np.asarray(obj.vertex_normals), uvs, colors, None, mats)
    if hasattr(obj, "vertices") and hasattr(obj, "triangles"):  # Open3D
        normals = np.asarray(obj.vertex_normals) if obj.has_vertex_normals() else None
        colors = np.asarray(obj.vertex_colors) if obj.has_vertex_colors() else None
        return Mesh(np.asarray(obj.vertices), np.asarray(obj.triangles), normals, None, colors)
    raise TypeError(f"mesh: expected a persp.Mesh, a trimesh.Trimesh, an Open3D TriangleMesh or (vertices, faces), got {type(obj).__name__}")
