"""The three learners on a heterogeneous PettingZoo env of the test's own, padded with SuperSuit's wrappers.

A "scout" agent with a 2-dim observation and a Box(1) action and a "carrier" with a 4-dim observation and a Box(3)
action: SuperSuit's ``pad_observations_v0`` and ``pad_action_space_v0`` give them one space, ``agent_indicator_v0``
tells them apart, and ``uavsearch.envs.vec.vectorize`` makes the VecEnv of rows.
"""

from __future__ import annotations

import numpy as np
import pytest
import supersuit as ss
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from stable_baselines3.common.noise import NormalActionNoise

from uavsearch.algos import ALGOS
from uavsearch.envs.vec import vectorize

pytestmark = pytest.mark.usefixtures("one_torch_thread")


class ScoutCarrier(ParallelEnv):
    """Both agents are paid -|x_scout - x_carrier|; each moves by 0.3 times its first action component."""

    metadata = {"name": "scout_carrier_v0", "render_modes": []}
    render_mode = None

    def __init__(self, horizon: int = 6):
        self.possible_agents = ["scout", "carrier"]
        self.agents = []
        self.horizon = horizon
        self.np_random, _ = seeding.np_random(None)
        self._obs = {"scout": spaces.Box(-1, 1, (2,), np.float32), "carrier": spaces.Box(-1, 1, (4,), np.float32)}
        self._act = {"scout": spaces.Box(-1, 1, (1,), np.float32), "carrier": spaces.Box(-1, 1, (3,), np.float32)}

    def observation_space(self, agent):
        return self._obs[agent]

    def action_space(self, agent):
        return self._act[agent]

    def _observe(self):
        s, c = self.x
        return {"scout": np.array([s, c], np.float32),
                "carrier": np.array([c, s, self.t / self.horizon, 0.5], np.float32)}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        self.agents = list(self.possible_agents)
        self.x = self.np_random.uniform(-1, 1, 2)
        self.t = 0
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions):
        assert actions["scout"].shape == (1,) and actions["carrier"].shape == (3,)  # padding is undone
        self.x = np.clip(self.x + 0.3 * np.array([actions["scout"][0], actions["carrier"][0]]), -1, 1)
        self.t += 1
        r = float(-abs(self.x[0] - self.x[1]))
        done = self.t >= self.horizon
        if done:
            self.agents = []
        return (self._observe(), {a: r for a in self.possible_agents}, {a: False for a in self.possible_agents},
                {a: done for a in self.possible_agents}, {a: {} for a in self.possible_agents})


def padded(env: ParallelEnv) -> ParallelEnv:
    return ss.agent_indicator_v0(ss.pad_action_space_v0(ss.pad_observations_v0(env)))


@pytest.mark.parametrize("algo", ["madsac", "maddpg", "sac"])
def test_learners_run_on_a_padded_heterogeneous_env(algo):
    venv = vectorize(padded(ScoutCarrier()), n_envs=2, seed=0)
    assert venv.observation_space.shape == (4 + 2,) and venv.action_space.shape == (3,)
    extra = {"action_noise": NormalActionNoise(np.zeros(3), 0.1 * np.ones(3))} if algo == "maddpg" else {}
    model = ALGOS[algo]("MlpPolicy", venv, seed=0, learning_starts=40, batch_size=16, buffer_size=1000,
                        policy_kwargs={"net_arch": [16, 16]}, **extra)
    model.learn(240)
    assert model.num_timesteps >= 240
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (4, 3) and np.all(np.abs(actions) <= 1.0)
