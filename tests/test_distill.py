"""Distilling a planner team into a PPO actor (DAgger): both action modes learn the teacher's headings, the log
is what the rounds did, and the value warm-up leaves the actor as it was."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from uavsearch.algos.distill import _heading_agreement, _play, distill, warm_value
from uavsearch.algos.ppo import MaskedActorCriticPolicy
from uavsearch.experiment import type_action_masks
from uavsearch.hparams import DistillConfig
from uavsearch.parallel import SearchParallelEnv
from uavsearch.scenario import load_scenario
from uavsearch.teams import make_team
from uavsearch.vec import make_vec_env
from conftest import TINY_LEARNING

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _model(mode: str):
    env = make_vec_env(n_envs=1, seed=0, action_mode=mode, **TINY_LEARNING)
    masks = type_action_masks(env.action_space.shape[0], mode)
    return PPO(MaskedActorCriticPolicy, env, seed=0, n_steps=16, batch_size=48, n_epochs=1,
               policy_kwargs={"net_arch": [64, 64], "action_masks": masks})


def _agreement_on_greedy_states(model, mode: str, episodes: int = 8, seed: int = 500):
    """The actor's heading agreement with greedy on held-out states greedy visits."""
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    env = SearchParallelEnv(sc, 1, mode, shared_spaces=True)
    obs, lab, _ = _play(env, make_team("greedy", env), model.policy, episodes, seed, learner_plays=False)
    with th.no_grad():
        return _heading_agreement(model.policy, th.as_tensor(obs), th.as_tensor(lab, dtype=th.float32),
                                  mode == "discrete", sc.n_headings)


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_distill_learns_the_teachers_headings(mode, tmp_path):
    model = _model(mode)
    before = _agreement_on_greedy_states(model, mode)
    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    cfg = DistillConfig(teacher="greedy", rounds=2, episodes=16, epochs=30)
    log = distill(model, sc, cfg, seed=0, log_path=tmp_path / "distill.csv")
    after = _agreement_on_greedy_states(model, mode)
    assert after > before + 0.25 and after > 0.5, (before, after)  # on episodes it did not train on
    assert [r["played_by"] for r in log] == ["greedy", "learner"] and log[1]["samples"] > log[0]["samples"]
    rows = list(csv.DictReader(open(tmp_path / "distill.csv")))
    assert len(rows) == 2 and float(rows[1]["heading_agreement"]) == pytest.approx(log[1]["heading_agreement"])


def test_value_warm_up_leaves_the_actor():
    model = _model("discrete")
    actor = {n: p.detach().clone() for n, p in model.policy.named_parameters() if "value" not in n}
    value = model.policy.value_net.weight.detach().clone()
    warm_value(model, 96)
    for n, p in model.policy.named_parameters():
        if n in actor:
            assert th.equal(p, actor[n]), n
        assert p.requires_grad  # unfrozen again for PPO
    assert not th.equal(model.policy.value_net.weight, value)
