"""persp.texture against an independent numpy implementation of the OpenGL 4.6 texture rules
(section 8.14: eq. 8.7-8.11 and table 8.20; EXT_texture_filter_anisotropic), written here from
the spec text, in float64; plus the mip chain, sRGB decoding, conventions and errors.

Tolerances: persp computes texel positions in f64 and blends in f32, so filtered values of
textures in [0, 1] agree to 1e-5. Nearest sampling is compared away from texel edges (1e-4 texel).
"""

import numpy as np
import pytest

import persp

WRAPS = ["repeat", "clamp", "mirror", "border"]
BORDER = np.array([0.25, -1.0, 2.0, 0.5])
TOL = 1e-5


# ---- the reference ------------------------------------------------------------------------


def wrap_index(i, n, mode):
    """Table 8.20 on integer texel indices; returns (index, valid) where invalid reads border."""
    if mode == "repeat":
        return np.mod(i, n), np.ones(i.shape, bool)
    if mode == "clamp":
        return np.clip(i, 0, n - 1), np.ones(i.shape, bool)
    if mode == "mirror":
        m = np.mod(i, 2 * n) - n
        mirror = np.where(m >= 0, m, -(1 + m))
        return (n - 1) - mirror, np.ones(i.shape, bool)
    valid = (i >= 0) & (i < n)
    return np.clip(i, 0, n - 1), valid


def fetch(level, i, j, wrap):
    h, w, c = level.shape
    ii, vi = wrap_index(i, w, wrap[0])
    jj, vj = wrap_index(j, h, wrap[1])
    return np.where((vi & vj)[:, None], level[jj, ii], BORDER[:c])


def ref_nearest(level, u, v, wrap):
    h, w, _ = level.shape
    return fetch(level, np.floor(u * w).astype(np.int64), np.floor(v * h).astype(np.int64), wrap)


def ref_bilinear(level, u, v, wrap):
    h, w, _ = level.shape
    x, y = u * w - 0.5, v * h - 0.5
    i0, j0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    a, b = (x - i0)[:, None], (y - j0)[:, None]
    return (
        (1 - a) * (1 - b) * fetch(level, i0, j0, wrap)
        + a * (1 - b) * fetch(level, i0 + 1, j0, wrap)
        + (1 - a) * b * fetch(level, i0, j0 + 1, wrap)
        + a * b * fetch(level, i0 + 1, j0 + 1, wrap)
    )


def ref_lod_blend(levels, lam, u, v, wrap):
    """GL_LINEAR_MIPMAP_LINEAR at level of detail lam (per point); lam <= 0 magnifies."""
    q = len(levels) - 1
    out = np.zeros((len(u), levels[0].shape[2]))
    mag = ~(lam > 0)
    out[mag] = ref_bilinear(levels[0], u[mag], v[mag], wrap)
    lam_c = np.minimum(np.where(mag, 1.0, lam), q)
    d1 = np.floor(lam_c).astype(int)
    frac = (lam_c - d1)[:, None]
    for d in range(q + 1):
        sel = ~mag & (d1 == d)
        if not sel.any():
            continue
        t1 = ref_bilinear(levels[d], u[sel], v[sel], wrap)
        t2 = ref_bilinear(levels[min(d + 1, q)], u[sel], v[sel], wrap)
        out[sel] = (1 - frac[sel]) * t1 + frac[sel] * t2
    return out


def texel_lengths(dx, dy, w, h):
    px = np.hypot(dx[:, 0] * w, dx[:, 1] * h)
    py = np.hypot(dy[:, 0] * w, dy[:, 1] * h)
    return px, py


def ref_trilinear(levels, u, v, dx, dy, wrap):
    h, w, _ = levels[0].shape
    px, py = texel_lengths(dx, dy, w, h)
    with np.errstate(divide="ignore"):
        lam = np.log2(np.maximum(px, py))  # eq. 8.7 / 8.9 with exact lengths
    return ref_lod_blend(levels, lam, u, v, wrap)


def aniso_footprint(dx, dy, w, h, max_aniso):
    px, py = texel_lengths(dx, dy, w, h)
    pmax, pmin = np.maximum(px, py), np.minimum(px, py)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.minimum(np.ceil(pmax / pmin), max_aniso)
    n = np.where(pmax == 0, 1, np.where(pmin == 0, max_aniso, n))
    with np.errstate(divide="ignore"):
        lam = np.log2(pmax / n)
    major = np.where((px >= py)[:, None], dx, dy)
    return n.astype(int), lam, major


def ref_anisotropic(levels, u, v, dx, dy, wrap, max_aniso=16):
    h, w, _ = levels[0].shape
    n, lam, major = aniso_footprint(dx, dy, w, h, max_aniso)
    out = np.zeros((len(u), levels[0].shape[2]))
    for i in range(1, max_aniso + 1):
        use = i <= n
        t = (i / (n + 1) - 0.5)[use]
        probe = ref_lod_blend(levels, lam[use], u[use] + t * major[use, 0], v[use] + t * major[use, 1], wrap)
        out[use] += probe / n[use, None]
    return out


# ---- data ----------------------------------------------------------------------------------


def random_case(rng, points=3000):
    h, w = rng.integers(1, 40, size=2)
    c = int(rng.integers(1, 5))
    image = rng.random((h, w, c)).astype(np.float32)
    uv = rng.uniform(-2.5, 3.5, size=(points, 2)).astype(np.float32)
    scale = 10.0 ** rng.uniform(-3.5, 0.5, size=(points, 1))
    dx = (rng.normal(size=(points, 2)) * scale).astype(np.float32)
    # Mostly anisotropic footprints: dy a scaled, rotated copy of dx plus noise.
    ratio = 10.0 ** rng.uniform(-2, 0.3, size=(points, 1))
    dy = (np.stack([-dx[:, 1], dx[:, 0]], 1) * ratio + rng.normal(size=(points, 2)) * scale * 0.05).astype(np.float32)
    return image, uv, dx, dy


def levels_of(tex):
    return [tex.level(i).astype(np.float64) for i in range(tex.level_count)]


def as64(*arrays):
    return [a.astype(np.float64) for a in arrays]


# ---- sampling against the reference --------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_bilinear_matches_numpy_for_every_wrap_mode(seed):
    rng = np.random.default_rng(seed)
    image, uv, _, _ = random_case(rng)
    tex = persp.Texture(image)
    u, v = as64(uv[:, 0], uv[:, 1])
    for wrap in [(a, b) for a in WRAPS for b in WRAPS]:
        got = persp.texture(tex, uv, filter="bilinear", wrap=wrap, border=BORDER)
        want = ref_bilinear(image.astype(np.float64), u, v, wrap)
        np.testing.assert_allclose(got, want, atol=TOL * 3, err_msg=f"wrap {wrap}, {image.shape}")


@pytest.mark.parametrize("seed", range(4))
def test_nearest_matches_numpy_away_from_texel_edges(seed):
    rng = np.random.default_rng(100 + seed)
    image, uv, _, _ = random_case(rng)
    h, w, _ = image.shape
    u, v = as64(uv[:, 0], uv[:, 1])
    away = (np.abs(u * w - np.round(u * w)) > 1e-4) & (np.abs(v * h - np.round(v * h)) > 1e-4)
    tex = persp.Texture(image)
    for wrap in WRAPS:
        got = persp.texture(tex, uv, filter="nearest", wrap=wrap, border=BORDER)
        want = ref_nearest(image.astype(np.float64), u, v, (wrap, wrap))
        np.testing.assert_allclose(got[away], want[away], atol=1e-7, err_msg=f"wrap {wrap}")


@pytest.mark.parametrize("seed", range(4))
def test_trilinear_and_anisotropic_match_numpy(seed):
    rng = np.random.default_rng(200 + seed)
    image, uv, dx, dy = random_case(rng)
    tex = persp.Texture(image)
    levels = levels_of(tex)
    u, v, dx64, dy64 = as64(uv[:, 0], uv[:, 1], dx, dy)
    for wrap in [("repeat", "repeat"), ("mirror", "clamp"), ("border", "repeat")]:
        got = persp.texture(tex, uv, dx, dy, filter="trilinear", wrap=wrap, border=BORDER)
        np.testing.assert_allclose(got, ref_trilinear(levels, u, v, dx64, dy64, wrap), atol=TOL, err_msg=f"trilinear {wrap}")
        for max_aniso in (16, 4):
            got = persp.texture(tex, uv, dx, dy, filter="anisotropic", wrap=wrap, border=BORDER, max_anisotropy=max_aniso)
            want = ref_anisotropic(levels, u, v, dx64, dy64, wrap, max_aniso)
            np.testing.assert_allclose(got, want, atol=TOL, err_msg=f"anisotropic x{max_aniso} {wrap}")


def test_without_derivatives_every_filter_reads_the_full_size_level():
    rng = np.random.default_rng(7)
    image, uv, _, _ = random_case(rng)
    tex = persp.Texture(image)
    bilinear = persp.texture(tex, uv, filter="bilinear")
    assert np.array_equal(persp.texture(tex, uv, filter="trilinear"), bilinear)
    assert np.array_equal(persp.texture(tex, uv, filter="anisotropic"), bilinear)


# ---- level of detail -----------------------------------------------------------------------


def constant_levels(w, h):
    """A mip chain whose level l is the constant l: trilinear output is then the LOD itself."""
    sizes = [(w, h)]
    while sizes[-1] != (1, 1):
        sizes.append((max(1, sizes[-1][0] // 2), max(1, sizes[-1][1] // 2)))
    return [np.full((lh, lw, 1), float(l), np.float32) for l, (lw, lh) in enumerate(sizes)]


@pytest.mark.parametrize("size", [(256, 256), (300, 77), (1, 64)])
def test_mip_level_follows_the_spec_formula_on_synthetic_derivatives(size):
    w, h = size
    tex = persp.Texture.from_levels(constant_levels(w, h))
    q = tex.level_count - 1
    rng = np.random.default_rng(w + h)
    n = 5000
    dx = (rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(-4, 1, size=(n, 1))).astype(np.float32)
    dy = (rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(-4, 1, size=(n, 1))).astype(np.float32)
    dx[:50] = 0  # zero and one-axis footprints
    dy[:25] = 0
    dx[50:60, 1] = 0
    uv = rng.random((n, 2)).astype(np.float32)
    dx64, dy64 = as64(dx, dy)
    # OpenGL 4.6 eq. 8.7 / 8.9: rho = max(|(du/dx, dv/dx)|, |(du/dy, dv/dy)|) in texels.
    rho = np.maximum(np.hypot(dx64[:, 0] * w, dx64[:, 1] * h), np.hypot(dy64[:, 0] * w, dy64[:, 1] * h))
    with np.errstate(divide="ignore"):
        want = np.clip(np.log2(rho), 0, q)
    got = persp.texture(tex, uv, dx, dy, filter="trilinear", wrap="clamp")[:, 0]
    np.testing.assert_allclose(got, want, atol=1e-5)
    # Anisotropic: every probe at lambda = log2(P_max / N), N = min(ceil(P_max / P_min), 16).
    _, lam, _ = aniso_footprint(dx64, dy64, w, h, 16)
    got = persp.texture(tex, uv, dx, dy, filter="anisotropic", wrap="clamp")[:, 0]
    np.testing.assert_allclose(got, np.clip(lam, 0, q), atol=1e-5)
    assert len(np.unique(np.floor(want))) >= min(q, 5), "the derivatives should span several levels"


def test_known_levels():
    tex = persp.Texture.from_levels(constant_levels(64, 64))
    uv = np.full((4, 2), 0.5, np.float32)
    texels = np.array([[0.5, 0], [1, 0], [4, 0], [2**10, 0]], np.float32) / 64  # per pixel
    got = persp.texture(tex, uv, texels, np.zeros_like(texels))[:, 0]
    np.testing.assert_allclose(got, [0, 0, 2, 6], atol=1e-6)  # magnified, 1:1, 4:1, past the last level


# ---- the mip chain and decoding ------------------------------------------------------------


def area_average(image, w2, h2):
    """Exact area averaging by upsampling: repeat each texel (w2 x h2) times, then average blocks
    of (w x h) -- every new texel gets the mean over exactly its footprint."""
    h, w, _ = image.shape
    big = np.repeat(np.repeat(image.astype(np.float64), h2, axis=0), w2, axis=1)
    return big.reshape(h2, h, w2, w, -1).mean(axis=(1, 3))


@pytest.mark.parametrize("shape", [(8, 8, 1), (7, 5, 3), (1, 9, 2), (33, 20, 4)])
def test_mip_chain_is_the_area_average_with_opengl_sizes(shape):
    rng = np.random.default_rng(sum(shape))
    image = rng.random(shape).astype(np.float32)
    tex = persp.Texture(image)
    h, w, _ = shape
    expected_levels = int(np.floor(np.log2(max(h, w)))) + 1
    assert tex.level_count == expected_levels
    prev = image
    for l in range(1, tex.level_count):
        level = tex.level(l)
        h2, w2 = max(1, h >> l), max(1, w >> l)
        assert level.shape == (h2, w2, shape[2])
        np.testing.assert_allclose(level, area_average(prev, w2, h2), atol=1e-6)
        prev = level
    np.testing.assert_allclose(tex.level(tex.level_count - 1)[0, 0], image.mean(axis=(0, 1)), atol=1e-5)


def test_srgb_is_decoded_before_filtering_and_alpha_stays_linear():
    values = np.arange(256, dtype=np.uint8)
    rgba = np.stack([values, values, values, values], -1).reshape(16, 16, 4)
    tex = persp.Texture(rgba)  # uint8: sRGB by default
    c = values / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).reshape(16, 16)
    level0 = tex.level(0)
    np.testing.assert_allclose(level0[..., 0], linear, atol=1e-6)
    np.testing.assert_allclose(level0[..., 3], c.reshape(16, 16), atol=1e-6)
    # Level 1 averages linear values, not encoded ones.
    np.testing.assert_allclose(tex.level(1)[..., 0], area_average(linear[..., None], 8, 8)[..., 0], atol=1e-6)
    la = persp.Texture(np.stack([values, values], -1).reshape(16, 16, 2))
    np.testing.assert_allclose(la.level(0)[..., 1], c.reshape(16, 16), atol=1e-6)
    lin = persp.Texture(rgba, color_space="linear")
    np.testing.assert_allclose(lin.level(0)[..., 0], c.reshape(16, 16), atol=1e-6)


def test_uv_convention_top_left_origin_and_flip_v():
    # Row 0 (top) is 0, row 1 is 1: v near 0 reads the top row.
    tex = persp.Texture(np.array([[0.0], [1.0]], np.float32))
    got = persp.texture(tex, [[0.5, 0.1], [0.5, 0.9]], filter="nearest")[:, 0]
    assert got.tolist() == [0.0, 1.0]
    obj_uv = np.array([[0.5, 0.75], [0.5, 0.25]])  # OBJ: v up from the bottom
    assert persp.texture(tex, persp.flip_v(obj_uv), filter="nearest")[:, 0].tolist() == [0.0, 1.0]
    np.testing.assert_array_equal(persp.flip_v(persp.flip_v(obj_uv)), obj_uv)


def test_output_shape_and_thread_count_independence():
    rng = np.random.default_rng(3)
    image, uv, dx, dy = random_case(rng, points=6 * 5000)
    tex = persp.Texture(image)
    shaped = [a.reshape(6, 5000, 2) for a in (uv, dx, dy)]
    one = persp.texture(tex, *shaped, filter="anisotropic", threads=1)
    two = persp.texture(tex, *shaped, filter="anisotropic", threads=2)
    assert one.shape == (6, 5000, image.shape[2]) and one.dtype == np.float32
    assert np.array_equal(one, two)
    assert persp.texture(image, uv[:10]).shape == (10, image.shape[2])  # an image is accepted too


# ---- errors --------------------------------------------------------------------------------


def test_bad_inputs_raise_clear_errors():
    tex = persp.Texture(np.zeros((4, 4, 3), np.uint8))
    uv = np.zeros((3, 2), np.float32)
    with pytest.raises(ValueError, match="uv: expected a \\(..., 2\\)"):
        persp.texture(tex, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="uv_dx, uv_dy: give both"):
        persp.texture(tex, uv, uv)
    with pytest.raises(ValueError, match="uv_dy: expected the shape of uv"):
        persp.texture(tex, uv, uv, uv[:2])
    with pytest.raises(ValueError, match="uv: coordinate 1 is not finite"):
        persp.texture(tex, [[0, 0], [np.nan, 0], [0, 0]])
    with pytest.raises(ValueError, match="uv_dx: coordinate 2 is not finite"):
        persp.texture(tex, uv, [[0, 0], [0, 0], [np.inf, 0]], uv)
    with pytest.raises(ValueError, match="filter: expected \"nearest\""):
        persp.texture(tex, uv, filter="cubic")
    with pytest.raises(ValueError, match="wrap: expected \"repeat\""):
        persp.texture(tex, uv, wrap=("repeat", "tile"))
    with pytest.raises(TypeError, match="wrap"):
        persp.texture(tex, uv, wrap=3)
    with pytest.raises(ValueError, match="max_anisotropy: must be between 1 and 16"):
        persp.texture(tex, uv, filter="anisotropic", max_anisotropy=17)
    with pytest.raises(TypeError, match="max_anisotropy"):
        persp.texture(tex, uv, max_anisotropy=2.5)
    with pytest.raises(ValueError, match="border: component 0 is not finite"):
        persp.texture(tex, uv, wrap="border", border=[np.nan, 0, 0, 0])
    with pytest.raises(TypeError, match="uv: expected real numbers"):
        persp.texture(tex, np.array([["a", "b"]]))


def test_bad_textures_raise_clear_errors():
    with pytest.raises(ValueError, match="image: expected 1 to 4 channels, got 5"):
        persp.Texture(np.zeros((2, 2, 5), np.uint8))
    with pytest.raises(ValueError, match="image: width must be between 1 and 16384"):
        persp.Texture(np.zeros((2, 0, 1), np.uint8))
    with pytest.raises(ValueError, match="expected an \\(H, W\\) or \\(H, W, C\\) image"):
        persp.Texture(np.zeros(4, np.uint8))
    with pytest.raises(TypeError, match="uint8 or float32"):
        persp.Texture(np.zeros((2, 2), np.uint16))
    with pytest.raises(ValueError, match="image: texel 3 is not finite"):
        persp.Texture(np.array([[0, 0], [0, np.inf]], np.float32))
    with pytest.raises(ValueError, match="color_space: float images are linear"):
        persp.Texture(np.zeros((2, 2), np.float32), color_space="srgb")
    with pytest.raises(ValueError, match="color_space: expected \"srgb\" or \"linear\""):
        persp.Texture(np.zeros((2, 2), np.uint8), color_space="rec709")
    with pytest.raises(ValueError, match="levels: expected 3 levels for a 4 x 4 base"):
        persp.Texture.from_levels([np.zeros((4, 4)), np.zeros((2, 2))])
    with pytest.raises(ValueError, match="levels: expected level 1 of 2 x 2 texels, got 2 x 1"):
        persp.Texture.from_levels([np.zeros((4, 4)), np.zeros((2, 1)), np.zeros((1, 1))])
    with pytest.raises(ValueError, match="same channel count"):
        persp.Texture.from_levels([np.zeros((2, 2, 3)), np.zeros((1, 1, 1))])
    tex = persp.Texture(np.zeros((4, 4), np.uint8))
    with pytest.raises(IndexError, match="level: 3 is out of range, the texture has 3 levels"):
        tex.level(3)
    with pytest.raises(IndexError, match="level: -1 is out of range"):
        tex.level(-1)
