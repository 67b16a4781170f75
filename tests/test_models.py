"""The shipped models (``models/<name>/``) load and play the scenario they were trained on, from local observations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavsearch import evaluation

MODELS = sorted(p for p in (Path(__file__).resolve().parents[1] / "models").glob("*") if (p / "model.zip").exists())
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize("run", MODELS, ids=[p.name for p in MODELS])
def test_shipped_model_plays_its_scenario(run):
    algo, seed, model = evaluation.load_run(run)
    sc = evaluation.trained_scenario(run)
    env = evaluation.model_env(model, sc, sc.level)  # in the model's own action mode
    team = evaluation.TrainedTeam(model, env)
    eps = [evaluation.run_episode(env, team, s) for s in (0, 1)]
    assert all(e.steps > 0 for e in eps)
    # the same episode twice gives the same outcome (a deterministic team on a seeded game)
    again = evaluation.run_episode(env, team, 0)
    assert (again.success, again.steps, again.team_return) == (eps[0].success, eps[0].steps, eps[0].team_return)
    obs, _ = env.reset(seed=3)
    acts, _ = team.predict(obs)
    assert set(acts) == set(env.possible_agents)
    assert all(env.action_space(a).contains(np.asarray(v, dtype=env.action_space(a).dtype)) for a, v in acts.items())


def test_models_are_shipped():
    assert MODELS, "models/ holds no shipped model"
