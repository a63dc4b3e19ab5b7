"""Lines and points from Python: values against a float64 numpy reference, the diamond-exit rule
on named cases, drawing over triangles, wireframes, interpolation, errors and determinism.

The reference (``closest_point``) is written from the definition: for a pixel center c, the point
of the segment whose projection is closest to c along the segment's screen direction (clamped to
the image of its visible part), found by solving one linear equation in clip space after clipping
the segment to -w <= z <= w by interval arithmetic. It shares nothing with persp's plane setup.
"""

from __future__ import annotations

import numpy as np
import pytest

import persp
from oracle import perspective_matrix, to_clip


def visible_range(a, b):
    lo, hi = 0.0, 1.0
    for c0, c1 in ((a[2] + a[3], b[2] + b[3]), (a[3] - a[2], b[3] - b[2])):
        slope = c1 - c0
        if slope > 0:
            lo = max(lo, -c0 / slope)
        elif slope < 0:
            hi = min(hi, -c0 / slope)
        elif c0 < 0:
            return None
    return (lo, hi) if lo < hi else None


def to_pixel(p, height, width):
    return np.array([(p[0] / p[3] + 1) * 0.5 * width, (1 - p[1] / p[3]) * 0.5 * height])


def closest_point(a, b, rows, cols, height, width):
    """Reference (t, t_affine, depth, w, inside) at the centers of pixels (rows, cols) for segment
    a-b; ``inside`` is False where the center projects beyond an end of the visible part."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    t0, t1 = visible_range(a, b)
    p0 = to_pixel(a + t0 * (b - a), height, width)
    p1 = to_pixel(a + t1 * (b - a), height, width)
    d = p1 - p0
    centers = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    s = ((centers - p0) @ d) / (d @ d)
    inside = (s >= 0) & (s <= 1)
    s = np.clip(s, 0.0, 1.0)
    c = p0 + s[:, None] * d
    # (pixel(t) - c) . d = 0 times w(t): linear in t, with pixel(t) w = ((x + w) W/2, (w - y) H/2).
    g = lambda p: ((p[0] + p[3]) * width / 2 - c[:, 0] * p[3]) * d[0] + ((p[3] - p[1]) * height / 2 - c[:, 1] * p[3]) * d[1]
    g0, g1 = g(a), g(b)
    t = np.clip(g0 / (g0 - g1), t0, t1)
    p = a[None, :] + t[:, None] * (b - a)[None, :]
    return t, t0 + s * (t1 - t0), p[:, 2] / p[:, 3], p[:, 3], inside


def camera(aspect, near=0.5, far=50.0):
    return perspective_matrix(60.0, aspect, near, far)


def random_segments(rng, count, aspect, behind=0.0):
    """Camera-space segments in front of the camera (a fraction ``behind`` with one end behind it)."""
    z = -rng.uniform(0.8, 30.0, size=(count, 2))
    if behind:
        k = int(count * behind)
        z[:k, 1] = rng.uniform(0.2, 5.0, size=k)
    half = np.abs(z) * 0.6
    x = rng.uniform(-1, 1, size=(count, 2)) * half * aspect
    y = rng.uniform(-1, 1, size=(count, 2)) * half
    cam = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    return cam, np.arange(2 * count).reshape(count, 2)


def test_values_match_the_float64_reference_and_differ_from_affine(record_error):
    h, w = 120, 200
    rng = np.random.default_rng(4)
    cam, seg = random_segments(rng, 200, w / h, behind=0.2)
    pos = to_clip(cam, camera(w / h)).astype(np.float32)
    errs = {"t": 0.0, "depth": 0.0, "w_rel": 0.0, "affine_gap": 0.0}
    covered = 0
    for width in (1.0, 2.5):
        for s in range(len(seg)):
            frags = persp.rasterize_lines(pos, seg[s : s + 1], (h, w), width)
            rows, cols = np.nonzero(frags.tri_id == 0)
            if rows.size == 0:
                continue
            covered += rows.size
            t, t_aff, depth, ww, _ = closest_point(pos[seg[s, 0]], pos[seg[s, 1]], rows, cols, h, w)
            bary = frags.bary[rows, cols].astype(np.float64)
            assert np.all(bary[:, 2] == 0)
            errs["t"] = max(errs["t"], np.abs(bary[:, 1] - t).max(), np.abs(bary[:, 0] - (1 - t)).max())
            errs["depth"] = max(errs["depth"], np.abs(frags.depth[rows, cols] - depth).max())
            errs["w_rel"] = max(errs["w_rel"], np.abs(frags.w[rows, cols] / ww - 1).max())
            errs["affine_gap"] = max(errs["affine_gap"], np.abs(t_aff - t).max())
    record_error("lines vs closest-point reference", **errs)
    assert covered > 10_000
    assert errs["t"] < 1e-7 and errs["depth"] < 1e-7 and errs["w_rel"] < 2e-7, errs
    assert errs["affine_gap"] > 0.3, "screen-linear t should be far from the perspective-correct one"


def test_interpolate_with_padded_segments_perspective_and_affine():
    h, w = 96, 128
    rng = np.random.default_rng(9)
    cam, seg = random_segments(rng, 60, w / h, behind=0.3)
    pos = to_clip(cam, camera(w / h)).astype(np.float32)
    attr = cam.astype(np.float32)  # linear in 3D, so the exact answer is known
    frags = persp.rasterize_lines(pos, seg, (h, w))
    padded = np.c_[seg, seg[:, 1]]
    persp_vals = persp.interpolate(attr, frags, padded)
    affine_vals = persp.interpolate(attr, frags, padded, mode="affine")
    checked = 0
    for s in range(len(seg)):
        rows, cols = np.nonzero(frags.tri_id == s)
        if rows.size == 0:
            continue
        t, t_aff, _, _, inside = closest_point(pos[seg[s, 0]], pos[seg[s, 1]], rows, cols, h, w)
        a, b = attr[seg[s, 0]].astype(np.float64), attr[seg[s, 1]].astype(np.float64)
        want = a + t[:, None] * (b - a)
        want_aff = a + t_aff[:, None] * (b - a)
        np.testing.assert_allclose(persp_vals[rows, cols], want, rtol=1e-5, atol=2e-5)
        # Affine mode on a near-clipped segment is linear over its visible piece and, unlike the
        # perspective mode, not clamped at its end pixels (docs/lines.md): compare inside it.
        clipped = visible_range(pos[seg[s, 0]].astype(np.float64), pos[seg[s, 1]].astype(np.float64)) != (0.0, 1.0)
        keep = inside if clipped else np.ones_like(inside)
        np.testing.assert_allclose(affine_vals[rows, cols][keep], want_aff[keep], rtol=1e-5, atol=2e-5)
        checked += rows.size
    assert checked > 1000


def at_pixels(points, h, w):
    """Clip positions (w = 1) of pixel coordinates that are multiples of 1/256 (exact in f32)."""
    p = np.asarray(points, np.float64)
    return np.c_[2 * p[:, 0] / w - 1, 1 - 2 * p[:, 1] / h, np.zeros(len(p)), np.ones(len(p))].astype(np.float32)


@pytest.mark.parametrize(
    "a, b, pixels",
    [
        ((0.5, 0.5), (5.5, 0.5), [(0, c) for c in range(5)]),  # horizontal, half-open
        ((0.5, 1.0), (4.5, 1.0), [(0, c) for c in range(4)]),  # on a row border: the row above
        ((2.0, 0.5), (2.0, 4.5), [(r, 1) for r in range(4)]),  # on a column border: the left one
        ((0.5, 0.5), (4.5, 4.5), [(k, k) for k in range(4)]),  # diagonal, x-major
        ((0.0, 4.0), (4.0, 0.0), [(0, 3), (1, 2), (2, 1), (3, 0)]),  # through pixel corners
        ((0.7, 0.5), (3.7, 0.5), [(0, 0), (0, 1), (0, 2)]),  # start inside its diamond
        ((0.9, 0.1), (4.9, 0.1), [(0, 1), (0, 2), (0, 3), (0, 4)]),  # start outside every diamond
        ((0.4, 0.5), (0.6, 0.5), []),  # within one diamond
    ],
)
def test_diamond_exit_named_cases(a, b, pixels):
    frags = persp.rasterize_lines(at_pixels([a, b], 16, 16), [[0, 1]], (16, 16))
    assert sorted(zip(*map(list, np.nonzero(frags.tri_id == 0)))) == pixels


def test_closed_polyline_draws_each_pixel_once():
    h = w = 64
    k = np.arange(24)
    verts = np.c_[32 + 25 * np.cos(k * np.pi / 12), 32 + 25 * np.sin(k * np.pi / 12)]
    verts = np.floor(verts) + 0.5  # pixel centers
    pos = at_pixels(verts, h, w)
    seg = np.c_[k, (k + 1) % 24]
    counts = np.zeros((h, w), int)
    for s in seg:
        counts += persp.rasterize_lines(pos, [s], (h, w)).tri_id == 0
    assert counts.max() == 1
    joints = counts[verts[:, 1].astype(int), verts[:, 0].astype(int)]
    assert np.all(joints == 1)
    # One call draws the same pixels.
    assert np.array_equal(persp.rasterize_lines(pos, seg, (h, w)).tri_id >= 0, counts == 1)


def test_points_are_squares_with_weights_one_zero_zero():
    h = w = 32
    pos = at_pixels([(5.25, 7.75), (20.0, 20.0), (10.5, 25.5)], h, w)
    pos[:, 2] = [0.1, 0.2, 0.3]
    for size, n in ((1.0, 1), (2.0, 4), (3.0, 9)):
        frags = persp.rasterize_points(pos, (h, w), size)
        for i in range(3):
            assert (frags.tri_id == i).sum() == n
        hit = frags.tri_id >= 0
        assert np.all(frags.bary[hit] == [1, 0, 0])
        np.testing.assert_array_equal(frags.w[hit], 1.0)
        np.testing.assert_allclose(frags.depth[hit], pos[frags.tri_id[hit], 2], atol=1e-7)
    # Size 1 covers the pixel whose half-open square [x - 1/2, x + 1/2) holds its center.
    frags = persp.rasterize_points(pos, (h, w))
    assert frags.tri_id[7, 5] == 0 and frags.tri_id[19, 19] == 1 and frags.tri_id[25, 10] == 2
    colors = persp.interpolate(np.arange(3.0), frags, np.repeat(np.arange(3)[:, None], 3, axis=1))
    assert colors[19, 19] == 1.0
    # Behind the camera or beyond the far plane: not drawn.
    hidden = np.array([[0, 0, 0.5, -1], [0, 0, 2.0, 1]], np.float32)
    assert np.all(persp.rasterize_points(hidden, (h, w)).tri_id == -1)


def grid_mesh(n, aspect):
    u, v = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    cam = np.stack([-3 + 6 * u + 0.7 * v, -1.5 + 2.5 * v, -2 - 10 * v], axis=-1).reshape(-1, 3)
    i = np.arange(n)
    base = (i[:, None] * (n + 1) + i[None, :]).ravel()
    tri = np.r_[np.c_[base, base + 1, base + n + 2], np.c_[base, base + n + 2, base + n + 1]]
    return to_clip(cam, camera(aspect)).astype(np.float32), tri, cam


def test_lines_over_triangles_share_one_buffer():
    h, w = 90, 120
    pos, tri, cam = grid_mesh(2, w / h)
    frags = persp.rasterize(pos, tri, (h, w))
    before = {k: getattr(frags, k).copy() for k in ("tri_id", "bary", "depth", "w")}
    T = frags.triangle_count
    seg = persp.mesh_edges(tri)
    alone = persp.rasterize_lines(pos, seg, (h, w))
    out = persp.rasterize_lines(pos, seg, (h, w), over=frags, depth_bias=0.01)
    assert out is frags and frags.triangle_count == T + len(seg)
    lines = frags.tri_id >= T
    assert np.array_equal(lines, alone.tri_id >= 0), "with a large enough bias every edge pixel shows"
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(frags, k)[~lines], v[~lines])
    np.testing.assert_array_equal(frags.bary[lines], alone.bary[lines])
    # Interpolation over the mixed buffer: triangles and padded segments stacked.
    attr = cam.astype(np.float32)
    mixed = persp.interpolate(attr, frags, np.r_[tri, np.c_[seg, seg[:, 1]]])
    np.testing.assert_allclose(mixed[lines], persp.interpolate(attr, alone, np.c_[seg, seg[:, 1]])[lines], atol=1e-6)
    tris = persp.interpolate(attr, persp.rasterize(pos, tri, (h, w)), tri)
    np.testing.assert_array_equal(mixed[~lines], tris[~lines])


def test_wireframe_shows_the_edges_on_the_surface():
    h, w = 150, 200
    pos, tri, _ = grid_mesh(6, w / h)
    seg = persp.mesh_edges(tri)
    assert len(seg) == 6 * 7 * 2 + 36
    alone = persp.rasterize_lines(pos, seg, (h, w))
    frags = persp.draw_wireframe(pos, tri, persp.rasterize(pos, tri, (h, w)))
    assert np.array_equal(frags.tri_id >= len(tri), alone.tri_id >= 0)
    # With a small constant bias only, the steep parts of the surface hide their edges.
    plain = persp.rasterize_lines(pos, seg, (h, w), over=persp.rasterize(pos, tri, (h, w)), depth_bias=1e-6)
    assert (plain.tri_id >= len(tri)).sum() < (alone.tri_id >= 0).sum() - 50


def test_mesh_edges_are_distinct_in_first_met_order():
    np.testing.assert_array_equal(persp.mesh_edges([[0, 1, 2], [2, 1, 3]]), [[0, 1], [1, 2], [2, 0], [1, 3], [3, 2]])
    assert persp.mesh_edges(np.zeros((0, 3), int)).shape == (0, 2)


def test_segments_with_an_end_behind_the_camera_are_clipped():
    h, w = 64, 64
    cam = np.array([[-1.0, 0.3, -4.0], [2.0, -0.4, 3.0]])
    pos = to_clip(cam, camera(1.0)).astype(np.float32)
    frags = persp.rasterize_lines(pos, [[0, 1]], (h, w))
    hit = frags.tri_id == 0
    assert hit.sum() > 10
    t_near = (pos[0, 2] + pos[0, 3]) / ((pos[0, 2] + pos[0, 3]) - (pos[1, 2] + pos[1, 3]))
    assert frags.bary[hit][:, 1].max() <= t_near + 1e-6
    assert np.all(frags.w[hit] > 0) and np.all(np.abs(frags.depth[hit]) <= 1)


def test_same_bytes_for_every_thread_count():
    h, w = 100, 150
    rng = np.random.default_rng(1)
    cam, seg = random_segments(rng, 2000, w / h, behind=0.1)
    pos = to_clip(cam, camera(w / h)).astype(np.float32)
    ref = persp.rasterize_lines(pos, seg, (h, w), 2.0, threads=1, simd=False)
    for threads in (2, 3, 7):
        got = persp.rasterize_lines(pos, seg, (h, w), 2.0, threads=threads)
        for k in ("tri_id", "bary", "depth", "w"):
            assert getattr(got, k).tobytes() == getattr(ref, k).tobytes(), (threads, k)


def test_bad_arguments_raise_naming_the_culprit():
    pos = np.array([[0, 0, 0, 1], [0.5, 0.5, 0, 1]], np.float32)
    with pytest.raises(IndexError, match="seg: segment 0 refers to vertex 2"):
        persp.rasterize_lines(pos, [[0, 2]], (8, 8))
    with pytest.raises(ValueError, match=r"seg: expected an \(M, 2\) array"):
        persp.rasterize_lines(pos, [[0, 1, 1]], (8, 8))
    for bad in (0.0, -1.0, float("nan"), 1e9):
        with pytest.raises(ValueError, match="width:"):
            persp.rasterize_lines(pos, [[0, 1]], (8, 8), bad)
    with pytest.raises(TypeError, match="width:"):
        persp.rasterize_lines(pos, [[0, 1]], (8, 8), "wide")
    with pytest.raises(ValueError, match="depth_bias:"):
        persp.rasterize_lines(pos, [[0, 1]], (8, 8), depth_bias=float("inf"))
    with pytest.raises(ValueError, match="size:"):
        persp.rasterize_points(pos, (8, 8), 0)
    with pytest.raises(ValueError, match="pos: vertex 1 is not finite"):
        persp.rasterize_points(np.array([[0, 0, 0, 1], [np.nan, 0, 0, 1]]), (8, 8))
    with pytest.raises(TypeError, match="over: expected a persp.Fragments"):
        persp.rasterize_lines(pos, [[0, 1]], (8, 8), over=np.zeros((8, 8)))
    with pytest.raises(ValueError, match=r"over: expected Fragments of resolution \(8, 8\)"):
        persp.rasterize_lines(pos, [[0, 1]], (8, 8), over=persp.rasterize_lines(pos, [[0, 1]], (4, 4)))
    tri = np.array([[0, 1, 1]])
    with pytest.raises(ValueError, match="frags: expected the fragments of this mesh's 1 triangles"):
        persp.draw_wireframe(pos, tri, persp.rasterize_lines(pos, [[0, 1], [1, 0]], (8, 8)))
    with pytest.raises(IndexError, match="tri: triangle 0 refers to vertex -1"):
        persp.mesh_edges([[0, 1, -1]])
