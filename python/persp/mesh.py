"""Meshes, cameras, rendering and image files.

Load a mesh file, pick a camera, render, save::

    import persp
    mesh = persp.load_mesh("bunny.ply")                # OBJ(+MTL), PLY, glTF/GLB, STL
    cam = persp.Camera.look_at(eye=(0, 0.2, 0.5), target=(0, 0.1, 0))
    img = persp.render(mesh, cam, (480, 640), shade="lambert")   # (480, 640, 3) float32
    persp.save("bunny.png", img)

``render`` and ``Camera.project`` also take trimesh ``Trimesh`` and Open3D ``TriangleMesh``
objects and ``(vertices, faces)`` pairs; textures may be any (H, W, 3|4) uint8 array (imageio,
PIL via ``np.asarray``).

Conventions: OpenGL clip space and camera frame (x right, y up, looking down -z); uvs with the
origin at the bottom-left of the texture; ``Camera.from_intrinsics`` takes OpenCV's pinhole model
(y down, looking down +z, pixel centers at integer coordinates) and converts exactly.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _convert
from . import _persp

__all__ = ["Mesh", "Material", "Camera", "load_mesh", "render", "save", "SHADES", "PerspWarning"]

SHADES = ("albedo", "normals", "normals-camera", "depth", "uv", "triangle", "bary", "lambert", "phong")


class PerspWarning(UserWarning):
    """Something in a file persp could read around (a missing texture, a skipped primitive)."""


@dataclass
class Material:
    """A diffuse color (RGBA in 0..1) and an optional (H, W, 4) uint8 texture (row 0 on top)."""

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
        normals, uvs, colors: optional (N, 3), (N, 2) and (N, 4) float32 per-vertex attributes.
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

    @property
    def bounds(self) -> Tuple[np.ndarray, np.ndarray]:
        return self.positions.min(0), self.positions.max(0)


def load_mesh(path: Union[str, Path]) -> Mesh:
    """Load an OBJ (+MTL), PLY (ASCII or binary), glTF 2.0 (.gltf/.glb) or STL file.

    OBJ's separate position/normal/uv indices are unified into one vertex stream and polygons
    triangulated; glTF nodes' transforms are applied; STL vertices with identical coordinates
    are merged. Missing textures or material files give a ``PerspWarning`` and the material's
    diffuse color.

    Raises:
        FileNotFoundError / OSError: the file cannot be read.
        ValueError: the file is malformed (the message names the line or byte offset), uses an
            unsupported feature, or claims more data than it holds.
    """
    d = _persp.load_mesh(str(path))
    for w in d["warnings"]:
        warnings.warn(w, PerspWarning, stacklevel=2)
    mats = [Material(tuple(m["diffuse"]), m["texture"], m["name"], m["texture_path"]) for m in d["materials"]]
    return Mesh(d["positions"], d["triangles"], d["normals"], d["uvs"], d["colors"], d["material_ids"], mats)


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
    return np.ascontiguousarray(arr)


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
    return np.ascontiguousarray(arr)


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
            uvs = np.asarray(visual.uv)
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


def _points(obj: Any) -> np.ndarray:
    if isinstance(obj, np.ndarray) or isinstance(obj, (list, tuple)) and not (isinstance(obj, tuple) and len(obj) == 2 and np.ndim(obj[0]) == 2):
        return _convert.float_rows(obj, "points", 3)
    return _convert.float_rows(as_mesh(obj).positions, "positions", 3)


def _vec3(v: Any, name: str) -> Tuple[float, float, float]:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got shape {arr.shape}")
    return tuple(float(x) for x in arr)


def _mat4(m: Any, name: str) -> List[List[float]]:
    arr = np.asarray(m, dtype=np.float64)
    if arr.shape == (3, 4):
        arr = np.vstack([arr, [0, 0, 0, 1]])
    if arr.shape != (4, 4):
        raise ValueError(f"{name}: expected a 4x4 (or 3x4) matrix, got shape {arr.shape}")
    return arr.tolist()


class Camera:
    """A view (world to camera) and a lens. Depth planes left as None are fitted to whatever is
    rendered or projected, so that depth precision is spent where the geometry is.

    Build one with ``Camera.look_at``, ``Camera.perspective``, ``Camera.orthographic``,
    ``Camera.from_intrinsics`` or ``Camera.fit``.
    """

    def __init__(self, native: "_persp.Camera"):
        self._native = native

    @classmethod
    def look_at(cls, eye: Sequence[float], target: Sequence[float] = (0, 0, 0), up: Sequence[float] = (0, 1, 0), *,
                fov: float = 45.0, ortho: Optional[float] = None, aspect: Optional[float] = None,
                near: Optional[float] = None, far: Optional[float] = None) -> "Camera":
        """A camera at ``eye`` looking at ``target``; ``fov`` is the vertical field of view in
        degrees, or ``ortho`` the height of an orthographic view. ``aspect`` (width / height)
        defaults to the image's."""
        return cls(_persp.Camera.look_at(_vec3(eye, "eye"), _vec3(target, "target"), _vec3(up, "up"), float(fov), ortho, aspect, near, far))

    @classmethod
    def perspective(cls, fov: float = 45.0, aspect: Optional[float] = None, near: Optional[float] = None,
                    far: Optional[float] = None, *, view: Any = np.eye(4)) -> "Camera":
        """A perspective camera (``gluPerspective``) with a 4x4 world-to-camera ``view`` in the
        OpenGL frame (default: at the origin looking down -z)."""
        return cls(_persp.Camera.from_view(_mat4(view, "view"), float(fov), None, aspect, near, far))

    @classmethod
    def orthographic(cls, height: float, aspect: Optional[float] = None, near: Optional[float] = None,
                     far: Optional[float] = None, *, view: Any = np.eye(4)) -> "Camera":
        """An orthographic camera showing ``height`` world units vertically."""
        return cls(_persp.Camera.from_view(_mat4(view, "view"), 45.0, float(height), aspect, near, far))

    @classmethod
    def from_intrinsics(cls, fx: float, fy: float, cx: float, cy: float, width: int, height: int, *,
                        R: Any = None, t: Any = None, extrinsics: Any = None, K: Any = None,
                        near: Optional[float] = None, far: Optional[float] = None) -> "Camera":
        """An OpenCV pinhole camera: ``u = fx X/Z + cx``, ``v = fy Y/Z + cy`` in OpenCV's camera
        frame (x right, y down, looking down +z; pixel centers at integers), with world-to-camera
        ``R`` (3x3) and ``t`` (3,), or ``extrinsics`` (4x4 or 3x4 ``[R|t]``). A point the
        intrinsics put at (u, v) lands in pixel (row round(v), column round(u))."""
        if extrinsics is not None and (R is not None or t is not None):
            raise ValueError("extrinsics: give either extrinsics or R/t, not both")
        if extrinsics is None:
            m = np.eye(4)
            if R is not None:
                r = np.asarray(R, np.float64)
                if r.shape != (3, 3):
                    raise ValueError(f"R: expected a 3x3 rotation, got shape {r.shape}")
                m[:3, :3] = r
            if t is not None:
                m[:3, 3] = _vec3(np.asarray(t).reshape(-1), "t")
            extrinsics = m
        return cls(_persp.Camera.from_intrinsics(float(fx), float(fy), float(cx), float(cy), int(width), int(height), _mat4(extrinsics, "extrinsics"), near, far))

    @classmethod
    def fit(cls, mesh: Any, *, direction: Optional[Sequence[float]] = None, fov: float = 45.0,
            ortho: bool = False, aspect: float = 1.0) -> "Camera":
        """The default framing: the whole mesh (or point set) in view from ``direction``
        (pointing from the center toward the eye; default front, a little right and above)."""
        d = None if direction is None else _vec3(direction, "direction")
        return cls(_persp.Camera.fit(_points(mesh), d, float(fov), bool(ortho), float(aspect)))

    def project(self, mesh_or_points: Any, size: Optional[Tuple[int, int]] = None) -> np.ndarray:
        """Clip-space positions (N, 4) float32 of a mesh's vertices or of (N, 3) points.
        ``size`` = (height, width) gives the aspect when the camera has none (and must match a
        pinhole camera's image)."""
        h, w = (None, None) if size is None else _convert.resolution(size)
        return self._native.project(_points(mesh_or_points), h, w)

    def clip_from_world(self, size: Optional[Tuple[int, int]] = None, points: Any = None) -> np.ndarray:
        """The 4x4 world-to-clip matrix (float64); ``points`` fit depth planes left unset."""
        h, w = (None, None) if size is None else _convert.resolution(size)
        return self._native.clip_from_world(h, w, None if points is None else _points(points))

    @property
    def view_matrix(self) -> np.ndarray:
        """World to camera, OpenGL frame (x right, y up, looking down -z), 4x4 float64."""
        return self._native.view_matrix

    @property
    def eye(self) -> np.ndarray:
        return np.array(self._native.eye)

    @property
    def forward(self) -> np.ndarray:
        return np.array(self._native.forward)

    @property
    def kind(self) -> str:
        """"perspective", "orthographic" or "pinhole"."""
        return self._native.kind

    def __repr__(self) -> str:
        return repr(self._native)


def render(mesh: Any, camera: Optional[Camera] = None, size: Tuple[int, int] = (512, 512), shade: str = "lambert", *,
           background: Union[str, Sequence[float]] = "white", cull: str = "none", filter: str = "trilinear",
           colormap: str = "viridis", legend: bool = False, gbuffer: bool = False,
           threads: Optional[int] = None) -> Union[np.ndarray, Tuple[np.ndarray, Dict[str, np.ndarray]]]:
    """Render a mesh to a float32 image in 0..1.

    Args:
        mesh: a ``persp.Mesh``, trimesh ``Trimesh``, Open3D ``TriangleMesh`` or (vertices, faces).
        camera: a ``Camera``; None frames the whole mesh (``Camera.fit``).
        size: (height, width).
        shade: one of ``SHADES``: albedo, normals, normals-camera, depth, uv, triangle, bary,
            lambert, phong.
        background: "white", "black", "transparent" (adds alpha), "#rrggbb" or an RGB triple.
        cull: "none", "back" or "front".
        filter: texture filter: "nearest", "bilinear", "trilinear" (mip-mapped, default) or "anisotropic".
        colormap: depth coloring, "viridis" or "gray" (one channel).
        legend: draw the depth range into "depth" images.
        gbuffer: also return a dict of every G-buffer array (tri_id, bary, depth, w, view_depth,
            position, normal, uv if any, image).

    Returns:
        (H, W, 3) RGB, (H, W, 4) RGBA on a transparent background, (H, W) or (H, W, 2) for gray
        depth; with ``gbuffer=True`` a pair (image, dict).
    """
    h, w = _convert.resolution(size)
    m = as_mesh(mesh)
    if camera is None:
        camera = Camera.fit(m, aspect=w / h)
    if not isinstance(camera, Camera):
        raise TypeError(f"camera: expected a persp.Camera, got {type(camera).__name__}")
    shade = _convert.choice(shade, "shade", SHADES)
    if not isinstance(background, str):
        rgb = np.asarray(background, np.float64).reshape(-1)
        if rgb.shape != (3,):
            raise ValueError(f"background: expected 3 numbers in 0..1, got {background!r}")
        background = ",".join(repr(float(c)) for c in rgb)
    mats = m.materials or [Material()]
    materials = [(str(mt.name), _rgba(mt.diffuse), _texture(mt.texture, "materials.texture")) for mt in mats]
    ids = None if m.material_ids is None else _convert.index_rows(np.asarray(m.material_ids).reshape(-1, 1), "material_ids", 1).astype(np.int64).reshape(-1)
    out, _range = _persp.render(
        _convert.float_rows(m.positions, "positions", 3),
        _convert.index_rows(m.triangles, "triangles", 3).astype(np.int64, copy=False),
        _optional_rows(m.normals, "normals", 3),
        _optional_rows(m.uvs, "uvs", 2),
        _colors(m.colors),
        ids,
        materials,
        camera._native,
        h, w, shade, str(filter), str(colormap), bool(legend), str(cull), str(background),
        _convert.threads(threads),
    )
    image = out["image"]
    return (image, out) if gbuffer else image


def save(path: Union[str, Path], data: Union[np.ndarray, Dict[str, Any]]) -> None:
    """Save an array, or a dict of arrays, by extension.

    - ``.png``: uint8 -> 8-bit, uint16 -> 16-bit; float in 0..1: (H, W) or (H, W, 2) -> 16-bit
      (depth), (H, W, 3|4) -> 8-bit RGB/RGBA. bool arrays are saved as 0/255 uint8.
    - ``.exr``: float channels (Y, Y A, R G B or R G B A for one array; ``name``/``name.X``...
      for a dict; all arrays the same height and width).
    - ``.npy``: the array; ``.npz``: a dict (or one array, as "arr_0").

    The file is written to a temporary name and renamed, so a failed save leaves nothing behind.
    """
    several = isinstance(data, dict)
    items = data.items() if several else [("arr_0" if str(path).lower().endswith(".npz") else "image", data)]
    arrays = {}
    for name, value in items:
        arr = np.asarray(value)
        if arr.dtype == np.bool_:
            arr = arr.astype(np.uint8) * (255 if str(path).lower().endswith(".png") else 1)
        elif arr.dtype.kind == "f":
            arr = arr.astype(np.float32)
        elif arr.dtype.kind in "iu" and arr.dtype not in (np.uint8, np.uint16, np.int32):
            if arr.size and (arr.min() < np.iinfo(np.int32).min or arr.max() > np.iinfo(np.int32).max):
                raise ValueError(f"{name}: integer values out of int32 range")
            arr = arr.astype(np.int32)
        elif arr.dtype.kind not in "iu":
            raise TypeError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
        arrays[str(name)] = np.ascontiguousarray(arr)
    _persp.save(str(path), arrays, several)
