"""Triangles into a G-buffer: ``rasterize``, returning (or drawing into) a ``Fragments``.

Conventions (docs/conventions.md): OpenGL clip space (visible where -w <= x, y, z <= w), pixel
(row r, column c) centered at NDC x = 2(c + 0.5)/W - 1, y = 1 - 2(r + 0.5)/H (row 0 on top),
front faces counter-clockwise in NDC, the top-left fill rule, depth ties to the lower index.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple, Union

from . import _convert, batch
from ._persp import Fragments
from .batch import FragmentsBatch
from ._persp import rasterize as _rasterize

__all__ = ["Fragments", "rasterize"]

_CULL = ("none", "back", "front")


def rasterize(
    pos: Any,
    tri: Any,
    resolution: Tuple[int, int],
    cull: str = "none",
    *,
    threads: Optional[int] = None,
    out: Optional[Fragments] = None,
    simd: bool = True,
    ranges: Any = None,
) -> Union[Fragments, FragmentsBatch]:
    """Rasterize clip-space triangles into a G-buffer.

    Args:
        pos: (N, 4) clip-space vertex positions (x, y, z, w), anything convertible to float32;
            (B, N, 4) for a batch of B images of the same triangles (``persp.batch``).
        tri: (M, 3) vertex indices, int32 or int64 (integral floats are accepted too).
        resolution: (height, width) in pixels, each 1..16384, at most 2**26 pixels in all.
        cull: "none", "back" or "front"; front faces are counter-clockwise in NDC.
        threads: worker threads; default: the PERSP_NUM_THREADS environment variable, else all
            cores. The output is the same bytes for every count.
        out: a Fragments of the same resolution to render into (reuses its memory).
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).
        ranges: (B, 2) rows of (first triangle, count): a batch of B images, image b drawing
            ``tri[first:first + count]`` with the shared (N, 4) ``pos`` (``persp.batch``).

    Returns:
        Fragments with ``tri_id`` (H, W) int32 (-1 where empty), ``bary`` (H, W, 3) float32
        (perspective-correct weights of ``tri[tri_id]``'s vertices, 0 where empty), ``depth``
        (H, W) float32 NDC z/w and ``w`` (H, W) float32 clip-space w (+inf where empty).

    Raises:
        ValueError: a non-finite vertex, a bad shape or resolution, an unknown cull mode.
        IndexError: a triangle refers to a vertex that does not exist.
        TypeError: complex, string or fractional inputs.

    The GIL is released while rendering. A Fragments that another thread is drawing into (as
    ``out=``, ``over=`` or ``draw_wireframe``'s target) is refused with a ValueError naming the
    argument, as is reading one (``interpolate``) while it is drawn into. ``tri`` is copied as it
    is checked (``interpolate``'s too), so another thread writing it during the call changes at
    most which picture is drawn, never makes the call fail. Freeing an input during a call
    (``ndarray.resize(..., refcheck=False)``) is unsafe, as numpy documents, and may crash.

    >>> import numpy as np, persp
    >>> pos = np.array([[-1, -1, 0, 1], [1.2, -1, 0, 1], [-1, 1.2, 0, 1]], np.float32)
    >>> frags = persp.rasterize(pos, [[0, 1, 2]], (4, 4))
    >>> frags.tri_id  # the lower-left half (pixel centers x + y < 0.2 in NDC)
    array([[ 0, -1, -1, -1],
           [ 0,  0, -1, -1],
           [ 0,  0,  0, -1],
           [ 0,  0,  0,  0]], dtype=int32)
    >>> [round(float(b), 3) for b in frags.bary[1, 0]]  # at NDC (-0.75, 0.25): (1 - u - v, u, v)
    [0.318, 0.114, 0.568]
    """
    height, width = _convert.resolution(resolution)
    cull = _convert.choice(cull, "cull", _CULL)
    if out is not None and not isinstance(out, Fragments):
        raise TypeError(f"out: expected a persp.Fragments, got {type(out).__name__}")
    threads = _convert.threads(threads)
    pos = _convert._asarray(pos, "pos")
    if ranges is not None or pos.ndim == 3:
        if out is not None:
            raise TypeError("out: a batch is rasterized into new arrays; out= takes one image's Fragments")
        tri = _convert.index_rows(tri, "tri", 3)
        return batch.rasterize(pos, tri, ranges, lambda p, t: _rasterize(p, t, height, width, cull, threads, bool(simd), None))
    pos = _convert.float_rows(pos, "pos", 4)
    tri = _convert.index_rows(tri, "tri", 3)
    return _rasterize(pos, tri, height, width, cull, threads, bool(simd), out)
