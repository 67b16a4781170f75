"""Learning happens: on a tiny sea, a small MADSAC budget beats the random team by a clear margin (seeded)."""

from __future__ import annotations

import pytest
import torch
from conftest import TINY_SEA, tiny_sea_success

from uavsearch import evaluation
from uavsearch.algos import MADSAC
from uavsearch.teams import make_team
from uavsearch.envs.vec import make_vec_env


@pytest.mark.slow
def test_madsac_beats_random_on_a_tiny_sea():
    torch.set_num_threads(1)
    env = make_vec_env("surveillance", 1, n_envs=4, seed=0, **TINY_SEA)
    model = MADSAC("MlpPolicy", env, seed=0, learning_rate=1e-3, batch_size=64, buffer_size=20_000, gamma=0.95,
                   tau=0.01, learning_starts=300, policy_delay=2, ent_coef="auto_0.02",
                   policy_kwargs={"net_arch": [64, 64]})
    model.learn(6_000)  # 75% against random's 15% at 6,000 (78% at 12,000): the margin asked is 25 points
    env.close()
    learned = tiny_sea_success(lambda e, s: evaluation.TrainedTeam(model, e))
    random = tiny_sea_success(lambda e, s: make_team("random", e, s))
    assert learned >= random + 0.25, (learned, random)
