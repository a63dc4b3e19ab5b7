"""Issue 18: no panic or abort on hostile use of the Python entry points.

Item 2: indices are validated and then used while the GIL is released, so another thread may
write the caller's ``tri`` during the call. Each call must use the values it checked: it either
refuses an out-of-range index (IndexError) or gives exactly the picture of the indices it saw,
never a PanicException. The reference is the same call on a private, untouched copy.

Item 3: an output too large for the memory the process may use is a MemoryError naming it, not
an abort. Each case runs in a subprocess under an address-space limit (RLIMIT_AS) set after the
inputs exist and the worker pools are started, so only the call's own allocations meet it.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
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


_UNDER_LIMIT = """
import resource
import numpy as np
import persp

def vm_size():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))

pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
persp.rasterize(pos, [[0, 1, 2]], (8, 8), threads=1)  # the pool exists before the limit
persp.Texture(np.zeros((8, 8, 4), np.uint8))
{setup}
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
try:
    {call}
except MemoryError as e:
    print("MemoryError:", e)
else:
    print("no error")
"""


def _under_limit(setup, call):
    """The output of ``call`` run in a fresh interpreter under the address-space limit that
    ``setup`` leaves in ``limit``."""
    code = _UNDER_LIMIT.format(setup=textwrap.dedent(setup), call=call)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"exit {done.returncode}: {done.stderr[-2000:]}"
    return done.stdout


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc are Linux's")
@pytest.mark.parametrize(
    "call, culprit",
    [
        ("persp.rasterize(pos, [[0, 1, 2]], (8192, 8192), threads=1)", "frags."),
        ("persp.rasterize_points(pos, (8192, 8192), threads=1)", "frags."),
        ("persp.rasterize_lines(pos, [[0, 1]], (8192, 8192), threads=1)", "frags."),
    ],
)
def test_a_g_buffer_beyond_the_memory_limit_is_a_memory_error(call, culprit):
    # The 8192 x 8192 G-buffer needs 1.5 GiB (24 bytes a pixel) on top of what the process uses.
    out = _under_limit("limit = vm_size() + 2**30", call)
    assert out.startswith("MemoryError:") and culprit in out, out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc are Linux's")
@pytest.mark.parametrize(
    "headroom, culprit",
    [
        ("2**29", "image"),  # the 1 GiB linear float copy of the image does not fit
        ("2**30 + 2**26", "mip chain"),  # the copy fits, the first level's 512 MiB pass does not
    ],
)
def test_a_texture_beyond_the_memory_limit_is_a_memory_error(headroom, culprit):
    setup = f"""
    image = np.full((8192, 8192, 4), 7, np.uint8)
    limit = vm_size() + {headroom}
    """
    out = _under_limit(setup, "persp.Texture(image)")
    assert out.startswith("MemoryError:") and culprit in out, out
