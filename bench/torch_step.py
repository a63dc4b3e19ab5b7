"""One optimisation step (forward + backward) through persp.torch, against the numpy functions.

Scenes: ``fit_cube`` (examples/fit_cube.py's cube, vertex colours) at 512 x 512, and a
100k-triangle torus with vertex colours at 1024 x 1024. A step is ``rasterize -> interpolate ->
antialias -> loss -> backward`` (gradients of the positions and colours). Three ways:

- ``nvdiffrast``: ``persp.torch``'s nvdiffrast layer (``dr.*``, bottom-up rows, ``rast_db``);
- ``nvdiffrast, no rast_db``: the same with ``RasterizeGLContext(output_db=False)`` (nvdiffrast
  always computes ``rast_db`` otherwise; the numpy floor does not);
- ``native``: ``persp.torch.native`` (persp's layout);
- ``numpy``: the same gradients from persp's numpy functions called directly (the floor).

    .venv/bin/python bench/torch_step.py --threads 1,2 --steps 10

Prints median [min-max] ms per step and the overhead of each torch layer over numpy. Run it with
``OMP_WAIT_POLICY=PASSIVE`` too: with the default policy, torch's OpenMP workers spin after each
torch op on the cores persp's threads need (docs/torch.md, "Threads").
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

import persp
import persp.torch as dr
from persp.torch import native

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
import fit_cube  # noqa: E402


def torus(n_major: int, n_minor: int) -> tuple:
    """A torus of 2 * n_major * n_minor triangles, radius 1, tube 0.35."""
    u, v = np.meshgrid(np.arange(n_major) * 2 * np.pi / n_major, np.arange(n_minor) * 2 * np.pi / n_minor, indexing="ij")
    r = 1 + 0.35 * np.cos(v)
    points = np.stack([r * np.cos(u), 0.35 * np.sin(v), r * np.sin(u)], -1).reshape(-1, 3).astype(np.float32) * 0.6
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a, b = i * n_minor + j, ((i + 1) % n_major) * n_minor + j
    c, d = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor, i * n_minor + (j + 1) % n_minor
    tri = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.int32)
    return points, tri


def scene(name: str) -> tuple:
    """(clip-space pos (N, 4) float32, tri, colours (N, 3), resolution)."""
    if name == "fit_cube-512":
        points, tri, res = fit_cube.CUBE_POS, fit_cube.CUBE_TRI, 512
        rotation = fit_cube.random_rotation(np.random.default_rng(1))
    else:
        points, tri = torus(250, 200)  # 100,000 triangles
        res, rotation = 1024, fit_cube.random_rotation(np.random.default_rng(2))
    mvp = fit_cube.clip_matrix(rotation, res).numpy()
    pos = (np.concatenate([points, np.ones((len(points), 1), np.float32)], 1) @ mvp.T).astype(np.float32)
    colors = np.random.default_rng(3).random((len(points), 3)).astype(np.float32)
    return pos, tri, colors, res


def step_nvdiffrast(pos, tri, colors, res, target, glctx, topo):
    p, c = torch.from_numpy(pos)[None].requires_grad_(), torch.from_numpy(colors)[None].requires_grad_()
    t = torch.from_numpy(tri)
    rast, _ = dr.rasterize(glctx, p, t, (res, res))
    out, _ = dr.interpolate(c, rast, t)
    loss = torch.sum((dr.antialias(out, rast, p, t, topology_hash=topo) - target) ** 2)
    loss.backward()
    return p.grad, c.grad


def step_native(pos, tri, colors, res, target, topo):
    p, c = torch.from_numpy(pos).requires_grad_(), torch.from_numpy(colors).requires_grad_()
    t = torch.from_numpy(tri)
    frags = native.rasterize(p, t, (res, res))
    loss = torch.sum((native.antialias(native.interpolate(c, frags, t), frags, p, t, topo) - target) ** 2)
    loss.backward()
    return p.grad, c.grad


def step_numpy(pos, tri, colors, res, target, topo, threads):
    frags = persp.rasterize(pos, tri, (res, res), threads=threads)
    color = persp.interpolate(colors, frags, tri, threads=threads)
    out = persp.antialias(color, frags, pos, tri, topo, threads=threads)
    g_color, g_pos = persp.antialias_backward(2 * (out - target), color, frags, pos, tri, topo, threads=threads)
    g = persp.interpolate_backward(g_color, frags, colors, tri, threads=threads)
    return g_pos + persp.rasterize_backward(frags, pos, tri, g.grad_bary, threads=threads), g.grad_attr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--scenes", default="fit_cube-512,torus100k-1024")
    args = parser.parse_args()
    glctx = dr.RasterizeCPUContext()
    print(f"load average at start: {os.getloadavg()[0]:.2f}; OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '(unset)')}")
    no_db = dr.RasterizeGLContext(output_db=False)
    print("| scene | threads | nvdiffrast layer | nvdiffrast, no rast_db | native layer | numpy | nvdiffrast overhead | no rast_db overhead | native overhead |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        pos, tri, colors, res = scene(name)
        target = np.zeros((res, res, 3), np.float32)
        topo_np = persp.Topology(tri)
        topo_nv = dr.antialias_construct_topology_hash(torch.from_numpy(tri))
        for threads in [int(t) for t in args.threads.split(",")]:
            torch.set_num_threads(threads)
            runs = {
                "nvdiffrast": lambda: step_nvdiffrast(pos, tri, colors, res, torch.from_numpy(target)[None], glctx, topo_nv),
                "no_db": lambda: step_nvdiffrast(pos, tri, colors, res, torch.from_numpy(target)[None], no_db, topo_nv),
                "native": lambda: step_native(pos, tri, colors, res, torch.from_numpy(target), topo_np),
                "numpy": lambda: step_numpy(pos, tri, colors, res, target, topo_np, threads),
            }
            for fn in runs.values():  # warm-up: first calls load and register
                fn()
            times = {k: [] for k in runs}
            for _ in range(args.steps):  # interleaved, so that the machine's drift hits all three alike
                for k, fn in runs.items():
                    start = time.perf_counter()
                    fn()
                    times[k].append(1e3 * (time.perf_counter() - start))
            med = {k: float(np.median(v)) for k, v in times.items()}
            cell = {k: f"{med[k]:.1f} [{min(v):.1f}-{max(v):.1f}]" for k, v in times.items()}
            over = {k: f"{100 * (med[k] / med['numpy'] - 1):+.0f}%" for k in ("nvdiffrast", "no_db", "native")}
            print(f"| {name} | {threads} | {cell['nvdiffrast']} | {cell['no_db']} | {cell['native']} | {cell['numpy']} "
                  f"| {over['nvdiffrast']} | {over['no_db']} | {over['native']} |")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
