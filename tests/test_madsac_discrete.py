"""Discrete MADSAC and SAC (uavsearch.algos.madsac.discrete): the joint own action and its masks, each loss on a
hand-computed example, one update against the formulas, save/load, train.py's wiring, and learning (a tiny sea,
MPE2's simple_spread)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch as th
import yaml

import uavsearch
from conftest import TINY_SEA, exit_status, team_return, tiny_sea_success
from uavsearch.algos import ALGOS, DiscreteMADSAC, DiscreteSAC, MADSAC, algo_class
from uavsearch.algos.categorical import saved_action_mode, saved_class
from uavsearch.algos.madsac.discrete import actor_loss, alpha_loss, critic_loss, soft_value, td_target
from uavsearch.algos.run_folder import load_model
from uavsearch.cli import train_main
from uavsearch.envs.vec import make_vec_env, vectorize
from uavsearch.evaluation import TrainedTeam, model_env
from uavsearch.teams import make_team
from uavsearch.training.experiment import type_action_masks

MASKS = type_action_masks(3, "discrete")  # [[1, 1, 0], [1, 1, 1]]: a UAV's third dimension is dead
TINY = TINY_SEA  # 20 x 10 km, a 5-minute mission
def small() -> dict:
    """Small settings, a fresh dict each call (SB3 writes into the policy_kwargs it is given)."""
    return dict(learning_starts=100, batch_size=32, buffer_size=5000,
                policy_kwargs=dict(net_arch=[32, 32], action_masks=MASKS))

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def discrete_env(n_envs: int = 2, seed: int = 0, **extra):
    return make_vec_env(n_envs=n_envs, seed=seed, action_mode="discrete", **{**TINY, **extra})


def trained(cls, steps: int = 300):
    """``cls`` after learn(steps) on 2 copies of the tiny game (300 agent-steps: 50 env steps, 34 updates)."""
    th.set_num_threads(1)
    m = cls("MlpPolicy", discrete_env(), seed=0, **small())
    m.learn(total_timesteps=steps)
    return m


@pytest.fixture(scope="module")
def model():
    return trained(DiscreteMADSAC)


# --- the actor's masks ----------------------------------------------------------------------------------------------

def test_uav_puts_no_probability_or_entropy_on_its_dead_switch(model):
    obs = th.as_tensor(model.env.reset(), dtype=th.float32)  # rows: uav_0, uav_1, helicopter_0 of two copies
    is_uav = obs[:, 0] > 0.5
    probs, log_probs = model.actor.probs(obs)
    dead = model.actor.joint.digits[:, 2] > 0  # the 16 joint actions that drop a buoy
    assert th.all(probs[is_uav][:, dead] == 0) and th.all(log_probs[is_uav][:, dead] == 0)
    assert th.all(probs[~is_uav][:, dead] > 0)  # the helicopter's buoy is a real choice
    entropy = -(probs * log_probs).sum(-1)
    assert th.all(entropy[is_uav] <= math.log(16) + 1e-5) and th.all(entropy[~is_uav] > math.log(16))
    assert th.allclose(model._target_entropy(model.actor.joint.valid(obs)),
                       model.target_entropy_ratio * th.where(is_uav, math.log(16), math.log(32)))
    th.manual_seed(0)
    drawn = model.actor(obs.repeat(200, 1), deterministic=False)
    assert drawn[is_uav.repeat(200)][:, 2].eq(0).all() and drawn[~is_uav.repeat(200)][:, 2].eq(1).any()
    logits = model.actor.logits(obs).detach().requires_grad_(True)  # the masked -inf logits give finite gradients
    lp = th.log_softmax(logits, -1)
    (lp.exp() * lp.masked_fill(lp.exp() == 0, 0)).sum().backward()
    assert th.isfinite(logits.grad).all()


# --- each loss on a hand-computed example ------------------------------------------------------------------------

def test_soft_value_and_td_target_by_hand():
    probs = th.tensor([[0.5, 0.5, 0.0]])
    log_probs = th.tensor([[math.log(0.5), math.log(0.5), 0.0]])  # the invalid action's log-probability is 0
    q = th.tensor([[1.0, 3.0, 100.0]])
    # 0.5 (1 + 0.1 ln 2) + 0.5 (3 + 0.1 ln 2) = 2 + 0.1 ln 2; the third action's 100 has no weight
    assert soft_value(probs, log_probs, q, 0.1).item() == pytest.approx(2 + 0.1 * math.log(2))
    y = td_target(th.tensor([1.0, 1.0]), th.tensor([0.0, 1.0]), 0.9, th.tensor([2.0, 2.0]))
    assert y.tolist() == pytest.approx([1 + 0.9 * 2, 1.0])  # a terminal step does not bootstrap


def test_critic_loss_by_hand():
    q1, q2 = th.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 7.0]]), th.tensor([[0.0, 5.0, 1.0], [1.0, 1.0, 4.0]])
    taken, target = th.tensor([1, 2]), th.tensor([4.0, 5.0])
    # critic 1: (2 - 4)^2, (7 - 5)^2 -> mean 4; critic 2: (5 - 4)^2, (4 - 5)^2 -> mean 1; half their sum: 2.5
    assert critic_loss((q1, q2), taken, target).item() == pytest.approx(2.5)


def test_actor_loss_by_hand_and_its_gradient_skips_the_critic():
    logits = th.tensor([[0.0, math.log(3.0)]], requires_grad=True)  # pi = (1/4, 3/4)
    log_probs = th.log_softmax(logits, -1)
    q_min = th.tensor([[1.0, 2.0]], requires_grad=True)
    loss = actor_loss(log_probs.exp(), log_probs, q_min, 0.5)
    want = 0.25 * (0.5 * math.log(0.25) - 1) + 0.75 * (0.5 * math.log(0.75) - 2)
    assert loss.item() == pytest.approx(want)
    loss.backward()
    assert q_min.grad is None  # the critic is not moved by the actor's loss
    # d/dz_k sum_a pi_a f_a with f_a = alpha log pi_a - Q_a: pi_k (f_k + alpha - sum_a pi_a (f_a + alpha))
    p = th.tensor([0.25, 0.75])
    f = 0.5 * p.log() - th.tensor([1.0, 2.0]) + 0.5
    assert logits.grad[0].tolist() == pytest.approx((p * (f - (p * f).sum())).tolist(), abs=1e-6)


def test_alpha_loss_by_hand():
    log_alpha = th.tensor([math.log(0.2)], requires_grad=True)
    loss = alpha_loss(log_alpha, th.tensor([1.0, 2.0]), th.tensor([1.0, 1.0]))
    assert loss.item() == pytest.approx(0.5 * math.log(0.2))  # mean of log(alpha) x (0, 1)
    loss.backward()
    assert log_alpha.grad.item() == pytest.approx(0.5)  # entropy above its target: a gradient step lowers alpha


# --- the critic and one update ---------------------------------------------------------------------------------------

def test_critic_sees_the_others_actions_not_its_own_nor_the_dead_switch(model):
    np.random.seed(0)
    data = model.replay_buffer.sample(4)
    obs, actions = data.observations, data.actions.clone()
    assert model.critic.q_networks[0][-1].out_features == 32
    base = model.critic(obs, actions)[0]  # (B, n, K)
    assert base.shape == (4, 3, 32)
    changed = actions.clone()
    changed[:, 0, 2] = 1 - changed[:, 0, 2]  # uav_0's dead switch
    th.testing.assert_close(model.critic(obs, changed)[0], base)
    changed = actions.clone()
    changed[:, 0, 0] = (changed[:, 0, 0] + 3) % 8  # uav_0's heading: its own row does not read it, the others do
    got = model.critic(obs, changed)[0]
    th.testing.assert_close(got[:, 0], base[:, 0])
    assert not th.allclose(got[:, 1], base[:, 1]) and not th.allclose(got[:, 2], base[:, 2])


def test_one_update_is_discrete_sacs(model, monkeypatch):
    """One gradient step on a fixed batch: the logged critic loss and actor loss are the formulas of the module
    docstring, written out here agent by agent and action by action."""
    np.random.seed(1)
    data = model.replay_buffer.sample(8)
    monkeypatch.setattr(model.replay_buffer, "sample", lambda *args, **kwargs: data)
    model._n_updates = model.policy_delay - 1  # this step updates the actor too
    critic, critic_target, actor = (copy.deepcopy(m) for m in (model.critic, model.critic_target, model.actor))
    alpha = th.exp(model.log_ent_coef.detach()).item()
    joint = model.actor.joint
    th.manual_seed(5)
    model.train(gradient_steps=1, batch_size=8)
    logged = model.logger.name_to_value
    th.manual_seed(5)  # the same draw of the others' next actions
    with th.no_grad():
        n = data.observations.shape[1]
        probs, log_probs = (t.reshape(8, n, -1) for t in actor.probs(data.next_observations.flatten(0, 1)))
        drawn = th.multinomial(probs.flatten(0, 1), 1).reshape(8, n)
        q_next = th.minimum(*critic_target(data.next_observations, joint.to_digits(drawn)))
        y = th.zeros(8, n)
        for b in range(8):
            for i in range(n):
                v = sum(probs[b, i, a] * (q_next[b, i, a] - alpha * log_probs[b, i, a]) for a in range(32))
                y[b, i] = data.rewards[b, i] + model.gamma * (1 - data.dones[b, i]) * v
        q1, q2 = critic(data.observations, data.actions)
        taken = joint.index(joint.canonical(data.actions, data.observations))
        pick = lambda q: q.gather(-1, taken.unsqueeze(-1)).squeeze(-1)  # noqa: E731
        want_critic = 0.5 * (((pick(q1) - y) ** 2).mean() + ((pick(q2) - y) ** 2).mean())
        p, lp = (t.reshape(8, n, -1) for t in actor.probs(data.observations.flatten(0, 1)))
        q_min = th.minimum(q1, q2)
        want_actor = (p * (alpha * lp - q_min)).sum(-1).mean()
    assert logged["train/critic_loss"] == pytest.approx(want_critic.item(), rel=1e-4)
    assert logged["train/actor_loss"] == pytest.approx(want_actor.item(), rel=1e-4)
    for p_new, p_old, p_target in zip(model.critic.parameters(), critic_target.parameters(),
                                      model.critic_target.parameters()):
        th.testing.assert_close(p_target, (1 - model.tau) * p_old + model.tau * p_new)


# --- the SAC family's table, save/load, play ------------------------------------------------------------------------

def test_table_and_independent_sac():
    assert algo_class("madsac", "discrete") is DiscreteMADSAC and algo_class("sac", "discrete") is DiscreteSAC
    assert algo_class("madsac") is MADSAC is ALGOS["madsac"] and algo_class("ippo", "discrete") is ALGOS["ippo"]
    m = DiscreteSAC("MlpPolicy", discrete_env(), seed=0, **small())
    assert m.n_agents == 1 and m.policy_delay == 1 and m.replay_buffer.n_copies == m.env.num_envs
    obs_dim = m.observation_space.shape[0]
    assert m.critic.q_networks[0][0].in_features == obs_dim  # its own observation, nobody's action
    m.learn(total_timesteps=200)
    assert m._n_updates > 0
    with pytest.raises(ValueError, match="n_agents = 3; allowed: 1"):
        DiscreteSAC("MlpPolicy", discrete_env(), n_agents=3)
    with pytest.raises(ValueError, match="policy_gradient = 'joint'; allowed with discrete actions: 'own'"):
        DiscreteMADSAC("MlpPolicy", discrete_env(), policy_gradient="joint")
    with pytest.raises(ValueError, match="target_entropy = -2.0; allowed with discrete actions: 'auto'"):
        DiscreteMADSAC("MlpPolicy", discrete_env(), target_entropy=-2.0)


@pytest.mark.parametrize("cls", [DiscreteMADSAC, DiscreteSAC])
def test_save_load_round_trip_plays_the_same_ints(cls, model, tmp_path):
    m = model if cls is DiscreteMADSAC else DiscreteSAC("MlpPolicy", discrete_env(), seed=0, **small())
    path = tmp_path / "m.zip"
    m.save(path)
    obs = m.env.reset()
    want, _ = m.predict(obs, deterministic=True)
    assert want.dtype.kind == "i" and want.shape == (6, 3)
    continuous = ALGOS["madsac" if cls is DiscreteMADSAC else "sac"]
    assert saved_action_mode(path) == "discrete" and saved_class(continuous, path) is cls
    for loaded in (continuous.load(path) if cls is DiscreteMADSAC else None, load_model(continuous, path),
                   cls.load(path, env=m.env)):
        if loaded is None:
            continue
        assert type(loaded) is cls and loaded.target_entropy_ratio == m.target_entropy_ratio
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], want)
    loaded.learn(total_timesteps=60, reset_num_timesteps=False)  # and it trains on
    # a trained team plays it: the env's discrete mode, MultiDiscrete ints for every agent
    env = model_env(loaded, "surveillance", 1)
    team = TrainedTeam(loaded, uavsearch.parallel_env("surveillance", 1, "discrete", shared_spaces=True, **TINY))
    assert env.action_mode == "discrete"
    obs_dict, _ = team.env.reset(seed=0)
    actions, _ = team.predict(obs_dict)
    assert all(team.env.action_space(a).contains(actions[a]) for a in team.env.possible_agents)


def test_uniform_exploration_plays_that_fraction_at_random(model, monkeypatch):
    """With uniform_exploration = 0.3, 30% of the rows play a uniformly random joint action instead of the policy's
    (here always (0, 0, 0)): 0.3 x 31/32 of them differ from it; the buffer keeps what was played."""
    n = 20_000
    monkeypatch.setattr(model, "predict", lambda obs, deterministic=False: (np.zeros((n, 3), dtype=np.int64), None))
    monkeypatch.setattr(model, "uniform_exploration", 0.3)
    np.random.seed(0)
    action, stored = model._sample_action(learning_starts=0, n_envs=n)
    assert stored is action and (action.any(axis=1).mean() == pytest.approx(0.3 * 31 / 32, abs=0.015))
    monkeypatch.setattr(model, "uniform_exploration", 0.0)
    assert not model._sample_action(learning_starts=0, n_envs=n)[0].any()  # the policy's own draws
    with pytest.raises(ValueError, match=r"uniform_exploration = 1.5; allowed: a fraction of steps in \[0, 1\]"):
        DiscreteMADSAC("MlpPolicy", discrete_env(), uniform_exploration=1.5)


def test_averaged_actor_follows_polyak_plays_deterministically_and_round_trips(tmp_path):
    """actor_average = 0.3: after each actor update the averaged actor's weights are 0.7 x theirs + 0.3 x the
    live actor's; deterministic play is the averaged actor's argmax, collection the live actor's draws; it is saved,
    loaded by SB3 and rebuilt tensors-only from a run folder, and playing is the same after each."""
    th.set_num_threads(1)
    m = DiscreteMADSAC("MlpPolicy", discrete_env(), seed=0, actor_average=0.3, **small())
    m.learn(total_timesteps=240)
    average = m.policy.actor_average
    assert all(not p.requires_grad for p in average.parameters())
    data = m.replay_buffer.sample(8)
    m.replay_buffer.sample = lambda *args, **kwargs: data
    m._n_updates = m.policy_delay - 1  # this step updates the actor
    before = copy.deepcopy(average)
    m.train(gradient_steps=1, batch_size=8)
    for new, old, live in zip(average.parameters(), before.parameters(), m.actor.parameters()):
        th.testing.assert_close(new, 0.7 * old + 0.3 * live)
    assert any(not th.equal(a, b) for a, b in zip(average.parameters(), m.actor.parameters()))
    obs = th.as_tensor(m.env.reset(), dtype=th.float32)
    with th.no_grad():
        want = average(obs, deterministic=True)
        th.testing.assert_close(m.policy._predict(obs, deterministic=True), want)
        th.manual_seed(3)
        drawn = m.policy._predict(obs, deterministic=False)
        th.manual_seed(3)
        th.testing.assert_close(drawn, m.actor(obs, deterministic=False))
    path = tmp_path / "m.zip"
    m.save(path)
    loaded = MADSAC.load(path)
    assert type(loaded) is DiscreteMADSAC and loaded.actor_average == 0.3
    with th.no_grad():
        th.testing.assert_close(loaded.policy._predict(obs, deterministic=True), want)
    with pytest.raises(ValueError, match=r"actor_average = 1.0; allowed: a number in \[0, 1\)"):
        DiscreteMADSAC("MlpPolicy", discrete_env(), actor_average=1.0)


def test_train_py_averaged_actor_rebuilds_from_its_config(tmp_path, capsys):
    from uavsearch.algos.run_folder import load_run

    run = _train(tmp_path, "madsac", 240, "--set", "actor_average=0.05")
    assert yaml.safe_load(open(run / "config.yml"))["hparams"]["actor_average"] == 0.05
    _, _, rebuilt = load_run(run)  # tensors only, strictly: the averaged actor's weights are in the policy's
    sb3 = MADSAC.load(run / "model.zip")
    obs = np.random.default_rng(0).random((6, rebuilt.observation_space.shape[0]), dtype=np.float32)
    np.testing.assert_array_equal(rebuilt.predict(obs, deterministic=True)[0], sb3.predict(obs, deterministic=True)[0])
    th.testing.assert_close(rebuilt.policy.actor_average.logits_net.weight, sb3.policy.actor_average.logits_net.weight)
    # the live actor learns as the same seed's without the averaged one: one more module, no other change
    plain = _train(tmp_path / "plain", "madsac", 240)
    without = MADSAC.load(plain / "model.zip")
    for a, b in zip(without.actor.parameters(), sb3.actor.parameters()):
        th.testing.assert_close(a, b)
    assert exit_status(train_main, ["--algo", "madsac", "--timesteps", "10", "--log-dir", str(tmp_path / "c"),
                                    "--set", "action_mode=continuous", "--set", "actor_average=0.05"]) != 0
    assert "actor_average = 0.05 with action_mode continuous; allowed: 0" in capsys.readouterr().err


# --- train.py ------------------------------------------------------------------------------------------------------

TRAIN = ["--set", "learning_starts=60", "--set", "batch_size=16", "--set", "policy.net_arch=[16,16]",
         "--set", "env_kwargs.width_km=20.0", "--set", "env_kwargs.height_km=10.0",
         "--set", "env_kwargs.datum_km=[10.0,5.0]", "--set", "env_kwargs.red_start_km=[5.0,5.0]",
         "--set", "env_kwargs.t_max_min=5.0", "--n-envs", "2", "--no-progress"]


def _train(tmp_path, algo, steps, *extra):
    assert train_main(["--algo", algo, "--timesteps", str(steps), "--log-dir", str(tmp_path), *TRAIN, *extra]) == 0
    return tmp_path / algo / "surveillance-1_s0"


def test_train_py_madsac_is_discrete_and_resumes_in_its_own_mode(tmp_path, capsys):
    run = _train(tmp_path / "d", "madsac", 240, "--save-freq", "120")
    assert yaml.safe_load(open(run / "config.yml"))["hparams"]["action_mode"] == "discrete"
    assert type(MADSAC.load(run / "model.zip")) is DiscreteMADSAC
    assert train_main(["--timesteps", "360", "--resume", str(run), "--no-progress"]) == 0
    assert MADSAC.load(run / "model.zip").num_timesteps == 360
    # a run of the continuous relaxation saved before action_mode was an off-policy field (no such key in its
    # config.yml) resumes continuous, whatever madsac's default is now
    old = _train(tmp_path / "c", "madsac", 240, "--set", "action_mode=continuous", "--save-freq", "120")
    cfg = yaml.safe_load(open(old / "config.yml"))
    del cfg["hparams"]["action_mode"]
    (old / "config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    assert train_main(["--timesteps", "360", "--resume", str(old), "--no-progress"]) == 0
    resumed = MADSAC.load(old / "model.zip")
    assert type(resumed) is MADSAC and resumed.num_timesteps == 360


def test_train_py_sac_discrete_plays_in_evaluate(tmp_path):
    run = _train(tmp_path, "sac", 240, "--set", "action_mode=discrete")
    from uavsearch.algos.run_folder import load_run

    algo, _, loaded = load_run(run)
    assert algo == "sac" and type(loaded) is DiscreteSAC and loaded.actor.joint.action_masks == MASKS


def test_hparams_pass_each_modes_own_entropy_settings():
    from uavsearch.training.hparams import load_hparams

    discrete = load_hparams("madsac", "surveillance").sb3_kwargs()
    assert {"target_entropy_ratio", "uniform_exploration"} <= set(discrete) and "target_entropy" not in discrete
    continuous = load_hparams("madsac", "surveillance", overrides={"action_mode": "continuous"}).sb3_kwargs()
    assert continuous["target_entropy"] == -2.0 and not {"target_entropy_ratio", "uniform_exploration"} & set(continuous)
    assert load_hparams("sac", "surveillance").action_mode == "continuous"  # sac and maddpg stay continuous
    assert load_hparams("maddpg", "surveillance").action_mode == "continuous"


@pytest.mark.parametrize("sets, message", [
    (["action_mode=discrete", "policy_gradient=joint"], "policy_gradient = 'joint' with action_mode discrete; "
                                                        "allowed: 'own'"),
    (["action_mode=discrete", "policy.advice_gain=2", "env_kwargs.obs_advice=true"],
     "the advised actor is continuous; allowed with action_mode discrete: 0"),
    (["action_mode=categorical"], "action_mode"),
    (["target_entropy_ratio=1.5"], "target_entropy_ratio"),
])
def test_bad_discrete_hparams_are_one_line_errors(tmp_path, capsys, sets, message):
    argv = ["--algo", "madsac", "--timesteps", "10", "--log-dir", str(tmp_path)]
    for s in sets:
        argv += ["--set", s]
    assert exit_status(train_main, argv) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and not (tmp_path / "madsac").exists()
    if sets == ["action_mode=categorical"]:
        assert "continuous" in err[-1] and "discrete" in err[-1]  # the allowed values are named


# --- learning ------------------------------------------------------------------------------------------------------

def test_learns_on_a_tiny_sea():
    """6,000 agent-steps (~20 s): discrete MADSAC finds the UUV near the datum clearly more often than random."""
    m = DiscreteMADSAC("MlpPolicy", discrete_env(n_envs=4), seed=0, learning_rate=1e-3, batch_size=64,
                       buffer_size=20_000, gamma=0.95, tau=0.01, learning_starts=300, policy_delay=2,
                       ent_coef="auto_0.02", policy_kwargs={"net_arch": [64, 64], "action_masks": MASKS})
    m.learn(6_000)
    learned = tiny_sea_success(lambda e, s: TrainedTeam(m, e), "discrete")
    random = tiny_sea_success(lambda e, s: make_team("random", e, s), "discrete")
    assert learned >= random + 0.25, (learned, random)


def test_learns_simple_spread():
    """The generic path on another PettingZoo env with Discrete(5) actions: MPE2's simple_spread (2 agents, 2
    landmarks, 25 steps), 8,000 agent-steps (~10 s); the learned team return (about -27 on three training seeds)
    beats random's (-38) and standing still's (-36)."""
    mpe2 = pytest.importorskip("mpe2.simple_spread_v4")

    def spread():
        return mpe2.parallel_env(N=2, local_ratio=0.5, max_cycles=25, continuous_actions=False)

    m = DiscreteMADSAC("MlpPolicy", vectorize(spread(), n_envs=4, seed=0), seed=0, learning_rate=1e-3,
                       batch_size=64, buffer_size=20_000, gamma=0.95, tau=0.01, learning_starts=500,
                       ent_coef="auto_0.05", policy_kwargs={"net_arch": [64, 64]})
    assert m.n_agents == 2 and m.actor.joint.n == 5
    m.learn(8_000)
    rng = np.random.default_rng(0)
    acts = {"learned": lambda obs: m.predict(obs, deterministic=True)[0],
            "random": lambda obs: rng.integers(0, 5, len(obs)),
            "still": lambda obs: np.zeros(len(obs), dtype=np.int64)}
    got = {name: team_return(vectorize(spread(), n_envs=2, seed=1000), act, 40) for name, act in acts.items()}
    assert got["learned"] > max(got["random"], got["still"]) + 5, got
