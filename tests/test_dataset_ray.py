"""``persp.dataset`` on a local Ray instance (``ray.init(num_cpus=2)``, started once for this
module): the same files, bytes and manifest as the local engine for the same command."""

from __future__ import annotations

from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("pyarrow")

import persp.dataset  # noqa: E402
from dataset_inputs import write_inputs  # noqa: E402


def files_of(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_makes_the_same_dataset_as_local(local_ray, tmp_path):
    inputs = write_inputs(tmp_path / "inputs")
    args = dict(views=3, size=(40, 56), progress=False)
    local = persp.dataset.render(str(inputs), str(tmp_path / "local"), **args)
    on_ray = persp.dataset.render(str(inputs), str(tmp_path / "ray"), engine="ray", **args)
    assert (on_ray.done, on_ray.failed_meshes) == (local.done, local.failed_meshes) == (30, 1)
    assert files_of(tmp_path / "ray") == files_of(tmp_path / "local")
