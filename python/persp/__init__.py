"""persp: an exact, fast software rasterizer with perspective-correct interpolation.

Rasterize clip-space triangles into a G-buffer (triangle id, perspective-correct barycentrics,
NDC depth and clip-space w per pixel), then interpolate any per-vertex attributes over it::

    import numpy as np, persp
    pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1]], np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, (64, 64))
    colors = persp.interpolate(np.eye(3), frags, tri)     # (64, 64, 3)

Conventions (docs/conventions.md): OpenGL clip space (visible where -w <= x, y, z <= w), pixel
(row r, column c) centered at NDC x = 2(c + 0.5)/W - 1, y = 1 - 2(r + 0.5)/H (row 0 on top),
front faces counter-clockwise in NDC, the top-left fill rule, depth ties to the lower index.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from . import _convert
from ._persp import Fragments, __version__
from ._persp import interpolate as _interpolate
from ._persp import rasterize as _rasterize
from .lines import draw_wireframe, mesh_edges, rasterize_lines, rasterize_points
from .texture import Texture, flip_v, texture, texture_fragments

__all__ = ["Fragments", "rasterize", "interpolate", "__version__"]
from .mesh import Camera, Material, Mesh, PerspWarning, SHADES, load_mesh, render, save  # noqa: E402
__all__ += ["Camera", "Material", "Mesh", "PerspWarning", "SHADES", "load_mesh", "render", "save"]
__all__ += ["rasterize_lines", "rasterize_points", "draw_wireframe", "mesh_edges"]
__all__ += ["Texture", "texture", "texture_fragments", "flip_v"]

_CULL = ("none", "back", "front")
_MODES = ("perspective", "affine", "flat")


def rasterize(
    pos: Any,
    tri: Any,
    resolution: Tuple[int, int],
    cull: str = "none",
    *,
    threads: Optional[int] = None,
    out: Optional[Fragments] = None,
    simd: bool = True,
) -> Fragments:
    """Rasterize clip-space triangles into a G-buffer.

    Args:
        pos: (N, 4) clip-space vertex positions (x, y, z, w), anything convertible to float32.
        tri: (M, 3) vertex indices, int32 or int64 (integral floats are accepted too).
        resolution: (height, width) in pixels, each 1..16384, at most 2**26 pixels in all.
        cull: "none", "back" or "front"; front faces are counter-clockwise in NDC.
        threads: worker threads; default: the PERSP_NUM_THREADS environment variable, else all
            cores. The output is the same bytes for every count.
        out: a Fragments of the same resolution to render into (reuses its memory).
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).

    Returns:
        Fragments with ``tri_id`` (H, W) int32 (-1 where empty), ``bary`` (H, W, 3) float32
        (perspective-correct weights of ``tri[tri_id]``'s vertices, 0 where empty), ``depth``
        (H, W) float32 NDC z/w and ``w`` (H, W) float32 clip-space w (+inf where empty).

    Raises:
        ValueError: a non-finite vertex, a bad shape or resolution, an unknown cull mode.
        IndexError: a triangle refers to a vertex that does not exist.
        TypeError: complex, string or fractional inputs.

    The GIL is released while rendering.
    """
    height, width = _convert.resolution(resolution)
    pos = _convert.float_rows(pos, "pos", 4)
    tri = _convert.index_rows(tri, "tri", 3)
    cull = _convert.choice(cull, "cull", _CULL)
    if out is not None and not isinstance(out, Fragments):
        raise TypeError(f"out: expected a persp.Fragments, got {type(out).__name__}")
    return _rasterize(pos, tri, height, width, cull, _convert.threads(threads), bool(simd), out)


def interpolate(
    attr: Any,
    frags: Fragments,
    tri: Any,
    mode: str = "perspective",
    *,
    threads: Optional[int] = None,
    out: Optional[np.ndarray] = None,
    derivatives: bool = False,
) -> Any:
    """Interpolate per-vertex attributes over a G-buffer.

    Args:
        attr: (N, C) per-vertex attributes (or (N,) for one channel).
        frags: the result of ``rasterize``.
        tri: the (M, 3) triangles given to ``rasterize``.
        mode: "perspective" (default, correct in 3D), "affine" (linear in screen space, OpenGL
            ``noperspective``; on near-clipped triangles linear over each clipped piece, as
            OpenGL does) or "flat" (the value at each triangle's first vertex).
        threads: as in ``rasterize``.
        out: a float32 C-contiguous array of the result's shape to write into (every value is
            written), so that repeated frames reuse memory; it is returned.
        derivatives: also return the analytic screen-space derivatives, ``(values, d_dx, d_dy)``
            of the same shape: ``d_dx`` per pixel to the right, ``d_dy`` per pixel *down* (one
            image row; GLSL's ``dFdy`` is ``-d_dy``). Zero for "flat" and empty pixels.

    Returns:
        (H, W, C) float32 (or (H, W) for a 1-D ``attr``); 0 where no triangle covers the pixel.
    """
    if not isinstance(frags, Fragments):
        raise TypeError(f"frags: expected a persp.Fragments, got {type(frags).__name__}")
    one_channel = np.ndim(attr) == 1
    attr = _convert.float_rows(attr, "attr", None)
    tri = _convert.index_rows(tri, "tri", 3)
    mode = _convert.choice(mode, "mode", _MODES)
    target = None
    if out is not None:
        if not isinstance(out, np.ndarray) or out.dtype != np.float32:
            raise TypeError(f"out: expected a float32 numpy array, got {type(out).__name__}")
        target = out[..., None] if one_channel and out.ndim == 2 else out
        if target.ndim != 3:
            raise ValueError(f"out: expected an (H, W, C) array, got shape {out.shape}")
    if derivatives:
        values, d_dx, d_dy = _interpolate(attr, frags, tri, mode, _convert.threads(threads), None, True)
        if target is not None:
            if target.shape != values.shape:
                raise ValueError(f"out: expected a float32 array of shape {values.shape}, got {out.shape}")
            target[...] = values
        squeeze = (lambda v: v[..., 0]) if one_channel else (lambda v: v)
        return (squeeze(values) if out is None else out), squeeze(d_dx), squeeze(d_dy)
    values = _interpolate(attr, frags, tri, mode, _convert.threads(threads), target)
    if out is not None:
        return out
    return values[..., 0] if one_channel else values
