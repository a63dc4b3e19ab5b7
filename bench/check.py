"""Checks that the two renderers drew the same thing, so the bench cannot time the wrong work.

Two independent checks per scene:

* :func:`agreement`: persp's and llvmpipe's ``tri_id`` maps agree on more than 99% of the pixels
  (they may differ only on edges and depth ties), and their barycentrics match where the ids do.
* :func:`bary_error_f64`: at sampled covered pixels, each renderer's barycentrics against a float64
  evaluation of the perspective-correct weights of the triangle it reports there.

>>> import numpy as np
>>> a = {"tri_id": np.array([[0, 1], [1, -1]]), "bary": np.zeros((2, 2, 3), np.float32)}
>>> b = {"tri_id": np.array([[0, 1], [0, -1]]), "bary": np.zeros((2, 2, 3), np.float32)}
>>> agreement(a, b)["id_agree"]
0.75
"""

from __future__ import annotations

import numpy as np

SAMPLES = 200_000  # pixels per scene for the float64 check (enough for the 99.9th percentile)


def agreement(persp: dict[str, np.ndarray], gl: dict[str, np.ndarray]) -> dict[str, float]:
    """Fraction of pixels with the same ``tri_id``, and the barycentric difference where both
    cover the pixel with the same triangle (max and 99.9th percentile, absolute)."""
    same = persp["tri_id"] == gl["tri_id"]
    both = same & (persp["tri_id"] >= 0)
    out = {
        "id_agree": float(same.mean()),
        "covered_persp": float((persp["tri_id"] >= 0).mean()),
        "covered_gl": float((gl["tri_id"] >= 0).mean()),
    }
    if both.any():
        d = np.abs(persp["bary"][both].astype(np.float64) - gl["bary"][both]).max(axis=1)
        out["bary_max"] = float(d.max())
        out["bary_p999"] = float(np.quantile(d, 0.999))
    return out


def bary_error_f64(pos: np.ndarray, tri: np.ndarray, tri_id: np.ndarray, bary: np.ndarray, seed: int = 0) -> dict[str, float]:
    """Max and 99.9th-percentile absolute error of ``bary`` against float64 perspective-correct
    weights at up to :data:`SAMPLES` covered pixels.

    The weights are the homogeneous 2D edge functions of the clip-space corners (x, y, w) at the
    pixel center's NDC point, normalized to sum 1 (the ray-plane barycentrics of the triangle).

    >>> pos = np.array([[-1, -1, 0, 1], [3, -2, 0, 2], [-1, 1, 0, 1]], np.float64)
    >>> tri = np.array([[0, 1, 2]])
    >>> tid = np.zeros((2, 2), np.int32)
    >>> b = np.full((2, 2, 3), 1 / 3, np.float32)
    >>> bary_error_f64(pos, tri, tid, b)["bary_max"] > 0.1  # wrong weights show up
    True
    """
    h, w = tri_id.shape
    rows, cols = np.nonzero(tri_id >= 0)
    if len(rows) == 0:
        return {}
    if len(rows) > SAMPLES:
        pick = np.random.default_rng(seed).choice(len(rows), SAMPLES, replace=False)
        rows, cols = rows[pick], cols[pick]
    t = tri_id[rows, cols]
    p = pos.astype(np.float64)[tri[t]][..., [0, 1, 3]]  # (S, 3 corners, x y w)
    q = np.stack([2.0 * (cols + 0.5) / w - 1.0, 1.0 - 2.0 * (rows + 0.5) / h, np.ones(len(rows))], axis=1)
    e = np.stack([np.einsum("ij,ij->i", np.cross(p[:, (i + 1) % 3], p[:, (i + 2) % 3]), q) for i in range(3)], axis=1)
    ref = e / e.sum(axis=1, keepdims=True)
    d = np.abs(bary[rows, cols].astype(np.float64) - ref).max(axis=1)
    return {"bary_max": float(d.max()), "bary_p999": float(np.quantile(d, 0.999))}
