"""The rollout operator's ``screen``: a whole team decision with every candidate on all worlds against a screen.

    python benchmarks/bench_screen.py [--base models/mappo-surveillance-1] [--variants 32:0,32:8]
                                      [--decisions 40] [--judge 128] [--threads 1]

For each decision (surveillance level 1, episode 10000 + d after 2 + (7 d mod 47) steps of the base: until a
report the team's picture depends only on the clock), one :meth:`RolloutTeam.plan` of the success-scored operator
of the scratch loop (targets 4, macro-actions of 6 steps, horizon 40, paired departure at 75%;
``hparams/exit/surveillance-scratch.yml``) is timed for each ``--variants`` ``samples:screen`` (32:0, 32 worlds for
every candidate; 32:8, a screen of 8 of them), every one from the same state and, for the same ``samples``, the
same sampled worlds (the team's seed reset each time). Each decision's orders (the chosen UAVs
held on their targets) are then judged on ``--judge`` other worlds drawn from the same belief, against the base's
orders on the same worlds (common random numbers): the gain is the success within the horizon of the operator's
decision minus the base's, averaged over the decisions with its standard error (what one decision is worth, the
base playing the rest). It counts the simulations played, the decisions whose orders and targets are the first
variant's, and those where some UAV leaves the base's order. Prints a Markdown table; the ratio is the first
variant's time over each one's, in the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default="models/mappo-surveillance-1")
    p.add_argument("--variants", default="32:0,32:8",
                   help="comma-separated samples:screen (screen 0: none; the first is the baseline)")
    p.add_argument("--decisions", type=int, default=40)
    p.add_argument("--judge", type=int, default=128, help="fresh worlds each decision is judged on")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (evaluate.py's --threads)")
    args = p.parse_args(argv)

    from bench_rollout import base_env  # beside this file

    run, env = base_env(args.base, args.threads)
    from uavsearch.game.determinize import determinize
    from uavsearch.teams.rollout import RolloutTeam

    screens = list(dict.fromkeys(tuple(int(x) for x in v.split(":")) for v in args.variants.split(",")))
    teams = {(n, s): RolloutTeam(env, seed=3, horizon=40, samples=n, base=str(run), candidates="targets",
                                 n_targets=4, macro_steps=6, score="success", departure="paired", confidence=0.75,
                                 screen=s) for n, s in screens}
    for team in teams.values():  # count the simulations each plays
        team.simulations = 0
        played = team._values_many

        def counted(trials, worlds, buoys=None, team=team, played=played):
            team.simulations += len(trials) * max(1, len(worlds))
            return played(trials, worlds, buoys)

        team._values_many = counted
    judge = RolloutTeam(env, seed=3, horizon=40, samples=1, base=str(run), score="success")
    seconds = dict.fromkeys(screens, 0.0)
    same, departs, gains = dict.fromkeys(screens, 0), dict.fromkeys(screens, 0), {s: [] for s in screens}
    for d in range(args.decisions):
        env.reset(seed=10000 + d)
        for _ in range(2 + (7 * d) % 47):
            orders = judge.policy.orders(env.game, env.advice)
            env.step({a: env.encode_action(a, h, sw) for a, (h, sw) in zip(env.possible_agents, orders)})
            if not env.agents:
                break
        if not env.agents:
            continue
        base_orders = judge.policy.orders(env.game, env.advice)
        picks = {}
        for s, team in teams.items():
            team.reset()
            t = time.perf_counter()
            orders = team.plan(env.picture())
            seconds[s] += time.perf_counter() - t
            picks[s] = (orders, {k: (target, 6) for k, (target, _) in team.hold.items()})
            departs[s] += bool(team.hold)  # a UAV that leaves the base's order is held on its target
        rng = np.random.default_rng(1_000_000 + d)  # worlds none of the teams planned on
        worlds = [(determinize(env.model, env.game, rng), int(rng.integers(2**63))) for _ in range(args.judge)]
        values = judge._values_many([(base_orders, {})] + list(picks.values()), worlds).mean(axis=1)
        for s, v in zip(screens, values[1:]):
            same[s] += picks[s][0] == picks[screens[0]][0] and picks[s][1] == picks[screens[0]][1]
            gains[s].append(v - values[0])
    print(f"| worlds | screen | decisions | simulations | seconds | ratio | as {screens[0][0]}:{screens[0][1]}'s "
          f"| a UAV leaves the base's | gain over the base's orders (points, {args.judge} other worlds) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for s, team in teams.items():
        g = 100 * np.asarray(gains[s])
        print(f"| {s[0]} | {s[1]} | {len(g)} | {team.simulations} | {seconds[s]:.1f} | {seconds[screens[0]] / seconds[s]:.2f}x | "
              f"{same[s]} | {departs[s]} | {g.mean():+.2f} +- {g.std(ddof=1) / np.sqrt(len(g)):.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
