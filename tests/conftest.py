"""Shared pytest set-up: the accuracy log printed at the end of every run.

Accuracy tests record their maximum errors with ``record_error(name, **errors)``; the terminal
summary prints them (pytest captures ``print``, and the issue asks for the numbers to be seen).
"""

from __future__ import annotations

import hypothesis
import pytest

_LOG: dict[str, dict[str, float]] = {}


@pytest.fixture
def record_error():
    def record(name: str, **errors: float) -> None:
        _LOG[name] = {k: float(v) for k, v in errors.items()}

    return record


def pytest_terminal_summary(terminalreporter):
    if not _LOG:
        return
    terminalreporter.section("persp accuracy vs the float64 ray cast (max errors away from edges)")
    width = max(len(name) for name in _LOG)
    for name in sorted(_LOG):
        errors = "  ".join(f"{k}={v:.3g}" for k, v in _LOG[name].items())
        terminalreporter.write_line(f"{name:<{width}}  {errors}")

# Property tests draw the same examples on every run (CI must not pass or fail by chance); a
# random search is `pytest --hypothesis-profile=explore`. A w = 0 corner with denormal
# coordinates that random search found, where coverage and the ray cast disagree, is recorded in
# issue 18's note.
hypothesis.settings.register_profile("ci", derandomize=True)
hypothesis.settings.register_profile("explore", derandomize=False)
hypothesis.settings.load_profile("ci")
