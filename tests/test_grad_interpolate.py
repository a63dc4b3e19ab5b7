"""persp.interpolate_backward: adjoint identities against a float64 numpy forward, and the
derivative path against central differences of the independent ray cast.

``interpolate`` is linear in the attributes and (perspective, flat) in the barycentrics, so for
random directions d, ``<grad_out, F(d)> = <grad_attr, d>`` (and the same for the barycentrics),
with F written here in numpy from the fragments' barycentrics, and F checked against persp's
forward within float32 rounding. Affine weights are not linear in the barycentrics: their
gradient is checked against central differences of the numpy formula.
"""

import numpy as np
import pytest

import persp
from test_grad_rasterize import central_differences, fixed_cast, soup, worst_relative_error

ADJOINT = 1e-12


def forward(attr, frags, tri, bary=None):
    """perspective interpolation in float64 from the fragments' (or given) barycentrics."""
    tid = frags.tri_id
    bary = frags.bary.astype(np.float64) if bary is None else bary
    out = np.einsum("hwk,hwkc->hwc", bary, attr[tri[np.maximum(tid, 0)]])
    out[tid < 0] = 0
    return out


def scene(seed=1, count=30, size=0.35, resolution=(40, 44)):
    pos, tri = soup(count, seed, size)
    return pos, tri, persp.rasterize(pos, tri, resolution)


def test_perspective_adjoint_identities(record_error):
    pos, tri, frags = scene()
    rng = np.random.default_rng(2)
    attr = rng.standard_normal((len(pos), 3))
    g = rng.standard_normal(frags.bary.shape[:2] + (3,))
    assert np.allclose(forward(attr, frags, tri), persp.interpolate(attr.astype(np.float32), frags, tri), atol=1e-5)
    out = persp.interpolate_backward(g, frags, attr, tri)
    assert out.grad_attr.dtype == np.float64 and out.grad_dbary_dx is None
    d = rng.standard_normal(attr.shape)
    lhs, rhs = np.sum(g * forward(d, frags, tri)), np.sum(out.grad_attr * d)
    assert abs(lhs - rhs) <= ADJOINT * np.sum(np.abs(g * forward(np.abs(d), frags, tri))), (lhs, rhs)
    db = rng.standard_normal(frags.bary.shape)
    f_db = np.einsum("hwk,hwkc->hwc", db, attr[tri[np.maximum(frags.tri_id, 0)]])
    f_db[frags.tri_id < 0] = 0
    lhs, rhs = np.sum(g * f_db), np.sum(out.grad_bary * db)
    assert abs(lhs - rhs) <= ADJOINT * np.abs(g * f_db).sum() + 1e-300, (lhs, rhs)
    assert np.all(out.grad_bary[frags.tri_id < 0] == 0)
    record_error("interpolate_backward adjoint", rel=abs(lhs - rhs) / np.abs(lhs))


def test_derivative_path_against_the_ray_cast(record_error):
    pos, tri, frags = scene(3)
    rng = np.random.default_rng(4)
    attr = rng.standard_normal((len(pos), 2))
    shape = frags.bary.shape[:2] + (2,)
    g, gdx, gdy = rng.standard_normal(shape), rng.standard_normal(shape), rng.standard_normal(shape)
    out = persp.interpolate_backward(g, frags, attr, tri, grad_d_dx=gdx, grad_d_dy=gdy)
    p, b, _, _, dbx, dby = fixed_cast(pos.astype(np.float64), tri, frags.tri_id)
    corners = tri[frags.tri_id.ravel()[p]]
    # The forward's derivatives agree with the ray cast's.
    _, d_dx, d_dy = persp.interpolate(attr, frags, tri, derivatives=True)
    ref_dx = np.einsum("pk,pkc->pc", dbx, attr[corners])
    assert np.allclose(d_dx.reshape(-1, 2)[p], ref_dx, rtol=1e-4, atol=1e-5 * np.abs(ref_dx).max())
    # Adjoint of attr -> (values, d_dx, d_dy), with the ray cast's weights and derivatives.
    d = rng.standard_normal(attr.shape)
    flat = lambda a: a.reshape(-1, 2)[p]  # noqa: E731
    terms = [flat(g) * np.einsum("pk,pkc->pc", b, d[corners]), flat(gdx) * np.einsum("pk,pkc->pc", dbx, d[corners]),
             flat(gdy) * np.einsum("pk,pkc->pc", dby, d[corners])]
    lhs, rhs = sum(t.sum() for t in terms), np.sum(out.grad_attr * d)
    scale = sum(np.abs(t).sum() for t in terms)
    assert abs(lhs - rhs) <= 1e-6 * scale, (lhs, rhs)
    # grad_dbary_dx = A . g_dx per corner.
    want = np.einsum("pkc,pc->pk", attr[corners], flat(gdx))
    assert np.allclose(out.grad_dbary_dx.reshape(-1, 3)[p], want, rtol=1e-12, atol=1e-12)
    record_error("interpolate_backward derivatives", rel=abs(lhs - rhs) / scale)


def test_level_of_detail_loss_reaches_the_mesh(record_error):
    """values and derivatives -> loss, through interpolate_backward then rasterize_backward,
    against central differences of the ray-cast pipeline in pos."""
    pos32, tri, frags = scene(5, count=8, size=0.5, resolution=(28, 30))
    rng = np.random.default_rng(6)
    attr = rng.standard_normal((len(pos32), 2))
    shape = frags.bary.shape[:2] + (2,)
    g, gdx, gdy = rng.standard_normal(shape), rng.standard_normal(shape), rng.standard_normal(shape)
    ig = persp.interpolate_backward(g, frags, attr, tri, grad_d_dx=gdx, grad_d_dy=gdy)
    got = persp.rasterize_backward(frags, pos32, tri, grad_bary=ig.grad_bary, grad_dbary_dx=ig.grad_dbary_dx, grad_dbary_dy=ig.grad_dbary_dy)

    def loss(q):
        p, b, _, _, dbx, dby = fixed_cast(q, tri, frags.tri_id)
        a = attr[tri[frags.tri_id.ravel()[p]]]
        flat = lambda x: x.reshape(-1, 2)[p]  # noqa: E731
        return sum(np.sum(flat(u) * np.einsum("pk,pkc->pc", wts, a)) for u, wts in ((g, b), (gdx, dbx), (gdy, dby)))

    fd = central_differences(loss, pos32.astype(np.float64))
    err = worst_relative_error(got, fd)
    record_error("interpolate+rasterize backward (LOD path)", grad_rel=err)
    assert err < 1e-5, err


def test_flat_mode():
    pos, tri, frags = scene(7)
    rng = np.random.default_rng(8)
    attr = rng.standard_normal((len(pos), 2))
    g = rng.standard_normal(frags.bary.shape[:2] + (2,))
    out = persp.interpolate_backward(g, frags, attr, tri, "flat", grad_d_dx=g)
    want = np.zeros_like(attr)
    covered = frags.tri_id >= 0
    np.add.at(want, tri[frags.tri_id[covered], 0], g[covered])
    assert np.allclose(out.grad_attr, want, rtol=1e-13, atol=1e-13)
    assert np.all(out.grad_bary == 0) and np.all(out.grad_dbary_dx == 0)


def test_affine_mode_unclipped():
    pos, tri, frags = scene(9, count=6)
    rng = np.random.default_rng(10)
    attr = rng.standard_normal((len(pos), 2))
    g = rng.standard_normal(frags.bary.shape[:2] + (2,))
    out = persp.interpolate_backward(g, frags, attr, tri, "affine")
    w = pos[:, 3].astype(np.float64)[tri[np.maximum(frags.tri_id, 0)]]

    def affine(bary, a):
        bw = bary * w
        with np.errstate(invalid="ignore"):  # 0 / 0 on empty pixels, zeroed below
            lam = bw / bw.sum(-1, keepdims=True)
        out = np.einsum("hwk,hwkc->hwc", lam, a[tri[np.maximum(frags.tri_id, 0)]])
        out[frags.tri_id < 0] = 0
        return out

    b = frags.bary.astype(np.float64)
    assert np.allclose(affine(b, attr), persp.interpolate(attr, frags, tri, "affine"), atol=1e-5)
    d = rng.standard_normal(attr.shape)
    assert np.isclose(np.sum(g * affine(b, d)), np.sum(out.grad_attr * d), rtol=1e-11)
    # grad_bary: directional central differences of the nonlinear map bary -> values.
    db = rng.standard_normal(b.shape)
    h = 1e-6
    fd = (np.sum(g * affine(b + h * db, attr)) - np.sum(g * affine(b - h * db, attr))) / (2 * h)
    assert np.isclose(np.sum(out.grad_bary * db), fd, rtol=1e-7)


def test_affine_mode_refuses_clipped_triangles_and_derivatives():
    pos = np.array([[-2, -1, -3, -1], [2, -1, -1, 1], [0.3, 0.6, 4, 5]], np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, (16, 16))
    g = np.ones((16, 16, 1))
    with pytest.raises(NotImplementedError, match="clipped"):
        persp.interpolate_backward(g, frags, np.ones((3, 1)), tri, "affine")
    pos2, tri2, frags2 = scene(11, count=3)
    g2 = np.ones(frags2.bary.shape[:2] + (1,))
    with pytest.raises(NotImplementedError, match="affine"):
        persp.interpolate_backward(g2, frags2, np.ones((len(pos2), 1)), tri2, "affine", grad_d_dx=g2)


def test_dtypes_threads_shapes_and_errors():
    pos, tri, frags = scene(12)
    rng = np.random.default_rng(13)
    attr = rng.standard_normal((len(pos), 3)).astype(np.float32)
    g = rng.standard_normal(frags.bary.shape[:2] + (3,)).astype(np.float32)
    out = persp.interpolate_backward(g, frags, attr, tri, grad_d_dx=g, threads=1)
    assert out.grad_attr.dtype == np.float32 and out.grad_bary.dtype == np.float32 and out.grad_dbary_dy is None
    assert persp.interpolate_backward(g.astype(np.float64), frags, attr, tri).grad_attr.dtype == np.float64
    ref = persp.interpolate_backward(g, frags, attr.astype(np.float64), tri, grad_d_dy=g, threads=1)
    for t in (2, 3):
        again = persp.interpolate_backward(g, frags, attr.astype(np.float64), tri, grad_d_dy=g, threads=t)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(ref, again) if a is not None)
    one = persp.interpolate_backward(g[..., 0], frags, attr[:, 0], tri)
    assert one.grad_attr.shape == (len(pos),)
    assert np.allclose(one.grad_attr, persp.interpolate_backward(g[..., :1], frags, attr[:, :1], tri).grad_attr[:, 0])
    with pytest.raises(ValueError, match="grad_out"):
        persp.interpolate_backward(g[:, :-1], frags, attr, tri)
    with pytest.raises(ValueError, match="grad_d_dx"):
        persp.interpolate_backward(g, frags, attr, tri, grad_d_dx=g[..., :2])
    small = persp.rasterize(pos, tri, (8, 8))
    with pytest.raises(ValueError, match="grad_out"):
        persp.interpolate_backward(g, small, attr, tri)
    with pytest.raises(ValueError, match="tri"):
        persp.interpolate_backward(g, frags, attr, tri[:-1])
    with pytest.raises(ValueError, match="mode"):
        persp.interpolate_backward(g, frags, attr, tri, "cubic")
    # NaN upstream: propagates from covered pixels, ignored on empty ones.
    bad = g.astype(np.float64)
    bad[frags.tri_id < 0] = np.nan
    assert np.isfinite(persp.interpolate_backward(bad, frags, attr, tri).grad_attr).all()
    bad[tuple(np.argwhere(frags.tri_id == 0)[0])] = np.nan
    grad = persp.interpolate_backward(bad, frags, attr, tri).grad_attr
    assert np.isnan(grad[tri[0]]).all() and np.isfinite(np.delete(grad, tri[0], axis=0)).all()
