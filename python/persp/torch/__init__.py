"""persp for PyTorch: nvdiffrast's API on any CPU, and persp's own, with autograd.

``import persp.torch as dr`` runs code written for ``nvdiffrast.torch`` (``RasterizeCudaContext``,
``rasterize``, ``interpolate``, ``texture``, ``antialias``, ...) on CPU tensors, with
nvdiffrast's shapes and conventions (:mod:`persp.torch.nvdiffrast`); ``persp.torch.native`` has
the same ops in persp's conventions (rows top-down, ``tri_id`` -1 where empty). Every op is a
registered torch operator (``torch.library.custom_op``, traceable by ``torch.compile``) with an
exact, deterministic backward: the same gradient bytes every run and for any thread count
(``torch.set_num_threads``). docs/torch.md has the details and the tests behind each claim.

>>> import torch, persp.torch as dr
>>> glctx = dr.RasterizeCudaContext()  # the CPU context under nvdiffrast's name
>>> pos = torch.tensor([[[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1.0]]], requires_grad=True)
>>> tri = torch.tensor([[0, 1, 2]], dtype=torch.int32)
>>> rast, _ = dr.rasterize(glctx, pos, tri, resolution=[4, 4])
>>> color, _ = dr.interpolate(torch.eye(3)[None], rast, tri)
>>> color.sum().backward()  # the weights sum to 1 at every pixel: no gradient to the corners
>>> float(pos.grad.abs().max()) < 1e-6
True
"""

from __future__ import annotations

from . import native
from .nvdiffrast import (
    RasterizeCPUContext,
    RasterizeCudaContext,
    RasterizeGLContext,
    TextureMipWrapper,
    TopologyHashWrapper,
    antialias,
    antialias_construct_topology_hash,
    get_log_level,
    interpolate,
    rasterize,
    set_log_level,
    texture,
    texture_construct_mip,
)

__all__ = [
    "RasterizeCPUContext", "RasterizeCudaContext", "RasterizeGLContext",
    "rasterize", "interpolate", "texture", "texture_construct_mip", "TextureMipWrapper",
    "antialias", "antialias_construct_topology_hash", "TopologyHashWrapper",
    "get_log_level", "set_log_level", "native",
]
