"""Segments and points, perspective-correct, into the same G-buffer as triangles.

Every covered pixel holds what a triangle pixel holds (``Fragments``): ``tri_id`` is the segment
(or point) id, ``bary`` the perspective-correct weights of its vertices, ``(1 - t, t, 0)`` for a
segment (``t`` along it, 0 at ``seg[i, 0]``) and ``(1, 0, 0)`` for a point, ``depth`` NDC z/w and
``w`` clip-space w. So ``persp.interpolate`` works with the indices padded to three columns:

>>> import numpy as np, persp
>>> pos = np.array([[-1, -1, 0, 1], [1, 1, 0, 1], [1, -1, 0, 1]], np.float32)
>>> seg = np.array([[0, 1]])
>>> attr = np.array([[0.0], [1.0], [0.0]], np.float32)  # 0 at seg's start, 1 at its end
>>> frags = persp.rasterize_lines(pos, seg, (8, 8))
>>> t = persp.interpolate(attr, frags, np.c_[seg, seg[:, 1]])[..., 0]
>>> [round(float(t[r, 7 - r]), 4) for r in (7, 0)]  # along the diagonal: bottom-left, top-right
[0.0625, 0.9375]
>>> frags = persp.rasterize_points(pos, (8, 8), size=3.0)
>>> int((frags.tri_id == 2).sum())  # point 2 at the bottom-right corner: a quarter of 3 x 3 on screen
4

Triangles and lines in one buffer: rasterize the triangles, then draw the lines ``over`` them with a
depth bias; segment ``s`` gets id ``T + s`` (``T = frags.triangle_count`` before the call), so
``frags.tri_id >= T`` marks the line pixels, and interpolation takes both kinds stacked:

>>> tri = np.array([[0, 2, 1]])
>>> frags = persp.rasterize(pos, tri, (8, 8))
>>> T = frags.triangle_count
>>> _ = persp.rasterize_lines(pos, seg, (8, 8), over=frags, depth_bias=1e-4)
>>> lines = frags.tri_id >= T
>>> int(lines.sum())  # the diagonal
8
>>> colors = persp.interpolate(attr, frags, np.r_[tri, np.c_[seg, seg[:, 1]]])

``draw_wireframe`` draws a mesh's own edges over its rasterization with a bias scaled to each
triangle's depth slope, so that every edge pixel on the surface shows and edges behind other
surfaces stay hidden. Details and rules: ``docs/lines.md``.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from . import _convert
from ._persp import Fragments
from ._persp import draw_wireframe as _draw_wireframe
from ._persp import mesh_edges as _mesh_edges
from ._persp import rasterize_lines as _rasterize_lines
from ._persp import rasterize_points as _rasterize_points

__all__ = ["rasterize_lines", "rasterize_points", "draw_wireframe", "mesh_edges"]


def _fragments(value: Any, name: str) -> Optional[Fragments]:
    if value is not None and not isinstance(value, Fragments):
        raise TypeError(f"{name}: expected a persp.Fragments, got {type(value).__name__}")
    return value


def rasterize_lines(
    pos: Any,
    seg: Any,
    resolution: Tuple[int, int],
    width: float = 1.0,
    *,
    over: Optional[Fragments] = None,
    depth_bias: float = 0.0,
    threads: Optional[int] = None,
    simd: bool = True,
) -> Fragments:
    """Rasterize clip-space line segments, perspective-correct.

    Args:
        pos: (N, 4) clip-space vertex positions, anything convertible to float32.
        seg: (S, 2) vertex indices of the segments' ends, int32 or int64.
        resolution: (height, width) in pixels.
        width: line width in pixels, in (0, 1024]. Exactly 1: the diamond-exit rule of the OpenGL
            and Direct3D specifications (half-open segments: a polyline draws each joint once).
            Otherwise a screen-space rectangle with butt caps, covered like triangles.
        over: a Fragments (a triangle raster, say) to draw over instead of a new buffer: a
            segment takes a pixel where its z/w is below the pixel's depth plus ``depth_bias``;
            segment ``s`` gets id ``over.triangle_count + s``. ``over`` is updated and returned.
        depth_bias: NDC depth the segments are favoured by against what ``over`` holds, so that
            an edge lying on a surface stays visible (about 0.7 x the surface's depth change per
            pixel; ``draw_wireframe`` works it out per triangle).
        threads: worker threads; the output is the same bytes for every count.
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).

    Returns:
        Fragments: ``tri_id`` the segment id (-1 where empty), ``bary`` (1 - t, t, 0) with t
        perspective-correct along the segment as given (clipped segments keep their parent's t),
        ``depth`` z/w, ``w`` clip-space w.

    Raises:
        ValueError: a non-finite vertex, a bad shape, width or bias, ``over`` of another size.
        IndexError: a segment refers to a vertex that does not exist.
        TypeError: complex, string or fractional inputs, ``over`` not a Fragments.
    """
    height, width_px = _convert.resolution(resolution)
    pos = _convert.float_rows(pos, "pos", 4)
    seg = _convert.index_rows(seg, "seg", 2)
    over = _fragments(over, "over")
    return _rasterize_lines(
        pos, seg, height, width_px, _convert.number(width, "width"), _convert.number(depth_bias, "depth_bias"), _convert.threads(threads), bool(simd), over
    )


def rasterize_points(
    pos: Any,
    resolution: Tuple[int, int],
    size: float = 1.0,
    *,
    over: Optional[Fragments] = None,
    depth_bias: float = 0.0,
    threads: Optional[int] = None,
    simd: bool = True,
) -> Fragments:
    """Rasterize every vertex of ``pos`` as a square of ``size`` pixels, depth-tested.

    The square is half-open (left and top sides in, right and bottom out, the top-left rule), so
    an integer size n covers exactly n x n pixels. Points outside the near or far plane, or behind
    the camera, are not drawn. Point ``i`` has id ``i`` (``over.triangle_count + i`` when drawn
    ``over`` a buffer) and weights (1, 0, 0). Arguments as ``rasterize_lines``.
    """
    height, width = _convert.resolution(resolution)
    pos = _convert.float_rows(pos, "pos", 4)
    over = _fragments(over, "over")
    return _rasterize_points(
        pos, height, width, _convert.number(size, "size"), _convert.number(depth_bias, "depth_bias"), _convert.threads(threads), bool(simd), over
    )


def draw_wireframe(
    pos: Any,
    tri: Any,
    frags: Fragments,
    width: float = 1.0,
    *,
    depth_bias: float = 0.0,
    threads: Optional[int] = None,
    simd: bool = True,
) -> Fragments:
    """Draw the edges of the mesh (``pos``, ``tri``) over ``frags``, its own rasterization.

    Edge ``e`` of ``mesh_edges(tri)`` gets id ``T + e`` (``T = len(tri)``), so
    ``frags.tri_id >= len(tri)`` marks the wireframe: shade first, then paint those pixels. Each
    triangle's pixels get a bias scaled to its depth slope (plus ``depth_bias``), so edges on
    the surface show at every pixel and edges behind other surfaces stay hidden. ``frags`` is
    updated and returned.
    """
    pos = _convert.float_rows(pos, "pos", 4)
    tri = _convert.index_rows(tri, "tri", 3)
    if not isinstance(frags, Fragments):
        raise TypeError(f"frags: expected a persp.Fragments, got {type(frags).__name__}")
    return _draw_wireframe(pos, tri, frags, _convert.number(width, "width"), _convert.number(depth_bias, "depth_bias"), _convert.threads(threads), bool(simd))


def mesh_edges(tri: Any) -> np.ndarray:
    """The distinct edges of triangles ``tri`` as an (E, 2) int64 array, each once, in the order
    they are first met (``[i, j]`` as in the first triangle that has it)."""
    return _mesh_edges(_convert.index_rows(tri, "tri", 3))
