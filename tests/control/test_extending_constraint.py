"""docs/extending.md, section "A constraint": its example runs and does what it says."""

from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "extending.md"


def _section_code(title: str) -> str:
    text = DOC.read_text()
    section = text.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return code


def test_the_constraint_example_runs(capsys):
    namespace: dict[str, object] = {}
    exec(compile(_section_code("A constraint"), "extending.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "torque_rate" in out
    step = namespace["largest_step"]
    ctrl = namespace["ctrl"]
    assert 0.9 < step <= 1.0 + ctrl.hard_tolerance * (1 + float(abs(namespace["previous"]).max()))
    assert "torque_rate" not in ctrl.constraints  # removed at the end
