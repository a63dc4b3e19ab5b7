"""Analytic antialiasing at silhouette edges, and its gradient (the visibility gradient).

Where two 4-neighbour pixels see different triangles, the silhouette edge of the nearer one (the
*occluder*) is intersected with the segment between the two pixel centres, and the pixel on the
wrong side of the crossing is blended toward its neighbour by the distance from the crossing to
the pixel boundary (docs/gradients.md, "Antialias"). The backward pass differentiates that blend
with respect to the colours and to the clip-space positions of the edge's vertices, which is what
makes silhouettes learnable:

>>> import numpy as np, persp
>>> pos = np.array([[-0.9, -0.8, 0, 1], [0.7, -0.9, 0, 1], [-0.6, 0.9, 0, 1]], np.float32)
>>> tri = np.array([[0, 1, 2]])
>>> frags = persp.rasterize(pos, tri, (32, 32))
>>> color = (frags.tri_id >= 0).astype(np.float32)       # white on black
>>> topo = persp.Topology(tri)                            # the edge table, built once
>>> image = persp.antialias(color, frags, pos, tri, topology=topo)
>>> bool(np.any((image > 0) & (image < 1)))               # the edges are blended
True
>>> grad_color, grad_pos = persp.antialias_backward(np.ones_like(image), color, frags, pos, tri, topo)
>>> grad_pos.shape, bool(np.any(grad_pos[:, :2] != 0))    # d sum(image) / d pos: the area grows
((3, 4), True)

Both are the same bytes for every thread count and every run.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from . import _convert, batch
from .batch import FragmentsBatch
from ._persp import Fragments as _Fragments
from ._persp import Topology as _NativeTopology
from ._persp import antialias as _antialias
from ._persp import antialias_backward as _antialias_backward

__all__ = ["Topology", "antialias", "antialias_backward"]


class Topology:
    """The edge table of a triangle list, for ``antialias`` (build it once per mesh and reuse it).

    Edges are sorted by (min, max) vertex id, each with its triangles in increasing index and
    their opposite vertices; the table is the same for every run and thread count.

    Args:
        tri: (M, 3) vertex indices, int32 or int64 (non-negative).
    """

    def __init__(self, tri: Any) -> None:
        self._native = _NativeTopology(_convert.index_rows(tri, "tri", 3))

    @property
    def triangle_count(self) -> int:
        return self._native.triangle_count

    @property
    def edge_count(self) -> int:
        return self._native.edge_count

    def edges(self) -> np.ndarray:
        """(E, 2) int64: every distinct edge as (min, max) vertex ids, sorted."""
        return self._native.edges()

    def __repr__(self) -> str:
        return f"Topology(triangles={self.triangle_count}, edges={self.edge_count})"


def _color(value: Any, name: str, dtype: Optional[np.dtype] = None) -> Tuple[np.ndarray, bool]:
    """An (H, W, C) C-contiguous float32 or float64 array (float64 stays float64), and whether the
    input was (H, W)."""
    try:
        arr = np.asarray(value)
    except Exception as e:  # ragged lists and the like
        raise ValueError(f"{name}: cannot be read as an array ({e})") from None
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got an array of dtype {arr.dtype}")
    flat = arr.ndim == 2
    if flat:
        arr = arr[:, :, None]
    if arr.ndim != 3:
        raise ValueError(f"{name}: expected an (H, W, C) or (H, W) image, got shape {arr.shape}")
    if dtype is None:
        dtype = np.float64 if arr.dtype == np.float64 else np.float32
    return _convert.native(arr, dtype), flat


def _pos(value: Any) -> np.ndarray:
    """(N, 4) positions, float64 kept as float64, anything else float32."""
    arr = _convert._asarray(value, "pos")
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"pos: expected an (N, 4) array, got shape {arr.shape}")
    return _convert.native(arr, np.float64 if arr.dtype == np.float64 else np.float32)


def _common(frags: Any, topology: Any) -> Any:
    if not isinstance(frags, _Fragments):
        raise TypeError(f"frags: expected a persp.Fragments, got {type(frags).__name__}")
    if topology is None:
        return None
    if not isinstance(topology, Topology):
        raise TypeError(f"topology: expected a persp.Topology, got {type(topology).__name__}")
    return topology._native


def _rows(rows: str) -> str:
    return _convert.choice(rows, "rows", ("top_down", "bottom_up"))


def _batch_topology(frags: FragmentsBatch, tri: Any, topology: Optional[Topology]) -> Tuple[np.ndarray, list]:
    """The checked ``tri`` and each image's topology: an instanced batch shares one (built once
    if None); with ranges, each range has its own (built per image; a given one is refused)."""
    tri = _convert.index_rows(tri, "tri", 3)
    if frags.ranges is None:
        shared = Topology(tri) if topology is None else topology
        return tri, [shared] * len(frags)
    if topology is not None:
        raise ValueError("topology: a batch with ranges builds each range's own; pass None")
    return tri, [None] * len(frags)


def antialias(
    color: Any,
    frags: _Fragments,
    pos: Any,
    tri: Any,
    topology: Optional[Topology] = None,
    *,
    rows: str = "top_down",
    threads: Optional[int] = None,
) -> np.ndarray:
    """Antialias a shaded image at its silhouette edges.

    Args:
        color: (H, W, C) or (H, W) image shaded from ``frags`` (the background at empty pixels),
            float32 or float64 (kept; other dtypes become float32).
        frags: the result of ``rasterize(pos, tri, (H, W))``.
        pos: the (N, 4) clip-space positions given to ``rasterize`` (float64 is accepted, and used
            at full precision for the edges, if it rounds to the float32 values rasterized).
        tri: the (M, 3) triangles given to ``rasterize``.
        topology: ``Topology(tri)``, to reuse across calls (built per call if None).
        rows: the row order of ``color`` and of the result: "top_down" (persp's, as ``frags``)
            or "bottom_up" (OpenGL's framebuffer order): read and written in place, the same
            values as flipping the rows around a top-down call.
        threads: as in ``rasterize``; the output is the same bytes for every count.

    Returns:
        The antialiased image, shaped and typed like ``color``.

    Raises:
        ValueError: a shape that does not fit ``frags``; ``pos``, ``tri`` or ``topology`` that are
            not the ones ``frags`` was rasterized from.
    """
    if isinstance(frags, FragmentsBatch):
        tri, topologies = _batch_topology(frags, tri, topology)
        colors = batch.per_image(color, frags, "color")
        return batch.stack([
            antialias(colors[b], frags[b], batch.image_arg(pos, b, frags, "pos", 3), frags.triangles(tri, b), topologies[b],
                      rows=rows, threads=threads)
            for b in range(len(frags))
        ])
    native_topology = _common(frags, topology)
    color, flat = _color(color, "color")
    out = _antialias(color, frags, _pos(pos), _convert.index_rows(tri, "tri", 3), native_topology, _rows(rows),
                     _convert.threads(threads))
    return out[:, :, 0] if flat else out


def antialias_backward(
    grad_out: Any,
    color: Any,
    frags: _Fragments,
    pos: Any,
    tri: Any,
    topology: Optional[Topology] = None,
    *,
    rows: str = "top_down",
    threads: Optional[int] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """The gradients of ``sum(grad_out * antialias(color, frags, pos, tri))``.

    Args:
        grad_out: the upstream gradient, shaped like ``color``. NaN or infinity propagates.
        color, frags, pos, tri, topology, rows, threads: as in ``antialias`` (``rows`` is also
            the row order of ``grad_out`` and ``grad_color``).

    Returns:
        ``(grad_color, grad_pos)``: ``grad_color`` shaped like ``color`` (float64 if ``color`` or
        ``grad_out`` is float64, else float32); ``grad_pos`` (N, 4) in ``pos``'s dtype (float64 or
        float32), with a zero z column (the crossing does not depend on depth).

    Both are the same bytes for every thread count and every run (no atomics: each pixel gathers
    its neighbours' terms in a fixed order, and the position terms are summed in image order).
    """
    if isinstance(frags, FragmentsBatch):
        tri, topologies = _batch_topology(frags, tri, topology)
        grads, colors = batch.per_image(grad_out, frags, "grad_out"), batch.per_image(color, frags, "color")
        parts = [
            antialias_backward(grads[b], colors[b], frags[b], batch.image_arg(pos, b, frags, "pos", 3), frags.triangles(tri, b),
                               topologies[b], rows=rows, threads=threads)
            for b in range(len(frags))
        ]
        grad_color, grad_pos = zip(*parts)
        return batch.stack(grad_color), batch.combine(grad_pos, batch.is_shared(pos, 3))
    native_topology = _common(frags, topology)
    grad_arr, flat_g = _color(grad_out, "grad_out")
    color_arr, flat_c = _color(color, "color")
    dtype = np.float64 if np.float64 in (grad_arr.dtype, color_arr.dtype) else np.float32
    grad_arr, color_arr = grad_arr.astype(dtype, copy=False), color_arr.astype(dtype, copy=False)
    if grad_arr.shape != color_arr.shape:
        raise ValueError(f"grad_out: expected the shape of color {np.shape(color)}, got {np.shape(grad_out)}")
    grad_color, grad_pos = _antialias_backward(
        grad_arr, color_arr, frags, _pos(pos), _convert.index_rows(tri, "tri", 3), native_topology, _rows(rows), _convert.threads(threads)
    )
    return (grad_color[:, :, 0] if flat_c else grad_color), grad_pos
