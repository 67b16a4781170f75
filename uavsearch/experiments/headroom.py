"""How much room does a mode leave above greedy? Three screens of the search itself (measurements, not bounds).

- ``course``: greedy (with ``--search-buoys`` search buoys) on one-route copies of the scenario, once with the
  team's filter told the UUV's course (``reported_course_deg``: the belief drifts along it) and once not. On a
  one-route scenario the course is the whole of what a filter that knows the scenario's routes could learn, so the
  difference is the most such a route-aware filter could add to greedy (given greedy's way of using a belief).
- ``buoys``: greedy with K search buoys, and who detects first: a buoy (the UUV is localized at once) or a UAV
  (a buoy must follow); the buoys left at the end.
- ``sweep``: a fixed pattern instead of greedy's choices: the sweep team (:class:`~uavsearch.teams.sweep.SweepTeam`:
  the UAVs fly lanes of a box around the datum, nearest the datum first, the MAD on; the helicopter plays greedy's,
  with its search buoys; greedy takes every unit over after the first report) for 2 and 3 km lanes over +-8, 10
  and 12 km, beside greedy.

Each row conditions on the episodes played (seeds ``--seed`` on: tuning episodes from 10,000 by default) and on
greedy's way of using the belief; none of them reads the truth. Writes OUT/table.md and OUT/table.csv (Wilson
intervals, [low, high]).

    python -m uavsearch.experiments.headroom course|buoys|sweep --episodes 500 --out out/headroom
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

SCREENS = ("course", "buoys", "sweep")
SEARCH_BUOYS = (0, 1, 2, 3, 4)  # the buoys screen's K
SPACINGS_KM, HALF_WIDTHS_KM = (2.0, 3.0), (8.0, 10.0, 12.0)  # the sweep screen's lanes


def play(env, team, seed: int) -> dict:
    """One episode of ``team`` (a :class:`~uavsearch.teams.base.Team`) from ``env.reset(seed=seed)``: success,
    detected, whether a buoy detected first (the UUV localized in the step of its first detection) and the buoys
    left (summed over the helicopters)."""
    obs, infos = env.reset(seed=seed)
    team.reset()
    buoy_first = None
    while env.agents:
        actions, _ = team.predict(obs)
        obs, _, _, _, infos = env.step(actions)
        info = next(iter(infos.values()))
        if info["detected"] and buoy_first is None:
            buoy_first = bool(info["localized"])
    return {"success": bool(info["success"]), "detected": bool(info["detected"]), "buoy_first": bool(buoy_first),
            "buoys_left": int(sum(env.game.buoys_count))}


def _row(label: str, results: list[dict], **extra) -> dict:
    from uavsearch.evaluation.stats import wilson_interval

    n = len(results)
    s = sum(r["success"] for r in results)
    d = sum(r["detected"] for r in results)
    b = sum(r["buoy_first"] for r in results)
    lo, hi = wilson_interval(s, n)
    return {"screen": label, **extra, "episodes": n, "success": s / n, "success_ci95_low": lo, "success_ci95_high": hi,
            "detected": d / n, "buoy_first": b / n, "uav_first": (d - b) / n,
            "buoys_left": float(np.mean([r["buoys_left"] for r in results]))}


def run_screen(screen: str, scenario, episodes: int, seed: int, search_buoys: int = 2, ks=SEARCH_BUOYS,
               spacings=SPACINGS_KM, half_widths=HALF_WIDTHS_KM, progress=None) -> list[dict]:
    """The rows of one screen (see the module's docstring) on episodes ``seed .. seed + episodes - 1``."""
    import uavsearch
    from uavsearch.scenario import load_scenario
    from uavsearch.teams.greedy import GreedyTeam
    from uavsearch.teams.sweep import SweepTeam

    if screen not in SCREENS:
        raise ValueError(f"unknown headroom screen {screen!r}; allowed: {', '.join(SCREENS)}")
    if int(episodes) != episodes or episodes < 1:
        raise ValueError(f"headroom episodes must be a whole number >= 1, got {episodes!r}")

    def games(make_team, sc):
        env = uavsearch.parallel_env(sc, sc.level)
        team = make_team(env)
        out = []
        for k in range(episodes):
            out.append(play(env, team, seed + k))
            if progress is not None:
                progress.update(1)
        return out

    rows = []
    if screen == "course":
        for r, route in enumerate(scenario.uuv.routes):
            course = math.degrees(math.atan2(route[0][1], route[0][0]))
            for told in (False, True):
                sc = load_scenario(scenario, scenario.level, uuv={"routes": [[list(p) for p in route]]},
                                   reported_course_deg=course if told else None)
                res = games(lambda env: GreedyTeam(env, search_buoys=search_buoys), sc)
                rows.append(_row("course", res, route=r, course_deg=round(course, 1), course_told=told))
    elif screen == "buoys":
        for k in ks:
            rows.append(_row("buoys", games(lambda env, k=k: GreedyTeam(env, search_buoys=k), scenario), search_buoys=k))
    else:
        rows.append(_row("sweep", games(lambda env: GreedyTeam(env, search_buoys=search_buoys), scenario),
                         pattern="greedy"))
        for s in spacings:
            for w in half_widths:
                res = games(lambda env, s=s, w=w: SweepTeam(env, spacing_km=s, half_width_km=w,
                                                            search_buoys=search_buoys), scenario)
                rows.append(_row("sweep", res, pattern=f"sweep {s:g} km x +-{w:g} km"))
    return rows


def write(rows: list[dict], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    cols = list(dict.fromkeys(c for r in rows for c in r))
    with open(out / "table.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    shown = [c for c in cols if c not in ("success_ci95_low", "success_ci95_high")]

    def cell(r, c):
        v = r.get(c, "")
        if c == "success":
            return f"{100 * v:.1f}% [{100 * r['success_ci95_low']:.1f}, {100 * r['success_ci95_high']:.1f}]"
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(shown) + " |", "|" + "---|" * len(shown)]
    lines += ["| " + " | ".join(cell(r, c) for c in shown) + " |" for r in rows]
    (out / "table.md").write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    from tqdm.auto import tqdm

    from uavsearch.evaluation.blocks import check_inside
    from uavsearch.scenario import load_scenario

    p = argparse.ArgumentParser(prog="python -m uavsearch.experiments.headroom", description=__doc__.split("\n")[0])
    p.add_argument("screen", choices=SCREENS)
    p.add_argument("--scenario", default="surveillance")
    p.add_argument("--level", type=int, default=1)
    p.add_argument("--episodes", type=int, default=500)
    p.add_argument("--seed", type=int, default=10_000, help="episode k plays seed SEED + k (tuning: 10,000 up)")
    p.add_argument("--search-buoys", type=int, default=2, help="greedy's search buoys (course, sweep)")
    p.add_argument("--out", default="out/headroom")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if a.episodes < 1:
        p.error(f"--episodes = {a.episodes}; allowed: a whole number >= 1")
    try:  # a screen chooses: tuning episodes only
        check_inside("tuning", a.seed, a.episodes, "--seed/--episodes")
    except ValueError as err:
        p.error(str(err))
    sc = load_scenario(a.scenario, a.level)
    n_rows = {"course": 2 * len(sc.uuv.routes), "buoys": len(SEARCH_BUOYS),
              "sweep": 1 + len(SPACINGS_KM) * len(HALF_WIDTHS_KM)}[a.screen]
    with tqdm(total=n_rows * a.episodes, desc=a.screen, unit="ep", disable=a.no_progress) as bar:
        rows = run_screen(a.screen, sc, a.episodes, a.seed, a.search_buoys, progress=bar)
    out = Path(a.out) / a.screen
    write(rows, out)
    print((out / "table.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
