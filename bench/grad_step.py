"""One optimisation step's cost: forward (rasterize, interpolate of 3 channels, antialias) against
forward + backward (antialias_backward, interpolate_backward, rasterize_backward), on the bench
scenes (issue 14's target: the step at most 3x the forward alone), and the backward's extra
peak memory against the G-buffer's size.

    python bench/grad_step.py [--scenes S2,S3] [--threads 1,2] [--rounds 5]

with the python of an environment persp is installed in. The two are timed alternately, round by
round, so that a change in the machine's speed hits both; the table gives medians and the
ratio of the medians. Memory is the peak resident size of a child process running one forward,
and of one step, each beyond the resident size before it (Linux's ``VmHWM``, reset between).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import persp  # noqa: E402
import scenes  # noqa: E402


def colors_of(scene: scenes.Scene) -> np.ndarray:
    """Three channels per vertex, smooth and seeded (the attribute being learned)."""
    rng = np.random.default_rng(0)
    return rng.uniform(0, 1, (len(scene.pos), 3)).astype(np.float32)


def forward(scene, attr, threads):
    frags = persp.rasterize(scene.pos, scene.tri, scene.res, scene.cull, threads=threads)
    color = persp.interpolate(attr, frags, scene.tri, threads=threads)
    image = persp.antialias(color, frags, scene.pos, scene.tri, TOPOLOGY[scene.name], threads=threads)
    return frags, color, image


def step(scene, attr, threads):
    frags, color, image = forward(scene, attr, threads)
    grad_image = image  # the gradient of 0.5 * |image|^2
    grad_color, grad_pos = persp.antialias_backward(grad_image, color, frags, scene.pos, scene.tri, TOPOLOGY[scene.name], threads=threads)
    g = persp.interpolate_backward(grad_color, frags, attr, scene.tri, threads=threads)
    grad_pos = grad_pos + persp.rasterize_backward(frags, scene.pos, scene.tri, grad_bary=g.grad_bary, threads=threads)
    return grad_pos, g.grad_attr


TOPOLOGY: dict = {}


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1e3


def status_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(field + ":"))


def memory_child(name: str, threads: int) -> None:
    """Peak resident memory of a forward, and of a whole step, each beyond the resident size
    before it (Linux: the peak is reset through /proc/self/clear_refs between the two)."""
    scene = scenes.build(name)
    attr = colors_of(scene)
    TOPOLOGY[name] = persp.Topology(scene.tri)
    peaks = []
    for run in (forward, step):
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        base = status_kb("VmRSS")
        run(scene, attr, threads)
        peaks.append((status_kb("VmHWM") - base) / 1024.0)
    print(*peaks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="S2,S3")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--memory-child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(args.memory_child[0], int(args.memory_child[1]))
        return
    load = os.getloadavg()[0]
    print(f"| scene | threads | forward ms | forward + backward ms | ratio | forward peak MB | step peak MB | G-buffer MB | load {load:.1f} |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in scenes.select(args.scenes):
        scene = scenes.build(name)
        attr = colors_of(scene)
        TOPOLOGY[name] = persp.Topology(scene.tri)
        gbuffer_mb = scene.res[0] * scene.res[1] * 24 / 2**20
        for threads in (int(t) for t in args.threads.split(",")):
            step(scene, attr, threads)  # warm the pools and caches
            fwd, both = [], []
            for _ in range(args.rounds):
                fwd.append(timed(lambda: forward(scene, attr, threads)))
                both.append(timed(lambda: step(scene, attr, threads)))
            peaks = subprocess.run(
                [sys.executable, __file__, "--memory-child", name, str(threads)], check=True, capture_output=True, text=True
            ).stdout.split()
            f, b = statistics.median(fwd), statistics.median(both)
            fwd_mb, step_mb = (float(x) for x in peaks)
            print(f"| {name} | {threads} | {f:.1f} | {b:.1f} | {b / f:.2f} | {fwd_mb:.0f} | {step_mb:.0f} | {gbuffer_mb:.0f} | |", flush=True)


if __name__ == "__main__":
    main()
