"""persp.torch's nvdiffrast layer follows nvdiffrast's conventions, checked on hand-made scenes
against the independent float64 ray cast (tests/oracle.py), and agrees with the native layer
after the documented conversions (row flip, id + 1, u/v = the first two weights, Y up)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import persp  # noqa: E402
import persp.torch as dr  # noqa: E402
from persp.torch import native  # noqa: E402

import oracle  # noqa: E402

GLCTX = dr.RasterizeCPUContext()
# Two triangles at different depths and w (perspective), one partly over the other.
POS = np.array(
    [[-0.9, -0.8, 0.2, 1.0], [1.1, -1.2, 0.5, 1.5], [-0.3, 1.2, -0.1, 1.2], [0.2, -0.6, -0.5, 0.8], [1.4, 0.9, 0.6, 1.6], [-0.5, 0.7, 0.0, 1.1]]
)
TRI = np.array([[0, 1, 2], [3, 4, 5]], np.int32)
RES = (12, 16)


def _nv_centers(height, width, dx=0.0, dy=0.0):
    """NDC of each pixel centre with nvdiffrast's rows (row 0 at the bottom, Y up), shifted by
    (dx, dy) pixels (X right, Y up): written here from nvdiffrast's documentation alone."""
    rows, cols = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    return 2 * (cols + 0.5 + dx) / width - 1, 2 * (rows + 0.5 + dy) / height - 1


def _cast(pos, tri, res, dx=0.0, dy=0.0):
    X, Y = _nv_centers(*res, dx, dy)
    c = oracle.cast(pos, tri, X, Y)
    return c.tri_id.reshape(res), c.bary.reshape(res + (3,)), c.depth.reshape(res)


def _clear(pos, tri, res):
    """Pixels whose triangle is the same 0.01 px around the centre (no edge there)."""
    ids = _cast(pos, tri, res)[0]
    same = ids >= 0
    for dx, dy in ((0.01, 0), (-0.01, 0), (0, 0.01), (0, -0.01)):
        same &= _cast(pos, tri, res, dx, dy)[0] == ids
    return same


def _t(a, dtype=torch.float32):
    return torch.tensor(np.asarray(a), dtype=dtype)


def test_rast_follows_nvdiffrast_conventions_on_a_hand_made_scene():
    rast, rast_db = dr.rasterize(GLCTX, _t(POS)[None], _t(TRI, torch.int32), RES)
    assert rast.shape == (1,) + RES + (4,) and rast_db.shape == (1,) + RES + (4,)
    rast, rast_db = rast[0].numpy(), rast_db[0].numpy()
    ids, bary, depth = _cast(POS.astype(np.float32).astype(np.float64), TRI, RES)
    clear = _clear(POS, TRI, RES)
    assert clear.sum() > 80 and (ids == 1).sum() > 10 and (ids == 0).sum() > 10
    # (u, v, z/w, id + 1), rows bottom-up, u and v the weights of the first two corners.
    np.testing.assert_array_equal(rast[clear, 3], ids[clear] + 1)
    assert np.abs(rast[clear, 0] - bary[clear, 0]).max() < 1e-6
    assert np.abs(rast[clear, 1] - bary[clear, 1]).max() < 1e-6
    assert np.abs(rast[clear, 2] - depth[clear]).max() < 1e-6
    # Empty pixels are all zero.
    empty = _cast(POS, TRI, RES)[0] == -1
    assert empty.sum() > 5 and not rast[empty & _clear_empty(POS, TRI, RES)].any()
    assert not np.signbit(rast_db[rast[..., 3] == 0]).any()  # +0, not -0, where empty
    # rast_db = (du/dX, du/dY, dv/dX, dv/dY) per pixel, Y up: central differences of the ray cast.
    h = 1e-3
    for k, (dx, dy) in enumerate([(h, 0), (0, h)]):
        plus, minus = _cast(POS, TRI, RES, dx, dy)[1], _cast(POS, TRI, RES, -dx, -dy)[1]
        fd = (plus - minus) / (2 * h)
        for ch in (0, 1):
            err = np.abs(rast_db[clear, 2 * ch + k] - fd[clear, ch])
            assert err.max() < 1e-4 * max(1.0, np.abs(fd[clear, ch]).max()), (k, ch, err.max())


def _clear_empty(pos, tri, res):
    ids = _cast(pos, tri, res)[0]
    same = ids == -1
    for dx, dy in ((0.01, 0), (-0.01, 0), (0, 0.01), (0, -0.01)):
        same &= _cast(pos, tri, res, dx, dy)[0] == -1
    return same


def test_interpolate_values_and_derivatives_on_a_hand_made_scene():
    attr = np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 3.0], [0.5, 0.5], [-2.0, 1.0], [4.0, 0.0]])
    rast, rast_db = dr.rasterize(GLCTX, _t(POS)[None], _t(TRI, torch.int32), RES)
    out, out_da = dr.interpolate(_t(attr), rast, _t(TRI, torch.int32), rast_db, diff_attrs=[1])
    assert out.shape == (1,) + RES + (2,) and out_da.shape == (1,) + RES + (2,)
    clear = _clear(POS, TRI, RES)

    def value(dx=0.0, dy=0.0):
        ids, bary, _ = _cast(POS, TRI, RES, dx, dy)
        return np.einsum("hwk,hwkc->hwc", bary, attr[TRI[np.maximum(ids, 0)]]) * (ids >= 0)[..., None]

    assert np.abs(out[0].numpy()[clear] - value()[clear]).max() < 1e-5
    h = 1e-3
    d_dX = (value(h, 0) - value(-h, 0)) / (2 * h)
    d_dY = (value(0, h) - value(0, -h)) / (2 * h)
    assert np.abs(out_da[0, ..., 0].numpy()[clear] - d_dX[clear, 1]).max() < 1e-4
    assert np.abs(out_da[0, ..., 1].numpy()[clear] - d_dY[clear, 1]).max() < 1e-4
    _, none = dr.interpolate(_t(attr), rast, _t(TRI, torch.int32))
    assert none.shape == (1,) + RES + (0,)


def _loss_weights(shape, seed):
    return torch.tensor(np.random.default_rng(seed).standard_normal(shape), dtype=torch.float32)


def test_parity_with_the_native_layer_values_and_gradients():
    attr = _t(np.random.default_rng(1).random((6, 3)))
    pos_nv, pos_n = _t(POS)[None].requires_grad_(), _t(POS).requires_grad_()
    tri = _t(TRI, torch.int32)
    rast, _ = dr.rasterize(GLCTX, pos_nv, tri, RES)
    frags = native.rasterize(pos_n, tri, RES)
    flip = lambda a: torch.flip(a, dims=[0])  # noqa: E731
    np.testing.assert_array_equal(rast[0, ..., 3].detach().numpy(), flip(frags.tri_id + 1).numpy())
    np.testing.assert_array_equal(rast[0, ..., 0].detach().numpy(), flip(frags.bary[..., 0]).detach().numpy())
    np.testing.assert_array_equal(rast[0, ..., 1].detach().numpy(), flip(frags.bary[..., 1]).detach().numpy())
    covered = flip(frags.tri_id >= 0)
    np.testing.assert_array_equal(rast[0, ..., 2][covered].detach().numpy(), flip(frags.depth)[covered].detach().numpy())
    out, _ = dr.interpolate(attr, rast, tri)
    out_n = native.interpolate(attr, frags, tri)
    np.testing.assert_array_equal(out[0].detach().numpy(), flip(out_n).detach().numpy())
    color_nv = dr.antialias(out, rast, pos_nv, tri)
    color_n = native.antialias(out_n, frags, pos_n, tri)
    np.testing.assert_array_equal(color_nv[0].detach().numpy(), flip(color_n).detach().numpy())
    w = _loss_weights(RES + (3,), 2)
    (color_nv[0] * flip(w)).sum().backward()
    (color_n * w).sum().backward()
    # The same gradient up to the u, v parametrisation's rounding (b2 = 1 - u - v).
    assert torch.allclose(pos_nv.grad[0], pos_n.grad, rtol=1e-5, atol=1e-6 * pos_n.grad.abs().max())
    assert pos_n.grad.abs().max() > 0.1


def test_instanced_and_range_modes_equal_single_images():
    tri = _t(TRI, torch.int32)
    pos2 = _t(np.stack([POS, POS * [1.1, 0.9, 1.0, 1.0]])).requires_grad_()
    rast, _ = dr.rasterize(GLCTX, pos2, tri, RES)
    w = _loss_weights((2,) + RES + (3,), 3)
    out, _ = dr.interpolate(_t(np.eye(6)[:, :3]), rast, tri)
    (out * w).sum().backward()
    for b in range(2):
        p = pos2.detach()[b : b + 1].clone().requires_grad_()
        r1, _ = dr.rasterize(GLCTX, p, tri, RES)
        np.testing.assert_array_equal(r1[0].detach().numpy(), rast[b].detach().numpy())
        o1, _ = dr.interpolate(_t(np.eye(6)[:, :3]), r1, tri)
        (o1 * w[b : b + 1]).sum().backward()
        np.testing.assert_array_equal(p.grad[0].numpy(), pos2.grad[b].numpy())
    # Range mode: image b draws tri[first:first + count]; ids index the whole tri.
    pos = _t(POS).requires_grad_()
    ranges = torch.tensor([[0, 1], [1, 1]], dtype=torch.int32)
    rast, _ = dr.rasterize(GLCTX, pos, tri, RES, ranges=ranges)
    assert set(np.unique(rast[0, ..., 3].detach().numpy())) == {0, 1} and set(np.unique(rast[1, ..., 3].detach().numpy())) == {0, 2}
    out, _ = dr.interpolate(_t(POS[:, :3]), rast, tri)
    (out * w).sum().backward()
    total = torch.zeros_like(pos)
    for b in range(2):
        p = _t(POS).requires_grad_()
        r1, _ = dr.rasterize(GLCTX, p[None], tri[b : b + 1], RES)
        o1, _ = dr.interpolate(_t(POS[:, :3]), r1, tri[b : b + 1])
        (o1 * w[b : b + 1]).sum().backward()
        total += p.grad
    assert torch.allclose(pos.grad, total, rtol=1e-6, atol=1e-6)


def test_texture_conventions_and_what_persp_lacks():
    rng = np.random.default_rng(4)
    tex = _t(rng.random((1, 8, 8, 3)))
    # Texel (row j, col i) at uv ((i + 0.5) / W, (j + 0.5) / H): v indexes rows as stored.
    uv = _t([[[[(3 + 0.5) / 8, (5 + 0.5) / 8]]]])
    np.testing.assert_allclose(dr.texture(tex, uv, filter_mode="linear")[0, 0, 0].numpy(), tex[0, 5, 3].numpy(), atol=1e-6)
    np.testing.assert_allclose(dr.texture(tex, uv, filter_mode="nearest")[0, 0, 0].numpy(), tex[0, 5, 3].numpy(), atol=1e-6)
    # uv_da (du/dX, du/dY, dv/dX, dv/dY), Y up = native's (per column, per row down).
    uvs = _t(rng.random((1, 4, 5, 2)))
    da = _t(rng.random((1, 4, 5, 4)) * 0.3 - 0.15)
    nv = dr.texture(tex, uvs, da)  # auto: trilinear with uv_da
    n = native.texture(tex[0], uvs[0], da[0][..., 0::2], -da[0][..., 1::2], filter="trilinear")
    np.testing.assert_array_equal(nv[0].numpy(), n.numpy())
    zero = dr.texture(tex, _t([[[[1.5, 0.5]]]]), filter_mode="linear", boundary_mode="zero")
    assert float(zero.abs().max()) == 0
    mip = dr.texture_construct_mip(tex)
    np.testing.assert_array_equal(dr.texture(tex, uvs, da, mip=mip).numpy(), nv.numpy())
    with pytest.raises(NotImplementedError, match="filter_mode"):
        dr.texture(tex, uvs, da, filter_mode="linear-mipmap-nearest")
    with pytest.raises(NotImplementedError, match="boundary_mode"):
        dr.texture(tex, uvs, boundary_mode="cube")
    with pytest.raises(NotImplementedError, match="mip_level_bias"):
        dr.texture(tex, uvs, mip_level_bias=torch.zeros(1, 4, 5))


def test_topology_hash_contexts_and_errors():
    tri = _t(TRI, torch.int32)
    pos = _t(POS)[None]
    rast, _ = dr.rasterize(dr.RasterizeGLContext(), pos, tri, RES)
    color = _t(np.random.default_rng(5).random((1,) + RES + (3,)))
    topo = dr.antialias_construct_topology_hash(tri)
    np.testing.assert_array_equal(dr.antialias(color, rast, pos, tri, topology_hash=topo).numpy(), dr.antialias(color, rast, pos, tri).numpy())
    assert dr.RasterizeCudaContext is dr.RasterizeCPUContext and dr.get_log_level() >= 0
    with pytest.raises(ValueError, match=r"pos: is on meta.*\.cpu\(\)"):
        dr.rasterize(GLCTX, pos.to("meta"), tri, RES)
    with pytest.raises(ValueError, match="rast: expected the tensor rasterize returned"):
        dr.interpolate(_t(POS[:, :3]), rast.clone(), tri)
    with pytest.raises(ValueError, match="pos: expected a .B, N, 4."):
        dr.rasterize(GLCTX, pos[0], tri, RES)
    with pytest.raises(ValueError, match=r"ranges\[0\]: \(1, 5\) is not a range"):
        dr.rasterize(GLCTX, pos[0], tri, RES, ranges=torch.tensor([[1, 5]], dtype=torch.int32))
    with pytest.raises(TypeError, match="tri: expected an integer tensor"):
        dr.rasterize(GLCTX, pos, tri.float(), RES)
    with pytest.raises(ValueError, match="diff_attrs: channel 7"):
        dr.interpolate(_t(POS[:, :3]), rast, tri, diff_attrs=[7])


def test_context_without_rast_db():
    """output_db=False (nvdiffrast's OpenGL context option): rast_db is (B, H, W, 0) and rast,
    and its gradients, are those of the default context."""
    tri = _t(TRI, torch.int32)
    grads, rasts = [], []
    for glctx in (dr.RasterizeGLContext(output_db=False), GLCTX):
        pos = _t(POS)[None].requires_grad_()
        rast, rast_db = dr.rasterize(glctx, pos, tri, RES)
        assert rast_db.shape == (1,) + RES + ((0,) if not glctx.output_db else (4,))
        (rast[..., :3] ** 2).sum().backward()
        grads.append(pos.grad)
        rasts.append(rast.detach())
    assert grads[0].abs().max() > 0
    assert torch.equal(rasts[0], rasts[1]) and torch.equal(grads[0], grads[1])


def test_import_persp_imports_neither_torch_nor_jax():
    code = "import sys, persp; persp.rasterize([[0, 0, 0, 1]] * 3, [[0, 1, 2]], (2, 2)); print('torch' in sys.modules, 'jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


@pytest.mark.parametrize("module", ["persp.torch.nvdiffrast", "persp.torch.native"])
def test_submodule_docstring_examples_pass(module):
    """tests/test_docs.py runs the examples of persp's top-level modules; these are one level down."""
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
