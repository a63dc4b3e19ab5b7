"""Backward passes of ``rasterize`` and ``interpolate``: exact, deterministic gradients.

The gradients are the exact derivatives of persp's forward formulas (docs/gradients.md derives
each one), computed and accumulated in float64 in an order fixed by the data alone, so they are
the same bits for every ``threads``. Inputs may be float32 or float64: if any float input of a call
(``pos``, ``attr`` or an upstream gradient) is float64, the outputs are float64, else float32.

A pipeline ``rasterize -> interpolate -> loss`` is differentiated in reverse:

>>> import numpy as np, persp
>>> pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 2], [0, 1, 0, 1.5]], np.float32)
>>> tri = np.array([[0, 1, 2]])
>>> col = np.eye(3)
>>> frags = persp.rasterize(pos, tri, (16, 16))
>>> color = persp.interpolate(col, frags, tri)
>>> g = persp.interpolate_backward(np.ones_like(color), frags, col, tri)   # loss = color.sum()
>>> g_pos = persp.rasterize_backward(frags, pos, tri, grad_bary=g.grad_bary)
>>> g_pos.shape, g_pos.dtype
((3, 4), dtype('float64'))
>>> bool(np.abs(g_pos).max() < 1e-9)   # the weights sum to 1: moving corners keeps the sum
True
>>> bool(np.isclose(g.grad_attr.sum(), 3 * (frags.tri_id == 0).sum()))   # each pixel: sum b = 1, 3 channels
True

Non-finite upstream gradients propagate: a NaN or inf at a covered pixel reaches that pixel's
triangle's vertices (and attributes); at an empty pixel it is ignored, as every value there is.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Optional

import numpy as np

from . import _convert, batch
from ._persp import Fragments
from .batch import FragmentsBatch
from ._persp import interpolate_backward as _interpolate_backward
from ._persp import rasterize_backward as _rasterize_backward

__all__ = ["rasterize_backward", "interpolate_backward", "InterpolateGrads"]

_MODES = ("perspective", "affine", "flat")


class InterpolateGrads(NamedTuple):
    """What ``interpolate_backward`` returns.

    Attributes:
        grad_attr: (N, C), the gradient of the attributes (like ``attr``; (N,) for a 1-D one).
        grad_bary: (H, W, 3), of ``frags.bary``: pass it to ``rasterize_backward``.
        grad_dbary_dx: (H, W, 3) of the barycentrics' derivatives per +1 column, when
            ``grad_d_dx`` was given, else None (``rasterize_backward``'s ``grad_dbary_dx``).
        grad_dbary_dy: the same per +1 row (downward), when ``grad_d_dy`` was given.
    """

    grad_attr: np.ndarray
    grad_bary: np.ndarray
    grad_dbary_dx: Optional[np.ndarray]
    grad_dbary_dy: Optional[np.ndarray]


def _float_array(value: Any, name: str, shape: tuple) -> np.ndarray:
    """``value`` as a C-contiguous float array of ``shape``, float64 kept, anything else float32."""
    arr = _convert._asarray(value, name)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    return arr


def _frags(frags: Any) -> Fragments:
    if not isinstance(frags, Fragments):
        raise TypeError(f"frags: expected a persp.Fragments, got {type(frags).__name__}")
    return frags


def _common_dtype(arrays) -> type:
    return np.float64 if any(a is not None and a.dtype == np.float64 for a in arrays) else np.float32


def _cast(arr: Optional[np.ndarray], dtype: type) -> Optional[np.ndarray]:
    return None if arr is None else np.ascontiguousarray(arr, dtype=dtype)


def rasterize_backward(
    frags: Fragments,
    pos: Any,
    tri: Any,
    grad_bary: Any = None,
    grad_depth: Any = None,
    grad_w: Any = None,
    grad_dbary_dx: Any = None,
    grad_dbary_dy: Any = None,
    *,
    threads: Optional[int] = None,
) -> np.ndarray:
    """The gradient of a loss with respect to the clip-space positions, through ``rasterize``.

    Each covered pixel's triangle is held fixed (coverage is piecewise constant); its
    barycentrics, ``depth`` (z/w) and ``w`` are differentiable functions of the triangle's three
    clip-space corners, including corners behind the camera (near- or far-clipped triangles pass
    their gradients to the original corners). Empty pixels contribute nothing. Buffers of
    segments or points (``rasterize_lines``, ``rasterize_points``) are refused.

    Args:
        frags: the result of ``rasterize(pos, tri, ...)``.
        pos, tri: the arrays ``frags`` was rasterized from (checked: same vertices, as float32,
            and same triangles).
        grad_bary: (H, W, 3) upstream gradient of ``frags.bary``; None is zero.
        grad_depth: (H, W) of ``frags.depth``; gives ``pos``'s z column its gradient.
        grad_w: (H, W) of ``frags.w``.
        grad_dbary_dx, grad_dbary_dy: (H, W, 3) of the barycentrics' screen derivatives per +1
            column and per +1 row (downward), the convention of
            ``interpolate(..., derivatives=True)``: what ``interpolate_backward`` returns.
        threads: as in ``rasterize``; the result is the same bits for every count.

    Returns:
        (N, 4) gradient of ``pos``: float64 if ``pos`` or an upstream gradient is float64, else
        float32.

    Raises:
        ValueError: an upstream gradient of the wrong shape, ``pos``/``tri`` that are not the ones
            ``frags`` was made from, a segment or point buffer.
    """
    if isinstance(frags, FragmentsBatch):
        tri = _convert.index_rows(tri, "tri", 3)
        upstream = [batch.per_image(g, frags, name) for g, name in (
            (grad_bary, "grad_bary"), (grad_depth, "grad_depth"), (grad_w, "grad_w"),
            (grad_dbary_dx, "grad_dbary_dx"), (grad_dbary_dy, "grad_dbary_dy"))]
        parts = [
            rasterize_backward(frags[b], batch.image_arg(pos, b, frags, "pos", 3), frags.triangles(tri, b),
                               *(g[b] for g in upstream), threads=threads)
            for b in range(len(frags))
        ]
        return batch.combine(parts, batch.is_shared(pos, 3))
    frags = _frags(frags)
    height, width = frags.resolution
    pos_in = _convert._asarray(pos, "pos")
    pos32 = _convert.float_rows(pos_in, "pos", 4)
    tri = _convert.index_rows(tri, "tri", 3)
    grads = [
        None if g is None else _float_array(g, name, shape)
        for g, name, shape in (
            (grad_bary, "grad_bary", (height, width, 3)),
            (grad_depth, "grad_depth", (height, width)),
            (grad_w, "grad_w", (height, width)),
            (grad_dbary_dx, "grad_dbary_dx", (height, width, 3)),
            (grad_dbary_dy, "grad_dbary_dy", (height, width, 3)),
        )
    ]
    dtype = _common_dtype(grads + [pos_in])
    grads = [_cast(g, dtype) for g in grads]
    out = _rasterize_backward(frags, pos32, tri, *grads, _convert.threads(threads))
    return out if dtype == np.float64 else out.astype(np.float32)


def interpolate_backward(
    grad_out: Any,
    frags: Fragments,
    attr: Any,
    tri: Any,
    mode: str = "perspective",
    grad_d_dx: Any = None,
    grad_d_dy: Any = None,
    *,
    threads: Optional[int] = None,
) -> InterpolateGrads:
    """The gradients of a loss through ``interpolate(attr, frags, tri, mode)``.

    Args:
        grad_out: (H, W, C) upstream gradient of the interpolated values ((H, W) for a 1-D
            ``attr``).
        frags, attr, tri, mode: the forward call's arguments.
        grad_d_dx, grad_d_dy: upstream gradients of ``interpolate(..., derivatives=True)``'s
            ``d_dx`` (per +1 column) and ``d_dy`` (per +1 row, downward), same shape as
            ``grad_out``: they reach the attributes, and the barycentrics' derivatives
            (``grad_dbary_dx/dy``, for ``rasterize_backward``), so that a loss on a texture's
            level of detail reaches the mesh.

    Modes: "perspective" and "flat" exact; "affine" exact on triangles the near and far planes do
    not clip. ``NotImplementedError`` for "affine" on a clipped triangle, and for derivative
    gradients in "affine" mode. "flat" has zero derivatives, so they add nothing there.

    Returns:
        InterpolateGrads(grad_attr, grad_bary, grad_dbary_dx, grad_dbary_dy): float64 if
        ``attr`` or an upstream gradient is float64, else float32.
    """
    if isinstance(frags, FragmentsBatch):
        tri = _convert.index_rows(tri, "tri", 3)
        upstream = [batch.per_image(g, frags, name) for g, name in (
            (grad_out, "grad_out"), (grad_d_dx, "grad_d_dx"), (grad_d_dy, "grad_d_dy"))]
        parts = [
            interpolate_backward(upstream[0][b], frags[b], batch.image_arg(attr, b, frags, "attr", 3), frags.triangles(tri, b),
                                 mode, upstream[1][b], upstream[2][b], threads=threads)
            for b in range(len(frags))
        ]
        g_attr, g_bary, g_dbdx, g_dbdy = zip(*parts)
        return InterpolateGrads(batch.combine(g_attr, batch.is_shared(attr, 3)), batch.stack(g_bary),
                                batch.stack(g_dbdx), batch.stack(g_dbdy))
    frags = _frags(frags)
    height, width = frags.resolution
    attr_in = _convert._asarray(attr, "attr")
    one_channel = attr_in.ndim == 1
    attr2 = attr_in[:, None] if one_channel else attr_in
    if attr2.ndim != 2:
        raise ValueError(f"attr: expected an (N, C) or (N,) array, got shape {attr_in.shape}")
    channels = attr2.shape[1]
    shape = (height, width) if one_channel else (height, width, channels)
    grads = [
        None if g is None else _float_array(g, name, shape)
        for g, name in ((grad_out, "grad_out"), (grad_d_dx, "grad_d_dx"), (grad_d_dy, "grad_d_dy"))
    ]
    if grads[0] is None:
        raise TypeError("grad_out: expected an array, got None")
    tri = _convert.index_rows(tri, "tri", 3)
    mode = _convert.choice(mode, "mode", _MODES)
    dtype = _common_dtype(grads + [attr2])
    g_out, g_dx, g_dy = [_cast(g, dtype) for g in grads]
    if one_channel:
        g_out, g_dx, g_dy = [None if g is None else g[..., None] for g in (g_out, g_dx, g_dy)]
    g_attr, g_bary, g_dbdx, g_dbdy = _interpolate_backward(
        g_out, frags, _cast(attr2, dtype), tri, mode, g_dx, g_dy, _convert.threads(threads)
    )
    if one_channel:
        g_attr = g_attr[:, 0]
    if dtype != np.float64:
        g_attr, g_bary = g_attr.astype(np.float32), g_bary.astype(np.float32)
        g_dbdx, g_dbdy = [None if g is None else g.astype(np.float32) for g in (g_dbdx, g_dbdy)]
    return InterpolateGrads(g_attr, g_bary, g_dbdx, g_dbdy)
