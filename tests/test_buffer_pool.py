"""The recycled output memory of plain calls (persp.memory): a buffer returns to the pool only
when numpy frees every array and view of it, is never reused while referenced, and a recycled
buffer gives the same bytes as fresh memory."""

import gc

import numpy as np
import pytest

import persp

H, W = 48, 80
GBUFFER_BYTES = H * W * 24


def scene(seed):
    rng = np.random.default_rng(seed)
    pos = np.concatenate([rng.uniform(-1.2, 1.2, (300, 2)), rng.uniform(-0.9, 0.9, (300, 1)), rng.uniform(0.5, 2, (300, 1))], 1)
    pos[:, :2] *= pos[:, 3:]
    return pos.astype(np.float32), rng.integers(0, 300, (200, 3), dtype=np.int32)


@pytest.fixture(autouse=True)
def empty_pool():
    gc.collect()  # outputs of earlier tests held in reference cycles must not reach the pool mid-test
    persp.release_buffers()
    old = persp.set_buffer_pool_limit(persp.memory.DEFAULT_LIMIT)
    yield
    persp.set_buffer_pool_limit(old)
    persp.release_buffers()


def test_freed_planes_go_to_the_pool_and_come_back():
    pos, tri = scene(1)
    frags = persp.rasterize(pos, tri, (H, W))
    addresses = {a.ctypes.data for a in (frags.tri_id, frags.bary, frags.depth, frags.w)}
    del frags
    gc.collect()
    again = persp.rasterize(pos, tri, (H, W))
    assert {a.ctypes.data for a in (again.tri_id, again.bary, again.depth, again.w)} == addresses
    del again
    assert persp.release_buffers() == GBUFFER_BYTES
    assert persp.release_buffers() == 0


def test_a_referenced_buffer_is_never_reused():
    pos, tri = scene(2)
    frags = persp.rasterize(pos, tri, (H, W))
    kept = {"slice": frags.bary[::2, 1:], "view": frags.tri_id.view(np.uint32), "array": frags.depth}
    copies = {k: v.copy() for k, v in kept.items()}
    del frags
    gc.collect()
    # Only w was freed: the other planes are held by the slice, the view and the array.
    assert persp.release_buffers() == H * W * 4
    other_pos, other_tri = scene(3)
    for _ in range(3):
        persp.rasterize(other_pos, other_tri, (H, W))
        persp.interpolate(np.ones((300, 3), np.float32), persp.rasterize(other_pos, other_tri, (H, W)), other_tri)
    for k in kept:
        assert np.array_equal(kept[k], copies[k]), k


def test_recycled_memory_gives_the_bytes_of_fresh_memory():
    pos, tri = scene(4)
    attr = np.random.default_rng(5).uniform(-1, 1, (300, 3)).astype(np.float32)
    persp.set_buffer_pool_limit(0)
    fresh = persp.rasterize(pos, tri, (H, W))
    fresh_values = persp.interpolate(attr, fresh, tri)
    persp.set_buffer_pool_limit(persp.memory.DEFAULT_LIMIT)
    for seed in (6, 7):  # fill the pool with buffers holding other pictures
        other_pos, other_tri = scene(seed)
        persp.interpolate(attr, persp.rasterize(other_pos, other_tri, (H, W)), other_tri)
    gc.collect()
    # The pool now holds one G-buffer and one (H, W, 3) output: both calls take from it.
    recycled = persp.rasterize(pos, tri, (H, W))
    values = persp.interpolate(attr, recycled, tri)
    assert persp.release_buffers() == 0
    for plane in ("tri_id", "bary", "depth", "w"):
        assert getattr(recycled, plane).tobytes() == getattr(fresh, plane).tobytes(), plane
    assert values.tobytes() == fresh_values.tobytes()


def test_the_limit_bounds_the_pool():
    pos, tri = scene(8)
    persp.set_buffer_pool_limit(GBUFFER_BYTES // 2)
    for _ in range(3):
        persp.rasterize(pos, tri, (H, W))
    assert persp.release_buffers() <= GBUFFER_BYTES // 2
    persp.set_buffer_pool_limit(0)
    persp.rasterize(pos, tri, (H, W))
    assert persp.release_buffers() == 0
    with pytest.raises(ValueError, match="limit"):
        persp.set_buffer_pool_limit(-1)
    with pytest.raises(TypeError, match="limit"):
        persp.set_buffer_pool_limit(1.5)


# The other plain calls that return image-sized arrays: each output's memory comes from the
# pool when it holds a buffer of that length, and goes back to it when numpy frees it.
TEX = np.random.default_rng(9).integers(0, 256, (16, 16, 4), dtype=np.uint8)


def _uv(pos):
    return np.ascontiguousarray((pos[:, :2] / pos[:, 3:] + 1.0) * 0.7, dtype=np.float32)


def _color(tri, dtype):
    return np.random.default_rng(len(tri)).uniform(0, 1, (H, W, 3)).astype(dtype)


PLAIN_CALLS = {
    "interpolate_derivatives": lambda pos, tri, frags: persp.interpolate(_uv(pos), frags, tri, derivatives=True),
    "antialias": lambda pos, tri, frags: persp.antialias(_color(tri, np.float32), frags, pos, tri),
    "antialias_float64": lambda pos, tri, frags: persp.antialias(_color(tri, np.float64), frags, pos, tri),
    "texture_fragments": lambda pos, tri, frags: persp.texture_fragments(persp.Texture(TEX), _uv(pos), frags, tri),
    "texture": lambda pos, tri, frags: persp.texture(persp.Texture(TEX), np.random.default_rng(len(tri)).uniform(-1, 2, (H, W, 2))),
    "rasterize_lines": lambda pos, tri, frags: persp.rasterize_lines(pos, tri[:, :2], (H, W), 2.0),
    "rasterize_points": lambda pos, tri, frags: persp.rasterize_points(pos, (H, W), 3.0),
}


def planes(result):
    """The arrays a call returned (a Fragments' four planes, the values and derivatives of
    ``interpolate(..., derivatives=True)``, or the one array)."""
    if isinstance(result, persp.Fragments):
        return [result.tri_id, result.bary, result.depth, result.w]
    if isinstance(result, tuple):
        return list(result)
    return [result]


def frags_of(seed):
    pos, tri = scene(seed)
    return pos, tri, persp.rasterize(pos, tri, (H, W))


@pytest.mark.parametrize("call", PLAIN_CALLS)
def test_every_plain_output_comes_back_from_the_pool(call):
    pos, tri, frags = frags_of(10)
    first = PLAIN_CALLS[call](pos, tri, frags)
    addresses = {a.ctypes.data for a in planes(first)}
    nbytes = sum(a.nbytes for a in planes(first))
    del first
    gc.collect()
    again = PLAIN_CALLS[call](pos, tri, frags)
    assert {a.ctypes.data for a in planes(again)} == addresses
    del frags, again
    gc.collect()
    assert persp.release_buffers() == nbytes + GBUFFER_BYTES


@pytest.mark.parametrize("call", PLAIN_CALLS)
def test_an_output_still_referenced_is_never_reused(call):
    pos, tri, frags = frags_of(11)
    arrays = planes(PLAIN_CALLS[call](pos, tri, frags))
    # A slice, a view of another dtype and the array itself, each kept past the next calls.
    picked = [arrays[0], arrays[-1], arrays[len(arrays) // 2]]
    kept = [picked[0][::2, 1:], picked[1].view(np.uint8), picked[2]]
    copies = [k.copy() for k in kept]
    held = {a.ctypes.data for a in picked}
    del picked
    del arrays
    gc.collect()
    for seed in (12, 13, 14):
        other = frags_of(seed)
        for a in planes(PLAIN_CALLS[call](*other)):
            assert a.ctypes.data not in held
    for k, c in zip(kept, copies):
        assert k.tobytes() == c.tobytes()


@pytest.mark.parametrize("call", PLAIN_CALLS)
def test_recycled_outputs_hold_the_bytes_of_fresh_ones(call):
    pos, tri, frags = frags_of(15)
    persp.set_buffer_pool_limit(0)
    fresh = [a.copy() for a in planes(PLAIN_CALLS[call](pos, tri, frags))]
    persp.set_buffer_pool_limit(persp.memory.DEFAULT_LIMIT)
    pooled = set()
    for seed in (16, 17):  # fill the pool with buffers holding other outputs
        other = frags_of(seed)
        pooled |= {a.ctypes.data for a in planes(PLAIN_CALLS[call](*other)) + planes(other[2])}
        del other
    gc.collect()
    recycled = planes(PLAIN_CALLS[call](pos, tri, frags))
    assert {a.ctypes.data for a in recycled} <= pooled
    for a, b in zip(recycled, fresh):
        assert a.tobytes() == b.tobytes()
