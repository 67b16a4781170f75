"""Env speed: team-steps per second and microseconds per team step, random actions, one core, beside DSSE.

    python benchmarks/bench_env.py [--steps 20000] [--chunk 100] [--modes surveillance,interception,countermeasures]
                                   [--no-dsse] [--teams rule,greedy]

For each mode (level 1) it times (a) the raw ParallelEnv (natural per-agent spaces, dict actions) and (b) the path
the learners use: the env with ``shared_spaces=True`` through SuperSuit's ``pettingzoo_env_to_vec_env_v1`` and
``concat_vec_envs_v1(..., base_class="stable_baselines3")`` (one copy), stepping with an (n_agents, 4) action array.
Beside them, in the same run, the peer drone-search env DSSE (PyPI ``dsse``, where installed: ``pip install
dsse==1.1.9``; it is not a dependency of this project) on its 40 x 40 grid with 4 drones, random actions: the
ratio column is our raw team-steps/s over DSSE's.

Beside the vec figure, SuperSuit's floor: the same SuperSuit path around a zero-cost ParallelEnv with the same
agents and spaces (:class:`StubParallelEnv`, whose step hands back preallocated dicts: our env's first observations
and infos), and our env's own step timed inside the vec path. The vec step is our step plus SuperSuit's; vec / raw
<= 1.5 needs a raw step of at least twice SuperSuit's part.

With ``--teams``, each team's decision (``team.predict``, the team's picture included) is timed beside the env step
it plans for, on surveillance level 1 episodes 10000 on, chunk by chunk of 25 steps: the decision's fastest chunk
over the step's fastest chunk.

Actions are drawn before the clock starts so that sampling is not timed; resets are timed (they are part of the
work). The steps are timed in chunks of ``--chunk`` and a cell's figure is its fastest chunk: on a shared machine
another process's time slice slows some chunks, never speeds one up (keep a chunk shorter than a slice, a few
milliseconds, where the machine is busy). The first call of each compiled kernel (numba's
compile, or its load from the disk cache) happens before the clock starts and is printed on its own line. Prints a
Markdown table.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import time

import numpy as np
from pettingzoo import ParallelEnv


def pin_one_core() -> str:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return "pinned to one core"
    except (AttributeError, OSError):
        return "not pinned"


def best_chunk(step, steps: int, chunk: int) -> float:
    """Seconds per call of ``step(k)`` for k in range(steps), the fastest ``chunk``-long stretch."""
    best = float("inf")
    for start in range(0, steps, chunk):
        n = min(chunk, steps - start)
        t0 = time.perf_counter()
        for k in range(start, start + n):
            step(k)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def first_call_s(mode: str) -> float:
    """Seconds to build an env and play its first step: the kernels' compile (or disk-cache load) is in it."""
    import uavsearch

    t0 = time.perf_counter()
    env = uavsearch.parallel_env(mode, 1)
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})
    env.observation_space(env.possible_agents[0])
    return time.perf_counter() - t0


def bench_raw(mode: str, steps: int, chunk: int, seed: int = 0) -> float:
    import uavsearch

    env = uavsearch.parallel_env(mode, 1)
    rng = np.random.default_rng(seed)
    pool = [{a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.possible_agents}
            for _ in range(1024)]
    env.reset(seed=seed)

    def step(k: int) -> None:
        if not env.agents:
            env.reset()
        env.step(pool[k & 1023])

    return best_chunk(step, steps, chunk)


class StubParallelEnv(ParallelEnv):
    """A ParallelEnv that costs nothing: the agents and spaces of ``env`` (a ``SearchParallelEnv``), and a step
    that hands back preallocated dicts (``env``'s first observations and infos, zero rewards), truncating every
    ``n_steps`` steps as the game does at T_max. Through SuperSuit it times SuperSuit's own part of the vec step."""

    metadata = {"name": "stub_v0", "render_modes": [], "is_parallelizable": True}
    render_mode = None

    def __init__(self, env):
        self.possible_agents, self.agents = list(env.possible_agents), []
        self._spaces = {a: (env.observation_space(a), env.action_space(a)) for a in self.possible_agents}
        self._obs, self._infos = env.reset(seed=0)
        self._rewards = dict.fromkeys(self.possible_agents, 0.0)
        self._no, self._yes = dict.fromkeys(self.possible_agents, False), dict.fromkeys(self.possible_agents, True)
        self._n_steps, self._t = env.scenario.n_steps, 0

    def observation_space(self, agent):
        return self._spaces[agent][0]

    def action_space(self, agent):
        return self._spaces[agent][1]

    def reset(self, seed=None, options=None):
        self.agents, self._t = list(self.possible_agents), 0
        return self._obs, self._infos

    def step(self, actions):
        self._t += 1
        if self._t < self._n_steps:
            return self._obs, self._rewards, self._no, self._no, self._infos
        self.agents = []
        return self._obs, self._rewards, self._no, self._yes, self._infos

    def close(self):
        pass


def bench_vec(mode: str, steps: int, chunk: int, seed: int = 0, stub: bool = False) -> tuple[float, float]:
    """(vec step, the env's own step inside it) seconds, each its fastest ``chunk``; ``stub``: around
    :class:`StubParallelEnv` (SuperSuit's floor) instead of the game."""
    import supersuit as ss

    import uavsearch

    env = uavsearch.parallel_env(mode, 1, shared_spaces=True)
    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(StubParallelEnv(env) if stub else env), 1,
                                num_cpus=0, base_class="stable_baselines3")
    n = vec.num_envs
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1, 1, (1024, n, vec.action_space.shape[0])).astype(np.float32)
    vec.reset()
    par_env = vec.venv.vec_envs[0].par_env  # SuperSuit's copy of the env, under ConcatVecEnv and its SB3 wrapper
    inner, env_step = [0.0], par_env.step

    def timed_step(actions):  # the env's own part, summed over a chunk
        t0 = time.perf_counter()
        out = env_step(actions)
        inner[0] += time.perf_counter() - t0
        return out

    par_env.step = timed_step
    best_inner = float("inf")

    def step(k: int) -> None:
        nonlocal best_inner
        if k % chunk == 0:
            inner[0] = 0.0
        vec.step(pool[k & 1023])  # auto-resets at episode end
        if k % chunk == chunk - 1:
            best_inner = min(best_inner, inner[0] / chunk)

    dt = best_chunk(step, steps, chunk)
    vec.close()
    return dt, best_inner


def bench_dsse(steps: int, chunk: int, seed: int = 0) -> float | None:
    """DSSE's DroneSwarmSearch, 40 x 40 grid, 4 drones, one person, random moves and searches; None without DSSE."""
    try:
        from DSSE import DroneSwarmSearch
    except ImportError:
        return None
    with contextlib.redirect_stdout(io.StringIO()):  # it prints its pre-render settings
        env = DroneSwarmSearch(grid_size=40, render_mode="ansi", render_grid=False, render_gradient=False,
                               vector=(1, 1), timestep_limit=200, person_amount=1, dispersion_inc=0.05,
                               person_initial_position=(20, 20), drone_amount=4, drone_speed=10,
                               probability_of_detection=0.9, pre_render_time=0)
    rng = np.random.default_rng(seed)
    pool = rng.integers(0, 9, (1024, 4)).tolist()
    positions = [(0, 0), (0, 39), (39, 0), (39, 39)]
    env.reset(seed=seed, options={"drones_positions": positions})

    def step(k: int) -> None:
        if not env.agents:
            env.reset(options={"drones_positions": positions})
        acts = pool[k & 1023]
        env.step({a: acts[i] for i, a in enumerate(env.agents)})

    return best_chunk(step, steps, chunk)


def bench_team(name: str, steps: int, chunk: int = 25) -> tuple[float, float]:
    """(decision, env step) seconds of team ``name`` on surveillance level 1, each its fastest ``chunk`` of steps."""
    import uavsearch
    from uavsearch.teams import make_team

    env = uavsearch.parallel_env("surveillance", 1)
    team = make_team(name, env)
    episode = 10000
    obs, _ = env.reset(seed=episode)
    best_decision = best_step = float("inf")
    for _ in range(max(1, steps // chunk)):
        decision = step = 0.0
        for _ in range(chunk):
            if not env.agents:
                episode += 1
                obs, _ = env.reset(seed=episode)
                team.reset()
            t0 = time.perf_counter()
            actions, _ = team.predict(obs)
            t1 = time.perf_counter()
            obs, *_ = env.step(actions)
            step += time.perf_counter() - t1
            decision += t1 - t0
        best_decision, best_step = min(best_decision, decision / chunk), min(best_step, step / chunk)
    return best_decision, best_step


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--chunk", type=int, default=100, help="steps per timed chunk; a cell is its fastest chunk")
    p.add_argument("--modes", default="surveillance,interception,countermeasures")
    p.add_argument("--no-dsse", action="store_true", help="skip DSSE even where it is installed")
    p.add_argument("--teams", default="", help="comma-separated teams whose decision to time beside the step")
    args = p.parse_args()
    pinned = pin_one_core()
    first = first_call_s(args.modes.split(",")[0])
    print(f"# bench_env: {args.steps} team steps per cell, fastest chunk of {args.chunk}, random actions, {pinned}")
    print(f"# first env built and stepped in {first:.2f} s (numba's compile, or its disk cache, included)\n")
    if args.no_dsse or bench_dsse(10, 10) is None:  # DSSE's own numba kernels compile here, before any clock
        print("(DSSE not measured: `pip install dsse==1.1.9` to add its column)\n")
        args.no_dsse = True
    print("| mode | raw team-steps/s | raw us/step | vec team-steps/s | vec us/step | vec / raw | DSSE team-steps/s "
          "| raw / DSSE |")
    print("|---|---|---|---|---|---|---|---|")
    floors = []
    for mode in args.modes.split(","):
        dsse = None if args.no_dsse else bench_dsse(args.steps, args.chunk)  # beside each row: the same load
        raw = bench_raw(mode, args.steps, args.chunk)
        vec, inside = bench_vec(mode, args.steps, args.chunk)
        floors.append((mode, raw, vec, inside, bench_vec(mode, args.steps, args.chunk, stub=True)[0]))
        peer = ("", "") if dsse is None else (f"{1 / dsse:,.0f}", f"{dsse / raw:.2f}")
        print(f"| {mode} | {1 / raw:,.0f} | {raw * 1e6:.1f} | {1 / vec:,.0f} | {vec * 1e6:.1f} | {vec / raw:.2f} "
              f"| {peer[0]} | {peer[1]} |")
    print("\n| mode | vec us/step | env step inside vec us | SuperSuit's part us (vec - env) | SuperSuit floor us "
          "(stub env) | floor / vec | raw us/step for vec / raw = 1.5 |\n|---|---|---|---|---|---|---|")
    for mode, raw, vec, inside, floor in floors:
        print(f"| {mode} | {vec * 1e6:.1f} | {inside * 1e6:.1f} | {(vec - inside) * 1e6:.1f} | {floor * 1e6:.1f} "
              f"| {floor / vec:.2f} | {2 * floor * 1e6:.1f} |")
    if args.teams:
        print("\n| team | decision us | env step us | decision / step |\n|---|---|---|---|")
        for name in args.teams.split(","):
            decision, step = bench_team(name, args.steps)
            print(f"| {name} | {decision * 1e6:.1f} | {step * 1e6:.1f} | {decision / step:.2f} |")


if __name__ == "__main__":
    main()
