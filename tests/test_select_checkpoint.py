"""Choosing a run's checkpoint on tuning episodes (uavsearch.analysis.select_checkpoint, uavsearch.evaluation.selection)
and playing it with evaluate.py --load: on a tiny run with three checkpoints and its final model."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from test_train import _train

from uavsearch import evaluation
from uavsearch.analysis.select_checkpoint import main
from uavsearch.cli import evaluate_main
from uavsearch.evaluation import selection

pytestmark = pytest.mark.usefixtures("one_torch_thread")

EPISODES, SEED = 8, 10_000


def _played(run: Path, model: str) -> list[bool]:
    """The successes of ``model`` of ``run`` on the test's episodes, played here without the tool."""
    _, _, m = evaluation.load_run(run, model=model)
    sc = evaluation.trained_scenario(run)
    eps = evaluation.evaluate(lambda: evaluation.model_env(m, sc, sc.level), lambda env, _s: evaluation.TrainedTeam(m, env),
                              EPISODES, SEED)
    return [e.success for e in eps]


def _lines(capsys) -> tuple[str, str]:
    got = capsys.readouterr()
    return got.out, got.err.strip()


def test_every_saved_model_plays_the_best_is_kept_and_evaluate_plays_it(tmp_path, capsys):
    run = _train(tmp_path, "madsac", 360, 0, "--save-freq", "120")
    argv = [str(run), "--episodes", str(EPISODES), "--seed", str(SEED), "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "sel")]) == 0
    rows = list(csv.DictReader((run / selection.TABLE).open()))
    # one row per checkpoint and the final model, by agent-steps, each its own successes on the same episodes
    assert [r["model"] for r in rows] == ["checkpoints/rl_model_120_steps.zip", "checkpoints/rl_model_240_steps.zip",
                                          "checkpoints/rl_model_360_steps.zip", "model.zip"]
    assert [int(r["num_timesteps"]) for r in rows] == [120, 240, 360, 360]
    for r in rows:
        assert int(r["successes"]) == sum(_played(run, r["model"])) and int(r["episodes"]) == EPISODES
    chosen = yaml.safe_load((run / selection.SELECTED).read_text())
    best = max(int(r["successes"]) for r in rows)
    assert chosen["model"] == [r["model"] for r in rows if int(r["successes"]) == best][-1]  # a tie: the later
    assert (chosen["seed"], chosen["episodes"], chosen["block"]) == (SEED, EPISODES, "tuning")
    assert (run / selection.CURVE).read_bytes()[:4] == b"\x89PNG"
    assert "| run | models |" in (tmp_path / "sel" / "selection.md").read_text()
    assert "chosen before" not in _lines(capsys)[0]

    # evaluate.py: the same folder twice, its final model and the chosen one, paired on the same episodes
    out = tmp_path / "eval"
    assert evaluate_main(["--runs", f"final={run}", f"chosen={run}", "--load", "chosen=selected", "--baselines", "",
                          "--episodes", str(EPISODES), "--seed", str(SEED), "--reference", "final", "--no-progress",
                          "--out", str(out)]) == 0
    table = {r["algorithm"]: r for r in csv.DictReader((out / "table.csv").open())}
    wins = {r["model"]: int(r["successes"]) for r in rows}
    assert float(table["final"]["detection_rate"]) == pytest.approx(wins["model.zip"] / EPISODES, abs=1e-4)
    assert float(table["chosen"]["detection_rate"]) == pytest.approx(wins[chosen["model"]] / EPISODES, abs=1e-4)

    # the same command again keeps what it chose; other episodes are refused unless --overwrite
    before = (run / selection.SELECTED).stat().st_mtime_ns
    assert main(argv) == 0 and "chosen before" in _lines(capsys)[0]
    assert (run / selection.SELECTED).stat().st_mtime_ns == before
    assert main([str(run), "--episodes", "4", "--seed", str(SEED), "--no-progress"]) == 2
    err = _lines(capsys)[1]
    assert "chosen on other episodes" in err and "--overwrite" in err and len(err.splitlines()) == 1
    assert (run / selection.SELECTED).stat().st_mtime_ns == before
    assert main([str(run), "--episodes", "4", "--seed", str(SEED), "--no-progress", "--overwrite"]) == 0
    assert yaml.safe_load((run / selection.SELECTED).read_text())["episodes"] == 4

    # a run never chosen: --load selected names the command that chooses
    (run / selection.SELECTED).unlink()
    assert evaluate_main(["--runs", str(run), "--load", "selected", "--baselines", "", "--episodes", "2",
                          "--no-progress", "--out", str(out)]) == 2
    err = _lines(capsys)[1]
    assert "no selected.yml" in err and "select_checkpoint" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("argv, message", [
    (["--seed", "0"], "episodes 0..7 leave the tuning block"),
    (["--seed", "89995"], "leave the tuning block"),
])
def test_episodes_outside_the_tuning_block_are_refused(tmp_path, capsys, argv, message):
    (tmp_path / "run").mkdir()
    assert main([str(tmp_path / "run"), "--episodes", "8", *argv]) == 2
    err = _lines(capsys)[1]
    assert message in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("load, message", [
    (["best"], "--load 'best'; allowed: final or selected"),
    (["x=selected"], "'x' is not a --runs LABEL of this call"),
    (["final", "selected"], "a second WHICH for every run"),
])
def test_a_bad_load_is_one_line(load, message, capsys):
    run = Path(__file__).resolve().parents[1] / "models" / "madsac-surveillance-1"
    assert evaluate_main(["--runs", f"a={run}", "--load", *load, "--baselines", "", "--episodes", "1",
                          "--no-progress"]) == 2
    err = _lines(capsys)[1]
    assert message in err and len(err.splitlines()) == 1
