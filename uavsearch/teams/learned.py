"""A trained shared actor as a base policy for the rollout team's simulations (expert iteration, not in the paper).

The rollout team improves on the policy its simulations play after the first step. With greedy as that base it
plays 78.0% on surveillance level 1; a student distilled from it plays almost as well (77.5%), so a rollout on the
student is one more step of policy improvement (Anthony et al. 2017, *Thinking Fast and Slow*: a search on a
learned policy as the next teacher). :class:`PolicyBase` plays a trained IPPO / MAPPO actor (deterministic: each
agent's most likely action, as ``evaluate.py`` plays it) on a simulated game, from the rows ``world.observe``
gives the agents, with the actor's weights copied to numpy once: a simulated step costs the observation and three
small matrix products, not SB3's ``predict`` (about 1 ms a call, 30 times the game's step).

Only the observation is read, as in play: the agents' own rows, never the game's hidden UUV. They are the rows the
student sees in the env, advice and report columns included: a student trained with ``obs_advice`` is given, on
the live game, the env's own advice, and on a simulated copy that of a fork of the env's advisor
(:meth:`PolicyBase.simulated_advisor`) planning on the copy's picture at every step, as the env's advisor plans on
the game's (the report columns come from the copy's game, as the env computes them). A base trained on other
observation fields than the env's is refused.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np

from uavsearch.envs.parallel import encode_advice, team_picture
from uavsearch.game import actions as act
from uavsearch.game import world
from uavsearch.scenario import OBSERVATION_FIELDS

# hparams' policy.activation (PolicyConfig) as numpy
# SB3's activation_fn names (config.yml's policy.activation) -> torch's functions
_ACTIVATIONS = ("tanh", "relu", "elu")


class PolicyBase:
    """The deterministic orders of a trained IPPO / MAPPO actor (``train.py --algo ippo|mappo``) on any game of the
    env's model.

    :param run_dir: a run folder of ``train.py`` or a shipped ``models/<name>`` folder (config.yml + model.zip),
        trained on this scenario (same observation length) with shared spaces
    :param env: the team's env (its model and scenario)

    Raises ValueError naming the folder and what is wrong (no such folder, not an on-policy actor, another
    observation length, another observation field than the env's: the advice columns would not be the ones the
    actor read in training).
    """

    def __init__(self, run_dir: str | Path, env):
        # the learners load lazily: the teams need no SB3 otherwise
        from uavsearch.algos.run_folder import _run_scenario, read_policy_state, run_algorithm, run_config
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
        # torch, not numpy: numpy's BLAS threads a batch of a few hundred rows (the rollout's lockstep) across every
        # core and, on a busy machine, ran 30x slower than one thread; torch keeps the process's set_num_threads
        import torch

        self._torch, self._fn = torch, getattr(torch.nn.functional, fn)
        self.layers = [(w.T.contiguous(), b.clone()) for w, b in weights[:-1]]
        self.out_w, self.out_b = weights[-1][0].T.contiguous(), weights[-1][1].clone()
        self.env = env.unwrapped if hasattr(env, "unwrapped") else env
        self.m = self.env.model
        self.advised = bool(self.m.sc.obs_advice)
        # the same length is not the same columns (obs_advice and obs_reports both add 4): every field that shapes
        # the row must be the one the actor trained with
        trained = _run_scenario(run_dir)
        for key in OBSERVATION_FIELDS:
            if key in trained and _plain(trained[key]) != _plain(getattr(self.m.sc, key)):
                raise ConfigError(f"rollout.base {str(run_dir)!r}: trained with {key} = {trained[key]!r}, this "
                                  f"scenario has {_plain(getattr(self.m.sc, key))!r}; allowed: a base trained on "
                                  f"this scenario's observation fields (evaluation.scenario_for_run gives a run's)")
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
        torch = self._torch
        with torch.no_grad():
            h = torch.from_numpy(np.ascontiguousarray(rows[:, : self.actor_dim], dtype=np.float32))
            for w, b in self.layers:
                h = self._fn(torch.addmm(b, h, w))
            out = torch.addmm(self.out_b, h, self.out_w).numpy()
        if self._splits is None:
            return np.clip(out, -1.0, 1.0)
        return np.stack([part.argmax(axis=1) for part in np.split(out, self._splits, axis=1)], axis=1)

    def simulated_advisor(self):
        """For a simulation that starts from the env's present game: a fork of the env's advisor, its memory as of
        the env's last observation, to give :meth:`advice` on the copy at each later step (None without
        ``obs_advice``). A team with ``fork()`` (the greedy team) forks so; another is deep-copied."""
        advisor = self.env.advisor if self.advised else None
        if advisor is None:
            return None
        fork = getattr(advisor, "fork", None)
        return fork() if fork is not None else copy.deepcopy(advisor, {id(self.env): self.env, id(self.m): self.m})

    def advice(self, advisor, g: world.Game) -> list | None:
        """The advice columns of game ``g`` (a simulated copy, one step on since ``advisor`` last planned): the
        orders of ``advisor`` (:meth:`simulated_advisor`, moved on by this call, as the env's advisor moves on each
        step) on ``g``'s picture; None without ``obs_advice``."""
        if not self.advised:
            return None
        return encode_advice(advisor.plan(team_picture(self.m, g)), self.m.sc.n_headings)

    def rows(self, g: world.Game, advice: list | None = None) -> np.ndarray:
        """The agents' observation rows of game ``g`` with shared spaces, as the env builds them; ``advice``: the
        advice columns (``obs_advice``: required, the env's ``advice`` on the live game, :meth:`advice` on a copy)."""
        if self.advised and advice is None:
            raise ValueError("PolicyBase.rows: this scenario has obs_advice, so the rows need the advice columns "
                             "(env.advice on the live game, PolicyBase.advice on a simulated copy)")
        return world.observe(self.m, g, True, advice)

    def orders(self, g: world.Game, advice: list | None = None) -> list:
        """Every unit's order ``(heading, switches)`` on game ``g`` (``advice``: see :meth:`rows`), as a team's
        :meth:`plan` gives them (decoded as the env decodes an action)."""
        return self.decode(self.actions(self.rows(g, advice)))

    def decode(self, a: np.ndarray) -> list:
        """Every unit's order ``(heading, switches)`` from :meth:`actions`' rows for one game (one row a unit)."""
        flat = act.decode_orders(dict(enumerate(a)), self._plan, self.mode, self.m.sc.n_headings)
        # three entries a unit (heading, two switches); a UAV's second switch is decode_orders' padding
        return [(flat[3 * k], [flat[3 * k + 1]] if is_uav else [flat[3 * k + 1], flat[3 * k + 2]])
                for k, (_, _, is_uav) in enumerate(self._plan)]


def _plain(value):
    """A scenario field's value as config.yml holds it (dataclasses as dicts, tuples as lists): comparable."""
    if dataclasses.is_dataclass(value):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
