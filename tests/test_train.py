"""train.py and evaluate.py --runs end to end on a few hundred steps; config errors; resume; reproducibility."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
import yaml
from conftest import exit_status

from uavsearch.cli import evaluate_main, train_main
from uavsearch.config import ConfigError
from uavsearch.training.hparams import load_hparams

TINY = ["--set", "learning_starts=60", "--set", "batch_size=16", "--set", "policy.net_arch=[16,16]",
        "--set", "env_kwargs.width_km=20.0", "--set", "env_kwargs.height_km=10.0",
        "--set", "env_kwargs.datum_km=[10.0,5.0]", "--set", "env_kwargs.red_start_km=[5.0,5.0]",
        "--set", "env_kwargs.t_max_min=5.0", "--n-envs", "2", "--no-progress"]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _train(tmp_path, algo="madsac", steps=300, seed=0, *extra):
    rc = train_main(["--algo", algo, "--timesteps", str(steps), "--seed", str(seed), "--log-dir", str(tmp_path / "runs"),
                     *TINY, *extra])
    assert rc == 0
    return tmp_path / "runs" / algo / f"surveillance-1_s{seed}"


@pytest.mark.parametrize("algo", ["madsac", "sac"])
def test_train_writes_the_run_folder(tmp_path, algo):
    run = _train(tmp_path, algo, 360, 0, "--save-freq", "120")
    for name in ("model.zip", "replay_buffer.pkl", "config.yml", "monitor.csv"):
        assert (run / name).exists(), name
    assert any((run / "tb").iterdir())
    assert sorted(p.name for p in (run / "checkpoints").glob("*.zip"))[:1] == ["rl_model_120_steps.zip"]
    cfg = yaml.safe_load(open(run / "config.yml"))
    assert cfg["algo"] == algo and cfg["hparams"]["batch_size"] == 16 and cfg["scenario"]["width_km"] == 20.0
    assert "train.py" in cfg["command"] and "--timesteps 360" in cfg["command"]
    rows = list(csv.reader(open(run / "monitor.csv")))
    assert rows[1] == ["r", "l", "t", "detected", "localized", "neutralized", "success", "completion_min"]
    assert len(rows) > 2  # 5-minute episodes: several finished in 360 agent-steps


def test_same_seed_same_model(tmp_path):
    a = _train(tmp_path / "a", "madsac", 240, 3)
    b = _train(tmp_path / "b", "madsac", 240, 3)
    from uavsearch.algos import MADSAC

    pa = MADSAC.load(a / "model.zip").policy.state_dict()
    pb = MADSAC.load(b / "model.zip").policy.state_dict()
    assert all(torch.equal(pa[k], pb[k]) for k in pa)


def test_resume_continues_the_step_count(tmp_path, capsys):
    run = _train(tmp_path, "madsac", 240, 0, "--save-freq", "120")
    # the run's own arguments (algo, scenario overrides, n_envs, save_freq) come from its config.yml
    rc = train_main(["--timesteps", "480", "--resume", str(run), "--no-progress"])
    assert rc == 0
    assert f"from {run / 'model.zip'} (240 agent-steps" in capsys.readouterr().err
    from uavsearch.algos import MADSAC

    model = MADSAC.load(run / "model.zip")
    assert model.num_timesteps == 480
    assert (run / "resumed-240.monitor.csv").exists() and (run / "monitor.csv").exists()
    cfg = yaml.safe_load(open(run / "config.yml"))
    assert "--timesteps 240" in cfg["command"] and [r["start_timesteps"] for r in cfg["resumes"]] == [240]
    # one replay buffer in the run: the final pair's
    assert sorted(p.name for p in run.rglob("*.pkl")) == ["replay_buffer.pkl"]
    # the budget is the run's: met, so nothing more is trained
    rc = train_main(["--resume", str(run), "--no-progress"])
    assert rc == 0 and "budget met (480 of 480 agent-steps" in capsys.readouterr().err
    assert MADSAC.load(run / "model.zip").num_timesteps == 480


@pytest.mark.parametrize("argv, message", [
    (["--algo", "ppo"], "unknown algorithm 'ppo'; allowed: madsac, maddpg, sac"),
    (["--set", "bogus=1"], "unknown key(s) 'bogus'"),
    (["--set", "env_kwargs.uav.warp=9"], "unknown key(s) 'warp' in Scenario.uav"),
    (["--scenario", "harbour"], "unknown scenario 'harbour'"),
    (["--device", "tpu"], "argument --device: 'tpu' is not allowed; allowed: cpu, cuda, cuda:N or auto"),
    (["--resume", "/nonexistent/run"], "no model there"),
    (["--eval-episodes", "0"], "argument --eval-episodes: 0 is out of range; allowed: an integer >= 1"),
    (["--eval-freq", "-5"], "argument --eval-freq: -5 is out of range; allowed: an integer >= 0"),
    (["--n-envs", "0"], "argument --n-envs: 0 is out of range"),
    (["--n-envs", "257"], "--n-envs = 257 is out of range; allowed: [1, 256]"),
    (["--timesteps", "-3"], "argument --timesteps: -3 is out of range"),
    (["--episodes", "-1"], "argument --episodes: -1 is out of range"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, argv, message):
    rc = exit_status(train_main, ["--timesteps", "10", "--log-dir", str(tmp_path), "--no-progress", *argv])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


def test_hparams_files_resolve_to_the_papers_table_7():
    """Table 7 where we follow it; tau is 0.01, not 0.001 (docs/training.md), and a minibatch is 256 agent
    transitions: 86 joint transitions of 3 agents for the centralized critics."""
    for algo in ("sac", "madsac", "maddpg"):
        cfg = load_hparams(algo, "surveillance")
        assert (cfg.learning_rate, cfg.buffer_size, cfg.gamma, cfg.tau) == (1e-3, 100_000, 0.95, 0.01)
        agent_transitions = cfg.batch_size * (1 if algo == "sac" else 3)
        assert abs(agent_transitions - 256) <= 2
    with pytest.raises(ConfigError, match="allowed keys"):
        load_hparams("sac", "surveillance", overrides={"policy_delay": 2})  # a MADSAC field, not SAC's


def test_evaluate_runs_pools_seeds_into_one_row(tmp_path):
    _train(tmp_path, "madsac", 240, 0)
    _train(tmp_path, "madsac", 240, 1)
    scen = tmp_path / "tiny.yml"
    scen.write_text("width_km: 20.0\nheight_km: 10.0\ndatum_km: [10.0, 5.0]\nred_start_km: [5.0, 5.0]\n"
                    "t_max_min: 5.0\n")
    out = tmp_path / "eval"
    rc = evaluate_main(["--baselines", "rule", "--runs", str(tmp_path / "runs"), "--scenario", str(scen),
                        "--episodes", "4", "--reference", "rule", "--out", str(out), "--no-progress"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [r["algorithm"] for r in rows] == ["rule", "madsac"]
    assert rows[1]["seeds"] == "2" and rows[1]["episodes"] == "8"
    assert rows[1]["ci95_method"] == "t_seeds"  # two seeds: the primary interval is over the seeds' rates
    assert [rows[0][c] for c in ("reference", "diff_vs_reference", "mcnemar_p")] == ["rule", "0.0000", "1"]
    diff = float(rows[1]["diff_vs_reference"])
    assert diff == pytest.approx(float(rows[1]["detection_rate"]) - float(rows[0]["detection_rate"]), abs=2e-4)
    assert float(rows[1]["diff_ci95_low"]) <= diff <= float(rows[1]["diff_ci95_high"])
    # seeds.csv: each run's rate, then their mean (the pooled rate here, with equal episodes per seed)
    seeds = list(csv.DictReader(open(out / "seeds.csv")))
    assert [r["seed"] for r in seeds] == ["0", "1", "mean"]
    rates = [float(r["detection_rate"]) for r in seeds]
    assert rates[2] == pytest.approx((rates[0] + rates[1]) / 2, abs=1e-4)
    assert rates[2] == pytest.approx(float(rows[1]["detection_rate"]), abs=1e-4)
    seed_diffs = [float(r["diff_vs_reference"]) for r in seeds]  # each seed paired with rule, then their mean
    assert seed_diffs[2] == pytest.approx(diff, abs=2e-4) and seed_diffs[2] == pytest.approx(sum(seed_diffs[:2]) / 2,
                                                                                              abs=2e-4)
    # LABEL=DIR names a row, to tell variants of one algorithm apart
    rc = evaluate_main(["--baselines", "", "--runs", f"variant={tmp_path / 'runs' / 'madsac' / 'surveillance-1_s0'}",
                        str(tmp_path / "runs" / "madsac" / "surveillance-1_s1"), "--scenario", str(scen),
                        "--episodes", "2", "--reference", "variant", "--out", str(out), "--no-progress"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [(r["algorithm"], r["seeds"]) for r in rows] == [("variant", "1"), ("madsac", "1")]
    assert [r["reference"] for r in rows] == ["variant", "variant"] and rows[0]["diff_ci95_high"] == "0.0000"


def test_ctrl_c_saves_a_checkpoint(tmp_path):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    # a small replay buffer: the interrupted checkpoint pickles all of it (the default's 100,000 rows, ~140 MB)
    cmd = [sys.executable, str(root / "train.py"), "--algo", "sac", "--timesteps", "10000000", "--log-dir",
           str(tmp_path), *TINY, "--set", "buffer_size=5000"]
    # SIGINT back to its default in the child: a shell's background job (`cmd &`, nohup) starts with SIGINT ignored,
    # and a Python started so never raises KeyboardInterrupt
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    run = tmp_path / "sac" / "surveillance-1_s0"
    deadline = time.time() + 300  # a cold numba cache compiles the kernels first
    # learn() has started once SB3's logger has written its TensorBoard file
    while not list(run.glob("tb/*/events*")) and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert list((run / "checkpoints").glob("interrupted_*_steps.zip")), err
    assert list((run / "checkpoints").glob("interrupted_replay_buffer_*_steps.pkl"))
    assert f"--resume {run}" in err
    from uavsearch.training.checkpoints import newest_complete

    assert newest_complete(run).model.name.startswith("interrupted_")  # what --resume RUN continues from


def test_evaluate_runs_uses_the_observation_the_run_was_trained_on(tmp_path):
    """A run trained with observation fields changed (the advice columns, a smaller patch) is evaluated with them,
    on the evaluation scenario: without that, its observation would not fit the policy."""
    run = _train(tmp_path, "sac", 120, 0, "--set", "env_kwargs.obs_advice=true", "--set", "env_kwargs.obs_patch_cells=5")
    scen = tmp_path / "tiny.yml"
    scen.write_text("width_km: 20.0\nheight_km: 10.0\ndatum_km: [10.0, 5.0]\nred_start_km: [5.0, 5.0]\n"
                    "t_max_min: 5.0\n")
    out = tmp_path / "eval"
    rc = evaluate_main(["--baselines", "", "--runs", str(run), "--scenario", str(scen), "--episodes", "2",
                        "--out", str(out), "--no-progress"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [(r["algorithm"], r["episodes"]) for r in rows] == [("sac", "2")]


def test_train_madsac_with_a_critic_on_state(tmp_path):
    run = _train(tmp_path, "madsac", 240, 0, "--set", "critic_observes=state")
    from uavsearch.algos import MADSAC

    model = MADSAC.load(run / "model.zip")
    assert model.policy.critic.observe == "state" and model.policy.critic.state_dim > 0
    assert yaml.safe_load(open(run / "config.yml"))["hparams"]["critic_observes"] == "state"
    rc = train_main(["--algo", "madsac", "--timesteps", "10", "--log-dir", str(tmp_path / "bad"), "--no-progress",
                     "--set", "critic_observes=global"])
    assert rc == 2


def test_eval_freq_writes_sb3_evaluations_per_team_episode(tmp_path):
    """SB3's EvalCallback on a separate copy: one success per team episode, one return per agent, best_model.zip,
    and the evaluation leaves training's own episodes alone (same monitor log as without it)."""
    run = _train(tmp_path / "a", "madsac", 360, 0, "--eval-freq", "120", "--eval-episodes", "3")
    data = np.load(run / "evaluations.npz")
    assert list(data["timesteps"]) == [120, 240, 360]
    assert data["successes"].shape == (3, 3) and data["results"].shape == (3, 9)  # 3 team episodes x 3 agents
    assert (run / "best_model.zip").exists()
    plain = _train(tmp_path / "b", "madsac", 360, 0)
    rows = lambda r: [row[:2] + row[3:] for row in csv.reader(open(r / "monitor.csv"))][2:]  # without the clock
    assert rows(run) == rows(plain)


def test_a_run_on_a_users_scenario_is_evaluated_on_it_by_default(tmp_path, monkeypatch):
    """A 6-line scenario file with `base: surveillance` trains; evaluate.py without --scenario plays the run, and the
    baselines, on the game it trained on; asked for another game whose observation does not fit, it fails before
    any episode is played."""
    scen = tmp_path / "harbour.yml"
    scen.write_text("base: surveillance\nwidth_km: 20.0\nheight_km: 10.0\ndatum_km: [10.0, 5.0]\n"
                    "red_start_km: [5.0, 5.0]\nn_uavs: 3\n")
    rc = train_main(["--algo", "sac", "--scenario", str(scen), "--timesteps", "120", "--seed", "0", "--log-dir",
                     str(tmp_path / "runs"), "--set", "learning_starts=60", "--set", "batch_size=16", "--set",
                     "policy.net_arch=[16,16]", "--n-envs", "2", "--no-progress"])
    assert rc == 0
    run = next((tmp_path / "runs").rglob("model.zip")).parent
    out = tmp_path / "eval"
    assert evaluate_main(["--baselines", "greedy", "--runs", str(run), "--episodes", "2", "--out", str(out),
                          "--no-progress"]) == 0
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [(r["algorithm"], r["scenario"]) for r in rows] == [("greedy", "harbour"), ("sac", "harbour")]
    played = []
    monkeypatch.setattr("uavsearch.evaluation.evaluate", lambda *a, **k: played.append(a) or [])
    rc = exit_status(evaluate_main, ["--baselines", "greedy", "--runs", str(run), "--scenario", "surveillance",
                                     "--episodes", "2", "--out", str(tmp_path / "bad"), "--no-progress"])
    assert rc == 2 and not played and not (tmp_path / "bad").exists()
