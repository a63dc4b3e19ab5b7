"""The Python API of rasterize / interpolate: output types, accepted inputs, threads, SIMD, out=,
and that the GIL is released. Exactness is in test_accuracy.py; here the references are the
documented contract (shapes, dtypes, empty values) and byte equality between equivalent calls.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import persp

H, W = 48, 64


def scene(n=300, seed=0):
    """A seeded soup of clip-space triangles, some clipped, overlapping."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.3, 4.0, (n, 1, 1)) * rng.uniform(0.8, 1.25, (n, 3, 1))
    xy = rng.uniform(-1.2, 1.2, (n, 1, 2)) + rng.uniform(-0.12, 0.12, (n, 3, 2))
    z = rng.uniform(-1.2, 1.2, (n, 3, 1))
    pos = np.concatenate([xy * w, z * w, w], axis=2).reshape(-1, 4).astype(np.float32)
    perm = rng.permutation(3 * n)  # vertices stored out of order: tri is not just arange
    tri = np.argsort(perm).reshape(n, 3).astype(np.int32)
    return pos[perm], tri


def planes(frags):
    return [frags.tri_id, frags.bary, frags.depth, frags.w]


def assert_same_bytes(a, b):
    for x, y, name in zip(planes(a), planes(b), ("tri_id", "bary", "depth", "w")):
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), f"{name} differs"


# --- outputs ---------------------------------------------------------------------------------


def test_output_shapes_dtypes_and_empty_values():
    pos, tri = scene()
    frags = persp.rasterize(pos, tri, (H, W))
    assert isinstance(frags, persp.Fragments)
    for arr, shape, dtype in (
        (frags.tri_id, (H, W), np.int32),
        (frags.bary, (H, W, 3), np.float32),
        (frags.depth, (H, W), np.float32),
        (frags.w, (H, W), np.float32),
    ):
        assert isinstance(arr, np.ndarray)
        assert arr.shape == shape and arr.dtype == dtype
        assert arr.flags.c_contiguous
    assert frags.resolution == (H, W)
    assert frags.triangle_count == len(tri)
    assert "48" in repr(frags) and "64" in repr(frags)
    empty = frags.tri_id == -1
    assert empty.any() and (~empty).any()
    assert np.all(np.isposinf(frags.depth[empty])) and np.all(np.isposinf(frags.w[empty]))
    assert np.all(frags.bary[empty] == 0)
    assert np.all((frags.tri_id >= -1) & (frags.tri_id < len(tri)))


def test_empty_mesh_gives_an_empty_image():
    frags = persp.rasterize(np.zeros((0, 4), np.float32), np.zeros((0, 3), np.int32), (5, 7))
    assert np.all(frags.tri_id == -1) and np.all(np.isposinf(frags.depth))
    out = persp.interpolate(np.zeros((0, 2)), frags, np.zeros((0, 3), np.int32))
    assert out.shape == (5, 7, 2) and np.all(out == 0)


def test_interpolate_output_shapes():
    pos, tri = scene()
    frags = persp.rasterize(pos, tri, (H, W))
    attr = np.random.default_rng(1).uniform(-1, 1, (len(pos), 4))
    for mode in ("perspective", "affine", "flat"):
        out = persp.interpolate(attr, frags, tri, mode)
        assert out.shape == (H, W, 4) and out.dtype == np.float32, mode
        assert np.all(out[frags.tri_id < 0] == 0), mode
        one = persp.interpolate(attr[:, 2], frags, tri, mode)
        assert one.shape == (H, W) and one.dtype == np.float32, mode
        assert one.tobytes() == np.ascontiguousarray(out[..., 2]).tobytes(), mode


def test_interpolate_default_mode_is_perspective():
    pos, tri = scene()
    frags = persp.rasterize(pos, tri, (H, W))
    attr = np.random.default_rng(1).uniform(-1, 1, (len(pos), 2))
    default = persp.interpolate(attr, frags, tri)
    assert default.tobytes() == persp.interpolate(attr, frags, tri, "perspective").tobytes()
    assert default.tobytes() != persp.interpolate(attr, frags, tri, "affine").tobytes()


# --- array-likes -----------------------------------------------------------------------------


def _read_only(a):
    a = a.copy()
    a.flags.writeable = False
    return a


def test_array_likes_give_the_same_bytes():
    pos, tri = scene(60)
    ref = persp.rasterize(pos, tri, (H, W))
    variants = {
        "lists": (pos.tolist(), tri.tolist()),
        "float64 pos, int64 tri": (pos.astype(np.float64), tri.astype(np.int64)),
        "uint32 tri": (pos, tri.astype(np.uint32)),
        "uint16 tri": (pos, tri.astype(np.uint16)),
        "integral float tri": (pos, tri.astype(np.float64)),
        "Fortran order": (np.asfortranarray(pos), np.asfortranarray(tri)),
        "non-contiguous": (np.repeat(pos, 2, axis=0)[::2], np.repeat(tri, 2, axis=1)[:, ::2]),
        "transposed views": (np.ascontiguousarray(pos.T).T, np.ascontiguousarray(tri.T).T),
        "tuples": (tuple(map(tuple, pos.tolist())), tuple(map(tuple, tri.tolist()))),
        "big-endian": (pos.astype(">f4"), tri.astype(">i4")),
        "big-endian 8 bytes": (pos.astype(">f8"), tri.astype(">i8")),
        "read-only": (_read_only(pos), _read_only(tri)),
    }
    for name, (p, t) in variants.items():
        if name == "non-contiguous":
            assert not p.flags.c_contiguous and not t.flags.c_contiguous
        got = persp.rasterize(p, t, (H, W))
        try:
            assert_same_bytes(ref, got)
        except AssertionError as e:
            raise AssertionError(f"{name}: {e}") from None


def test_numpy_integer_resolution_and_list_resolution():
    pos, tri = scene(30)
    ref = persp.rasterize(pos, tri, (H, W))
    assert_same_bytes(ref, persp.rasterize(pos, tri, (np.int64(H), np.uint16(W))))
    assert_same_bytes(ref, persp.rasterize(pos, tri, [H, W]))


def test_interpolate_array_likes_give_the_same_bytes():
    pos, tri = scene(60)
    frags = persp.rasterize(pos, tri, (H, W))
    attr = np.random.default_rng(2).uniform(-1, 1, (len(pos), 3)).astype(np.float32)
    ref = persp.interpolate(attr, frags, tri).tobytes()
    for a, t in (
        (attr.tolist(), tri.tolist()),
        (attr.astype(np.float64), tri.astype(np.int64)),
        (np.asfortranarray(attr), np.asfortranarray(tri)),
        (np.repeat(attr, 2, axis=1)[:, ::2], tri),
    ):
        assert persp.interpolate(a, frags, t).tobytes() == ref


def _unaligned(arr):
    """A C-contiguous copy of ``arr`` that starts one byte into a buffer (not aligned)."""
    buf = np.zeros(arr.nbytes + 1, np.uint8)
    out = np.frombuffer(buf.data, dtype=arr.dtype, count=arr.size, offset=1).reshape(arr.shape)
    out[...] = arr
    assert out.flags.c_contiguous and not out.flags.aligned
    return out


def test_unaligned_contiguous_arrays_give_the_same_bytes():
    """issue 18, item 11: an unaligned but C-contiguous pos was refused as "expected a
    C-contiguous array"; arrays of every input are now taken (copied) as their aligned twins."""
    pos, tri = scene(60)
    frags = persp.rasterize(pos, tri, (H, W))
    assert_same_bytes(persp.rasterize(_unaligned(pos), _unaligned(tri), (H, W)), frags)
    attr = np.random.default_rng(3).uniform(-1, 1, (len(pos), 2)).astype(np.float32)
    ref = persp.interpolate(attr, frags, tri)
    assert persp.interpolate(_unaligned(attr), frags, _unaligned(tri.astype(np.int64))).tobytes() == ref.tobytes()
    image = np.random.default_rng(4).uniform(0, 1, (8, 8, 3)).astype(np.float32)
    tex = persp.Texture(image)
    assert persp.texture(persp.Texture(_unaligned(image)), _unaligned(ref)).tobytes() == persp.texture(tex, ref).tobytes()


def test_inputs_are_not_modified():
    pos, tri = scene(60)
    pos64 = pos.astype(np.float64)
    keep_pos, keep_tri = pos64.copy(), tri.copy()
    frags = persp.rasterize(pos64, tri, (H, W))
    attr = np.ones((len(pos), 2))
    keep_attr = attr.copy()
    persp.interpolate(attr, frags, tri, "affine")
    np.testing.assert_array_equal(pos64, keep_pos)
    np.testing.assert_array_equal(tri, keep_tri)
    np.testing.assert_array_equal(attr, keep_attr)


# --- threads and SIMD ------------------------------------------------------------------------


def test_thread_counts_give_identical_bytes():
    pos, tri = scene(2000, seed=3)
    res = (301, 457)  # not a multiple of any tile size
    ref = persp.rasterize(pos, tri, res, threads=1)
    attr = np.random.default_rng(4).uniform(-1, 1, (len(pos), 3))
    ref_values = {m: persp.interpolate(attr, ref, tri, m, threads=1).tobytes() for m in ("perspective", "affine")}
    for n in (2, 5):
        frags = persp.rasterize(pos, tri, res, threads=n)
        assert_same_bytes(ref, frags)
        for mode, values in ref_values.items():
            assert persp.interpolate(attr, frags, tri, mode, threads=n).tobytes() == values, (n, mode)
    assert_same_bytes(ref, persp.rasterize(pos, tri, res))  # default count


@pytest.mark.parametrize("cull", ["none", "back", "front"])
def test_simd_and_scalar_give_identical_bytes(cull):
    pos, tri = scene(2000, seed=5)
    res = (203, 317)
    assert_same_bytes(persp.rasterize(pos, tri, res, cull, simd=True), persp.rasterize(pos, tri, res, cull, simd=False))


def _run_child(code: str, **env):
    child_env = dict(os.environ, **env)
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=child_env, timeout=120
    )


_COUNT_THREADS = """
    import os, time, numpy as np, persp
    pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
    persp.rasterize(pos, [[0, 1, 2]], (64, 64){kw})

    def count():
        names = []
        for t in os.listdir("/proc/self/task"):
            try:
                names.append(open(f"/proc/self/task/{{t}}/comm").read().strip())
            except OSError:
                pass
        return sum(n.startswith("persp-") for n in names)

    for _ in range(250):  # pool threads name themselves once they run
        if count() == {expected}:
            break
        time.sleep(0.02)
    time.sleep(0.05)
    print(count())
"""


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads through /proc")
@pytest.mark.parametrize("env, kw, expected", [("3", "", 3), ("1", "", 1), ("3", ", threads=2", 2)])
def test_persp_num_threads_is_honoured(env, kw, expected):
    """The worker pool has PERSP_NUM_THREADS threads (named persp-*), unless threads= says otherwise."""
    child = _run_child(_COUNT_THREADS.format(kw=kw, expected=expected), PERSP_NUM_THREADS=env)
    assert child.returncode == 0, child.stderr
    assert int(child.stdout.strip()) == expected


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="lists threads through /proc")
def test_every_parallel_step_runs_on_persp_threads():
    """Every call's parallel work runs on persp's own pool of the thread count it was given (or
    PERSP_NUM_THREADS), never on rayon's global pool of one thread per core: after rendering with
    antialiasing, antialiasing, building a Topology and a Texture, listing mesh edges and drawing
    a wireframe at one thread, the only thread started is persp-0."""
    child = _run_child(
        """
        import os, time, numpy as np, persp
        def threads():
            out = {}
            for t in os.listdir("/proc/self/task"):
                try:
                    out[t] = open(f"/proc/self/task/{t}/comm").read().strip()
                except OSError:
                    pass
            return out
        before = threads()
        rng = np.random.default_rng(3)
        tex = persp.Texture(rng.integers(0, 256, (64, 64, 4), dtype=np.uint8))
        lat, lon = np.meshgrid(np.linspace(0.1, 3.0, 12), np.linspace(0, 6.2, 24), indexing="ij")
        xyz = np.stack([np.sin(lat) * np.cos(lon), np.cos(lat), np.sin(lat) * np.sin(lon)], -1).reshape(-1, 3)
        tri = np.array([[r * 24 + c, r * 24 + c + 1, (r + 1) * 24 + c] for r in range(11) for c in range(23)], np.int32)
        mesh = persp.Mesh(xyz.astype(np.float32), tri, uvs=(xyz[:, :2] * 0.5 + 0.5).astype(np.float32))
        persp.render(mesh, size=(48, 64), shade="lambert", threads=1)
        pos = np.c_[xyz * 0.5, np.full(len(xyz), 1.0)].astype(np.float32)
        frags = persp.rasterize(pos, tri, (48, 64), threads=1)
        color = np.ones((48, 64, 3), np.float32) * (frags.tri_id[..., None] >= 0)
        persp.antialias(color, frags, pos, tri, persp.Topology(tri), threads=1)
        persp.antialias(color, frags, pos, tri, threads=1)
        persp.mesh_edges(tri)
        persp.texture_fragments(tex, (xyz[:, :2] * 0.5 + 0.5).astype(np.float32), frags, tri, threads=1)
        persp.draw_wireframe(pos, tri, frags, threads=1)
        time.sleep(0.2)
        print(sorted(n for t, n in threads().items() if t not in before))
        """,
        PERSP_NUM_THREADS="1",
    )
    assert child.returncode == 0, child.stderr
    assert child.stdout.strip() == "['persp-0']", child.stdout


def test_persp_num_threads_invalid_is_a_clear_error():
    child = _run_child(
        """
        import numpy as np, persp
        try:
            persp.rasterize(np.zeros((3, 4)), [[0, 1, 2]], (4, 4))
        except ValueError as e:
            print("ValueError:", e)
        """,
        PERSP_NUM_THREADS="many",
    )
    assert child.returncode == 0, child.stderr
    assert child.stdout.startswith("ValueError:") and "PERSP_NUM_THREADS" in child.stdout, child.stdout


# --- out= ------------------------------------------------------------------------------------


def test_out_reuse_gives_the_same_bytes_and_object():
    pos, tri = scene(500, seed=6)
    res = (90, 70)
    full = np.array([[-1, -1, 0.5, 1], [3, -1, 0.5, 1], [-1, 3, 0.5, 1]], np.float32)
    target = persp.rasterize(full, [[0, 1, 2]], res)  # every pixel covered: stale values everywhere
    arrays = planes(target)
    got = persp.rasterize(pos, tri, res, out=target)
    assert got is target
    for before, after in zip(arrays, planes(got)):
        assert np.shares_memory(before, after), "out= must reuse the arrays"
    fresh = persp.rasterize(pos, tri, res)
    assert (fresh.tri_id == -1).any(), "want empty pixels that must be reset"
    assert_same_bytes(fresh, got)
    assert got.triangle_count == len(tri)
    attr = np.random.default_rng(7).uniform(-1, 1, (len(pos), 2))
    for mode in ("perspective", "affine", "flat"):
        assert persp.interpolate(attr, got, tri, mode).tobytes() == persp.interpolate(attr, fresh, tri, mode).tobytes()
    # and back again, with other options
    again = persp.rasterize(pos, tri, res, "back", out=got, threads=3, simd=False)
    assert again is target
    assert_same_bytes(persp.rasterize(pos, tri, res, "back"), again)


# --- the GIL ---------------------------------------------------------------------------------


def _longest_stall_during(call):
    """Runs `call` while a Python thread ticks; returns (longest gap between ticks inside the
    call, duration of the call). With the GIL held, the gap is about the whole call."""
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())

    worker = threading.Thread(target=tick)
    worker.start()
    try:
        while len(ticks) < 1000:  # the ticker is running
            time.sleep(0.001)
        t0 = time.perf_counter()
        call()
        t1 = time.perf_counter()
    finally:
        stop.set()
        worker.join()
    inside = np.array([t0] + [t for t in ticks if t0 < t < t1] + [t1])
    return np.diff(inside).max(), t1 - t0


def test_gil_is_released_while_rendering():
    rng = np.random.default_rng(8)
    n = 100_000
    xy = rng.uniform(-1, 1, (n, 1, 2)) + rng.uniform(-0.05, 0.05, (n, 3, 2))
    pos = np.concatenate([xy, rng.uniform(-1, 1, (n, 3, 1)), np.ones((n, 3, 1))], axis=2)
    pos = pos.reshape(-1, 4).astype(np.float32)
    tri = np.arange(3 * n, dtype=np.int32).reshape(n, 3)
    res = (1024, 1024)
    frags = persp.rasterize(pos, tri, res, threads=1)  # warm up (pool, page faults)
    stall, duration = _longest_stall_during(lambda: persp.rasterize(pos, tri, res, threads=1, out=frags))
    assert stall < 0.5 * duration, f"a Python thread stalled {stall:.3f} s of a {duration:.3f} s rasterize"
    attr = rng.uniform(-1, 1, (len(pos), 8)).astype(np.float32)
    stall, duration = _longest_stall_during(lambda: persp.interpolate(attr, frags, tri, threads=1))
    assert stall < 0.5 * duration, f"a Python thread stalled {stall:.3f} s of a {duration:.3f} s interpolate"


def test_interpolate_out_reuses_the_array_and_matches_a_fresh_call():
    rng = np.random.default_rng(3)
    pos = np.concatenate([rng.uniform(-1, 1, (30, 2)), rng.uniform(-0.5, 0.5, (30, 1)), rng.uniform(1, 3, (30, 1))], 1)
    pos[:, :2] *= pos[:, 3:]
    tri = rng.integers(0, 30, (20, 3))
    attr = rng.normal(size=(30, 5)).astype(np.float32)
    frags = persp.rasterize(pos, tri, (37, 53))
    for mode in ("perspective", "affine", "flat"):
        fresh = persp.interpolate(attr, frags, tri, mode)
        out = np.full((37, 53, 5), np.nan, np.float32)  # every value must be overwritten
        got = persp.interpolate(attr, frags, tri, mode, out=out)
        assert got is out
        assert np.array_equal(out, fresh)
    one = np.full((37, 53), np.nan, np.float32)
    assert persp.interpolate(attr[:, 0], frags, tri, out=one) is one
    assert np.array_equal(one, persp.interpolate(attr[:, 0], frags, tri))
    with pytest.raises(ValueError, match="out"):
        persp.interpolate(attr, frags, tri, out=np.zeros((37, 53, 4), np.float32))
    with pytest.raises(TypeError, match="out"):
        persp.interpolate(attr, frags, tri, out=np.zeros((37, 53, 5)))
