"""Throughput of ``persp.dataset.render`` (issue 16): the tests' generated input set (OBJ+MTL
with textures, PLY, STL, GLB; ``tests/dataset_inputs.py``) x 24 views at 320 x 240, every
output as PNG/NPY, with the local engine (1 and 2 worker threads) and on a local Ray instance
(1 and 2 CPUs).

    .venv/bin/python bench/dataset_throughput.py [--copies 4] [--views 24] [--no-ray]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import persp.dataset  # noqa: E402
from dataset_inputs import write_inputs  # noqa: E402


def run(inputs: Path, out: Path, views: int, **engine) -> float:
    t = time.perf_counter()
    s = persp.dataset.render(str(inputs), str(out), views=views, size=(240, 320), progress=False, **engine)
    seconds = time.perf_counter() - t
    return s.done / seconds


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--copies", type=int, default=4)
    ap.add_argument("--views", type=int, default=24)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp())
    inputs = write_inputs(root / "inputs", args.copies)
    meshes = len(persp.dataset.inputs.find_meshes(str(inputs))) - 1
    print(f"{meshes} meshes (+1 broken) x {args.views} views at 320x240, all outputs, png; cores {os.cpu_count()}")
    for workers in (1, 2):
        print(f"local, {workers} worker(s): {run(inputs, root / f'local{workers}', args.views, workers=workers):6.1f} views/s")
    if not args.no_ray:
        import ray

        for cpus in (1, 2):
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
            try:
                rate = run(inputs, root / f"ray{cpus}", args.views, engine="ray")
            finally:
                ray.shutdown()
            print(f"ray, {cpus} CPU(s):        {rate:6.1f} views/s")


if __name__ == "__main__":
    main()
