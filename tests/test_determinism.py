"""Same seed, same episode: recorded episode digests, and the compiled game against the numpy code it replaced.

The kernels (``uavsearch.game``, numba) add in numpy's order, so observations, infos, terminations and ``state()``
are bit for bit those of the numpy implementation (digests recorded with it). Rewards are not: P_i and the novelty
are now plain float64 sums in row order where the numpy code took BLAS dot products (whose order depends on the
CPU's BLAS kernel), so the full digest, rewards included, was recorded once with the compiled game.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

import uavsearch
from uavsearch.evaluation import evaluate
from uavsearch.teams import make_team

MODES = ("surveillance", "interception", "countermeasures")


def episode_digests(mode: str, seed: int, team: str | None = None) -> tuple[str, str]:
    """SHA-256 of one seeded level-1 episode, random actions (from ``seed``) or ``team``'s: (everything but the
    rewards: observations, terminations, truncations, infos and ``state()`` at every step; everything)."""
    env = uavsearch.parallel_env(mode, 1)
    dyn, full = hashlib.sha256(), hashlib.sha256()

    def feed(*parts, rewards=False):
        for p in parts:
            b = p.tobytes() if isinstance(p, np.ndarray) else repr(p).encode()
            full.update(b)
            if not rewards:
                dyn.update(b)

    obs, infos = env.reset(seed=seed)
    policy = make_team(team, env) if team else None
    rng = np.random.default_rng(seed + 777)
    feed(*[obs[a] for a in env.possible_agents], repr(infos), env.state())
    while env.agents:
        if policy is not None:
            actions, _ = policy.predict(obs)
        else:
            actions = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        feed(*[obs[a] for a in env.possible_agents], repr(terms), repr(truncs), repr(infos), env.state())
        feed(repr([rewards[a] for a in env.possible_agents]), rewards=True)
    return dyn.hexdigest()[:16], full.hexdigest()[:16]


# (mode, seed, team) -> (digest without rewards, recorded with the numpy code; full digest, compiled game)
RECORDED = {
    ("surveillance", 0, None): ("5995806cfdbecddc", "21a67044cd43f29b"),
    ("surveillance", 1, None): ("8a85db4ebca54d9f", "6bab1ae115efeed8"),
    ("interception", 0, None): ("7609abba4bfe2c0a", "671a786422438b8f"),
    ("interception", 1, None): ("667dba800b6e9dee", "95613802bd0b3d4f"),
    ("countermeasures", 0, None): ("bd8edf27d6819dfa", "75ef18105daf8605"),
    ("countermeasures", 1, None): ("35f89dd596857625", "50c944befa0582c2"),
    ("surveillance", 2, "greedy"): ("02f37a7afae0a04c", "3d16bbf4aa14d4d2"),
    ("surveillance", 2, "rule"): ("d2e17c140ca6cfed", "4bf2e71fbda27fed"),
    ("interception", 2, "greedy"): ("688914144414ecd6", "a1c755b0f8911322"),
    ("interception", 2, "rule"): ("6877e93a5e0fae97", "517fa0469fbf7451"),
    ("countermeasures", 2, "greedy"): ("fcb32811dd0f5355", "c2e83f86ede8a980"),
    ("countermeasures", 2, "rule"): ("238393c69bec386f", "dc409e544d6b43e1"),
}


@pytest.mark.parametrize("key", list(RECORDED), ids=["/".join(map(str, k)) for k in RECORDED])
def test_episode_digests_are_the_recorded_ones(key):
    assert episode_digests(*key) == RECORDED[key]


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    a, b = episode_digests("countermeasures", 5), episode_digests("countermeasures", 5)
    assert a == b
    assert episode_digests("countermeasures", 6)[0] != a[0]


# Rule team, episodes 10000-10039 of each mode, level 1, with the numpy code: (successes, sum of completion minutes)
RULE_OUTCOMES = {"surveillance": (19, 285.5), "interception": (16, 327.5), "countermeasures": (9, 156.0)}


@pytest.mark.parametrize("mode", MODES)
def test_rule_team_outcomes_are_those_of_the_numpy_code(mode):
    eps = evaluate(lambda: uavsearch.parallel_env(mode, 1), lambda env, s: make_team("rule", env, seed=s), 40, 10000)
    wins = [e for e in eps if e.success]
    assert (len(wins), round(math.fsum(e.completion_min for e in wins), 9)) == RULE_OUTCOMES[mode]


def test_plain_python_kernels_play_the_same_episode():
    """NUMBA_DISABLE_JIT=1 runs the kernels as plain Python: the same episode, bit for bit (a small sea, so that the
    uncompiled loops stay quick)."""
    import os
    import subprocess
    import sys

    code = ("import sys; sys.path.insert(0, 'tests'); import test_determinism as t; "
            "print(t.small_episode_digest())")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.stdout.split()[-1] == small_episode_digest()


def small_episode_digest() -> str:
    """SHA-256 of an episode on a 20 x 10 km sea (surveillance, 8 min): the greedy team's orders with random switches,
    and false alarms made common, so that every kind of look and update (misses, reports, buoys) comes into it."""
    from conftest import small_overrides

    noisy = small_overrides("surveillance", t_max_min=8.0, uav={"camera": {"pfa": 0.1}, "mad": {"pfa": 0.1}},
                            helicopter={"buoy": {"pfa": 0.1}})
    env = uavsearch.parallel_env("surveillance", 1, **noisy)
    team = make_team("greedy", env)
    rng = np.random.default_rng(5)
    h = hashlib.sha256()
    obs, _ = env.reset(seed=5)
    while env.agents:
        actions, _ = team.predict(obs)
        for a in env.agents:
            actions[a][2:] = rng.uniform(-1, 1, len(actions[a]) - 2)
        obs, rewards, _, _, infos = env.step(actions)
        h.update(b"".join(obs[a].tobytes() for a in env.possible_agents) + repr((rewards, infos)).encode())
        h.update(env.state().tobytes())
        h.update(np.array(env.game.uuv, dtype=np.float64).tobytes())  # the UUV's state too, to the last bit
    return h.hexdigest()[:16]
