"""The README's "From Python" example and docs/python.md's "Five lines" run as printed."""

import contextlib
import io
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _python_block(path, heading):
    text = (REPO / path).read_text()
    section = text[text.index(heading):]
    m = re.search(r"```python\n(.*?)```", section, re.S)
    assert m, f"no python block after {heading!r} in {path}"
    return m.group(1)


@pytest.mark.parametrize("path,heading", [("README.md", "## From Python"), ("docs/python.md", "## Five lines")])
def test_example_runs(path, heading):
    code = _python_block(path, heading)
    assert len(code.strip().splitlines()) == 5, code
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f"{path}:{heading}", "exec"), {})
    lines = out.getvalue().splitlines()
    # Both examples print check(...).ok first: the paper's assumptions hold.
    assert lines[0] == "True", lines
    assert len(lines) == 2 and lines[1], lines
