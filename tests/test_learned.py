"""A trained actor as the rollout's base policy (teams/learned.py): it plays what the trained team plays, the
rollout on it improves on it in its own simulation, and bad bases are errors that name the field."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import with_truth_moved

import uavsearch
from uavsearch import evaluation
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
    with pytest.raises(ValueError, match="reads observations of length 167, this scenario gives"):
        RolloutTeam(env, base=str(discrete))
