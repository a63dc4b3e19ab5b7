"""persp.torch's gradients: ``torch.autograd.gradcheck`` for every op, ``torch.library.opcheck``
for the registrations, the ``autograd.Function`` fallback, and bit-identical gradients across runs
and thread counts.

persp's forward passes compute in float32 (its outputs are float32, rounded once from float64),
so gradcheck runs with float64 inputs and outputs but a finite-difference step of 1e-3 and
tolerances of 2e-3 absolute, 1e-2 relative (float32 rounding over a 2e-3 difference is ~1e-4);
the scenes are chosen so that no step moves coverage (checked). The float64 precision of the
backward passes themselves is proven against an independent float64 ray cast in
tests/test_grad_*.py and tests/test_antialias.py.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import persp  # noqa: E402
import persp.torch as dr  # noqa: E402
from persp.torch import _ops, native, nvdiffrast  # noqa: E402

EPS, TOL = 1e-3, dict(atol=2e-3, rtol=1e-2)
GLCTX = dr.RasterizeCPUContext()
RES = (8, 10)
TRI = torch.tensor([[0, 1, 2], [1, 3, 2]], dtype=torch.int32)


def _coverage(pos):
    return persp.rasterize(pos.detach().reshape(-1, 4).numpy().astype(np.float32), TRI.numpy(), RES).tri_id


def _stable_scene():
    """Two triangles (a silhouette and a fold inside the image, perspective w) whose coverage no
    +-EPS step of any coordinate changes, so that central differences see smooth functions."""
    g = torch.Generator().manual_seed(7)
    for _ in range(200):
        xy = torch.rand(4, 2, generator=g, dtype=torch.float64) * 1.8 - 0.9
        zw = torch.stack([torch.rand(4, generator=g, dtype=torch.float64) * 0.6 - 0.3, torch.rand(4, generator=g, dtype=torch.float64) * 0.6 + 0.8], 1)
        pos = torch.cat([xy * zw[:, 1:], zw], 1)
        base = _coverage(pos)
        if (base >= 0).sum() < 25:
            continue
        steps = [pos + s * torch.eye(16, dtype=torch.float64)[i].reshape(4, 4) for i in range(16) for s in (EPS, -EPS)]
        if all(np.array_equal(_coverage(p), base) for p in steps):
            return pos
    raise AssertionError("no stable scene")


POS = _stable_scene()


def _rand(*shape, seed=0, scale=1.0, offset=0.0):
    return (torch.rand(*shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64) * scale + offset).requires_grad_()


def test_gradcheck_nvdiffrast_ops():
    pos = POS[None].clone().requires_grad_()
    attr = _rand(1, 4, 3, seed=1)
    color = _rand(1, *RES, 3, seed=2)

    def rasterize(p):
        rast, db = dr.rasterize(GLCTX, p, TRI, RES)
        return rast[..., :3], db

    def interpolate(p, a):
        rast, db = dr.rasterize(GLCTX, p, TRI, RES)
        return dr.interpolate(a, rast, TRI, db, diff_attrs=[0, 2])

    def antialias(p, c):
        rast, _ = dr.rasterize(GLCTX, p, TRI, RES)
        return dr.antialias(c, rast, p, TRI)

    assert torch.autograd.gradcheck(rasterize, (pos,), eps=EPS, **TOL)
    assert torch.autograd.gradcheck(interpolate, (pos, attr), eps=EPS, **TOL)
    assert torch.autograd.gradcheck(antialias, (pos, color), eps=EPS, **TOL)
    assert torch.autograd.gradcheck(lambda p: antialias(p, color.detach()) * 1.0, (pos,), eps=EPS, **TOL)


def _texture_inputs(batch):
    """Samples away from every level's texel centres and from level-of-detail kinks (lambda about
    1.3, the x footprint clearly the longer), where trilinear filtering is smooth."""
    i, j = torch.meshgrid(torch.arange(4, dtype=torch.float64), torch.arange(3, dtype=torch.float64), indexing="ij")
    uv = torch.stack([(2 * i + 0.3) / 8, (2 * j + 1.6) / 8], -1)[None].repeat(batch, 1, 1, 1).requires_grad_()
    da = torch.tensor([0.3, 0.05, 0.1, 0.02], dtype=torch.float64).expand(batch, 4, 3, 4).clone().requires_grad_()
    return uv, da


def test_gradcheck_texture():
    tex = _rand(1, 8, 8, 3, seed=3)
    uv, da = _texture_inputs(2)
    for mode in ("linear", "linear-mipmap-linear"):
        assert torch.autograd.gradcheck(lambda t, u, d: dr.texture(t, u, d, filter_mode=mode, boundary_mode="clamp"), (tex, uv, da), eps=EPS, **TOL)
    assert torch.autograd.gradcheck(lambda t, u: native.texture(t, u, filter="bilinear"), (tex[0], uv[0]), eps=EPS, **TOL)


def test_gradcheck_native_ops():
    pos = POS.clone().requires_grad_()
    attr = _rand(4, 2, seed=4)
    color = _rand(*RES, 3, seed=5)

    def rasterize(p):
        f = native.rasterize(p, TRI, RES)
        covered = f.tri_id >= 0
        return f.bary, torch.where(covered, f.depth, 0), torch.where(covered, f.w, 0)

    def pipeline(p, a, c):
        f = native.rasterize(p, TRI, RES)
        shaded = torch.cat([native.interpolate(a, f, TRI), c[..., :1]], -1)
        return native.antialias(shaded, f, p, TRI)

    assert torch.autograd.gradcheck(rasterize, (pos,), eps=EPS, **TOL)
    assert torch.autograd.gradcheck(pipeline, (pos, attr, color), eps=EPS, **TOL)


def test_opcheck_registrations():
    pos = POS[None].float()
    tri, res = TRI, [RES[0], RES[1]]
    ops = torch.ops.persp
    rast, db = ops.nv_rasterize(pos, tri, res, None)
    attr, color = torch.rand(1, 4, 3), torch.rand(1, *RES, 3)
    tex, (uv, da) = torch.rand(1, 8, 8, 3), [t.detach().float() for t in _texture_inputs(1)]
    frags = native.rasterize(pos[0], tri, RES)
    cases = [
        (ops.nv_rasterize, (pos.requires_grad_(), tri, res, None)),
        (ops.nv_rasterize, (pos, tri, res, None, False)),
        (ops.nv_texture, (tex.requires_grad_(), uv, da, "trilinear", "repeat", 0)),
        (ops.rasterize, (pos[0].detach().requires_grad_(), tri, res)),
        (ops.texture, (tex[0].detach().requires_grad_(), uv[0], None, None, "bilinear", "repeat")),
    ]
    # The ops that read a G-buffer find it from the rast/bary tensor's memory, which opcheck's
    # copies do not share: their schema, fake and autograd registrations are checked.
    readers = [
        (ops.nv_interpolate, (attr.requires_grad_(), rast, tri, db, [0])),
        (ops.nv_antialias, (color.requires_grad_(), rast, pos.detach(), tri, 0, 1.0)),
        (ops.interpolate, (attr[0].detach().requires_grad_(), frags.bary, tri, "perspective")),
        (ops.antialias, (color[0].detach().requires_grad_(), frags.bary, pos[0].detach(), tri, 0)),
    ]
    for op, args in cases:
        torch.library.opcheck(op, args)
    for op, args in readers:
        torch.library.opcheck(op, args, test_utils=("test_autograd_registration",))


def _fit_cube_grads(threads):
    torch.set_num_threads(threads)
    pos = POS[None].float().clone().requires_grad_()
    attr = torch.rand(1, 4, 3, generator=torch.Generator().manual_seed(9)).requires_grad_()
    rast, db = dr.rasterize(GLCTX, pos, TRI, (32, 40))
    color, _ = dr.interpolate(attr, rast, TRI, db)
    out = dr.antialias(color, rast, pos, TRI)
    tex = torch.rand(1, 16, 16, 3, generator=torch.Generator().manual_seed(10)).requires_grad_()
    uv, da = dr.interpolate(attr[..., :2], rast, TRI, db, diff_attrs="all")
    t = dr.texture(tex, uv, da, filter_mode="linear-mipmap-linear")
    ((out - 0.5) ** 2).sum().add((t**2).sum()).backward()
    return [pos.grad.numpy().copy(), attr.grad.numpy().copy(), tex.grad.numpy().copy()]


def test_gradients_are_the_same_bits_across_runs_and_thread_counts():
    before = torch.get_num_threads()
    try:
        one, again, two = _fit_cube_grads(1), _fit_cube_grads(1), _fit_cube_grads(2)
    finally:
        torch.set_num_threads(before)
    assert np.abs(one[0]).max() > 0 and np.abs(one[2]).max() > 0
    for a, b, c in zip(one, again, two):
        assert a.tobytes() == b.tobytes() == c.tobytes()


def test_autograd_function_fallback_gives_the_same_gradients():
    """The path torch < 2.4 takes: the same impl/setup/backward through torch.autograd.Function."""
    fallback = _ops.define(
        "nv_rasterize_fallback",
        nvdiffrast._rasterize_impl,
        nvdiffrast._rasterize_fake,
        nvdiffrast._rasterize_setup,
        nvdiffrast._rasterize_backward,
        custom_op=False,
    )
    grads = []
    for op in (fallback, torch.ops.persp.nv_rasterize):
        pos = POS[None].float().clone().requires_grad_()
        rast, db = op(pos, TRI, [RES[0], RES[1]], None)
        (rast[..., :3].sum() + (db**2).sum()).backward()
        grads.append(pos.grad)
    assert grads[0].abs().max() > 0 and torch.equal(grads[0], grads[1])


def test_torch_compile_traces_the_pipeline_with_the_same_gradients():
    """fullgraph=True: every op (forward and backward) traces through its fake implementation,
    and the compiled step gives the eager gradients bit for bit."""
    pos0 = POS[None].float()
    attr = torch.rand(1, 4, 3, generator=torch.Generator().manual_seed(11))
    tex0 = torch.rand(1, 8, 8, 3, generator=torch.Generator().manual_seed(12))

    def step(pos, tex):
        rast, db = dr.rasterize(GLCTX, pos, TRI, (16, 16))
        color, _ = dr.interpolate(attr, rast, TRI, db)
        uv, da = dr.interpolate(attr[..., :2], rast, TRI, db, diff_attrs="all")
        shaded = color * dr.texture(tex, uv, da)
        frags = native.rasterize(pos[0], TRI, (16, 16))
        native_part = native.antialias(native.interpolate(attr[0], frags, TRI), frags, pos[0], TRI).sum()
        return dr.antialias(shaded, rast, pos, TRI).square().sum() + native_part

    grads = []
    for fn in (step, torch.compile(step, backend="aot_eager", fullgraph=True)):
        pos, tex = pos0.clone().requires_grad_(), tex0.clone().requires_grad_()
        fn(pos, tex).backward()
        grads.append((pos.grad, tex.grad))
    assert grads[0][0].abs().max() > 0
    assert torch.equal(grads[0][0], grads[1][0]) and torch.equal(grads[0][1], grads[1][1])
