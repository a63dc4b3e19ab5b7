"""Image quality of the texture filters against an analytic ground truth.

The scene: a camera 1 unit above an infinite-looking checkerboard ground (cells of 0.5 units, out to
2000 units, so it is seen at grazing angles down to ~0.03 degrees). The reference is computed
here in float64 without persp: 16 x 16 rays per pixel on a regular grid, each intersected with
the plane analytically and given the exact (infinitely sharp) checker value, then averaged (a box
filter over the pixel). persp renders the same plane (two triangles), interpolates the texture
coordinates with their analytic derivatives, and samples a checker texture (32 texels a cell,
whose texel edges fall exactly on the cell edges) with each filter.

Figures (printed):
- RMSE over the pixels wholly covered by the plane;
- aliasing energy: the mean squared error over the pixels where the checker's fundamental
  frequency is above the pixel grid's Nyquist rate (a cell spans less than a pixel along the
  footprint's major axis, measured here from the analytic ray-plane map). The image cannot show
  the pattern there, so all that differs from the reference is above-Nyquist energy folded back;
- the energy of the error spectrum above 0.25 cycles/pixel (over the rows wholly on the plane).

Each better filter (nearest < bilinear < trilinear < anisotropic) must lower all three.
"""

import numpy as np
import pytest

import persp

H, W = 160, 320
FOCAL = 1 / np.tan(np.radians(30.0) / 2)  # 30 degrees vertical field of view
ASPECT = W / H
NEAR, FAR = 0.1, 5000.0
CELL = 0.5  # checker cell, world units
TEXELS_PER_CELL = 32
GROUND_Y = -1.0  # camera at the origin looking down -z
HALF_X, Z_NEAR, Z_FAR = 3000.0, -1.0, -2000.0
SUPERSAMPLE = 16
FILTERS = ["nearest", "bilinear", "trilinear", "anisotropic"]


def clip(p):
    x, y, z = p
    return [FOCAL / ASPECT * x, FOCAL * y, (FAR + NEAR) / (NEAR - FAR) * z + 2 * FAR * NEAR / (NEAR - FAR), -z]


def ground_hit(col, row):
    """World (x, z) where the ray through continuous pixel position (col, row) meets the ground,
    and whether it does within the plane's extent."""
    ndc_x = 2 * col / W - 1
    ndc_y = 1 - 2 * row / H
    dx, dy = ndc_x * ASPECT / FOCAL, ndc_y / FOCAL
    down = dy < 0
    t = np.where(down, GROUND_Y / np.where(down, dy, -1.0), 0.0)
    x, z = t * dx, -t
    return x, z, down & (z < Z_NEAR) & (z > Z_FAR) & (np.abs(x) < HALF_X)


def reference():
    """16 x 16 supersampled, box-filtered float64 image, and the mask of wholly covered pixels."""
    offsets = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE
    cols = (np.arange(W)[:, None] + offsets[None, :]).reshape(1, -1)
    image, full = np.zeros((H, W)), np.zeros((H, W), bool)
    for r in range(H):
        rows = (r + offsets)[:, None]
        x, z, hit = ground_hit(cols, rows)
        value = np.where(hit, (np.floor(x / CELL) + np.floor(z / CELL)) % 2, 0.0)
        image[r] = value.reshape(SUPERSAMPLE, W, SUPERSAMPLE).mean(axis=(0, 2))
        full[r] = hit.reshape(SUPERSAMPLE, W, SUPERSAMPLE).all(axis=(0, 2))
    return image, full


def above_nyquist():
    """Pixels whose footprint spans more than one cell along its major axis (analytic)."""
    col, row = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    lengths = []
    for dc, dr in ((0.5, 0.0), (0.0, 0.5)):
        x1, z1, _ = ground_hit(col + dc, row + dr)
        x0, z0, _ = ground_hit(col - dc, row - dr)
        lengths.append(np.hypot(x1 - x0, z1 - z0) / CELL)
    return np.maximum(*lengths) > 1.0


def render(filt):
    world = np.array([[-HALF_X, GROUND_Y, Z_NEAR], [HALF_X, GROUND_Y, Z_NEAR], [HALF_X, GROUND_Y, Z_FAR], [-HALF_X, GROUND_Y, Z_FAR]])
    pos = np.array([clip(p) for p in world], np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    uv_vertex = world[:, [0, 2]] / (2 * CELL)  # one texture tile is 2 x 2 cells
    frags = persp.rasterize(pos, tri, (H, W))
    uv, uv_dx, uv_dy = persp.interpolate(uv_vertex, frags, tri, derivatives=True)
    cells = np.arange(2 * TEXELS_PER_CELL) // TEXELS_PER_CELL
    checker = ((cells[:, None] + cells[None, :]) % 2).astype(np.float32)
    return persp.texture(persp.Texture(checker), uv, uv_dx, uv_dy, filter=filt)[..., 0]


@pytest.fixture(scope="module")
def figures():
    ref, full = reference()
    alias_region = full & above_nyquist()
    band = np.where(full.all(axis=1))[0]
    fy = np.fft.fftfreq(len(band))[:, None]
    fx = np.fft.fftfreq(W)[None, :]
    high = np.hypot(fx, fy) > 0.25
    out = {}
    for filt in FILTERS:
        err = render(filt) - ref
        spectrum = np.abs(np.fft.fft2(err[band])) ** 2 / err[band].size ** 2
        out[filt] = (
            np.sqrt(np.mean(err[full] ** 2)),
            np.mean(err[alias_region] ** 2),
            spectrum[high].sum(),
        )
    return out, full.sum(), alias_region.sum()


def test_each_better_filter_lowers_error_and_aliasing(figures, capsys):
    out, n_full, n_alias = figures
    with capsys.disabled():
        print(f"\ncheckerboard at grazing angles, {W}x{H}, reference 16x16 supersampled f64")
        print(f"  {n_full} pixels on the plane, {n_alias} with the checker above Nyquist")
        print(f"  {'filter':12s} {'RMSE':>8s} {'aliasing':>10s} {'err >0.25 c/px':>15s}")
        for filt in FILTERS:
            rmse, alias, high = out[filt]
            print(f"  {filt:12s} {rmse:8.4f} {alias:10.5f} {high:15.6f}")
    assert n_alias > 1000, "the scene must reach well beyond Nyquist"
    for worse, better in zip(FILTERS, FILTERS[1:]):
        for k, name in enumerate(["RMSE", "aliasing energy", "high-frequency error"]):
            assert out[better][k] < out[worse][k], f"{better} should have less {name} than {worse}: {out[better][k]} vs {out[worse][k]}"


def test_anisotropic_is_close_to_the_supersampled_truth(figures):
    out, _, _ = figures
    assert out["anisotropic"][0] < 0.06
    assert out["trilinear"][0] > 2 * out["anisotropic"][0]
