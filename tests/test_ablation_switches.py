"""The scenario and hparams switches behind the ablations of ``uavsearch.reproduce``: a uniform prior, no Bayes
update, one critic instead of the twin."""

from __future__ import annotations

import numpy as np
import pytest

import uavsearch
from uavsearch.algos import MADSAC
from uavsearch.config import ConfigError
from uavsearch.training.experiment import TrainArgs, train
from uavsearch.training.hparams import load_hparams
from conftest import TINY_LEARNING


def _beliefs(seed: int, action_seed: int, **overrides) -> list[np.ndarray]:
    """The belief after every step of one episode, under random actions drawn with ``action_seed``."""
    env = uavsearch.parallel_env("surveillance", action_mode="continuous", **TINY_LEARNING, **overrides)
    env.reset(seed=seed)
    for k, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(action_seed + k)
    out = []
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
        out.append(env.game.belief(env.model).copy())
    return out


def test_no_bayes_update_leaves_the_predicted_prior():
    """With belief_update false the belief does not depend on where the units looked; with it, it does."""
    off = [_beliefs(3, s, belief_update=False) for s in (0, 100)]
    on = [_beliefs(3, s) for s in (0, 100)]
    for a, b in zip(*off):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-9)
    assert max(np.abs(a - b).max() for a, b in zip(*on)) > 1e-4
    np.testing.assert_allclose(off[0][-1].sum(), 1.0, rtol=1e-4)


def test_uniform_prior_is_flat():
    env = uavsearch.parallel_env("surveillance", **TINY_LEARNING, prior_uniform_weight=1.0)
    env.reset(seed=0)
    b = env.game.belief(env.model)
    np.testing.assert_allclose(b, np.full_like(b, 1.0 / b.size), rtol=1e-5)
    with pytest.raises(ConfigError, match="prior_uniform_weight"):
        uavsearch.parallel_env("surveillance", prior_uniform_weight=1.5)


@pytest.mark.usefixtures("one_torch_thread")
def test_one_critic_and_its_evaluation(tmp_path, monkeypatch):
    cfg = load_hparams("madsac", "surveillance", overrides={"n_critics": 1})
    assert cfg.sb3_kwargs()["policy_kwargs"]["n_critics"] == 1
    with pytest.raises(ConfigError, match="n_critics"):
        load_hparams("madsac", "surveillance", overrides={"n_critics": 0})
    env_sets = [f"env_kwargs.{k}={v}" for k, v in TINY_LEARNING.items()]
    run = train(TrainArgs(algo="madsac", timesteps=300, run_dir=str(tmp_path / "run"), progress=False,
                          set=("n_critics=1", "learning_starts=60", "batch_size=16", "buffer_size=1000",
                               "policy.net_arch=[32,32]", *env_sets)))
    model = MADSAC.load(run / "model.zip")
    assert len(model.critic.q_networks) == 1 and len(model.critic_target.q_networks) == 1
    assert model._n_updates > 0
    _evaluates_on_its_own_scenario(run, tmp_path, monkeypatch)


def _evaluates_on_its_own_scenario(run, tmp_path, monkeypatch):
    """evaluate.py --on-trained-scenario plays the run's own game (here its 20 x 10 km sea), not --scenario's."""
    from uavsearch import evaluation
    from uavsearch.cli import evaluate_main

    seen, original = [], evaluation.evaluate

    def spy(make_env, make_policy, episodes, seed, progress=None):
        env = make_env()
        seen.append(env.scenario.width_km)
        env.close()
        return original(make_env, make_policy, episodes, seed, progress)

    monkeypatch.setattr(evaluation, "evaluate", spy)
    common = ["--baselines", "", "--runs", str(run), "--episodes", "1", "--no-progress"]
    assert evaluate_main([*common, "--scenario", "surveillance", "--out", str(tmp_path / "a")]) == 0
    assert evaluate_main([*common, "--out", str(tmp_path / "d")]) == 0  # by default: the game it trained on
    assert evaluate_main([*common, "--scenario", "surveillance", "--out", str(tmp_path / "b"),
                          "--on-trained-scenario"]) == 0
    assert evaluate_main([*common, "--out", str(tmp_path / "c"), "--on-trained-scenario", "--level", "2"]) == 2
    assert seen == [100.0, 20.0, 20.0]
