"""persp's ops on torch tensors in persp's own conventions, with autograd (for code that is not
porting from nvdiffrast): rows top-down, ``tri_id`` -1 where empty, three barycentrics,
persp's texture and antialias arguments (docs/conventions.md).

>>> import torch
>>> from persp.torch import native
>>> pos = torch.tensor([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1.0]], requires_grad=True)
>>> tri = torch.tensor([[0, 1, 2]], dtype=torch.int32)
>>> frags = native.rasterize(pos, tri, (2, 2))
>>> frags.tri_id.tolist()
[[0, 0], [0, 0]]
>>> frags.bary[1, 0].tolist()  # bottom-left pixel (row 1 of 2), NDC (-0.5, -0.5)
[0.75, 0.125, 0.125]
>>> xy = native.interpolate(pos[:, :2], frags, tri)  # NDC (x, y) interpolated: the pixel centres
>>> xy[1, 0].tolist()
[-0.5, -0.5]
>>> xy.sum().backward()  # moving corners in x, y: the paths through attr and bary cancel
>>> float(pos.grad[:, :2].abs().max()) < 1e-6
True
"""

from __future__ import annotations

from typing import Any, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import torch

import persp

from . import _ops
from ._tensors import array, find, float_dtype, keep, on_cpu, tensor, threads
from .nvdiffrast import _handle, _indices, _resolve

__all__ = ["Fragments", "rasterize", "interpolate", "texture", "antialias"]

Tensor = torch.Tensor


class Fragments(NamedTuple):
    """``rasterize``'s G-buffer as tensors (persp's ``Fragments``): pass it whole to the other ops."""

    tri_id: Tensor
    """(H, W) int32, -1 where empty."""
    bary: Tensor
    """(H, W, 3) perspective-correct weights of ``tri[tri_id]``'s corners (0 where empty)."""
    depth: Tensor
    """(H, W) NDC z/w."""
    w: Tensor
    """(H, W) clip-space w (+inf where empty)."""


class _GBuffer(NamedTuple):
    frags: persp.Fragments
    pos: np.ndarray
    tri: np.ndarray


def _rast_impl(pos: Tensor, tri: Tensor, resolution: Sequence[int]) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    """(bary, depth, w, tri_id)."""
    pos_np, tri_np = array(pos, "pos"), _indices(tri)
    frags = persp.rasterize(pos_np, tri_np, tuple(resolution), threads=threads())
    gbuf = _GBuffer(frags, pos_np, tri_np)
    wide = pos.dtype == torch.float64
    bary = frags.bary.astype(np.float64) if wide else frags.bary
    planes = [tensor(p, pos.dtype) for p in (frags.depth, frags.w)]
    return (keep(bary, gbuf), *planes, torch.from_numpy(frags.tri_id))


def _rast_fake(pos: Tensor, tri: Tensor, resolution: Sequence[int]) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    h, w = resolution
    return pos.new_empty((h, w, 3)), pos.new_empty((h, w)), pos.new_empty((h, w)), pos.new_empty((h, w), dtype=torch.int32)


def _rast_bwd_impl(g_bary: Optional[Tensor], g_depth: Optional[Tensor], g_w: Optional[Tensor], pos: Tensor, bary: Tensor) -> Tensor:
    gbuf = find(bary, "bary", "rasterize")
    grads = [array(g, name) for g, name in ((g_bary, "grad_bary"), (g_depth, "grad_depth"), (g_w, "grad_w"))]
    g_pos = persp.rasterize_backward(gbuf.frags, gbuf.pos, gbuf.tri, *grads, threads=threads())
    return tensor(g_pos, pos.dtype)


def _rast_bwd_fake(g_bary: Optional[Tensor], g_depth: Optional[Tensor], g_w: Optional[Tensor], pos: Tensor, bary: Tensor) -> Tensor:
    return torch.empty_like(pos)


_rast_bwd = _ops.kernel("rasterize_backward", _rast_bwd_impl, _rast_bwd_fake)


def _rast_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    ctx.save_for_backward(inputs[0], output[0])
    ctx.mark_non_differentiable(output[3])


def _rast_backward(ctx: Any, g_bary: Optional[Tensor], g_depth: Optional[Tensor], g_w: Optional[Tensor], _tri_id: Any) -> tuple:
    pos, bary = ctx.saved_tensors
    return _rast_bwd(g_bary, g_depth, g_w, pos, bary), None, None


_rast_op = _ops.define("rasterize", _rast_impl, _rast_fake, _rast_setup, _rast_backward)


def rasterize(pos: Tensor, tri: Tensor, resolution: Sequence[int]) -> Fragments:
    """``persp.rasterize`` on tensors: pos (N, 4) float32 (float64 accepted: rasterized as
    float32, outputs and gradients float64), tri (M, 3) int32, resolution (H, W). ``bary``,
    ``depth`` and ``w`` are differentiable in ``pos`` (coverage is held fixed)."""
    on_cpu(pos=pos, tri=tri)
    bary, depth, w, tri_id = _rast_op(pos, tri, [int(r) for r in resolution])  # int output last: opcheck sums outputs in order
    return Fragments(tri_id, bary, depth, w)


def _interp_impl(attr: Tensor, bary: Tensor, tri: Tensor, mode: str) -> Tensor:
    gbuf = find(bary, "frags", "rasterize")
    values = persp.interpolate(array(attr, "attr"), gbuf.frags, gbuf.tri, mode, threads=threads())
    return tensor(values, float_dtype(attr, bary))


def _interp_fake(attr: Tensor, bary: Tensor, tri: Tensor, mode: str) -> Tensor:
    shape = tuple(bary.shape[:2]) + tuple(attr.shape[1:])
    return attr.new_empty(shape, dtype=float_dtype(attr, bary))


def _interp_bwd_impl(grad: Tensor, attr: Tensor, bary: Tensor, mode: str) -> Tuple[Tensor, Tensor]:
    gbuf = find(bary, "frags", "rasterize")
    g = persp.interpolate_backward(array(grad, "grad"), gbuf.frags, array(attr, "attr"), gbuf.tri, mode, threads=threads())
    return tensor(g.grad_attr, attr.dtype), tensor(g.grad_bary, bary.dtype)


def _interp_bwd_fake(grad: Tensor, attr: Tensor, bary: Tensor, mode: str) -> Tuple[Tensor, Tensor]:
    return torch.empty_like(attr), torch.empty_like(bary)


_interp_bwd = _ops.kernel("interpolate_backward", _interp_bwd_impl, _interp_bwd_fake)


def _interp_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    attr, bary, _, ctx.mode = inputs
    ctx.save_for_backward(attr, bary)


def _interp_backward(ctx: Any, grad: Tensor) -> tuple:
    attr, bary = ctx.saved_tensors
    return (*_interp_bwd(grad, attr, bary, ctx.mode), None, None)


_interp_op = _ops.define("interpolate", _interp_impl, _interp_fake, _interp_setup, _interp_backward)


def interpolate(attr: Tensor, frags: Fragments, tri: Tensor, mode: str = "perspective") -> Tensor:
    """``persp.interpolate`` on tensors: (H, W, C) from attr (N, C) ((H, W) from (N,)),
    differentiable in ``attr`` and, through ``frags.bary``, in the rasterized positions."""
    if not isinstance(frags, Fragments):
        raise TypeError(f"frags: expected a persp.torch.native.Fragments, got {type(frags).__name__}")
    on_cpu(attr=attr, tri=tri)
    return _interp_op(attr, frags.bary, tri, mode)


def _tex_impl(tex: Tensor, uv: Tensor, uv_dx: Optional[Tensor], uv_dy: Optional[Tensor], filter: str, wrap: str) -> Tensor:
    texture_ = persp.Texture(array(tex, "tex", torch.float32), color_space="linear")
    out = persp.texture(texture_, array(uv, "uv"), array(uv_dx, "uv_dx"), array(uv_dy, "uv_dy"), filter, wrap, threads=threads())
    if float_dtype(tex, uv, uv_dx, uv_dy) == torch.float64:
        out = out.astype(np.float64)
    return keep(np.ascontiguousarray(out), texture_)


def _tex_fake(tex: Tensor, uv: Tensor, uv_dx: Optional[Tensor], uv_dy: Optional[Tensor], filter: str, wrap: str) -> Tensor:
    channels = tex.shape[-1] if tex.ndim == 3 else 1
    return uv.new_empty(tuple(uv.shape[:-1]) + (channels,), dtype=float_dtype(tex, uv, uv_dx, uv_dy))


def _tex_bwd_impl(
    grad: Tensor, tex: Tensor, uv: Tensor, uv_dx: Optional[Tensor], uv_dy: Optional[Tensor], out: Tensor, filter: str, wrap: str
) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    texture_ = find(out, "out", "texture")
    d = [array(t, name) for t, name in ((uv_dx, "uv_dx"), (uv_dy, "uv_dy"))]
    g = persp.texture_backward(array(grad, "grad"), texture_, array(uv, "uv"), *d, filter, wrap, threads=threads())
    zero = np.zeros(tuple(uv.shape))
    grad_d = [tensor(zero if gd is None else gd, uv.dtype if t is None else t.dtype) for t, gd in ((uv_dx, g.grad_d_dx), (uv_dy, g.grad_d_dy))]
    return tensor(g.grad_tex.reshape(tuple(tex.shape)), tex.dtype), tensor(g.grad_uv, uv.dtype), *grad_d


def _tex_bwd_fake(
    grad: Tensor, tex: Tensor, uv: Tensor, uv_dx: Optional[Tensor], uv_dy: Optional[Tensor], out: Tensor, filter: str, wrap: str
) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    d = [torch.empty_like(uv) if t is None else torch.empty_like(t) for t in (uv_dx, uv_dy)]
    return torch.empty_like(tex), torch.empty_like(uv), *d


_tex_bwd = _ops.kernel("texture_backward", _tex_bwd_impl, _tex_bwd_fake)


def _tex_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    tex, uv, uv_dx, uv_dy, ctx.filter, ctx.wrap = inputs
    ctx.with_d = uv_dx is not None
    ctx.save_for_backward(tex, uv, uv_dx, uv_dy, output)


def _tex_backward(ctx: Any, grad: Tensor) -> tuple:
    g_tex, g_uv, g_dx, g_dy = _tex_bwd(grad, *ctx.saved_tensors, ctx.filter, ctx.wrap)
    return g_tex, g_uv, (g_dx if ctx.with_d else None), (g_dy if ctx.with_d else None), None, None


_tex_op = _ops.define("texture", _tex_impl, _tex_fake, _tex_setup, _tex_backward)


def texture(
    tex: Tensor, uv: Tensor, uv_dx: Optional[Tensor] = None, uv_dy: Optional[Tensor] = None, filter: str = "trilinear", wrap: str = "repeat"
) -> Tensor:
    """``persp.texture`` on tensors: tex (Ht, Wt, C) linear float texels (its mip chain is built
    per call), uv (..., 2) with v down from the top row, ``uv_dx``/``uv_dy`` per pixel right and
    down (``persp.interpolate``'s convention). Differentiable in ``tex``, ``uv`` and (trilinear)
    the derivatives; see ``persp.texture_backward``."""
    on_cpu(tex=tex, uv=uv, uv_dx=uv_dx, uv_dy=uv_dy)
    return _tex_op(tex, uv, uv_dx, uv_dy, filter, wrap)


def _aa_impl(color: Tensor, bary: Tensor, pos: Tensor, tri: Tensor, topology: int) -> Tensor:
    gbuf = find(bary, "frags", "rasterize")
    out = persp.antialias(array(color, "color"), gbuf.frags, array(pos, "pos"), gbuf.tri, _resolve(topology), threads=threads())
    return torch.from_numpy(np.ascontiguousarray(out))


def _aa_fake(color: Tensor, bary: Tensor, pos: Tensor, tri: Tensor, topology: int) -> Tensor:
    return torch.empty_like(color)


def _aa_bwd_impl(grad: Tensor, color: Tensor, bary: Tensor, pos: Tensor, topology: int) -> Tuple[Tensor, Tensor]:
    gbuf = find(bary, "frags", "rasterize")
    g_color, g_pos = persp.antialias_backward(
        array(grad, "grad"), array(color, "color"), gbuf.frags, array(pos, "pos"), gbuf.tri, _resolve(topology), threads=threads()
    )
    return tensor(g_color, color.dtype), tensor(g_pos, pos.dtype)


def _aa_bwd_fake(grad: Tensor, color: Tensor, bary: Tensor, pos: Tensor, topology: int) -> Tuple[Tensor, Tensor]:
    return torch.empty_like(color), torch.empty_like(pos)


_aa_bwd = _ops.kernel("antialias_backward", _aa_bwd_impl, _aa_bwd_fake)


def _aa_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    color, bary, pos, _, ctx.topology = inputs
    ctx.save_for_backward(color, bary, pos)


def _aa_backward(ctx: Any, grad: Tensor) -> tuple:
    g_color, g_pos = _aa_bwd(grad, *ctx.saved_tensors, ctx.topology)
    return g_color, None, g_pos, None, None


_aa_op = _ops.define("antialias", _aa_impl, _aa_fake, _aa_setup, _aa_backward)


def antialias(color: Tensor, frags: Fragments, pos: Tensor, tri: Tensor, topology: Optional[persp.Topology] = None) -> Tensor:
    """``persp.antialias`` on tensors: color (H, W, C) shaded from ``frags``; differentiable in
    ``color`` and (the visibility gradient) in ``pos``. ``topology``: ``persp.Topology(tri)``
    to reuse."""
    if not isinstance(frags, Fragments):
        raise TypeError(f"frags: expected a persp.torch.native.Fragments, got {type(frags).__name__}")
    if topology is not None and not isinstance(topology, persp.Topology):
        raise TypeError(f"topology: expected a persp.Topology, got {type(topology).__name__}")
    on_cpu(color=color, pos=pos, tri=tri)
    return _aa_op(color, frags.bary, pos, tri, _handle(topology))
