"""persp: an exact, fast software rasterizer with perspective-correct interpolation.

Rasterize clip-space triangles into a G-buffer (triangle id, perspective-correct barycentrics,
NDC depth and clip-space w per pixel), then interpolate any per-vertex attributes over it:

>>> import numpy as np, persp
>>> pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1]], np.float32)
>>> tri = np.array([[0, 1, 2]])
>>> frags = persp.rasterize(pos, tri, (64, 64))
>>> colors = persp.interpolate(np.eye(3), frags, tri)
>>> colors.shape
(64, 64, 3)
>>> bool(np.allclose(colors.sum(-1)[frags.tri_id == 0], 1))  # weights sum to 1 where covered
True

The package, by topic (each module's doc has the details):

- ``raster``: ``rasterize`` and its ``Fragments``; ``interpolation``: ``interpolate``;
- ``batch``: ``FragmentsBatch``, B images in one call (instanced or ranges), taken by every op;
- ``texture``: ``Texture``, ``texture``, ``texture_fragments``, ``flip_v``; ``texture_grad``:
  ``texture_backward`` (its gradients);
- ``memory``: the recycled memory of the arrays plain calls return;
- ``gradients``: ``rasterize_backward``, ``interpolate_backward`` (docs/gradients.md);
- ``antialias``: ``Topology``, ``antialias``, ``antialias_backward``;
- ``lines``: ``rasterize_lines``, ``rasterize_points``, ``draw_wireframe``, ``mesh_edges``;
- ``mesh``: ``Mesh``, ``Material``; ``camera``: ``Camera``; ``rendering``: ``render``, ``render_views``;
  ``files``: ``load_mesh``, ``save``.

Conventions (docs/conventions.md): OpenGL clip space (visible where -w <= x, y, z <= w), pixel
(row r, column c) centered at NDC x = 2(c + 0.5)/W - 1, y = 1 - 2(r + 0.5)/H (row 0 on top),
front faces counter-clockwise in NDC, the top-left fill rule, depth ties to the lower index.
"""

from __future__ import annotations

from ._persp import __version__
from .camera import Camera
from .files import PerspWarning, load_mesh, save
from .gradients import InterpolateGrads, interpolate_backward, rasterize_backward
from .interpolation import Interpolated, interpolate
from .lines import draw_wireframe, mesh_edges, rasterize_lines, rasterize_points
from .memory import release_buffers, set_buffer_pool_limit
from .mesh import Material, Mesh
from .raster import Fragments, rasterize
from .batch import FragmentsBatch
from .rendering import SHADES, render, render_views
from .texture import Texture, flip_v, texture, texture_fragments
from .texture_grad import TextureGradients, texture_backward
from .antialias import Topology, antialias, antialias_backward

__all__ = [
    "__version__",
    "Fragments", "FragmentsBatch", "rasterize", "interpolate", "Interpolated",
    "Camera", "Material", "Mesh", "PerspWarning", "SHADES", "load_mesh", "render", "render_views", "save",
    "rasterize_lines", "rasterize_points", "draw_wireframe", "mesh_edges",
    "Texture", "texture", "texture_fragments", "flip_v",
    "TextureGradients", "texture_backward",
    "set_buffer_pool_limit", "release_buffers",
    "rasterize_backward", "interpolate_backward", "InterpolateGrads",
    "Topology", "antialias", "antialias_backward",
]
