"""Determinization (uavsearch/game/determinize.py): the copy keeps the team's knowledge, reads no truth, and redraws
the UUV from the belief on a route the scenario allows."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chisquare

import uavsearch
from uavsearch.game import world
from uavsearch.game.determinize import HIDDEN, _replay, _route_from, determinize, determinized_env
from uavsearch.teams import make_team


def _played(mode="surveillance", steps=12, seed=3, **overrides):
    """An env after ``steps`` steps of the greedy team."""
    env = uavsearch.parallel_env(mode, 1, **overrides)
    team = make_team("greedy", env, 0)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(team.predict(obs)[0])
    assert env.agents, "the episode ended before the probe point: pick another seed"
    return env


def _same(a, b) -> bool:
    """Structural equality of game values (arrays, NaNs, nested lists and dataclasses)."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


def _move_the_truth(g: world.Game) -> None:
    """Another true UUV: elsewhere, on another route, evading, already found."""
    g.uuv = g.uuv._replace(x=g.uuv.x + 7.3, y=g.uuv.y - 4.1, heading=1.0, waypoint=1, evade_until_min=99.0,
                           threat_x=12.0, threat_y=13.0, direction=-1)
    g.route = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    g.detected, g.localized, g.first_detection_min = True, True, 1.5


@pytest.mark.parametrize("mode", ["surveillance", "interception", "countermeasures"])
def test_the_copy_reads_no_truth(mode):
    env = _played(mode)
    m, g = env.model, env.game
    before = determinize(m, g, np.random.default_rng(11))
    _move_the_truth(g)
    after = determinize(m, g, np.random.default_rng(11))
    assert _same(before, after)
    # and the env copy, its sensor generator included, plays on identically
    envs = []
    for _ in range(2):
        clone = determinized_env(env, np.random.default_rng(5))
        for _ in range(5):
            clone.step({a: clone.action_space(a).sample() * 0 for a in clone.possible_agents})
        envs.append(clone)
        _move_the_truth(env.game)
    assert _same(envs[0].game, envs[1].game)


def test_the_copy_keeps_what_the_team_knows_and_leaves_the_game_alone():
    env = _played()
    m, g = env.model, env.game
    truth = g.uuv
    d = determinize(m, g, np.random.default_rng(0))
    assert g.uuv == truth
    for f in dataclasses.fields(world.Game):
        if f.name not in HIDDEN:
            assert _same(getattr(d, f.name), getattr(g, f.name)), f.name
            if isinstance(getattr(g, f.name), np.ndarray):
                assert getattr(d, f.name) is not getattr(g, f.name)  # a copy: the rollout cannot write back
    assert not d.detected and math.isnan(d.first_detection_min)
    clone = determinized_env(env, np.random.default_rng(0))
    assert clone.game is not g and clone.model is env.model and clone.np_random is not env.np_random
    assert np.array_equal(clone.state(), env.state())  # the team's picture is the same


def test_drawn_cells_follow_the_belief():
    env = _played(steps=16)
    m, g = env.model, env.game
    belief = g.belief(m).astype(np.float64).reshape(-1)
    belief /= belief.sum()
    rng = np.random.default_rng(1)
    c = m.sc.cell_km
    cells = [int(d.uuv.x / c) * m.ny + int(d.uuv.y / c) for d in (determinize(m, g, rng) for _ in range(3000))]
    # ten bins of about equal belief mass, cells ordered by their mass
    order = np.argsort(belief)[::-1]
    bins = np.minimum((np.cumsum(belief[order]) * 10).astype(int), 9)
    bin_of = np.empty(len(belief), dtype=int)
    bin_of[order] = bins
    expected = np.bincount(bins, weights=belief[order], minlength=10) * len(cells)
    observed = np.bincount(bin_of[cells], minlength=10)
    assert chisquare(observed, expected).pvalue > 1e-3
    # the prior's peak (the datum) is not where the belief now puts most mass: the draw follows the belief, not it
    prior = m.prior.reshape(-1)
    assert chisquare(observed, np.bincount(bins, weights=prior[order], minlength=10) * len(cells) / prior.sum()
                     ).pvalue < 1e-6


@pytest.mark.parametrize("mode", ["surveillance", "interception"])
def test_the_drawn_route_brings_the_uuv_to_the_drawn_position(mode):
    env = _played(mode, steps=10)
    m, g = env.model, env.game
    sc = m.sc
    k0 = int(round(sc.cue_age_min / sc.step_min))
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(30):
        d = determinize(m, g, rng)
        route = d.route.tolist()
        assert d.route.shape == (len(route), 2)
        if any(x in (0.0, sc.width_km) or y in (0.0, sc.height_km) for x, y in route):
            continue  # clipped at the edge: the start is no longer the first waypoint minus its offset
        checked += 1
        # the starts the route's first waypoint allows, one per route of the scenario that rebuilds this route
        starts = [(route[0][0] - r[0][0], route[0][1] - r[0][1]) for r in sc.uuv.routes]
        starts = [p for p, r in zip(starts, sc.uuv.routes) if np.allclose(_route_from(sc, *p, r), route)]
        assert starts, "the route is one of the scenario's, moved to a start"
        replays = [_replay(sc, x0, y0, route, k0 + g.t, k0)[0] for x0, y0 in starts]
        assert any(math.hypot(s.x - d.uuv.x, s.y - d.uuv.y) <= 0.05 and s.waypoint == d.uuv.waypoint
                   for s in replays)
    assert checked >= 15


def test_it_evades_only_after_a_red_unit_came_within_hearing():
    env = _played(steps=4)
    m, g = env.model, env.game
    sc = m.sc
    g.belief_buf[:] = 0.0  # the team is sure of one cell: the draw lands in it
    g.belief_buf[m.pad + 70, m.pad + 40] = 1.0
    g.belief_scale = 1.0
    now, here = g.t * sc.step_min, [70.5, 40.5]
    rng = np.random.default_rng(0)

    def evading(track):
        return determinize(m, g, rng, red_track=track).uuv.evade_until_min > now

    close = [list(here)]  # the drawn position is within half a cell's diagonal of the centre
    far = [[here[0] + sc.uuv.detect_radius_km + sc.cell_km, here[1]]]
    assert evading([(now - sc.step_min, close)])
    assert not evading([(now - sc.step_min, far)])
    assert not evading([(now - sc.uuv.evasion_duration_min - sc.step_min, close)])  # that contact has ended
    assert evading([(now - 2 * sc.step_min, close), (now - sc.step_min, far)])  # a recent contact is enough
    d = determinize(m, g, rng, red_track=[(now - sc.step_min, close)])
    assert (d.uuv.threat_x, d.uuv.threat_y) == tuple(close[0]) and d.uuv.direction in (-1, 1)
    assert not evading(None)  # the present positions: every unit is far from that cell
    no_evasion = uavsearch.parallel_env("surveillance", 1, uuv={"evasion": False})
    g2 = _played(steps=4, uuv={"evasion": False}).game
    g2.belief_buf[:] = g.belief_buf
    g2.belief_scale = 1.0
    assert determinize(no_evasion.model, g2, rng, red_track=[(now - sc.step_min, close)]).uuv.evade_until_min < now


def test_the_env_copy_drops_the_render_trail_of_the_true_uuv():
    env = uavsearch.parallel_env("surveillance", 1, render_mode="rgb_array")
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() * 0 for a in env.possible_agents})
    assert len(env.trails) == 2  # (Red positions, true UUV position) per step
    clone = determinized_env(env, np.random.default_rng(0))
    assert clone.trails == [] and len(env.trails) == 2
