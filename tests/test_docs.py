"""The examples in the documentation run and show what they say.

Every module of the installed ``persp`` package is searched for docstring examples (``>>>``),
which run as doctests; each public module must have some, and no example may be left as a
literal block (``::``) that nothing runs. The README's Python blocks run in order, in one
namespace, with the files and arrays they take for granted made first.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import numpy as np
import pytest

import persp

MODULES = sorted(
    name for _, name, _ in pkgutil.iter_modules(persp.__path__, "persp.") if name not in ("persp._persp", "persp._cli")
)
PUBLIC = [m for m in MODULES if not m.rsplit(".", 1)[1].startswith("_")]
README = Path(__file__).resolve().parent.parent / "README.md"


def _tests(module_name):
    module = importlib.import_module(module_name)
    return [t for t in doctest.DocTestFinder(exclude_empty=True).find(module, module_name) if t.examples]


@pytest.mark.parametrize("module_name", ["persp", *MODULES])
def test_docstring_examples_pass(module_name):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report = []
    for test in _tests(module_name):
        result = runner.run(test, out=report.append)
        assert result.failed == 0, "".join(report)


@pytest.mark.parametrize("module_name", ["persp", *PUBLIC])
def test_public_modules_have_examples_and_no_unrun_ones(module_name):
    assert _tests(module_name), f"{module_name}: no docstring examples"
    module = importlib.import_module(module_name)
    docs = [module.__doc__ or ""] + [getattr(module, n).__doc__ or "" for n in getattr(module, "__all__", [])]
    for doc in docs:
        assert not re.search(r"::\s*\n\s*\n\s+\S", doc), f"{module_name}: a literal example block (::) that no test runs"


def _readme_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_python_examples_run(tmp_path, monkeypatch):
    blocks = _readme_blocks()
    assert len(blocks) >= 3, "the README's Python examples were not found"
    monkeypatch.chdir(tmp_path)
    # What the examples take for granted: a model file, a texture, uvs for the first example's
    # triangle, segments over its vertices.
    (tmp_path / "model.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0.5 1\nf 1/1 2/2 3/3\n")
    namespace = {
        "image_uint8": (np.arange(64 * 64 * 3) % 251).astype(np.uint8).reshape(64, 64, 3),
        "uv": np.array([[0, 0], [1, 0], [0.5, 1]], np.float32),
        "seg": np.array([[0, 1], [1, 2]]),
        "H": 48,
        "W": 64,
    }
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    assert (tmp_path / "out.png").is_file()
    assert namespace["rgb"].shape == (480, 640, 3)
