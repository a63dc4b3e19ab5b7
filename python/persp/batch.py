"""Batches of images. ``rasterize`` of (B, N, 4) positions with one ``tri`` (instanced: one mesh
seen by B cameras), or of (N, 4) positions with ``ranges=`` (B, 2) rows of (first triangle,
count) (B images of different parts of one triangle list), returns a :class:`FragmentsBatch`:
its arrays have a leading B, and every other op takes it in place of a ``Fragments``:

>>> import numpy as np, persp
>>> tri = [[0, 1, 2]]
>>> near = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1]], np.float32)
>>> pos = np.stack([near, near * [1, 1, 1, 2]])            # the same triangle at w = 1 and w = 2
>>> frags = persp.rasterize(pos, tri, (4, 4))
>>> frags.tri_id.shape, (frags.tri_id >= 0).sum(axis=(1, 2)).tolist()   # covered pixels per image
((2, 4, 4), [6, 1])
>>> persp.interpolate(np.eye(3), frags, tri).shape        # attributes shared by the images
(2, 4, 4, 3)
>>> g = persp.rasterize_backward(frags, pos, tri, grad_depth=np.ones((2, 4, 4)))
>>> g.shape                                               # one gradient per image's positions
(2, 3, 4)

The rules, the same for every op:

- **Per image or shared.** An argument with one more dimension than the single-image call takes
  (``pos`` (B, N, 4), ``attr`` (B, N, C), ``uv`` (B, N, 2)) is per image; without it, shared by
  all images. Images' own arrays (``color``, upstream gradients) have the leading B.
- **Gradients of shared inputs are summed** over the images, in image order, in float64 (then
  cast to the dtype the single-image call gives): with ``ranges``, ``grad_pos`` is (N, 4).
- **Ranges.** Image b draws ``tri[first:first + count]``; its ``tri_id`` counts in the whole
  ``tri`` (first + the index in the range), as nvdiffrast's range mode does. ``frags[b]`` is
  image b's own ``Fragments``, whose ids count from the range's first triangle.
- **The same bytes as separate calls.** Images run one after another, each on all ``threads``
  (the tiles of one image are what runs in parallel), so image b of a batch is the same bytes
  as rasterizing it alone, for every thread count.
"""

from __future__ import annotations

from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np

from . import _convert
from ._persp import Fragments

__all__ = ["FragmentsBatch"]


class FragmentsBatch:
    """B G-buffers of one resolution: what ``rasterize`` returns for a batch (module doc).

    ``tri_id`` (B, H, W), ``bary`` (B, H, W, 3), ``depth`` and ``w`` (B, H, W) stack the images'
    arrays (built on first read, then kept); ``frags[b]`` is image b's ``Fragments`` itself.
    """

    def __init__(self, images: Sequence[Fragments], ranges: Optional[np.ndarray]) -> None:
        self._images = tuple(images)
        self._ranges = ranges
        self._stacked: dict = {}

    def __len__(self) -> int:
        return len(self._images)

    def __getitem__(self, b: int) -> Fragments:
        return self._images[b]

    def __repr__(self) -> str:
        h, w = self.resolution
        mode = "instanced" if self._ranges is None else "ranges"
        return f"persp.FragmentsBatch({len(self)} images of {h} x {w}, {mode})"

    @property
    def resolution(self) -> Tuple[int, int]:
        return self._images[0].resolution

    @property
    def ranges(self) -> Optional[np.ndarray]:
        """The (B, 2) (first, count) rows given to ``rasterize``, or None for an instanced batch."""
        return None if self._ranges is None else self._ranges.copy()

    def _stack(self, name: str) -> np.ndarray:
        if name not in self._stacked:
            stacked = np.stack([getattr(f, name) for f in self._images])
            if name == "tri_id" and self._ranges is not None:
                first = self._ranges[:, 0].astype(np.int32)[:, None, None]
                stacked = np.where(stacked >= 0, stacked + first, stacked)
            stacked.flags.writeable = False
            self._stacked[name] = stacked
        return self._stacked[name]

    @property
    def tri_id(self) -> np.ndarray:
        return self._stack("tri_id")

    @property
    def bary(self) -> np.ndarray:
        return self._stack("bary")

    @property
    def depth(self) -> np.ndarray:
        return self._stack("depth")

    @property
    def w(self) -> np.ndarray:
        return self._stack("w")

    def triangles(self, tri: np.ndarray, b: int) -> np.ndarray:
        """The triangles image ``b`` was drawn from: ``tri`` itself, or its range."""
        if self._ranges is None:
            return tri
        first, count = self._ranges[b]
        return tri[first : first + count]


def rasterize(pos: Any, tri: np.ndarray, ranges: Any, one: Callable[[np.ndarray, np.ndarray], Fragments]) -> FragmentsBatch:
    """The batch of ``one(pos_b, tri_b)`` per image (``tri`` already checked)."""
    pos = _convert._asarray(pos, "pos")
    if ranges is None:
        if pos.ndim != 3 or pos.shape[0] == 0:
            raise ValueError(f"pos: expected a (B, N, 4) batch of at least one image, got shape {pos.shape}")
        return FragmentsBatch([one(_convert.float_rows(p, "pos", 4), tri) for p in pos], None)
    if pos.ndim != 2:
        raise ValueError(f"pos: with ranges, expected the (N, 4) positions shared by the images, got shape {pos.shape}")
    rows = _ranges(ranges, len(tri))
    pos = _convert.float_rows(pos, "pos", 4)
    return FragmentsBatch([one(pos, tri[first : first + count]) for first, count in rows], rows)


def _ranges(ranges: Any, triangles: int) -> np.ndarray:
    rows = _convert.index_rows(ranges, "ranges", 2).astype(np.int64)
    if len(rows) == 0:
        raise ValueError("ranges: expected at least one (first, count) row, got none")
    for b, (first, count) in enumerate(rows):
        if first < 0 or count < 0 or first + count > triangles:
            raise ValueError(f"ranges[{b}]: ({first}, {count}) is not a range of the {triangles} triangles of tri")
    return rows


def image_arg(value: Any, b: int, batch: FragmentsBatch, name: str, batched_ndim: int) -> Any:
    """Image ``b``'s ``value``: its row of a per-image array (``batched_ndim`` dimensions), else
    ``value`` itself (shared)."""
    if value is None or np.ndim(value) != batched_ndim:
        return value
    if np.shape(value)[0] != len(batch):
        raise ValueError(f"{name}: expected a leading dimension of {len(batch)} (the images of frags), got shape {np.shape(value)}")
    return value[b]


def per_image(value: Any, batch: FragmentsBatch, name: str) -> List[Any]:
    """The images' rows of ``value``, which must have the batch's leading dimension (None: all None)."""
    if value is None:
        return [None] * len(batch)
    if np.ndim(value) < 1 or np.shape(value)[0] != len(batch):
        raise ValueError(f"{name}: expected a leading dimension of {len(batch)} (the images of frags), got shape {np.shape(value)}")
    return list(value)


def is_shared(value: Any, batched_ndim: int) -> bool:
    return np.ndim(value) != batched_ndim


def stack(parts: Sequence[Optional[np.ndarray]]) -> Optional[np.ndarray]:
    """The images' arrays stacked on a new first axis (one image: a view of its array, no copy)."""
    if parts[0] is None:
        return None
    return parts[0][None] if len(parts) == 1 else np.stack(parts)


def combine(parts: Sequence[Optional[np.ndarray]], shared: bool) -> Optional[np.ndarray]:
    """The images' gradients of an input: stacked if it is per image, else their sum in image
    order, in float64, cast to the images' dtype."""
    if parts[0] is None or not shared:
        return stack(parts)
    total = np.zeros(parts[0].shape, np.float64)
    for part in parts:
        total += part
    return total.astype(parts[0].dtype, copy=False)
