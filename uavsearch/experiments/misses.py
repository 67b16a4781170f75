"""Where does a team's search fail? A diagnosis after the fact, from the truth (never a team's input).

For each episode a team plays, this counts the looks that could have found the UUV before its first detection:
the steps at which the UUV's cell lay in the footprint of a sensor that was on (a UAV's camera, its MAD when
switched on, a buoy; the game's cell-centre rule, ``r2_cells``), and whether it was evading by then. An episode
that is never detected with no such look was lost to coverage (no heading of that team's looked there); one with
looks was lost to the sensors' pd (or to evasion moving the UUV out). It conditions on the team and the episodes
played, and reads the true UUV only to count, after each step.

    python -m uavsearch.experiments.misses --teams greedy,plan --episodes 500 --seed 10000 --out out/misses
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

COLUMNS = ("team", "episodes", "detected", "success", "undetected", "never_looked", "looked_1_2", "looked_3_plus",
           "evaded_before_detection")


def diagnose(env, team, seed: int) -> dict:
    """One episode of ``team`` from ``env.reset(seed=seed)``: detected, success, the looks on the UUV before its first
    detection (see the module's docstring) and whether it was evading at some step before it."""
    from uavsearch.game import sensors

    m, sc = env.model, env.scenario
    env.reset(seed=seed)
    team.reset()
    looks, evaded, info = 0, False, {}
    while env.agents:
        orders = team.plan(env.picture())
        _, _, _, _, infos = env.step(env.encode_orders(orders))
        info = next(iter(infos.values()), info)
        g, u = env.game, env.game.uuv
        if g.detected and g.first_detection_min < g.t * sc.step_min - 1e-9:  # g.t: steps played
            continue  # detected at an earlier step: what follows is localization
        ui, uj = sensors.cell_of(u.x, u.y, sc.cell_km, m.nx, m.ny)
        evaded = evaded or g.t * sc.step_min < u.evade_until_min
        for k in range(m.n_uavs):
            if g.units[k, 2] <= 0.0:  # out of fuel: no sensor
                continue
            cell = (int(g.cells[k][0]), int(g.cells[k][1]))
            mad_on = bool(orders[k][1][0]) if len(orders[k][1]) else False
            looks += int(sensors.in_footprint(cell, (ui, uj), m.camera.r2_cells)
                         or (mad_on and sensors.in_footprint(cell, (ui, uj), m.mad.r2_cells)))
        looks += sum(int(sensors.in_footprint(tuple(b.cell), (ui, uj), m.buoy.r2_cells)) for b in g.buoys)
    return {"detected": bool(info["detected"]), "success": bool(info["success"]), "looks": looks, "evaded": evaded}


def summarize(label: str, rows: list[dict]) -> dict:
    """The table row of one team: fractions of all episodes (detected, success, undetected) and, of the undetected
    ones, how many looks they had and whether the UUV evaded before (the last four columns)."""
    det = np.array([r["detected"] for r in rows])
    und = [r for r in rows if not r["detected"]]
    looks = np.array([r["looks"] for r in und])
    frac = (lambda a: float(np.mean(a)) if len(a) else float("nan"))
    return {"team": label, "episodes": len(rows), "detected": float(det.mean()),
            "success": float(np.mean([r["success"] for r in rows])), "undetected": float(1.0 - det.mean()),
            "never_looked": frac(looks == 0), "looked_1_2": frac((looks >= 1) & (looks <= 2)),
            "looked_3_plus": frac(looks >= 3), "evaded_before_detection": frac([r["evaded"] for r in und])}


def main(argv: list[str] | None = None) -> int:
    from tqdm.auto import tqdm

    import uavsearch
    from uavsearch.cli import ArgumentParser, add_scenario_arguments, fail, output_dir, positive_int, seed_int
    from uavsearch.config import ConfigError
    from uavsearch.evaluation.blocks import check_inside
    from uavsearch.teams import make_team

    p = ArgumentParser(prog="python -m uavsearch.experiments.misses", description=__doc__.splitlines()[0])
    p.add_argument("--teams", default="greedy,plan", help="comma-separated non-learned teams (their defaults)")
    add_scenario_arguments(p)
    p.add_argument("--episodes", type=positive_int, default=500)
    p.add_argument("--seed", type=seed_int, default=10000, help="episode k runs with seed SEED + k (tuning: 10,000 up)")
    p.add_argument("--out", type=output_dir, default="out/misses", help="output folder")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    try:  # a diagnosis informs choices: tuning episodes only
        check_inside("tuning", args.seed, args.episodes, "--seed/--episodes")
        env = uavsearch.parallel_env(args.scenario, args.level)
        teams = [(name, make_team(name, env)) for name in args.teams.split(",")]
    except (ConfigError, OSError, ValueError) as err:
        return fail(p.prog, err)
    table = []
    for name, team in teams:
        seeds = range(args.seed, args.seed + args.episodes)
        rows = [diagnose(env, team, s) for s in tqdm(seeds, desc=name, disable=args.no_progress)]
        table.append(summarize(name, rows))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        w.writerows([{k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()} for r in table])
    lines = ["| team | episodes | detected | success | undetected | of them: never looked at | 1-2 looks | 3+ looks "
             "| evaded before |", "|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['team']} | {r['episodes']} | " + " | ".join(f"{r[c]:.3f}" for c in COLUMNS[2:]) + " |"
              for r in table]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}/table.md and {out}/table.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
