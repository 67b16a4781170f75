"""The rollout team: one step of policy improvement on the greedy team (not in the paper).

The rollout algorithm (Bertsekas, *Rollout, Policy Iteration, and Distributed Reinforcement Learning*, 2020) plays,
at each step, the action whose simulated outcome is best when a base policy plays every later step; with faithful
simulations it never does worse than its base. With several agents it improves one agent at a time (multiagent
rollout, Bhattacharya et al. 2020): agent 1 tries each of its actions with the others on the base policy, keeps the
best, then agent 2 tries its actions with agent 1's choice fixed, and so on, so the cost grows with the sum of the
agents' action counts, not their product.

Here the base policy is :class:`~uavsearch.teams.greedy.GreedyTeam` (the same parameters), the candidates are each
UAV's headings (its MAD switch as greedy sets it this step), and the simulation is the game itself (``world.advance``)
on a copy that holds only what the team knows. Two ways to score a candidate over ``horizon`` steps:

- ``samples=0`` (the default): the *expected* outcome under the team's own model, with no sampling. On the copy no
  sensor ever reports (every look is a miss), so the copy follows the path on which nothing is found, and its belief
  is the team's posterior along it. Each step's sum of P_i (the reward's compensator: the chance that some sensor
  detects the UUV this step given none did before, under the belief) then gives P(detected within the horizon) =
  1 - prod_t (1 - P_t) exactly under the filter's model. The copy's UUV is a placeholder that no look can see: the
  truth is never read.
- ``samples=N``: the game's own outcome, averaged over N determinizations (``game.determinize``: the UUV's cell drawn
  from the belief, its route from the scenario's, its evasion state from the team's own track), the same N for every
  candidate, each with the same sensor draws (common random numbers). The score is the fraction of simulations with a
  true detection (a UAV's or a buoy's) within the horizon. This keeps what the filter's model leaves out (evasion), at
  the cost of sampling noise.

Either way the simulations condition only on the team's common picture. The helicopter plays greedy's rules; with
``plan_helicopter`` its next search buoy's cell is planned the same way, before the UAVs plan: greedy's own cell (or
the one chosen at the last step) against ``buoy_candidates`` cells of most belief under a buoy per minute of flight
and as many of most belief, each simulated with greedy playing on (the buoy laid there, greedy's rule after).
``passes`` > 1 goes over the UAVs again, each now against the others' improved orders. ``base: sweep`` plays the
sweep team (``teams/sweep.py``: fixed lanes from the datum outwards, then greedy) as the base. ``base`` = the folder of a
trained IPPO / MAPPO actor replaces greedy as the base policy (``teams/learned.py``): the rollout then improves on
the trained team, from the same common picture (the actor reads the agents' observations of the simulated game, the
rows the env would give them there: a student trained with ``obs_advice`` reads the advice of a fork of the env's
advisor moved on with the copy).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from uavsearch.game import world
from uavsearch.game.determinize import HIDDEN, determinize
from uavsearch.game.evasion import UUVState
from uavsearch.envs.parallel import TeamPicture, team_picture
from uavsearch.teams.base import Team
from uavsearch.game.motion import heading_towards
from uavsearch.teams.greedy import GreedyTeam, footprint_sum
from uavsearch.teams.learned import PolicyBase
from uavsearch.teams.sweep import SweepTeam


class _NoReports:
    """A generator for ``world.advance`` on which every look misses: its uniforms are all 1.0, above every pd and
    pfa (a look reports when a uniform falls below one of them), and no weapon kills."""

    def random(self, size=None):
        return 1.0 if size is None else np.ones(size)


_NO_REPORTS = _NoReports()


def known_copy(m: world.Model, g: world.Game) -> world.Game:
    """A copy of ``g`` with everything the team knows and a placeholder UUV no sensor can see (its true state,
    route and the events that follow from them are not read: :data:`~uavsearch.game.determinize.HIDDEN`)."""
    known = {f.name: copy.deepcopy(getattr(g, f.name)) for f in dataclasses.fields(world.Game) if f.name not in HIDDEN}
    x, y = m.sc.width_km / 2.0, m.sc.height_km / 2.0
    return world.Game(**known, uuv=UUVState(x, y, 0.0, 0, -math.inf, 0.0, 0.0, 0), route=np.array([[x, y]]))


class RolloutTeam(Team):
    """Multiagent rollout on the greedy team (see the module's docstring).

    :param horizon: steps simulated per candidate (the first one the candidate's, the rest greedy's), cut at T_max
    :param samples: 0 scores by the expected detection under the belief (no sampling); N > 0 by N determinized
        simulations per candidate, shared by all candidates (common random numbers)
    :param discount: per-step weight of a detection in the score (1.0: P(detected within the horizon); below 1.0
        an earlier detection counts more, as completion time does)
    :param claim_radius_km, mad_mass, search_buoys: the base greedy team's (see :class:`GreedyTeam`); by default
        its helicopter lays 2 search buoys (measured: 78.0% against greedy's 68.5% on surveillance level 1)
    :param candidates: ``headings``: each UAV's N_h headings for one step; ``targets``: each UAV flies to one of the
        ``n_targets`` cells of highest greedy rate (spread a camera footprint apart) before greedy takes over
    :param seed: seeds the determinizations (``samples`` > 0)
    :param plan_helicopter: plan where the helicopter lays its next search buoy (see the module's docstring); needs
        ``search_buoys`` > 0
    :param buoy_candidates: cells of each kind (rate, mass) the helicopter's planning tries
    :param passes: rounds of one-agent-at-a-time improvement over the UAVs (1: Bhattacharya et al.'s one pass)
    :param base: the policy the simulations play after the first step, and whose orders the candidates start from:
        ``greedy`` (the greedy team above), ``sweep`` (:class:`~uavsearch.teams.sweep.SweepTeam` with its default
        lanes and the greedy parameters above: a parallel sweep of the datum's box, then greedy), or the folder of a trained IPPO / MAPPO model of this scenario
        (``models/<name>`` or a ``train.py`` run folder), played deterministically from the agents' own observations
        (:class:`~uavsearch.teams.learned.PolicyBase`: a rollout on a student, the next teacher of expert
        iteration). With a trained base the helicopter plays the actor's orders (``plan_helicopter`` needs greedy)
    :param helicopter_waits, buoy_drop, late_buoys: the greedy base's (where the helicopter waits for a contact:
        ``centre`` or ``uav``; where it drops a localization buoy: ``peak`` or ``cover``; the minutes at which a
        buoy kept for a contact becomes a search buoy)

    After each :meth:`plan`, ``last_scores[k]`` holds UAV ``k``'s score of each heading (an array of N_h, NaN for a
    heading not tried; None for a unit not planned: the helicopter, an empty tank), the earlier UAVs' choices fixed:
    how much the heading mattered in that state (``headings`` candidates; with ``targets``, a target's score under
    the heading it starts on).
    """

    name = "rollout"

    def __init__(self, env, seed=None, horizon: int = 40, samples: int = 0, discount: float = 1.0,
                 claim_radius_km: float | None = None, mad_mass: float = 1e-3, search_buoys: int = 2,
                 candidates: str = "headings", n_targets: int = 8, plan_helicopter: bool = False,
                 buoy_candidates: int = 4, passes: int = 1, base: str = "greedy", helicopter_waits: str = "centre",
                 buoy_drop: str = "peak", late_buoys: tuple[float, ...] = ()):
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"rollout horizon must be a whole number of steps >= 1, got {horizon!r}")
        if int(samples) != samples or samples < 0:
            raise ValueError(f"rollout samples must be a whole number >= 0 (0: expected outcome), got {samples!r}")
        if not 0.0 < discount <= 1.0:
            raise ValueError(f"rollout discount must lie in (0, 1], got {discount!r}")
        if candidates not in ("headings", "targets"):
            raise ValueError(f"rollout candidates must be one of: headings, targets; got {candidates!r}")
        if int(n_targets) != n_targets or n_targets < 1:
            raise ValueError(f"rollout n_targets must be a whole number >= 1, got {n_targets!r}")
        if int(passes) != passes or passes < 1:
            raise ValueError(f"rollout passes must be a whole number >= 1, got {passes!r}")
        if int(buoy_candidates) != buoy_candidates or buoy_candidates < 1:
            raise ValueError(f"rollout buoy_candidates must be a whole number >= 1, got {buoy_candidates!r}")
        if plan_helicopter not in (True, False):
            raise ValueError(f"rollout plan_helicopter must be true or false, got {plan_helicopter!r}")
        if plan_helicopter and not search_buoys:
            raise ValueError("rollout plan_helicopter plans the search buoys' cells: it needs search_buoys >= 1, got 0")
        if not isinstance(base, str) or not base:
            raise ValueError(f"rollout base must be 'greedy', 'sweep' or the folder of a trained ippo / mappo model, "
                             f"got {base!r}")
        if plan_helicopter and base != "greedy":
            raise ValueError(f"rollout plan_helicopter plans greedy's search buoys: it needs base greedy, got {base!r}")
        self.plan_helicopter, self.buoy_candidates, self.passes = bool(plan_helicopter), int(buoy_candidates), int(passes)
        self.horizon, self.samples, self.discount = int(horizon), int(samples), float(discount)
        self.candidates, self.n_targets = candidates, int(n_targets)
        sc = env.unwrapped.scenario if hasattr(env, "unwrapped") else env.scenario
        self._step_km = [(sc.uav.speed_kmh if k < sc.n_uavs else sc.helicopter.speed_kmh) * sc.step_min / 60.0
                         for k in range(sc.n_uavs + sc.n_helicopters)]
        greedy_kw = {"claim_radius_km": claim_radius_km, "mad_mass": mad_mass, "search_buoys": search_buoys}
        if ((helicopter_waits, buoy_drop) != ("centre", "peak") or late_buoys) and base == "sweep":
            raise ValueError(f"rollout helicopter_waits, buoy_drop and late_buoys are the greedy base's: they need "
                             f"base greedy, got {base!r}")
        self.base = SweepTeam(env, **greedy_kw) if base == "sweep" else GreedyTeam(
            env, **greedy_kw, helicopter_waits=helicopter_waits, buoy_drop=buoy_drop, late_buoys=late_buoys)
        # a trained actor plays the later steps
        self.policy = None if base in ("greedy", "sweep") else PolicyBase(base, env)
        super().__init__(env, seed)

    def reset(self) -> None:
        self.base.reset()
        self.rng = np.random.default_rng(self.seed)

    # -- scoring -------------------------------------------------------------------------------------------------
    def _simulate(self, g: world.Game, first: list, rng, commit: dict | None = None, buoys: dict | None = None) -> float:
        """The score of playing ``first`` (per-unit orders) now and greedy after, from ``g`` (changed); units in
        ``commit`` (unit -> (x, y) km) fly to their point before greedy takes them over; ``buoys`` (helicopter ->
        (x, y, buoys left)): where its next search buoy goes."""
        m = self.env.model
        base = self.base.fork()  # its memory (contacts, the sweep's lanes) moves on with the copy, not the team's
        # a trained base's advice columns (obs_advice): the env's advisor, forked, plans on the copy as on the game
        advisor = self.policy.simulated_advisor() if self.policy is not None else None
        if buoys:
            base.next_buoy.update(buoys)
        steps = min(self.horizon, m.n_steps - g.t)
        orders, undetected, score, w = list(first), 1.0, 0.0, 1.0  # the caller's list stays as it is
        commit = dict(commit or {})
        for k in range(steps):
            if k:
                orders = (self.policy.orders(g, self.policy.advice(advisor, g)) if self.policy is not None
                          else base.plan(team_picture(m, g)))
            for u, (tx, ty) in list(commit.items()):
                x, y = g.red_xy[u]
                if math.hypot(tx - x, ty - y) <= self._step_km[u]:
                    del commit[u]  # arrived: greedy from here
                else:
                    orders[u] = (heading_towards(tx - x, ty - y, m.sc.n_headings), orders[u][1])
            res = world.advance(m, g, world.order_array(orders), rng)
            if rng is _NO_REPORTS:
                p = min(1.0, sum(g.work_cover))  # P(some look detects | none before), under the belief
                score += w * undetected * p
                undetected *= 1.0 - p
            elif g.detected:
                return w
            w *= self.discount
            if res.terminated or res.truncated:
                break
        return score

    def _score(self, orders: list, worlds: list, commit: dict | None = None, buoys: dict | None = None) -> float:
        if not worlds:
            return self._simulate(known_copy(self.env.model, self.env.game), orders, _NO_REPORTS, commit, buoys)
        return float(np.mean([self._simulate(copy.deepcopy(g), orders, np.random.default_rng(s), commit, buoys)
                              for g, s in worlds]))

    def _buoy_cells(self, pic: TeamPicture, unit: int) -> list:
        """Cells for the helicopter's next search buoy: the ``buoy_candidates`` of most belief under a buoy per
        minute of its flight (greedy's rate), then as many of most belief, each a buoy's diameter from those before."""
        sc, b = self.env.scenario, self.base
        mass = footprint_sum(np.ascontiguousarray(pic.belief, dtype=np.float64), b.buoy_mask)
        x, y = pic.red_pos[unit]
        rate = mass / (np.hypot(b.cx[:, None] - x, b.cy[None, :] - y) / (sc.helicopter.speed_kmh / 60.0) + sc.step_min)
        gap = 2.0 * sc.helicopter.buoy.radius_km
        by_rate = self._spread_cells(rate, gap, self.buoy_candidates, [])
        return self._spread_cells(mass, gap, self.buoy_candidates, by_rate)

    def _plan_buoys(self, pic: TeamPicture, orders: list, worlds: list) -> None:
        """Each helicopter still laying search buoys: the cell of its next one, kept in ``base.next_buoy`` (so the
        next step's greedy order, and every simulation, carries it on) and ``orders`` changed to fly there."""
        m, b = self.env.model, self.base
        for k in range(m.n_uavs, m.n_uavs + m.sc.n_helicopters):
            left = int(pic.buoys_left[k - m.n_uavs])
            if left <= b.search_until(pic.t_min) or self.env.game.fuel[k] <= 0.0:
                b.next_buoy.pop(k, None)
                continue
            heli = copy.copy(b.heli)  # candidates' orders leave the team's contact memory as it is
            if heli.peak(pic.belief, heli.confirm_radius_km)[2] >= heli.theta_deploy:
                continue  # the helicopter serves the belief's peak: the search buoy's cell changes nothing now
            best, best_score = None, self._score(orders, worlds)
            for tx, ty in self._buoy_cells(pic, k):
                trial = list(orders)
                trial[k] = heli.order(pic, k, (tx, ty), drop_at_loiter=True)
                s = self._score(trial, worlds, buoys={k: (tx, ty, left)})
                if s > best_score + 1e-12:  # greedy's own (or the last step's) cell wins ties
                    best, best_score = (tx, ty, left), s
                    orders[k] = trial[k]
            if best is not None:
                b.next_buoy[k] = best

    def _targets(self, pic: TeamPicture, unit: int) -> list:
        """Up to ``n_targets`` points for UAV ``unit`` to fly to: the cells of highest expected detection per minute
        of flight (greedy's rate), each at least a footprint's width from those before."""
        sc, b = self.env.scenario, self.base
        value = footprint_sum(np.ascontiguousarray(pic.belief, dtype=np.float64), b.mask) * b.pd
        x, y = pic.red_pos[unit]
        rate = value / (np.hypot(b.cx[:, None] - x, b.cy[None, :] - y) / (sc.uav.speed_kmh / 60.0) + sc.step_min)
        return self._spread_cells(rate, 2.0 * sc.uav.camera.radius_km, self.n_targets, [])

    def _spread_cells(self, value: np.ndarray, gap_km: float, n: int, out: list) -> list:
        """``out`` plus up to ``n`` cell centres (x, y) km in descending ``value``, each at least ``gap_km`` from
        every cell already in ``out``."""
        b, gap2, wanted = self.base, gap_km ** 2, len(out) + n
        for flat in np.argsort(-value, axis=None, kind="stable"):
            i, j = divmod(int(flat), value.shape[1])
            tx, ty = float(b.cx[i]), float(b.cy[j])
            if all((tx - px) ** 2 + (ty - py) ** 2 >= gap2 for px, py in out):
                out.append((tx, ty))
                if len(out) == wanted:
                    break
        return out

    # -- the team ------------------------------------------------------------------------------------------------
    def plan(self, pic: TeamPicture) -> list:
        env, m = self.env, self.env.model
        # the base's orders: the trained actor's read the agents' observations (the env's rows of the live game, its
        # advice included: no truth)
        orders = self.policy.orders(env.game, env.advice) if self.policy is not None else self.base.plan(pic)
        worlds = []
        if self.samples:
            worlds = [(determinize(m, env.game, self.rng), int(self.rng.integers(2**63))) for _ in range(self.samples)]
        if self.plan_helicopter:
            self._plan_buoys(pic, orders, worlds)
        commit: dict = {}
        self.last_scores = [None] * len(orders)
        for k in [u for _ in range(self.passes) for u in range(m.n_uavs)]:
            if env.game.fuel[k] <= 0.0:
                continue
            best, best_score, best_target = orders[k], self._score(orders, worlds, commit), None  # greedy's own
            scores = {orders[k][0]: best_score}
            if self.candidates == "headings":
                trials = [((h, orders[k][1]), None) for h in range(m.sc.n_headings) if h != orders[k][0]]
            else:
                x, y = pic.red_pos[k]
                trials = [((heading_towards(tx - x, ty - y, m.sc.n_headings), orders[k][1]), (tx, ty))
                          for tx, ty in self._targets(pic, k)]
            for order, target in trials:
                trial = list(orders)
                trial[k] = order
                s = self._score(trial, worlds, commit if target is None else {**commit, k: target})
                scores[order[0]] = max(s, scores.get(order[0], -math.inf))
                if s > best_score + 1e-12:  # greedy's own order wins ties
                    best, best_score, best_target = order, s, target
            orders[k] = best
            self.last_scores[k] = np.array([scores.get(h, np.nan) for h in range(m.sc.n_headings)])
            if best_target is not None:
                commit[k] = best_target  # the next UAV's simulations fly this one to its point
        return orders
