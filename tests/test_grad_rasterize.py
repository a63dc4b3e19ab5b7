"""persp.rasterize_backward against float64 central differences of an independent ray cast.

Reference (numpy, not persp): at each covered pixel, with persp's triangle held fixed, the ray
through the pixel center (X, Y) meets the triangle's plane at weights mu solving
``[x_i - X w_i; y_i - Y w_i; 1 1 1] mu = e3``; then ``depth = z.mu / w.mu``, ``w = w.mu``, and the
barycentrics' screen derivatives follow by implicit differentiation of that system,
``d mu / dX = M^-1 (w.mu, 0, 0)``, per +1 column ``* 2/W`` and per +1 row (down) ``* -2/H``.
The loss is a random linear functional of these per-pixel values; its central differences with
respect to every vertex coordinate are compared with persp's gradient.

Bar: max |persp - FD| over a vertex's four coordinates <= 1e-5 * that vertex's gradient norm.
"""

import numpy as np
import pytest

import persp

TOL = 1e-5


def fixed_cast(pos, tri, tri_id):
    """Per covered pixel (flat index ``p``): bary, depth, w, d bary/d col, d bary/d row of the
    pixel's triangle (``tri_id``), from float64 ``pos``."""
    height, width = tri_id.shape
    p = np.flatnonzero(tri_id.ravel() >= 0)
    rows, cols = np.divmod(p, width)
    X = 2.0 * (cols + 0.5) / width - 1.0
    Y = 1.0 - 2.0 * (rows + 0.5) / height
    V = pos[tri[tri_id.ravel()[p]]]  # (P, 3, 4)
    M = np.stack([V[..., 0] - X[:, None] * V[..., 3], V[..., 1] - Y[:, None] * V[..., 3], np.ones_like(V[..., 0])], 1)
    mu = np.linalg.solve(M, np.broadcast_to([0.0, 0.0, 1.0], (len(p), 3))[..., None])[..., 0]
    wmu = np.einsum("pk,pk->p", mu, V[..., 3])
    depth = np.einsum("pk,pk->p", mu, V[..., 2]) / wmu
    e = np.zeros((len(p), 3, 2))
    e[:, 0, 0] = wmu
    e[:, 1, 1] = wmu
    d = np.linalg.solve(M, e)
    return p, mu, depth, wmu, d[..., 0] * 2.0 / width, d[..., 1] * -2.0 / height


def upstream(shape, seed):
    rng = np.random.default_rng(seed)
    h, w = shape
    return {
        "grad_bary": rng.standard_normal((h, w, 3)),
        "grad_depth": rng.standard_normal((h, w)),
        "grad_w": rng.standard_normal((h, w)),
        "grad_dbary_dx": rng.standard_normal((h, w, 3)),
        "grad_dbary_dy": rng.standard_normal((h, w, 3)),
    }


def loss(pos, tri, tri_id, g):
    p, b, depth, w, dx, dy = fixed_cast(pos, tri, tri_id)
    flat = {k: v.reshape(tri_id.size, -1) for k, v in g.items()}
    return (
        np.sum(flat["grad_bary"][p] * b)
        + np.sum(flat["grad_depth"][p, 0] * depth)
        + np.sum(flat["grad_w"][p, 0] * w)
        + np.sum(flat["grad_dbary_dx"][p] * dx)
        + np.sum(flat["grad_dbary_dy"][p] * dy)
    )


def central_differences(f, pos):
    fd = np.zeros_like(pos)
    for v in range(pos.shape[0]):
        for j in range(4):
            step = 1e-6 * max(np.abs(pos[v]).max(), 1e-3)
            plus, minus = pos.copy(), pos.copy()
            plus[v, j] += step
            minus[v, j] -= step
            fd[v, j] = (f(plus) - f(minus)) / (2 * step)
    return fd


def worst_relative_error(got, fd):
    norm = np.linalg.norm(fd, axis=1)
    used = norm > 0
    assert used.any()
    assert np.all(got[~used] == 0)
    return float((np.abs(got - fd).max(axis=1)[used] / norm[used]).max())


def check(pos32, tri, resolution, seed, record_error=None, name=None):
    frags = persp.rasterize(pos32, tri, resolution)
    g = upstream(resolution, seed)
    got = persp.rasterize_backward(frags, pos32, tri, **g)
    assert got.dtype == np.float64 and got.shape == pos32.shape
    pos = pos32.astype(np.float64)
    fd = central_differences(lambda q: loss(q, tri, frags.tri_id, g), pos)
    err = worst_relative_error(got, fd)
    if record_error:
        record_error(name, grad_rel=err)
    assert err < TOL, err
    return frags


def soup(count, seed, size):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-0.8, 0.8, (count, 1, 2))
    xy = centers + size * rng.uniform(-1, 1, (count, 3, 2))
    w = rng.uniform(0.5, 2.5, (count, 3, 1))
    z = rng.uniform(-0.9, 0.9, (count, 3, 1)) * w
    pos = np.concatenate([xy * w, z, w], -1).reshape(-1, 4).astype(np.float32)
    return pos, np.arange(3 * count).reshape(count, 3)


def test_random_soup(record_error):
    pos, tri = soup(20, 1, 0.4)
    check(pos, tri, (36, 40), 2, record_error, "rasterize_backward soup")


def test_near_plane_crossings(record_error):
    # A ground plane from behind the eye to far away, and a triangle with a corner behind the eye.
    pos = np.array(
        [[-2, -1, -3, -1], [2, -1, -1, 1], [0.3, 0.6, 4, 5], [-1.5, 0.5, 0.2, 0.8], [1.0, 0.9, -1.2, -0.7], [0.2, -0.6, 0.5, 1.3]],
        np.float32,
    )
    tri = np.array([[0, 1, 2], [3, 4, 5]])
    frags = check(pos, tri, (32, 32), 3, record_error, "rasterize_backward near plane")
    assert (frags.tri_id == 0).any() and (frags.tri_id == 1).any()


def test_grazing_tiny_and_huge_triangles(record_error):
    pos, tri = soup(6, 5, 0.03)
    extra = np.array(
        [[-0.8, -0.1, 0.1, 1.0], [0.8, 0.1, 0.5, 1.0], [0.0, 0.0, 0.3, 1.001], [-900, -700, 0.5, 2], [1100, -600, 0.7, 3], [-50, 800, 0.9, 1.5]],
        np.float32,
    )
    n = len(pos)
    pos = np.concatenate([pos, extra])
    tri = np.concatenate([tri, [[n, n + 1, n + 2], [n + 3, n + 4, n + 5]]])
    check(pos, tri, (30, 34), 4, record_error, "rasterize_backward grazing/tiny/huge")


def test_float32_and_float64_and_threads():
    pos, tri = soup(60, 6, 0.3)
    frags = persp.rasterize(pos, tri, (64, 48))
    g = upstream((64, 48), 7)
    g64 = persp.rasterize_backward(frags, pos, tri, **g, threads=1)
    assert g64.dtype == np.float64
    for threads in (2, 3):
        assert persp.rasterize_backward(frags, pos, tri, **g, threads=threads).tobytes() == g64.tobytes()
    g32 = {k: v.astype(np.float32) for k, v in g.items()}
    out = persp.rasterize_backward(frags, pos, tri, **g32)
    assert out.dtype == np.float32
    # float64 positions (of float32 values) ask for a float64 gradient.
    assert persp.rasterize_backward(frags, pos.astype(np.float64), tri, **g32).dtype == np.float64
    # The z column moves only through depth.
    no_depth = dict(g, grad_depth=None)
    assert np.all(persp.rasterize_backward(frags, pos, tri, **no_depth)[:, 2] == 0)


def test_bad_arguments_name_themselves():
    pos, tri = soup(4, 8, 0.4)
    frags = persp.rasterize(pos, tri, (16, 16))
    with pytest.raises(ValueError, match="grad_bary"):
        persp.rasterize_backward(frags, pos, tri, grad_bary=np.zeros((16, 15, 3)))
    with pytest.raises(ValueError, match="grad_depth"):
        persp.rasterize_backward(frags, pos, tri, grad_depth=np.zeros((16, 16, 1)))
    other = persp.rasterize(pos, tri, (8, 8))
    with pytest.raises(ValueError, match="grad_w"):
        persp.rasterize_backward(other, pos, tri, grad_w=np.zeros((16, 16)))
    moved = pos.copy()
    moved[2, 0] += 0.1
    with pytest.raises(ValueError, match="pos: vertex 2"):
        persp.rasterize_backward(frags, moved, tri)
    with pytest.raises(ValueError, match="pos"):
        persp.rasterize_backward(frags, pos[:-1], tri)
    with pytest.raises(ValueError, match="tri: triangle 1"):
        persp.rasterize_backward(frags, pos, tri[[0, 2, 1, 3]])
    with pytest.raises(ValueError, match="tri"):
        persp.rasterize_backward(frags, pos, tri[:2])
    with pytest.raises(TypeError, match="frags"):
        persp.rasterize_backward(None, pos, tri)
    lines = persp.rasterize_lines(pos, np.array([[0, 1], [3, 4]]), (16, 16))
    with pytest.raises(ValueError, match="segment or point"):
        persp.rasterize_backward(lines, pos, np.array([[0, 1, 1], [3, 4, 4]]))


def test_non_finite_upstream_gradients_propagate_from_covered_pixels_only():
    pos = np.array([[-1, -1, 0, 1], [0, -1, 0, 1], [-1, 0, 0, 1], [0.5, 0.5, 0, 1], [0.9, 0.5, 0, 1], [0.5, 0.9, 0, 1]], np.float32)
    tri = np.array([[0, 1, 2], [3, 4, 5]])
    frags = persp.rasterize(pos, tri, (16, 16))
    g = np.full((16, 16, 3), 0.5)
    g[frags.tri_id == -1] = np.nan
    clean = persp.rasterize_backward(frags, pos, tri, grad_bary=g)
    assert np.isfinite(clean).all()
    g[np.argwhere(frags.tri_id == 0)[0][0], np.argwhere(frags.tri_id == 0)[0][1]] = [np.inf, 0, 0]
    dirty = persp.rasterize_backward(frags, pos, tri, grad_bary=g)
    assert not np.isfinite(dirty[:3][:, [0, 1, 3]]).any()
    assert np.array_equal(dirty[3:], clean[3:])
