"""The PettingZoo ParallelEnv: a thin shell over ``uavsearch.game``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from uavsearch.game import actions as act
from uavsearch.game import world
from uavsearch.scenario import Scenario, load_scenario


@dataclass(slots=True)  # not frozen: a frozen dataclass's __init__ costs 5x more, and every picture is a new copy
class TeamPicture:
    """What the Red team knows at a step (its common operational picture): no ground truth. Every field is a new
    object: a team may keep or change its picture without touching the game.

    :param belief: (nx, ny) the shared belief map, a copy
    :param red_pos: (n, 2) km; ``red_heading`` (n,) heading index; ``energy`` (n,) fraction of a tank
    :param buoys: (k, 2) km, deployed sonar buoys; ``reports``: this step's reports (kind, unit, x km, y km)
    """

    t_min: float
    belief: np.ndarray
    red_pos: np.ndarray
    red_heading: np.ndarray
    energy: np.ndarray
    buoys: np.ndarray
    buoys_left: np.ndarray
    torpedoes_left: np.ndarray
    reports: tuple


def team_picture(m: world.Model, g: world.Game) -> TeamPicture:
    """The Red team's common picture of game ``g`` (the env's, or a planner's simulated copy of it)."""
    # positional, in the fields' order (t_min, belief, red_pos, red_heading, energy, buoys, buoys_left,
    # torpedoes_left, reports): every array a new one
    return TeamPicture(g.t * m.sc.step_min, g.belief(m), g.units[:, :2].copy(), g.headings.copy(), g.units[:, 2].copy(),
                       np.array([(b.x, b.y) for b in g.buoys]) if g.buoys else np.zeros((0, 2)),
                       np.array(g.buoys_count, dtype=np.int64), np.array(g.torpedoes_count, dtype=np.int64),
                       tuple(g.reports))


def encode_advice(orders: list, n_headings: int) -> list:
    """A team's orders ``[(heading, switches), ...]`` as the observation's advice: per unit a continuous action of
    ``world.ADVICE_DIM`` floats (whatever the env's action mode: it is an observation)."""
    return [act.encode(h, sw, "continuous", n_headings, world.ADVICE_DIM).tolist() for h, sw in orders]


class SearchParallelEnv(ParallelEnv):
    """Red team (UAVs and helicopters) searching a grid sea area for a Blue UUV.

    ## Agents
    ``uav_0 .. uav_{n-1}`` then ``helicopter_0 ..`` (counts from the scenario; the paper's force is 2 UAVs, 1
    helicopter). All agents stay in play until the episode ends; a unit out of fuel stops and senses nothing.

    ## Observation (Table 3), float32 Box in [-1, 1]
    | part | size | meaning |
    |---|---|---|
    | [is_uav, is_helicopter] | 2 | only with ``shared_spaces=True`` |
    | position | 2 | x / W, y / H (W x H km sea area) |
    | energy | 1 | fuel left, fraction of a full tank |
    | belief patch | m x m | belief in the m x m cells around the unit / map maximum (row-major, x outer; 0 off the map) |
    | knowledge context | m_c^2 + 4 | ``obs_context_cells`` > 0: see ``uavsearch.game.world.observe`` |
    | advice | 4 | ``obs_advice``: the greedy team's order for the unit, as a continuous action |
    | reports | 4 | ``obs_reports``: a UAV has reported, time since its first report; the same for a buoy's latest |
    | neighbours | 3 (n - 1) | per other unit: (dx, dy) / d_comm and 1 if within d_comm, else zeros |
    | helicopter: UAV positions | 2 n_uavs | every UAV's x / W, y / H (zeros in UAV rows when shared) |
    | helicopter: B, T | 2 | sonar buoys and torpedoes left, over their starting counts |

    ## Action (Tables 4 and 5): see ``uavsearch.game.actions``.

    ## Reward: see ``uavsearch.game.reward`` (R = l1 R_target + l2 R_explore - l3 C_exec - l4 C_collision).

    ## Infos (the same team facts for every agent, plus its own ``collisions``)
    detected, localized, neutralized, success, failed (bools); completion_min and first_detection_min (minutes, None
    until the event); elapsed_min; avoidance_overrides (Algorithm 2 maneuvers this step); collisions.

    ## Episode end
    Terminated on success (localized for surveillance and interception, neutralized for countermeasures), on failure
    (interception: the UUV reaches the protected point first) or when the team can no longer act (no fuel left;
    countermeasures: no weapon left). Truncated at T_max.

    :param scenario: a shipped scenario name, a YAML path or a :class:`Scenario`
    :param level: difficulty level of the scenario
    :param action_mode: ``"continuous"`` (Box, for SAC-type learners) or ``"discrete"`` (MultiDiscrete)
    :param render_mode: None, ``"rgb_array"`` or ``"human"``
    :param shared_spaces: give every agent the same spaces (observation padded, agent-type indicator prepended, the
        helicopter's action space), for parameter sharing without SuperSuit's padding wrappers
    :param advisor: with the scenario's ``obs_advice``, the team whose orders fill the advice columns: a factory
        ``advisor(env)`` of an object with ``reset()`` and ``plan(picture) -> orders`` (a team class).
        :func:`uavsearch.parallel_env` passes the greedy team; the env itself knows no team (teams import it)
    :param overrides: Scenario fields, validated like the YAML
    """

    metadata = {"name": "uavsearch_v0", "render_modes": ["human", "rgb_array"], "render_fps": 4,
                "is_parallelizable": True}

    def __init__(self, scenario: str | Scenario = "surveillance", level: int = 1, action_mode: str = "continuous",
                 render_mode: str | None = None, shared_spaces: bool = False, advisor=None, **overrides):
        if action_mode not in act.ACTION_MODES:
            raise ValueError(f"action_mode {action_mode!r} is not allowed; allowed: {', '.join(act.ACTION_MODES)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not allowed; allowed: None, "
                             f"{', '.join(self.metadata['render_modes'])}")
        self.scenario = load_scenario(scenario, level, **overrides)
        if self.scenario.obs_advice and advisor is None:
            raise ValueError("obs_advice: true needs an advisor, the team whose orders fill the advice columns; build "
                             "the env with uavsearch.parallel_env(...) (the greedy team) or pass advisor=<team class>")
        self._make_advisor = advisor if self.scenario.obs_advice else None
        self.model = world.build_model(self.scenario)
        self.action_mode = action_mode
        self.render_mode = render_mode
        self.shared_spaces = shared_spaces
        self.possible_agents = self.scenario.agents
        self.agents = []
        sc, m = self.scenario, self.model
        nu = sc.n_uavs
        full = (m.obs_dim_heli if sc.n_helicopters else m.obs_dim_uav) + (2 if shared_spaces else 0)
        self._obs_len = {a: (full if shared_spaces or i >= nu else m.obs_dim_uav)
                         for i, a in enumerate(self.possible_agents)}
        max_sw = 2 if sc.n_helicopters else 1
        self._act_sw = {a: (max_sw if shared_spaces else act.n_switches(i < nu)) for i, a in enumerate(self.possible_agents)}
        self._obs_spaces = {a: spaces.Box(-1.0, 1.0, shape=(self._obs_len[a],), dtype=np.float32)
                            for a in self.possible_agents}
        self._act_spaces = {a: act.make_action_space(action_mode, sc.n_headings, self._act_sw[a])
                            for a in self.possible_agents}
        self._act_size = {a: (1 if action_mode == "discrete" else 2) + self._act_sw[a] for a in self.possible_agents}
        # per-step lookups, precomputed: the agents as a set (while an episode runs every agent is live), and per
        # agent (name, action length, is a UAV) for decoding
        self._agent_set = frozenset(self.possible_agents)
        self._decode_plan = [(a, self._act_size[a], i < nu) for i, a in enumerate(self.possible_agents)]
        self._orders = np.zeros((m.n_units, 3), dtype=np.int64)  # world.advance's orders, filled by step()
        # per agent (name, index of its observation in observe()'s rows): a UAV's row cut to its length
        self._obs_index = [(a, (i, slice(0, self._obs_len[a])) if i < nu else i)
                           for i, a in enumerate(self.possible_agents)]
        n_state = len(world.global_state(m, world.new_game(m, np.random.default_rng(0))))
        self.state_space = spaces.Box(-1.0, 1.0, shape=(n_state,), dtype=np.float32)
        n_priv = len(world.privileged_state(m, world.new_game(m, np.random.default_rng(0))))
        self.privileged_state_space = spaces.Box(-1.0, 1.0, shape=(n_priv,), dtype=np.float32)
        self.np_random, self.np_random_seed = seeding.np_random(None)
        self.game: world.Game | None = None
        self._advisor = None  # the greedy team whose orders are the observation's advice (obs_advice)
        # the last observation's advice (obs_advice; else None): a simulation of a student starts from it
        self.advice: list | None = None
        self._encoded: dict = {}  # (agent, heading, switches) -> encode_action's array
        self.trails: list = []
        self._renderer = None

    # -- PettingZoo API -------------------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self.game is None:
            self.np_random, self.np_random_seed = seeding.np_random(seed)
        self.game = world.new_game(self.model, self.np_random)
        self.agents = list(self.possible_agents)
        if self._make_advisor is not None:
            if self._advisor is None:
                self._advisor = self._make_advisor(self)
            self._advisor.reset()
        self.trails = [self._snapshot()] if self.render_mode else []
        obs = self._observations(fresh=True)
        infos = self._infos(0, 0)
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        sc, m, g = self.scenario, self.model, self.game
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict of agent name -> action for {self.agents}, got "
                             f"{type(actions).__name__}")
        if actions.keys() != self._agent_set:  # one entry per live agent (agent names are unique)
            missing = [a for a in self.agents if a not in actions]
            extra = [a for a in actions if a not in self._act_size]
            raise ValueError(f"actions must hold one entry per live agent {self.agents}; missing: {missing}, "
                             f"unknown: {extra}")
        # world.advance's orders (a view made here: a clone of the env, by pickle or deepcopy, keeps no stale one)
        self._orders.ravel()[:] = act.decode_orders(actions, self._decode_plan, self.action_mode, sc.n_headings)
        res = world.advance(m, g, self._orders, self.np_random)
        obs = self._observations()
        rewards = dict(zip(self.possible_agents, res.rewards))
        terms = dict.fromkeys(self.agents, res.terminated)
        truncs = dict.fromkeys(self.agents, res.truncated)
        infos = self._infos(res.collisions, res.avoidance_overrides)
        if self.render_mode:
            self.trails.append(self._snapshot())
        if res.terminated or res.truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        if self.game is None:
            raise RuntimeError("state() called before reset()")
        return world.global_state(self.model, self.game)

    def privileged_state(self) -> np.ndarray:
        """``state()`` plus the UUV's true state (``world.privileged_state``): for a critic in training only."""
        if self.game is None:
            raise RuntimeError("privileged_state() called before reset()")
        return world.privileged_state(self.model, self.game)

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from uavsearch.envs import render

        if self._renderer is None:
            self._renderer = render.Renderer(self)
        return self._renderer.draw(self.render_mode)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- helpers --------------------------------------------------------------------------------------------------
    def _observations(self, fresh: bool = False) -> dict:
        """Every agent's observation, views into one array; ``fresh``: the game has just been created."""
        if self._advisor is not None:  # the advice depends on the step: no cached first observation
            rows = world.observe(self.model, self.game, self.shared_spaces, self._advice())
        else:
            rows = (world.observe_new if fresh else world.observe)(self.model, self.game, self.shared_spaces)
        if rows.shape[1] == self._obs_len[self.possible_agents[0]]:  # every row whole (shared spaces, or no helicopter)
            return dict(zip(self.possible_agents, rows))
        # UAV rows cut to their length (one index per row: cheaper than slicing the block, then iterating it)
        return {a: rows[i] for a, i in self._obs_index}

    def _advice(self) -> list:
        """Per unit, the advisor's order for this step as a continuous action of ``world.ADVICE_DIM`` floats
        (whatever the env's action mode: it is an observation)."""
        self.advice = encode_advice(self._advisor.plan(self.picture()), self.scenario.n_headings)
        return self.advice

    @property
    def advisor(self):
        """The team whose orders fill the advice columns (``obs_advice``; None without, or before the first reset),
        its memory as of the last observation."""
        return self._advisor

    def _infos(self, collisions, overrides: int) -> dict:
        g = self.game
        coll = collisions if isinstance(collisions, list) else [collisions] * self.model.n_units
        # Event times are NaN until the event, None in infos: NaN would break equality checks on infos (PettingZoo's
        # seed test, Gymnasium's check_env), since NaN != NaN
        done, first = g.completion_min, g.first_detection_min
        base = {"detected": g.detected, "localized": g.localized, "neutralized": g.neutralized,
                "success": (g.neutralized if self.scenario.mode == "countermeasures" else g.localized),
                "failed": g.failed, "completion_min": None if done != done else done,
                "first_detection_min": None if first != first else first,
                "elapsed_min": g.t * self.scenario.step_min, "avoidance_overrides": overrides}
        return {a: dict(base, collisions=c) for a, c in zip(self.possible_agents, coll)}

    def _snapshot(self):
        g = self.game
        return g.red_pos.copy(), (g.uuv.x, g.uuv.y)

    def picture(self) -> TeamPicture:
        """The Red team's common picture, for the non-learned teams (no ground truth in it)."""
        return team_picture(self.model, self.game)

    def encode_action(self, agent: str, heading: int, switches) -> np.ndarray:
        """An action of this env's mode for ``agent`` that decodes to (heading, switches) (a new array)."""
        key = (agent, heading, tuple(switches))
        action = self._encoded.get(key)
        if action is None:  # a team gives the same few orders over and over: each is built once
            action = self._encoded[key] = act.encode(heading, list(switches), self.action_mode,
                                                     self.scenario.n_headings, self._act_size[agent])
        return action.copy()

    def encode_orders(self, orders: list) -> dict:
        """Every agent's :meth:`encode_action` of a team's plan, ``[(heading, switches), ...]`` in agent order."""
        encoded, out = self._encoded, {}
        for agent, (heading, switches) in zip(self.possible_agents, orders):
            action = encoded.get((agent, heading, tuple(switches)))
            out[agent] = self.encode_action(agent, heading, switches) if action is None else action.copy()
        return out

    def __repr__(self) -> str:
        sc = self.scenario
        return f"SearchParallelEnv({sc.name!r}, level={sc.level}, mode={sc.mode!r}, action_mode={self.action_mode!r})"
