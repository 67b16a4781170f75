"""benchmarks/bench_env.py: SuperSuit's floor (a zero-cost env through the learners' path) and the env's own part of
the vec step, on a few steps."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

import uavsearch

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_env.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_env", _PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_stub_env_has_the_games_agents_spaces_and_first_returns():
    bench = _bench()
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True)
    stub = bench.StubParallelEnv(env)
    obs, infos = stub.reset()
    first, first_infos = env.reset(seed=0)
    assert stub.possible_agents == env.possible_agents
    assert all(stub.observation_space(a) == env.observation_space(a) for a in env.possible_agents)
    assert all(stub.action_space(a) == env.action_space(a) for a in env.possible_agents)
    assert all(np.array_equal(obs[a], first[a]) for a in env.possible_agents) and infos == first_infos
    for _ in range(env.scenario.n_steps - 1):  # it truncates when the game would, at T_max
        *_, truncs, _ = stub.step({})
        assert not any(truncs.values()) and stub.agents
    *_, truncs, _ = stub.step({})
    assert all(truncs.values()) and not stub.agents


def test_vec_times_split_into_the_envs_step_and_supersuits_part():
    bench = _bench()
    vec, inside = bench.bench_vec("surveillance", 20, 10)
    assert 0.0 < inside < vec  # the env's own step is timed inside the vec step
    floor, stub_inside = bench.bench_vec("surveillance", 20, 10, stub=True)
    assert 0.0 < stub_inside < floor
