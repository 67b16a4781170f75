"""uavsearch.experiments.expert_iteration: the loop labels the states its student reaches with the rollout on that
student, fits the next student from the last one's weights (it moves towards the labels), evaluates the three
paired on tuning episodes, stops when a student gains nothing, resumes from what is on disk and refuses another
recipe in the same folder; labelling in two blocks gives the labels of one."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import TINY_LEARNING
from uavsearch import evaluation
from uavsearch.experiments import expert_iteration as ex

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _small_mappo(logs: Path, timesteps: int, *extra: str) -> Path:
    """A small MAPPO actor on the tiny sea (20 steps an episode), trained ``timesteps``: it need not play well."""
    from uavsearch.cli import train_main

    sea = "{" + ", ".join(f"{k}: {v}" for k, v in TINY_LEARNING.items()) + "}"
    assert train_main(["--algo", "mappo", "--timesteps", str(timesteps), "--seed", "0", "--log-dir", str(logs),
                       *extra, "--set", "n_steps=32", "--set", "n_envs=2", "--set", "batch_size=64",
                       "--set", "policy.net_arch=[32,32]", "--set", f"env_kwargs={sea}", "--no-progress"]) == 0
    return logs / "mappo" / "surveillance-1_s0"


@pytest.fixture(scope="module")
def student(tmp_path_factory) -> Path:
    """A small discrete MAPPO actor."""
    return _small_mappo(tmp_path_factory.mktemp("student"), 512, "--set", "action_mode=discrete")


def _recipe(tmp_path, student, **over) -> Path:
    recipe = {"start": str(student), "operator": {"horizon": 4}, "label_episodes": 3, "dagger_rounds": 2,
              "epochs": 40, "learning_rate": 0.003, "eval_episodes": 4, "min_gain": -100.0, "departure_weight": 10.0,
              **over}
    path = tmp_path / f"recipe{len(list(tmp_path.glob('recipe*')))}.yml"
    path.write_text(yaml.safe_dump(recipe))
    return path


def _agreement(run: Path, obs: np.ndarray, labels: np.ndarray) -> float:
    """The fraction of labelled rows whose deterministic heading is the label's."""
    from uavsearch.training.distill import _heading_agreement, _tensors

    _, _, model = evaluation.load_run(run)
    X, Y, _ = _tensors(model.policy, obs, labels)  # padded as the actor reads them (MAPPO's rows carry the state)
    return _heading_agreement(model.policy, X, Y, True, 8)


def test_the_loop_labels_fits_evaluates_and_resumes(tmp_path, student, capsys):
    out = tmp_path / "loop"
    argv = ["--recipe", str(_recipe(tmp_path, student)), "--iterations", "2", "--seed", "0", "--out", str(out),
            "--no-progress"]
    assert ex.main(argv) == 0
    lines = list(csv.DictReader((out / "rounds.csv").read_text().splitlines()))
    assert [int(r["iteration"]) for r in lines] == [0, 1]
    assert lines[0]["base"] == str(student) and lines[1]["base"] == str(out / "iter_0" / "student")  # student_1
    for k, r in enumerate(lines):
        it = out / f"iter_{k}"
        with np.load(it / "labels_0.npz") as f:
            obs, labels = f["obs"], f["labels"]
        with np.load(it / "labels_1.npz") as f:
            later = len(f["obs"])
        # 3 episodes of at most 20 steps, 3 agents a step: every state the learner reached is labelled
        assert obs.shape[0] == labels.shape[0] and obs.shape[0] % 3 == 0 and 3 * 3 * 3 <= obs.shape[0] <= 3 * 20 * 3
        assert int(r["labels"]) == obs.shape[0] + later
        # the fit moved the student towards the operator's labels, from its base's weights
        assert _agreement(it / "student", obs, labels) > _agreement(Path(r["base"]), obs, labels) + 0.05
        assert (it / "dagger_1" / "model.zip").is_file()  # round 1's learner: the student being fitted
        # the rows where the operator departs from student_k (which plays none of them), weighted 10: the fitted
        # student plays a good share of them (59% and 72% when written)
        assert 0.0 < float(r["departures"]) < 1.0 and float(r["departures_learned"]) > 0.3
        table = {row["algorithm"]: row for row in csv.DictReader((it / "table.csv").read_text().splitlines())}
        assert set(table) == {"operator", "base", "student"} and all(row["episodes"] == "4" for row in table.values())
        assert float(r["student_gain"]) == pytest.approx(float(r["student_success"]) - float(r["base_success"]))
        assert float(r["operator_gain"]) == pytest.approx(float(r["operator_success"]) - float(r["base_success"]))
    printed = capsys.readouterr().out
    assert "| iteration |" in printed
    assert f"the loop's student: {lines[-1]['student']}" in printed  # min_gain -100: every student gains it and "--episodes-block confirmation" in printed
    # the same command again: nothing is played again, the same lines
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file() and p.name != "rounds.md"}
    assert ex.main(argv) == 0
    assert {p: p.stat().st_mtime_ns for p in stamps if p.name not in ("rounds.csv",)} == \
        {p: s for p, s in stamps.items() if p.name not in ("rounds.csv",)}
    assert list(csv.DictReader((out / "rounds.csv").read_text().splitlines())) == lines
    # another recipe in the same folder: refused in one line naming the field, nothing changed
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    other = ["--recipe", str(_recipe(tmp_path, student, epochs=5)), *argv[2:]]
    assert ex.main(other) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "epochs" in err and str(out) in err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == stamps


def test_a_round_that_gains_nothing_stops_the_loop_and_ppo_fine_tunes(tmp_path, student, capsys):
    """min_gain 100 points: no student gains it, so the loop stops after one iteration and the start stays the
    loop's student; fine_tune_timesteps: PPO from the fitted weights, held to the labels, gives the student."""
    import torch as th

    from uavsearch.algos.run_folder import read_policy_state
    from uavsearch.evaluation.executors import make_executor

    out = tmp_path / "stop"
    cfg = ex.load_recipe(_recipe(tmp_path, student, min_gain=100.0, dagger_rounds=1, eval_episodes=2,
                                 fine_tune_timesteps=128))
    lines, best = ex.expert_iteration(cfg, 3, 0, out, make_executor("local", 1), progress=False)
    assert len(lines) == 1 and best == Path(student)
    capsys.readouterr()
    assert ex.main(["--recipe", str(tmp_path / "recipe0.yml"), "--iterations", "3", "--out", str(out),
                    "--no-progress"]) == 0  # resumed: nothing to play, and it says the start stays
    assert "the loop's student is the start" in capsys.readouterr().out
    assert not (out / "iter_1").exists()
    with np.load(out / "iter_0" / "keep.npz") as f, np.load(out / "iter_0" / "labels_0.npz") as g:
        np.testing.assert_array_equal(f["labels"], g["labels"])  # PPO was held to the iteration's labels
    tuned = read_policy_state(out / "iter_0" / "student" / "model.zip")
    start = read_policy_state(Path(student) / "model.zip")
    assert set(tuned) == set(start) and not th.equal(tuned["value_net.weight"], start["value_net.weight"])


def test_labels_in_two_blocks_are_those_of_one(tmp_path, student):
    """Two workers label two blocks of episodes, each rebuilt from the folders (threads here: a spawned process
    costs its imports; evaluate.py's blocks on processes are tests/test_executors.py's): the labels of one call."""
    import pickle

    from uavsearch.evaluation.executors import make_executor

    cfg = ex.load_recipe(_recipe(tmp_path, student, label_episodes=2))
    one = ex.label(student, student, cfg, ex.EXIT_SEED_BASE, make_executor("local", 1))
    two = ex.label(student, student, cfg, ex.EXIT_SEED_BASE, make_executor("local", 2))
    pickle.dumps((str(student), str(student), ex.operator_params(cfg, student)))  # a process's task arguments
    for key in ("obs", "labels", "success"):
        np.testing.assert_array_equal(one[key], two[key])


@pytest.mark.parametrize("over, message", [
    ({"label_episodes": 0}, "label_episodes"),
    ({"eval_seed": 5}, "eval_seed"),
    ({"eval_seed": 89_999, "eval_episodes": 10}, "tuning episodes"),
    ({"operator": {"base": "greedy"}}, "operator.base"),
    ({"start": "/nonexistent"}, "start"),
])
def test_bad_recipes_are_one_line_naming_the_field(tmp_path, student, capsys, over, message):
    assert ex.main(["--recipe", str(_recipe(tmp_path, student, **over)), "--out", str(tmp_path / "o"),
                    "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def continuous_student(tmp_path_factory) -> Path:
    """A small MAPPO actor of continuous actions (the relaxation models/mappo-surveillance-1 acts on)."""
    return _small_mappo(tmp_path_factory.mktemp("continuous"), 256)


def test_a_continuous_students_kept_orders_are_fitted_to_its_own_actions(continuous_student):
    """On the states the student plays, with greedy's orders as labels: ``own_where_kept`` marks exactly the rows
    where the label decodes (as the env decodes an action) to the student's own order, and gives those rows the
    student's own mean (``own``; its heading part alone with ``own_headings``, none with ``operator``); a fit to
    labels that are all kept leaves every mean as it was (the canonical labels of the same orders move them), and
    one with departures moves the departed rows towards the labels."""
    import copy
    from types import SimpleNamespace

    import torch as th

    from uavsearch.game import actions as act
    from uavsearch.teams import make_team
    from uavsearch.training.distill import _play, _tensors

    _, _, model = evaluation.load_run(continuous_student)
    sc = evaluation.trained_scenario(continuous_student)
    env = evaluation.model_env(model, sc, sc.level)
    obs, labels, _ = _play(env, make_team("greedy", env), model.policy, 3, 10_000, learner_plays=True)
    n_h, n_uavs, n_agents = sc.n_headings, env.model.n_uavs, len(env.possible_agents)
    X, _, _ = _tensors(model.policy, obs, labels)

    def means(policy) -> np.ndarray:
        with th.no_grad():
            return policy.get_distribution(X).distribution.mean.numpy()

    before = means(model.policy)

    def order(a, i):  # the env's decode of row i's action
        return act.decode_orders({0: np.clip(a, -1, 1)}, [(0, 4, i % n_agents < n_uavs)], "continuous", n_h)

    want = np.array([order(before[i], i) == order(labels[i], i) for i in range(len(obs))])
    fit_to, kept = ex.own_where_kept(model.policy, obs, labels, n_h)
    assert np.array_equal(kept, want) and 0 < kept.sum() < len(kept)  # some kept, some departed: the check can fail
    assert np.array_equal(fit_to[kept], before[kept]) and np.array_equal(fit_to[~kept], labels[~kept])
    headings, same = ex.own_where_kept(model.policy, obs, labels, n_h, "own_headings")
    assert np.array_equal(same, kept) and np.array_equal(headings[kept, :2], before[kept, :2])
    assert np.array_equal(headings[:, 2:], labels[:, 2:]) and np.array_equal(headings[~kept], labels[~kept])
    assert np.array_equal(ex.own_where_kept(model.policy, obs, labels, n_h, "operator")[0], labels)

    cfg = ex.ExItConfig(epochs=5, learning_rate=0.01)
    own = np.array([act.encode(*((lambda o: (o[0], o[1:] if i % n_agents >= n_uavs else o[1:2]))(order(before[i], i))),
                               "continuous", n_h, 4) for i in range(len(obs))])  # every row: the student's own order
    all_own, every = ex.own_where_kept(model.policy, obs, own, n_h)
    assert every.all()
    canonical = SimpleNamespace(policy=copy.deepcopy(model.policy), action_space=model.action_space)
    ex.fit(canonical, obs, own, cfg, 0, n_h, every)
    assert not np.allclose(means(canonical.policy), before)  # fitted to (cos, sin, +-0.5) of its own orders: moved
    ex.fit(model, obs, all_own, cfg, 0, n_h, every)
    assert np.array_equal(means(model.policy), before)  # nothing to fit: the student as it was

    distance = lambda m: np.abs(np.clip(m, -1, 1) - labels)[~kept].sum()
    ex.fit(model, obs, fit_to, cfg, 0, n_h, kept)
    assert distance(means(model.policy)) < distance(before)


def test_a_loop_begun_before_a_recipe_field_existed_resumes(tmp_path, student):
    """A loop folder whose recipe.yml predates a field (``kept_labels``) is this recipe where the field is at its
    default, and another recipe where it is not."""
    import yaml as _yaml

    cfg = ex.load_recipe(_recipe(tmp_path, student))
    out = tmp_path / "o"
    ex.check_out(out, cfg, 0)
    record = _yaml.safe_load((out / "recipe.yml").read_text())
    del record["recipe"]["kept_labels"]
    (out / "recipe.yml").write_text(_yaml.safe_dump(record))
    ex.check_out(out, cfg, 0)  # resumed: no error
    with pytest.raises(ex.ConfigError, match="differs in kept_labels"):
        ex.check_out(out, ex.dataclasses.replace(cfg, kept_labels="own"), 0)


def test_refit_fits_the_start_again_to_a_loops_labels(tmp_path, continuous_student, capsys):
    """``--refit ITER_DIR``: the recipe's start fitted to the labels on disk with the recipe's ``kept_labels``, saved
    as a run folder that records them; a missing round's labels and a folder holding a run are one-line errors."""
    from uavsearch.teams import make_team
    from uavsearch.training.distill import _play

    _, _, model = evaluation.load_run(continuous_student)
    sc = evaluation.trained_scenario(continuous_student)
    env = evaluation.model_env(model, sc, sc.level)
    it = tmp_path / "iter_0"
    it.mkdir()
    obs, labels, _ = _play(env, make_team("greedy", env), model.policy, 2, 10_000, learner_plays=True)
    np.savez_compressed(it / "labels_0.npz", obs=obs, labels=labels)
    recipe = _recipe(tmp_path, continuous_student, dagger_rounds=1, kept_labels="own_headings", departure_weight=1.0)
    argv = ["--recipe", str(recipe), "--refit", str(it), "--out", str(tmp_path / "s")]
    assert ex.main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    config = yaml.safe_load((tmp_path / "s" / "config.yml").read_text())
    assert config["exit"]["refit_of"] == str(it) and config["exit"]["kept_labels"] == "own_headings"
    from uavsearch.algos.run_folder import read_policy_state

    before, after = read_policy_state(continuous_student / "model.zip"), read_policy_state(tmp_path / "s" / "model.zip")
    assert any(not np.array_equal(before[k].numpy(), after[k].numpy()) for k in before)  # fitted
    assert ex.main(argv) == 2 and "holds a run" in capsys.readouterr().err
    recipe2 = _recipe(tmp_path, continuous_student, dagger_rounds=2)
    assert ex.main(["--recipe", str(recipe2), "--refit", str(it), "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "labels_1.npz" in err and not (tmp_path / "t").exists()
