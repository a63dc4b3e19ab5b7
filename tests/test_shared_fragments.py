"""One ``Fragments`` used by two threads at once (issue 18, item 1).

The drawing calls release the GIL, so a second thread can reach a ``Fragments`` that the first is
drawing into (``out=``, ``over=``, ``draw_wireframe``). The second call must be refused with a
``ValueError`` naming its argument ("in use by another call"), never a ``PanicException`` or a
``RuntimeError``; and the buffer the first call finishes must be exactly what the same call gives
alone (the reference: the same call on a private buffer).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import persp

RES = (1024, 1024)
# A fan of large triangles: each call spends long enough with the GIL released that the other
# thread's attempts land inside it.
_ANGLES = np.linspace(0, 2 * np.pi, 65)
POS = np.array([[0, 0, 0.5, 1]] + [[1.4 * np.cos(a), 1.4 * np.sin(a), 0.3, 1] for a in _ANGLES], np.float32)
TRI = np.array([[0, i, i + 1] for i in range(1, len(_ANGLES))], np.int32)
SEG = np.array([[i, i + 1] for i in range(1, len(_ANGLES))], np.int32)


def _writer(frags, stop, errors):
    """Draws into ``frags`` until ``stop`` is set. A refusal because the other thread holds the
    buffer is recorded and the drawing goes on; any other exception is recorded and ends it."""
    while not stop.is_set():
        try:
            persp.rasterize(POS, TRI, RES, out=frags)
        except ValueError as e:
            errors.append(e)
        except BaseException as e:  # noqa: BLE001 - the test inspects it
            errors.append(e)
            return


OTHER_CALLS = {
    "rasterize-out": (lambda f: persp.rasterize(POS, TRI, RES, out=f), "out"),
    "lines-over": (lambda f: persp.rasterize_lines(POS, SEG, RES, over=f), "over"),
    "points-over": (lambda f: persp.rasterize_points(POS, RES, over=f), "over"),
    "wireframe": (lambda f: persp.draw_wireframe(POS, TRI, f), "frags"),
    "interpolate": (lambda f: persp.interpolate(np.ones((len(POS), 1), np.float32), f, TRI), "frags"),
    "texture_fragments": (
        lambda f: persp.texture_fragments(persp.Texture(np.ones((2, 2), np.float32)), POS[:, :2], f, TRI),
        "frags",
    ),
}


@pytest.mark.parametrize("name", OTHER_CALLS)
def test_second_call_on_a_busy_fragments_is_a_value_error(name):
    call, arg = OTHER_CALLS[name]
    frags = persp.rasterize(POS, TRI, RES)
    stop, errors = threading.Event(), []
    writer = threading.Thread(target=_writer, args=(frags, stop, errors))
    writer.start()
    refused, deadline = [], time.monotonic() + 20.0
    try:
        while not refused and time.monotonic() < deadline:
            try:
                call(frags)
            except ValueError as e:
                refused.append(e)
    finally:
        stop.set()
        writer.join()
    # The writer may itself meet the other call's borrow: the same refusal, never anything else.
    for e in errors:
        assert isinstance(e, ValueError) and "in use by another call" in str(e), repr(e)
    assert refused, "no call overlapped the writer in 20 s"
    message = str(refused[0])
    assert message.startswith(f"{arg}: ") and "in use by another call" in message, message
    # The buffer is intact after the refusals: the last complete draw, as a private one gives.
    persp.rasterize(POS, TRI, RES, out=frags)
    alone = persp.rasterize(POS, TRI, RES)
    for plane in ("tri_id", "bary", "depth", "w"):
        np.testing.assert_array_equal(getattr(frags, plane), getattr(alone, plane))
