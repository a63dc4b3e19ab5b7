"""Batches (persp.batch): instanced (B, N, 4) positions and ranges of one triangle list. Each image
of a batch is the same bytes as its separate call, at every thread count; the gradients of shared
inputs are checked against float64 central differences of the independent ray cast of
test_grad_rasterize (summed over the images), and the forward ops' batched outputs against
their per-image calls."""

from __future__ import annotations

import numpy as np
import pytest

import persp
from test_grad_rasterize import TOL, central_differences, loss, soup, upstream, worst_relative_error

RES = (30, 34)


def instanced(count=3, seed=1):
    """One soup seen B ways: each image's positions moved and scaled differently."""
    pos, tri = soup(12, seed, 0.45)
    rng = np.random.default_rng(seed)
    batch = np.stack([pos * [1.0, 1.0, 1.0, rng.uniform(0.8, 1.3)] + [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 0, 0] for _ in range(count)])
    return batch.astype(np.float32), tri


def same_planes(a, b):
    for name in ("tri_id", "bary", "depth", "w"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


@pytest.mark.parametrize("threads", [1, 2])
def test_instanced_images_are_the_bytes_of_separate_calls(threads):
    pos, tri = instanced()
    frags = persp.rasterize(pos, tri, RES, threads=threads)
    assert len(frags) == 3 and frags.tri_id.shape == (3, *RES) and frags.bary.shape == (3, *RES, 3)
    for b in range(3):
        alone = persp.rasterize(pos[b], tri, RES, threads=1)
        same_planes(frags[b], alone)
        assert frags.tri_id[b].tobytes() == alone.tri_id.tobytes()
        assert frags.depth[b].tobytes() == alone.depth.tobytes()
    assert (frags.tri_id >= 0).any(axis=(1, 2)).all()


def test_ranges_draw_their_triangles_with_ids_in_the_whole_list():
    pos, tri = soup(15, 4, 0.45)
    ranges = np.array([[0, 5], [5, 10], [3, 0], [12, 3]])
    frags = persp.rasterize(pos, tri, RES, ranges=ranges)
    assert frags.tri_id.shape == (4, *RES)
    for b, (first, count) in enumerate(ranges):
        alone = persp.rasterize(pos, tri[first : first + count], RES)
        same_planes(frags[b], alone)
        ids = frags.tri_id[b]
        covered = ids >= 0
        assert np.array_equal(ids[covered], alone.tri_id[covered] + first)
        assert np.all(ids[~covered] == -1) and np.all((ids[covered] >= first) & (ids[covered] < first + count))
    assert not (frags.tri_id[2] >= 0).any(), "an empty range draws nothing"


def test_forward_ops_take_the_batch():
    pos, tri = instanced(2, seed=3)
    frags = persp.rasterize(pos, tri, RES)
    rng = np.random.default_rng(0)
    shared = rng.uniform(-1, 1, (pos.shape[1], 3)).astype(np.float32)
    own = rng.uniform(-1, 1, (2, pos.shape[1], 3)).astype(np.float32)
    uv = rng.uniform(0, 2, (pos.shape[1], 2)).astype(np.float32)
    tex = persp.Texture(rng.integers(0, 256, (16, 16, 3), dtype=np.uint8))
    values, d_dx, d_dy = persp.interpolate(shared, frags, tri, derivatives=True)
    per_image_attr = persp.interpolate(own, frags, tri)
    textured = persp.texture_fragments(tex, uv, frags, tri)
    color = persp.interpolate(shared, frags, tri)
    smooth = persp.antialias(color, frags, pos, tri)
    for b in range(2):
        one = frags[b]
        alone = persp.interpolate(shared, one, tri, derivatives=True)
        for got, want in zip((values[b], d_dx[b], d_dy[b]), alone):
            assert got.tobytes() == want.tobytes()
        assert per_image_attr[b].tobytes() == persp.interpolate(own[b], one, tri).tobytes()
        assert textured[b].tobytes() == persp.texture_fragments(tex, uv, one, tri).tobytes()
        assert smooth[b].tobytes() == persp.antialias(color[b], one, pos[b], tri).tobytes()


def test_shared_positions_get_the_sum_of_the_images_gradients():
    pos32, tri = soup(10, 7, 0.5)
    ranges = np.array([[0, 6], [4, 6], [0, 10]])
    frags = persp.rasterize(pos32, tri, RES, ranges=ranges)
    grads = [upstream(RES, seed) for seed in range(3)]
    stacked = {k: np.stack([g[k] for g in grads]) for k in grads[0]}
    got = persp.rasterize_backward(frags, pos32, tri, **stacked)
    assert got.shape == pos32.shape and got.dtype == np.float64
    pos = pos32.astype(np.float64)
    # Image b's pixels hold the ids of the whole list: the reference loss reads tri with them.
    total = lambda q: sum(loss(q, tri, frags.tri_id[b], grads[b]) for b in range(3))
    assert worst_relative_error(got, central_differences(total, pos)) < TOL


def test_per_image_gradients_are_stacked_and_attributes_summed():
    pos, tri = instanced(2, seed=5)
    frags = persp.rasterize(pos, tri, RES)
    rng = np.random.default_rng(2)
    attr = rng.uniform(-1, 1, (pos.shape[1], 2))
    grad_out = rng.standard_normal((2, *RES, 2))
    g = persp.interpolate_backward(grad_out, frags, attr, tri)
    # interpolate is linear in attr: <grad_out, f(attr + d) - f(attr)> = <grad_attr, d>, summed over the images.
    d = rng.standard_normal(attr.shape)
    lhs = float((grad_out * (persp.interpolate(attr + d, frags, tri).astype(np.float64) - persp.interpolate(attr, frags, tri))).sum())
    assert g.grad_attr.shape == attr.shape and abs(lhs - float((g.grad_attr * d).sum())) < 1e-4 * max(1.0, abs(lhs))
    assert g.grad_bary.shape == (2, *RES, 3)
    grad_pos = persp.rasterize_backward(frags, pos, tri, grad_bary=g.grad_bary)
    assert grad_pos.shape == pos.shape
    for b in range(2):
        alone = persp.interpolate_backward(grad_out[b], frags[b], attr, tri)
        assert g.grad_bary[b].tobytes() == alone.grad_bary.tobytes()
        assert grad_pos[b].tobytes() == persp.rasterize_backward(frags[b], pos[b], tri, grad_bary=alone.grad_bary).tobytes()
    color = persp.interpolate(attr, frags, tri)
    grad_color, grad_pos_aa = persp.antialias_backward(grad_out.astype(np.float32), color, frags, pos, tri)
    assert grad_color.shape == color.shape and grad_pos_aa.shape == pos.shape
    want = persp.antialias_backward(grad_out[1].astype(np.float32), color[1], frags[1], pos[1], tri)
    assert grad_pos_aa[1].tobytes() == want[1].tobytes()


def test_batched_gradients_do_not_depend_on_threads():
    pos, tri = instanced(3, seed=8)
    g = {k: np.stack([v] * 3) for k, v in upstream(RES, 1).items()}
    runs = [persp.rasterize_backward(persp.rasterize(pos, tri, RES, threads=t), pos, tri, **g, threads=t) for t in (1, 2, 2)]
    assert runs[0].tobytes() == runs[1].tobytes() == runs[2].tobytes()


def test_bad_batches_are_refused_naming_the_argument():
    pos, tri = instanced(2)
    frags = persp.rasterize(pos, tri, RES)
    with pytest.raises(ValueError, match=r"ranges\[1\]"):
        persp.rasterize(pos[0], tri, RES, ranges=[[0, 2], [10, 5]])
    with pytest.raises(ValueError, match="ranges"):
        persp.rasterize(pos[0], tri, RES, ranges=np.zeros((0, 2), int))
    with pytest.raises(ValueError, match="pos"):
        persp.rasterize(pos, tri, RES, ranges=[[0, 2]])
    with pytest.raises(ValueError, match="pos"):
        persp.rasterize(np.zeros((0, 3, 4)), tri, RES)
    with pytest.raises(TypeError, match="out"):
        persp.rasterize(pos, tri, RES, out=frags[0])
    with pytest.raises(ValueError, match="grad_depth"):
        persp.rasterize_backward(frags, pos, tri, grad_depth=np.ones((3, *RES)))
    with pytest.raises(ValueError, match="attr"):
        persp.interpolate(np.ones((3, pos.shape[1], 2)), frags, tri)
    with pytest.raises(ValueError, match="color"):
        persp.antialias(np.ones(RES), frags, pos, tri)
    ranged = persp.rasterize(pos[0], tri, RES, ranges=[[0, 4], [4, 8]])
    with pytest.raises(ValueError, match="topology"):
        persp.antialias(np.ones((2, *RES)), ranged, pos[0], tri, persp.Topology(tri))
