"""Search for an open-loop plan (:mod:`uavsearch.teams.plan`) offline, scored on particles of the game's own UUV.

Until its first report the Red team's picture is the same in every episode, so the best play up to then is one
fixed plan (see :mod:`uavsearch.teams.plan`). This tool improves a plan by local search on a score computed over
``particles`` UUVs drawn by the game's own generator (``world.new_game`` on seeds from 300,000,000: disjoint from the
evaluation episodes 0..199, the tuning episodes from 10,000 and the training seeds) and moved by the game's own
``uuv_step``. What the score conditions on: the scenario (the prior, the routes, the sensors' footprints and pd),
never an episode's truth.

The score of a plan is exact over the sensors' draws (no sampling noise, so one plan can be compared with the next
on the same particles): a particle is found at a step with probability 1 - prod (1 - pd) over the looks whose
footprint holds its cell (``sensors.in_footprint``'s rule, the game's ``r2_cells``). Two things the particles leave
out, and how the score stands in for them:

- *Evasion.* A particle moves on its route whatever the Red units do. In the game a UUV that hears a unit (within
  ``uuv.detect_radius_km``) runs for minutes and is no longer where its route puts it: after the first step a
  particle could hear a unit, its later looks count ``alpha`` times their log-miss (``alpha`` = 1: evasion
  ignored; 0: an evading UUV is never found). Measured on tuning episodes (docs/results.md) a plan made with
  ``alpha`` 1 plays below greedy: it passes close to the UUV without finding it, and evasion takes it away.
- *Localization.* Success needs a buoy on the UUV: a buoy's detection counts 1, a UAV's first detection at minute
  tau counts 1 until 2/3 of T_max, then falls linearly to 0.1 at T_max (the helicopter needs minutes to reach a
  contact; greedy's detections that it failed to localize came after minute 18 of 30).

The search starts from a team's path with no report (``--start greedy``: the greedy team's, with 2 search buoys;
``sweep``; ``rollout``: the planner's, horizon 40; or a plan file),
and tries, one at a time, a heading changed, two swapped, a detour (a turn now and its undoing a few steps later), a
stretch of headings reordered (same end point), or a buoy's point moved; it keeps a change that raises the score.
A held-out set of as many particles (seeds from 300,100,000) shows whether the search has overfitted its particles.

    python -m uavsearch.experiments.openloop --scenario surveillance --level 1 --start greedy --alpha 0.7 \
        --particles 10000 --iterations 3000 --seed 0 --out out/openloop/t07.yml   # the shipped surveillance-1 plan
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import yaml

PARTICLE_SEED, HELD_OUT_SEED = 300_000_000, 300_100_000
STARTS = ("greedy", "sweep", "rollout")  # teams whose path (with no report) can start the search


def particles(m, n: int, first_seed: int = PARTICLE_SEED) -> tuple[np.ndarray, np.ndarray]:
    """``n`` UUVs of the game's own generator (episode seeds ``first_seed ..``), moved on their routes with no Red
    unit heard: their cells (n, steps, 2) int and positions (n, steps, 2) km after each step's move."""
    from gymnasium.utils import seeding

    from uavsearch.game import sensors, world
    from uavsearch.game.evasion import uuv_step

    sc, steps = m.sc, m.n_steps
    cells, xy = np.empty((n, steps, 2), np.int64), np.empty((n, steps, 2))
    for q in range(n):
        g = world.new_game(m, seeding.np_random(first_seed + q)[0])  # env.reset(seed=...)'s generator
        u = g.uuv
        for t in range(steps):
            u = uuv_step(u, g.route_list, [], t * sc.step_min, *m.uuv_params)
            cells[q, t] = sensors.cell_of(u.x, u.y, sc.cell_km, m.nx, m.ny)
            xy[q, t] = u.x, u.y
    return cells, xy


def localization_credit(sc, steps: int) -> np.ndarray:
    """What a UAV's first detection at each step counts for (see the module's docstring), (steps,)."""
    tau = (np.arange(steps) + 1) * sc.step_min
    knee = 2.0 * sc.t_max_min / 3.0
    return np.where(tau <= knee, 1.0, 1.0 - 0.9 * (tau - knee) / (sc.t_max_min - knee))


def score(m, parts: tuple[np.ndarray, np.ndarray], reh, alpha: float = 0.5) -> tuple[float, float]:
    """(score, P(detected)) of a rehearsed plan (:func:`uavsearch.teams.plan.rehearse`) over ``parts``
    (:func:`particles`), exact over the sensors' draws; ``alpha`` weighs the looks after a particle could first
    hear a Red unit (see the module's docstring). P(detected) is the plain chance of a detection within the plan,
    with ``alpha`` as given."""
    cells, xy = parts
    steps = reh.uav_cells.shape[0]
    cells, xy = cells[:, :steps], xy[:, :steps]
    d = xy[:, :, None, :] - reh.red_xy[None]
    heard = ((d[..., 0] ** 2 + d[..., 1] ** 2) <= m.sc.uuv.detect_radius_km ** 2).any(2)
    after = (np.cumsum(heard, axis=1) - heard) > 0  # the steps after the first one heard
    log_uav = np.zeros(cells.shape[:2])
    for k in range(m.n_uavs):
        dd = cells - reh.uav_cells[None, :, k]
        d2 = dd[..., 0] ** 2 + dd[..., 1] ** 2
        for fp in (m.camera, m.mad):  # the MAD is on throughout a plan
            log_uav += np.where(d2 <= fp.r2_cells, math.log1p(-fp.pd), 0.0)
    log_buoy = np.zeros(cells.shape[:2])
    most = max(len(b) for b in reh.buoy_cells)
    if most:
        pts = np.full((steps, most, 2), -10**6, np.int64)
        for t, b in enumerate(reh.buoy_cells):
            pts[t, :len(b)] = b
        for q in range(most):
            dd = cells - pts[None, :, q]
            log_buoy += np.where(dd[..., 0] ** 2 + dd[..., 1] ** 2 <= m.buoy.r2_cells, math.log1p(-m.buoy.pd), 0.0)
    if m.sc.uuv.evasion:
        log_uav, log_buoy = np.where(after, alpha * log_uav, log_uav), np.where(after, alpha * log_buoy, log_buoy)
    total = log_uav + log_buoy
    before = np.exp(np.cumsum(total, axis=1) - total)  # P(not found before the step)
    miss_buoy, miss_uav = np.exp(log_buoy), np.exp(log_uav)
    credit = localization_credit(m.sc, steps)
    value = (before * ((1.0 - miss_buoy) + miss_buoy * (1.0 - miss_uav) * credit[None])).sum(1)
    return float(value.mean()), float((1.0 - np.exp(total.sum(1))).mean())


def _move(plan, rng: np.random.Generator, sc):
    """A neighbour of ``plan``: one of the five changes of the module's docstring."""
    from uavsearch.teams.plan import SearchPlan

    h, buoys = plan.headings.copy(), [list(b) for b in plan.buoys]
    nu, steps = h.shape
    n_h = sc.n_headings
    k, t = int(rng.integers(nu)), int(rng.integers(steps - 1)) if steps > 1 else 0
    kind = int(rng.integers(5 if buoys else 4))
    if kind == 0:
        h[k, t] = rng.integers(n_h)
    elif kind == 1 and steps > 1:
        h[k, t], h[k, t + 1] = h[k, t + 1], h[k, t]
    elif kind == 2:  # a detour: turn one sector now, turn back L steps later
        turn, t2 = int(rng.choice([-1, 1])), min(steps - 1, t + int(rng.integers(1, 6)))
        h[k, t], h[k, t2] = (h[k, t] + turn) % n_h, (h[k, t2] - turn) % n_h
    elif kind == 3:  # a stretch flown in another order: the same end point
        t2 = min(steps, t + int(rng.integers(2, 9)))
        h[k, t:t2] = rng.permutation(h[k, t:t2])
    else:
        q = int(rng.integers(len(buoys)))
        buoys[q] = [min(max(buoys[q][0] + rng.normal(0.0, 1.5), 0.0), sc.width_km),
                    min(max(buoys[q][1] + rng.normal(0.0, 1.5), 0.0), sc.height_km)]
    return SearchPlan(plan.scenario, plan.level, h, [tuple(b) for b in buoys], dict(plan.made_by))


def start_plan(env, start: str):
    """The search's first plan: a plan file, or the path of team ``start`` (greedy with 2 search buoys, sweep)."""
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
        reh = rehearse(sim.model, make_team("rollout", sim, horizon=40, search_buoys=2), game=sim.game)
        return SearchPlan(sc.name, sc.level, reh.headings, reh.buoys[:2], {"start": start})
    kwargs = {"search_buoys": 2} if start in ("greedy", "sweep") else {}
    reh = rehearse(env.model, make_team(start, env, **kwargs))
    return SearchPlan(sc.name, sc.level, reh.headings, reh.buoys, {"start": start})


def optimize(env, plan, parts, iterations: int, alpha: float = 0.5, seed: int = 0, held_out=None,
             progress: bool = True, on_best=None):
    """Local search from ``plan`` (see the module's docstring); returns (best plan, its score, log lines).
    ``on_best(plan, score)`` is called whenever the best improves (to save it)."""
    from tqdm.auto import tqdm

    from uavsearch.teams.plan import PlanTeam

    m, sc, rng = env.model, env.scenario, np.random.default_rng(seed)

    def value(p, on=parts):
        return score(m, on, PlanTeam.from_plan(env, p).rehearsal, alpha)

    best, (best_score, _) = plan, value(plan)
    log = []
    with tqdm(total=iterations, desc="openloop", unit="it", disable=not progress) as bar:
        for it in range(1, iterations + 1):
            trial = _move(best, rng, sc)
            s, _ = value(trial)
            if s > best_score + 1e-12:
                best, best_score = trial, s
                if on_best is not None:
                    on_best(best, best_score)
            bar.update(1)
            bar.set_postfix(score=f"{best_score:.4f}")
            if held_out is not None and (it % max(1, iterations // 10) == 0 or it == iterations):
                log.append((it, best_score, *value(best, held_out)))
    return best, best_score, log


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
    p.add_argument("--alpha", type=bounded_float(0.0, 1.0), default=0.5,
                   help="weight of the looks after a particle could hear a Red unit (evasion; 1: ignored)")
    p.add_argument("--start", default="greedy", help=f"the first plan: the path of {', '.join(STARTS)} (greedy and "
                   "sweep with 2 search buoys, rollout with horizon 40 and 2) with no report, or a plan file (.yml)")
    p.add_argument("--seed", type=seed_int, default=0, help="seeds the search's changes")
    p.add_argument("--out", type=plan_file, default="out/openloop/plan.yml", help="the plan file to write")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    from uavsearch.parallel import SearchParallelEnv

    try:
        sc = load_scenario(args.scenario, args.level)
        env = SearchParallelEnv(sc)
        if not args.start.endswith((".yml", ".yaml")) and args.start not in STARTS:
            raise ValueError(f"--start: {args.start!r}; allowed: {', '.join(STARTS)} or a plan file (.yml)")
        plan = start_plan(env, args.start)
    except (ConfigError, OSError, ValueError) as err:
        return fail(p.prog, err)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    parts = particles(env.model, args.particles)
    held = particles(env.model, args.particles, HELD_OUT_SEED)
    made = {"tool": "python -m uavsearch.experiments.openloop", "start": args.start, "particles": args.particles,
            "iterations": args.iterations, "alpha": args.alpha, "seed": args.seed,
            "particle_seeds": f"{PARTICLE_SEED}..", "held_out_seeds": f"{HELD_OUT_SEED}.."}

    def save(p, s):
        p.made_by = dict(made, score=round(s, 5))
        out.write_text(yaml.safe_dump(p.to_yaml(), default_flow_style=None, sort_keys=False, width=200))

    from uavsearch.teams.plan import PlanTeam

    reh = PlanTeam.from_plan(env, plan).rehearsal
    first, first_held = score(env.model, parts, reh, args.alpha), score(env.model, held, reh, args.alpha)
    print(f"start ({args.start}): score {first[0]:.4f} (P detected {first[1]:.4f}); held out {first_held[0]:.4f}")
    save(plan, first[0])
    best, best_score, log = optimize(env, plan, parts, args.iterations, args.alpha, args.seed, held,
                                     not args.no_progress, save)
    save(best, best_score)
    for it, s, hs, hd in log:
        print(f"iteration {it}: score {s:.4f}; held out {hs:.4f} (P detected {hd:.4f})")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
