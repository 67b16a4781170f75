"""The SB3 training path (uavsearch.envs.vec): the SuperSuit traps it closes, row layout, team-episode statistics."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from stable_baselines3 import SAC

import uavsearch
from uavsearch.game import world
from uavsearch.envs.vec import TeamMonitor, TeamVecEnv, make_vec_env, vectorize
from conftest import TINY_LEARNING

TINY = TINY_LEARNING  # 20 x 10 km, T_max = 10 min = 20 steps
N_AGENTS = 3  # 2 UAVs + 1 helicopter
N_STEPS = 20
SMALL_SAC = dict(learning_starts=30, batch_size=32, buffer_size=2000, policy_kwargs=dict(net_arch=[16, 16]))

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def random_actions(venv, rng):
    return rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)


def uuv_starts(venv) -> list[tuple[float, float]]:
    return [(env.unwrapped.game.uuv.x, env.unwrapped.game.uuv.y) for env in venv.copy_envs]


def play(venv, steps: int, seed: int = 0):
    """Step ``venv`` with random actions; returns (observations (steps+1, rows, dim), every episode's UUV starts,
    the (dones, infos) of each step)."""
    rng = np.random.default_rng(seed)
    obs = [venv.reset()]
    starts = uuv_starts(venv)
    record = []
    for _ in range(steps):
        o, _, dones, infos = venv.step(random_actions(venv, rng))
        obs.append(o)
        record.append((dones, infos))
        now = uuv_starts(venv)
        starts += [now[c] for c in range(venv.n_copies) if dones[c * N_AGENTS]]
    return np.stack(obs), starts, record


def test_layout_and_attributes():
    venv = make_vec_env(n_envs=2, seed=0, **TINY)
    assert isinstance(venv, TeamMonitor) and isinstance(venv.venv, TeamVecEnv)
    assert venv.num_envs == 2 * N_AGENTS and venv.n_agents == N_AGENTS and venv.n_copies == 2
    assert venv.action_space.shape == (4,)
    assert venv.get_attr("render_mode") == [None] * venv.num_envs
    venv.reset()
    assert venv.venv.copy_states().shape == (2, *venv.venv.copy_envs[0].state_space.shape)


def test_dones_are_bool():
    venv = make_vec_env(n_envs=2, seed=0, **TINY)
    venv.reset()
    _, _, dones, _ = venv.step(random_actions(venv, np.random.default_rng(0)))
    assert dones.dtype == bool and not dones.any()


def test_trap1_sac_seed_works():
    """SAC(seed=...) calls env.seed(); SuperSuit's ConcatVecEnv has none (AttributeError without TeamVecEnv)."""
    venv = make_vec_env(n_envs=2, seed=0, **TINY)
    assert venv.seed(7) == [7, 7, 7, 8, 8, 8]  # per row: copy c gets seed + c
    SAC("MlpPolicy", venv, seed=0, **SMALL_SAC)


def test_trap2_copies_differ_and_run_is_reproducible():
    steps = 2 * N_STEPS + 5  # through two auto-resets
    obs_a, starts_a, _ = play(make_vec_env(n_envs=3, seed=5, **TINY), steps)
    obs_b, starts_b, _ = play(make_vec_env(n_envs=3, seed=5, **TINY), steps)
    assert len(starts_a) >= 3 * 3  # every copy played at least three episodes
    assert len(set(starts_a)) == len(starts_a)  # copies differ, and so do a copy's successive episodes
    assert starts_a == starts_b and np.array_equal(obs_a, obs_b)  # reproducible from the seed
    _, starts_c, _ = play(make_vec_env(n_envs=3, seed=6, **TINY), steps)
    assert starts_c[:3] != starts_a[:3]


def test_trap2_clones_of_a_reset_env_are_reseeded():
    """Clones of an env that was already reset share its generator: unseeded, all copies play the same game."""
    par_env = uavsearch.parallel_env("surveillance", action_mode="continuous", shared_spaces=True, **TINY)
    par_env.reset(seed=1)
    _, starts, _ = play(vectorize(par_env, n_envs=3, seed=0), N_STEPS + 1)
    assert len(set(starts)) == len(starts) == 6


def test_trap2_algorithm_seed_reproduces_the_run():
    def buffer(seed):
        model = SAC("MlpPolicy", make_vec_env(n_envs=2, seed=123, **TINY), seed=seed, **SMALL_SAC)
        model.learn(N_STEPS * 2 * N_AGENTS * 2)
        rb = model.replay_buffer
        return rb.observations[:rb.pos], rb.actions[:rb.pos], rb.rewards[:rb.pos]

    a, b = buffer(0), buffer(0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], buffer(1)[0])


def check_done_rows(record, t_max):
    truncations = terminations = 0
    for dones, infos in record:
        for row in np.flatnonzero(dones):
            info = infos[row]
            final = info["final_info"]
            terminated = final["success"] or final["failed"] or final["elapsed_min"] < t_max
            assert info["TimeLimit.truncated"] == (not terminated)
            assert "terminal_observation" in info
            truncations += info["TimeLimit.truncated"]
            terminations += not info["TimeLimit.truncated"]
        for row in np.flatnonzero(~dones):
            assert not infos[row].get("TimeLimit.truncated", False)
    return truncations, terminations


def test_trap3_truncation_reaches_the_infos():
    """SuperSuit folds truncation into dones; TimeLimit.truncated must say which dones were T_max."""
    _, _, record = play(make_vec_env(n_envs=3, seed=0, **TINY), 2 * N_STEPS)
    truncations, _ = check_done_rows(record, TINY["t_max_min"])
    assert truncations > 0
    # A team out of fuel terminates before T_max: not truncated
    no_fuel = dict(TINY, uav={"endurance_min": 1.0}, helicopter={"endurance_min": 1.0})
    _, _, record = play(make_vec_env(n_envs=2, seed=0, **no_fuel), N_STEPS)
    truncations, terminations = check_done_rows(record, TINY["t_max_min"])
    assert terminations > 0 and truncations == 0


def test_trap3_sac_buffer_records_timeouts():
    model = SAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, **TINY), seed=0, **SMALL_SAC)
    model.learn(N_STEPS * 2 * N_AGENTS * 2)
    rb = model.replay_buffer
    assert rb.timeouts.sum() > 0
    assert np.all(rb.dones[rb.timeouts > 0] == 1)  # a truncation is a done that the target bootstraps through


def test_final_info_survives_the_auto_reset():
    """SuperSuit merges the next episode's reset infos over the last step's: final_info keeps the last step's."""
    _, _, record = play(make_vec_env(n_envs=2, seed=0, **TINY), N_STEPS)
    done_infos = [infos[row] for dones, infos in record for row in np.flatnonzero(dones)]
    assert done_infos
    for info in done_infos:
        assert info["elapsed_min"] == 0.0  # the reset info of the next episode
        assert info["final_info"]["elapsed_min"] > 0.0


def test_rows_of_a_copy_are_contiguous():
    """Copy c's agents are rows c*n .. c*n + n - 1, in possible_agents order (MADSAC's buffer relies on it)."""
    venv = make_vec_env(n_envs=3, seed=0, **TINY)
    rng = np.random.default_rng(0)
    obs = venv.reset()
    for step in range(N_STEPS + 3):
        for c, env in enumerate(venv.copy_envs):
            env = env.unwrapped
            assert env.possible_agents == ["uav_0", "uav_1", "helicopter_0"]
            expected = world.observe(env.model, env.game, True)
            np.testing.assert_array_equal(obs[c * N_AGENTS:(c + 1) * N_AGENTS], expected)
        obs, *_ = venv.step(random_actions(venv, rng))
    # after a few steps the copies are in different places (the check above is not vacuous)
    assert not np.array_equal(obs[0:N_AGENTS], obs[N_AGENTS:2 * N_AGENTS])


def test_team_episodes_are_counted_once(tmp_path):
    n_envs = 2
    venv = make_vec_env(n_envs=n_envs, seed=0, monitor_file=str(tmp_path / "run"), **TINY)
    rng = np.random.default_rng(0)
    venv.reset()
    returns, lengths = np.zeros(n_envs), np.zeros(n_envs, dtype=int)
    episodes = []
    for _ in range(3 * N_STEPS):
        _, rewards, dones, infos = venv.step(random_actions(venv, rng))
        returns += rewards.reshape(n_envs, N_AGENTS).sum(axis=1)
        lengths += 1
        for row, info in enumerate(infos):
            c, k = divmod(row, N_AGENTS)
            assert ("episode" in info) == (k == 0 and bool(dones[row]))
            if "episode" in info:
                ep = info["episode"]
                assert ep["l"] == lengths[c] and ep["r"] == pytest.approx(returns[c], rel=1e-5)
                assert ep["localized"] == info["final_info"]["localized"]
                assert info["is_success"] == info["final_info"]["success"]
                episodes.append(ep)
                returns[c], lengths[c] = 0.0, 0
    assert len(episodes) >= 2 * n_envs and venv.episode_count == len(episodes)
    venv.close()
    with open(tmp_path / "run.monitor.csv") as fh:
        fh.readline()  # SB3's JSON header
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(episodes)
    assert set(rows[0]) >= {"r", "l", "t", "detected", "localized", "neutralized", "success", "completion_min"}


def test_sac_logs_team_episodes():
    model = SAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, **TINY), seed=0, **SMALL_SAC)
    model.learn(N_STEPS * 2 * N_AGENTS * 2)  # two episodes per copy, or more when one succeeds early
    episodes = model.env.episode_count
    assert episodes >= 4 and len(model.ep_info_buffer) == episodes  # team episodes, not n_agents times as many
    assert model._episode_num == N_AGENTS * episodes  # SB3's own counter (time/episodes) counts rows


def test_with_state_puts_each_steps_states_in_the_first_rows_info():
    """prev_state is the state the step started from (the reset's or the last step's), state the one it reached;
    on an episode's last step final_info keeps them through SuperSuit's auto-reset."""
    venv = make_vec_env(n_envs=2, seed=0, with_state=True, **TINY)
    venv.reset()
    before = venv.venv.copy_states()  # TeamMonitor -> TeamVecEnv
    ends = 0
    for _ in range(N_STEPS + 5):
        obs, _, dones, infos = venv.step(np.zeros((venv.num_envs, 4), np.float32))
        after = venv.venv.copy_states()
        for c in range(2):
            info = infos[c * N_AGENTS]
            own = info.get("final_info", info) if dones[c * N_AGENTS] else info
            np.testing.assert_array_equal(own["prev_state"], before[c])
            if dones[c * N_AGENTS]:
                ends += 1
                assert not np.array_equal(own["state"], after[c])  # after[c] is the next episode's first state
            else:
                np.testing.assert_array_equal(own["state"], after[c])
            assert "state" not in infos[c * N_AGENTS + 1]  # the first row only
        before = after
    assert ends > 0
    plain = make_vec_env(n_envs=1, seed=0, **TINY)
    plain.reset()
    assert "state" not in plain.step(np.zeros((3, 4), np.float32))[3][0]  # off by default


def test_training_episodes_are_disjoint_from_evaluation_and_tuning(monkeypatch, tmp_path):
    """train() seeds copy c of run seed s with TRAIN_SEED_BASE + s * TRAIN_SEED_STRIDE + c: never an evaluation
    episode (0..), a tuning one (10,000..), or another run's."""
    import uavsearch.envs.vec as vec
    from uavsearch.training.experiment import TrainArgs, train

    seen = []

    class Spy(vec.TeamVecEnv):
        def reset(self):
            seen.append([self._next_seed + c for c in range(self.n_copies)])
            return super().reset()

    monkeypatch.setattr(vec, "TeamVecEnv", Spy)
    for seed in (0, 1):
        train(TrainArgs(algo="ippo", seed=seed, timesteps=48, log_dir=str(tmp_path), progress=False,
                        set=("n_steps=8", "batch_size=24", "n_envs=2", "env_kwargs.t_max_min=2")))
    first = [s for run in seen for s in run]
    assert first == [vec.TRAIN_SEED_BASE + c for c in (0, 1)] + [vec.TRAIN_SEED_BASE + vec.TRAIN_SEED_STRIDE + c
                                                                   for c in (0, 1)]
    assert min(first) > 10_000 + 1_000_000
