"""Property tests (hypothesis) over random small scenes.

(a) the output planes agree on which pixels are empty; (b) covered pixels carry barycentrics that
sum to 1 and are not negative, a depth in [-1, 1] and a positive w; (c) watertightness: a jittered
grid mesh (or a fan around a shared vertex), split into two complementary sets of triangles
rendered separately, covers every pixel exactly as often as the whole mesh does; (d) away from
edges, random soups agree with the float64 ray cast of tests/oracle.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import oracle
import persp

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

resolutions = st.tuples(st.integers(1, 40), st.integers(1, 40))
culls = st.sampled_from(["none", "back", "front"])


@st.composite
def soups(draw, max_triangles=24):
    """Clip-space triangles anywhere: behind the camera, crossing the near and far planes,
    degenerate (repeated vertices), huge."""
    n = draw(st.integers(1, max_triangles))
    coord = st.one_of(
        st.floats(-3, 3, width=32),
        st.sampled_from([0.0, 1.0, -1.0, 0.5]),
        st.floats(-1e4, 1e4, width=32),
    )
    pos = draw(hnp.arrays(np.float32, (3 * n, 4), elements=coord))
    pos[:, 3] = draw(hnp.arrays(np.float32, 3 * n, elements=st.floats(-1, 4, width=32)))
    tri = draw(hnp.arrays(np.int64, (n, 3), elements=st.integers(0, 3 * n - 1)))
    return pos, tri


def _coverage_consistent(frags, n_tri):
    empty = frags.tri_id == -1
    assert np.all((frags.tri_id >= -1) & (frags.tri_id < n_tri))
    assert np.array_equal(empty, np.isinf(frags.depth))
    assert np.array_equal(empty, np.isinf(frags.w))
    assert np.array_equal(empty, np.all(frags.bary == 0, axis=-1))
    assert np.all(np.isposinf(frags.depth[empty])) and np.all(np.isposinf(frags.w[empty]))


@SETTINGS
@given(soups(), resolutions, culls)
def test_planes_agree_on_empty_pixels(soup, resolution, cull):
    pos, tri = soup
    _coverage_consistent(persp.rasterize(pos, tri, resolution, cull), len(tri))


@SETTINGS
@given(soups(), resolutions, culls)
def test_covered_pixels_have_valid_weights_depth_and_w(soup, resolution, cull):
    """Weights sum to 1 wherever a triangle covers the pixel; they are >= -1e-5 away from edges
    (nearer, coverage decided on snapped vertices may include centers up to 1/512 pixel outside
    the exact triangle, where the exact weights are slightly negative, by design)."""
    pos, tri = soup
    frags = persp.rasterize(pos, tri, resolution, cull)
    hit = frags.tri_id >= 0
    b = frags.bary[hit].astype(np.float64)
    assert np.all(np.abs(b.sum(axis=-1) - 1) <= 1e-5)
    assert np.all(np.isfinite(frags.depth[hit])) and np.all(np.abs(frags.depth[hit]) <= 1 + 1e-6)
    assert np.all(frags.w[hit] > 0) and np.all(np.isfinite(frags.w[hit]))
    clear = oracle.render(pos, tri, resolution, cull).clear & (frags.tri_id >= 0)
    assert np.all(frags.bary[clear] >= -1e-5)


def test_covered_pixels_beyond_the_horizon_have_finite_weights():
    """A center covered only because snapping moved an edge past its plane's horizon (1/w <= 0
    there) reads as empty rather than giving non-finite weights."""
    e = -1.0 / 512
    pos = np.array([[e, e, e, 0.0], [e, e, e, 1.0], [1.0, e, e, 1.0]], np.float32)
    frags = persp.rasterize(pos, [[0, 1, 2]], (1, 1))
    hit = frags.tri_id >= 0
    assert np.all(np.isfinite(frags.w[hit])) and np.all(np.isfinite(frags.bary[hit]))
    assert np.all(np.abs(frags.bary[hit].sum(axis=-1) - 1) <= 1e-5)


# --- watertightness --------------------------------------------------------------------------


@st.composite
def grid_meshes(draw):
    """A jittered grid covering (more than) the screen, as clip-space positions and triangles.

    Vertices sit on a lattice of 1/8 pixel around pixel centers (so that many edges pass exactly
    through pixel centers and vertices land on them), jittered by less than a third of a cell so
    that the screen-space triangulation never folds. Each vertex gets its own w (perspective) and
    z; some may be before the near plane, cutting holes that both halves must agree on.
    """
    h, w = draw(resolutions)
    nx, ny = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    # lattice in pixel units; the boundary vertices stay 1 pixel outside the image
    gx = np.linspace(-1.0, w + 1.0, nx + 1)
    gy = np.linspace(-1.0, h + 1.0, ny + 1)
    cell = min((w + 2.0) / nx, (h + 2.0) / ny)
    steps = int(cell * 8 / 3)  # jitter in 1/8 pixel, less than a third of a cell
    jitter = draw(hnp.arrays(np.int64, (ny + 1, nx + 1, 2), elements=st.integers(-steps, steps)))
    jitter[[0, -1], :, :] = 0
    jitter[:, [0, -1], :] = 0
    X, Y = np.meshgrid(gx, gy)
    px = np.round(X * 8 - 4) / 8 + 0.5 + jitter[..., 0] / 8.0  # on the 1/8 lattice through centers
    py = np.round(Y * 8 - 4) / 8 + 0.5 + jitter[..., 1] / 8.0
    ndc_x = 2 * px / w - 1
    ndc_y = 1 - 2 * py / h
    nv = (nx + 1) * (ny + 1)
    if draw(st.booleans()):
        cw = np.ones(nv)
    else:
        cw = draw(hnp.arrays(np.float64, nv, elements=st.floats(0.25, 4.0)))
    z = draw(hnp.arrays(np.float64, nv, elements=st.floats(-1.5, 0.99)))  # < -1: before the near plane
    pos = np.stack([ndc_x.ravel() * cw, ndc_y.ravel() * cw, z * cw, cw], axis=1).astype(np.float32)
    idx = np.arange(nv).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    diag = draw(hnp.arrays(np.bool_, a.size, elements=st.booleans()))  # which diagonal per cell
    t1 = np.where(diag[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(diag[:, None], np.stack([a, d, c], 1), np.stack([b, d, c], 1))
    tri = np.concatenate([t1, t2])
    flip = draw(hnp.arrays(np.bool_, len(tri), elements=st.booleans()))  # winding must not matter
    tri[flip] = tri[flip][:, ::-1]
    return pos, tri, (h, w)


@st.composite
def fans(draw):
    """Triangles around one shared vertex (on a pixel center or a lattice point), covering 360
    degrees, with the rim far enough out to cover the image."""
    h, w = draw(resolutions)
    k = draw(st.integers(3, 12))
    cx = draw(st.integers(0, 8 * w)) / 8.0
    cy = draw(st.integers(0, 8 * h)) / 8.0
    angles = np.sort(draw(hnp.arrays(np.float64, k, elements=st.floats(0, 2 * np.pi), unique=True)))
    # gaps below 120 degrees: every rim chord stays 2 (w + h) from the center, outside the image
    assume(np.all(np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]])) < 2 * np.pi / 3))
    r = 4.0 * (w + h)
    px = np.concatenate([[cx], cx + r * np.cos(angles)])
    py = np.concatenate([[cy], cy + r * np.sin(angles)])
    ndc = np.stack([2 * px / w - 1, 1 - 2 * py / h], axis=1)
    pos = np.concatenate([ndc, np.zeros((k + 1, 1)), np.ones((k + 1, 1))], axis=1).astype(np.float32)
    tri = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    return pos, tri, (h, w)


def _check_split(pos, tri, resolution, in_a):
    whole = persp.rasterize(pos, tri, resolution)
    ids_a, ids_b = np.nonzero(in_a)[0], np.nonzero(~in_a)[0]
    a = persp.rasterize(pos, tri[ids_a], resolution).tri_id
    b = persp.rasterize(pos, tri[ids_b], resolution).tri_id
    both = (a >= 0) & (b >= 0)
    assert not both.any(), f"{both.sum()} pixels covered by both halves, e.g. {np.argwhere(both)[0]}"
    count = (a >= 0).astype(int) + (b >= 0)
    assert np.array_equal(count, (whole.tri_id >= 0).astype(int)), "the halves do not cover what the whole covers"
    # and by the same triangle
    merged = np.full(a.shape, -1)
    merged[a >= 0] = ids_a[a[a >= 0]]
    merged[b >= 0] = ids_b[b[b >= 0]]
    assert np.array_equal(merged, whole.tri_id)
    return whole


@SETTINGS
@given(grid_meshes(), st.data())
def test_grid_mesh_split_in_two_is_watertight(mesh, data):
    pos, tri, resolution = mesh
    in_a = data.draw(hnp.arrays(np.bool_, len(tri), elements=st.booleans()))
    whole = _check_split(pos, tri, resolution, in_a)
    z, w = pos[:, 2], pos[:, 3]
    if np.all(z >= -w):  # nothing clipped: the grid covers every pixel
        assert np.all(whole.tri_id >= 0), f"{(whole.tri_id < 0).sum()} pixels covered by no triangle"


@SETTINGS
@given(fans(), st.data())
def test_fan_split_in_two_is_watertight(fan, data):
    pos, tri, resolution = fan
    in_a = data.draw(hnp.arrays(np.bool_, len(tri), elements=st.booleans()))
    whole = _check_split(pos, tri, resolution, in_a)
    assert np.all(whole.tri_id >= 0)


# --- against the oracle ----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(soups(max_triangles=10), resolutions, culls)
def test_random_soups_match_the_ray_cast_away_from_edges(soup, resolution, cull):
    pos, tri = soup
    frags = persp.rasterize(pos, tri, resolution, cull)
    image = oracle.render(pos, tri, resolution, cull)
    m = image.clear
    np.testing.assert_array_equal(frags.tri_id[m], image.tri_id[m])
    hit = m & (image.tri_id >= 0)
    assert np.all(np.abs(frags.bary[hit] - image.bary[hit]) <= 1e-5)
    assert np.all(np.abs(frags.depth[hit] - image.depth[hit]) <= 1e-6)
