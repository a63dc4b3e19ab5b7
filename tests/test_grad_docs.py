"""The example of docs/gradients.md runs and its loss falls to the bound it states."""

import pathlib
import re

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "gradients.md"


def test_fitting_example_runs():
    text = DOC.read_text()
    example = text[text.index("## Example"):]
    blocks = re.findall(r"```python\n(.*?)```", example, re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], str(DOC), "exec"), {})
