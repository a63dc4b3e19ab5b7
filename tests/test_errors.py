"""Bad inputs raise the right exception, naming the culprit, and never crash the interpreter.

Every case runs in-process (pytest.raises), and once more in child interpreters so that an abort
or a segfault shows up as a failed test instead of killing the run. Cases that currently crash
the interpreter run only in a child.

Cases marked BUG document defects found while writing these tests: they are strict xfails, so
they turn into failures (XPASS) once fixed and the mark must then be removed.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

import persp

SETUP = """
import numpy as np, persp
pos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1], [1, 1, 0.5, 1]], np.float32)
tri = np.array([[0, 1, 2], [1, 3, 2]], np.int32)
frags = persp.rasterize(pos, tri, (8, 8))
attr = np.ones((4, 2), np.float32)
def with_value(row, col, value):
    p = pos.astype(np.float64)
    p[row, col] = value
    return p
"""


@dataclass
class Case:
    id: str
    code: str  # a statement run after SETUP
    exc: type  # the exception expected
    patterns: tuple = ()  # regexes the message must match (case-insensitive)
    bug: str = ""  # non-empty: a known defect (strict xfail), with the minimal reproduction
    crashes: bool = False  # the defect kills the interpreter: run only in a child


CASES = [
    # --- non-finite vertices: which one ---
    Case("nan-vertex", "persp.rasterize(with_value(2, 1, np.nan), tri, (8, 8))", ValueError, (r"\bpos\b", r"vertex 2\b", "finite")),
    Case("inf-vertex", "persp.rasterize(with_value(3, 3, np.inf), tri, (8, 8))", ValueError, (r"\bpos\b", r"vertex 3\b")),
    Case("-inf-vertex", "persp.rasterize(with_value(0, 0, -np.inf), tri, (8, 8))", ValueError, (r"vertex 0\b",)),
    Case("float32-overflow", "persp.rasterize(with_value(1, 0, 1e300), tri, (8, 8))", ValueError, (r"vertex 1\b",)),
    # --- indices: which triangle ---
    Case("index-too-large", "persp.rasterize(pos, [[0, 1, 2], [0, 1, 2], [1, 2, 4]], (8, 8))", IndexError,
         (r"\btri\b", r"triangle 2\b", r"\b4\b")),
    Case("negative-index", "persp.rasterize(pos, [[0, 1, 2], [0, -1, 2]], (8, 8))", IndexError, (r"triangle 1\b", "-1")),
    Case("int64-index-huge", "persp.rasterize(pos, np.array([[0, 1, 2**40]]), (8, 8))", IndexError, (r"triangle 0\b",)),
    Case("uint64-index-huge", "persp.rasterize(pos, np.array([[0, 1, 2**64 - 1]], np.uint64), (8, 8))", IndexError,
         (r"\btri\b",)),
    Case("float-index-huge", "persp.rasterize(pos, np.array([[0, 1, 1e30]]), (8, 8))", IndexError,
         (r"triangle 0\b", r"1e\+?30|out of range|too large")),
    # --- shapes: which argument, what was expected ---
    Case("pos-N3", "persp.rasterize(pos[:, :3], tri, (8, 8))", ValueError, (r"\bpos\b", r"\(N, 4\)", r"\(4, 3\)")),
    Case("pos-4d", "persp.rasterize(pos[None, None], tri, (8, 8))", ValueError, (r"\bpos\b", r"\(1, 1, 4, 4\)")),
    Case("pos-1d", "persp.rasterize(pos[0], tri, (8, 8))", ValueError, (r"\bpos\b",)),
    Case("pos-ragged", "persp.rasterize([[1, 2, 3, 4], [1, 2]], tri, (8, 8))", ValueError, (r"\bpos\b",)),
    Case("tri-M2", "persp.rasterize(pos, tri[:, :2], (8, 8))", ValueError, (r"\btri\b", r"\(M, 3\)", r"\(2, 2\)")),
    Case("tri-3d", "persp.rasterize(pos, tri[None], (8, 8))", ValueError, (r"\btri\b", r"\(1, 2, 3\)")),
    Case("tri-flat", "persp.rasterize(pos, [0, 1, 2], (8, 8))", ValueError, (r"\btri\b",)),
    # --- dtypes ---
    Case("pos-complex", "persp.rasterize(pos.astype(complex), tri, (8, 8))", TypeError, (r"\bpos\b", "complex")),
    Case("pos-strings", "persp.rasterize([['a', 'b', 'c', 'd']] * 3, [[0, 1, 2]], (8, 8))", TypeError, (r"\bpos\b",)),
    Case("pos-objects", "persp.rasterize(np.array([[1, 2, 3, None]] * 3), [[0, 1, 2]], (8, 8))", TypeError, (r"\bpos\b",)),
    Case("tri-complex", "persp.rasterize(pos, tri.astype(complex), (8, 8))", TypeError, (r"\btri\b", "complex")),
    Case("tri-strings", "persp.rasterize(pos, [['0', '1', '2']], (8, 8))", TypeError, (r"\btri\b",)),
    Case("tri-fractional", "persp.rasterize(pos, [[0, 1, 2.5]], (8, 8))", TypeError, (r"\btri\b", "fractional|integer")),
    Case("tri-nan", "persp.rasterize(pos, [[0, 1, np.nan]], (8, 8))", TypeError, (r"\btri\b",)),
    Case("tri-bool", "persp.rasterize(pos, [[True, False, True]], (8, 8))", TypeError, (r"\btri\b",)),
    # --- resolution ---
    Case("res-zero", "persp.rasterize(pos, tri, (0, 8))", ValueError, (r"resolution", r"height", r"\b0\b")),
    Case("res-zero-width", "persp.rasterize(pos, tri, (8, 0))", ValueError, (r"resolution", r"width")),
    Case("res-negative", "persp.rasterize(pos, tri, (8, -3))", ValueError, (r"resolution", r"width", r"-3")),
    Case("res-side", "persp.rasterize(pos, tri, (16385, 1))", ValueError, (r"resolution", r"16384")),
    Case("res-pixels", "persp.rasterize(pos, tri, (8193, 8192))", ValueError, (r"resolution", r"pixels")),
    Case("res-2**40", "persp.rasterize(pos, tri, (2**40, 1))", ValueError, (r"resolution",)),
    Case("res-2**70", "persp.rasterize(pos, tri, (1, 2**70))", ValueError, (r"resolution",)),
    Case("res--2**70", "persp.rasterize(pos, tri, (-2**70, 1))", ValueError, (r"resolution",)),
    Case("res-float", "persp.rasterize(pos, tri, (8.0, 8))", TypeError, (r"resolution", r"height")),
    Case("res-string", "persp.rasterize(pos, tri, ('8', 8))", TypeError, (r"resolution",)),
    Case("res-bool", "persp.rasterize(pos, tri, (8, True))", TypeError, (r"resolution", r"width")),
    Case("res-3", "persp.rasterize(pos, tri, (8, 8, 8))", TypeError, (r"resolution",)),
    Case("res-int", "persp.rasterize(pos, tri, 8)", TypeError, (r"resolution",)),
    Case("res-none", "persp.rasterize(pos, tri, None)", TypeError, (r"resolution",)),
    # --- modes, threads ---
    Case("cull-unknown", "persp.rasterize(pos, tri, (8, 8), 'sideways')", ValueError, (r"\bcull\b", "sideways")),
    Case("cull-case", "persp.rasterize(pos, tri, (8, 8), 'Back')", ValueError, (r"\bcull\b",)),
    Case("cull-none-object", "persp.rasterize(pos, tri, (8, 8), None)", TypeError, (r"\bcull\b",)),
    Case("mode-unknown", "persp.interpolate(attr, frags, tri, 'cubic')", ValueError, (r"\bmode\b", "cubic")),
    Case("mode-int", "persp.interpolate(attr, frags, tri, 1)", TypeError, (r"\bmode\b",)),
    Case("threads-zero", "persp.rasterize(pos, tri, (8, 8), threads=0)", ValueError, (r"\bthreads\b",)),
    Case("threads-negative", "persp.interpolate(attr, frags, tri, threads=-2)", ValueError, (r"\bthreads\b",)),
    Case("threads-too-many", "persp.rasterize(pos, tri, (8, 8), threads=5000)", ValueError, (r"\bthreads\b",)),
    Case("threads-float", "persp.rasterize(pos, tri, (8, 8), threads=2.0)", TypeError, (r"\bthreads\b",)),
    Case("threads-2**70", "persp.rasterize(pos, tri, (8, 8), threads=2**70)", ValueError, (r"\bthreads\b",)),
    # --- interpolate ---
    Case("interp-tri-short", "persp.interpolate(attr, frags, tri[:1])", ValueError, (r"\btri\b", r"\b2\b", r"\b1\b")),
    Case("interp-tri-long", "persp.interpolate(attr, frags, np.vstack([tri, tri]))", ValueError, (r"\btri\b", r"\b4\b")),
    Case("interp-attr-rows", "persp.interpolate(attr[:3], frags, tri)", IndexError, (r"\battr\b", r"\b3\b")),
    Case("interp-attr-rows-type", "persp.interpolate(attr[:3], frags, tri)", IndexError, (r"triangle 1\b",)),
    Case("interp-attr-3d", "persp.interpolate(attr[None], frags, tri)", ValueError, (r"\battr\b",)),
    Case("interp-attr-no-channels", "persp.interpolate(np.ones((4, 0)), frags, tri)", ValueError, (r"\battr\b",)),
    Case("interp-attr-complex", "persp.interpolate(attr * 1j, frags, tri)", TypeError, (r"\battr\b",)),
    Case("interp-attr-strings", "persp.interpolate([['x']] * 4, frags, tri)", TypeError, (r"\battr\b",)),
    Case("interp-frags-type", "persp.interpolate(attr, frags.tri_id, tri)", TypeError, (r"\bfrags\b", "Fragments")),
    Case("interp-tri-oob", "persp.interpolate(attr, frags, [[0, 1, 2], [1, 7, 2]])", IndexError, (r"triangle 1\b", r"\b7\b")),
    Case("interp-tampered-tri_id", "frags.tri_id[3, 4] = 9; persp.interpolate(attr, frags, tri)", IndexError,
         (r"frags\.tri_id", r"\b9\b")),
    Case("interp-tampered-tri_id-words", "frags.tri_id[3, 4] = 9; persp.interpolate(attr, frags, tri)", IndexError,
         (r"triangle 9\b|\b9\b.*triangles",)),
    Case("interp-huge-output", "f = persp.rasterize(pos, tri, (1024, 1024)); "
         "persp.interpolate(np.zeros((4, 2**20), np.float32), f, tri)", MemoryError, (),
         crashes=True),
    # --- out= ---
    Case("out-size", "persp.rasterize(pos, tri, (8, 9), out=frags)", ValueError, (r"\bout\b", r"\(8, 9\)", r"\(8, 8\)")),
    Case("out-type", "persp.rasterize(pos, tri, (8, 8), out=np.zeros((8, 8)))", TypeError, (r"\bout\b", "Fragments")),
    Case("out-readonly", "frags.tri_id.flags.writeable = False; persp.rasterize(pos, tri, (8, 8), out=frags)", ValueError,
         (r"\bout\b|tri_id",)),
    # --- messages that name the culprit (issue 18, item 11) ---
    Case("level-2**64", "persp.Texture(np.zeros((4, 4), np.float32)).level(2**64)", IndexError, (r"\blevel\b", "out of range")),
    Case("look_at-eye-string", "persp.Camera.look_at(eye='abc')", TypeError, (r"\beye\b",)),
    Case("intrinsics-width-negative", "persp.Camera.from_intrinsics(500, 500, 320, 240, width=-640, height=480)", ValueError,
         (r"\bwidth\b", "-640")),
    Case("intrinsics-width-2**70", "persp.Camera.from_intrinsics(500, 500, 320, 240, width=2**70, height=480)", ValueError,
         (r"\bwidth\b",)),
    Case("intrinsics-width-fractional", "persp.Camera.from_intrinsics(500, 500, 320, 240, width=640.7, height=480)", TypeError,
         (r"\bwidth\b", "640.7")),
    Case("intrinsics-height-negative", "persp.Camera.from_intrinsics(500, 500, 320, 240, width=640, height=-1)", ValueError,
         (r"\bheight\b",)),
    Case("fit-aspect-zero", "persp.Camera.fit(pos[:, :3], aspect=0)", ValueError, (r"\baspect\b",)),
    Case("render-size-zero", "persp.render((pos[:, :3], tri), size=(0, 16))", ValueError, (r"\bsize\b", r"\b0\b")),
    Case("render-size-float", "persp.render((pos[:, :3], tri), size=(16, 1.5))", TypeError, (r"\bsize\b", "width")),
    Case("load_mesh-nul", "persp.load_mesh('mesh\\0.obj')", ValueError, (r"\bpath\b", "NUL")),
    Case("save-nul", "persp.save('image\\0.png', np.zeros((2, 2), np.uint8))", ValueError, (r"\bpath\b", "NUL")),
]


def _marks(case):
    return [pytest.mark.xfail(strict=True, reason=f"BUG: {case.bug}")] if case.bug else []


def _run(case):
    namespace = {}
    exec(SETUP, namespace)
    exec(case.code, namespace)


def _check_message(case, message):
    for pattern in case.patterns:
        assert re.search(pattern, message, re.IGNORECASE), f"{case.id}: {message!r} does not match {pattern!r}"


@pytest.mark.filterwarnings("ignore:overflow encountered in cast", "ignore:invalid value encountered in cast")
@pytest.mark.parametrize(
    "case", [pytest.param(c, id=c.id, marks=_marks(c)) for c in CASES if not c.crashes]
)
def test_bad_input_raises(case):
    with pytest.raises(case.exc) as info:
        _run(case)
    _check_message(case, str(info.value))


CHILD = """
import json, sys, traceback
sys.path.insert(0, {tests!r})
import test_errors as t
results = {{}}
for case in t.CASES:
    if case.id in {ids!r}:
        print("running", case.id, flush=True)
        try:
            t._run(case)
            results[case.id] = ["none", ""]
        except BaseException as e:
            results[case.id] = [type(e).__name__, str(e)]
print("RESULTS " + json.dumps(results), flush=True)
"""


def _child(ids):
    code = CHILD.format(tests=os.path.dirname(os.path.abspath(__file__)), ids=list(ids))
    env = dict(os.environ, RUST_BACKTRACE="0")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    last = [line for line in child.stdout.splitlines() if line.startswith("running ")]
    assert child.returncode == 0, (
        f"the interpreter died (exit code {child.returncode}) during {last[-1] if last else '?'}:\n"
        f"{child.stderr[-2000:]}"
    )
    line = [line for line in child.stdout.splitlines() if line.startswith("RESULTS ")][-1]
    return json.loads(line[len("RESULTS "):])


def test_no_bad_input_crashes_the_interpreter():
    """All the (non-crashing) cases in one child interpreter: it must exit normally and raise the
    same exception types as in-process (a bug case may raise another type, but must not crash)."""
    cases = [c for c in CASES if not c.crashes]
    results = _child(c.id for c in cases)
    for case in cases:
        kind, message = results[case.id]
        assert kind != "none", f"{case.id}: nothing was raised"
        if not case.bug:
            assert kind == case.exc.__name__, f"{case.id}: {kind}: {message}"


@pytest.mark.parametrize(
    "case", [pytest.param(c, id=c.id, marks=_marks(c)) for c in CASES if c.crashes]
)
def test_crashing_case_in_a_child(case):
    kind, message = _child([case.id])[case.id]
    assert kind == case.exc.__name__ or kind == "ValueError", f"{case.id}: {kind}: {message}"
    _check_message(case, message)


@pytest.mark.filterwarnings("ignore:overflow encountered in cast", "ignore:invalid value encountered in cast")
def test_interpreter_survives_and_still_works_after_errors():
    """After each kind of error, the module still renders correctly (no poisoned state)."""
    for case in CASES:
        if case.crashes:
            continue
        try:
            _run(case)
        except BaseException:  # noqa: BLE001 - the point is what happens after
            pass
    pos = np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)
    frags = persp.rasterize(pos, [[0, 1, 2]], (4, 4))
    assert np.all(frags.tri_id == 0)
