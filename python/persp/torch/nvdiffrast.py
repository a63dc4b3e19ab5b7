"""nvdiffrast's torch API (``import nvdiffrast.torch as dr``) on persp, on any CPU.

Same names, arguments, shapes, defaults and conventions as nvdiffrast's documentation states
them, so that a script runs after changing its import and dropping ``.cuda()``:

- ``rast`` (B, H, W, 4) = (u, v, z/w, triangle_id + 1), u and v the weights of the triangle's
  first two vertices, all 0 where empty; rows bottom-up (row 0 is the bottom of the image,
  OpenGL's framebuffer order); ``rast_db`` (B, H, W, 4) = (du/dX, du/dY, dv/dX, dv/dY) per pixel,
  Y up. persp's native layout is converted by flipping the rows and negating the row derivatives.
- Batches: instanced (``pos`` (B, N, 4)) and range mode (``pos`` (N, 4), ``ranges`` (B, 2)),
  rasterized by ``persp.rasterize`` as a :class:`persp.FragmentsBatch` (persp.batch's rules:
  images in order, each the same bytes as a separate call); attributes and textures of batch 1
  (or without the batch dimension) are shared by every image, as in nvdiffrast, and their
  gradients summed in image order in float64.
- Values follow persp's exact rules (coverage on persp's 1/256-pixel snap, float64 weights,
  OpenGL's level of detail), so they can differ from nvdiffrast's in the last bits or at the
  pixels nvdiffrast's own float32 rasterizer rounds differently.
- Gradients: the z/w channel of ``rast`` also carries its gradient to the positions (nvdiffrast
  drops it); everything is the same bytes every run and for any thread count.

Where persp differs (a filter or boundary mode it lacks), the function's docstring says so and
the call raises ``NotImplementedError`` naming the argument.
"""

from __future__ import annotations

import weakref
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import torch

import persp

from .. import _convert
from .._persp import gl_interpolate_backward, gl_rast, gl_rasterize_backward
from .. import batch as _batch_rules
from ..gradients import _cast, _common_dtype
from . import _ops
from ._tensors import array, find, float_dtype, keep, np_dtype, on_cpu, tensor, threads

__all__ = [
    "RasterizeCPUContext", "RasterizeCudaContext", "RasterizeGLContext",
    "rasterize", "interpolate", "texture", "texture_construct_mip", "TextureMipWrapper",
    "antialias", "antialias_construct_topology_hash", "TopologyHashWrapper",
    "get_log_level", "set_log_level",
]

Tensor = torch.Tensor
_MAX_ID = 1 << 24  # triangle_id + 1 is exact in float32 up to here


class RasterizeCPUContext:
    """The rasterizer context ``rasterize`` takes first. persp keeps no state in it: it exists
    so that nvdiffrast code runs unchanged. ``device`` and ``mode`` are accepted and ignored;
    ``output_db=False`` makes ``rasterize`` skip ``rast_db`` and return it empty, (B, H, W, 0),
    as nvdiffrast's OpenGL context does (then ``interpolate`` and ``texture`` get no
    derivatives from it).

    >>> import persp.torch as dr
    >>> isinstance(dr.RasterizeCudaContext(), dr.RasterizeCPUContext)
    True
    """

    def __init__(self, device: Any = None, output_db: bool = True, mode: str = "automatic") -> None:
        self.output_db = output_db


#: nvdiffrast's CUDA context name: the same CPU context, so that unchanged scripts run.
RasterizeCudaContext = RasterizeCPUContext
#: nvdiffrast's OpenGL context name: the same CPU context, so that unchanged scripts run.
RasterizeGLContext = RasterizeCPUContext

_LOG_LEVEL = [1]


def get_log_level() -> int:
    """nvdiffrast's log level (persp logs nothing: kept only for scripts that set it)."""
    return _LOG_LEVEL[0]


def set_log_level(level: int) -> None:
    """Set the log level :func:`get_log_level` returns (no effect on persp)."""
    _LOG_LEVEL[0] = int(level)


class _GBuffer:
    """One image of a batch: its persp G-buffer and what it was rasterized from."""

    __slots__ = ("frags", "index", "tri", "first", "topology")

    def __init__(self, frags: persp.Fragments, index: int, tri: np.ndarray, first: int) -> None:
        self.frags, self.index, self.tri, self.first = frags, index, tri, first
        self.topology: Optional[persp.Topology] = None  # built by antialias when it is not given


class _Rasterized:
    """What a ``rast`` tensor stands for: the batch persp rasterized, its images, and ``tri``."""

    __slots__ = ("batch", "images", "tri")

    def __init__(self, batch: persp.FragmentsBatch, images: List[_GBuffer], tri: np.ndarray) -> None:
        self.batch, self.images, self.tri = batch, images, tri


def _shared_or_per_image(value: np.ndarray, count: int, name: str) -> List[Any]:
    """``value`` (B, ...) split into its ``count`` images, or (1, ...) shared by all of them
    (nvdiffrast's broadcast of attributes and textures)."""
    if value.shape[0] == count:
        return list(value)
    if value.shape[0] == 1:
        return [value[0]] * count
    raise ValueError(f"{name}: expected a batch of {count} or 1, got {value.shape[0]}")


def _gradient_of(parts: List[np.ndarray], shape: tuple) -> np.ndarray:
    """The gradient of a value of ``shape`` split by :func:`_shared_or_per_image`."""
    return _batch_rules.combine(parts, shape[0] != len(parts)).reshape(shape)


def _indices(tri: Tensor, name: str = "tri") -> np.ndarray:
    if not isinstance(tri, torch.Tensor) or tri.dtype.is_floating_point or tri.dtype.is_complex:
        raise TypeError(f"{name}: expected an integer tensor (int32), got {getattr(tri, 'dtype', type(tri).__name__)}")
    return array(tri, name, torch.int32)


# --- rasterize ---


def _rasterize_impl(
    pos: Tensor, tri: Tensor, resolution: Sequence[int], ranges: Optional[Tensor], with_db: bool = True
) -> Tuple[Tensor, Tensor]:
    height, width = _convert.resolution(tuple(resolution))
    pos_np, tri_np = array(pos, "pos"), _indices(tri)
    ranges_np = None if ranges is None else _indices(ranges, "ranges")
    if len(tri_np) >= _MAX_ID:
        raise ValueError(f"tri: {len(tri_np)} triangles; nvdiffrast's layout stores triangle_id + 1 as a float32, exact below {_MAX_ID}")
    if ranges_np is None and pos_np.ndim != 3:
        raise ValueError(f"pos: expected a (B, N, 4) tensor in instanced mode (or (N, 4) with ranges), got shape {tuple(pos.shape)}")
    batch = persp.rasterize(pos_np, tri_np, (height, width), ranges=ranges_np, threads=threads())
    images = [batch[b] for b in range(len(batch))]
    firsts = [0] * len(images) if ranges_np is None else [int(first) for first in ranges_np[:, 0]]
    rast, rast_db = gl_rast(images, firsts, with_db, threads())
    if pos.dtype == torch.float64:
        rast, rast_db = rast.astype(np.float64), rast_db.astype(np.float64)
    gbufs = [_GBuffer(frags, b, batch.triangles(tri_np, b), first) for b, (frags, first) in enumerate(zip(images, firsts))]
    return keep(rast, _Rasterized(batch, gbufs, tri_np)), torch.from_numpy(rast_db)


def _rasterize_fake(
    pos: Tensor, tri: Tensor, resolution: Sequence[int], ranges: Optional[Tensor], with_db: bool = True
) -> Tuple[Tensor, Tensor]:
    batch = pos.shape[0] if ranges is None else ranges.shape[0]
    shape = (batch, resolution[0], resolution[1])
    return pos.new_empty(shape + (4,)), pos.new_empty(shape + (4 if with_db else 0,))


def _same_dtype(*arrays: Optional[np.ndarray]) -> List[Optional[np.ndarray]]:
    """``arrays`` as one dtype, float64 if any is (persp's rule), each contiguous; None stays None."""
    dtype = _common_dtype(arrays)
    return [_cast(a, dtype) for a in arrays]


def _rasterize_bwd_impl(grad_rast: Optional[Tensor], grad_db: Optional[Tensor], pos: Tensor, rast: Tensor) -> Tensor:
    r = find(rast, "rast", "rasterize")
    if grad_db is not None and grad_db.shape[-1] == 0:
        grad_db = None  # the context computes no rast_db
    if grad_rast is None and grad_db is None:
        return torch.zeros_like(pos)
    pos_np = array(pos, "pos")
    g_rast, g_db, pos_cast = _same_dtype(array(grad_rast, "grad_rast"), array(grad_db, "grad_db"), pos_np)
    pos32 = np.ascontiguousarray(pos_np, np.float32)
    parts = []
    for gb in r.images:
        b = gb.index
        p = pos32[b] if pos32.ndim == 3 else pos32
        g = gl_rasterize_backward(gb.frags, p, gb.tri, None if g_rast is None else g_rast[b], None if g_db is None else g_db[b], threads())
        parts.append(g if pos_cast.dtype == np.float64 else g.astype(np.float32))
    return tensor(_batch_rules.combine(parts, pos_np.ndim != 3), pos.dtype)


def _rasterize_bwd_fake(grad_rast: Optional[Tensor], grad_db: Optional[Tensor], pos: Tensor, rast: Tensor) -> Tensor:
    return torch.empty_like(pos)


_rasterize_bwd = _ops.kernel("nv_rasterize_backward", _rasterize_bwd_impl, _rasterize_bwd_fake)


def _rasterize_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    ctx.set_materialize_grads(False)  # an unused rast_db's gradient stays None, not a zero image to read
    ctx.save_for_backward(inputs[0], output[0])


def _rasterize_backward(ctx: Any, grad_rast: Optional[Tensor], grad_db: Optional[Tensor]) -> tuple:
    pos, rast = ctx.saved_tensors
    return _rasterize_bwd(grad_rast, grad_db, pos, rast), None, None, None, None


_rasterize_op = _ops.define("nv_rasterize", _rasterize_impl, _rasterize_fake, _rasterize_setup, _rasterize_backward)


def rasterize(
    glctx: Any, pos: Tensor, tri: Tensor, resolution: Sequence[int], ranges: Optional[Tensor] = None, grad_db: bool = True
) -> Tuple[Tensor, Tensor]:
    """Rasterize triangles (nvdiffrast's ``rasterize``): ``(rast, rast_db)``.

    Args:
        glctx: a :class:`RasterizeCPUContext` (or its aliases).
        pos: clip-space positions, (B, N, 4) in instanced mode or (N, 4) with ``ranges``;
            float32 (float64 is accepted: rasterized as float32, outputs and gradients float64).
        tri: (M, 3) int32 vertex indices, shared by the batch.
        resolution: (height, width).
        ranges: (B, 2) int32 (first, count) rows of ``tri`` per image (range mode), on the CPU.
        grad_db: let gradients of ``rast_db`` reach ``pos`` (``rast_db`` is always computed).

    Returns:
        ``rast`` (B, H, W, 4) = (u, v, z/w, triangle_id + 1), 0 where empty, rows bottom-up
        (u, v: the weights of ``tri[id]``'s first two vertices; in range mode ``triangle_id``
        indexes the whole ``tri``); ``rast_db`` (B, H, W, 4) = (du/dX, du/dY, dv/dX, dv/dY), per
        pixel, Y up. No face culling, as nvdiffrast. Gradients reach ``pos``'s x, y, w through u,
        v (and ``rast_db`` if ``grad_db``), and z and w through z/w.

    >>> import torch, persp.torch as dr
    >>> pos = torch.tensor([[[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1.0]]])
    >>> tri = torch.tensor([[0, 1, 2]], dtype=torch.int32)
    >>> rast, rast_db = dr.rasterize(dr.RasterizeCPUContext(), pos, tri, (2, 2))
    >>> rast[0, 0, 0].tolist()  # row 0 is the bottom: NDC (-0.5, -0.5), u = 1 - (x + y + 2) / 4, v = (x + 1) / 4
    [0.75, 0.125, 0.0, 1.0]
    >>> rast_db[0, 0, 0].tolist()  # (du/dX, du/dY, dv/dX, dv/dY): NDC moves 1 per pixel here
    [-0.25, -0.25, 0.25, 0.0]
    """
    if not isinstance(glctx, RasterizeCPUContext):
        raise TypeError(f"glctx: expected a persp.torch.RasterizeCPUContext, got {type(glctx).__name__}")
    on_cpu(pos=pos, tri=tri, ranges=ranges)
    rast, rast_db = _rasterize_op(pos, tri, [int(r) for r in resolution], ranges, bool(glctx.output_db))
    return rast, (rast_db if grad_db else rast_db.detach())


# --- interpolate ---


def _attr(attr: Tensor, count: int) -> List[np.ndarray]:
    """The attributes of each batch element ((B, N, C), or (1, N, C) and (N, C) shared)."""
    a = array(attr, "attr")
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ValueError(f"attr: expected a (B, N, C), (1, N, C) or (N, C) tensor, got shape {tuple(attr.shape)}")
    return _shared_or_per_image(a, count, "attr")


def _interp_impl(attr: Tensor, rast: Tensor, tri: Tensor, rast_db: Optional[Tensor], diff: Sequence[int]) -> Tuple[Tensor, Tensor]:
    gbufs = find(rast, "rast", "rasterize").images
    attr_np, dtype = _attr(attr, len(gbufs)), float_dtype(attr, rast)
    height, width = rast.shape[1:3]
    values = []
    out_da = np.zeros((len(gbufs), height, width, 2 * len(diff)), np.float32)
    for gb, a in zip(gbufs, attr_np):
        b, tri_el = gb.index, gb.tri
        if diff:
            v, d_dx, d_dy = persp.interpolate(a, gb.frags, tri_el, threads=threads(), derivatives=True)
            out_da[b, ::-1, :, 0::2], out_da[b, ::-1, :, 1::2] = d_dx[..., list(diff)], -d_dy[..., list(diff)]
            values.append(v[::-1])
        else:  # written bottom-up in place
            values.append(persp.interpolate(a, gb.frags, tri_el, threads=threads(), rows="bottom_up"))
    return tensor(_batch_rules.stack(values), dtype), tensor(out_da, dtype)


def _interp_fake(attr: Tensor, rast: Tensor, tri: Tensor, rast_db: Optional[Tensor], diff: Sequence[int]) -> Tuple[Tensor, Tensor]:
    batch, height, width = rast.shape[:3]
    dtype = float_dtype(attr, rast)
    return attr.new_empty((batch, height, width, attr.shape[-1]), dtype=dtype), attr.new_empty((batch, height, width, 2 * len(diff)), dtype=dtype)


def _interp_bwd_impl(
    grad_out: Optional[Tensor], grad_da: Optional[Tensor], attr: Tensor, rast: Tensor, diff: Sequence[int]
) -> Tuple[Tensor, Tensor, Tensor]:
    gbufs = find(rast, "rast", "rasterize").images
    attr_np = _attr(attr, len(gbufs))
    shape = tuple(rast.shape[:3])
    out_np, da_np = array(grad_out, "grad_out"), array(grad_da, "grad_da") if diff else None
    wide_rast = rast.dtype == torch.float64
    grad_attr, grad_rast, grad_db = [], [], []
    for gb, a in zip(gbufs, attr_np):  # upstream gradients stay bottom-up: the core reads them so
        b = gb.index
        g_out = np.zeros(shape[1:] + (a.shape[-1],), a.dtype) if out_np is None else out_np[b]
        g_dx = g_dy = None
        if da_np is not None:
            g_dx, g_dy = np.zeros(g_out.shape, da_np.dtype), np.zeros(g_out.shape, da_np.dtype)
            for i, ch in enumerate(diff):  # a channel listed twice in diff_attrs sums
                g_dx[..., ch] += da_np[b, ..., 2 * i]
                g_dy[..., ch] -= da_np[b, ..., 2 * i + 1]  # per row down = -(per Y up)
        g_out, g_dx, g_dy, a = _same_dtype(g_out, g_dx, g_dy, a)
        g_attr, g_rast, g_db = gl_interpolate_backward(g_out, gb.frags, a, gb.tri, g_dx, g_dy, wide_rast, threads())
        grad_attr.append(g_attr if a.dtype == np.float64 else g_attr.astype(np.float32))
        grad_rast.append(g_rast)
        grad_db.append(g_db)
    a_shape = tuple(attr.shape)
    g_attr = _gradient_of(grad_attr, a_shape if len(a_shape) == 3 else (1,) + a_shape).reshape(a_shape)
    g_db = np.zeros((0,), np_dtype(rast)) if grad_db[0] is None else _batch_rules.stack(grad_db)
    return tensor(g_attr, attr.dtype), torch.from_numpy(_batch_rules.stack(grad_rast)), torch.from_numpy(g_db)


def _interp_bwd_fake(
    grad_out: Optional[Tensor], grad_da: Optional[Tensor], attr: Tensor, rast: Tensor, diff: Sequence[int]
) -> Tuple[Tensor, Tensor, Tensor]:
    db_shape = tuple(rast.shape) if diff and grad_da is not None else (0,)
    return torch.empty_like(attr), torch.empty_like(rast), rast.new_empty(db_shape)


_interp_bwd = _ops.kernel("nv_interpolate_backward", _interp_bwd_impl, _interp_bwd_fake)


def _interp_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    attr, rast, _, rast_db, diff = inputs
    ctx.set_materialize_grads(False)  # an unused out_da's gradient stays None
    ctx.save_for_backward(attr, rast)
    ctx.diff, ctx.with_db = list(diff), rast_db is not None


def _interp_backward(ctx: Any, grad_out: Optional[Tensor], grad_da: Optional[Tensor]) -> tuple:
    attr, rast = ctx.saved_tensors
    g_attr, g_rast, g_db = _interp_bwd(grad_out, grad_da, attr, rast, ctx.diff)
    return g_attr, g_rast, None, (g_db if ctx.with_db and g_db.numel() else None), None


_interp_op = _ops.define("nv_interpolate", _interp_impl, _interp_fake, _interp_setup, _interp_backward)


def interpolate(
    attr: Tensor, rast: Tensor, tri: Tensor, rast_db: Optional[Tensor] = None, diff_attrs: Union[None, str, Sequence[int]] = None
) -> Tuple[Tensor, Tensor]:
    """Interpolate vertex attributes over ``rast`` (nvdiffrast's ``interpolate``): ``(out, out_da)``.

    Args:
        attr: (B, N, C) attributes per vertex, or (1, N, C) / (N, C) shared by the batch (range
            mode: (N, C)); float32 (float64 accepted: outputs and gradients float64).
        rast: the ``rast`` that :func:`rasterize` returned (persp finds its G-buffer from it).
        tri: the ``tri`` given to :func:`rasterize`.
        rast_db: :func:`rasterize`'s ``rast_db``; needed for gradients of ``out_da`` to reach
            the positions (persp computes the derivatives analytically itself).
        diff_attrs: "all" or a list of attribute channels to differentiate.

    Returns:
        ``out`` (B, H, W, C), 0 where empty, and ``out_da`` (B, H, W, 2 * len(diff_attrs)) as
        (dA/dX, dA/dY) pairs per pixel, Y up ((B, H, W, 0) without ``diff_attrs``).

    >>> import torch, persp.torch as dr
    >>> pos = torch.tensor([[[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1.0]]])
    >>> tri = torch.tensor([[0, 1, 2]], dtype=torch.int32)
    >>> rast, rast_db = dr.rasterize(dr.RasterizeCPUContext(), pos, tri, (2, 4))
    >>> y = torch.tensor([[-1.0], [-1.0], [3.0]])  # NDC y of each vertex
    >>> out, out_da = dr.interpolate(y, rast, tri, rast_db, diff_attrs="all")
    >>> out[0, :, 0, 0].tolist(), out_da[0, 0, 0].tolist()  # bottom row first; dy/dY = 2 / height
    ([-0.5, 0.5], [0.0, 1.0])
    """
    channels = attr.shape[-1]
    if diff_attrs is None:
        diff: List[int] = []
    elif isinstance(diff_attrs, str):
        if diff_attrs != "all":
            raise ValueError(f"diff_attrs: expected 'all' or a list of channels, got {diff_attrs!r}")
        diff = list(range(channels))
    else:
        diff = [int(c) for c in diff_attrs]
        bad = [c for c in diff if not 0 <= c < channels]
        if bad:
            raise ValueError(f"diff_attrs: channel {bad[0]} does not exist, attr has {channels}")
    on_cpu(attr=attr, rast=rast, tri=tri, rast_db=rast_db)
    return _interp_op(attr, rast, tri, rast_db, diff)


# --- objects the ops refer to by number (operator schemas carry only tensors and scalars) ---

_HANDLES: "weakref.WeakValueDictionary[int, Any]" = weakref.WeakValueDictionary()


def _handle(obj: Any) -> int:
    """A number for ``obj`` (0 for None) that :func:`_resolve` turns back into it while it lives."""
    if obj is None:
        return 0
    _HANDLES[id(obj)] = obj
    return id(obj)


def _resolve(handle: int) -> Any:
    return None if handle == 0 else _HANDLES[handle]


# --- texture ---

_FILTERS = {"nearest": "nearest", "linear": "bilinear", "linear-mipmap-linear": "trilinear"}
_BOUNDARIES = {"wrap": "repeat", "clamp": "clamp", "zero": "border"}


class TextureMipWrapper:
    """What :func:`texture_construct_mip` returns: persp's mip chains of a (B, H, W, C) texture,
    one per batch element, built once to be reused by :func:`texture` (``mip=``)."""

    def __init__(self, tex: Tensor) -> None:
        self.shape = tuple(tex.shape)
        self.textures = [persp.Texture(t, color_space="linear") for t in array(tex, "tex", torch.float32)]


def texture_construct_mip(tex: Tensor, max_mip_level: Optional[int] = None, cube_mode: bool = False) -> TextureMipWrapper:
    """Build the mip chains of ``tex`` once, for several :func:`texture` calls (``mip=``).

    persp's chains are exact area averages down to 1 x 1 (odd sizes included), so only
    ``max_mip_level=None`` is supported; cube maps are not (``NotImplementedError``).
    """
    if max_mip_level is not None:
        raise NotImplementedError("max_mip_level: persp builds the full mip chain; pass None")
    if cube_mode:
        raise NotImplementedError("cube_mode: persp has no cube maps")
    return TextureMipWrapper(tex)


def _textures(tex: Tensor, mip: Optional[TextureMipWrapper], count: int) -> List[persp.Texture]:
    if mip is not None and mip.shape == tuple(tex.shape):
        return _shared_or_per_image(np.array(mip.textures, dtype=object), count, "tex")
    chains = array(tex, "tex", torch.float32)
    if chains.ndim != 4:
        raise ValueError(f"tex: expected a (B, H, W, C) tensor, got shape {tuple(tex.shape)}")
    return [persp.Texture(t, color_space="linear") for t in _shared_or_per_image(chains, count, "tex")]


def _uv_derivatives(uv_da: Optional[np.ndarray]) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """nvdiffrast's (du/dX, du/dY, dv/dX, dv/dY), Y up, as persp's per column and per row down."""
    if uv_da is None:
        return None, None
    return np.ascontiguousarray(uv_da[..., 0::2]), np.ascontiguousarray(-uv_da[..., 1::2])


def _tex_impl(tex: Tensor, uv: Tensor, uv_da: Optional[Tensor], filter: str, wrap: str, mip: int) -> Tensor:
    if uv.ndim != 4 or uv.shape[-1] != 2:
        raise ValueError(f"uv: expected a (B, H, W, 2) tensor, got shape {tuple(uv.shape)}")
    uv_np, da_np = array(uv, "uv"), array(uv_da, "uv_da")
    if da_np is not None and da_np.shape != uv_np.shape[:3] + (4,):
        raise ValueError(f"uv_da: expected shape {uv_np.shape[:3] + (4,)}, got {tuple(da_np.shape)}")
    textures = _textures(tex, _resolve(mip), len(uv_np))
    out = np.zeros(uv_np.shape[:3] + (tex.shape[-1],), np.float32)
    for b, t in enumerate(textures):
        d_dx, d_dy = _uv_derivatives(None if da_np is None else da_np[b])
        out[b] = persp.texture(t, uv_np[b], d_dx, d_dy, filter, wrap, threads=threads())
    dtype = float_dtype(tex, uv, uv_da)
    if dtype == torch.float64:
        out = out.astype(np.float64)
    return keep(out, textures)


def _tex_fake(tex: Tensor, uv: Tensor, uv_da: Optional[Tensor], filter: str, wrap: str, mip: int) -> Tensor:
    return uv.new_empty(tuple(uv.shape[:3]) + (tex.shape[-1],), dtype=float_dtype(tex, uv, uv_da))


def _tex_bwd_impl(grad_out: Tensor, tex: Tensor, uv: Tensor, uv_da: Optional[Tensor], out: Tensor, filter: str, wrap: str) -> Tuple[Tensor, Tensor, Tensor]:
    textures = find(out, "out", "texture")
    uv_np, da_np, g_np = array(uv, "uv"), array(uv_da, "uv_da"), array(grad_out, "grad_out")
    g_tex, g_uv, g_da = [], np.zeros(uv_np.shape, uv_np.dtype), np.zeros(uv_np.shape[:3] + (4,), uv_np.dtype)
    for b, t in enumerate(textures):
        d_dx, d_dy = _uv_derivatives(None if da_np is None else da_np[b])
        g = persp.texture_backward(g_np[b], t, uv_np[b], d_dx, d_dy, filter, wrap, threads=threads())
        g_tex.append(g.grad_tex)
        g_uv[b] = g.grad_uv
        if da_np is not None:
            g_da[b, ..., 0::2], g_da[b, ..., 1::2] = g.grad_d_dx, -g.grad_d_dy
    grad_tex = tensor(_gradient_of(g_tex, tuple(tex.shape)), tex.dtype)
    return grad_tex, tensor(g_uv, uv.dtype), tensor(g_da, uv.dtype if uv_da is None else uv_da.dtype)


def _tex_bwd_fake(grad_out: Tensor, tex: Tensor, uv: Tensor, uv_da: Optional[Tensor], out: Tensor, filter: str, wrap: str) -> Tuple[Tensor, Tensor, Tensor]:
    da_dtype = uv.dtype if uv_da is None else uv_da.dtype
    return torch.empty_like(tex), torch.empty_like(uv), uv.new_empty(tuple(uv.shape[:3]) + (4,), dtype=da_dtype)


_tex_bwd = _ops.kernel("nv_texture_backward", _tex_bwd_impl, _tex_bwd_fake)


def _tex_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    tex, uv, uv_da, ctx.filter, ctx.wrap, _ = inputs
    ctx.with_da = uv_da is not None
    ctx.save_for_backward(tex, uv, uv_da, output)


def _tex_backward(ctx: Any, grad_out: Tensor) -> tuple:
    tex, uv, uv_da, out = ctx.saved_tensors
    g_tex, g_uv, g_da = _tex_bwd(grad_out, tex, uv, uv_da, out, ctx.filter, ctx.wrap)
    return g_tex, g_uv, (g_da if ctx.with_da else None), None, None, None


_tex_op = _ops.define("nv_texture", _tex_impl, _tex_fake, _tex_setup, _tex_backward)


def texture(
    tex: Tensor,
    uv: Tensor,
    uv_da: Optional[Tensor] = None,
    mip_level_bias: Optional[Tensor] = None,
    mip: Optional[TextureMipWrapper] = None,
    filter_mode: str = "auto",
    boundary_mode: str = "wrap",
    max_mip_level: Optional[int] = None,
) -> Tensor:
    """Sample a texture (nvdiffrast's ``texture``).

    Args:
        tex: (B, Ht, Wt, C) texels (B = 1 is shared by the batch), float32; texel (row j, col i)
            has its centre at uv ((i + 0.5) / Wt, (j + 0.5) / Ht), as in nvdiffrast (v indexes
            the rows of ``tex`` as stored).
        uv: (B, H, W, 2) texture coordinates.
        uv_da: (B, H, W, 4) = (du/dX, du/dY, dv/dX, dv/dY), e.g. ``interpolate``'s ``out_da``
            with ``diff_attrs`` on the uv channels; selects the mip level.
        mip: a :func:`texture_construct_mip` result to reuse (gradients still reach ``tex``).
        filter_mode: "auto" (trilinear with ``uv_da``, else "linear"), "nearest", "linear" or
            "linear-mipmap-linear". persp lacks "linear-mipmap-nearest" (NotImplementedError).
            The level of detail is OpenGL's (the longer of the two pixel footprints, in texels),
            where nvdiffrast uses its own formula: mip-mapped values can differ from nvdiffrast's.
        boundary_mode: "wrap", "clamp" or "zero"; persp has no "cube".
        mip_level_bias, max_mip_level: not supported by persp (NotImplementedError if given).

    Returns:
        (B, H, W, C) samples; differentiable in ``tex``, ``uv`` and ``uv_da`` (trilinear).
    """
    if mip_level_bias is not None:
        raise NotImplementedError("mip_level_bias: persp's texture has no level-of-detail bias")
    if max_mip_level is not None:
        raise NotImplementedError("max_mip_level: persp always uses the full mip chain; pass None")
    if filter_mode == "auto":
        filter_mode = "linear-mipmap-linear" if uv_da is not None else "linear"
    if filter_mode not in _FILTERS:
        missing = filter_mode == "linear-mipmap-nearest"
        raise (NotImplementedError if missing else ValueError)(f"filter_mode: {filter_mode!r} is not one of {sorted(_FILTERS)} (persp lacks linear-mipmap-nearest)")
    if boundary_mode not in _BOUNDARIES:
        raise (NotImplementedError if boundary_mode == "cube" else ValueError)(f"boundary_mode: {boundary_mode!r} is not one of {sorted(_BOUNDARIES)} (persp has no cube maps)")
    if filter_mode == "linear-mipmap-linear" and uv_da is None:
        raise ValueError("uv_da: filter_mode 'linear-mipmap-linear' needs the uv derivatives")
    if mip is not None and not isinstance(mip, TextureMipWrapper):
        raise TypeError(f"mip: expected what texture_construct_mip returned, got {type(mip).__name__}")
    on_cpu(tex=tex, uv=uv, uv_da=uv_da)
    return _tex_op(tex, uv, uv_da, _FILTERS[filter_mode], _BOUNDARIES[boundary_mode], _handle(mip))


# --- antialias ---


class TopologyHashWrapper:
    """What :func:`antialias_construct_topology_hash` returns: persp's ``Topology`` of ``tri``
    (a sorted edge table, deterministic, reusable across calls)."""

    def __init__(self, tri: Tensor) -> None:
        self.tri = _indices(tri)
        self.topology = persp.Topology(self.tri)


def antialias_construct_topology_hash(tri: Tensor) -> TopologyHashWrapper:
    """The edge table of ``tri`` for :func:`antialias` (``topology_hash=``), built once."""
    return TopologyHashWrapper(tri)


def _topologies(gbufs: list, wrapper: Optional[TopologyHashWrapper]) -> list:
    """One ``persp.Topology`` per element: the given one where it is of the element's triangles
    (instanced mode), else one built for them once per G-buffer (range mode: each image has its
    own triangles), kept for the backward pass and later calls."""
    out = []
    for gb in gbufs:
        tri = gb.tri
        if wrapper is not None and wrapper.tri.shape == tri.shape and np.array_equal(wrapper.tri, tri):
            out.append(wrapper.topology)
            continue
        if gb.topology is None:
            shared = gb.first == 0 and len(tri) == len(gbufs[0].tri)
            gb.topology = gbufs[0].topology if shared and gbufs[0].topology is not None else persp.Topology(tri)
        out.append(gb.topology)
    return out


def _aa_impl(color: Tensor, rast: Tensor, pos: Tensor, tri: Tensor, topology: int, boost: float) -> Tensor:
    gbufs = find(rast, "rast", "rasterize").images
    color_np, pos_np = array(color, "color"), array(pos, "pos")
    if color_np.ndim != 4 or color_np.shape[:3] != tuple(rast.shape[:3]):
        raise ValueError(f"color: expected shape {tuple(rast.shape[:3])} + (C,), got {tuple(color.shape)}")
    topologies = _topologies(gbufs, _resolve(topology))
    images = []
    for gb, topo in zip(gbufs, topologies):
        p = pos_np[gb.index] if pos_np.ndim == 3 else pos_np
        images.append(persp.antialias(color_np[gb.index], gb.frags, p, gb.tri, topo, rows="bottom_up", threads=threads()))
    return torch.from_numpy(_batch_rules.stack(images))


def _aa_fake(color: Tensor, rast: Tensor, pos: Tensor, tri: Tensor, topology: int, boost: float) -> Tensor:
    return torch.empty_like(color)


def _aa_bwd_impl(grad_out: Tensor, color: Tensor, rast: Tensor, pos: Tensor, topology: int, boost: float) -> Tuple[Tensor, Tensor]:
    gbufs = find(rast, "rast", "rasterize").images
    color_np, pos_np = array(color, "color"), array(pos, "pos")
    g_np = array(grad_out, "grad_out")
    g_color, g_pos = [], []
    for gb, topo in zip(gbufs, _topologies(gbufs, _resolve(topology))):
        b = gb.index
        p = pos_np[b] if pos_np.ndim == 3 else pos_np
        gc, gp = persp.antialias_backward(g_np[b], color_np[b], gb.frags, p, gb.tri, topo, rows="bottom_up", threads=threads())
        g_color.append(gc)
        g_pos.append(gp)
    grad_pos = _batch_rules.combine(g_pos, pos_np.ndim != 3)
    return tensor(_batch_rules.stack(g_color), color.dtype), tensor(grad_pos * boost, pos.dtype)


def _aa_bwd_fake(grad_out: Tensor, color: Tensor, rast: Tensor, pos: Tensor, topology: int, boost: float) -> Tuple[Tensor, Tensor]:
    return torch.empty_like(color), torch.empty_like(pos)


_aa_bwd = _ops.kernel("nv_antialias_backward", _aa_bwd_impl, _aa_bwd_fake)


def _aa_setup(ctx: Any, inputs: tuple, output: Any) -> None:
    color, rast, pos, _, ctx.topology, ctx.boost = inputs
    ctx.save_for_backward(color, rast, pos)


def _aa_backward(ctx: Any, grad_out: Tensor) -> tuple:
    color, rast, pos = ctx.saved_tensors
    g_color, g_pos = _aa_bwd(grad_out, color, rast, pos, ctx.topology, ctx.boost)
    return g_color, None, g_pos, None, None, None


_aa_op = _ops.define("nv_antialias", _aa_impl, _aa_fake, _aa_setup, _aa_backward)


def antialias(
    color: Tensor, rast: Tensor, pos: Tensor, tri: Tensor, topology_hash: Optional[TopologyHashWrapper] = None, pos_gradient_boost: float = 1.0
) -> Tensor:
    """Antialias silhouette edges (nvdiffrast's ``antialias``), differentiable in ``color`` and
    in ``pos`` (the visibility gradient, multiplied by ``pos_gradient_boost``).

    Args:
        color: (B, H, W, C) image shaded from ``rast`` (rows bottom-up, as ``rast``).
        rast: the ``rast`` :func:`rasterize` returned; pos, tri: what it was given.
        topology_hash: :func:`antialias_construct_topology_hash` of ``tri``, to reuse (built per
            call if None; in range mode each image's triangles get their own).
        pos_gradient_boost: factor on the position gradients.

    Silhouettes are persp's rule (docs/gradients.md, "Antialias"): an edge with one triangle, a
    fold, or three or more triangles (nvdiffrast's is racy there); the result is the same bytes
    every run.
    """
    if topology_hash is not None and not isinstance(topology_hash, TopologyHashWrapper):
        raise TypeError(f"topology_hash: expected what antialias_construct_topology_hash returned, got {type(topology_hash).__name__}")
    on_cpu(color=color, rast=rast, pos=pos, tri=tri)
    return _aa_op(color, rast, pos, tri, _handle(topology_hash), float(pos_gradient_boost))
