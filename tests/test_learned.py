"""A trained actor as the rollout's base policy (teams/learned.py): it plays what the trained team plays, the
rollout on it improves on it in its own simulation, and bad bases are errors that name the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import with_truth_moved

import uavsearch
from uavsearch import evaluation
from uavsearch.config import ConfigError
from uavsearch.game import actions as act
from uavsearch.game import world
from uavsearch.teams import make_team
from uavsearch.teams.learned import PolicyBase
from uavsearch.teams.rollout import RolloutTeam

@pytest.fixture(scope="module")
def actors(tmp_path_factory) -> dict[str, Path]:
    """Two small MAPPO actors trained on surveillance level 1, one per action mode (a few seconds each): what a base
    plays is checked against the SB3 model itself, so they need not play well."""
    from uavsearch.cli import train_main

    out = {}
    for mode in ("discrete", "continuous"):
        logs = tmp_path_factory.mktemp(mode)
        assert train_main(["--algo", "mappo", "--timesteps", "768", "--seed", "0", "--log-dir", str(logs), "--set",
                           f"action_mode={mode}", "--set", "n_steps=32", "--set", "n_envs=2", "--set",
                           "batch_size=64", "--set", "policy.net_arch=[32,32]", "--no-progress"]) == 0
        out[mode] = logs / "mappo" / "surveillance-1_s0"
    return out


@pytest.fixture
def discrete(actors) -> Path:
    return actors["discrete"]


@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_policy_base_gives_the_trained_teams_orders(actors, mode):
    run = actors[mode]
    """On every step of two episodes the numpy copy of the actor orders what the SB3 model, played as evaluate.py
    plays it, orders (the same decoded heading and switches for every unit)."""
    _, _, model = evaluation.load_run(run)
    env = evaluation.model_env(model, "surveillance", 1)
    team, base = evaluation.TrainedTeam(model, env), PolicyBase(run, env)
    steps = 0
    for seed in (10000, 10001, 10002):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            actions, _ = team.predict(obs)
            played = act.decode_orders(actions, env._decode_plan, env.action_mode, env.scenario.n_headings)
            assert world.order_array(base.orders(env.game)).ravel().tolist() == played
            obs, *_ = env.step(actions)
            steps += 1
    assert steps > 25


def test_rollout_on_a_trained_base_improves_on_it_in_its_simulation(discrete):
    """With the trained actor as its base, each order the rollout plays scores at least the actor's own in the
    rollout's simulation (the improvement step), and over an episode it plays some heading the actor would not."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=8, base=str(discrete))
    env.reset(seed=7)
    team.reset()
    differ = 0
    for _ in range(25):
        own = team.policy.orders(env.game)
        orders = team.plan(env.picture())
        differ += sum(o[0] != p[0] for o, p in zip(orders[:2], own[:2]))
        assert team._score(orders, []) >= team._score(own, []) - 1e-9
        assert orders[2] == own[2]  # the helicopter is not planned: the actor's own order
        env.step({a: env.encode_action(a, h, sw) for a, (h, sw) in zip(env.possible_agents, orders)})
        if not env.agents:
            break
    assert differ > 0


def test_rollout_on_a_trained_base_does_not_read_the_truth(discrete):
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=6, base=str(discrete))
    env.reset(seed=1)
    for _ in range(8):
        env.step(env.encode_orders(team.plan(env.picture())))
    assert env.agents
    moved = with_truth_moved(env)
    other = RolloutTeam(moved, horizon=6, base=str(discrete))
    assert team.plan(env.picture()) == other.plan(moved.picture())


@pytest.mark.parametrize("kw, match", [({"base": "no/such/folder"}, "rollout base 'no/such/folder': no model.zip"),
                                       ({"base": ""}, "rollout base must be 'greedy'"),
                                       ({"base": "DISCRETE", "plan_helicopter": True}, "needs base greedy")])
def test_bad_bases_name_the_field(kw, match, discrete):
    kw = {k: str(discrete) if v == "DISCRETE" else v for k, v in kw.items()}
    env = uavsearch.parallel_env("surveillance", 1)
    with pytest.raises(ValueError, match=match):
        make_team("rollout", env, **kw)


def test_a_base_trained_on_another_observation_is_refused(discrete):
    env = uavsearch.parallel_env("surveillance", 1, obs_patch_cells=5)
    with pytest.raises(ValueError, match="rollout.base .*: trained with obs_patch_cells = 11, this scenario has 5"):
        RolloutTeam(env, base=str(discrete))


def test_a_base_trained_on_another_observation_field_of_the_same_length_is_refused(discrete):
    """The same row length is not the same columns: a field that shapes the row, other than in training, is named."""
    env = uavsearch.parallel_env("surveillance", 1, peak_radius_km=3.0)
    with pytest.raises(ConfigError, match="trained with peak_radius_km = 2.0, this scenario has 3.0"):
        RolloutTeam(env, base=str(discrete))


def test_an_advised_base_plays_the_students_actions_in_the_rollouts_simulation(monkeypatch):
    """models/mappo-plan4-advised reads advice and report columns. On the live game the base orders what the
    student, played as evaluate.py plays it (TrainedTeam), orders; in the rollout's own simulation (``_simulate`` on
    the team's known copy, every look a miss) it orders, step by step, what the student orders on an env copied onto
    that same copy (its advisor copied with it). Before the advice was given the base's rows lacked it, and its
    headings differed from the student's on most decisions."""
    from uavsearch.analysis.operator_probe import known_start
    from uavsearch.teams import rollout as rollout_module

    run, steps = Path("models/mappo-plan4-advised"), 5
    _, _, model = evaluation.load_run(run)
    env = evaluation.model_env(model, evaluation.scenario_for_run(run, "surveillance", 1), 1)
    student = evaluation.TrainedTeam(model, env)
    team = RolloutTeam(env, horizon=steps, base=str(run))

    def played(actions):
        return act.decode_orders(actions, env._decode_plan, env.action_mode, env.scenario.n_headings)

    obs, _ = env.reset(seed=10000)
    team.reset()
    for _ in range(4):  # a few steps on, so that the advisor's memory and the belief are not the first step's
        actions, _ = student.predict(obs)
        assert world.order_array(team.policy.orders(env.game, env.advice)).ravel().tolist() == played(actions)
        obs, *_ = env.step(actions)
    # the student on an env copy of the team's known game, from the same first orders
    first = team.policy.orders(env.game, env.advice)
    sim, sim_student = known_start(env, student)
    want, acts = [], env.encode_orders(first)
    for _ in range(steps):
        want.append(played(acts))
        sim_obs, *_ = sim.step(acts)
        acts, _ = sim_student.predict(sim_obs)
    # the rollout's simulation of the same first orders: what it plays at each step
    got, advance = [], world.advance

    def spy(m, g, orders, rng):
        got.append(np.asarray(orders).ravel().tolist())
        return advance(m, g, orders, rng)

    monkeypatch.setattr(rollout_module.world, "advance", spy)
    team._simulate(rollout_module.known_copy(env.model, env.game), list(first), rollout_module._NO_REPORTS)
    assert len(got) == steps and got == want
