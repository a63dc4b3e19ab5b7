"""Fit a cube's vertex positions and colours to target renders, on the CPU, with persp.torch.

The pipeline of nvdiffrast's cube sample, written for persp: ``rasterize -> interpolate ->
antialias`` through ``import persp.torch as dr``, each step from a random rotation of the cube,
the loss the mean squared difference from the true cube's render (the antialiasing carries the
silhouette gradients to the positions). Prints the loss and the error of the vertex positions,
and at the end the image error on fixed views.

    python examples/fit_cube.py --resolution 256 --iterations 2000
    python examples/fit_cube.py --quick            # the form the tests run

Options: --save-plot / --save-images write the convergence plot and a before | after | target
image (docs/images/fit_cube_*.png were made with --resolution 256 --iterations 600).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import persp
import persp.torch as dr

# The unit cube: 8 corners, 12 triangles (counter-clockwise from outside).
CUBE_POS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], np.float32)
CUBE_TRI = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]],
    np.int32,
)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random 3x3 rotation (a normalised Gaussian quaternion)."""
    w, x, y, z = (q := rng.standard_normal(4)) / np.linalg.norm(q)
    return np.array(
        [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    )


def clip_matrix(rotation: np.ndarray, resolution: int) -> torch.Tensor:
    """World (the rotated cube) to clip space: a camera 3 units away, 45 degrees field of view."""
    model = np.eye(4)
    model[:3, :3] = rotation
    camera = persp.Camera.look_at(eye=(0, 0, 3), target=(0, 0, 0), fov=45.0, near=1.0, far=5.0)
    return torch.tensor(camera.clip_from_world((resolution, resolution)) @ model, dtype=torch.float32)


def render(glctx, mvp, pos, color, tri, resolution):
    """Antialiased vertex-coloured image (1, H, W, 3), rows bottom-up (nvdiffrast's layout)."""
    clip = torch.cat([pos, torch.ones_like(pos[:, :1])], 1) @ mvp.T
    rast, _ = dr.rasterize(glctx, clip[None], tri, (resolution, resolution))
    out, _ = dr.interpolate(color[None], rast, tri)
    return dr.antialias(out, rast, clip[None], tri)


def fit(resolution: int = 16, iterations: int = 300, seed: int = 0, lr: float = 2e-2, log_every: int = 50, verbose: bool = True) -> dict:
    """Fit from a perturbed cube; returns the loss per iteration, the vertex error and the image
    error (RMS over 8 fixed views) before and after."""
    rng = np.random.default_rng(seed)
    glctx = dr.RasterizeCPUContext()
    tri = torch.from_numpy(CUBE_TRI)
    pos_true, col_true = torch.from_numpy(CUBE_POS), torch.from_numpy(rng.random((8, 3)).astype(np.float32))
    pos = (pos_true + torch.from_numpy(rng.uniform(-0.25, 0.25, (8, 3)).astype(np.float32))).requires_grad_()
    col = torch.from_numpy(rng.random((8, 3)).astype(np.float32)).requires_grad_()
    start_pos, start_col = pos.detach().clone(), col.detach().clone()
    views = [clip_matrix(random_rotation(np.random.default_rng(1000 + k)), resolution) for k in range(8)]

    def image_error() -> float:
        with torch.no_grad():
            diffs = [render(glctx, m, pos, col, tri, resolution) - render(glctx, m, pos_true, col_true, tri, resolution) for m in views]
        return float(torch.sqrt(torch.mean(torch.stack(diffs) ** 2)))

    before = image_error()
    optimizer = torch.optim.Adam([pos, col], lr=lr)
    decay = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda i: 0.1 ** (i / iterations))  # to lr / 10 at the end
    losses = []
    start = time.perf_counter()
    for it in range(iterations):
        mvp = clip_matrix(random_rotation(rng), resolution)
        with torch.no_grad():
            target = render(glctx, mvp, pos_true, col_true, tri, resolution)
        loss = torch.mean((render(glctx, mvp, pos, col, tri, resolution) - target) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        decay.step()
        losses.append(loss.item())
        if verbose and (it % log_every == 0 or it == iterations - 1):
            err = float((pos.detach() - pos_true).norm(dim=1).max())
            print(f"iter {it:5d}  loss {losses[-1]:.6f}  max vertex error {err:.4f}")
    seconds = time.perf_counter() - start
    result = dict(
        losses=losses, image_error_before=before, image_error=image_error(), vertex_error=float((pos.detach() - pos_true).norm(dim=1).max()),
        seconds=seconds, pos=pos.detach(), col=col.detach(),
    )
    with torch.no_grad():  # before | after | target, from the first fixed view, rows top-down
        shots = [render(glctx, views[0], p, c, tri, resolution)[0].flip(0) for p, c in ((start_pos, start_col), (pos, col), (pos_true, col_true))]
    result["before_after_target"] = torch.cat(shots, 1).clamp(0, 1).numpy()
    if verbose:
        print(
            f"{resolution}x{resolution}, {iterations} iterations in {seconds:.1f} s: image RMS error {before:.4f} -> {result['image_error']:.4f}, "
            f"max vertex error {result['vertex_error']:.4f}"
        )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="16x16, 300 iterations (the test's form)")
    parser.add_argument("--save-plot", help="write the loss curve to this PNG (needs matplotlib)")
    parser.add_argument("--save-images", help="write before | after | target from one view to this PNG")
    args = parser.parse_args()
    if args.quick:
        args.resolution, args.iterations = 16, 300
    result = fit(args.resolution, args.iterations, args.seed)
    if args.save_images:
        persp.save(args.save_images, result["before_after_target"])
    if args.save_plot:
        import matplotlib.pyplot as plt

        plt.figure(figsize=(5, 3))
        plt.semilogy(result["losses"])
        plt.xlabel("iteration")
        plt.ylabel("image loss (MSE)")
        plt.title(f"fit_cube, {args.resolution}x{args.resolution}, persp.torch on the CPU")
        plt.tight_layout()
        plt.savefig(args.save_plot, dpi=100)


if __name__ == "__main__":
    main()
