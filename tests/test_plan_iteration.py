"""uavsearch.experiments.plan_iteration: a round searches from the plan (never to a worse score on its particles),
plays the searched plan against it, trains a student of the searched plan, evaluates the student against the last
one and the plan, all paired on the same tuning episodes; it stops where the operator gains nothing, resumes from
what is on disk and refuses another recipe in the same folder or a bad one."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from uavsearch import evaluation
from uavsearch.experiments import plan_iteration as pi
from uavsearch.scenario import load_scenario
from uavsearch.teams.plan import PLANS, load_plan

pytestmark = pytest.mark.usefixtures("one_torch_thread")

START_STUDENT = Path(__file__).resolve().parents[1] / "models" / "mappo-plan4-advised"
TINY_STUDENT = ["n_timesteps=768", "n_steps=64", "n_envs=2", "batch_size=64", "policy.net_arch=[32,32]",
                "distill.rounds=1", "distill.episodes=2", "distill.value_timesteps=128"]


def _recipe(tmp_path, **over) -> Path:
    recipe = {"start_plan": "surveillance-1-4buoys-late", "start_student": str(START_STUDENT), "particles": 40,
              "beam": 12, "bin_km": 1.0, "beam_rounds": 1, "fresh": False, "rerank": 2, "polish_iterations": 6,
              "student_set": TINY_STUDENT, "eval_episodes": 4, "eval_seed": 30000, "min_gain": -100.0, **over}
    path = tmp_path / f"recipe{len(list(tmp_path.glob('recipe*')))}.yml"
    path.write_text(yaml.safe_dump(recipe))
    return path


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(path.read_text().splitlines()))


def test_a_round_searches_trains_evaluates_and_resumes(tmp_path, capsys):
    out = tmp_path / "loop"
    argv = ["--recipe", str(_recipe(tmp_path)), "--iterations", "1", "--seed", "3", "--out", str(out),
            "--no-progress"]
    assert pi.main(argv) == 0
    it = out / "iter_0"
    sc = load_scenario("surveillance", 1)
    plan = load_plan(it / "plan.yml", sc)
    assert plan.made_by["tool"].endswith("plan_iteration") and plan.made_by["polish_seed"] == 3_000
    assert len(plan.buoys) == len(load_plan(PLANS / "surveillance-1-4buoys-late.yml", sc).buoys)
    record = json.loads((it / "search.json").read_text())
    # the beam keeps a pass only where the exact score rises and the polish only a better plan: never worse
    assert record["searched_score"] >= record["score"] - 1e-12
    # the operator's round: the searched plan against plan_k on the same 4 tuning episodes
    play = {r["algorithm"]: r for r in _rows(it / "play" / "table.csv")}
    assert set(play) == {"operator", "plan"} and play["plan"]["reference"] == "plan"
    episodes = _rows(it / "play" / "episodes.csv")
    for name in ("operator", "plan"):
        assert [int(r["episode_seed"]) for r in episodes if r["algorithm"] == name] == [30000, 30001, 30002, 30003]
    # the student: trained on the searched plan, by the recipe, with the loop's seed
    student = it / "student"
    config = yaml.safe_load((student / "config.yml").read_text())
    assert config["hparams"]["distill"]["teacher_kwargs"]["path"] == str(it / "plan.yml")
    assert config["seed"] == 3 and evaluation.load_run(student)[2] is not None
    table = {r["algorithm"]: r for r in _rows(it / "eval" / "table.csv")}
    assert set(table) == {"base", "student", "operator"} and table["student"]["reference"] == "base"
    line = _rows(out / "rounds.csv")[0]
    assert line["student"] == str(student) and line["plan"] == str(it / "plan.yml")
    assert float(line["student_success"]) == float(table["student"]["detection_rate"])
    assert line["student_minus_plan"] != "" and "| 0 |" in (out / "rounds.md").read_text()
    # the same command again: everything is on disk, nothing is searched or trained again
    stamp = (student / "model.zip").stat().st_mtime_ns, (it / "plan.yml").stat().st_mtime_ns
    capsys.readouterr()
    assert pi.main(argv) == 0
    assert ((student / "model.zip").stat().st_mtime_ns, (it / "plan.yml").stat().st_mtime_ns) == stamp
    assert (out / "rounds.md").read_text() in capsys.readouterr().out
    # another seed in the same folder is refused, naming it
    assert pi.main([*argv[:5], "4", *argv[6:]]) == 2
    assert "seed" in capsys.readouterr().err


def test_a_round_whose_operator_gains_nothing_stops_before_training(tmp_path):
    """min_gain 100 points: no searched plan plays that much above its start, so the loop stops after the play."""
    out = tmp_path / "loop"
    assert pi.main(["--recipe", str(_recipe(tmp_path, min_gain=100.0, rerank=1)), "--iterations", "3",
                    "--out", str(out), "--no-progress"]) == 0
    lines = _rows(out / "rounds.csv")
    assert len(lines) == 1 and lines[0]["student"] == "" and lines[0]["operator_success"] != ""
    assert not (out / "iter_0" / "student").exists() and not (out / "iter_1").exists()


@pytest.mark.parametrize("over, message", [({"beam_size": 3}, "beam_size"), ({"eval_seed": 89_999}, "eval_seed"),
                                           ({"team": {"claim_radius_km": 2}}, "team.claim_radius_km"),
                                           ({"score": "kills"}, "score"), ({"start_plan": "nowhere"}, "start_plan"),
                                           ({"student_recipe": "none.yml"}, "student_recipe"),
                                           ({"student_set": ["n_timesteps"]}, "student_set")])
def test_a_bad_recipe_is_one_line_naming_the_field_and_writes_nothing(tmp_path, capsys, over, message):
    out = tmp_path / "loop"
    status = pi.main(["--recipe", str(_recipe(tmp_path, **over)), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()



@pytest.mark.parametrize("recipe", sorted((START_STUDENT.parents[1] / "hparams" / "exit").glob("*-plan*.yml")),
                         ids=lambda p: p.name)
def test_the_shipped_plan_recipes_load_and_name_what_ships(recipe):
    """Each shipped plan-loop recipe is valid, its plan and student ship, and its student recipe's teacher is a plan."""
    cfg = pi.load_recipe(recipe)
    root = START_STUDENT.parents[1]
    assert Path(pi.plan_path(cfg.start_plan)).is_file() and (root / cfg.start_student / "model.zip").is_file()
    student = yaml.safe_load((root / cfg.student_recipe).read_text())
    assert student["default"]["distill"]["teacher"] == "plan"


def test_a_gain_counts_by_its_interval_unless_the_recipe_says_point():
    line = {"operator_gain": 0.002, "operator_gain_ci95_low": -0.003, "operator_gain_ci95_high": 0.007}
    assert not pi.gained(line, "operator_gain", pi.PlanLoopConfig())  # +0.2 [-0.3, +0.7]: noise, not a gain
    assert pi.gained(line, "operator_gain", pi.PlanLoopConfig(gain="point"))
    assert pi.gained(line, "operator_gain", pi.PlanLoopConfig(min_gain=-0.5))
    assert not pi.gained(line, "operator_gain", pi.PlanLoopConfig(gain="point", min_gain=0.2))
