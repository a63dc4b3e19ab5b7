"""The backward pass of :func:`persp.texture`: gradients to the texels, the texture coordinates and
their derivatives (``docs/gradients.md``, "Texture", derives every rule).

Learnable textures are float textures with no colour-space decode, ``persp.Texture(float_array,
color_space="linear")``: their mip chain is a function of the base level, and the texel gradient
is for that base (the levels' gradients pulled down through the transpose of the mip filter).

A gradient step on a texture: ``texels -= step * g.grad_tex`` with
``g = persp.texture_backward(2 * (persp.texture(tex, uv, d_dx, d_dy) - target), tex, uv, d_dx, d_dy)``.
The smallest case, a 1 x 2 texture read halfway between its texel centers:

>>> import numpy as np, persp
>>> tex = persp.Texture(np.array([[1.0, 3.0]], np.float32), color_space="linear")
>>> g = persp.texture_backward(np.ones((1, 1)), tex, np.array([[0.5, 0.5]]), filter="bilinear", wrap="clamp")
>>> g.grad_tex[..., 0]  # half the gradient to each texel
array([[0.5, 0.5]])
>>> g.grad_uv  # d/du = W (T1 - T0) = 2 * (3 - 1)
array([[4., 0.]])
"""

from __future__ import annotations

from typing import Any, NamedTuple, Optional, Tuple, Union

import numpy as np

from . import _convert
from ._persp import texture_backward as _texture_backward
from .texture import Texture, _coords, _sampler

__all__ = ["TextureGradients", "texture_backward"]


class TextureGradients(NamedTuple):
    """What :func:`texture_backward` returns."""

    grad_tex: np.ndarray
    """(H, W, C): the gradient with respect to the base level's texels."""
    grad_uv: np.ndarray
    """The shape of ``uv``: with respect to the texture coordinates (0 for "nearest")."""
    grad_d_dx: Optional[np.ndarray]
    """The shape of ``d_dx`` (None without derivatives): non-zero only for "trilinear"."""
    grad_d_dy: Optional[np.ndarray]
    """As ``grad_d_dx``, for ``d_dy``."""


def texture_backward(
    grad_out: Any,
    tex: Texture,
    uv: Any,
    d_dx: Any = None,
    d_dy: Any = None,
    filter: str = "trilinear",
    wrap: Union[str, Tuple[str, str]] = "repeat",
    *,
    border: Any = 0.0,
    max_anisotropy: int = 16,
    threads: Optional[int] = None,
) -> TextureGradients:
    """Gradients of ``persp.texture(tex, uv, d_dx, d_dy, filter, wrap, ...)``.

    Args:
        grad_out: the gradient of the loss with respect to the sampled values, of shape
            ``uv.shape[:-1] + (C,)``.
        tex: a :class:`persp.Texture` built from a float image with ``color_space="linear"``.
        uv, d_dx, d_dy, filter, wrap, border, max_anisotropy: as given to ``persp.texture``
            (``d_dx``/``d_dy`` are its ``uv_dx``/``uv_dy``).
        threads: worker threads (default: PERSP_NUM_THREADS, else all cores). The result is the
            same bytes for every count.

    Returns:
        :class:`TextureGradients` ``(grad_tex, grad_uv, grad_d_dx, grad_d_dy)``, float64 if any
        of ``grad_out``, ``uv``, ``d_dx``, ``d_dy`` is float64, else float32 (computed in float64
        either way). Nearest gives no ``uv`` gradient; trilinear sends the level-of-detail
        gradient to the longer derivative (``d_dx`` on ties) while ``0 <= lambda <`` the last
        level; anisotropic gives exact texel and ``uv`` gradients with its footprint (probe count,
        offsets, level of detail) held constant, so its ``grad_d_dx``/``grad_d_dy`` are 0. The
        border color gets no gradient.

    Raises:
        ValueError: a texture that is not linear float (an sRGB or linear uint8 one, or one made
            by ``Texture.from_levels``), shapes that do not match, a non-finite value in any
            array (NaN or Inf are refused, not propagated), unknown filter or wrap names.
        TypeError: a ``tex`` that is not a ``persp.Texture``, non-numeric arrays.
    """
    if not isinstance(tex, Texture):
        raise TypeError(f"tex: expected a persp.Texture, got {type(tex).__name__}")
    uv = _coords(uv, "uv")
    shape = uv.shape[:-1]
    grad_out = _convert._asarray(grad_out, "grad_out")
    if grad_out.shape != shape + (tex.channels,):
        raise ValueError(f"grad_out: expected shape {shape + (tex.channels,)} (uv's leading shape and the texture's channels), got {grad_out.shape}")
    if (d_dx is None) != (d_dy is None):
        raise ValueError("d_dx, d_dy: give both derivatives or neither")
    derivatives = []
    for name, d in (("d_dx", d_dx), ("d_dy", d_dy)):
        if d is not None:
            d = _coords(d, name)
            if d.shape != uv.shape:
                raise ValueError(f"{name}: expected the shape of uv {uv.shape}, got {d.shape}")
            derivatives.append(d)
    wide = any(a.dtype == np.float64 for a in [grad_out, uv, *derivatives])
    flat = [_convert.native(a.reshape(-1, a.shape[-1]), np.float64) for a in [grad_out, uv, *derivatives]]
    grad_tex, grad_uv, grad_dx, grad_dy = _texture_backward(
        flat[0],
        tex._native,
        flat[1],
        flat[2] if derivatives else None,
        flat[3] if derivatives else None,
        *_sampler(filter, wrap, border, max_anisotropy),
        _convert.threads(threads),
    )
    dtype = np.float64 if wide else np.float32

    def out(a: Optional[np.ndarray]) -> Optional[np.ndarray]:
        return None if a is None else a.reshape(shape + (2,)).astype(dtype, copy=False)

    return TextureGradients(grad_tex.astype(dtype, copy=False), out(grad_uv), out(grad_dx), out(grad_dy))
