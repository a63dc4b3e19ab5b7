"""Per-view cost of rendering one textured mesh many times (issue 16): a 30,720-triangle sphere
with a 2048 x 2048 texture in a GLB (written here with trimesh), at 320 x 240 and 1024 x 1024.

    .venv/bin/python bench/render_views.py [--threads 2] [--views 12]

Cases: "fresh" renders a new ``persp.Mesh`` each call (what every ``persp.render`` call paid
before meshes were prepared: conversion and the mip chain each time); "prepared" renders one
``persp.Mesh`` again and again (the first call prepares it); ``render_views`` renders every
camera in one call; the CLI's ``--orbit`` is timed whole (load, prepare, render, write PNGs).
Medians after the first view. Needs trimesh and pillow (the test extra).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def make_glb(path: str) -> None:
    import trimesh
    from PIL import Image

    mesh = trimesh.creation.uv_sphere(radius=1.0, count=[81, 96])
    rng = np.random.default_rng(0)
    texels = rng.integers(0, 256, (2048, 2048, 3), dtype=np.uint8)
    uv = np.c_[np.arctan2(mesh.vertices[:, 0], mesh.vertices[:, 2]) / (2 * np.pi) + 0.5, mesh.vertices[:, 1] * 0.5 + 0.5]
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(texels))
    mesh.export(path)


def median_ms(times):
    return 1000 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--views", type=int, default=12)
    args = ap.parse_args()
    import persp

    folder = tempfile.mkdtemp()
    glb = os.path.join(folder, "can.glb")
    make_glb(glb)
    mesh = persp.load_mesh(glb)
    print(f"mesh: {len(mesh.triangles)} triangles, texture {mesh.materials[0].texture.shape}; threads {args.threads}")
    for h, w in [(240, 320), (1024, 1024)]:
        cams = persp.Camera.orbit(args.views, mesh, aspect=w / h)
        for shade in ("lambert", "normals"):
            fresh = []
            for cam in cams[:3]:
                m = persp.load_mesh(glb)
                t = time.perf_counter()
                persp.render(m, cam, (h, w), shade, threads=args.threads)
                fresh.append(time.perf_counter() - t)
            m = persp.load_mesh(glb)
            prepared = []
            for cam in cams:
                t = time.perf_counter()
                persp.render(m, cam, (h, w), shade, threads=args.threads)
                prepared.append(time.perf_counter() - t)
            t = time.perf_counter()
            persp.render_views(m, cams, (h, w), shade, threads=args.threads)
            batched = (time.perf_counter() - t) / len(cams)
            print(f"{w}x{h} {shade:8s} fresh {median_ms(fresh):7.1f} ms/view | prepared: first {1000 * prepared[0]:6.1f} ms,"
                  f" then {median_ms(prepared[1:]):6.2f} ms/view | render_views {1000 * batched:6.2f} ms/view")
    out = os.path.join(folder, "o.png")
    cmd = [sys.executable, "-c", "import sys; from persp._persp import cli_main; sys.exit(cli_main(sys.argv[1:]))", "persp", "render", glb, "-o", out,
           "--orbit", str(args.views), "--size", "320x240", "--threads", str(args.threads)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    print(f"persp render --orbit {args.views} --size 320x240: {time.perf_counter() - t:.2f} s in all")


if __name__ == "__main__":
    main()
