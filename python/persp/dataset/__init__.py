"""Training data from many meshes: ``persp.dataset.render`` (and ``persp dataset`` on the
command line) renders every mesh of a folder, glob or list from many cameras into image, depth,
normals, mask, uv and triangle-id files with a Parquet manifest of every view and its camera,
resumably, on this machine or on a Ray cluster (docs/datasets.md).

Modules: ``inputs`` (which meshes), ``cameras`` (which views, and their OpenCV/OpenGL
matrices), ``writers`` (which files), ``manifest`` (the Parquet table), ``job`` (one mesh's
work), ``engine_local`` / ``engine_ray`` (where the work runs), ``run`` (all of it), ``cli``
(``persp dataset``).

>>> import os, tempfile, persp.dataset
>>> from persp.dataset import manifest
>>> root = tempfile.mkdtemp()
>>> with open(os.path.join(root, "quad.obj"), "w") as f:
...     _ = f.write("v -1 -1 0\\nv 1 -1 0\\nv 1 1 0\\nv -1 1 0\\nf 1 2 3 4\\n")
>>> print(persp.dataset.render(root, os.path.join(root, "out"), views=3, size=(24, 32), progress=False))  # doctest: +ELLIPSIS
3 views done, 0 skipped, 0 failed (0 meshes did not load) in ... s (... views/s)
>>> rows = manifest.read(os.path.join(root, "out"))
>>> [(r["key"], r["view"], r["image"], r["status"]) for r in rows][:2]
[('quad_obj', 0, 'quad_obj/000_image.png', 'ok'), ('quad_obj', 1, 'quad_obj/001_image.png', 'ok')]
"""

from __future__ import annotations

from .run import ENGINES, Summary, render
from .writers import FORMATS, OUTPUTS

__all__ = ["ENGINES", "FORMATS", "OUTPUTS", "Summary", "render"]
