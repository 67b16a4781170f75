"""Env speed: team-steps per second and microseconds per team step, random actions, one core.

    python benchmarks/bench_env.py [--steps 20000] [--modes surveillance,interception,countermeasures]

For each mode (level 1) it times (a) the raw ParallelEnv (natural per-agent spaces, dict actions) and (b) the path
the learners use: the env with ``shared_spaces=True`` through SuperSuit's ``pettingzoo_env_to_vec_env_v1`` and
``concat_vec_envs_v1(..., base_class="stable_baselines3")`` (one copy), stepping with an (n_agents, 4) action array.
Actions are drawn before the clock starts so that sampling is not timed; resets are timed (they are part of the
work). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def pin_one_core() -> str:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return "pinned to one core"
    except (AttributeError, OSError):
        return "not pinned"


def bench_raw(mode: str, steps: int, seed: int = 0) -> float:
    import uavsearch

    env = uavsearch.parallel_env(mode, 1)
    rng = np.random.default_rng(seed)
    pool = [{a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.possible_agents}
            for _ in range(1024)]
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for k in range(steps):
        if not env.agents:
            env.reset()
        env.step(pool[k & 1023])
    return (time.perf_counter() - t0) / steps


def bench_vec(mode: str, steps: int, seed: int = 0) -> float:
    import supersuit as ss

    import uavsearch

    env = uavsearch.parallel_env(mode, 1, shared_spaces=True)
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 1, num_cpus=0, base_class="stable_baselines3")
    n = vec.num_envs
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1, 1, (1024, n, vec.action_space.shape[0])).astype(np.float32)
    vec.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        vec.step(pool[k & 1023])  # auto-resets at episode end
    dt = (time.perf_counter() - t0) / steps
    vec.close()
    return dt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--modes", default="surveillance,interception,countermeasures")
    args = p.parse_args()
    pinned = pin_one_core()
    print(f"# bench_env: {args.steps} team steps per cell, random actions, {pinned}\n")
    print("| mode | raw team-steps/s | raw us/step | vec team-steps/s | vec us/step | vec / raw |")
    print("|---|---|---|---|---|---|")
    for mode in args.modes.split(","):
        raw = bench_raw(mode, args.steps)
        vec = bench_vec(mode, args.steps)
        print(f"| {mode} | {1 / raw:,.0f} | {raw * 1e6:.1f} | {1 / vec:,.0f} | {vec * 1e6:.1f} | {vec / raw:.2f} |")


if __name__ == "__main__":
    main()
