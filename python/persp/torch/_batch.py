"""nvdiffrast's two batch modes as a loop of persp's single-image calls, in batch order.

- Instanced: ``pos`` (B, N, 4) and one ``tri`` (M, 3): element ``b`` is ``(pos[b], tri)``.
- Range: ``pos`` (N, 4), ``tri`` (M, 3) and ``ranges`` (B, 2) of (first, count) rows of ``tri``:
  element ``b`` is ``(pos, tri[first:first + count])``.

Gradients of the elements are summed in batch order (fixed: the same bytes every run). The loop
is in Python: each element is one persp call, which is itself parallel over its pixels.
"""

from __future__ import annotations

from typing import List, NamedTuple, Optional

import numpy as np


class Element(NamedTuple):
    """One image of a batch."""

    index: int
    """Its place in the batch."""
    pos: np.ndarray
    """(N, 4) clip-space positions it is rasterized from."""
    tri: np.ndarray
    """(m, 3) triangles it is rasterized from."""
    first: int
    """Where its triangles start in the whole ``tri`` (range mode; 0 in instanced mode)."""


def elements(pos: np.ndarray, tri: np.ndarray, ranges: Optional[np.ndarray]) -> List[Element]:
    """The batch's elements in order (module doc); ValueError naming the argument on bad shapes."""
    if tri.ndim != 2 or tri.shape[1] != 3:
        raise ValueError(f"tri: expected an (M, 3) tensor, got shape {tuple(tri.shape)}")
    if ranges is None:
        if pos.ndim != 3 or pos.shape[2] != 4:
            raise ValueError(f"pos: expected a (B, N, 4) tensor in instanced mode (or (N, 4) with ranges), got shape {tuple(pos.shape)}")
        return [Element(b, pos[b], tri, 0) for b in range(pos.shape[0])]
    if pos.ndim != 2 or pos.shape[1] != 4:
        raise ValueError(f"pos: expected an (N, 4) tensor in range mode, got shape {tuple(pos.shape)}")
    if ranges.ndim != 2 or ranges.shape[1] != 2:
        raise ValueError(f"ranges: expected a (B, 2) tensor of (first, count), got shape {tuple(ranges.shape)}")
    out = []
    for b, (first, count) in enumerate(ranges.tolist()):
        if first < 0 or count < 0 or first + count > len(tri):
            raise ValueError(f"ranges: row {b} is ({first}, {count}), outside the {len(tri)} triangles of tri")
        out.append(Element(b, pos, tri[first : first + count], first))
    return out


def per_element(value: np.ndarray, count: int, name: str) -> List[np.ndarray]:
    """``value`` (B, ...) split into ``count`` elements, or (1, ...) or unbatched (...) shared by
    all of them (broadcast, as nvdiffrast does for attributes and textures)."""
    if value.shape[0] == count:
        return [value[b] for b in range(count)]
    if value.shape[0] == 1:
        return [value[0]] * count
    raise ValueError(f"{name}: expected a batch of {count} or 1, got {value.shape[0]}")


def sum_shared(grads: List[np.ndarray], shape: tuple) -> np.ndarray:
    """The gradient of a (B, ...) or (1, ...) value of ``shape`` from its elements' gradients
    (per_element's inverse): stacked if each element had its own, else summed in batch order."""
    if shape[0] == len(grads):
        return np.stack(grads).reshape(shape)
    total = np.zeros_like(grads[0])
    for g in grads:
        total += g
    return total.reshape(shape)
