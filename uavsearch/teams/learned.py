"""A trained shared actor as a base policy for the rollout team's simulations (expert iteration, not in the paper).

The rollout team improves on the policy its simulations play after the first step. With greedy as that base it
plays 78.0% on surveillance level 1; a student distilled from it plays almost as well (77.5%), so a rollout on the
student is one more step of policy improvement (Anthony et al. 2017, *Thinking Fast and Slow*: a search on a
learned policy as the next teacher). :class:`PolicyBase` plays a trained IPPO / MAPPO actor (deterministic: each
agent's most likely action, as ``evaluate.py`` plays it) on a simulated game, from the rows ``world.observe``
gives the agents, with the actor's weights copied to numpy once: a simulated step costs the observation and three
small matrix products, not SB3's ``predict`` (about 1 ms a call, 30 times the game's step).

Only the observation is read, as in play: the agents' own rows, never the game's hidden UUV.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavsearch.game import world

_ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}


class PolicyBase:
    """The deterministic orders of a trained IPPO / MAPPO actor (``train.py --algo ippo|mappo``) on any game of the
    env's model.

    :param run_dir: a run folder of ``train.py`` or a shipped ``models/<name>`` folder (config.yml + model.zip),
        trained on this scenario (same observation length) with shared spaces
    :param env: the team's env (its model and scenario)

    Raises ValueError naming the folder and what is wrong (no such folder, not an on-policy actor, another
    observation length).
    """

    def __init__(self, run_dir: str | Path, env):
        from uavsearch.evaluation import load_run  # the learners load lazily: the teams need no SB3 otherwise

        run_dir = Path(run_dir)
        if not (run_dir / "model.zip").is_file():
            raise ValueError(f"rollout base {str(run_dir)!r}: no model.zip there; allowed: greedy, or a run folder "
                             f"of train.py --algo ippo|mappo (or a models/<name> folder)")
        algo, _, model = load_run(run_dir)
        pol = model.policy
        if algo not in ("ippo", "mappo") or not hasattr(pol, "mlp_extractor"):
            raise ValueError(f"rollout base {str(run_dir)!r} is a {algo} model; allowed: ippo, mappo (a PPO actor)")
        self.m = env.model
        self.actor_dim = int(getattr(pol, "actor_obs_dim", model.observation_space.shape[0]))
        got = world.observe(self.m, world.new_game(self.m, np.random.default_rng(0)), True).shape[1]
        if got != self.actor_dim:
            raise ValueError(f"rollout base {str(run_dir)!r} reads observations of length {self.actor_dim}, this "
                             f"scenario gives {got}: use a model trained on this scenario")
        layers = [mod for mod in pol.mlp_extractor.policy_net]
        self.layers = []
        for k in range(0, len(layers), 2):
            lin, act = layers[k], type(layers[k + 1]).__name__
            if act not in _ACTIVATIONS:
                raise ValueError(f"rollout base {str(run_dir)!r}: activation {act}; allowed: {', '.join(_ACTIVATIONS)}")
            self.layers.append((lin.weight.detach().numpy().T.copy(), lin.bias.detach().numpy().copy(),
                                _ACTIVATIONS[act]))
        self.out_w = pol.action_net.weight.detach().numpy().T.copy()
        self.out_b = pol.action_net.bias.detach().numpy().copy()
        space = model.action_space
        self.nvec = [int(n) for n in space.nvec] if hasattr(space, "nvec") else None  # None: continuous
        self.n_headings = self.m.sc.n_headings
        self.sector = 2.0 * np.pi / self.n_headings

    def actions(self, rows: np.ndarray) -> np.ndarray:
        """Deterministic actions (one row per agent) for observation ``rows`` (n, obs length)."""
        h = rows[:, : self.actor_dim]
        for w, b, f in self.layers:
            h = f(h @ w + b)
        out = h @ self.out_w + self.out_b
        if self.nvec is None:
            return np.clip(out, -1.0, 1.0)
        splits = np.cumsum(self.nvec)[:-1]
        return np.stack([part.argmax(axis=1) for part in np.split(out, splits, axis=1)], axis=1)

    def orders(self, g: world.Game) -> list:
        """Every unit's order ``(heading, switches)`` on game ``g``, as a team's :meth:`plan` gives them."""
        a = self.actions(world.observe(self.m, g, True))
        nu = self.m.n_uavs
        if self.nvec is None:
            heads = np.round(np.arctan2(a[:, 1], a[:, 0]) / self.sector).astype(int) % self.n_headings
            heads[(a[:, 0] == 0.0) & (a[:, 1] == 0.0)] = 0
            sw = a[:, 2:] > 0.0
        else:
            heads, sw = a[:, 0], a[:, 1:] == 1
        return [(int(heads[k]), [bool(sw[k, 0])] if k < nu else [bool(sw[k, 0]), bool(sw[k, 1])])
                for k in range(len(a))]
