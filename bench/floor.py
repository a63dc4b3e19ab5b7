"""The machine's memory-write floor for a G-buffer: how long a plain streaming write of the same
byte count takes (issue 3 wants S1 at 4K within 2x of it), into memory written before, and into
fresh memory (issue 17 wants a first plain call within 1.5x of that).

persp's G-buffer holds tri_id 4 + bary 12 + depth 4 + w 4 = 24 bytes per pixel. The floor is
measured on a pre-faulted buffer (so page faults are not counted) with numpy's ``fill`` (it
releases the GIL, so two threads each fill one half) and, where persp has it,
``persp._persp.stream_fill`` (Rust, GIL released). The bench takes the fastest median.

The bytes written are not zero (:data:`FILL`), as a G-buffer's are not: on the AMD EPYC (Zen 4)
virtual machine this was measured on, writing zeros ran at 55-80 GB/s and any other byte, or
varying data, at 27 GB/s (a zero-line shortcut below the CPU), so a zero fill measured a floor
no real output can reach.

The fresh-memory floor (:func:`measure`, ``fresh=True``) writes each frame into a new numpy
array (``np.empty``; one this large is a fresh mapping, so every page faults in during the
write, as a first call's new outputs do, the kernel zeroing each page as it maps it in); the
allocation and the write are timed, not the free. numpy asks the kernel for transparent huge
pages on large arrays (``madvise``), so this is the floor with the fewest faults a fresh
allocation gets here.

>>> res = measure(1 << 20, threads=2, frames=3)
>>> sorted(res) == ["numpy fill"] or "persp stream_fill" in res
True
>>> len(measure(1 << 20, threads=2, frames=2, fresh=True)["numpy fill"])
2
"""

from __future__ import annotations

import threading
import time
from statistics import median

import numpy as np

GBUFFER_BYTES_PER_PIXEL = 4 + 12 + 4 + 4

#: The byte the floor writes: anything but zero (module doc).
FILL = 0x5A


def _numpy_fill(buf: np.ndarray, threads: int) -> None:
    parts = np.array_split(buf, threads)
    if threads == 1:
        parts[0].fill(FILL)
        return
    workers = [threading.Thread(target=p.fill, args=(FILL,)) for p in parts]
    for t in workers:
        t.start()
    for t in workers:
        t.join()


def _stream_fill():
    """persp's own streaming fill, or None; its signature is ``(buf, value, threads)``."""
    try:
        from persp._persp import stream_fill
    except ImportError:
        return None
    return lambda buf, threads: stream_fill(buf, FILL, threads)


def measure(nbytes: int, threads: int, frames: int, fresh: bool = False) -> dict[str, list[float]]:
    """Per method, ``frames`` timings in ms of writing ``nbytes`` with ``threads`` threads, into
    one buffer faulted in beforehand, or with ``fresh`` into a new mapping each time (module doc)."""
    buf = np.ones(nbytes, np.uint8)  # faulted in
    methods = {"numpy fill": _numpy_fill}
    if (fill := _stream_fill()) is not None:
        methods["persp stream_fill"] = fill
    out = {}
    for name, fn in methods.items():
        fn(buf, threads)  # warm-up
        times = []
        for _ in range(frames):
            t0 = time.perf_counter()
            target = np.empty(nbytes, np.uint8) if fresh else buf
            fn(target, threads)
            times.append(1e3 * (time.perf_counter() - t0))
            del target
        out[name] = times
    return out


def best(results: dict[str, list[float]]) -> tuple[str, float]:
    """The method with the lowest median and that median (ms)."""
    name = min(results, key=lambda k: median(results[k]))
    return name, median(results[name])
