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
  the cost of sampling noise. ``score: success`` counts instead the simulations that reach the mission's success
  within the horizon (a localization; a kill in countermeasures), played by the base through the report and the
  helicopter's buoys: on a learned base an operator scored on detection detected more and localized less than its
  base (docs/rollout.md), since the states it led to were worse ones for the base's localization.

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

Issue 34's departure rule and macro-actions (``docs/rollout.md``): on a strong base one-step headings hold no
candidate better than the base's own by more than about a point, and the tie rule departs from the base on simulated
margins of 1e-4. ``departure`` keeps the base's order unless the best candidate beats it clearly: by more than
``margin`` in the score's units (``margin``), or in a one-sided paired t-test over the ``samples`` determinized
worlds (common random numbers) at ``confidence``, Bonferroni-corrected over the candidates tried (``paired``).
``macro_steps`` H > 0 makes a ``targets`` candidate a macro-action: the UAV flies towards its target for H steps
(fewer if it arrives), in the simulations and in play, before it is decided again. ``after_report`` plays the base
alone until the team's first report (a buoy's report counts only where a buoy's true detection would not have ended
the episode, as the plan team reads it); ``until_report`` the other way round: the operator until the first report,
the base alone from then on, since a score of P(detected) is the game's aim only until something is detected (on a
learned base the operator on every step detected more and localized less: docs/rollout.md).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
from scipy import stats

from uavsearch.game import world
from uavsearch.game.determinize import HIDDEN, determinize
from uavsearch.game.evasion import UUVState
from uavsearch.envs.parallel import TeamPicture, team_picture
from uavsearch.teams.base import Team
from uavsearch.game.motion import heading_towards
from uavsearch.teams.greedy import GreedyTeam, footprint_sum
from uavsearch.teams.learned import PolicyBase
from uavsearch.teams.sweep import SweepTeam


NON_LEARNED_BASES = ("greedy", "sweep")  # rollout bases that are teams; any other base is a trained actor's folder


def plays_trained_actor(params: dict) -> bool:
    """Whether a team built with ``params`` (``--team-set``'s) plays a trained actor: a rollout on a learned base
    (torch's threads then matter)."""
    return params.get("base") not in (None, *NON_LEARNED_BASES)


class _NoReports:
    """A generator for ``world.advance`` on which every look misses: its uniforms are all 1.0, above every pd and
    pfa (a look reports when a uniform falls below one of them), and no weapon kills."""

    def random(self, size=None):
        return 1.0 if size is None else np.ones(size)


_NO_REPORTS = _NoReports()
DEPARTURES = ("always", "margin", "paired")
CANDIDATES = ("headings", "targets", "none")


def keeping_buoy(order: tuple) -> tuple:
    """A helicopter's order (heading, [release, deploy]) with its buoy deployment off."""
    heading, switches = order
    return heading, [switches[0], False, *switches[2:]]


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
        ``n_targets`` cells of highest greedy rate (spread a camera footprint apart) before greedy takes over;
        ``none``: the UAVs play the base's orders (only the helicopter's ``buoy_reserve`` is planned)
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
    :param departure: when a UAV leaves the base's order: ``always`` (the best score wins, the base's only ties
        within 1e-12: the operator as first built), ``margin`` (only if the best beats the base's score by more than
        ``margin``), ``paired`` (only if a one-sided paired t-test of the best minus the base's over the ``samples``
        worlds, >= 2, rejects a difference <= ``margin`` at ``confidence``, Bonferroni over the candidates tried)
    :param margin: the departure's threshold in the score's units (a probability of detection within the horizon,
        discounted: 0.01 is one point); 0 with ``departure: margin`` gives ``always``'s choices exactly
    :param confidence: ``paired``'s one-sided confidence, in (0, 1)
    :param macro_steps: 0: a ``targets`` candidate flies to its target until it arrives in the simulation, and the
        team decides again next step (as first built); H >= 1: it flies towards it for at most H steps, in the
        simulation and in play (the chosen UAV is held on its target for H steps, then decided again)
    :param after_report: play the base alone (no candidates) until the team's first report
    :param until_report: play the base alone from the team's first report on (a macro-action under way ends there)
    :param score: what a sampled simulation counts: ``detection`` (a true detection within the horizon) or
        ``success`` (the mission's success within it); ``success`` needs ``samples`` >= 1
    :param screen: 0: every UAV candidate is scored on all ``samples`` worlds; S in 1..samples-1: every candidate
        on the first S worlds only, then the base's order and the candidate best on those (if it beats the base's
        there) on the other ``samples`` - S too, and the pick and its departure test are made on all ``samples``
        (a screened-out candidate costs S simulations instead of ``samples``; ``last_scores`` are the S worlds')
    :param buoy_reserve: 0: the helicopter plays the base's orders (a trained base); K >= 1: where the trained base's
        helicopter deploys a buoy before the team's first UAV report with at most K left, the operator scores that
        order against keeping the buoys until the report (the reserve: in the simulation its deploy switch is held
        off while it has at most K buoys and no UAV has reported, the base's orders otherwise) on the sampled worlds,
        and keeps them where ``departure`` says the reserve is better (decided again at every such step). Planned
        before the UAVs, whose simulations then play the reserve too. Needs ``samples`` >= 1 and a trained base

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
                 buoy_drop: str = "peak", late_buoys: tuple[float, ...] = (), departure: str = "always",
                 margin: float = 0.0, confidence: float = 0.95, macro_steps: int = 0, after_report: bool = False,
                 until_report: bool = False, score: str = "detection", screen: int = 0, buoy_reserve: int = 0):
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"rollout horizon must be a whole number of steps >= 1, got {horizon!r}")
        if int(samples) != samples or samples < 0:
            raise ValueError(f"rollout samples must be a whole number >= 0 (0: expected outcome), got {samples!r}")
        if not 0.0 < discount <= 1.0:
            raise ValueError(f"rollout discount must lie in (0, 1], got {discount!r}")
        if candidates not in CANDIDATES:
            raise ValueError(f"rollout candidates must be one of: {', '.join(CANDIDATES)}; got {candidates!r}")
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
        if departure not in DEPARTURES:
            raise ValueError(f"rollout departure must be one of: {', '.join(DEPARTURES)}; got {departure!r}")
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"rollout margin must be a finite number >= 0 (score units), got {margin!r}")
        if margin and departure == "always":
            raise ValueError("rollout margin needs departure margin or paired, got departure always")
        if not 0.0 < confidence < 1.0:
            raise ValueError(f"rollout confidence must lie in (0, 1), got {confidence!r}")
        if departure == "paired" and samples < 2:
            raise ValueError(f"rollout departure paired tests over the sampled worlds: it needs samples >= 2, "
                             f"got {samples!r}")
        if int(macro_steps) != macro_steps or macro_steps < 0:
            raise ValueError(f"rollout macro_steps must be a whole number >= 0 (0: to the target), got {macro_steps!r}")
        if macro_steps and candidates != "targets":
            raise ValueError(f"rollout macro_steps holds a target: it needs candidates targets, got {candidates!r}")
        if after_report not in (True, False):
            raise ValueError(f"rollout after_report must be true or false, got {after_report!r}")
        if until_report not in (True, False):
            raise ValueError(f"rollout until_report must be true or false, got {until_report!r}")
        if score not in ("detection", "success"):
            raise ValueError(f"rollout score must be one of: detection, success; got {score!r}")
        if score == "success" and not samples:
            raise ValueError("rollout score success is counted on sampled worlds: it needs samples >= 1, got 0 (the "
                             "expected score sees no report)")
        if int(screen) != screen or not (screen == 0 or 1 <= screen < samples):
            raise ValueError(f"rollout screen must be 0 (every candidate on all samples) or a whole number in "
                             f"1..samples-1 = 1..{samples - 1}, got {screen!r}")
        if int(buoy_reserve) != buoy_reserve or buoy_reserve < 0:
            raise ValueError(f"rollout buoy_reserve must be a whole number >= 0 (0: none), got {buoy_reserve!r}")
        if buoy_reserve and (not samples or base in NON_LEARNED_BASES):
            raise ValueError(f"rollout buoy_reserve plans a trained base's helicopter on sampled worlds: it needs "
                             f"samples >= 1 and base the folder of a trained model, got samples {samples!r} and base "
                             f"{base!r} (greedy keeps buoys by search_buoys)")
        if after_report and until_report:
            raise ValueError("rollout after_report and until_report: at most one of them can be true (both: the "
                             "operator never plays)")
        self.departure, self.margin, self.confidence = departure, float(margin), float(confidence)
        self.macro_steps, self.screen, self.buoy_reserve = int(macro_steps), int(screen), int(buoy_reserve)
        self.after_report, self.until_report = bool(after_report), bool(until_report)
        self.score_success = score == "success"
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
        self.policy = None if base in NON_LEARNED_BASES else PolicyBase(base, env)
        super().__init__(env, seed)

    def reset(self) -> None:
        self.base.reset()
        self.rng = np.random.default_rng(self.seed)
        self.hold: dict = {}  # UAV -> (x, y) km, steps: a macro-action under way (macro_steps)
        self.reported = False  # the team has had its first report (after_report, until_report)

    # -- scoring -------------------------------------------------------------------------------------------------
    def _fly_commits(self, g: world.Game, orders: list, commit: dict, k: int) -> None:
        """Step ``k`` of a simulation: each unit in ``commit`` flies towards its point (``orders`` changed), or leaves
        ``commit`` once it has arrived or flown the macro-action's steps (the base's order from here); a helicopter
        whose point is None keeps its buoys while it has at most n and no UAV has reported (``buoy_reserve``)."""
        for u, (point, n) in list(commit.items()):
            if point is None:
                if g.first_uav_report_t >= 0:
                    del commit[u]
                elif g.buoys_count[u - self.env.model.n_uavs] <= n and orders[u][1][1]:
                    orders[u] = keeping_buoy(orders[u])
                continue
            tx, ty = point
            x, y = g.red_xy[u]
            if k >= n or math.hypot(tx - x, ty - y) <= self._step_km[u]:
                del commit[u]
            else:
                orders[u] = (heading_towards(tx - x, ty - y, self.env.model.sc.n_headings), orders[u][1])

    def _scores(self, g: world.Game) -> bool:
        """Whether a sampled simulation's game ``g`` has reached what the score counts (``score``)."""
        if self.score_success:
            return g.neutralized if self.env.model.is_countermeasures else g.localized
        return g.detected

    def _simulate(self, g: world.Game, first: list, rng, commit: dict | None = None, buoys: dict | None = None) -> float:
        """The score of playing ``first`` (per-unit orders) now and greedy after, from ``g`` (changed); units in
        ``commit`` (unit -> (x, y) km, steps) fly towards their point for that many steps (math.inf: until they
        arrive) before greedy takes them over; ``buoys`` (helicopter -> (x, y, buoys left)): where its next search
        buoy goes."""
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
            self._fly_commits(g, orders, commit, k)
            res = world.advance(m, g, world.order_array(orders), rng)
            if rng is _NO_REPORTS:
                p = min(1.0, sum(g.work_cover))  # P(some look detects | none before), under the belief
                score += w * undetected * p
                undetected *= 1.0 - p
            elif self._scores(g):
                return w
            w *= self.discount
            if res.terminated or res.truncated:
                break
        return score

    def _simulate_lockstep(self, jobs: list) -> np.ndarray:
        """:meth:`_simulate`'s sampled score of each job ``(game, first orders, rng, commit)`` (each game changed), all
        played together: at each step one pass of the trained base's actor over every running game's rows. The
        actor's arithmetic is the same per row, so each game plays the orders it would alone (up to the float
        rounding of a batched product, which can move a heading only on a sector's boundary); what it saves is
        the per-call cost of a small network, most of a lone simulation's time (benchmarks/bench_rollout.py)."""
        m, pol = self.env.model, self.policy
        out = np.zeros(len(jobs))
        if not jobs:
            return out
        steps = min(self.horizon, m.n_steps - jobs[0][0].t)  # the worlds of one decision share the clock
        live = [(i, g, list(first), rng, dict(commit or {}), pol.simulated_advisor()) for i, (g, first, rng, commit)
                in enumerate(jobs)]
        w = 1.0
        for k in range(steps):
            if k:
                rows = [pol.rows(g, pol.advice(adv, g)) for _, g, _, _, _, adv in live]
                acts = pol.actions(np.concatenate(rows)).reshape(len(live), m.n_units, -1)
                live = [(i, g, pol.decode(a), rng, commit, adv) for a, (i, g, _, rng, commit, adv) in zip(acts, live)]
            still = []
            for i, g, orders, rng, commit, adv in live:
                self._fly_commits(g, orders, commit, k)
                res = world.advance(m, g, world.order_array(orders), rng)
                if self._scores(g):
                    out[i] = w
                elif not (res.terminated or res.truncated):
                    still.append((i, g, orders, rng, commit, adv))
            live = still
            w *= self.discount
            if not live:
                break
        return out

    def _values(self, orders: list, worlds: list, commit: dict | None = None, buoys: dict | None = None) -> np.ndarray:
        """The score in each world (``worlds`` empty: the expected score, one value)."""
        return self._values_many([(orders, commit)], worlds, buoys)[0]

    def _values_many(self, trials: list, worlds: list, buoys: dict | None = None) -> np.ndarray:
        """The scores (candidates x worlds) of each candidate ``(orders, commit)`` in each world; with a trained
        base and sampled worlds all candidates' simulations are played in lockstep (:meth:`_simulate_lockstep`)."""
        if not worlds:
            return np.array([[self._simulate(known_copy(self.env.model, self.env.game), orders, _NO_REPORTS, commit,
                                             buoys)] for orders, commit in trials])
        if self.policy is not None and not buoys:
            jobs = [(g.copy(), orders, np.random.default_rng(s), commit)
                    for orders, commit in trials for g, s in worlds]
            return self._simulate_lockstep(jobs).reshape(len(trials), len(worlds))
        return np.array([[self._simulate(g.copy(), orders, np.random.default_rng(s), commit, buoys)
                          for g, s in worlds] for orders, commit in trials])

    def _score(self, orders: list, worlds: list, commit: dict | None = None, buoys: dict | None = None) -> float:
        return float(np.mean(self._values(orders, worlds, commit, buoys)))

    def departs(self, best: np.ndarray, base: np.ndarray, tried: int) -> bool:
        """Whether the best candidate (its values per world) replaces the base's order (its values, the same
        worlds), ``tried`` candidates tried besides the base's (see ``departure``)."""
        gain = best - base
        if self.departure == "always":
            return True
        if self.departure == "margin" or np.ptp(gain) == 0.0:  # constant differences: no noise to test against
            return float(gain.mean()) > self.margin
        p = stats.ttest_1samp(gain, self.margin, alternative="greater").pvalue
        return bool(p < (1.0 - self.confidence) / max(1, tried))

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

    def _plan_reserve(self, orders: list, commit: dict, worlds: list) -> None:
        """``buoy_reserve``: each helicopter whose base order deploys one of its last ``buoy_reserve`` buoys before
        the team's first UAV report: that order against the reserve on ``worlds``; the reserve's order (and its
        entry in ``commit``, for the UAVs' simulations) where ``departs`` says so."""
        g, nu = self.env.game, self.env.model.n_uavs
        if g.first_uav_report_t >= 0:
            return
        for k in range(nu, len(orders)):
            if not orders[k][1][1] or not 0 < g.buoys_count[k - nu] <= self.buoy_reserve or g.fuel[k] <= 0.0:
                continue
            held = [*orders[:k], keeping_buoy(orders[k]), *orders[k + 1:]]
            reserve = {**commit, k: (None, self.buoy_reserve)}
            deploy, keep = self._values_many([(orders, commit), (held, reserve)], worlds)
            if keep.mean() > deploy.mean() + 1e-12 and self.departs(keep, deploy, 1):
                orders[k] = held[k]
                commit[k] = reserve[k]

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
        self.last_scores = [None] * len(orders)
        # a buoy's report in a game that goes on is a false alarm where its true detection ends it (the plan team's)
        known_false = ("buoy",) if m.sc.mode != "countermeasures" else ()
        self.reported = self.reported or any(r[0] not in known_false for r in pic.reports)
        if (self.after_report and not self.reported) or (self.until_report and self.reported):
            self.hold.clear()
            return orders
        commit: dict = {}
        for k, ((tx, ty), n) in list(self.hold.items()):  # macro-actions under way: fly on, decide again after
            x, y = pic.red_pos[k]
            if n <= 0 or env.game.fuel[k] <= 0.0 or math.hypot(tx - x, ty - y) <= self._step_km[k]:
                del self.hold[k]
                continue
            commit[k] = ((tx, ty), n)
            orders[k] = (heading_towards(tx - x, ty - y, m.sc.n_headings), orders[k][1])
            self.hold[k] = ((tx, ty), n - 1)
        worlds = []
        if self.samples:
            worlds = [(determinize(m, env.game, self.rng), int(self.rng.integers(2**63))) for _ in range(self.samples)]
        if self.plan_helicopter:
            self._plan_buoys(pic, orders, worlds)
        if self.buoy_reserve:
            self._plan_reserve(orders, commit, worlds)
        steps = self.macro_steps or math.inf
        for k in [u for _ in range(self.passes) for u in range(m.n_uavs)]:
            if env.game.fuel[k] <= 0.0 or k in self.hold or self.candidates == "none":
                continue
            if self.candidates == "headings":
                trials = [((h, orders[k][1]), None) for h in range(m.sc.n_headings) if h != orders[k][0]]
            else:
                x, y = pic.red_pos[k]
                trials = [((heading_towards(tx - x, ty - y, m.sc.n_headings), orders[k][1]), (tx, ty))
                          for tx, ty in self._targets(pic, k)]
            # the base's own orders first, then each candidate's: one batch of simulations
            runs = [(orders, commit)] + [
                ([*orders[:k], order, *orders[k + 1:]], commit if target is None else {**commit, k: (target, steps)})
                for order, target in trials]
            every = self._values_many(runs, worlds[:self.screen] if self.screen else worlds)
            own = every[0]
            best, best_score, best_target, best_values = orders[k], float(own.mean()), None, own  # greedy's own
            scores, picked = {orders[k][0]: best_score}, 0
            for i, ((order, target), values) in enumerate(zip(trials, every[1:]), 1):
                s = float(values.mean())
                scores[order[0]] = max(s, scores.get(order[0], -math.inf))
                if s > best_score + 1e-12:  # greedy's own order wins ties
                    best, best_score, best_target, best_values, picked = order, s, target, values, i
            if self.screen and picked:  # the base's order and the screen's pick on the other worlds too
                more = self._values_many([runs[0], runs[picked]], worlds[self.screen:])
                own, best_values = np.concatenate([own, more[0]]), np.concatenate([best_values, more[1]])
                if not best_values.mean() > own.mean() + 1e-12:
                    best, best_target = orders[k], None  # no better on all the worlds: the base's order stays
            if best is not orders[k] and not self.departs(best_values, own, len(trials)):
                best, best_target = orders[k], None  # not clearly better: the base's order stays
            orders[k] = best
            self.last_scores[k] = np.array([scores.get(h, np.nan) for h in range(m.sc.n_headings)])
            if best_target is not None:
                commit[k] = (best_target, steps)  # the next UAV's simulations fly this one to its point
                if self.macro_steps:
                    self.hold[k] = (best_target, self.macro_steps - 1)  # this step is the first of the H
        return orders
