"""The examples converge in their quick forms (examples/fit_*.py), with the bounds stated here;
their figures are printed in the accuracy summary at the end of the run."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _example(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("resolution, iterations, bound", [(16, 300, 0.02), (256, 150, 0.04)])
def test_fit_cube_converges(resolution, iterations, bound, record_error):
    r = _example("fit_cube").fit(resolution, iterations, log_every=100)
    record_error(f"fit_cube {resolution}x{resolution}", image_rms_before=r["image_error_before"], image_rms=r["image_error"], vertex=r["vertex_error"])
    assert r["image_error"] < bound and r["image_error"] < 0.3 * r["image_error_before"]
    assert sum(r["losses"][-10:]) < 0.1 * sum(r["losses"][:10])


def test_fit_pose_recovers_the_rotation_within_one_degree(record_error):
    r = _example("fit_pose").fit(resolution=64, iterations=100)
    record_error("fit_pose 64x64 (degrees)", start=r["errors"][0], end=r["error"])
    assert r["errors"][0] > 30 and r["error"] < 1.0


def test_fit_texture_learns_the_texture(record_error):
    r = _example("fit_texture").fit(resolution=64, texture_size=32, iterations=150, n_views=6)
    record_error("fit_texture 64x64", image_rms_before=r["image_error_before"], image_rms=r["image_error"], texel_rms=r["texel_error"])
    assert r["image_error"] < 0.01 < r["image_error_before"] and r["texel_error"] < 0.02
