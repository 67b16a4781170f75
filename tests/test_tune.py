"""Optuna studies (uavsearch.training.tune): search spaces and their errors, sampler and pruner choices, and real studies on a
tiny game (a 20 x 10 km sea, 5-minute missions, a few hundred agent-steps per trial)."""

from __future__ import annotations

import csv
import dataclasses
import typing
from pathlib import Path

import optuna
import pytest
import yaml
from conftest import TINY_LEARNING, exit_status
from optuna.trial import TrialState

from uavsearch.cli import train_main
from uavsearch.config import ConfigError, parse_assignments, to_dict
from uavsearch.training.hparams import CONFIGS, load_hparams
from uavsearch.scenario import RewardSpec, load_scenario
from uavsearch.training.tune.space import (SEARCH_DIR, base_values, check_values, load_space, parse_space,
                                          set_items)
from uavsearch.training.tune.study import (MAX_RETRY, PRUNERS, SAMPLERS, StudySpec, check_spec, format_trial,
                                          make_pruner, make_sampler, recover_trials, stalled_tries)

pytestmark = pytest.mark.usefixtures("one_torch_thread")

GAME = {**TINY_LEARNING, "t_max_min": 5.0}
TINY = ["--timesteps", "240", "--n-envs", "2", "--eval-episodes", "6", "--n-evaluations", "2", "--no-progress",
        "--set", "learning_starts=60", "--set", "batch_size=16", "--set", "policy.net_arch=[16,16]",
        *(a for k, v in GAME.items() for a in ("--set", f"env_kwargs.{k}={v}"))]


def _study(tmp_path, *extra, space: dict | None = None, name="s"):
    if space is not None:
        (tmp_path / "space.yml").write_text(yaml.safe_dump(space))
        extra = (*extra, "--search-space", str(tmp_path / "space.yml"))
    rc = exit_status(train_main, ["--algo", "madsac", "--optimize", "--study-name", name, "--log-dir", str(tmp_path),
                                  *TINY, *extra])
    folder = tmp_path / "optuna" / name
    if rc != 0:
        return rc, folder, None
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(folder / "journal.log")))
    return rc, folder, optuna.load_study(study_name=name, storage=storage)


# ---------------------------------------------------------------------------------------------------- search spaces

def test_shipped_spaces_cover_the_entropy_target_and_every_reward_weight():
    weights = {f.name for f in dataclasses.fields(RewardSpec) if typing.get_type_hints(RewardSpec)[f.name] is float
               and not f.name.startswith("pheromone_")}  # the pheromone's dynamics are not weights
    for algo in CONFIGS:
        paths = {p.path for p in load_space(algo).params}
        assert {f"env_kwargs.reward.{w}" for w in weights} <= paths, algo
        # the entropy target of each one's default action mode: sac's continuous, madsac's discrete (a ratio of log|A|)
        assert ("target_entropy" in paths) == (algo == "sac") and ("target_entropy_ratio" in paths) == (algo == "madsac")
        # every range end builds a valid config and scenario
        check_values(load_space(algo), lambda o, algo=algo: load_scenario(
            "surveillance", 1, **load_hparams(algo, "surveillance", overrides=o).env_kwargs))


def test_space_parses_ranges_and_choices():
    space = parse_space({"target_entropy": {"low": -4, "high": -1}, "batch_size": {"low": 16, "high": 128, "step": 16},
                         "env_kwargs.reward.target": {"low": 0.5, "high": 10.0, "log": True},
                         "policy.net_arch": {"choices": [[64, 64], [256, 256]]}}, "madsac")
    kinds = {p.path: p.kind for p in space.params}
    assert kinds == {"target_entropy": "float", "batch_size": "int", "env_kwargs.reward.target": "float",
                     "policy.net_arch": "categorical"}
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    values = space.suggest(study.ask())
    assert values["policy.net_arch"] in ([64, 64], [256, 256]) and values["batch_size"] % 16 == 0
    assert 0.5 <= values["env_kwargs.reward.target"] <= 10.0
    # the --set items read back as suggested
    cfg = load_hparams("madsac", "surveillance", overrides=parse_assignments(set_items(values)))
    assert cfg.policy.net_arch == tuple(values["policy.net_arch"]) and cfg.batch_size == values["batch_size"]
    assert cfg.env_kwargs["reward"]["target"] == values["env_kwargs.reward.target"]
    assert set_items({"learning_rate": 1e-5}) == ["learning_rate=1.0e-05"]  # not YAML's string '1e-05'


@pytest.mark.parametrize("space, message", [
    ({"bogus": {"low": 0, "high": 1}}, "unknown key 'bogus' (in 'bogus'); allowed keys here: n_timesteps, n_envs"),
    ({"env_kwargs.reward.tagret": {"low": 0, "high": 1}},
     "unknown key 'env_kwargs.reward.tagret' (in 'env_kwargs.reward.tagret'); allowed keys here: "
     "env_kwargs.reward.target, env_kwargs.reward.explore"),
    ({"policy.width": {"low": 0, "high": 1}}, "allowed keys here: policy.net_arch, policy.activation"),
    ({"env_kwargs.t_max_min": {"low": 5, "high": 30}}, "would tune the game itself"),
    ({"target_entropy": {"low": -1, "high": -4}}, "low must be below high, got low = -1, high = -4"),
    ({"env_kwargs.reward.explore": {"low": 0.0, "high": 1.0, "log": True}}, "a log range needs low > 0"),
    ({"gamma": {"low": 0.5, "high": 1.5}}, "[gamma].high = 1.5 is out of range; allowed: [0.0, 1.0]"),
    ({"batch_size": {"low": 16.5, "high": 64}}, "must be an integer"),
    ({"target_entropy": {"low": -4, "hihg": -1}}, "unknown key(s) 'hihg'; allowed keys: low, high, log, step, choices"),
    ({"policy.activation": {"low": 0, "high": 1}}, "give it 'choices'"),
    ({"target_entropy": {"choices": []}}, "choices must be a non-empty list"),
    ({"policy": {"low": 0, "high": 1}}, "'policy' is a mapping"),
    ({"exploration_noise": {"low": 0.1, "high": 0.2}}, "unknown key 'exploration_noise'"),  # MADDPG's, not MADSAC's
])
def test_space_errors_name_the_key_and_what_is_allowed(space, message):
    with pytest.raises(ConfigError) as err:
        parse_space(space, "madsac")
    assert message in str(err.value)


def test_space_validation_is_generic_over_the_config_fields():
    # every numeric field of every algorithm's config can be searched: nothing in the space code names one
    for algo, cls in CONFIGS.items():
        hints = typing.get_type_hints(cls)
        numeric = [f.name for f in dataclasses.fields(cls) if hints[f.name] in (int, float)]
        assert parse_space({n: {"choices": [1]} for n in numeric}, algo).params


def test_bad_values_in_a_space_fail_before_the_first_trial(tmp_path, capsys):
    rc, folder, _ = _study(tmp_path, "--n-trials", "1",
                           space={"policy.activation": {"choices": ["relu", "swish"]}})
    assert rc == 2 and not folder.exists()
    err = capsys.readouterr().err
    assert f"{tmp_path / 'space.yml'}[policy.activation] = 'swish': " in err
    assert "madsac.yml[surveillance].policy.activation = 'swish' is not " in err


# ------------------------------------------------------------------------------------------- samplers, pruners, flags

def _spec(**kw) -> StudySpec:
    from uavsearch.training.experiment import TrainArgs
    from uavsearch.training.tune.objective import TrialSetup

    space = parse_space({"target_entropy": {"choices": [-2.0, -1.0]}, "batch_size": {"low": 16, "high": 32,
                                                                                      "step": 16}}, "madsac")
    setup = TrialSetup(TrainArgs(**kw.pop("train", {})), space, "trials", objectives=kw.pop("objectives", ("success",)))
    return StudySpec(setup=setup, study_name="s", study_dir="d", n_trials=1, **kw)


def test_each_sampler_and_pruner_is_optunas():
    expect = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler,
              "nsgaii": optuna.samplers.NSGAIISampler, "grid": optuna.samplers.GridSampler}
    for name in SAMPLERS:
        assert isinstance(make_sampler(_spec(sampler=name)), expect[name])
    expect = {"median": optuna.pruners.MedianPruner, "halving": optuna.pruners.SuccessiveHalvingPruner,
              "hyperband": optuna.pruners.HyperbandPruner, "none": optuna.pruners.NopPruner}
    for name in PRUNERS:
        assert isinstance(make_pruner(_spec(pruner=name)), expect[name])
    grid = make_sampler(_spec(sampler="grid"))
    assert grid._search_space == {"batch_size": [16, 32], "target_entropy": [-2.0, -1.0]}


@pytest.mark.parametrize("kw, message", [
    (dict(objectives=("success", "completion")), "Optuna cannot prune a multi-objective trial"),
    (dict(storage="sqlite:///x.db", n_jobs=2), "SQLite is not safe for parallel workers"),
    (dict(sampler="cmaes"), "--sampler 'cmaes'; allowed: tpe, random, nsgaii, grid"),
])
def test_refused_combinations(kw, message):
    with pytest.raises(ConfigError, match=message):
        check_spec(_spec(**kw))


@pytest.mark.parametrize("argv, message", [
    (["--objectives", "success,completion", "--pruner", "median"], "--pruner median: Optuna cannot prune"),
    (["--objectives", "speed"], "--objectives 'speed'; allowed: distinct names from success, completion"),
    (["--storage", "sqlite:///x.db", "--n-jobs", "2"], "SQLite is not safe"),
    (["--n-trials", "0"], "argument --n-trials: 0 is out of range; allowed: an integer >= 1"),
])
def test_cli_refusals(tmp_path, capsys, argv, message):
    rc, _, _ = _study(tmp_path, "--n-trials", "1", *argv)
    assert rc == 2 and message in capsys.readouterr().err
    assert train_main(["--n-trials", "3", "--timesteps", "10", "--log-dir", str(tmp_path)]) == 2
    assert "--n-trials needs --optimize" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------- real studies

def test_a_study_leaves_its_folder_and_best_yml_trains(tmp_path, capsys):
    rc, folder, study = _study(tmp_path, "--n-trials", "3", "--pruner", "none", "--sampler", "random")
    assert rc == 0
    out = capsys.readouterr()
    assert sum(line.startswith("trial ") and " COMPLETE " in line for line in out.out.splitlines()) == 3
    # the figure in brackets is the trial's own best evaluation, said so (it read as the study's best)
    assert all("(its best evaluation " in line for line in out.out.splitlines() if line.startswith("trial "))
    trials = study.get_trials(states=(TrialState.COMPLETE,))
    assert len(trials) == 3
    for t in trials:  # the objective is the last evaluation, the best one beside it
        evs = t.user_attrs["evaluations"]
        assert len(evs) == 2 and t.value == evs[-1]["success"]
        assert t.user_attrs["best_success"] == max(e["success"] for e in evs)
        assert t.intermediate_values == {e["index"]: e["success"] for e in evs}
        assert (folder / "trials" / f"trial_{t.number:04d}" / "model.zip").exists()
    assert study.user_attrs["search_space"] == yaml.safe_load((SEARCH_DIR / "madsac.yml").read_text())
    assert "--optimize" in study.user_attrs["command"]
    rows = list(csv.DictReader((folder / "trials.csv").read_text().splitlines()))
    assert [r["state"] for r in rows] == ["COMPLETE"] * 3 and rows[0]["tune_seeds"] == "10000..10005"
    assert all(r["env_kwargs.reward.target"] and r["duration_s"] for r in rows)
    for png in ("optimization_history", "param_importances", "parallel_coordinate", "slice"):
        assert (folder / f"{png}.png").stat().st_size > 1000
    best = yaml.safe_load((folder / "best.yml").read_text())["default"]
    winner = study.best_trial.params
    assert best["target_entropy_ratio"] == winner["target_entropy_ratio"]
    assert best["env_kwargs"]["reward"]["target"] == winner["env_kwargs.reward.target"]
    assert best["env_kwargs"]["width_km"] == GAME["width_km"] and best["n_timesteps"] == 240
    rc = train_main(["--algo", "madsac", "--hparams", str(folder / "best.yml"), "--log-dir", str(tmp_path / "re"),
                     "--no-progress"])
    assert rc == 0
    cfg = yaml.safe_load((tmp_path / "re" / "madsac" / "surveillance-1_s0" / "config.yml").read_text())
    assert cfg["scenario"]["reward"]["target"] == winner["env_kwargs.reward.target"]
    assert cfg["hparams"]["n_timesteps"] == 240


def test_a_trial_is_scored_by_the_mean_over_its_seeds(tmp_path, monkeypatch):
    """--trial-seeds 2: each seed in its own folder (a config.yml that reruns it), every evaluation reported and
    stored as the mean over the seeds at the same point, each seed's values kept; and a seed trained in lockstep
    with another ends with the same weights as when it is a trial's only seed (--seed 1)."""
    import statistics

    import torch

    from uavsearch.algos import MADSAC
    from uavsearch.training.tune.objective import TrialEvalCallback

    real = TrialEvalCallback.evaluate

    def rates(self):  # the tiny game's rates are all 0: seed s scores (s + 1) x evaluation / 4 instead
        ev = real(self)
        ev.success = (1 + self.model.seed) * ev.index / 4
        ev.successes = round(ev.success * ev.episodes)
        return ev

    monkeypatch.setattr(TrialEvalCallback, "evaluate", rates)
    one = {"target_entropy_ratio": {"choices": [0.7]}}
    small = ["--timesteps", "120", "--eval-episodes", "4", "--n-trials", "1", "--pruner", "none"]
    rc, folder, study = _study(tmp_path, *small, "--trial-seeds", "2", space=one)
    assert rc == 0
    (t,) = study.trials
    per_seed = [[e["success"] for e in evs] for evs in t.user_attrs["seed_evaluations"]]
    assert per_seed == [[0.25, 0.5], [0.5, 1.0]]
    assert t.value == 0.75 and t.intermediate_values == {1: 0.375, 2: 0.75}
    assert [e["success"] for e in t.user_attrs["evaluations"]] == [0.375, 0.75]
    assert t.user_attrs["seed_success"] == [0.5, 1.0] and t.user_attrs["train_seeds"] == [0, 1]
    assert t.user_attrs["seed_sd"] == pytest.approx(statistics.stdev([0.5, 1.0]))
    assert t.user_attrs["evaluations"][-1]["episodes"] == 8  # 4 tuning episodes, each seed
    for seed in (0, 1):
        run = folder / "trials" / "trial_0000" / f"seed_{seed}"
        cfg = yaml.safe_load((run / "config.yml").read_text())
        assert cfg["seed"] == seed and f"--seed {seed} " in cfg["command"] and f"--run-dir {run}" in cfg["command"]
    (row,) = csv.DictReader((folder / "trials.csv").read_text().splitlines())
    assert (row["success"], row["seed_success"], row["train_seeds"]) == ("0.75", "0.5000;1.0000", "0;1")
    assert float(row["seed_sd"]) == pytest.approx(statistics.stdev([0.5, 1.0]))

    rc, alone, _ = _study(tmp_path, *small, "--seed", "1", space=one, name="alone")
    assert rc == 0
    both = MADSAC.load(folder / "trials" / "trial_0000" / "seed_1" / "model.zip").policy.state_dict()
    solo = MADSAC.load(alone / "trials" / "trial_0000" / "model.zip").policy.state_dict()
    assert both.keys() == solo.keys() and all(torch.equal(both[k], solo[k]) for k in both)


@pytest.mark.parametrize("pruner", ["median", "halving", "hyperband"])
def test_no_trial_is_pruned_before_a_third_of_its_budget(pruner):
    """Against finished trials that scored 1 at every evaluation (and at every rung: halving's and Hyperband's
    system attributes), a trial scoring 0 is pruned, at the earliest at the first evaluation at or past a third of
    the budget; the last is never put to the pruner (objective.py). --min-resource moves that point later, never
    earlier."""
    import math

    from uavsearch.training.tune.study import first_rung

    pruned_at = {}
    for n in range(2, 10):
        for min_resource in (None, *range(math.ceil(n / 3), n + 1)):
            spec = _spec(pruner=pruner, n_startup_trials=1, min_resource=min_resource)
            spec = dataclasses.replace(spec, setup=dataclasses.replace(spec.setup, n_evaluations=n))
            check_spec(spec)
            study = optuna.create_study(direction="maximize", pruner=make_pruner(spec))
            for _ in range(12):
                study.add_trial(optuna.trial.create_trial(
                    value=1.0, intermediate_values={r: 1.0 for r in range(1, n + 1)},
                    system_attrs={f"completed_rung_{k}": 1.0 for k in range(n)}))
            trial = study.ask()
            pruned = next((r for r in range(1, n) if (trial.report(0.0, r), trial.should_prune())[1]), None)
            first = first_rung(spec)
            assert first / n >= 1 / 3 and (min_resource is None or first == min_resource)
            assert pruned is None or pruned >= first, (n, min_resource, pruned)
            pruned_at[n, min_resource] = pruned
    if pruner != "hyperband":  # Hyperband's later brackets start past the first rung: it prunes there or later
        assert all(pruned_at[n, m] == (m or math.ceil(n / 3)) for n, m in pruned_at if (m or math.ceil(n / 3)) < n)
    assert sum(p is not None for p in pruned_at.values()) >= 10  # the rule does not just prune never


@pytest.mark.parametrize("argv, message", [
    (["--n-evaluations", "6", "--min-resource", "1"], "--min-resource 1 with --n-evaluations 6: nothing may be "
     "pruned before a third of the budget (MADSAC's early dip), and evaluation 1 of 6 is before it; allowed: 2..6"),
    (["--n-evaluations", "3", "--min-resource", "4"],
     "--min-resource 4 with --n-evaluations 3: evaluation 4 of 3 is past the last; allowed: 1..3"),
])
def test_an_early_first_rung_is_refused(tmp_path, capsys, argv, message):
    rc, folder, _ = _study(tmp_path, "--n-trials", "1", *argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and not folder.exists() and err == f"train.py: error: {message}"


def test_evaluations_follow_the_episode_budget(tmp_path):
    # with --episodes the evaluations are spread over team episodes: 8 episodes of 2 copies, evaluations at 4 and 8
    rc, folder, study = _study(tmp_path, "--n-trials", "1", "--timesteps", "100000", "--episodes", "8",
                               space={"target_entropy": {"low": -3.0, "high": -1.0}})
    assert rc == 0
    evs = study.trials[0].user_attrs["evaluations"]
    with open(folder / "trials" / "trial_0000" / "monitor.csv") as fh:
        episodes = len(fh.readlines()) - 2  # a comment line and the header
    assert [e["index"] for e in evs] == [1, 2] and episodes == 8
    assert 0 < evs[0]["timesteps"] < evs[1]["timesteps"] < 100000


def test_a_pruner_prunes_a_trial_below_the_median(tmp_path):
    # a finished trial that succeeded every time at every evaluation: the median pruner must stop the next trial,
    # which cannot match it after 240 agent-steps, at its first evaluation
    space = {"target_entropy": {"low": -3.0, "high": -1.0}}
    folder = tmp_path / "optuna" / "s"
    folder.mkdir(parents=True)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(folder / "journal.log")))
    study = optuna.create_study(study_name="s", storage=storage, direction="maximize")
    study.add_trial(optuna.trial.create_trial(
        params={"target_entropy": -2.0}, distributions={"target_entropy": optuna.distributions.FloatDistribution(
            -3.0, -1.0)}, value=1.0, intermediate_values={1: 1.0, 2: 1.0}))
    rc, _, study = _study(tmp_path, "--n-trials", "1", "--pruner", "median", "--n-startup-trials", "1", space=space)
    assert rc == 0
    t = study.trials[-1]
    assert t.state == TrialState.PRUNED and list(t.intermediate_values) == [1]
    assert t.user_attrs["pruned_reason"].startswith("pruner at evaluation 1")
    from uavsearch.algos import MADSAC

    assert MADSAC.load(folder / "trials" / "trial_0001" / "model.zip").num_timesteps < 240  # training stopped


def test_a_diverging_trial_is_pruned_with_its_reason(tmp_path):
    # a target weight of 1e30 sends the critic's loss to inf within a few updates
    rc, folder, study = _study(tmp_path, "--n-trials", "1", space={"env_kwargs.reward.target": {"choices": [1e30]}})
    assert rc == 0
    (t,) = study.trials
    assert t.state == TrialState.PRUNED
    assert t.user_attrs["pruned_reason"].startswith("diverged: ") and "inf" in t.user_attrs["pruned_reason"]
    assert "diverged" in list(csv.DictReader((folder / "trials.csv").read_text().splitlines()))[0]["pruned_reason"]


def test_two_workers_on_the_journal_finish_exactly_the_trials(tmp_path):
    space = {"target_entropy": {"low": -3.0, "high": -1.0}}
    # --n-trials per worker is exact; the study-wide --max-total-trials can overshoot by one on the journal when two
    # workers start the last trial at the same instant (docs/tuning.md), which fast trials make likely
    rc, folder, study = _study(tmp_path, "--n-jobs", "2", "--n-trials", "1",
                               "--timesteps", "120", "--n-evaluations", "1", "--eval-episodes", "2", space=space)
    assert rc == 0
    assert [t.number for t in study.trials] == [0, 1]
    assert all(t.state == TrialState.COMPLETE for t in study.trials)
    assert len({t.user_attrs["worker"] for t in study.trials}) == 2  # both processes worked, one trial each
    assert len({t.params["target_entropy"] for t in study.trials}) == 2  # no trial drawn twice
    assert len(list((folder / "trials").iterdir())) == 2


def test_two_objectives_give_a_pareto_front(tmp_path):
    rc, folder, study = _study(tmp_path, "--n-trials", "2", "--objectives", "success,completion",
                               "--timesteps", "120", "--n-evaluations", "1", space={
                                   "target_entropy": {"low": -3.0, "high": -1.0}})
    assert rc == 0
    assert [d.name for d in study.directions] == ["MAXIMIZE", "MINIMIZE"]
    for t in study.trials:
        ev = t.user_attrs["evaluations"][-1]
        assert t.values == [ev["success"], ev["completion_min"]] and 0 < ev["completion_min"] <= GAME["t_max_min"]
    assert (folder / "pareto_front.png").exists() and (folder / "best.yml").exists()


# ------------------------------------------------------------------- worker faults on the journal (issue 30, item 4)

ROOT = Path(__file__).resolve().parents[1]
SPACE = {"target_entropy": {"low": -3.0, "high": -1.0}}
FAST = ["--timesteps", "120", "--n-evaluations", "1", "--eval-episodes", "2", "--sampler", "random"]


def _study_process(tmp_path, name: str, *extra, pause_on: str = "config.yml"):
    """train.py --optimize in a process of its own, each trial pausing 2 s while it writes its config.yml (a
    trial to catch RUNNING), or the file ``pause_on``."""
    import os
    import subprocess
    import sys

    from uavsearch.training.checkpoints import PAUSE_ENV

    (tmp_path / "space.yml").write_text(yaml.safe_dump(SPACE))
    env = {**os.environ, PAUSE_ENV: pause_on, "UAVSEARCH_TEST_PAUSE_S": "2"}
    argv = [sys.executable, str(ROOT / "train.py"), "--algo", "madsac", "--optimize", "--study-name", name,
            "--log-dir", str(tmp_path), *TINY, *FAST, "--search-space", str(tmp_path / "space.yml"), *extra]
    return subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _journal(folder, name: str):
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(folder / "journal.log")))
    return optuna.load_study(study_name=name, storage=storage)


def _running_worker(folder, name: str, proc, timeout_s: float = 240.0):
    """(trial, pid of its worker) of a trial that is RUNNING inside its training (writing its config.yml)."""
    import time

    deadline = time.time() + timeout_s
    while time.time() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        if (folder / "journal.log").exists():
            try:
                running = _journal(folder, name).get_trials(states=(TrialState.RUNNING,))
            except KeyError:  # the study is not in the journal yet
                running = []
            for t in running:
                run_dir = t.user_attrs.get("run_dir")
                if run_dir and list(Path(run_dir).rglob(".config.yml.*.tmp")):  # a seed_<s>/ of it too
                    return t, int(t.user_attrs["worker"].rpartition(":")[2])
        time.sleep(0.1)
    raise AssertionError("no trial ran")


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_killed_worker_is_replaced_and_its_trial_run_again(tmp_path):
    """kill -9 of a journal-storage worker mid-trial: its trial is failed (not RUNNING for ever) and run again with
    its parameters by a worker started in its place, the study reaches --max-total-trials, and the parent writes
    trials.csv, best.yml and the plots (it raised and wrote none)."""
    import os
    import signal

    proc = _study_process(tmp_path, "k", "--n-jobs", "2", "--max-total-trials", "3")
    folder = tmp_path / "optuna" / "k"
    try:
        killed, pid = _running_worker(folder, "k", proc)
        os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    study = _journal(folder, "k")
    by_number = {t.number: t for t in study.trials}
    assert by_number[killed.number].state == TrialState.FAIL
    assert f"its worker (pid {pid}) died (exit code -9)" in by_number[killed.number].user_attrs["fail_reason"]
    (again,) = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed.number]
    assert again.state == TrialState.COMPLETE and again.params == killed.params
    assert len(study.get_trials(states=(TrialState.COMPLETE,))) >= 3
    assert not study.get_trials(states=(TrialState.RUNNING, TrialState.WAITING))
    rows = {int(r["number"]): r for r in csv.DictReader((folder / "trials.csv").read_text().splitlines())}
    assert rows[again.number]["retried_from"] == str(killed.number)
    assert yaml.safe_load((folder / "best.yml").read_text())["default"]["target_entropy"] == \
        study.best_trial.params["target_entropy"]
    assert (folder / "optimization_history.png").is_file()


@pytest.mark.slow
def test_a_stopped_study_fails_its_running_trials_and_its_workers_end(tmp_path):
    """SIGTERM (as Ctrl-C) of the study's parent: its workers end, their trials failed, not RUNNING, and it writes
    its files. kill -9 of the parent: the workers stop themselves."""
    import signal
    import time

    proc = _study_process(tmp_path, "t", "--n-jobs", "2", "--max-total-trials", "6")
    folder = tmp_path / "optuna" / "t"
    try:
        _, pid = _running_worker(folder, "t", proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert not _alive(pid) and (folder / "trials.csv").is_file()
    study = _journal(folder, "t")
    assert not study.get_trials(states=(TrialState.RUNNING,))
    assert any(t.user_attrs.get("fail_reason") == "stopped (Ctrl-C or SIGTERM)" for t in study.trials)

    proc = _study_process(tmp_path, "t", "--n-jobs", "2", "--max-total-trials", "6")
    try:
        _, pid = _running_worker(folder, "t", proc)
        proc.kill()  # SIGKILL: nothing of the parent runs
        proc.communicate(timeout=60)
        deadline = time.time() + 60
        while _alive(pid) and time.time() < deadline:
            time.sleep(0.2)
        assert not _alive(pid)  # the orphan noticed and stopped
    finally:
        proc.kill()
    # (the next run's handling of the trial left RUNNING: test_a_trial_killed_after_an_evaluation_resumes_...)


@pytest.mark.slow
def test_a_trial_killed_after_an_evaluation_resumes_its_seeds_from_their_checkpoints(tmp_path, capsys):
    """kill -9 of the study (the session ends) once both seeds of its 2-seed trial have a checkpoint at their first
    evaluation: the same study with another scoring flag is refused before anything changes; the same command again
    fails the dead worker's RUNNING trial and runs it on from those checkpoints, in its own folders (train.py's resume: each seed's
    config.yml records it), keeps the first round's evaluations as they were instead of training them again, and
    completes the trial with both rounds reported."""
    import json
    import time

    from uavsearch.training.tune.objective import EVALUATIONS_FILE

    args = ["--trial-seeds", "2", "--max-total-trials", "1", "--timesteps", "240", "--n-evaluations", "2"]
    proc = _study_process(tmp_path, "c", *args, pause_on=EVALUATIONS_FILE)  # a 2 s pause at every evaluation
    folder = tmp_path / "optuna" / "c"
    try:
        deadline = time.time() + 240
        while time.time() < deadline:
            assert proc.poll() is None, proc.stderr.read()
            seeds = sorted(folder.parent.parent.rglob("seed_*"))
            if len(seeds) == 2 and all(list((d / "checkpoints").glob("evaluation_*_steps.json")) for d in seeds):
                break
            time.sleep(0.05)
        proc.kill()  # SIGKILL mid-trial, while seed 0 writes its second (last) evaluation (the 2 s pause)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    (killed,) = _journal(folder, "c").get_trials(states=(TrialState.RUNNING,))
    first = [json.loads((d / EVALUATIONS_FILE).read_text())[0] for d in seeds]
    rc, _, _ = _study(tmp_path, *FAST, *args[:1], "1", *args[2:], name="c", space=SPACE)
    assert rc == 2 and "--trial-seeds 1: study 'c' scores its trials with --trial-seeds 2" in capsys.readouterr().err
    assert _journal(folder, "c").trials[killed.number].state == TrialState.RUNNING  # refused before any change
    rc, _, study = _study(tmp_path, *FAST, *args, name="c", space=SPACE)
    assert rc == 0
    dead = study.trials[killed.number]
    assert dead.state == TrialState.FAIL and "its worker was gone" in dead.user_attrs["fail_reason"]
    (again,) = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed.number]
    assert again.state == TrialState.COMPLETE and again.params == killed.params
    assert not study.get_trials(states=(TrialState.RUNNING, TrialState.WAITING))
    assert again.user_attrs["run_dirs"] == [str(d) for d in seeds]  # on in the dead trial's folders
    for d in seeds:
        (resume,) = yaml.safe_load((d / "config.yml").read_text())["resumes"]
        assert resume["start_timesteps"] > 0 and "evaluation_" in resume["from"]
    round1 = again.user_attrs["evaluations"][0]
    assert round1["successes"] == sum(e["successes"] for e in first)  # kept, not trained and evaluated again
    assert round1["timesteps"] == round(sum(e["timesteps"] for e in first) / 2)
    assert sorted(again.intermediate_values) == [1, 2]
    assert all((d / "model.zip").is_file() for d in seeds)
    assert again.user_attrs["fail_reason"] is None  # the dead run's reason, inherited, is not shown as its own
    assert "[its worker was gone" not in format_trial(again, ("success",))


def test_a_rerun_of_a_study_draws_new_parameters(tmp_path):
    """The same command again continues the study with new draws, not the first run's (its sampler's seed)."""
    first = _study(tmp_path, "--n-trials", "1", *FAST, space=SPACE)[2].trials
    again = _study(tmp_path, "--n-trials", "1", *FAST, space=SPACE)[2].trials
    assert len(again) == 2 and again[0].params == first[0].params
    assert again[1].params["target_entropy"] != first[0].params["target_entropy"]


def test_a_full_disk_leaves_a_studys_outputs_as_they_were(tmp_path, monkeypatch, capsys):
    """trials.csv, best.yml and the plots are written all at once: no space left for best.yml, and the previous
    trials.csv and best.yml are as they were, no temporary file left (on 556e07b trials.csv was new, best.yml cut);
    through train.py --optimize that is one line."""
    import errno

    from uavsearch.training import checkpoints
    from uavsearch.training.tune import study as tune_study

    spec = dataclasses.replace(_spec(), study_dir=str(tmp_path))
    study = optuna.create_study(direction="maximize")
    dists = {"target_entropy": optuna.distributions.CategoricalDistribution([-2.0, -1.0]),
             "batch_size": optuna.distributions.IntDistribution(16, 32, step=16)}
    for value, params in ((0.4, {"target_entropy": -2.0, "batch_size": 16}), (0.6, {"target_entropy": -1.0,
                                                                                     "batch_size": 32})):
        study.add_trial(optuna.trial.create_trial(params=params, distributions=dists, value=value))
    old = {name: f"the previous study's {name}\n".encode() for name in ("trials.csv", "best.yml")}
    for name, data in old.items():
        (tmp_path / name).write_bytes(data)
    stage = checkpoints.stage

    def full(path, write):
        if Path(path).name == "best.yml":
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return stage(path, write)

    monkeypatch.setattr(checkpoints, "stage", full)
    with pytest.raises(OSError) as info:
        tune_study.write_outputs(spec, study)
    assert info.value.errno == errno.ENOSPC
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old
    monkeypatch.undo()
    tune_study.write_outputs(spec, study)
    assert "batch_size: 32" in (tmp_path / "best.yml").read_text()
    assert (tmp_path / "trials.csv").read_bytes() != old["trials.csv"]

    def no_space(spec, progress=True):
        raise OSError(errno.ENOSPC, "No space left on device", str(Path(spec.study_dir) / "trials.csv"))

    monkeypatch.setattr(tune_study, "optimize", no_space)
    capsys.readouterr()
    assert train_main(["--algo", "madsac", "--optimize", "--study-name", "s", "--log-dir", str(tmp_path), *TINY,
                       "--n-trials", "1"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"train.py: error: no space left on the device of {tmp_path / 'optuna' / 's' / 'trials.csv'} (No space left "
        "on device; nothing was overwritten): free some space and run it again")


def test_a_retried_trial_trains_only_the_seeds_that_had_not_finished(tmp_path):
    """A retry (the study's own: WAITING, the original's user attributes and parameters) of a 2-seed trial whose
    seed 0 had trained its whole budget and whose seed 1 had no checkpoint left (its final save gone): seed 0 is
    not trained again (its files and
    evaluations as they were, the first round reported as it was), seed 1 trains afresh in the retry's folder."""
    import json

    from uavsearch.training.tune.objective import EVALUATIONS_FILE

    args = ["--trial-seeds", "2", "--n-trials", "1", *FAST]  # one evaluation, at the end: no checkpoint before it
    rc, folder, study = _study(tmp_path, *args, name="f", space=SPACE)
    assert rc == 0
    (first,) = study.trials
    seed0, seed1 = (Path(d) for d in first.user_attrs["run_dirs"])
    kept = {p: p.stat().st_mtime_ns for p in (seed0 / "model.zip", seed0 / "config.yml")}
    for name in ("model.json", "model.zip", "replay_buffer.pkl"):  # seed 1 as if killed before its final save
        (seed1 / name).unlink()
    study.add_trial(optuna.create_trial(state=TrialState.WAITING, params=first.params,
                                        distributions=first.distributions, user_attrs=first.user_attrs,
                                        system_attrs={"failed_trial": first.number, "retry_history": [first.number]}))
    rc, _, study = _study(tmp_path, *args, name="f", space=SPACE)
    assert rc == 0
    again = study.trials[1]
    assert again.state == TrialState.COMPLETE and again.params == first.params
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # seed 0 was not trained again
    assert again.user_attrs["run_dirs"][0] == str(seed0) and again.user_attrs["resumed_from"][1] is None
    fresh = Path(again.user_attrs["run_dirs"][1])
    assert fresh.parent.name == "trial_0001" and (fresh / "model.zip").is_file()
    assert not yaml.safe_load((fresh / "config.yml").read_text())["resumes"]
    assert again.user_attrs["seed_evaluations"][0] == json.loads((seed0 / EVALUATIONS_FILE).read_text())
    assert sorted(again.intermediate_values) == [1]


def _killed_tries(rounds_per_try: list[int]) -> list:
    """A study's tries of one trial, each killed (its worker gone) after reporting evaluation rounds 1..n (n from
    ``rounds_per_try``), each failed and queued again by :func:`recover_trials`; returns the trials."""
    study = optuna.create_study(direction="maximize")
    for n in rounds_per_try:
        trial = study.ask()  # the queued retry first, as a worker takes it
        trial.suggest_float("learning_rate", 1e-4, 1e-2, log=True)
        trial.set_user_attr("worker", "gone:1")
        for step in range(1, n + 1):
            trial.report(0.1 * step, step)
        assert recover_trials(study, lambda worker: worker == "gone:1", "killed") == [trial.number]
        if study.trials[-1].state != TrialState.WAITING:
            break
    return study.trials


def test_a_killed_trial_is_retried_while_each_try_gets_further():
    """Killed at every session's end, each try resuming one evaluation round further: retried past MAX_RETRY
    tries, the same parameters each time and the retry history kept; one that stops getting further is retried
    MAX_RETRY times more, then left failed; one that never reports is retried as Optuna's own callback would."""
    trials = _killed_tries([1, 2, 3, 4, 5, 6])
    assert len(trials) == 7 and trials[-1].state == TrialState.WAITING  # six kills, the seventh try queued
    assert {t.params == trials[0].params for t in trials} == {True}
    assert trials[-1].system_attrs["retry_history"] == [0, 1, 2, 3, 4, 5]
    stuck = _killed_tries([1, 2, 2, 2, 2])  # round 2 reached, then MAX_RETRY tries that got no further
    assert [t.state for t in stuck] == [TrialState.FAIL] * 5 + [TrialState.WAITING]
    stuck = _killed_tries([1, 2, 2, 2, 2, 2, 2])
    assert len(stuck) == 6 and {t.state for t in stuck} == {TrialState.FAIL}
    never = _killed_tries([0] * 8)
    assert len(never) == 1 + MAX_RETRY and {t.state for t in never} == {TrialState.FAIL}
    assert stalled_tries(never[-1], never[:-1]) == 1 + MAX_RETRY


# ------------------------------------------------------------------------------------------- the untuned trial

def test_the_untuned_recipe_is_read_as_optunas_params_and_values_outside_the_space_are_named():
    space = parse_space({"learning_rate": {"low": 1e-4, "high": 1e-2, "log": True},
                         "batch_size": {"choices": [43, 86]}, "policy.net_arch": {"choices": [[64, 64], [256, 256]]},
                         "gamma": {"low": 0.97, "high": 0.99},  # the recipe's 0.95 is outside
                         "n_steps": {"low": 1, "high": 5, "step": 2},
                         "env_kwargs.reward.target": {"low": 1.0, "high": 9.0}}, "madsac")
    cfg = load_hparams("madsac", "surveillance", overrides={"policy": {"net_arch": [256, 256]}})
    sc = load_scenario("surveillance", 1, **cfg.env_kwargs)
    values, outside = base_values(space, to_dict(cfg), to_dict(sc))
    assert values == {"learning_rate": cfg.learning_rate, "batch_size": cfg.batch_size, "policy.net_arch": "[256, 256]",
                      "n_steps": 1, "env_kwargs.reward.target": sc.reward.target}
    assert outside == [f"gamma={cfg.gamma!r}"]
    # a reward weight that env_kwargs sets is the one read
    cfg = load_hparams("madsac", "surveillance", overrides={"env_kwargs": {"reward": {"target": 7.5}}})
    assert base_values(space, to_dict(cfg), to_dict(load_scenario("surveillance", 1, **cfg.env_kwargs)))[0][
        "env_kwargs.reward.target"] == 7.5


@pytest.mark.parametrize("path, dist, inside, outside", [
    ("gamma", {"low": 0.0, "high": 1.0}, [0.0, 0.5, 1.0], [-0.1, 1.5, True, "0.5", None]),
    ("gamma", {"low": 0.0, "high": 1.0, "step": 0.25}, [0.25, 1.0], [0.3]),
    ("n_steps", {"low": 1, "high": 4}, [1, 3], [2.5, 5]),
    ("policy.net_arch", {"choices": [[64, 64], [128]]}, [[64, 64], (64, 64), [128]], [[64], 64]),
])
def test_a_parameter_says_which_values_it_can_take(path, dist, inside, outside):
    (p,) = parse_space({path: dist}, "madsac").params
    assert all(p.contains(v) for v in inside) and not any(p.contains(v) for v in outside)


def test_a_study_starts_with_the_untuned_recipe_once_however_often_it_is_opened(tmp_path):
    space = {"target_entropy_ratio": {"low": 0.4, "high": 0.95}, "env_kwargs.reward.target": {"low": 0.5, "high": 20.0}}
    recipe = load_hparams("madsac", "surveillance")
    _, folder, study = _study(tmp_path, "--n-trials", "2", *FAST, space=space)
    first = study.trials
    rows = list(csv.DictReader((folder / "trials.csv").read_text().splitlines()))
    assert [r["base_trial"] for r in rows] == ["True", ""]
    assert first[0].params == {"target_entropy_ratio": recipe.target_entropy_ratio,
                               "env_kwargs.reward.target": load_scenario("surveillance", 1).reward.target}
    assert first[0].user_attrs["base_trial"] is True and "base_trial" not in first[1].user_attrs
    assert first[1].params != first[0].params  # the sampler's own draw after it
    again = _study(tmp_path, "--n-trials", "1", *FAST, space=space)[2].trials
    assert len(again) == 3 and sum(t.params == first[0].params for t in again) == 1
    none = _study(tmp_path, "--n-trials", "1", "--no-base-trial", *FAST, space=space, name="n")[2].trials
    assert none[0].params != first[0].params and "base_trial" not in none[0].user_attrs


def test_retrain_best_trains_the_best_trials_and_the_untuned_one_on_fresh_seeds(tmp_path, capsys):
    """--retrain-best K: the K best complete trials and the untuned recipe, each trained on every fresh seed with
    its own parameters at the study's budget; a rerun trains nothing; a trial's seed is refused."""
    rc, folder, study = _study(tmp_path, "--n-trials", "2", "--pruner", "none", "--sampler", "random")
    assert rc == 0
    done = sorted(study.get_trials(states=(TrialState.COMPLETE,)), key=lambda t: (-t.value, t.number))
    untuned = next(t for t in study.trials if t.user_attrs.get("base_trial"))
    base = ["--algo", "madsac", "--optimize", "--study-name", "s", "--log-dir", str(tmp_path), *TINY,
            "--n-trials", "2", "--pruner", "none", "--sampler", "random"]
    capsys.readouterr()
    assert train_main([*base, "--retrain-best", "1", "--retrain-seeds", "7", "--n-jobs", "2"]) == 0
    out = folder / "retrain"
    rows = list(csv.DictReader((out / "rows.csv").read_text().splitlines()))
    want = [done[0]] + ([] if done[0].params == untuned.params else [untuned])
    assert [int(r["trial"]) for r in rows] == [t.number for t in want]
    assert rows[-1]["row"] == "untuned" or done[0].params == untuned.params
    for t in want:
        for seed in (7,):
            run = out / f"trial_{t.number:04d}" / "madsac" / f"surveillance-1_s{seed}"
            cfg = yaml.safe_load((run / "config.yml").read_text())
            assert (run / "model.zip").is_file() and cfg["seed"] == seed
            assert cfg["hparams"]["target_entropy_ratio"] == pytest.approx(t.params["target_entropy_ratio"])
            assert cfg["scenario"]["reward"]["target"] == pytest.approx(t.params["env_kwargs.reward.target"])
            assert cfg["hparams"]["n_timesteps"] == 240  # the study's budget
    md = (out / "rows.md").read_text()
    assert "evaluate.py --runs" in md and "--reference untuned" in md and "--episodes-block confirmation" in md
    # and each run's checkpoint chosen on tuning episodes the study did not score on, played with --load selected
    assert f"select_checkpoint {out / f'trial_{want[0].number:04d}' / 'madsac'}" in md and "--seed 20000" in md
    assert md.count("--load selected --reference untuned") == 2
    assert len(study.trials) == len(optuna.load_study(study_name="s", storage=study._storage).trials)  # none started
    capsys.readouterr()
    assert train_main([*base, "--retrain-best", "1", "--retrain-seeds", "7"]) == 0
    assert "0 runs to train" in capsys.readouterr().out
    # a run killed before its first checkpoint (no final model) is trained again, its folder moved aside
    killed = out / f"trial_{want[0].number:04d}" / "madsac" / "surveillance-1_s7"
    (killed / "model.zip").unlink()
    assert train_main([*base, "--retrain-best", "1", "--retrain-seeds", "7"]) == 0
    assert "1 runs to train" in capsys.readouterr().out and (killed / "model.zip").is_file()
    assert exit_status(train_main, [*base, "--retrain-best", "1", "--retrain-seeds", "0,9"]) == 2
    assert "--retrain-seeds: 0 trained the study's trials" in capsys.readouterr().err
    assert exit_status(train_main, [*base, "--retrain-best", "1", "--retrain-seeds", "7,x"]) == 2
    assert "--retrain-seeds '7,x'" in capsys.readouterr().err


def _queue(tmp_path, trials) -> str:
    (tmp_path / "queue.yml").write_text(yaml.safe_dump({"trials": trials}))
    return str(tmp_path / "queue.yml")


def test_a_queue_file_queues_its_trials_once_in_order_after_the_untuned_one(tmp_path):
    """--enqueue FILE: its trials run first (after the untuned recipe), with their parameters, from_trial's
    parameters changed by params, a parameter left out drawn by the sampler, each marked with its why; the study
    opened again with the same file queues nothing again."""
    space = {"target_entropy_ratio": {"low": 0.4, "high": 0.95}, "policy.net_arch": {"choices": [[16, 16], [32, 32]]},
             "env_kwargs.reward.target": {"low": 0.5, "high": 20.0}}
    queue = _queue(tmp_path, [
        {"why": "both given", "params": {"target_entropy_ratio": 0.5, "policy.net_arch": [32, 32],
                                         "env_kwargs.reward.target": 2.0}},
        {"why": "the untuned one, a larger target", "from_trial": 0, "params": {"env_kwargs.reward.target": 9.0}},
        {"why": "one given", "params": {"target_entropy_ratio": 0.9}}])
    _, folder, study = _study(tmp_path, "--n-trials", "5", "--enqueue", queue, *FAST, space=space)
    t = study.trials
    assert t[0].user_attrs["base_trial"] is True
    assert t[1].params == {"target_entropy_ratio": 0.5, "policy.net_arch": "[32, 32]", "env_kwargs.reward.target": 2.0}
    assert t[2].params == {**t[0].params, "env_kwargs.reward.target": 9.0}
    assert t[3].params["target_entropy_ratio"] == 0.9 and set(t[3].params) == set(space)
    assert [x.user_attrs.get("queued") for x in t] == [None, "both given", "the untuned one, a larger target",
                                                       "one given", None]
    rows = list(csv.DictReader((folder / "trials.csv").read_text().splitlines()))
    assert [r["queued"] for r in rows[1:4]] == ["both given", "the untuned one, a larger target", "one given"]
    # each trial's run trained what it was queued with
    cfg = yaml.safe_load((Path(t[1].user_attrs["run_dir"]) / "config.yml").read_text())
    assert cfg["hparams"]["policy"]["net_arch"] == [32, 32] and cfg["hparams"]["target_entropy_ratio"] == 0.5
    assert cfg["scenario"]["reward"]["target"] == 2.0
    again = _study(tmp_path, "--n-trials", "1", "--enqueue", queue, *FAST, space=space)[2].trials
    assert len(again) == 6 and "queued" not in again[5].user_attrs  # the sampler's own draw
    assert sum(x.params == t[1].params for x in again) == 1


@pytest.mark.parametrize("trials, message", [
    ([{"why": "x", "params": {"gamma": 0.9}}], "trials[0].params: 'gamma' is not searched by"),
    ([{"why": "x", "params": {"target_entropy_ratio": 2.0}}],
     "trials[0].params.target_entropy_ratio = 2.0; allowed: a number in [0.4, 0.95]"),
    ([{"why": "x", "params": {"policy.net_arch": [8]}}], "allowed: one of [16, 16], [32, 32]"),
    ([{"params": {"target_entropy_ratio": 0.5}}], "trials[0] is ['params']; allowed: a mapping of why (required)"),
    ([{"why": "x", "from_trial": -1}], "trials[0].from_trial = -1; allowed: a trial number"),
    ([{"why": "x"}], "trials[0].params = {}; allowed: a mapping of searched parameters"),
])
def test_a_bad_queue_file_is_one_line_naming_the_entry_and_queues_nothing(tmp_path, capsys, trials, message):
    space = {"target_entropy_ratio": {"low": 0.4, "high": 0.95}, "policy.net_arch": {"choices": [[16, 16], [32, 32]]}}
    rc, folder, _ = _study(tmp_path, "--n-trials", "1", "--enqueue", _queue(tmp_path, trials), *FAST, space=space)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and message in err and len(err.splitlines()) == 1, err
    assert not folder.exists()


def test_a_queued_trial_from_a_trial_the_study_lacks_queues_none_of_the_file(tmp_path, capsys):
    space = {"target_entropy_ratio": {"low": 0.4, "high": 0.95}}
    _, folder, study = _study(tmp_path, "--n-trials", "1", *FAST, space=space)
    queue = _queue(tmp_path, [{"why": "fine", "params": {"target_entropy_ratio": 0.6}},
                              {"why": "no such trial", "from_trial": 7}])
    capsys.readouterr()
    rc, _, _ = _study(tmp_path, "--n-trials", "1", "--enqueue", queue, *FAST, space=space)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "trials[1].from_trial = 7: study 's' has no trial 7 with parameters; allowed: one of its " \
                       "trials, 0..0" in err, err
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(folder / "journal.log")))
    assert len(optuna.load_study(study_name="s", storage=storage).trials) == 1


def test_report_writes_the_studys_files_as_its_storage_holds_it_and_runs_nothing(tmp_path, capsys):
    """--report: trials.csv, best.yml and the plots of the study as it is, no trial run or queued; a study that was
    never run is one line, and makes no journal."""
    rc, folder, study = _study(tmp_path, "--n-trials", "2", *FAST)
    assert rc == 0
    before = (folder / "trials.csv").read_text()
    for name in ("trials.csv", "best.yml", "optimization_history.png"):
        (folder / name).unlink()
    rc, _, again = _study(tmp_path, "--n-trials", "2", "--report", *FAST)
    assert rc == 0 and len(again.trials) == len(study.trials) == 2
    assert (folder / "trials.csv").read_text() == before
    assert (folder / "best.yml").is_file() and (folder / "optimization_history.png").stat().st_size > 0
    capsys.readouterr()
    rc, other, _ = _study(tmp_path, "--n-trials", "1", "--report", *FAST, name="never")
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--report: no journal" in err and len(err.splitlines()) == 1 and not other.exists()
    rc, _, _ = _study(tmp_path, "--n-trials", "1", "--report", "--retrain-best", "1", *FAST)
    assert rc == 2 and "--report with --retrain-best" in capsys.readouterr().err
    # with --enqueue it queues the file's trials for the study's workers, and runs none of them
    queue = _queue(tmp_path, [{"why": "for the workers", "from_trial": 1, "params": {"target_entropy_ratio": 0.6}}])
    rc, _, queued = _study(tmp_path, "--n-trials", "2", "--report", "--enqueue", queue, *FAST)
    assert rc == 0 and [t.state for t in queued.trials] == [TrialState.COMPLETE] * 2 + [TrialState.WAITING]
    assert "--enqueue" in capsys.readouterr().err
    rows = list(csv.DictReader((folder / "trials.csv").read_text().splitlines()))
    assert [r["queued"] for r in rows] == ["", "", "for the workers"]
