"""The rollout operator's simulations on a trained base: all candidates x worlds in lockstep against one at a time.

    python benchmarks/bench_rollout.py [--base models/mappo-surveillance-1] [--samples 8,16,32] [--decisions 6]
                                       [--repeats 3] [--threads 1]

For each decision (surveillance level 1, episode 10000 on, the state after 2, 8, 14, ... steps of the base), the
base's orders and macro-actions to ``n_targets`` = 4 targets for 6 steps are scored in ``samples`` worlds sampled
from the team's belief (``score: success``, horizon 40, as ``hparams/exit/surveillance-scratch.yml``'s operator),
once through :meth:`RolloutTeam._values_many` (the lockstep: one actor pass a step over every running game) and once
through :meth:`RolloutTeam._simulate` one world at a time, on the same copies and random numbers. A cell is the
fastest of ``--repeats`` passes over the decisions (another process's time slice slows a pass, never speeds one
up); the ratio is one-at-a-time over lockstep, in the same run. It also checks that both give the same scores.
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np


def base_env(base: str, threads: int):
    """(the run's folder, surveillance level 1's env as the trained base's model sees it), torch on ``threads``."""
    import torch

    torch.set_num_threads(threads)
    from uavsearch import evaluation

    run = Path(base)
    _, _, model = evaluation.load_run(run)
    return run, evaluation.model_env(model, evaluation.scenario_for_run(run, "surveillance", 1), 1)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default="models/mappo-surveillance-1")
    p.add_argument("--samples", default="8,16,32", help="comma-separated worlds per decision")
    p.add_argument("--decisions", type=int, default=6)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (evaluate.py's --threads)")
    args = p.parse_args(argv)

    run, env = base_env(args.base, args.threads)
    from uavsearch.game.determinize import determinize
    from uavsearch.teams.rollout import RolloutTeam

    print("| worlds | decisions | simulations | one at a time (s) | lockstep (s) | ratio |")
    print("|---|---|---|---|---|---|")
    for n in [int(s) for s in args.samples.split(",")]:
        team = RolloutTeam(env, seed=3, horizon=40, samples=n, base=str(run), candidates="targets", n_targets=4,
                           macro_steps=6, score="success")
        cases = []
        for d in range(args.decisions):
            obs, _ = env.reset(seed=10000 + d)
            for _ in range(2 + (6 * d) % 18):
                orders = team.policy.orders(env.game, env.advice)
                obs, *_ = env.step({a: env.encode_action(a, h, sw) for a, (h, sw) in zip(env.possible_agents, orders)})
                if not env.agents:
                    break
            if not env.agents:
                continue
            pic = env.picture()
            orders = team.policy.orders(env.game, env.advice)
            trials = [(orders, None)] + [(orders, {0: (t, 6)}) for t in team._targets(pic, 0)]
            rng = np.random.default_rng(d)
            worlds = [(determinize(env.model, env.game, rng), int(rng.integers(2**63))) for _ in range(n)]
            cases.append((trials, worlds))
        best = {"alone": np.inf, "lockstep": np.inf}
        for _ in range(args.repeats):
            t = time.perf_counter()
            together = [team._values_many(trials, worlds) for trials, worlds in cases]
            best["lockstep"] = min(best["lockstep"], time.perf_counter() - t)
            t = time.perf_counter()
            alone = [np.array([[team._simulate(copy.deepcopy(g), o, np.random.default_rng(s), c) for g, s in worlds]
                               for o, c in trials]) for trials, worlds in cases]
            best["alone"] = min(best["alone"], time.perf_counter() - t)
            if not all(np.array_equal(a, b) for a, b in zip(together, alone)):
                raise SystemExit("lockstep and one-at-a-time scores differ")
        sims = sum(len(tr) * len(w) for tr, w in cases)
        print(f"| {n} | {len(cases)} | {sims} | {best['alone']:.2f} | {best['lockstep']:.2f} | "
              f"{best['alone'] / best['lockstep']:.2f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
