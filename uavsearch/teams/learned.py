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

# hparams' policy.activation (PolicyConfig) as numpy
_ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0),
                "elu": lambda x: np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0)))}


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
        # the learners load lazily: the teams need no SB3 otherwise
        from uavsearch.algos.run_folder import read_policy_state, run_algorithm, run_config
        from uavsearch.config import ConfigError

        run_dir = Path(run_dir)
        if not (run_dir / "model.zip").is_file():
            raise ValueError(f"rollout base {str(run_dir)!r}: no model.zip there; allowed: greedy, or a run folder "
                             f"of train.py --algo ippo|mappo (or a models/<name> folder)")
        # the actor's weights as tensors alone (no pickle of the zip is run: a base from elsewhere runs no code),
        # its activation and action mode from config.yml
        try:
            algo, _ = run_algorithm(run_dir)
            state = read_policy_state(run_dir / "model.zip")
        except ConfigError as err:
            raise ValueError(f"rollout base {str(run_dir)!r}: {err}") from None
        if algo not in ("ippo", "mappo") or "action_net.weight" not in state:
            raise ValueError(f"rollout base {str(run_dir)!r} is a {algo} model; allowed: ippo, mappo (a PPO actor)")
        hparams = run_config(run_dir).get("hparams") or {}
        fn = (hparams.get("policy") or {}).get("activation", "relu")
        self.mode = hparams.get("action_mode", "continuous")
        if fn not in _ACTIVATIONS or self.mode not in ("continuous", "discrete"):
            raise ValueError(f"rollout base {str(run_dir)!r}: config.yml's policy.activation = {fn!r}, action_mode = "
                             f"{self.mode!r}; allowed: {', '.join(_ACTIVATIONS)}, and continuous or discrete")
        # SB3's policy_net: Linear, activation, Linear, ... (state dict keys policy_net.0, .2, ...)
        n_layers = sum(1 for k in state if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight"))
        weights = [(state[f"mlp_extractor.policy_net.{2 * i}.weight"], state[f"mlp_extractor.policy_net.{2 * i}.bias"])
                   for i in range(n_layers)] + [(state["action_net.weight"], state["action_net.bias"])]
        self.layers = [(w.numpy().T.copy(), b.numpy().copy(), _ACTIVATIONS[fn]) for w, b in weights[:-1]]
        self.out_w, self.out_b = weights[-1][0].numpy().T.copy(), weights[-1][1].numpy().copy()
        self.m = env.model
        self.actor_dim = int(weights[0][0].shape[1])  # MAPPO's actor reads the row's first actor_obs_dim columns
        got = world.observe(self.m, world.new_game(self.m, np.random.default_rng(0)), True).shape[1]
        if got != self.actor_dim:
            raise ValueError(f"rollout base {str(run_dir)!r} reads observations of length {self.actor_dim}, this "
                             f"scenario gives {got}: use a model trained on this scenario")
        # the shared action space (the helicopter's, the longest) the actor was trained on
        space = act.make_action_space(self.mode, self.m.sc.n_headings, act.n_switches(False))
        width = int(sum(space.nvec)) if self.mode == "discrete" else space.shape[0]
        if self.out_w.shape[1] != width:
            raise ValueError(f"rollout base {str(run_dir)!r}: an actor of {self.out_w.shape[1]} outputs, this "
                             f"scenario's {self.mode} actions need {width}: use a model trained on this scenario")
        # the discrete action's sub-spaces (heading, switches) as column splits of the logits
        self._splits = np.cumsum(space.nvec)[:-1] if self.mode == "discrete" else None
        # act.decode_orders' plan: the rows' indices as agent keys, each row's length, and whether it is a UAV's
        self._plan = [(k, space.shape[0], k < self.m.n_uavs) for k in range(self.m.n_units)]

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
