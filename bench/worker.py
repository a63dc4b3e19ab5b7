"""The request loop shared by the bench's worker processes (``llvmpipe.py``, ``mitsuba_rays.py``).

Each peer renderer runs in its own process (its own venv, its thread count fixed when it starts)
and answers one JSON request a line on stdin with one JSON line on stdout:

* ``{"op": "frames", "case", "frames", "warmup"}``: ``{"times": {phase: [ms, ...]}, "setup_ms"}``,
  where ``setup_ms`` is the time the case's renderer took to be made (Mitsuba: its BVH), or None;
* ``{"op": "dump", "case", "dir"}``: the last frame's outputs saved as ``<dir>/<case>.<name>.npy``.

A renderer is made per case by ``make(scene)`` and has ``frame() -> {phase: ms}``,
``outputs() -> {name: array}`` and ``release()``.

>>> class R:
...     def __init__(self, scene): self.scene = scene
...     def frame(self): return {"draw": 1.0}
...     def outputs(self): return {}
...     def release(self): pass
>>> Worker(R, quick=True).handle({"op": "frames", "case": "S1-1080", "frames": 2, "warmup": 0})["times"]
{'draw': [1.0, 1.0]}
"""

from __future__ import annotations

import json
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Callable

import numpy as np

import scenes


class Worker:
    """The current case's renderer, made on the first request naming the case."""

    def __init__(self, make: Callable[[scenes.Scene], Any], quick: bool) -> None:
        self.make, self.quick = make, quick
        self.case: str | None = None
        self.renderer: Any = None
        self.setup_ms: float | None = None

    def load(self, name: str) -> Any:
        if self.case != name:
            if self.renderer is not None:
                self.renderer.release()
                self.renderer = None
            scene = scenes.build(name, self.quick)
            t0 = time.perf_counter()
            self.renderer = self.make(scene)
            self.setup_ms, self.case = 1e3 * (time.perf_counter() - t0), name
        return self.renderer

    def handle(self, cmd: dict) -> dict:
        r = self.load(cmd["case"])
        if cmd["op"] == "frames":
            for _ in range(cmd["warmup"]):
                r.frame()
            times = [r.frame() for _ in range(cmd["frames"])]
            return {"times": {k: [t[k] for t in times] for k in times[0]}, "setup_ms": self.setup_ms}
        if cmd["op"] == "dump":
            for key, arr in r.outputs().items():
                np.save(Path(cmd["dir"]) / f"{cmd['case']}.{key}.npy", np.ascontiguousarray(arr))
            return {"ok": True}
        raise ValueError(f"unknown op {cmd['op']!r}")


def serve(worker: Worker, about: str) -> int:
    """Announces ``{"renderer": about}``, then answers requests until stdin closes."""
    print(json.dumps({"renderer": about}), flush=True)
    for line in sys.stdin:
        try:
            reply = worker.handle(json.loads(line))
        except Exception:  # the bench shows it and stops
            reply = {"error": traceback.format_exc()}
        print(json.dumps(reply), flush=True)
    return 0
