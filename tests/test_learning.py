"""Learning happens: on a tiny sea, a small MADSAC budget beats the random team by a clear margin (seeded)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import uavsearch
from uavsearch import evaluation
from uavsearch.algos import MADSAC
from uavsearch.teams import make_team
from uavsearch.envs.vec import make_vec_env

# 20 x 10 km, the datum 5 km east of the team, a tight prior and a 5-minute mission (10 steps).
TINY = dict(width_km=20.0, height_km=10.0, datum_km=[10.0, 5.0], red_start_km=[5.0, 5.0], prior_sigma_km=1.5,
            intel_error_km=1.5, t_max_min=5.0)


def _rate(policy_factory, episodes=60):
    eps = evaluation.evaluate(lambda: uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **TINY),
                              policy_factory, episodes, seed=1000)
    return float(np.mean([e.success for e in eps]))


@pytest.mark.slow
def test_madsac_beats_random_on_a_tiny_sea():
    torch.set_num_threads(1)
    env = make_vec_env("surveillance", 1, n_envs=4, seed=0, **TINY)
    model = MADSAC("MlpPolicy", env, seed=0, learning_rate=1e-3, batch_size=64, buffer_size=20_000, gamma=0.95,
                   tau=0.01, learning_starts=300, policy_delay=2, ent_coef="auto_0.02",
                   policy_kwargs={"net_arch": [64, 64]})
    model.learn(12_000)
    env.close()
    learned = _rate(lambda e, s: evaluation.TrainedTeam(model, e))
    random = _rate(lambda e, s: make_team("random", e, s))
    assert learned >= random + 0.25, (learned, random)
