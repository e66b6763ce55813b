"""The code in the docs runs and does what the text says."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.slow
def test_tutorial_runs(capsys):
    (code,) = _python_blocks(DOCS / "tutorial.md")
    lines = [line for line in code.splitlines() if line.strip()]
    assert len(lines) <= 30  # "in 20 lines" of controller, plus the loop and prints
    namespace: dict[str, object] = {}
    exec(compile(code, "tutorial.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "ControllerStatus.OK" in out
    com = namespace["com"]
    assert float(abs(com.error).max()) < 2e-3  # converged to the shifted CoM


def test_readme_examples_run_from_any_directory(tmp_path, monkeypatch, capsys):
    readme = DOCS.parent / "README.md"
    blocks = _python_blocks(readme)
    first = blocks[0]  # "In 20 lines"
    (tasksets,) = [b for b in blocks if "add_taskset" in b]
    assert len([line for line in first.splitlines() if line.strip()]) <= 20
    monkeypatch.chdir(tmp_path)  # not the repository root
    namespace: dict[str, object] = {}
    exec(compile(first, "README.md", "exec"), namespace)
    assert namespace["result"].ok
    out = capsys.readouterr().out
    assert "ControllerStatus.OK" in out and "Nm" in out and "CoM error 0.0" in out
    exec(compile(tasksets, "README.md", "exec"), namespace)
    assert "com" in namespace["ctrl"].task_names
