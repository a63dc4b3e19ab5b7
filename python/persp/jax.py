"""persp's native ops for JAX, differentiable (``jax.custom_vjp``) and usable under ``jit`` and
``vmap`` (each op is a ``jax.pure_callback`` into persp's numpy functions; ``vmap`` runs the
callback once per batch element, in order).

Conventions are persp's (docs/conventions.md): rows top-down, ``tri_id`` -1 where empty, three
barycentrics, ``uv`` with v down. float32 and float64 (with ``jax_enable_x64``) inputs work; the
forward passes compute in float32, the gradients in float64, returned in the inputs' dtype.
A G-buffer cannot cross a callback, so :class:`Fragments` carries the positions it was made from
and the ops that read it rasterize again inside their callback (the same bytes: persp is
deterministic); their gradients with respect to ``pos`` are complete on their own.

>>> import jax, jax.numpy as jnp
>>> import persp.jax as pj
>>> pos = jnp.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1.0]])
>>> tri = jnp.array([[0, 1, 2]], dtype=jnp.int32)
>>> frags = pj.rasterize(pos, tri, (2, 2))
>>> frags.bary[1, 0].tolist()  # the bottom-left pixel, NDC (-0.5, -0.5)
[0.75, 0.125, 0.125]
>>> loss = lambda p: pj.interpolate(jnp.eye(3), pj.rasterize(p, tri, (4, 4)), tri).sum()
>>> float(jnp.abs(jax.jit(jax.grad(loss))(pos)).max()) < 1e-6  # the weights sum to 1 everywhere
True
"""

from __future__ import annotations

import inspect
from functools import partial
from typing import Any, NamedTuple, Optional, Tuple

import jax
import jax.numpy as jnp
import numpy as np

import persp

__all__ = ["Fragments", "rasterize", "interpolate", "texture", "antialias"]

_SEQUENTIAL = {"vmap_method": "sequential"} if "vmap_method" in inspect.signature(jax.pure_callback).parameters else {"vectorized": False}


def _callback(fn: Any, shapes: Any, *args: Any) -> Any:
    """``fn(*numpy args)`` from traced code; under ``vmap``, once per element in order."""
    return jax.pure_callback(lambda *a: fn(*(np.asarray(x) for x in a)), shapes, *args, **_SEQUENTIAL)


def _struct(shape: Tuple[int, ...], dtype: Any) -> jax.ShapeDtypeStruct:
    return jax.ShapeDtypeStruct(tuple(shape), dtype)


def _frags(pos: np.ndarray, tri: np.ndarray, resolution: Tuple[int, int]) -> persp.Fragments:
    return persp.rasterize(np.asarray(pos), np.asarray(tri), resolution)


class Fragments(NamedTuple):
    """``rasterize``'s G-buffer (a pytree of arrays) and the positions it was rasterized from."""

    tri_id: jax.Array
    """(H, W) int32, -1 where empty."""
    bary: jax.Array
    """(H, W, 3) perspective-correct weights of ``tri[tri_id]``'s corners."""
    depth: jax.Array
    """(H, W) NDC z/w."""
    w: jax.Array
    """(H, W) clip-space w (+inf where empty)."""
    pos: jax.Array
    """The (N, 4) positions given to ``rasterize`` (the other ops rasterize them again)."""


# --- rasterize ---


@partial(jax.custom_vjp, nondiff_argnums=(2,))
def _rasterize(pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> Tuple[jax.Array, ...]:
    h, w = resolution

    def run(p: np.ndarray, t: np.ndarray) -> tuple:
        f = _frags(p, t, resolution)
        return f.tri_id, f.bary.astype(p.dtype), f.depth.astype(p.dtype), f.w.astype(p.dtype)

    shapes = (_struct((h, w), jnp.int32), _struct((h, w, 3), pos.dtype), _struct((h, w), pos.dtype), _struct((h, w), pos.dtype))
    return _callback(run, shapes, pos, tri)


def _rasterize_fwd(pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> Any:
    return _rasterize(pos, tri, resolution), (pos, tri)


def _rasterize_bwd(resolution: Tuple[int, int], res: Any, g: Any) -> Any:
    pos, tri = res
    _, g_bary, g_depth, g_w = g

    def run(p: np.ndarray, t: np.ndarray, gb: np.ndarray, gd: np.ndarray, gw: np.ndarray) -> np.ndarray:
        f = _frags(p, t, resolution)
        covered = f.tri_id >= 0  # the +inf of empty pixels' w gives no gradient
        grads = [np.where(covered[..., None] if a.ndim == 3 else covered, a, 0).astype(np.float64) for a in (gb, gd, gw)]
        return persp.rasterize_backward(f, p.astype(np.float64), t, *grads).astype(p.dtype)

    g_pos = _callback(run, _struct(pos.shape, pos.dtype), pos, tri, g_bary, g_depth, g_w)
    return g_pos, np.zeros(tri.shape, jax.dtypes.float0)


_rasterize.defvjp(_rasterize_fwd, _rasterize_bwd)


def rasterize(pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> Fragments:
    """``persp.rasterize``: pos (N, 4), tri (M, 3) int32, resolution (H, W) (static).
    ``bary``, ``depth`` and ``w`` are differentiable in ``pos`` (coverage held fixed)."""
    resolution = (int(resolution[0]), int(resolution[1]))
    tri = jnp.asarray(tri, jnp.int32)
    return Fragments(*_rasterize(pos, tri, resolution), pos)


# --- interpolate ---


@partial(jax.custom_vjp, nondiff_argnums=(3,))
def _interpolate(attr: jax.Array, pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> jax.Array:
    dtype = jnp.result_type(attr.dtype, pos.dtype)

    def run(a: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        return persp.interpolate(a, _frags(p, t, resolution), t).astype(dtype)

    return _callback(run, _struct(resolution + attr.shape[1:], dtype), attr, pos, tri)


def _interpolate_fwd(attr: jax.Array, pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> Any:
    return _interpolate(attr, pos, tri, resolution), (attr, pos, tri)


def _interpolate_bwd(resolution: Tuple[int, int], res: Any, g: jax.Array) -> Any:
    attr, pos, tri = res

    def run(a: np.ndarray, p: np.ndarray, t: np.ndarray, go: np.ndarray) -> tuple:
        f = _frags(p, t, resolution)
        gi = persp.interpolate_backward(go.astype(np.float64), f, a, t)
        g_pos = persp.rasterize_backward(f, p.astype(np.float64), t, gi.grad_bary)
        return gi.grad_attr.astype(a.dtype), g_pos.astype(p.dtype)

    g_attr, g_pos = _callback(run, (_struct(attr.shape, attr.dtype), _struct(pos.shape, pos.dtype)), attr, pos, tri, g)
    return g_attr, g_pos, np.zeros(tri.shape, jax.dtypes.float0)


_interpolate.defvjp(_interpolate_fwd, _interpolate_bwd)


def interpolate(attr: jax.Array, frags: Fragments, tri: jax.Array) -> jax.Array:
    """``persp.interpolate`` (perspective-correct): (H, W, C) from attr (N, C), differentiable in
    ``attr`` and in the rasterized positions ``frags.pos``."""
    return _interpolate(attr, frags.pos, jnp.asarray(tri, jnp.int32), tuple(frags.tri_id.shape))


# --- texture ---


@partial(jax.custom_vjp, nondiff_argnums=(4, 5))
def _texture(tex: jax.Array, uv: jax.Array, uv_dx: jax.Array, uv_dy: jax.Array, filter: str, wrap: str) -> jax.Array:
    dtype = jnp.result_type(tex.dtype, uv.dtype)

    def run(t: np.ndarray, u: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        return persp.texture(persp.Texture(t.astype(np.float32), color_space="linear"), u, dx, dy, filter, wrap).astype(dtype)

    return _callback(run, _struct(uv.shape[:-1] + tex.shape[-1:], dtype), tex, uv, uv_dx, uv_dy)


def _texture_fwd(tex: jax.Array, uv: jax.Array, uv_dx: jax.Array, uv_dy: jax.Array, filter: str, wrap: str) -> Any:
    return _texture(tex, uv, uv_dx, uv_dy, filter, wrap), (tex, uv, uv_dx, uv_dy)


def _texture_bwd(filter: str, wrap: str, res: Any, g: jax.Array) -> Any:
    tex, uv, uv_dx, uv_dy = res

    def run(t: np.ndarray, u: np.ndarray, dx: np.ndarray, dy: np.ndarray, go: np.ndarray) -> tuple:
        texture_ = persp.Texture(t.astype(np.float32), color_space="linear")
        gt = persp.texture_backward(go.astype(np.float64), texture_, u.astype(np.float64), dx, dy, filter, wrap)
        return gt.grad_tex.astype(t.dtype), gt.grad_uv.astype(u.dtype), gt.grad_d_dx.astype(dx.dtype), gt.grad_d_dy.astype(dy.dtype)

    shapes = tuple(_struct(a.shape, a.dtype) for a in (tex, uv, uv_dx, uv_dy))
    return _callback(run, shapes, tex, uv, uv_dx, uv_dy, g)


_texture.defvjp(_texture_fwd, _texture_bwd)


def texture(
    tex: jax.Array, uv: jax.Array, uv_dx: Optional[jax.Array] = None, uv_dy: Optional[jax.Array] = None, filter: str = "trilinear", wrap: str = "repeat"
) -> jax.Array:
    """``persp.texture``: tex (Ht, Wt, C) linear float texels (the mip chain is built per call),
    uv (..., 2), derivatives per pixel right and down (zero if not given: the full-size level);
    differentiable in ``tex``, ``uv`` and (trilinear) the derivatives."""
    zero = jnp.zeros_like(uv)
    return _texture(tex, uv, zero if uv_dx is None else uv_dx, zero if uv_dy is None else uv_dy, filter, wrap)


# --- antialias ---


@partial(jax.custom_vjp, nondiff_argnums=(3,))
def _antialias(color: jax.Array, pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> jax.Array:
    def run(c: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
        return persp.antialias(c, _frags(p, t, resolution), p, t)

    return _callback(run, _struct(color.shape, color.dtype), color, pos, tri)


def _antialias_fwd(color: jax.Array, pos: jax.Array, tri: jax.Array, resolution: Tuple[int, int]) -> Any:
    return _antialias(color, pos, tri, resolution), (color, pos, tri)


def _antialias_bwd(resolution: Tuple[int, int], res: Any, g: jax.Array) -> Any:
    color, pos, tri = res

    def run(c: np.ndarray, p: np.ndarray, t: np.ndarray, go: np.ndarray) -> tuple:
        g_color, g_pos = persp.antialias_backward(go.astype(np.float64), c, _frags(p, t, resolution), p, t)
        return g_color.astype(c.dtype), g_pos.astype(p.dtype)

    g_color, g_pos = _callback(run, (_struct(color.shape, color.dtype), _struct(pos.shape, pos.dtype)), color, pos, tri, g)
    return g_color, g_pos, np.zeros(tri.shape, jax.dtypes.float0)


_antialias.defvjp(_antialias_fwd, _antialias_bwd)


def antialias(color: jax.Array, frags: Fragments, tri: jax.Array) -> jax.Array:
    """``persp.antialias``: color (H, W, C) shaded from ``frags``; differentiable in ``color`` and
    (the visibility gradient) in ``frags.pos``."""
    return _antialias(color, frags.pos, jnp.asarray(tri, jnp.int32), tuple(frags.tri_id.shape))
