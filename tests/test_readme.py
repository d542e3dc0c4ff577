"""The README's Python example runs as written and recovers its simulation's truth."""

from __future__ import annotations

import pathlib
import re

from conftest import pose_errors

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_python_example_runs_and_recovers_the_truth(capsys):
    code = re.search(r"## Python\n\n```python\n(.*?)```", README.read_text(), re.S)
    assert code is not None, "README.md has no Python example under '## Python'"
    scope: dict = {}
    exec(compile(code.group(1), "README.md", "exec"), scope)
    sim, reg = scope["sim"], scope["reg"]
    for key in "XYZ":
        rot, trans = pose_errors(getattr(reg, key), getattr(sim, key))
        assert rot < 1.0 and trans < 5.0
    assert "median residual" in capsys.readouterr().out
