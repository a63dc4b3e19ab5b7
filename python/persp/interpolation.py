"""Per-vertex attributes over a G-buffer: ``interpolate``, with or without the analytic
screen-space derivatives (``Interpolated``)."""

from __future__ import annotations

from typing import Any, NamedTuple, Optional, Union

import numpy as np

from . import _convert, batch
from ._persp import Fragments
from .batch import FragmentsBatch
from ._persp import interpolate as _interpolate

__all__ = ["Interpolated", "interpolate"]

_MODES = ("perspective", "affine", "flat")


class Interpolated(NamedTuple):
    """What ``interpolate(..., derivatives=True)`` returns: the values and their derivatives per
    pixel, each of the values' shape. A tuple, so ``values, d_dx, d_dy = ...`` works."""

    values: np.ndarray
    """The interpolated attribute, as ``interpolate`` returns it without derivatives."""
    d_dx: np.ndarray
    """Its change per pixel to the right."""
    d_dy: np.ndarray
    """Its change per pixel *down* (one image row; GLSL's ``dFdy`` is ``-d_dy``)."""


def interpolate(
    attr: Any,
    frags: Fragments,
    tri: Any,
    mode: str = "perspective",
    *,
    threads: Optional[int] = None,
    simd: bool = True,
    out: Optional[np.ndarray] = None,
    derivatives: bool = False,
    rows: str = "top_down",
) -> Union[np.ndarray, Interpolated]:
    """Interpolate per-vertex attributes over a G-buffer.

    Args:
        attr: (N, C) per-vertex attributes (or (N,) for one channel).
        frags: the result of ``rasterize``: a ``Fragments``, or a ``FragmentsBatch`` (then
            ``attr`` is shared, or (B, N, C) per image, and every output has a leading B;
            ``persp.batch``).
        tri: the (M, 3) triangles given to ``rasterize``.
        mode: "perspective" (default, correct in 3D), "affine" (linear in screen space, OpenGL
            ``noperspective``; on near-clipped triangles linear over each clipped piece, as
            OpenGL does) or "flat" (the value at each triangle's first vertex).
        threads: as in ``rasterize``.
        simd: use the AVX2 build of the hot loops where the CPU has it (identical bytes).
        out: a float32 C-contiguous array of the result's shape to write into (every value is
            written), so that repeated frames reuse memory; it is returned (as ``values`` with
            ``derivatives``).
        rows: the row order of the result: "top_down" (persp's, as ``frags``) or "bottom_up"
            (OpenGL's framebuffer order, written in place: the same values as flipping the rows
            of a top-down result); derivatives only top-down.
        derivatives: also return the analytic screen-space derivatives: an :class:`Interpolated`
            ``(values, d_dx, d_dy)``, each of the same shape; ``d_dx`` per pixel to the right,
            ``d_dy`` per pixel *down* (one image row; GLSL's ``dFdy`` is ``-d_dy``). Zero for
            "flat" and empty pixels.

    Returns:
        (H, W, C) float32 (or (H, W) for a 1-D ``attr``); 0 where no triangle covers the pixel.

    >>> import numpy as np, persp
    >>> pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
    >>> tri = [[0, 1, 2]]
    >>> frags = persp.rasterize(pos, tri, (2, 4))  # one triangle over the whole image
    >>> x = persp.interpolate([-1.0, 3.0, -1.0], frags, tri)  # NDC x at each pixel center
    >>> x.tolist()
    [[-0.75, -0.25, 0.25, 0.75], [-0.75, -0.25, 0.25, 0.75]]
    >>> x, dx, dy = persp.interpolate([-1.0, 3.0, -1.0], frags, tri, derivatives=True)
    >>> float(dx[0, 0]), float(dy[0, 0])  # 2 / width per column, nothing per row
    (0.5, 0.0)
    """
    if isinstance(frags, FragmentsBatch):
        if out is not None:
            raise TypeError("out: a batch is interpolated into new arrays; out= takes one image's")
        tri = _convert.index_rows(tri, "tri", 3)
        parts = [
            interpolate(batch.image_arg(attr, b, frags, "attr", 3), frags[b], frags.triangles(tri, b), mode,
                        threads=threads, simd=simd, derivatives=derivatives, rows=rows)
            for b in range(len(frags))
        ]
        if derivatives:
            return Interpolated(*(batch.stack(field) for field in zip(*parts)))
        return batch.stack(parts)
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
    threads = _convert.threads(threads)
    if derivatives:
        values, d_dx, d_dy = _interpolate(attr, frags, tri, mode, threads, bool(simd), None, True, rows)
        if target is not None:
            if target.shape != values.shape:
                raise ValueError(f"out: expected a float32 array of shape {values.shape}, got {out.shape}")
            target[...] = values
        squeeze = (lambda v: v[..., 0]) if one_channel else (lambda v: v)
        return Interpolated(squeeze(values) if out is None else out, squeeze(d_dx), squeeze(d_dy))
    values = _interpolate(attr, frags, tri, mode, threads, bool(simd), target, False, rows)
    if out is not None:
        return out
    return values[..., 0] if one_channel else values
