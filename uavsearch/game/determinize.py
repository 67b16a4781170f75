"""Determinization: a copy of a game in which everything the Red team knows is kept and the hidden truth is redrawn
from what it knows (a particle of the team's belief state, as POMCP's; Silver and Veness 2010).

Kept (deep-copied): the clock, the units (positions, headings, fuel, cells), stores, buoys, the belief, the
pheromone, this step's reports and the team's P(no detection yet). Redrawn, without reading the truth:

- *Cell.* The UUV's cell is drawn from the belief, its position uniformly within the cell.
- *Route.* The scenario's routes are waypoint offsets from the UUV's (unknown) start. For each route the start
  that puts a UUV on that route in the drawn position now is found by replaying the game's own ``uuv_step`` (no
  evasion) from the start of the cue, ``cue_age_min`` before the team's first step, and correcting the start by the
  miss until it lands there (one correction on an open sea; a few where the route ends at the protected point or
  the sea's edge clips it). Each route is then weighted by the team's prior (the model's ``prior``, the belief at
  its first step) at where that UUV was at the team's first step, and one is drawn; a route that cannot put the UUV
  there (it stays more than a cell off) gets no weight. The weight does not count the misses along each route's
  past track: the belief already holds them for the present cell, not for the path. The UUV's waypoint index and
  heading are the replay's.
- *Evasion.* The UUV evades only if a Red unit was within its hearing range (``uuv.detect_radius_km``) of the drawn
  position recently enough (within ``evasion_duration_min`` of the next step), judged on ``red_track``: the Red
  units' positions at the steps the team logged (its own track; by default only the present positions, all the
  game itself keeps). The threat is the nearest such unit at the latest such step, the direction the one
  ``choose_direction`` gives from the route's heading.
- *What only the truth knows.* Whether a past report was a true detection is hidden, so the copy's UUV has not been
  found: ``detected``, ``localized``, ``neutralized``, ``failed`` and their times are reset (a game still in play has
  not been won or lost, so only ``detected``, and ``localized`` in countermeasures, can differ from the truth).

:func:`determinized_env` wraps this for a ``SearchParallelEnv``: a copy of the env on the redrawn game, with fresh
sensor randomness drawn from the same generator.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from uavsearch.game.evasion import UUVState, choose_direction, evasion_heading, uuv_step
from uavsearch.game.world import Game, Model, _clip

# Game fields that hold, or follow from, the UUV's true state: never read by determinize
HIDDEN = frozenset({"uuv", "route", "detected", "localized", "neutralized", "failed",
                    "first_detection_min", "completion_min"})


def determinize(m: Model, g: Game, rng: np.random.Generator, red_track=None) -> Game:
    """A copy of ``g`` with the UUV, its route and its evasion state redrawn from what the team knows (see the
    module's docstring). ``g`` is not changed, and none of its :data:`HIDDEN` fields is read.

    :param m: the game's model
    :param g: a game in play
    :param rng: the generator every draw comes from (a cell, a position in it, a route: 4 draws)
    :param red_track: the Red units' positions the UUV could have heard, as ``[(t_min, [[x, y], ...]), ...]``
        (``t_min``: the start of the step after which the units stood there, as ``world.advance`` passes to
        ``uuv_step``); None: only the present positions (after the last step)
    """
    sc = m.sc
    known = {f.name: copy.deepcopy(getattr(g, f.name)) for f in dataclasses.fields(Game) if f.name not in HIDDEN}
    x, y = _draw_position(m, g, rng)
    route, state = _draw_route(m, g, x, y, rng)
    if red_track is None:
        red_track = [((g.t - 1) * sc.step_min, g.red_xy)] if g.t > 0 else []
    state = _evasion_state(m, g, state, red_track)
    return Game(**known, uuv=state, route=np.array(route, dtype=np.float64).reshape(-1, 2),
                detected=False, localized=False, neutralized=False, failed=False, first_detection_min=math.nan,
                completion_min=math.nan)


def determinized_env(env, rng: np.random.Generator, red_track=None):
    """A copy of ``env`` (a ``SearchParallelEnv`` in play) on :func:`determinize` of its game, with a fresh sensor
    generator seeded from ``rng``; ``env`` is not changed. What else the env holds (the advisor's memory with
    ``obs_advice``) is team knowledge and is copied."""
    game = determinize(env.model, env.game, rng, red_track)
    seed = int(rng.integers(2**63))
    # the model's tables are constant; the truth's game object is replaced, not copied, and so is the render trail
    # (it holds the true UUV's past positions)
    clone = copy.deepcopy(env, memo={id(env.model): env.model, id(env.game): game, id(env.trails): []})
    clone.np_random = np.random.default_rng(seed)
    return clone


def _draw_position(m: Model, g: Game, rng: np.random.Generator) -> tuple[float, float]:
    """A position drawn from the belief: a cell by its mass, then uniformly within it (km)."""
    p = g.belief(m).astype(np.float64).reshape(-1)
    p /= p.sum()
    i, j = divmod(int(rng.choice(p.size, p=p)), m.ny)
    c, sc = m.sc.cell_km, m.sc
    u, v = rng.random(2).tolist()
    return _clip((i + u) * c, 0.0, sc.width_km), _clip((j + v) * c, 0.0, sc.height_km)


def _route_from(sc, x0: float, y0: float, offsets) -> list:
    """The absolute route of a UUV starting at (x0, y0), as ``world.new_game`` builds it."""
    w, h = sc.width_km, sc.height_km
    legs = [[dx + x0, dy + y0] for dx, dy in offsets]
    if sc.protected_point_km is not None:
        legs.append([float(v) for v in sc.protected_point_km])
    return [[_clip(a, 0.0, w), _clip(b, 0.0, h)] for a, b in legs]


def _replay(sc, x0: float, y0: float, route: list, steps: int, k0: int) -> tuple[UUVState, tuple[float, float]]:
    """The UUV's state after ``steps`` steps of ``uuv_step`` from (x0, y0) on ``route`` with no Red unit heard, and
    its position after the first ``k0`` (the team's first step)."""
    s = UUVState(x0, y0, math.atan2(route[0][1] - y0, route[0][0] - x0), 0, -math.inf, 0.0, 0.0, 0)
    at_k0 = (x0, y0)
    for k in range(steps):
        if k == k0:
            at_k0 = (s.x, s.y)
        s = uuv_step(s, route, [], k * sc.step_min, sc.step_min, sc.uuv.speed_kmh, sc.uuv.evasion_speed_kmh, False,
                     0.0, sc.uuv.evasion_radius_km, 0.0, sc.width_km, sc.height_km)
    return s, (at_k0 if steps > k0 else (s.x, s.y))


def _draw_route(m: Model, g: Game, x: float, y: float, rng: np.random.Generator) -> tuple[list, UUVState]:
    """A route consistent with the UUV at (x, y) now, weighted by the prior of its position at the team's first
    step; the route and the UUV's state on it (position (x, y))."""
    sc = m.sc
    k0 = int(round(sc.cue_age_min / sc.step_min))
    steps = k0 + g.t
    c = sc.cell_km
    found, weights = [], []
    for offsets in sc.uuv.routes:
        x0, y0 = x, y
        for _ in range(6):  # the start corrected by the replay's miss (exact in one on an open sea)
            route = _route_from(sc, x0, y0, offsets)
            s, first = _replay(sc, x0, y0, route, steps, k0)
            dx, dy = x - s.x, y - s.y
            if dx * dx + dy * dy < (0.01 * c) ** 2:  # well within the cell: the state is put on (x, y) below
                break
            x0, y0 = _clip(x0 + dx, 0.0, sc.width_km), _clip(y0 + dy, 0.0, sc.height_km)
        ok = math.hypot(x - s.x, y - s.y) <= c
        i, j = min(int(first[0] / c), m.nx - 1), min(int(first[1] / c), m.ny - 1)
        found.append((route, s))
        weights.append(float(m.prior[i, j]) if ok else 0.0)
    w = np.asarray(weights)
    if w.sum() <= 0.0:  # no route reaches the drawn cell (a clipped corner): every route alike
        w = np.ones(len(found))
    route, s = found[int(rng.choice(len(found), p=w / w.sum()))]
    return route, s._replace(x=x, y=y)


def _evasion_state(m: Model, g: Game, s: UUVState, red_track) -> UUVState:
    """``s`` evading if a Red unit of ``red_track`` was within hearing range of (s.x, s.y) recently enough that the
    UUV still evades at the next step, else ``s`` not evading."""
    uv, now = m.sc.uuv, g.t * m.sc.step_min
    if uv.evasion and uv.detect_radius_km > 0.0:
        r2 = uv.detect_radius_km**2
        for t_min, positions in sorted(red_track, key=lambda e: e[0], reverse=True):
            if now >= t_min + uv.evasion_duration_min:
                break  # older contacts have ended
            near = [(dx * dx + dy * dy, px, py) for px, py in positions
                    for dx, dy in [(px - s.x, py - s.y)] if dx * dx + dy * dy <= r2]
            if near:
                _, cx, cy = min(near)
                direction = choose_direction(s.x, s.y, s.heading, cx, cy)
                heading = evasion_heading(s.x, s.y, cx, cy, uv.evasion_radius_km, direction)
                return s._replace(heading=heading, evade_until_min=t_min + uv.evasion_duration_min, threat_x=float(cx),
                                  threat_y=float(cy), direction=direction)
    return s._replace(evade_until_min=-math.inf, threat_x=0.0, threat_y=0.0, direction=0)
