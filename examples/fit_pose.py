"""Recover the rotation of a loaded mesh from one target image, on the CPU, with persp.torch.

A mesh is loaded with ``persp.load_mesh`` (any OBJ, PLY, STL or glTF; by default a torus written
to a temporary OBJ), coloured by its object-space position so that every pose looks different,
and rendered at an unknown rotation. Starting from a rotation tens of degrees away, Adam on a
quaternion through ``rasterize -> interpolate -> antialias`` finds it again; prints the angle
to the true rotation as it goes.

    python examples/fit_pose.py --mesh model.obj --resolution 128
    python examples/fit_pose.py --quick            # the form the tests run
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np
import torch

import persp
import persp.torch as dr


def torus_obj(path: Path, n_major: int = 24, n_minor: int = 12) -> Path:
    """Write a torus (radius 1, tube 0.35, lying in the xz plane) as an OBJ file."""
    u, v = np.meshgrid(np.arange(n_major) * 2 * np.pi / n_major, np.arange(n_minor) * 2 * np.pi / n_minor, indexing="ij")
    r = 1 + 0.35 * np.cos(v)
    points = np.stack([r * np.cos(u), 0.35 * np.sin(v), r * np.sin(u)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a, b = i * n_minor + j, ((i + 1) % n_major) * n_minor + j
    c, d = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor, i * n_minor + (j + 1) % n_minor
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in points] + [f"f {p + 1} {q + 1} {s + 1}" for p, q, s in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def quaternion_matrix(q: torch.Tensor) -> torch.Tensor:
    """The rotation of the (normalised) quaternion q = (w, x, y, z), differentiable."""
    w, x, y, z = q / q.norm()
    return torch.stack(
        [
            torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
            torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
            torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]),
        ]
    )


def angle_degrees(q1: torch.Tensor, q2: torch.Tensor) -> float:
    """The angle of the rotation between two quaternions, in degrees."""
    dot = float(torch.abs(torch.dot(q1 / q1.norm(), q2 / q2.norm())).clamp(max=1.0))
    return float(np.degrees(2 * np.arccos(dot)))


def fit(
    mesh_path: Optional[str] = None, resolution: int = 64, iterations: int = 200, start_degrees: float = 40.0, seed: int = 0, verbose: bool = True
) -> dict:
    """Recover a random rotation from ``start_degrees`` away; returns the angle error per
    iteration and at the end."""
    with tempfile.TemporaryDirectory() as tmp:
        mesh = persp.load_mesh(mesh_path or torus_obj(Path(tmp) / "torus.obj"))
    points = np.asarray(mesh.positions, np.float32)
    points = (points - points.mean(0)) / np.abs(points - points.mean(0)).max()
    pos = torch.from_numpy(points)
    tri = torch.from_numpy(np.asarray(mesh.triangles, np.int32))
    color = (pos - pos.min(0).values) / (pos.max(0).values - pos.min(0).values)  # object-space position as colour
    camera = torch.tensor(persp.Camera.look_at(eye=(0, 0, 3.5), target=(0, 0, 0), fov=45.0, near=1.0, far=6.0).clip_from_world((resolution,) * 2), dtype=torch.float32)
    glctx = dr.RasterizeCPUContext()

    def render(q: torch.Tensor) -> torch.Tensor:
        world = pos @ quaternion_matrix(q).T
        clip = (torch.cat([world, torch.ones_like(world[:, :1])], 1) @ camera.T)[None]
        rast, _ = dr.rasterize(glctx, clip, tri, (resolution, resolution))
        out, _ = dr.interpolate(color[None], rast, tri)
        return dr.antialias(out, rast, clip, tri)

    rng = np.random.default_rng(seed)
    q_true = torch.tensor(rng.standard_normal(4), dtype=torch.float32)
    q_true /= q_true.norm()
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    half = np.radians(start_degrees) / 2
    offset = torch.tensor([np.cos(half), *(np.sin(half) * axis)], dtype=torch.float32)
    w1, v1, w2, v2 = offset[0], offset[1:], q_true[0], q_true[1:]
    q = torch.cat([(w1 * w2 - v1 @ v2)[None], w1 * v2 + w2 * v1 + torch.linalg.cross(v1, v2)]).requires_grad_()  # offset * q_true
    with torch.no_grad():
        target = render(q_true)
    optimizer = torch.optim.Adam([q], lr=0.02)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, iterations)
    errors = [angle_degrees(q.detach(), q_true)]
    start = time.perf_counter()
    for it in range(iterations):
        loss = torch.mean((render(q) - target) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
        errors.append(angle_degrees(q.detach(), q_true))
        if verbose and (it % 25 == 0 or it == iterations - 1):
            print(f"iter {it:4d}  loss {loss.item():.6f}  rotation error {errors[-1]:.3f} degrees")
    seconds = time.perf_counter() - start
    if verbose:
        print(f"{len(points)} vertices, {resolution}x{resolution}, {iterations} iterations in {seconds:.1f} s: "
              f"rotation error {errors[0]:.2f} -> {errors[-1]:.3f} degrees")
    return dict(errors=errors, error=errors[-1], seconds=seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", help="a mesh file (default: a generated torus)")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--start-degrees", type=float, default=40.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="64x64, 100 iterations (the test's form)")
    args = parser.parse_args()
    if args.quick:
        args.resolution, args.iterations = 64, 100
    fit(args.mesh, args.resolution, args.iterations, args.start_degrees, args.seed)


if __name__ == "__main__":
    main()
