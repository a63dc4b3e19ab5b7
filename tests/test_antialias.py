"""persp.antialias and persp.antialias_backward against independent references: the exact area of
a triangle (the image-sum identity), a 16 x 16 supersampled render, central differences in
float64, a fit of a triangle to a target silhouette, and identical bytes at every thread count."""

from __future__ import annotations

import numpy as np
import pytest

import persp
from meshgen import uv_sphere


def clip_of(shape, pts, w=None):
    """Clip-space (N, 4) of pixel-index coordinates (X, Y) (pixel (r, c)'s centre is (c, r))."""
    h, wd = shape
    pts = np.asarray(pts, np.float64)
    w = np.ones(len(pts)) if w is None else np.asarray(w, np.float64)
    x = 2.0 * (pts[:, 0] + 0.5) / wd - 1.0
    y = 1.0 - 2.0 * (pts[:, 1] + 0.5) / h
    return np.stack([x * w, y * w, np.full(len(pts), 0.5) * w, w], 1)


def flat_image(frags, colors, background):
    """Each pixel the colour of its triangle, the background where empty."""
    ids = frags.tri_id
    table = np.vstack([np.asarray(background, np.float64)[None], np.asarray(colors, np.float64)])
    return table[ids + 1]


def area_of(clip):
    """The exact area, in pixels, of a triangle from its clip-space corners (w > 0)."""
    return 0.5 * abs(_cross(clip))


def _cross(clip):
    h, w = SHAPE
    X = (clip[:, 0] / clip[:, 3] + 1.0) * w / 2.0
    Y = (1.0 - clip[:, 1] / clip[:, 3]) * h / 2.0
    return (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])


SHAPE = (256, 256)


def area_gradient(clip):
    """d area / d (x, y, w) of each corner, by central differences of the exact area in float64."""
    grad = np.zeros((3, 4))
    h = 1e-7
    for v in range(3):
        for k in (0, 1, 3):
            plus, minus = clip.copy(), clip.copy()
            plus[v, k] += h
            minus[v, k] -= h
            grad[v, k] = (area_of(plus) - area_of(minus)) / (2 * h)
    return grad


def rasterized(pos, tri, shape):
    """pos rounded to float32 (what is rasterized), kept as float64, and its Fragments."""
    pos = np.asarray(pos, np.float32).astype(np.float64)
    return pos, persp.rasterize(pos, tri, shape)


@pytest.mark.parametrize("occluded", [False, True])
@pytest.mark.parametrize("perspective", [False, True])
def test_the_image_sum_moves_with_the_exact_area_times_the_colour_difference(occluded, perspective, record_error):
    # A triangle with edges of every slope, over the background or over a larger triangle behind.
    front = clip_of(SHAPE, [(30.3, 40.7), (210.1, 70.2), (95.4, 225.9)], [1.0, 1.6, 0.7] if perspective else None)
    pos, tri = front, np.array([[0, 1, 2]])
    c_front, c_back = np.array([1.0, 0.3]), np.array([0.1, 0.9])
    if occluded:
        back = clip_of(SHAPE, [(-50, -60), (330, -40), (120, 340)])
        back[:, 2] = 0.9
        pos, tri = np.vstack([front, back]), np.array([[0, 1, 2], [3, 4, 5]])
    pos, frags = rasterized(pos, tri, SHAPE)
    colors = [c_front, c_back] if occluded else [c_front]
    image = flat_image(frags, colors, c_back)
    _, grad_pos = persp.antialias_backward(np.ones_like(image), image, frags, pos, tri)
    want = area_gradient(pos[:3]) * (c_front - c_back).sum()
    worst = 0.0
    for v in range(3):
        err = np.linalg.norm(grad_pos[v] - want[v]) / np.linalg.norm(want[v])
        worst = max(worst, err)
    record_error(f"antialias image-sum identity (occluded={occluded}, perspective={perspective})", relative=worst)
    assert worst < 0.03, f"relative error {worst}"
    if occluded:
        # The back triangle's silhouette is outside the image: no gradient reaches it.
        assert np.all(grad_pos[3:] == 0)


def supersampled(pos, tri, shape, colors, background, n=16):
    h, w = shape
    frags = persp.rasterize(pos, tri, (h * n, w * n))
    return flat_image(frags, colors, background).reshape(h, n, w, n, -1).mean(axis=(1, 3))


def test_antialiasing_converges_toward_a_16x16_supersampled_render(record_error):
    shape = (64, 80)
    pos = np.vstack([
        clip_of(shape, [(5.2, 6.1), (70.3, 14.8), (22.6, 58.3)]),
        clip_of(shape, [(30.7, 2.2), (77.1, 50.6), (12.3, 40.1)]),
        clip_of(shape, [(40.5, 30.5), (60.2, 61.0), (15.9, 55.4)]),
    ])
    pos[3:6, 2], pos[6:, 2] = 0.2, -0.3
    tri = np.arange(9).reshape(3, 3)
    colors = np.array([[1.0, 0.2, 0.1], [0.1, 0.8, 0.3], [0.2, 0.3, 1.0]])
    background = np.array([0.05, 0.05, 0.1])
    pos, frags = rasterized(pos, tri, shape)
    aliased = flat_image(frags, colors, background)
    smooth = persp.antialias(aliased, frags, pos, tri)
    reference = supersampled(pos, tri, shape, colors, background)
    err_aliased = np.abs(aliased - reference).mean()
    err_aa = np.abs(smooth - reference).mean()
    record_error("antialias vs 16x16 supersampling", aliased=err_aliased, antialiased=err_aa, factor=err_aliased / err_aa)
    assert err_aa * 3.0 < err_aliased, (err_aliased, err_aa)


def test_gradients_match_central_differences_in_float64():
    shape = (40, 44)
    pos = clip_of(shape, [(5.3, 4.1), (38.2, 11.7), (14.6, 35.4)], [1.1, 0.9, 1.3])
    pos[:, :2] += 0.05 * np.sign(pos[:, :2])  # away from 0, so that +-h rounds to the same float32
    tri = np.array([[0, 1, 2]])
    pos, frags = rasterized(pos, tri, shape)
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    color = np.stack([np.sin(0.2 * xx) + 0.5, np.cos(0.15 * yy)], -1) + (frags.tri_id[..., None] >= 0)
    grad = rng.normal(size=color.shape)
    grad_color, grad_pos = persp.antialias_backward(grad, color, frags, pos, tri)
    assert grad_color.dtype == np.float64 and grad_pos.dtype == np.float64

    def loss(p):
        return float((persp.antialias(color, frags, p, tri) * grad).sum())

    h = 1e-9
    for v in range(3):
        for k in (0, 1, 3):
            plus, minus = pos.copy(), pos.copy()
            plus[v, k] += h
            minus[v, k] -= h
            fd = (loss(plus) - loss(minus)) / (2 * h)
            assert abs(fd - grad_pos[v, k]) <= 1e-5 * max(1.0, np.abs(grad_pos[v]).max()), (v, k, fd, grad_pos[v, k])
    # The forward is linear in the colours: the colour gradient is its exact adjoint.
    d = rng.normal(size=color.shape)
    lhs = float(((persp.antialias(color + d, frags, pos, tri) - persp.antialias(color, frags, pos, tri)) * grad).sum())
    assert abs(lhs - float((grad_color * d).sum())) < 1e-9 * max(1.0, abs(lhs))


def iou(pos_a, pos_b, tri, shape):
    a = persp.rasterize(pos_a, tri, shape).tri_id >= 0
    b = persp.rasterize(pos_b, tri, shape).tri_id >= 0
    return (a & b).sum() / (a | b).sum()


def test_gradient_descent_fits_a_triangle_to_a_target_silhouette():
    shape = (64, 64)
    tri = np.array([[0, 1, 2]])
    target_pos = clip_of(shape, [(12.3, 10.6), (52.8, 20.1), (24.4, 54.7)]).astype(np.float32)
    target_frags = persp.rasterize(target_pos, tri, shape)
    target = persp.antialias((target_frags.tri_id >= 0).astype(np.float32), target_frags, target_pos, tri)
    pos = clip_of(shape, [(16.0, 14.2), (48.1, 23.9), (27.9, 49.0)]).astype(np.float32)
    start = iou(pos, target_pos, tri, (512, 512))
    # Adam on x and y (numpy only).
    m, v = np.zeros((3, 2)), np.zeros((3, 2))
    for step in range(1, 301):
        frags = persp.rasterize(pos, tri, shape)
        color = (frags.tri_id >= 0).astype(np.float32)
        out = persp.antialias(color, frags, pos, tri)
        _, grad_pos = persp.antialias_backward(2.0 * (out - target), color, frags, pos, tri)
        g = grad_pos[:, :2].astype(np.float64)
        m = 0.9 * m + 0.1 * g
        v = 0.999 * v + 0.001 * g * g
        lr = 0.01 * (0.99 ** step)
        pos[:, :2] -= (lr * (m / (1 - 0.9**step)) / (np.sqrt(v / (1 - 0.999**step)) + 1e-12)).astype(np.float32)
    final = iou(pos, target_pos, tri, (512, 512))
    assert start < 0.8 and final > 0.99, (start, final)


def sphere_scene(shape, n_lat=24, n_lon=48):
    """A closed (welded) UV sphere in perspective, off-centre."""
    p, _, _, tri = uv_sphere(n_lat, n_lon)
    p, inverse = np.unique(np.round(p, 5), axis=0, return_inverse=True)
    tri = inverse.reshape(-1)[tri]
    # A perspective camera 3 units away, the sphere off-centre.
    cam = p + np.array([0.3, -0.2, -3.0], np.float32)
    f = 1.0 / np.tan(np.radians(25))
    n, fa = 0.5, 10.0
    aspect = shape[1] / shape[0]
    x, y, z = cam[:, 0] * f / aspect, cam[:, 1] * f, cam[:, 2]
    pos = np.stack([x, y, (fa + n) / (n - fa) * z + 2 * fa * n / (n - fa), -z], 1).astype(np.float32)
    return pos, tri


def test_identical_bytes_at_every_thread_count_and_run():
    shape = (90, 120)
    pos, tri = sphere_scene(shape)
    frags = persp.rasterize(pos, tri, shape)
    topo = persp.Topology(tri)
    rng = np.random.default_rng(0)
    color = rng.random(shape + (3,)).astype(np.float32)
    grad = rng.normal(size=shape + (3,)).astype(np.float32)
    ref = persp.antialias(color, frags, pos, tri, topo, threads=1)
    ref_gc, ref_gp = persp.antialias_backward(grad, color, frags, pos, tri, topo, threads=1)
    assert np.count_nonzero(ref_gp) > 50 and np.any(ref != color)
    for threads in (1, 2, 2, 3):
        for t in (topo, None):
            assert persp.antialias(color, frags, pos, tri, t, threads=threads).tobytes() == ref.tobytes()
            gc, gp = persp.antialias_backward(grad, color, frags, pos, tri, t, threads=threads)
            assert gc.tobytes() == ref_gc.tobytes() and gp.tobytes() == ref_gp.tobytes()


def test_bottom_up_rows_are_the_flipped_top_down_call():
    """rows="bottom_up" (OpenGL's row order, read and written in place) gives the bytes of a
    top-down call with every image flipped around it; interpolate too."""
    shape = (77, 101)  # not a multiple of the 16-row bands
    pos, tri = sphere_scene(shape)
    frags = persp.rasterize(pos, tri, shape)
    rng = np.random.default_rng(3)
    color = rng.random(shape + (3,)).astype(np.float32)
    grad = rng.normal(size=shape + (3,)).astype(np.float32)
    flip = lambda a: np.ascontiguousarray(a[::-1])  # noqa: E731
    out = persp.antialias(color, frags, pos, tri)
    assert np.any(out != color)
    assert persp.antialias(flip(color), frags, pos, tri, rows="bottom_up").tobytes() == flip(out).tobytes()
    gc, gp = persp.antialias_backward(grad, color, frags, pos, tri)
    gc_up, gp_up = persp.antialias_backward(flip(grad), flip(color), frags, pos, tri, rows="bottom_up")
    assert np.count_nonzero(gp) > 20 and gc_up.tobytes() == flip(gc).tobytes() and gp_up.tobytes() == gp.tobytes()
    attr = rng.random((len(pos), 2)).astype(np.float32)
    values = persp.interpolate(attr, frags, tri)
    assert persp.interpolate(attr, frags, tri, rows="bottom_up").tobytes() == flip(values).tobytes()
    target = np.full_like(values, 7.0)
    persp.interpolate(attr, frags, tri, out=target, rows="bottom_up")
    assert target.tobytes() == flip(values).tobytes()
    with pytest.raises(ValueError, match="rows"):
        persp.interpolate(attr, frags, tri, derivatives=True, rows="bottom_up")
    with pytest.raises(ValueError, match="rows"):
        persp.antialias(color, frags, pos, tri, rows="sideways")


def test_only_silhouettes_blend_on_a_closed_mesh():
    # The sphere's interior edges are no silhouettes (the fold test): with a different colour per
    # triangle, only pixels next to the outline change. (Coarse triangles: the method examines the
    # edges of the occluding pixel's own triangle only, so an outline edge of a sliver that covers
    # no pixel centre is not antialiased.)
    shape = (180, 240)
    pos, tri = sphere_scene(shape, 12, 24)
    frags = persp.rasterize(pos, tri, shape)
    covered = frags.tri_id >= 0
    color = flat_image(frags, np.random.default_rng(1).random((len(tri), 3)), [0, 0, 0])
    out = persp.antialias(color, frags, pos, tri)
    changed = np.any(out != color, axis=-1)
    interior = covered.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            interior &= np.roll(covered, shift, axis)
    assert changed.sum() > 200 and not np.any(changed & interior)


def test_topology_is_a_sorted_edge_table():
    tri = np.array([[0, 1, 2], [2, 1, 3], [3, 1, 4]])
    topo = persp.Topology(tri)
    assert (topo.triangle_count, topo.edge_count) == (3, 7)
    edges = topo.edges()
    assert edges.tolist() == sorted(map(list, {tuple(sorted((t[k], t[(k + 1) % 3]))) for t in tri.tolist() for k in range(3)}))
    with pytest.raises(IndexError, match="tri"):
        persp.Topology([[0, -1, 2]])


def test_bad_inputs_are_refused_naming_the_argument():
    shape = (20, 24)
    pos = clip_of(shape, [(2.3, 1.2), (20.4, 5.5), (8.8, 17.1), (15.0, 15.0)]).astype(np.float32)
    tri = np.array([[0, 1, 2], [1, 3, 2]])
    frags = persp.rasterize(pos, tri, shape)
    color = np.ones(shape + (3,), np.float32)
    with pytest.raises(ValueError, match="^color"):
        persp.antialias(np.ones((24, 20, 3)), frags, pos, tri)
    with pytest.raises(ValueError, match="^color"):
        persp.antialias(np.ones((20, 24, 3, 1)), frags, pos, tri)
    other = persp.rasterize(pos, tri, (21, 24))
    with pytest.raises(ValueError, match="^color"):
        persp.antialias(color, other, pos, tri)
    moved = pos.copy()
    moved[1, 0] += 0.1
    with pytest.raises(ValueError, match="^pos.*vertex 1"):
        persp.antialias(color, frags, moved, tri)
    with pytest.raises(ValueError, match="^pos"):
        persp.antialias(color, frags, pos[:3], tri[:1])
    with pytest.raises(ValueError, match="^tri.*triangle 1"):
        persp.antialias(color, frags, pos, np.array([[0, 1, 2], [1, 2, 3]]))
    with pytest.raises(ValueError, match="^topology"):
        persp.antialias(color, frags, pos, tri, persp.Topology([[0, 1, 2], [1, 2, 3]]))
    with pytest.raises(ValueError, match="^topology"):
        persp.antialias(color, frags, pos, tri, persp.Topology([[0, 1, 2]]))
    with pytest.raises(ValueError, match="^grad_out"):
        persp.antialias_backward(np.ones((20, 24, 2)), color, frags, pos, tri)
    with pytest.raises(TypeError, match="frags"):
        persp.antialias(color, None, pos, tri)
    with pytest.raises(TypeError, match="topology"):
        persp.antialias(color, frags, pos, tri, topology=tri)


def test_nan_in_the_upstream_gradient_propagates():
    shape = (32, 32)
    pos = clip_of(shape, [(3.3, 4.2), (28.4, 9.5), (10.8, 27.1)]).astype(np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, shape)
    color = (frags.tri_id >= 0).astype(np.float32)
    clean_gc, clean_gp = persp.antialias_backward(np.ones_like(color), color, frags, pos, tri)
    out = persp.antialias(color, frags, pos, tri)
    edge = np.argwhere((out != color) & (frags.tri_id >= 0))[0]
    grad = np.ones_like(color)
    grad[0, 0] = np.nan  # empty, no neighbour on the silhouette: stays local
    gc, gp = persp.antialias_backward(grad, color, frags, pos, tri)
    assert np.isnan(gc[0, 0]) and np.isnan(gc).sum() == 1 and np.array_equal(gp, clean_gp)
    grad[tuple(edge)] = np.inf  # at a blended pixel: reaches the edge's vertices
    gc, gp = persp.antialias_backward(grad, color, frags, pos, tri)
    assert not np.all(np.isfinite(gp[:, :2]))


def test_float64_colours_stay_float64_and_2d_images_stay_2d():
    shape = (16, 16)
    pos = clip_of(shape, [(1.3, 1.2), (14.4, 3.5), (5.8, 13.1)]).astype(np.float32)
    tri = np.array([[0, 1, 2]])
    frags = persp.rasterize(pos, tri, shape)
    color = (frags.tri_id >= 0).astype(np.float64)
    out = persp.antialias(color, frags, pos, tri)
    assert out.dtype == np.float64 and out.shape == shape
    out32 = persp.antialias(color.astype(np.float32), frags, pos, tri)
    assert out32.dtype == np.float32 and np.allclose(out32, out, atol=1e-6)
    gc, gp = persp.antialias_backward(np.ones(shape, np.float32), color, frags, pos, tri)
    assert gc.dtype == np.float64 and gc.shape == shape and gp.dtype == np.float32 and gp.shape == (3, 4)
