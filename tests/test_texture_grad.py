"""persp.texture_backward against references that share no code with it:

- the numpy float64 OpenGL sampling rules of test_texture.py (bilinear, trilinear, anisotropic,
  every wrap mode), run on a mip chain built here from exact area-overlap matrices, so the whole
  forward (base texels -> chain -> sample) is numpy's;
- texel gradients: that forward's Jacobian column by column (it is linear in the base texels), and
  the adjoint identity <grad_out, T(tex + d) - T(tex)> = <grad_tex, d> on persp's own forward;
- uv and derivative gradients: float64 central differences of the numpy forward, away from the
  kinks (texel boundaries, integer levels of detail, |J_x| = |J_y|);
- the mip transpose: <D x, y> = <x, D^T y>;
- determinism across thread counts and runs, dtypes, errors, and an end-to-end fit.

Tolerances: both sides compute in float64; the texels are f32 on both sides, but persp's mip
weights are the forward's f32 ones (2^-24 relative from exact on odd sizes), so texel gradients
agree to 1e-12 (base level only) or 1e-7 (through the chain) relative, uv and derivative
gradients to 1e-6 of their scale (central-difference error); the adjoint identity on persp's f32
forward to 2e-6 of sum |grad_out|.
"""

import zlib

import numpy as np
import pytest

import oracle
import persp
from test_texture import BORDER, aniso_footprint, ref_anisotropic, ref_bilinear, ref_nearest, ref_trilinear

WRAPS = ["repeat", "clamp", "mirror", "border"]
FILTERS = ["nearest", "bilinear", "trilinear", "anisotropic"]
SIZES = [(8, 8, 1), (5, 7, 2), (6, 3, 3), (9, 4, 4)]  # (H, W, C): even, odd, mixed


# ---- the reference forward, base texels to samples -------------------------------------------


def area_matrix(n, m):
    """(m, n): new texel j of a side going from n to m texels averages the source texels it
    overlaps, [j n/m, (j+1) n/m], weighted by the overlap."""
    s = n / m
    lo, hi = np.arange(m)[:, None] * s, (np.arange(m)[:, None] + 1) * s
    i = np.arange(n)[None, :]
    return np.clip(np.minimum(hi, i + 1) - np.maximum(lo, i), 0, None) / s


def ref_chain(base):
    levels = [base]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        h, w = levels[-1].shape[:2]
        rows, cols = area_matrix(h, max(1, h // 2)), area_matrix(w, max(1, w // 2))
        levels.append(np.einsum("ij,jkc,lk->ilc", rows, levels[-1], cols))
    return levels


def ref_sample(base, uv, dx, dy, filt, wrap, max_aniso=8):
    levels = ref_chain(base)
    u, v = uv[:, 0], uv[:, 1]
    if filt == "nearest":
        return ref_nearest(levels[0], u, v, wrap)
    if filt == "bilinear":
        return ref_bilinear(levels[0], u, v, wrap)
    if filt == "trilinear":
        return ref_trilinear(levels, u, v, dx, dy, wrap)
    return ref_anisotropic(levels, u, v, dx, dy, wrap, max_aniso)


def ref_texel_gradient(shape, uv, dx, dy, filt, wrap, g):
    """<g, d sample / d texel k> for every texel k: the reference is linear in the base texels
    (the border color enters as a constant, taken out with the zero texture)."""
    zero = ref_sample(np.zeros(shape), uv, dx, dy, filt, wrap)
    out = np.zeros(int(np.prod(shape)))
    for k in range(out.size):
        e = np.zeros(out.size)
        e[k] = 1.0
        out[k] = np.sum(g * (ref_sample(e.reshape(shape), uv, dx, dy, filt, wrap) - zero))
    return out.reshape(shape)


# ---- data ------------------------------------------------------------------------------------


def seed(*parts):
    """A seed per test case, the same in every process (str hashes are salted)."""
    return zlib.crc32(repr(parts).encode())


def case(rng, shape, n=300):
    h, w, c = shape
    texels = rng.random(shape)
    uv = rng.uniform(-1.5, 2.5, size=(n, 2))
    side = max(h, w)
    length = 2.0 ** rng.uniform(-1.5, 3.5, size=(n, 1)) / side  # magnified to beyond the last level
    angle = rng.uniform(0, 2 * np.pi, size=(n, 1))
    dx = length * np.concatenate([np.cos(angle), np.sin(angle)], 1)
    ratio = 2.0 ** rng.uniform(-3, 1, size=(n, 1))
    dy = ratio * np.concatenate([-dx[:, 1:], dx[:, :1]], 1) + rng.normal(size=(n, 2)) * length * 0.05
    g = rng.normal(size=(n, c))
    return texels, uv, dx, dy, g


def smooth(levels_hw, uv, dx, dy, filt, margin=1e-4):
    """Samples whose coordinates are `margin` texels or more from a bilinear cell edge on every
    level they can read, and (trilinear) whose level of detail is `margin` from an integer and
    whose axes' lengths differ by more than `margin` (relative): central differences there see
    one smooth piece."""
    ok = np.ones(len(uv), bool)
    h0, w0 = levels_hw[0]
    for h, w in levels_hw:
        for coord, size in ((uv[:, 0], w), (uv[:, 1], h)):
            x = coord * size - 0.5
            if filt == "anisotropic":  # probes move along the major axis: skip the check
                continue
            ok &= np.abs(x - np.round(x)) > margin
    if filt == "trilinear":
        px = np.hypot(dx[:, 0] * w0, dx[:, 1] * h0)
        py = np.hypot(dy[:, 0] * w0, dy[:, 1] * h0)
        lam = np.log2(np.maximum(px, py))
        ok &= np.abs(lam - np.round(lam)) > margin
        ok &= np.abs(np.log(px / py)) > margin
    return ok


def levels_hw(h, w):
    sizes = [(h, w)]
    while sizes[-1] != (1, 1):
        sizes.append((max(1, sizes[-1][0] // 2), max(1, sizes[-1][1] // 2)))
    return sizes


# ---- texel gradients -------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SIZES)
@pytest.mark.parametrize("filt", FILTERS)
def test_texel_gradient_matches_the_numpy_jacobian(shape, filt, record_error):
    rng = np.random.default_rng(seed(shape, filt))
    texels, uv, dx, dy, g = case(rng, shape, n=200)
    tex = persp.Texture(texels.astype(np.float32), color_space="linear")
    # The base level is read as given; the mip filter's weights are f32 in persp (the forward's
    # own, which the transpose uses), 2^-24 relative from the exact ones on odd sizes; and persp's
    # level-of-detail fraction is within 1e-12 of log2.
    tol = 1e-12 if filt in ("nearest", "bilinear") else 1e-7
    worst = 0.0
    for wrap in WRAPS:
        got = persp.texture_backward(g, tex, uv, dx, dy, filt, wrap, border=BORDER, max_anisotropy=8).grad_tex
        want = ref_texel_gradient(shape, uv, dx, dy, filt, (wrap, wrap), g)
        err = np.abs(got - want).max() / np.abs(want).max()
        worst = max(worst, err)
        assert err < tol, f"{wrap}: relative error {err}"
    record_error(f"texture_backward grad_tex {filt} {shape}", rel=worst)


@pytest.mark.parametrize("filt", FILTERS)
def test_adjoint_identity_on_the_forward(filt):
    """<grad_out, T(tex + d) - T(tex)> = <grad_tex, d>, T persp's own float32 forward."""
    rng = np.random.default_rng(7)
    for shape in SIZES:
        texels, uv, dx, dy, g = case(rng, shape, n=2000)
        d = rng.normal(size=shape)
        tex = persp.Texture(texels.astype(np.float32))
        moved = persp.Texture((texels + d).astype(np.float32))
        d = (texels + d).astype(np.float32).astype(np.float64) - texels.astype(np.float32)
        for wrap in WRAPS + [("mirror", "border"), ("clamp", "repeat")]:
            args = (uv.astype(np.float32), dx.astype(np.float32), dy.astype(np.float32), filt, wrap)
            diff = persp.texture(moved, *args, border=BORDER).astype(np.float64) - persp.texture(tex, *args, border=BORDER)
            grad = persp.texture_backward(g, tex, *args, border=BORDER).grad_tex
            lhs, rhs = np.sum(g * diff), np.sum(grad * d)
            assert abs(lhs - rhs) < 2e-6 * np.abs(g).sum(), f"{shape} {wrap}: {lhs} vs {rhs}"


def test_mip_transpose_is_the_adjoint_of_the_downsample():
    """<D x, y> = <x, D^T y>: D x is level 1 of persp's chain on x; D^T y is texture_backward's
    gradient for y read at level 1's texel centers (lambda exactly 1, which reads level 1 alone)."""
    rng = np.random.default_rng(3)
    for h, w in [(7, 5), (10, 6), (9, 13), (4, 4)]:
        x = rng.random((h, w, 2)).astype(np.float32)
        level1 = persp.Texture(x).level(1).astype(np.float64)
        np.testing.assert_allclose(level1, ref_chain(x.astype(np.float64))[1], atol=1e-6)
        h1, w1 = level1.shape[:2]
        y = rng.normal(size=level1.shape)
        jj, ii = np.meshgrid(np.arange(h1), np.arange(w1), indexing="ij")
        uv = np.stack([(ii.ravel() + 0.5) / w1, (jj.ravel() + 0.5) / h1], 1)
        dx = np.tile([2.0 / w, 0.0], (len(uv), 1))  # |J_x| = 2 texels: lambda = 1
        assert np.all((dx[:, 0] * w) ** 2 == 4.0)
        dy = np.tile([0.0, 1.0 / h], (len(uv), 1))
        dty = persp.texture_backward(y.reshape(-1, 2), persp.Texture(x), uv, dx, dy, "trilinear", "clamp").grad_tex
        lhs, rhs = np.sum(level1 * y), np.sum(x * dty)
        assert abs(lhs - rhs) < 1e-6 * np.abs(y).sum(), f"{h} x {w}: {lhs} vs {rhs}"


# ---- uv and derivative gradients -------------------------------------------------------------


@pytest.mark.parametrize("shape", SIZES)
@pytest.mark.parametrize("filt", ["bilinear", "trilinear", "anisotropic"])
def test_uv_gradient_matches_central_differences(shape, filt, record_error):
    rng = np.random.default_rng(seed(shape, filt, "uv"))
    texels, uv, dx, dy, g = case(rng, shape)
    base = texels.astype(np.float32).astype(np.float64)
    tex = persp.Texture(texels.astype(np.float32))
    keep = smooth(levels_hw(*shape[:2]), uv, dx, dy, filt)
    worst, step = 0.0, 1e-7
    for wrap in WRAPS:
        got = persp.texture_backward(g, tex, uv, dx, dy, filt, wrap, border=BORDER, max_anisotropy=8).grad_uv
        for axis in range(2):
            e = np.zeros(2)
            e[axis] = step
            f = lambda p: np.sum(g * ref_sample(base, p, dx, dy, filt, (wrap, wrap)), axis=1)  # noqa: E731
            want = (f(uv + e) - f(uv - e)) / (2 * step)
            scale = np.abs(g).sum(1) * max(shape[:2]) * 4
            err = (np.abs(got[:, axis] - want) / scale)[keep]
            if filt == "anisotropic":
                # Probes can straddle cell edges: compare where a half step agrees (one piece).
                half = (f(uv + e / 2) - f(uv - e / 2)) / step
                err = err[np.abs(half - want)[keep] < 1e-6 * scale[keep]]
                assert err.size > 0.8 * keep.sum()
            worst = max(worst, err.max())
            assert err.max() < 1e-6, f"{wrap} axis {axis}: {err.max()}"
    assert keep.mean() > 0.8
    record_error(f"texture_backward grad_uv {filt} {shape}", rel=worst)


def test_nearest_has_no_uv_gradient():
    rng = np.random.default_rng(5)
    texels, uv, dx, dy, g = case(rng, (5, 7, 2))
    grads = persp.texture_backward(g, persp.Texture(texels.astype(np.float32)), uv, dx, dy, "nearest")
    assert not grads.grad_uv.any() and not grads.grad_d_dx.any() and not grads.grad_d_dy.any()


@pytest.mark.parametrize("shape", SIZES)
def test_lod_gradient_matches_central_differences(shape, record_error):
    rng = np.random.default_rng(seed(shape, "lod"))
    texels, uv, dx, dy, g = case(rng, shape)
    base = texels.astype(np.float32).astype(np.float64)
    tex = persp.Texture(texels.astype(np.float32))
    keep = smooth(levels_hw(*shape[:2]), uv, dx, dy, "trilinear")
    worst = 0.0
    for wrap in WRAPS:
        grads = persp.texture_backward(g, tex, uv, dx, dy, "trilinear", wrap, border=BORDER)
        f = lambda a, b: np.sum(g * ref_sample(base, uv, a, b, "trilinear", (wrap, wrap)), axis=1)  # noqa: E731
        for which, got in (("d_dx", grads.grad_d_dx), ("d_dy", grads.grad_d_dy)):
            d = dx if which == "d_dx" else dy
            step = 1e-6 * np.hypot(d[:, 0], d[:, 1])[:, None]  # per sample, relative to its derivative
            for axis in range(2):
                e = np.zeros((len(uv), 2))
                e[:, axis:axis + 1] = step
                if which == "d_dx":
                    want = (f(dx + e, dy) - f(dx - e, dy)) / (2 * step[:, 0])
                else:
                    want = (f(dx, dy + e) - f(dx, dy - e)) / (2 * step[:, 0])
                scale = np.abs(g).sum(1) / np.hypot(d[:, 0], d[:, 1])
                err = (np.abs(got[:, axis] - want) / scale)[keep]
                worst = max(worst, err.max())
                assert err.max() < 1e-6, f"{wrap} {which}[{axis}]: {err.max()}"
    record_error(f"texture_backward grad_d_dx/dy trilinear {shape}", rel=worst)


def test_lod_gradient_is_zero_when_magnified_or_clamped():
    tex = persp.Texture(np.random.default_rng(1).random((8, 8, 1)).astype(np.float32))
    uv = np.array([[0.3, 0.6], [0.3, 0.6]])
    dx = np.array([[0.3 / 8, 0.0], [64.0 / 8, 0.0]])  # lambda < 0, lambda > last level (3)
    dy = np.zeros((2, 2))
    grads = persp.texture_backward(np.ones((2, 1)), tex, uv, dx, dy, "trilinear")
    assert not grads.grad_d_dx.any() and not grads.grad_d_dy.any()
    assert grads.grad_uv[0].any()


def test_anisotropic_footprint_is_held_constant():
    rng = np.random.default_rng(2)
    texels, uv, dx, dy, g = case(rng, (8, 8, 3))
    grads = persp.texture_backward(g, persp.Texture(texels.astype(np.float32)), uv, dx, dy, "anisotropic")
    assert not grads.grad_d_dx.any() and not grads.grad_d_dy.any()
    n, _, _ = aniso_footprint(dx, dy, 8, 8, 16)
    assert (n > 1).mean() > 0.5  # the probes do spread


# ---- determinism, dtypes, errors ---------------------------------------------------------------


def test_same_bytes_for_any_thread_count_and_run():
    rng = np.random.default_rng(9)
    texels, uv, dx, dy, g = case(rng, (37, 29, 3), n=5000)
    tex = persp.Texture(texels.astype(np.float32))
    for filt in FILTERS:
        runs = [persp.texture_backward(g, tex, uv, dx, dy, filt, threads=t) for t in (1, 2, 3, 2)]
        for r in runs[1:]:
            for a, b in zip(runs[0], r):
                assert a.tobytes() == b.tobytes(), filt


def test_float64_in_float64_out_and_float32_otherwise():
    rng = np.random.default_rng(4)
    texels, uv, dx, dy, g = case(rng, (5, 7, 2), n=10)
    tex = persp.Texture(texels.astype(np.float32))
    f32 = [a.astype(np.float32) for a in (g, uv, dx, dy)]
    assert all(a.dtype == np.float32 for a in persp.texture_backward(*f32[:1], tex, *f32[1:]))
    for k in range(4):
        args = list(f32)
        args[k] = args[k].astype(np.float64)
        out = persp.texture_backward(args[0], tex, *args[1:])
        assert all(a.dtype == np.float64 for a in out), k
    grads = persp.texture_backward(g[:, :1].repeat(2, 1), tex, uv)
    assert grads.grad_d_dx is None and grads.grad_d_dy is None and grads.grad_tex.shape == (5, 7, 2)
    # Any leading shape of uv, as texture() takes.
    grads = persp.texture_backward(g.reshape(2, 5, 2), tex, uv.reshape(2, 5, 2), dx.reshape(2, 5, 2), dy.reshape(2, 5, 2))
    assert grads.grad_uv.shape == (2, 5, 2) and grads.grad_d_dy.shape == (2, 5, 2)


def test_bad_input_raises_naming_the_argument():
    tex = persp.Texture(np.zeros((4, 4, 3), np.float32))
    uv, g = np.full((6, 2), 0.5), np.ones((6, 3))
    srgb = persp.Texture(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match=r'tex: .*color_space="linear"'):
        persp.texture_backward(g, srgb, uv)
    with pytest.raises(ValueError, match=r'tex: .*color_space="linear"'):
        persp.texture_backward(g, persp.Texture(np.zeros((4, 4, 3), np.uint8), color_space="linear"), uv)
    with pytest.raises(ValueError, match="tex: "):
        persp.texture_backward(g, persp.Texture.from_levels([tex.level(i) for i in range(tex.level_count)]), uv)
    with pytest.raises(TypeError, match="tex: "):
        persp.texture_backward(g, np.zeros((4, 4, 3), np.float32), uv)
    with pytest.raises(ValueError, match="grad_out: "):
        persp.texture_backward(np.ones((6, 2)), tex, uv)
    with pytest.raises(ValueError, match="grad_out: "):
        persp.texture_backward(np.where(np.arange(18).reshape(6, 3) == 4, np.nan, g), tex, uv)
    with pytest.raises(ValueError, match="grad_out: "):
        persp.texture_backward(np.full((6, 3), np.inf), tex, uv)
    with pytest.raises(ValueError, match="uv: "):
        persp.texture_backward(g, tex, np.full((6, 2), np.nan))
    with pytest.raises(ValueError, match="d_dx: "):
        persp.texture_backward(g, tex, uv, np.zeros((5, 2)), np.zeros((6, 2)))
    with pytest.raises(ValueError, match="d_dy: "):
        persp.texture_backward(g, tex, uv, np.zeros((6, 2)), np.full((6, 2), np.inf))
    with pytest.raises(ValueError, match="d_dx, d_dy: "):
        persp.texture_backward(g, tex, uv, np.zeros((6, 2)))
    with pytest.raises(ValueError, match="filter: "):
        persp.texture_backward(g, tex, uv, filter="cubic")
    with pytest.raises(TypeError, match="grad_out: "):
        persp.texture_backward(np.full((6, 3), "a"), tex, uv)


# ---- end to end: learn a texture from several views ---------------------------------------------


def quad_views(size=32):
    """A textured unit quad seen from four cameras (two oblique, one far: minified levels)."""
    corners = np.array([[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]])
    proj = oracle.perspective_matrix(50.0, 1.0, 0.1, 100.0)
    views = []
    for yaw, distance in [(0.0, 2.6), (0.6, 3.0), (-0.7, 2.8), (0.2, 12.0)]:
        c, s = np.cos(yaw), np.sin(yaw)
        cam = corners @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T - [0, 0, distance]
        frags = persp.rasterize(oracle.to_clip(cam, proj), tri, (size, size))
        coords, d_dx, d_dy = persp.interpolate(uv, frags, tri, derivatives=True)
        seen = frags.tri_id >= 0
        views.append((coords[seen], d_dx[seen], d_dy[seen]))
    return views


def test_learn_an_8x8_texture_from_several_views():
    """rasterize -> interpolate uv -> texture -> squared error, gradient descent on the texels."""
    rng = np.random.default_rng(0)
    truth = persp.Texture(rng.random((8, 8, 3)).astype(np.float32))
    views = quad_views()
    targets = [persp.texture(truth, *v, "trilinear", "clamp") for v in views]
    pixels = sum(len(t) for t in targets)
    texels = np.zeros((8, 8, 3), np.float32)

    def loss_and_grad(texels):
        tex = persp.Texture(texels)
        loss, grad = 0.0, np.zeros((8, 8, 3))
        for v, target in zip(views, targets):
            diff = persp.texture(tex, *v, "trilinear", "clamp").astype(np.float64) - target
            loss += np.sum(diff**2) / pixels
            grad += persp.texture_backward(2 * diff / pixels, tex, *v, "trilinear", "clamp").grad_tex
        return loss, grad

    first, _ = loss_and_grad(texels)
    for _ in range(150):
        loss, grad = loss_and_grad(texels)
        texels = (texels - 12.0 * grad).astype(np.float32)
    loss, _ = loss_and_grad(texels)
    assert first > 0.1 and loss < 1e-8 * first, (first, loss)  # 0.998 -> 3.7e-10
