"""Learn a texture from renders of several views, through mip-mapped ``texture``, on the CPU.

A textured quad (two triangles) is seen from several oblique views, so that the pixels read
different mip levels; the target images are renders of a known texture, and a texture starting
grey is fitted by Adam through ``rasterize -> interpolate (uv and its derivatives) -> texture
("linear-mipmap-linear") -> antialias`` with ``import persp.torch as dr``. The gradient reaches
the base level through the transpose of persp's mip filter. Prints the loss and, at the end, the
image error on the views and the error of the texels.

    python examples/fit_texture.py --resolution 256 --texture-size 128
    python examples/fit_texture.py --quick          # the form the tests run
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import persp
import persp.torch as dr

QUAD_POS = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
QUAD_UV = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
QUAD_TRI = np.array([[0, 1, 2], [0, 2, 3]], np.int32)


def target_texture(size: int) -> np.ndarray:
    """A checker board with colour gradients: detail at every scale, (size, size, 3)."""
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    checker = ((i // max(1, size // 8) + j // max(1, size // 8)) % 2).astype(np.float32)
    return np.stack([0.2 + 0.6 * checker, i / size, j / size], -1).astype(np.float32)


def views(resolution: int, count: int) -> list:
    """World-to-clip matrices of ``count`` views around the quad, tilted 20 to 70 degrees."""
    out = []
    for k in range(count):
        tilt, turn = np.radians(20 + 50 * k / max(1, count - 1)), 2 * np.pi * k / count
        eye = 2.6 * np.array([np.sin(tilt) * np.cos(turn), np.sin(tilt) * np.sin(turn), np.cos(tilt)])
        camera = persp.Camera.look_at(eye=tuple(eye), target=(0, 0, 0), up=(0, 0, 1) if tilt < 0.1 else (0, 1, 0), fov=50.0, near=0.5, far=6.0)
        out.append(torch.tensor(camera.clip_from_world((resolution, resolution)), dtype=torch.float32))
    return out


def fit(resolution: int = 64, texture_size: int = 32, iterations: int = 150, n_views: int = 6, seed: int = 0, verbose: bool = True) -> dict:
    """Fit a grey texture to the views; returns the losses, the image error before and after
    (RMS over the views) and the RMS texel error."""
    glctx = dr.RasterizeCPUContext()
    pos = torch.from_numpy(np.concatenate([QUAD_POS, np.ones((4, 1), np.float32)], 1))
    tri, uv_attr = torch.from_numpy(QUAD_TRI), torch.from_numpy(QUAD_UV)[None]
    truth = torch.from_numpy(target_texture(texture_size))[None]
    tex = torch.full_like(truth, 0.5).requires_grad_()
    cams = views(resolution, n_views)

    def render(texture: torch.Tensor, mvp: torch.Tensor) -> torch.Tensor:
        clip = (pos @ mvp.T)[None]
        rast, rast_db = dr.rasterize(glctx, clip, tri, (resolution, resolution))
        uv, uv_da = dr.interpolate(uv_attr, rast, tri, rast_db, diff_attrs="all")
        color = dr.texture(texture, uv, uv_da, filter_mode="linear-mipmap-linear", boundary_mode="clamp")
        color = torch.where(rast[..., 3:] > 0, color, torch.zeros_like(color))
        return dr.antialias(color, rast, clip, tri)

    with torch.no_grad():
        targets = [render(truth, m) for m in cams]

    def image_error(texture: torch.Tensor) -> float:
        with torch.no_grad():
            return float(torch.sqrt(torch.mean(torch.stack([render(texture, m) - t for m, t in zip(cams, targets)]) ** 2)))

    before = image_error(tex)
    optimizer = torch.optim.Adam([tex], lr=0.05)
    rng = np.random.default_rng(seed)
    losses = []
    start = time.perf_counter()
    for it in range(iterations):
        k = int(rng.integers(n_views))
        loss = torch.mean((render(tex, cams[k]) - targets[k]) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
        if verbose and (it % 25 == 0 or it == iterations - 1):
            print(f"iter {it:4d}  loss {losses[-1]:.6f}")
    seconds = time.perf_counter() - start
    after = image_error(tex)
    texel_error = float(torch.sqrt(torch.mean((tex.detach() - truth) ** 2)))
    if verbose:
        print(f"{n_views} views of {resolution}x{resolution}, texture {texture_size}x{texture_size}, {iterations} iterations in {seconds:.1f} s: "
              f"image RMS error {before:.4f} -> {after:.4f}, texel RMS error {texel_error:.4f}")
    return dict(losses=losses, image_error_before=before, image_error=after, texel_error=texel_error, seconds=seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--texture-size", type=int, default=128)
    parser.add_argument("--iterations", type=int, default=500)
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--quick", action="store_true", help="64x64 views of a 32x32 texture, 150 iterations (the test's form)")
    args = parser.parse_args()
    if args.quick:
        args.resolution, args.texture_size, args.iterations, args.views = 64, 32, 150, 6
    fit(args.resolution, args.texture_size, args.iterations, args.views)


if __name__ == "__main__":
    main()
