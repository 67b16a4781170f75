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

from uavsearch.game import actions as act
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
        from uavsearch.algos.run_folder import load_run  # the learners load lazily: the teams need no SB3 otherwise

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
        layers = list(pol.mlp_extractor.policy_net)
        self.layers = []
        for k in range(0, len(layers), 2):
            lin, fn = layers[k], type(layers[k + 1]).__name__
            if fn not in _ACTIVATIONS:
                raise ValueError(f"rollout base {str(run_dir)!r}: activation {fn}; allowed: {', '.join(_ACTIVATIONS)}")
            self.layers.append((lin.weight.detach().numpy().T.copy(), lin.bias.detach().numpy().copy(),
                                _ACTIVATIONS[fn]))
        self.out_w = pol.action_net.weight.detach().numpy().T.copy()
        self.out_b = pol.action_net.bias.detach().numpy().copy()
        self.mode = act.mode_of(model.action_space)
        # the discrete action's sub-spaces (heading, switches) as column splits of the logits
        self._splits = np.cumsum(model.action_space.nvec)[:-1] if self.mode == "discrete" else None
        # act.decode_orders' plan: the rows' indices as agent keys, each row's length, and whether it is a UAV's
        self._plan = [(k, model.action_space.shape[0], k < self.m.n_uavs) for k in range(self.m.n_units)]

    def actions(self, rows: np.ndarray) -> np.ndarray:
        """Deterministic actions (one row per agent) for observation ``rows`` (n, obs length)."""
        h = rows[:, : self.actor_dim]
        for w, b, f in self.layers:
            h = f(h @ w + b)
        out = h @ self.out_w + self.out_b
        if self._splits is None:
            return np.clip(out, -1.0, 1.0)
        return np.stack([part.argmax(axis=1) for part in np.split(out, self._splits, axis=1)], axis=1)

    def orders(self, g: world.Game) -> list:
        """Every unit's order ``(heading, switches)`` on game ``g``, as a team's :meth:`plan` gives them (decoded as
        the env decodes an action)."""
        a = self.actions(world.observe(self.m, g, True))
        flat = act.decode_orders(dict(enumerate(a)), self._plan, self.mode, self.m.sc.n_headings)
        # three entries a unit (heading, two switches); a UAV's second switch is decode_orders' padding
        return [(flat[3 * k], [flat[3 * k + 1]] if is_uav else [flat[3 * k + 1], flat[3 * k + 2]])
                for k, (_, _, is_uav) in enumerate(self._plan)]
