"""persp.texture_fragments: the G-buffer textured in one pass.

Checked against (1) the two-step path it fuses, ``interpolate(..., derivatives=True)`` then
``texture``, bit for bit on covered pixels (0 on empty ones), and (2) the numpy implementation of
the OpenGL sampling rules in ``test_texture.py`` (float64, written from the spec), fed the
interpolated coordinates and derivatives (themselves checked against ray-cast central
differences in ``test_derivatives.py``), at the same 1e-5 as ``persp.texture``. Plus ``out=`` and
the errors.
"""

import numpy as np
import pytest

import persp
from test_texture import BORDER, TOL, as64, levels_of, ref_anisotropic, ref_trilinear


def ground_plane(res=(90, 160)):
    """A plane from behind the camera (near-clipped) to far away: every level of detail."""
    pos, tri, uv = ground_plane_mesh(res[1] / res[0])
    return persp.rasterize(pos, tri, res), tri, uv


def ground_plane_mesh(aspect):
    """Clip-space corners, triangles and uv (world x, z over 4) of ``ground_plane``."""
    f, near, far = 1 / np.tan(np.radians(30)), 0.1, 1000.0
    proj = np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0], [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)], [0, 0, -1, 0]])
    world = np.array([[-200, -1.5, 5], [200, -1.5, 5], [200, -1.5, -400], [-200, -1.5, -400]], float)
    pos = (np.c_[world, np.ones(4)] @ proj.T).astype(np.float32)
    tri = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    uv = (world[:, [0, 2]] / 4).astype(np.float32)
    return pos, tri, uv


def soup(rng, n=80, res=(70, 90)):
    """Random triangles in front of the camera, overlapping."""
    centers = rng.uniform(-0.8, 0.8, (n, 1, 2))
    xy = centers + rng.normal(scale=0.25, size=(n, 3, 2))
    w = rng.uniform(0.5, 4.0, (n, 3, 1))
    z = rng.uniform(-0.9, 0.9, (n, 3, 1))
    pos = np.concatenate([xy * w, z * w, w], axis=2).reshape(-1, 4).astype(np.float32)
    tri = np.arange(3 * n).reshape(n, 3)
    uv = rng.uniform(-3, 4, (3 * n, 2)).astype(np.float32)
    return persp.rasterize(pos, tri, res), tri, uv


def two_steps(tex, uv, frags, tri, **kw):
    values, dx, dy = persp.interpolate(uv, frags, tri, derivatives=True)
    return persp.texture(tex, values, dx, dy, **kw), (values, dx, dy)


@pytest.mark.parametrize("filter", ["nearest", "bilinear", "trilinear", "anisotropic"])
def test_equals_interpolate_then_texture_bit_for_bit(filter):
    rng = np.random.default_rng(5)
    for frags, tri, uv in (ground_plane(), soup(rng)):
        covered = frags.tri_id >= 0
        assert 0.2 < covered.mean() < 0.95
        for channels in (1, 3, 4):
            tex = persp.Texture(rng.integers(0, 256, (27, 41, channels), dtype=np.uint8))
            for wrap in ("repeat", "clamp", "mirror", "border", ("repeat", "mirror")):
                kw = dict(filter=filter, wrap=wrap, border=BORDER, max_anisotropy=8)
                got = persp.texture_fragments(tex, uv, frags, tri, **kw)
                want, _ = two_steps(tex, uv, frags, tri, **kw)
                assert got.shape == frags.tri_id.shape + (channels,) and got.dtype == np.float32
                assert np.array_equal(got[covered], want[covered]), f"{filter} {wrap} {channels}"
                assert not got[~covered].any(), "empty pixels are 0"


def test_matches_the_numpy_opengl_sampler():
    rng = np.random.default_rng(8)
    frags, tri, uv = ground_plane()
    image = rng.random((50, 70, 4)).astype(np.float32)
    tex = persp.Texture(image)
    levels = levels_of(tex)
    covered = frags.tri_id >= 0
    _, (values, dx, dy) = two_steps(tex, uv, frags, tri)
    u, v, dx64, dy64 = as64(values[covered][:, 0], values[covered][:, 1], dx[covered], dy[covered])
    for wrap in (("repeat", "repeat"), ("mirror", "clamp"), ("border", "repeat")):
        got = persp.texture_fragments(tex, uv, frags, tri, "trilinear", wrap, border=BORDER)[covered]
        np.testing.assert_allclose(got, ref_trilinear(levels, u, v, dx64, dy64, wrap), atol=TOL, err_msg=f"trilinear {wrap}")
        got = persp.texture_fragments(tex, uv, frags, tri, "anisotropic", wrap, border=BORDER, max_anisotropy=4)[covered]
        np.testing.assert_allclose(got, ref_anisotropic(levels, u, v, dx64, dy64, wrap, 4), atol=TOL, err_msg=f"aniso {wrap}")


def test_out_is_written_over_and_returned_and_threads_agree():
    frags, tri, uv = ground_plane()
    tex = persp.Texture(np.random.default_rng(1).integers(0, 256, (64, 64, 4), dtype=np.uint8))
    fresh = persp.texture_fragments(tex, uv, frags, tri, threads=1)
    out = np.full(fresh.shape, np.nan, np.float32)
    assert persp.texture_fragments(tex, uv, frags, tri, threads=2, out=out) is out
    assert np.array_equal(out, fresh)
    assert np.array_equal(persp.texture_fragments(tex, uv, frags, tri.astype(np.int64)), fresh)


def test_bad_inputs_raise_clear_errors():
    frags, tri, uv = ground_plane((20, 30))
    tex = persp.Texture(np.zeros((4, 4, 3), np.uint8))
    h, w = frags.tri_id.shape
    with pytest.raises(IndexError, match="uv"):
        persp.texture_fragments(tex, uv[:3], frags, tri)  # vertex 3 has no uv
    with pytest.raises(ValueError, match="uv"):
        persp.texture_fragments(tex, uv[:, :1], frags, tri)
    with pytest.raises(ValueError, match="uv"):
        persp.texture_fragments(tex, np.where(np.arange(4)[:, None] == 2, np.nan, uv), frags, tri)
    with pytest.raises(ValueError, match="tri"):
        persp.texture_fragments(tex, uv, frags, tri[:1])
    with pytest.raises(TypeError, match="frags"):
        persp.texture_fragments(tex, uv, frags.tri_id, tri)
    with pytest.raises(ValueError, match="filter"):
        persp.texture_fragments(tex, uv, frags, tri, filter="cubic")
    with pytest.raises(ValueError, match="max_anisotropy"):
        persp.texture_fragments(tex, uv, frags, tri, max_anisotropy=0)
    with pytest.raises(ValueError, match="out"):
        persp.texture_fragments(tex, uv, frags, tri, out=np.zeros((h, w, 4), np.float32))  # 3 channels
    with pytest.raises(TypeError, match="out"):
        persp.texture_fragments(tex, uv, frags, tri, out=np.zeros((h, w, 3)))
    with pytest.raises(ValueError, match="out"):
        persp.texture_fragments(tex, uv, frags, tri, out=np.zeros((h, w, 6), np.float32)[..., ::2])
    bad = persp.rasterize(*ground_plane_mesh(1.5)[:2], (20, 30))
    bad.tri_id[5, 7] = 9
    with pytest.raises(IndexError, match=r"frags.tri_id: pixel 157 refers to triangle 9"):
        persp.texture_fragments(tex, uv, bad, tri)



@pytest.mark.parametrize("filter", ["bilinear", "trilinear", "anisotropic"])
def test_simd_and_portable_kernels_give_identical_bytes(filter):
    """The AVX2 kernels (streamed interpolation, eight-sample texturing of four-channel
    power-of-two repeat textures) against the portable code they twin."""
    rng = np.random.default_rng(9)
    frags, tri, uv = ground_plane((120, 200))
    tex = persp.Texture(rng.integers(0, 256, (64, 32, 4), dtype=np.uint8))
    for simd in (True, False):
        values, dx, dy = persp.interpolate(uv, frags, tri, derivatives=True, simd=simd)
        plain = persp.interpolate(uv, frags, tri, simd=simd)
        sampled = persp.texture(tex, values, dx, dy, filter, simd=simd)
        fused = persp.texture_fragments(tex, uv, frags, tri, filter, simd=simd)
        if simd:
            fast = (values, dx, dy, plain, sampled, fused)
    for a, b in zip(fast, (values, dx, dy, plain, sampled, fused)):
        assert a.tobytes() == b.tobytes()
    assert (fused > 0).any()
