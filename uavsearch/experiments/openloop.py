"""Search for an open-loop plan (:mod:`uavsearch.teams.plan`) offline, scored on particles of the game's own UUV.

Until its first report the Red team's picture is the same in every episode, so the best play up to then is one
fixed plan (see :mod:`uavsearch.teams.plan`). This tool improves a plan by local search on a score computed over
``particles`` UUVs drawn by the game's own generator (``world.new_game`` on seeds from 300,000,000: disjoint from the
evaluation episodes 0..199, the tuning episodes from 10,000 and the training seeds). What the score conditions on:
the scenario (the prior, the routes, the sensors' footprints and pd, the UUV's evasion rule), never an episode's truth.

The score of a plan is exact over the sensors' draws (no sampling noise, so one plan can be compared with the next
on the same particles): a particle is found at a step with probability 1 - prod (1 - pd) over the looks whose
footprint holds its cell (``sensors.in_footprint``'s rule, the game's ``r2_cells``).

- *Evasion.* Each particle is moved by the game's own UUV (``evasion.uuv_tracks``, the compiled ``move`` that the
  game's ``uuv_step`` calls) against the plan's Red units: it hears them and evades exactly as the game's UUV would,
  since until the first report the units fly the plan whatever the episode. ``--alpha A`` instead keeps the particles
  on their routes and counts their looks after they could first hear a unit ``A`` times (the earlier score: 1 is
  evasion ignored, 0 an evading UUV never found); the plan shipped before the exact score was made with 0.7.
- *False alarms* are left out: a false report ends the plan (16.8% of the shipped plan's episodes; with every pfa
  set to zero the plan plays 73.8% against 72.2% on the same 1,000 tuning episodes).
- *Localization.* Success needs a buoy on the UUV: a buoy's detection counts 1, a UAV's first detection at minute
  tau counts 1 until 2/3 of T_max, then falls linearly to 0.1 at T_max (the helicopter needs minutes to reach a
  contact; greedy's detections that it failed to localize came after minute 18 of 30), whatever buoys are left for
  it. This is surveillance's success; in interception (the protected point) and countermeasures (a kill) the score
  is a detection score only, and P(detected) the plan's exact chance of a detection.
- *Interception's deadline.* The game ends an interception episode as a loss at the step the UUV comes within
  ``protect_radius_km`` of the protected point, unless a buoy has it by then; so a particle counts only its looks up
  to that step (:func:`arrival`). Without the cut the shipped interception plan scored 1.0000 (the particles that
  reach the point linger there and are found later), which left its search nothing to rank.

The search starts from a team's path with no report (``--start greedy``, ``sweep`` or ``rollout``, the planner's
with horizon 40, each with ``--search-buoys`` search buoys, 2 by default; or a plan file),
and tries, one at a time, a heading changed, two swapped, a detour (a turn now and its undoing a few steps later), a
stretch of headings reordered (same end point), or a buoy's point moved (``--joint-moves`` adds three changes of
several units at once: every UAV's detour at one step, two UAVs exchanging a stretch, a detour with a buoy moved);
it keeps a change that raises the score
(``--temperature T``: simulated annealing, which also keeps a worse one with probability exp(-d / T), T falling to 0).
A held-out set of as many particles (seeds from 300,100,000) shows whether the search has overfitted its particles.

    python -m uavsearch.experiments.openloop --scenario surveillance --level 1 --start greedy --alpha 0.7 \
        --particles 10000 --iterations 3000 --seed 0 --out out/openloop/t07.yml   # the shipped surveillance-1 plan
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml
from numba import njit

from uavsearch.scenario import BUOY_DROPS, HELICOPTER_WAITS

PARTICLE_SEED, HELD_OUT_SEED = 300_000_000, 300_100_000
STARTS = ("greedy", "sweep", "rollout")  # teams whose path (with no report) can start the search


class Particles(NamedTuple):
    """UUVs of the game's own generator, before their first step: :class:`~uavsearch.game.evasion.UUVState` fields
    (n, 8), routes (n, k, 2) km with ``n_waypoints`` (n,) rows used, and ``quiet`` (n, T_max steps, 8): their states
    after each step with no Red unit heard (what ``evasion.uuv_tracks`` copies until a particle hears one)."""

    starts: np.ndarray
    routes: np.ndarray
    n_waypoints: np.ndarray
    quiet: np.ndarray

    def take(self, rows) -> Particles:
        """The particles of ``rows`` (a slice or an index array)."""
        return Particles(self.starts[rows], self.routes[rows], self.n_waypoints[rows], self.quiet[rows])


def particles(m, n: int, first_seed: int = PARTICLE_SEED) -> Particles:
    """``n`` UUVs of the game's own generator (``world.new_game`` on episode seeds ``first_seed ..``, as
    ``env.reset(seed=...)`` draws them)."""
    from gymnasium.utils import seeding

    from uavsearch.game import world

    games = [world.new_game(m, seeding.np_random(first_seed + q)[0]) for q in range(n)]
    k = max(len(g.route) for g in games)
    starts, routes = np.empty((n, 8)), np.zeros((n, k, 2))
    n_waypoints = np.array([len(g.route) for g in games], np.int64)
    for q, g in enumerate(games):
        starts[q] = [float(v) for v in g.uuv]
        routes[q, :len(g.route)] = g.route
    return Particles(starts, routes, n_waypoints, _moved(m, starts, routes, n_waypoints, np.zeros((m.n_steps, 0, 2)),
                                                         np.zeros((0, m.n_steps, 8)), True)[3])


def _moved(m, starts, routes, n_waypoints, red, quiet, keep_states=False):
    from uavsearch.game.evasion import uuv_tracks

    return uuv_tracks(starts, routes, n_waypoints, red, 0.0, *m.uuv_params, m.sc.cell_km, m.nx, m.ny, quiet,
                      keep_states)


def tracks(m, parts: Particles, red_xy: np.ndarray, react: bool = True):
    """The particles moved by the game's own UUV (``evasion.uuv_tracks``: the one implementation of its motion)
    against the Red units at ``red_xy`` (steps, units, 2) km after each step's move; ``react`` False: on their routes,
    as if no unit were heard. Returns cells (n, steps, 2), positions (n, steps, 2) km, and whether each heard a unit
    at each step (n, steps)."""
    sc = m.sc
    red = np.ascontiguousarray(red_xy, dtype=np.float64)
    steps = red.shape[0]
    cells, xy, heard, _ = _moved(m, parts.starts, parts.routes, parts.n_waypoints, red if react else red[:, :0],
                                 np.ascontiguousarray(parts.quiet[:, :steps]))
    if not react:  # a unit within hearing range of the UUV on its route after the step's move (alpha's rule)
        d = xy[:, :, None, :] - red[None]
        heard = ((d[..., 0] ** 2 + d[..., 1] ** 2) <= sc.uuv.detect_radius_km ** 2).any(2)
    return cells, xy, heard


def localization_credit(sc, steps: int) -> np.ndarray:
    """What a UAV's first detection at each step counts for (see the module's docstring), (steps,)."""
    tau = (np.arange(steps) + 1) * sc.step_min
    knee = 2.0 * sc.t_max_min / 3.0
    return np.where(tau <= knee, 1.0, 1.0 - 0.9 * (tau - knee) / (sc.t_max_min - knee))


@njit(cache=True)
def _values(cells, weight, uav_cells, cam_r2, cam_log, mad_r2, mad_log, buoy_pts, n_buoys, buoy_r2, buoy_log, credit,
            until):
    """Per particle, the score's value and P(detected): a look holding the particle's cell (the game's footprint
    rule, squared distance in cells <= r2) multiplies its miss by (1 - pd), ``weight`` times in the log. Particle q
    counts its looks at steps 0..``until[q]`` only (interception: the step it reaches the protected point)."""
    n, steps = cells.shape[0], cells.shape[1]
    value, found = np.zeros(n), np.zeros(n)
    for q in range(n):
        before, v = 1.0, 0.0
        for t in range(min(steps, until[q] + 1)):
            i, j = cells[q, t, 0], cells[q, t, 1]
            lu, lb = 0.0, 0.0
            for k in range(uav_cells.shape[1]):
                d2 = (i - uav_cells[t, k, 0]) ** 2 + (j - uav_cells[t, k, 1]) ** 2
                if d2 <= cam_r2:
                    lu += cam_log
                if d2 <= mad_r2:  # the MAD is on throughout a plan
                    lu += mad_log
            for b in range(n_buoys[t]):
                if (i - buoy_pts[t, b, 0]) ** 2 + (j - buoy_pts[t, b, 1]) ** 2 <= buoy_r2:
                    lb += buoy_log
            miss_u, miss_b = math.exp(weight[q, t] * lu), math.exp(weight[q, t] * lb)
            v += before * ((1.0 - miss_b) + miss_b * (1.0 - miss_u) * credit[t])
            before *= miss_u * miss_b
        value[q], found[q] = v, 1.0 - before
    return value, found


def buoy_points(reh, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The rehearsal's buoys as the kernels take them: cells (steps, k, 2), the first ``n`` (steps,) of each step
    in use."""
    n_buoys = np.array([len(b) for b in reh.buoy_cells[:steps]], np.int64)
    pts = np.zeros((steps, max(1, int(n_buoys.max(initial=0))), 2), np.int64)
    for t, b in enumerate(reh.buoy_cells[:steps]):
        pts[t, :len(b)] = b
    return pts, n_buoys


def score(m, parts: Particles, reh, alpha: float | None = None) -> tuple[float, float]:
    """(score, P(detected)) of a rehearsed plan (:func:`uavsearch.teams.plan.rehearse`) over ``parts``, exact over
    the sensors' draws. ``alpha`` None: every particle evades the plan's Red units as the game's UUV does (exact);
    a number: the particles keep to their routes and their looks after the first step they could hear a unit count
    ``alpha`` times (see the module's docstring). P(detected) is the chance of a detection within the plan."""
    steps = reh.uav_cells.shape[0]
    exact = alpha is None or not m.sc.uuv.evasion
    cells, xy, heard = tracks(m, parts, reh.red_xy[:steps], react=exact)
    weight = np.ones(cells.shape[:2])
    if not exact:
        after = (np.cumsum(heard, axis=1) - heard) > 0  # the steps after the first one heard
        weight[after] = alpha
    pts, n_buoys = buoy_points(reh, steps)
    value, found = _values(cells, weight, np.ascontiguousarray(reh.uav_cells, np.int64), m.camera.r2_cells,
                           math.log1p(-m.camera.pd), m.mad.r2_cells, math.log1p(-m.mad.pd), pts, n_buoys,
                           m.buoy.r2_cells, math.log1p(-m.buoy.pd), localization_credit(m.sc, steps),
                           arrival(m.sc, xy))
    return float(value.mean()), float(found.mean())


def arrival(sc, xy: np.ndarray) -> np.ndarray:
    """Per particle (``xy`` (n, steps, 2) km after each step's move), the last step whose looks count: in
    interception the first step that ends within ``protect_radius_km`` of the protected point, where the game ends
    the episode as a loss unless a buoy has the UUV by then (its looks of that step come first, as in the game's
    step); the plan's last step where it never gets there, and in every other mode. (n,) int64."""
    n, steps = xy.shape[0], xy.shape[1]
    if sc.mode != "interception":
        return np.full(n, steps - 1, np.int64)
    px, py = sc.protected_point_km
    inside = np.hypot(xy[..., 0] - px, xy[..., 1] - py) <= sc.protect_radius_km
    return np.where(inside.any(1), inside.argmax(1), steps - 1).astype(np.int64)


JOINT_KINDS = 3  # the changes of several units at once that ``joint`` adds (see :func:`_move`)


def _move(plan, rng: np.random.Generator, sc, joint: bool = False):
    """A neighbour of ``plan``: one of the five changes of the module's docstring, each of one unit. ``joint``
    adds three that change several units at once, drawn as often as each of the others: every UAV's detour at the
    same step (each turning its own way), two UAVs exchanging a stretch of headings (each then flies the other's
    headings from where it is), and one UAV's detour with a buoy's point moved. Without ``joint`` the draws are those
    of the five alone (a seed's search is unchanged)."""
    from uavsearch.teams.plan import SearchPlan

    h, buoys = plan.headings.copy(), [list(b) for b in plan.buoys]
    nu, steps = h.shape
    n_h = sc.n_headings
    k, t = int(rng.integers(nu)), int(rng.integers(steps - 1)) if steps > 1 else 0
    single = 5 if buoys else 4
    kind = int(rng.integers(single + (JOINT_KINDS if joint else 0)))
    if kind >= single:  # several units at once
        _joint_move(h, buoys, rng, sc, k, t, kind - single)
    elif kind == 0:
        h[k, t] = rng.integers(n_h)
    elif kind == 1 and steps > 1:
        h[k, t], h[k, t + 1] = h[k, t + 1], h[k, t]
    elif kind == 2:  # a detour: turn one sector now, turn back L steps later
        turn, t2 = int(rng.choice([-1, 1])), min(steps - 1, t + int(rng.integers(1, 6)))
        _detour(h, k, t, t2, turn, n_h)
    elif kind == 3:  # a stretch flown in another order: the same end point
        t2 = min(steps, t + int(rng.integers(2, 9)))
        h[k, t:t2] = rng.permutation(h[k, t:t2])
    else:
        _nudge_buoy(buoys, rng, sc)
    return SearchPlan(plan.scenario, plan.level, h, [tuple(b) for b in buoys], dict(plan.made_by))


def _detour(h: np.ndarray, u: int, t: int, t2: int, turn: int, n_h: int) -> None:
    """Unit ``u`` turns ``turn`` sectors at step ``t`` and back at ``t2`` (in place)."""
    h[u, t], h[u, t2] = (h[u, t] + turn) % n_h, (h[u, t2] - turn) % n_h


def _nudge_buoy(buoys: list, rng: np.random.Generator, sc) -> None:
    """One search buoy's point moved by a normal step of 1.5 km a coordinate, kept on the sea (in place)."""
    q = int(rng.integers(len(buoys)))
    buoys[q] = [min(max(buoys[q][0] + rng.normal(0.0, 1.5), 0.0), sc.width_km),
                min(max(buoys[q][1] + rng.normal(0.0, 1.5), 0.0), sc.height_km)]


def _joint_move(h: np.ndarray, buoys: list, rng: np.random.Generator, sc, k: int, t: int, which: int) -> None:
    """:func:`_move`'s changes of several units at once, in place (``which``: 0 every UAV's detour at step ``t``, 1
    two UAVs exchanging a stretch from ``t``, 2 UAV ``k``'s detour and a buoy moved; with one UAV, or no buoy, the
    detour alone)."""
    nu, steps = h.shape
    t2 = min(steps - 1, t + int(rng.integers(1, 6)))
    if which == 1 and nu >= 2:
        other = (k + 1 + int(rng.integers(nu - 1))) % nu
        end = min(steps, t + int(rng.integers(2, 13)))
        h[[k, other], t:end] = h[[other, k], t:end]
        return
    for u in (range(nu) if which == 0 else (k,)):
        _detour(h, u, t, t2, int(rng.choice([-1, 1])), sc.n_headings)
    if which == 2 and buoys:
        _nudge_buoy(buoys, rng, sc)


def start_plan(env, start: str, search_buoys: int = 2):
    """The search's first plan: a plan file, or the path of team ``start`` (greedy, sweep or the rollout planner
    with ``search_buoys`` search buoys; the planner with horizon 40)."""
    from uavsearch.teams import make_team
    from uavsearch.teams.plan import SearchPlan, load_plan, rehearse

    sc = env.scenario
    if start.endswith((".yml", ".yaml")):
        return load_plan(start, sc)
    if start == "rollout":  # the planner reads the env's own game: fly it on an env whose game misses every look
        import copy

        from uavsearch.teams.rollout import known_copy

        sim = copy.deepcopy(env)
        sim.reset(seed=0)
        sim.game = known_copy(sim.model, sim.game)
        reh = rehearse(sim.model, make_team("rollout", sim, horizon=40, search_buoys=search_buoys), game=sim.game)
        return SearchPlan(sc.name, sc.level, reh.headings, reh.buoys[:search_buoys], {"start": start})
    reh = rehearse(env.model, make_team(start, env, search_buoys=search_buoys))
    return SearchPlan(sc.name, sc.level, reh.headings, reh.buoys, {"start": start})


def optimize(env, plan, parts, iterations: int, alpha: float | None = None, seed: int = 0, held_out=None,
             progress: bool = True, on_best=None, temperature: float = 0.0, team_kw: dict | None = None,
             joint: bool = False):
    """Local search from ``plan`` (see the module's docstring); returns (best plan, its score, log lines).
    ``team_kw``: the plan team's greedy parameters the plan is rehearsed with (``helicopter_waits``, ``buoy_drop``,
    ``late_buoys``: the late search buoys are greedy's, laid on the rehearsed belief, and their looks count).
    ``on_best(plan, score)`` is called whenever the best improves (to save it). ``temperature`` > 0: simulated
    annealing, a change that lowers the score by d is kept with probability exp(-d / T), T falling linearly from
    ``temperature`` (score units) to 0 over the iterations; the best plan seen is returned. ``joint``: also try
    changes of several units at once (:func:`_move`)."""
    from tqdm.auto import tqdm

    from uavsearch.teams.plan import PlanTeam

    m, sc, rng = env.model, env.scenario, np.random.default_rng(seed)

    def value(p, on=parts):
        return score(m, on, PlanTeam.from_plan(env, p, **(team_kw or {})).rehearsal, alpha)

    best, (best_score, _) = plan, value(plan)
    current, current_score = best, best_score
    log = []
    with tqdm(total=iterations, desc="openloop", unit="it", disable=not progress) as bar:
        for it in range(1, iterations + 1):
            trial = _move(current, rng, sc, joint)
            s, _ = value(trial)
            t = temperature * (1.0 - (it - 1) / iterations)
            # the acceptance draw only when annealing: a plain search's changes stay those of the same seed
            if s > current_score + 1e-12 or (t > 0.0 and rng.random() < math.exp((s - current_score) / t)):
                current, current_score = trial, s
            if current_score > best_score + 1e-12:
                best, best_score = current, current_score
                if on_best is not None:
                    on_best(best, best_score)
            bar.update(1)
            bar.set_postfix(score=f"{best_score:.4f}")
            if held_out is not None and (it % max(1, iterations // 10) == 0 or it == iterations):
                log.append((it, best_score, *value(best, held_out)))
    return best, best_score, log


def played_with(team_kw: dict, p: argparse.ArgumentParser) -> dict:
    """``made_by``'s ``played_with``: the plan team's parameters the search rehearsed with where they are not the
    defaults (a plan file's defaults when it is played: :func:`uavsearch.teams.plan.played_with`); {} if none."""
    kw = {k: list(v) if isinstance(v, tuple) else v for k, v in team_kw.items() if v != p.get_default(k)}
    return {"played_with": kw} if kw else {}


def minutes_list(text: str) -> tuple[float, ...]:
    """An argparse ``type``: comma-separated minutes (``26,28``), or empty for none."""
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of minutes; allowed: numbers separated by commas, "
                                         f"e.g. 26,28") from None


def plan_file(text: str) -> str:
    """An argparse ``type``: a .yml file to write, under a folder that is or can be made here."""
    from uavsearch.cli import file_to_write

    if not text.endswith((".yml", ".yaml")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a plan file path; allowed: a path ending in .yml")
    return file_to_write(text, "a path ending in .yml")


def main(argv: list[str] | None = None) -> int:
    from uavsearch.cli import ArgumentParser, add_scenario_arguments, bounded_float, fail, positive_int, seed_int
    from uavsearch.config import ConfigError
    from uavsearch.scenario import load_scenario

    p = ArgumentParser(prog="python -m uavsearch.experiments.openloop",
                       description="Improve an open-loop search plan on particles of the game's UUV; writes OUT "
                                   "(a plan file for --baselines plan --team-set plan.path=OUT).")
    add_scenario_arguments(p)
    p.add_argument("--particles", type=positive_int, default=10000, help="UUVs the score averages over")
    p.add_argument("--iterations", type=positive_int, default=3000, help="changes tried")
    p.add_argument("--alpha", type=bounded_float(0.0, 1.0), default=None,
                   help="instead of the exact evasion: particles keep to their routes and their looks after they "
                        "could hear a Red unit count alpha times (1: evasion ignored)")
    p.add_argument("--start", default="greedy", help=f"the first plan: the path of {', '.join(STARTS)} (rollout with "
                   "horizon 40) with no report, or a plan file (.yml)")
    p.add_argument("--search-buoys", type=int, default=2,
                   help="search buoys of the --start team (not for a plan file)")
    p.add_argument("--temperature", type=bounded_float(0.0, 1.0), default=0.0,
                   help="simulated annealing's first temperature (score units, falling linearly to 0; 0: keep only "
                        "changes that raise the score)")
    p.add_argument("--helicopter-waits", choices=HELICOPTER_WAITS, default="centre",
                   help="the plan team's helicopter_waits, which the plan is rehearsed with")
    p.add_argument("--buoy-drop", choices=BUOY_DROPS, default="peak", help="the plan team's buoy_drop")
    p.add_argument("--late-buoys", type=minutes_list, default=(),
                   help="the plan team's late_buoys, comma-separated minutes (e.g. 26,28): the late search buoys' "
                        "looks count in the score")
    p.add_argument("--joint-moves", action="store_true",
                   help="also try changes of several units at once: every UAV's detour at one step, two UAVs "
                        "exchanging a stretch of headings, a detour with a buoy moved")
    p.add_argument("--seed", type=seed_int, default=0, help="seeds the search's changes")
    p.add_argument("--out", type=plan_file, default="out/openloop/plan.yml", help="the plan file to write")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    from uavsearch.envs.parallel import SearchParallelEnv
    from uavsearch.teams.greedy import check_late_buoys

    team_kw = {"helicopter_waits": args.helicopter_waits, "buoy_drop": args.buoy_drop, "late_buoys": args.late_buoys}
    try:
        sc = load_scenario(args.scenario, args.level)
        env = SearchParallelEnv(sc)
        if not args.start.endswith((".yml", ".yaml")) and args.start not in STARTS:
            raise ValueError(f"--start: {args.start!r}; allowed: {', '.join(STARTS)} or a plan file (.yml)")
        most = sc.helicopter.sonar_buoys if sc.n_helicopters else 0
        if not 0 <= args.search_buoys <= most:
            raise ValueError(f"--search-buoys: {args.search_buoys}; allowed: 0 to {most} (the helicopter's buoys)")
        plan = start_plan(env, args.start, args.search_buoys)
        check_late_buoys(args.late_buoys, sc, len(plan.buoys), "--late-buoys:")
    except (ConfigError, OSError, ValueError) as err:
        return fail(p.prog, err)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    parts = particles(env.model, args.particles)
    held = particles(env.model, args.particles, HELD_OUT_SEED)
    made = {"tool": "python -m uavsearch.experiments.openloop", "start": args.start,
            **({} if args.start.endswith((".yml", ".yaml")) else {"search_buoys": args.search_buoys}),
            "particles": args.particles,
            "iterations": args.iterations, "evasion": "exact" if args.alpha is None else f"alpha {args.alpha:g}",
            "seed": args.seed,
            **({"temperature": args.temperature} if args.temperature else {}),
            **({"joint_moves": True} if args.joint_moves else {}),
            **played_with(team_kw, p),
            "particle_seeds": f"{PARTICLE_SEED}..", "held_out_seeds": f"{HELD_OUT_SEED}.."}

    def save(p, s):
        p.made_by = dict(made, score=round(s, 5))
        out.write_text(yaml.safe_dump(p.to_yaml(), default_flow_style=None, sort_keys=False, width=200))

    from uavsearch.teams.plan import PlanTeam

    reh = PlanTeam.from_plan(env, plan, **team_kw).rehearsal
    first, first_held = score(env.model, parts, reh, args.alpha), score(env.model, held, reh, args.alpha)
    print(f"start ({args.start}): score {first[0]:.4f} (P detected {first[1]:.4f}); held out {first_held[0]:.4f}")
    save(plan, first[0])
    best, best_score, log = optimize(env, plan, parts, args.iterations, args.alpha, args.seed, held,
                                     not args.no_progress, save, args.temperature, team_kw, args.joint_moves)
    save(best, best_score)
    for it, s, hs, hd in log:
        print(f"iteration {it}: score {s:.4f}; held out {hs:.4f} (P detected {hd:.4f})")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
