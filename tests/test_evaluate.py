"""evaluate.py end to end: the table's columns, reproducibility, and errors that name the bad input."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from uavsearch.cli import evaluate_main
from uavsearch.evaluation import COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp_path, *extra):
    out = tmp_path / "out"
    rc = evaluate_main(["--baselines", "rule,greedy,random", "--episodes", "6", "--seed", "3", "--out", str(out),
                        "--no-progress", *extra])
    return rc, out


def test_writes_markdown_and_csv_with_the_columns(tmp_path):
    rc, out = _run(tmp_path)
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert list(rows[0]) == COLUMNS
    assert [r["algorithm"] for r in rows] == ["rule", "greedy", "random"]
    for r in rows:
        assert r["scenario"] == "surveillance" and r["level"] == "1" and r["episodes"] == "6" and r["seeds"] == "1"
        assert 0.0 <= float(r["detection_rate"]) <= 1.0
    md = (out / "table.md").read_text().splitlines()
    assert md[0].startswith("| algorithm | scenario |") and len(md) == 5
    assert "evaluate.py" in (out / "command.txt").read_text()


def test_same_seed_same_table(tmp_path):
    _, a = _run(tmp_path / "a")
    _, b = _run(tmp_path / "b")
    assert (a / "table.csv").read_text() == (b / "table.csv").read_text()


def test_scenario_path_and_level(tmp_path):
    yml = tmp_path / "mine.yml"
    yml.write_text("mode: countermeasures\nwidth_km: 30\nheight_km: 20\ndatum_km: [15, 10]\nred_start_km: [10, 10]\n")
    rc, out = _run(tmp_path, "--scenario", str(yml))
    assert rc == 0
    row = next(csv.DictReader(open(out / "table.csv")))
    assert row["scenario"] == "mine"


@pytest.mark.parametrize("args, message", [
    (["--baselines", "rule,madsac"], "allowed: rule, greedy, random"),
    (["--scenario", "harbour"], "unknown scenario 'harbour'; allowed: countermeasures, interception, surveillance"),
    (["--level", "7"], "level 7 is not defined"),
    (["--threads", "0"], "--threads must be at least 1"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, args, message):
    rc = evaluate_main(["--episodes", "1", "--out", str(tmp_path), "--no-progress", *args])
    assert rc == 2
    assert message in capsys.readouterr().err


def test_script_runs(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "evaluate.py"), "--baselines", "greedy", "--episodes", "2",
                          "--out", str(tmp_path), "--no-progress"], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "table.md").exists()
