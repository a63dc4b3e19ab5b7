"""persp.interpolate(..., derivatives=True) against float64 central differences of the exact
ray-cast attribute, computed here in numpy without persp.

Reference: at NDC (X, Y) the ray through the pixel meets triangle (v0, v1, v2) at weights mu
solving  sum mu_i (x_i - X w_i) = 0,  sum mu_i (y_i - Y w_i) = 0,  sum mu_i = 1  (clip space);
the attribute there is sum mu_i a_i. d/dx: central difference over +-h pixel columns; d/dy: over
+-h pixel rows, i.e. *downward* (NDC y decreases), h = 1e-3 pixel.

Bar: |persp - reference| <= 1e-5 * max(|reference|, 1e-3 * max |reference| over the image),
on pixels 0.01 pixel inside their triangle (both offsets must hit the same triangle).
"""

import numpy as np
import pytest

import persp

H_PX = 1e-3
TOL = 1e-5


def project(p, aspect, near=0.5, far=100.0):
    f = 1 / np.tan(np.radians(30.0))
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack([f / aspect * x, f * y, (far + near) / (near - far) * z + 2 * far * near / (near - far), -z], -1)


def ray_weights(corners, X, Y):
    """mu (..., 3) for corners (..., 3, 4) at NDC X, Y (...)."""
    x, y, w = corners[..., 0], corners[..., 1], corners[..., 3]
    m = np.stack([x - X[..., None] * w, y - Y[..., None] * w, np.ones_like(x)], -2)
    rhs = np.zeros(m.shape[:-1])
    rhs[..., 2] = 1.0
    return np.linalg.solve(m, rhs[..., None])[..., 0]


def reference(pos, tri, attr, frags):
    h, w = frags.resolution
    rows, cols = np.nonzero(frags.tri_id >= 0)
    t = frags.tri_id[rows, cols]
    corners = pos.astype(np.float64)[tri[t]]  # (P, 3, 4)
    a = attr.astype(np.float64)[tri[t]]  # (P, 3, C)
    X = 2 * (cols + 0.5) / w - 1
    Y = 1 - 2 * (rows + 0.5) / h
    inside = np.ones(len(t), bool)
    for ox, oy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        mu = ray_weights(corners, X + ox * 2e-2 / w, Y + oy * 2e-2 / h)
        inside &= (mu >= 0).all(-1)
    value = lambda ox, oy: np.einsum("pk,pkc->pc", ray_weights(corners, X + ox, Y + oy), a)
    dx = (value(2 * H_PX / w, 0) - value(-2 * H_PX / w, 0)) / (2 * H_PX)
    dy = (value(0, -2 * H_PX / h) - value(0, 2 * H_PX / h)) / (2 * H_PX)  # +1 row: NDC y - 2/H
    return rows[inside], cols[inside], dx[inside], dy[inside]


def relative_error(got, want):
    scale = max(np.abs(want).max(), 1e-300)
    return (np.abs(got - want) / np.maximum(np.abs(want), 1e-3 * scale)).max()


def check(pos, tri, attr, res):
    frags = persp.rasterize(pos, tri, res)
    values, d_dx, d_dy = persp.interpolate(attr, frags, tri, derivatives=True)
    assert np.array_equal(values, persp.interpolate(attr, frags, tri)), "values must not change"
    rows, cols, dx, dy = reference(pos, tri, attr, frags)
    err = max(relative_error(d_dx[rows, cols], dx), relative_error(d_dy[rows, cols], dy))
    return len(rows), err


@pytest.mark.parametrize("seed", range(3))
def test_random_triangles_match_ray_cast_central_differences(seed):
    rng = np.random.default_rng(seed)
    n = 60
    depth = rng.uniform(1.5, 30, n)
    center = np.stack([rng.uniform(-0.5, 0.5, n) * depth * 1.3, rng.uniform(-0.5, 0.5, n) * depth, -depth], -1)
    corners = center[:, None, :] + rng.uniform(-1, 1, (n, 3, 3)) * (0.3 * depth)[:, None, None]
    pos = project(corners.reshape(-1, 3), 1.3).astype(np.float32)
    tri = np.arange(3 * n).reshape(n, 3)
    attr = rng.uniform(-3, 3, (3 * n, 4)).astype(np.float32)
    compared, err = check(pos, tri, attr, (120, 156))
    print(f"seed {seed}: {compared} pixels, max relative error {err:.2e}")
    assert compared > 5000
    assert err <= TOL


def test_grazing_plane_through_the_near_plane():
    world = np.array([[-40, -1, 6], [40, -1, 6], [0, -1, -90.0]])
    pos = project(world, 1.5).astype(np.float32)
    attr = world[:, [0, 2]].astype(np.float32)  # texture coordinates = ground position
    compared, err = check(pos, np.array([[0, 1, 2]]), attr, (100, 150))
    print(f"ground plane: {compared} pixels, max relative error {err:.2e}")
    assert compared > 5000
    assert err <= TOL


def test_one_channel_shapes_flat_and_sign_convention():
    # A plane tilted away from the camera: u = 0 at the bottom edge, 1 at the top edge.
    pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [4, 4, 0.9, 4], [-4, 4, 0.9, 4]], np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    frags = persp.rasterize(pos, tri, (32, 32))
    u, du_dx, du_dy = persp.interpolate([0.0, 0.0, 1.0, 1.0], frags, tri, derivatives=True)
    assert u.shape == du_dx.shape == du_dy.shape == (32, 32)
    assert (du_dy[frags.tri_id >= 0] < 0).all(), "u falls going down the image: d_dy is per row, downward"
    assert np.abs(du_dx[16, 1:-1]).max() < 1e-6
    _, fx, fy = persp.interpolate([0.0, 0.0, 1.0, 1.0], frags, tri, "flat", derivatives=True)
    assert not fx.any() and not fy.any()
    # Affine derivatives are constant over an unclipped triangle.
    _, ax, ay = persp.interpolate([0.0, 0.0, 1.0, 1.0], frags, tri, "affine", derivatives=True)
    inside = frags.tri_id == 0
    assert np.ptp(ay[inside]) < 1e-6 * np.abs(ay[inside]).max()


def test_derivatives_with_out_fill_it_and_check_its_shape():
    pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 2], [0, 1, 0, 1]], np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, (8, 10))
    attr = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 7.0]], np.float32)
    out = np.full((8, 10, 2), np.nan, np.float32)
    values, d_dx, d_dy = persp.interpolate(attr, frags, tri, out=out, derivatives=True)
    assert values is out
    assert np.array_equal(out, persp.interpolate(attr, frags, tri))
    assert d_dx.shape == d_dy.shape == (8, 10, 2)
    with pytest.raises(ValueError, match="out: expected a float32 array of shape"):
        persp.interpolate(attr, frags, tri, out=np.zeros((8, 10, 3), np.float32), derivatives=True)


def test_derivatives_come_as_a_named_tuple_that_unpacks_as_before():
    pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 2], [0, 1, 0, 1]], np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, (8, 10))
    result = persp.interpolate([0.0, 1.0, 0.5], frags, tri, derivatives=True)
    assert isinstance(result, persp.Interpolated) and isinstance(result, tuple) and len(result) == 3
    values, d_dx, d_dy = result
    assert result.values is values and result.d_dx is d_dx and result.d_dy is d_dy
    assert result._fields == ("values", "d_dx", "d_dy")
    np.testing.assert_array_equal(result.values, persp.interpolate([0.0, 1.0, 0.5], frags, tri))
    assert result.d_dx.shape == result.d_dy.shape == (8, 10)
