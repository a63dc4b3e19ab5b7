"""Issue 18: no panic or abort on hostile use of the Python entry points.

Item 2: indices are validated and then used while the GIL is released, so another thread may
write the caller's ``tri`` during the call. Each call must use the values it checked: it either
refuses an out-of-range index (IndexError) or gives exactly the picture of the indices it saw,
never a PanicException. The reference is the same call on a private, untouched copy.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import persp

RES = (256, 256)
_ANGLES = np.linspace(0, 2 * np.pi, 33)
POS = np.array([[0, 0, 0.5, 1]] + [[1.2 * np.cos(a), 1.2 * np.sin(a), 0.3, 1] for a in _ANGLES], np.float32)
FAN = [[0, i, i + 1] for i in range(1, len(_ANGLES))]
ATTR = np.random.default_rng(18).random((len(POS), 3), dtype=np.float32)
# The element another thread flips between its legal value (0, the fan's centre) and 2**31 - 1.
ROW, COL, BAD = 7, 0, 2**31 - 1


def _flipper(tri, stop):
    """Writes ``BAD`` and the legal value into ``tri[ROW, COL]`` in turn until ``stop`` is set."""
    while not stop.is_set():
        tri[ROW, COL] = BAD
        tri[ROW, COL] = 0


def _race(call, tri, seconds=3.0):
    """Runs ``call()`` repeatedly for ``seconds`` while another thread flips ``tri``: the
    successful results, and how many calls refused the index."""
    stop = threading.Event()
    flipper = threading.Thread(target=_flipper, args=(tri, stop))
    flipper.start()
    results, refused, deadline = [], 0, time.monotonic() + seconds
    try:
        while time.monotonic() < deadline:
            try:
                results.append(call())
            except IndexError:
                refused += 1
    finally:
        stop.set()
        flipper.join()
    return results, refused


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_rasterize_uses_the_indices_it_checked(dtype):
    reference = persp.rasterize(POS, np.array(FAN, dtype), RES)
    tri = np.array(FAN, dtype)
    results, _ = _race(lambda: persp.rasterize(POS, tri, RES, threads=2), tri)
    assert results, "no call finished"
    for frags in results:
        np.testing.assert_array_equal(frags.tri_id, reference.tri_id)
        np.testing.assert_array_equal(frags.bary, reference.bary)


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_interpolate_uses_the_indices_it_checked(dtype):
    frags = persp.rasterize(POS, np.array(FAN, dtype), RES)
    reference = persp.interpolate(ATTR, frags, np.array(FAN, dtype))
    tri = np.array(FAN, dtype)
    results, _ = _race(lambda: persp.interpolate(ATTR, frags, tri, threads=2), tri)
    assert results, "no call finished"
    for out in results:
        np.testing.assert_array_equal(out, reference)
