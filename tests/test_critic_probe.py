"""The critic probe: ranks, candidate actions, the critic's values, and that probing leaves the episode alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch as th

from uavsearch import critic_probe as cp
from uavsearch.cli import train_main
from uavsearch.evaluation import TrainedTeam, load_run, run_episode, trained_scenario
from uavsearch.game.actions import decode
from uavsearch.parallel import SearchParallelEnv

TINY = ["--set", "learning_starts=60", "--set", "batch_size=16", "--set", "policy.net_arch=[16,16]",
        "--set", "env_kwargs.width_km=20.0", "--set", "env_kwargs.height_km=10.0",
        "--set", "env_kwargs.datum_km=[10.0,5.0]", "--set", "env_kwargs.red_start_km=[5.0,5.0]",
        "--set", "env_kwargs.t_max_min=5.0", "--n-envs", "2", "--no-progress"]

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module", params=["madsac", "sac", "maddpg", "madsac-state"])
def run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    algo, *state = request.param.split("-")
    extra = ["--set", "critic_observes=state"] if state else []
    assert train_main(["--algo", algo, "--timesteps", "240", "--seed", "0", "--log-dir", str(tmp), *TINY, *extra]) == 0
    return tmp / algo / "surveillance-1_s0"


def test_spearman_matches_hand_ranks():
    assert cp.spearman(np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0])) == pytest.approx(1.0)
    assert cp.spearman(np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 1.0])) == pytest.approx(-1.0)
    # ties share their mean rank: ranks (0, 1.5, 1.5) against (0, 1, 2) -> corr sqrt(3)/2
    assert cp.spearman(np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0, 2.0])) == pytest.approx(math.sqrt(3) / 2)
    assert math.isnan(cp.spearman(np.ones(3), np.arange(3.0)))


def test_candidates_decode_to_every_heading_then_the_own_action():
    own = np.array([0.1, -0.2, 0.7, -0.4], dtype=np.float32)
    cands = cp.candidate_actions(own, 8)
    assert cands.shape == (9, 4)
    assert [decode("h", c, "continuous", 8, 4)[0] for c in cands[:8]] == list(range(8))
    assert np.array_equal(cands[-1], own)
    assert np.all(cands[:, 2:] == own[2:])  # the switches stay the policy's
    assert np.all(np.abs(cands) <= 1.0)


def _env_for(run_dir):
    sc = trained_scenario(run_dir)
    assert (sc.width_km, sc.t_max_min) == (20.0, 5.0)  # the run's own --set values, not the shipped scenario's
    return SearchParallelEnv(sc, sc.level, "continuous", shared_spaces=True)


def test_critic_values_are_the_critics_min_for_that_agent(run):
    algo, _, model = load_run(run)
    env = _env_for(run)
    obs, _ = env.reset(seed=4)
    rows = np.stack([obs[a] for a in env.possible_agents])
    actions = np.stack([model.predict(rows, deterministic=True)[0]]).reshape(len(rows), -1).astype(np.float32)
    cands = cp.candidate_actions(actions[1], env.scenario.n_headings)
    q = cp.critic_values(model, rows, actions, 1, cands, env.state())
    assert q.shape == (len(cands),) and np.all(np.isfinite(q))
    with th.no_grad():
        if algo in ("madsac", "maddpg"):  # the own action as candidate: the centralized critic as it is
            states = th.as_tensor(env.state()[None]) if model.critic.observe == "state" else None
            direct = th.stack(model.critic(th.as_tensor(rows[None]), th.as_tensor(actions[None]),
                                           states=states)).min(0).values[0, 1]
        else:
            direct = th.cat(model.critic(th.as_tensor(rows[1:2]), th.as_tensor(actions[1:2])), dim=1).min()
    assert q[-1] == pytest.approx(float(direct), rel=1e-5, abs=1e-6)
    assert len(set(np.round(q, 6))) > 1  # the candidates' values differ: the critic takes the action in


def test_probing_leaves_the_episode_unchanged_and_returns_are_consistent(run):
    _, _, model = load_run(run)
    env = _env_for(run)
    plain = run_episode(env, TrainedTeam(model, env), seed=7)
    states = cp.probe_episode(env, model, seed=7, every=3, rollouts=2, gamma=0.95)
    g = env.game
    assert g.t == plain.steps and g.localized == plain.localized  # the probed episode went as the plain one
    assert [s.step for s in states] == list(range(0, plain.steps, 3))
    assert [s.agent for s in states] == [k % 3 for k in range(len(states))]
    n = env.scenario.n_headings + 1
    for s in states:
        assert s.q.shape == (n,) and s.returns.shape == (n,) and np.all(np.isfinite(s.returns))
        assert s.gain_best >= 0.0 and s.gain_best >= s.gain_critic
    summary = cp.summarize(states)
    assert summary["states"] == len(states) and 0.0 <= summary["critic_prefers_own"] <= 1.0


def test_main_writes_the_summary(run, tmp_path):
    out = tmp_path / "probe"
    assert cp.main([str(run), "--episodes", "1", "--every", "4", "--rollouts", "2", "--out", str(out),
                    "--no-progress"]) == 0
    assert (out / "summary.md").read_text().startswith("# critic probe:")
    lines = (out / "probe.csv").read_text().splitlines()
    assert lines[0].startswith("seed,step,agent,rank_corr") and len(lines) > 1


@pytest.mark.parametrize("argv, message", [
    (["/nonexistent/run"], "is not a run folder"),
    (["RUN", "--episodes", "0"], "--episodes must be at least 1"),
    (["RUN", "--rollouts", "0"], "--rollouts must be at least 1"),
    (["RUN", "--scenario", "harbour"], "unknown scenario 'harbour'"),
])
def test_bad_input_is_a_clear_error(run, capsys, argv, message):
    argv = [str(run) if v == "RUN" else v for v in argv]
    assert cp.main([*argv, "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_main_refuses_an_unknown_algorithm(run, tmp_path, capsys):
    import shutil

    import yaml

    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    cfg = yaml.safe_load((bad / "config.yml").read_text())
    (bad / "config.yml").write_text(yaml.safe_dump({**cfg, "algo": "ppo"}))
    assert cp.main([str(bad), "--episodes", "1", "--no-progress"]) == 2
    assert "unknown algorithm 'ppo'" in capsys.readouterr().err
