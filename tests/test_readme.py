"""The README's quickstart is what CI runs."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _quickstart() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return [ln.strip() for ln in section.splitlines() if ln.startswith("    ") and ln.strip()]


def test_quickstart_has_two_lines_and_ci_runs_the_test_line():
    lines = _quickstart()
    assert len(lines) == 2
    assert "pytest" in lines[1] and "train.py --algo" in lines[0] and "evaluate.py" in lines[0]
    # the main job shows the shipped learned team beside rule and greedy, paired to greedy
    assert "--runs shipped=models/" in lines[0] and "--reference greedy" in lines[0] and "rule,greedy" in lines[0]
    assert lines[1] in (ROOT / ".ci" / "run").read_text()
