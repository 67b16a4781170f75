"""The misses diagnosis (uavsearch/experiments/misses.py): looks on the UUV before its first detection."""

from __future__ import annotations

import pytest

import uavsearch
from uavsearch.experiments import misses
from uavsearch.teams import make_team
from conftest import exit_status


def test_every_detection_follows_a_look_and_the_undetected_split_adds_up():
    env = uavsearch.parallel_env("surveillance", 1)
    rows = [misses.diagnose(env, make_team("greedy", env), s) for s in range(10000, 10012)]
    assert any(r["detected"] for r in rows) and not all(r["detected"] for r in rows)
    assert all(r["looks"] >= 1 for r in rows if r["detected"])  # no detection without the UUV in a footprint
    row = misses.summarize("greedy", rows)
    assert row["never_looked"] + row["looked_1_2"] + row["looked_3_plus"] == pytest.approx(1.0)
    assert row["undetected"] == pytest.approx(sum(not r["detected"] for r in rows) / len(rows))


def test_cli_writes_the_table_and_names_a_bad_team(tmp_path, capsys):
    out = tmp_path / "m"
    assert misses.main(["--teams", "greedy", "--episodes", "3", "--out", str(out), "--no-progress"]) == 0
    assert (out / "table.md").read_text().count("\n") == 3 and (out / "table.csv").exists()
    assert exit_status(misses.main, ["--teams", "greedy,nope", "--episodes", "1", "--out", str(tmp_path / "x"),
                                     "--no-progress"]) == 2
    assert "unknown team 'nope'" in capsys.readouterr().err and not (tmp_path / "x" / "table.md").exists()
