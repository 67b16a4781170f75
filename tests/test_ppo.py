"""IPPO / MAPPO: the per-type action mask, the value on the state, the state rows, and train.py end to end."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

import uavsearch
from uavsearch.algos.ppo import MAPPOPolicy, MaskedActorCriticPolicy
from uavsearch.training.experiment import type_action_masks
from uavsearch.envs.vec import StateObservation, make_vec_env
from conftest import TINY_LEARNING

pytestmark = pytest.mark.usefixtures("one_torch_thread")
SMALL = dict(n_steps=16, batch_size=48, n_epochs=1, policy_kwargs=dict(net_arch=[32, 32]))


def masks(env):
    return type_action_masks(env.action_space.shape[0])


def test_type_action_masks():
    # shared spaces: (a0, a1, a2, a3); a UAV uses the heading's two and its MAD switch, the helicopter all four
    assert type_action_masks(4) == [[1, 1, 1, 0], [1, 1, 1, 1]]
    # discrete: (heading, switch, switch); a UAV uses its heading and MAD, the helicopter all three
    assert type_action_masks(3, "discrete") == [[1, 1, 0], [1, 1, 1]]


def test_discrete_uav_log_prob_and_entropy_ignore_its_last_switch():
    env = make_vec_env(n_envs=1, seed=0, action_mode="discrete", **TINY_LEARNING)
    assert env.action_space.nvec.tolist() == [8, 2, 2]
    model = PPO(MaskedActorCriticPolicy, env, seed=0, **{**SMALL, "policy_kwargs": {
        **SMALL["policy_kwargs"], "action_masks": type_action_masks(3, "discrete")}})
    obs = th.as_tensor(env.reset())
    actions = th.tensor([[3, 1, 0]] * 3)
    changed = actions.clone()
    changed[:, 2] = 1
    _, lp, ent = model.policy.evaluate_actions(obs, actions)
    _, lp2, ent2 = model.policy.evaluate_actions(obs, changed)
    assert th.allclose(lp[:2], lp2[:2]) and not th.isclose(lp[2], lp2[2])  # the helicopter's buoy switch counts
    cats = model.policy.get_distribution(obs).distribution
    assert th.allclose(ent[:2], cats[0].entropy()[:2] + cats[1].entropy()[:2])
    assert th.allclose(ent[2], sum(c.entropy()[2] for c in cats)) and th.allclose(ent, ent2)
    expect = cats[0].log_prob(actions[:, 0]) + cats[1].log_prob(actions[:, 1])
    assert th.allclose(lp[:2], expect[:2])


@pytest.fixture(scope="module")
def ippo():
    env = make_vec_env(n_envs=1, seed=0, **TINY_LEARNING)
    return PPO(MaskedActorCriticPolicy, env, seed=0, **{**SMALL, "policy_kwargs": {
        **SMALL["policy_kwargs"], "action_masks": masks(env)}})


def test_uav_log_prob_and_entropy_ignore_its_a3(ippo):
    obs = th.as_tensor(ippo.env.reset())  # rows: uav_0, uav_1, helicopter_0
    actions = th.zeros(3, 4)
    changed = actions.clone()
    changed[:, 3] = 0.9
    _, lp, ent = ippo.policy.evaluate_actions(obs, actions)
    _, lp2, ent2 = ippo.policy.evaluate_actions(obs, changed)
    assert th.allclose(lp[:2], lp2[:2]) and th.allclose(ent, ent2)  # the UAVs' rows do not move with a3
    assert not th.isclose(lp[2], lp2[2])  # the helicopter's does: a3 is its buoy switch
    # entropy over the used dimensions: 3 for a UAV, 4 for the helicopter (one Gaussian dimension each)
    per_dim = ippo.policy.get_distribution(obs).distribution.entropy()
    assert th.allclose(ent[:2], per_dim[:2, :3].sum(1)) and th.allclose(ent[2], per_dim[2].sum())


def test_unmasked_policy_counts_every_dimension():
    env = make_vec_env(n_envs=1, seed=0, **TINY_LEARNING)
    model = PPO(MaskedActorCriticPolicy, env, seed=0, **SMALL)
    obs = th.as_tensor(env.reset())
    a, b = th.zeros(3, 4), th.zeros(3, 4)
    b[:, 3] = 0.9
    assert not th.isclose(model.policy.evaluate_actions(obs, a)[1][0], model.policy.evaluate_actions(obs, b)[1][0])


def test_forward_log_prob_matches_evaluate_actions(ippo):
    obs = th.as_tensor(ippo.env.reset())
    actions, _, log_prob = ippo.policy(obs)
    assert th.allclose(log_prob, ippo.policy.evaluate_actions(obs, actions)[1], atol=1e-5)


@pytest.mark.parametrize("kind", ["state", "privileged"])
def test_state_observation_rows(kind):
    base = make_vec_env(n_envs=2, seed=0, with_state=kind, **TINY_LEARNING)
    env = StateObservation(base)
    copies = base.venv.copy_envs
    fn = (lambda e: e.privileged_state()) if kind == "privileged" else (lambda e: e.state())
    obs = env.reset()
    own = base.observation_space.shape[0]
    assert obs.shape == (6, own + len(fn(copies[0])))
    rng, finished = np.random.default_rng(0), 0
    for _ in range(25):  # past the 20-step episode end: the auto-reset's first state, and the terminal rows
        obs, _, dones, infos = env.step(rng.uniform(-1, 1, size=(6, 4)).astype(np.float32))
        for row in range(6):
            np.testing.assert_array_equal(obs[row, own:], fn(copies[row // 3]))
            if dones[row]:
                finished += 1
                term = infos[row]["terminal_observation"]
                assert term.shape == obs[row].shape
                np.testing.assert_array_equal(term[own:], infos[row - row % 3]["final_info"]["state"])
    assert finished == 6  # both copies' 3 rows ended their 20-step episode once


def test_state_observation_needs_states():
    with pytest.raises(ValueError, match="with_state"):
        StateObservation(make_vec_env(n_envs=1, seed=0, **TINY_LEARNING))


def test_privileged_state_holds_the_truth():
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **TINY_LEARNING)
    env.reset(seed=3)
    s, p = env.state(), env.privileged_state()
    assert env.privileged_state_space.shape == p.shape
    np.testing.assert_array_equal(p[: len(s)], s)  # state() first, then the truth
    u, sc = env.game.uuv, env.scenario
    np.testing.assert_allclose(p[len(s): len(s) + 2], [u.x / sc.width_km, u.y / sc.height_km], rtol=1e-6)
    offsets = p[-2 * len(env.possible_agents):].reshape(-1, 2)
    np.testing.assert_allclose(offsets, ((u.x, u.y) - env.game.red_pos) / (sc.width_km, sc.height_km), rtol=1e-5)


@pytest.fixture(scope="module")
def mappo():
    base = make_vec_env(n_envs=1, seed=0, with_state="privileged", **TINY_LEARNING)
    env = StateObservation(base)
    model = PPO(MAPPOPolicy, env, seed=0, **{**SMALL, "policy_kwargs": {
        **SMALL["policy_kwargs"], "action_masks": masks(base), "actor_obs_dim": base.observation_space.shape[0]}})
    model.learn(96)
    return model, base.observation_space.shape[0]


def test_mappo_actor_ignores_the_state_value_reads_it(mappo):
    model, own = mappo
    obs = model.env.reset()
    changed = obs.copy()
    changed[:, own:] = np.random.default_rng(1).uniform(-1, 1, size=changed[:, own:].shape)
    t, t2 = th.as_tensor(obs), th.as_tensor(changed)
    d1, d2 = model.policy.get_distribution(t).distribution, model.policy.get_distribution(t2).distribution
    assert th.equal(d1.mean, d2.mean) and th.equal(d1.stddev, d2.stddev)
    assert not th.allclose(model.policy.predict_values(t), model.policy.predict_values(t2))
    # the team acts from its own observations alone: the padded rows give the same actions
    a_full, _ = model.predict(obs, deterministic=True)
    a_own, _ = model.predict(model.policy.pad(obs[:, :own]), deterministic=True)
    np.testing.assert_array_equal(a_full, a_own)


def test_mappo_save_load_keeps_the_split(mappo, tmp_path):
    model, own = mappo
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip")
    assert isinstance(loaded.policy, MAPPOPolicy) and loaded.policy.actor_obs_dim == own
    assert loaded.policy.action_masks == model.policy.action_masks
    obs = model.env.reset()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize("algo,extra", [("ippo", []), ("mappo", ["--set", "critic_observes=privileged"]),
                                        ("mappo", ["--set", "action_mode=discrete"])])
def test_train_and_evaluate_cli(tmp_path, algo, extra):
    from uavsearch.cli import evaluate_main, train_main

    tiny = tmp_path / "tiny.yml"
    import yaml

    from uavsearch.scenario import load_scenario

    sc = load_scenario("surveillance", 1, **TINY_LEARNING)
    from uavsearch.config import to_dict

    tiny.write_text(yaml.safe_dump(to_dict(sc)))
    assert train_main(["--algo", algo, "--scenario", str(tiny), "--timesteps", "200", "--log-dir", str(tmp_path / "runs"),
                       "--set", "n_steps=16", "--set", "batch_size=48", "--set", "n_envs=2", "--no-progress",
                       *extra]) == 0
    assert evaluate_main(["--baselines", "", "--runs", str(tmp_path / "runs"), "--scenario", str(tiny),
                          "--episodes", "2", "--out", str(tmp_path / "eval"), "--no-progress"]) == 0
    assert algo in (tmp_path / "eval" / "table.csv").read_text()
    from uavsearch.evaluation import action_mode_of, find_runs, load_run

    _, _, model = load_run(find_runs([tmp_path / "runs"])[0])
    assert action_mode_of(model) == ("discrete" if "action_mode=discrete" in extra else "continuous")
