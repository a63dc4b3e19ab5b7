"""persp.jax: gradients by ``jax.test_util.check_grads`` (central differences, float64 inputs,
step 1e-3: persp's forward passes compute in float32, see tests/test_torch_grad.py), values and
gradients equal to the numpy functions' under ``jit`` and ``vmap``, float32 and float64."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")

import jax.numpy as jnp  # noqa: E402
from jax.test_util import check_grads  # noqa: E402

import persp  # noqa: E402
import persp.jax as pj  # noqa: E402

RES = (8, 10)
TRI = np.array([[0, 1, 2], [1, 3, 2]], np.int32)
EPS, TOL = 1e-3, dict(atol=2e-3, rtol=1e-2)


@pytest.fixture
def x64():
    before = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", before)


def _coverage(pos):
    return persp.rasterize(np.asarray(pos, np.float32), TRI, RES).tri_id


def _stable_scene():
    """A scene whose coverage no +-EPS step of a coordinate changes (as tests/test_torch_grad.py)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        xy = rng.random((4, 2)) * 1.8 - 0.9
        zw = np.stack([rng.random(4) * 0.6 - 0.3, rng.random(4) * 0.6 + 0.8], 1)
        pos = np.concatenate([xy * zw[:, 1:], zw], 1)
        base = _coverage(pos)
        if (base >= 0).sum() < 25:
            continue
        if all(np.array_equal(_coverage(pos + s * np.eye(16)[i].reshape(4, 4)), base) for i in range(16) for s in (EPS, -EPS)):
            return pos
    raise AssertionError("no stable scene")


POS = _stable_scene()


def test_check_grads_of_every_op(x64):
    pos = jnp.asarray(POS)
    rng = np.random.default_rng(1)
    attr, color = jnp.asarray(rng.random((4, 3))), jnp.asarray(rng.random(RES + (2,)))

    def rasterized(p):
        f = pj.rasterize(p, TRI, RES)
        covered = f.tri_id >= 0
        return f.bary, jnp.where(covered, f.depth, 0), jnp.where(covered, f.w, 0)

    def pipeline(p, a, c):
        f = pj.rasterize(p, TRI, RES)
        return pj.antialias(pj.interpolate(a, f, TRI)[..., :2] * c, f, TRI)

    check_grads(rasterized, (pos,), order=1, modes=("rev",), eps=EPS, **TOL)
    check_grads(pipeline, (pos, attr, color), order=1, modes=("rev",), eps=EPS, **TOL)
    i, j = np.meshgrid(np.arange(4), np.arange(3), indexing="ij")
    uv = jnp.asarray(np.stack([(2 * i + 0.3) / 8, (2 * j + 1.6) / 8], -1))  # away from texel centres
    dx, dy = jnp.full(uv.shape, 0.3) * jnp.array([1.0, 0.3]), jnp.full(uv.shape, 0.05)  # lambda about 1.3
    tex = jnp.asarray(rng.random((8, 8, 3)))
    check_grads(lambda t, u, d: pj.texture(t, u, d, dy, "trilinear", "clamp"), (tex, uv, dx), order=1, modes=("rev",), eps=EPS, **TOL)


def _loss(pos, attr):
    f = pj.rasterize(pos, TRI, RES)
    return (pj.antialias(pj.interpolate(attr, f, TRI), f, TRI) ** 2).sum()


def test_jit_and_vmap_equal_the_numpy_functions():
    attr = np.random.default_rng(2).random((4, 3)).astype(np.float32)
    pos = POS.astype(np.float32)
    # The numpy pipeline and its gradient, by hand.
    frags = persp.rasterize(pos, TRI, RES)
    color = persp.interpolate(attr, frags, TRI)
    out = persp.antialias(color, frags, pos, TRI)
    g_color, g_pos_aa = persp.antialias_backward(2 * out, color, frags, pos, TRI)
    gi = persp.interpolate_backward(g_color, frags, attr, TRI)
    g_pos = g_pos_aa + persp.rasterize_backward(frags, pos, TRI, gi.grad_bary)
    loss, (jg_pos, jg_attr) = jax.jit(jax.value_and_grad(_loss, argnums=(0, 1)))(jnp.asarray(pos), jnp.asarray(attr))
    assert np.isclose(float(loss), float((out.astype(np.float64) ** 2).sum()), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(jg_pos), g_pos, rtol=1e-5, atol=1e-6 * np.abs(g_pos).max())
    np.testing.assert_allclose(np.asarray(jg_attr), gi.grad_attr, rtol=1e-5, atol=1e-6)
    # vmap over a batch of poses: each element as alone.
    batch = jnp.asarray(np.stack([pos, pos * np.array([1.05, 0.95, 1, 1], np.float32)]))
    grads = jax.jit(jax.vmap(jax.grad(_loss), in_axes=(0, None)))(batch, jnp.asarray(attr))
    for b in range(2):
        np.testing.assert_array_equal(np.asarray(grads[b]), np.asarray(jax.grad(_loss)(batch[b], jnp.asarray(attr))))


def test_float32_and_float64_and_determinism(x64):
    attr = np.random.default_rng(3).random((4, 3))
    g64 = jax.grad(_loss)(jnp.asarray(POS), jnp.asarray(attr))
    g32 = jax.grad(_loss)(jnp.asarray(POS, jnp.float32), jnp.asarray(attr, jnp.float32))
    assert g64.dtype == jnp.float64 and g32.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(g32), np.asarray(g64), rtol=1e-3, atol=1e-4 * float(jnp.abs(g64).max()))
    again = jax.grad(_loss)(jnp.asarray(POS), jnp.asarray(attr))
    assert np.asarray(g64).tobytes() == np.asarray(again).tobytes()
