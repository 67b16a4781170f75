"""Improve an open-loop plan by a beam search over one UAV's whole path at a time, the other units held.

:mod:`uavsearch.experiments.openloop` changes a plan a heading or a stretch at a time and keeps what raises its
score, so it ends in the local optimum nearest its start. This tool replaces one UAV's entire path per pass: a beam
search over its 60 headings that keeps, for every ``bin_km`` square it can stand on after each step, the best
partial path that ends there (up to ``beam`` squares, the best first), so that paths which reach ground of
another basin survive the pass. Each UAV in turn, ``rounds`` times (fewer when a round keeps nothing: the next would
search the same plan); a pass's path is kept when the plan's exact score (:func:`openloop.score`, evasion included)
rises. ``--fresh`` starts from nothing: the first round plans UAV 0 alone (no other UAV's looks), then each next
UAV given those before it, and keeps them whatever they score (``--order 1,0``: UAV 1 first, and alone); with ``--pairs N`` that round chooses the team's
paths together instead (UAV 0's N best paths alone, the others planned given each, the best team by the exact score).

What a beam scores (exact over the sensors' draws on fixed particle tracks, the game's footprint rule):
- the particles move as the game's UUV against the plan's other units (``evasion.uuv_tracks``); the UAV being
  planned is left out of their tracks, and a particle's looks after it could first hear that UAV (within
  ``detect_radius_km`` of it, on its track) count ``alpha`` times (openloop's ``--alpha`` rule, for that UAV only);
- the other UAVs' and the buoys' looks are those of the plan's rehearsal, held fixed during the pass;
- ``--score detection``: P(detected) within the plan; ``success``: openloop's score (a buoy's detection 1, a UAV's
  first one by its localization credit);
- a move that ends within ``d_col_km`` of another UAV is not tried (the game would turn one of them aside);
- in interception the beam's kernels do not stop a particle at the protected point (:func:`openloop.arrival`); the
  exact score that keeps or drops each pass does.

After a pass the plan is rehearsed again (:meth:`PlanTeam.from_plan`) and scored exactly, so nothing the beam's
model leaves out (the evasion it approximates, the helicopter and late buoys that follow the UAVs) is trusted
without the exact score. ``--rerank N`` scores the N best whole paths the beam keeps at its last step exactly and
takes the best of those, so that a path the model ranks below its first but the exact score ranks above is found.
``--evasion exact`` drops the ``alpha`` model: each kept path moves its own particles by the game's evasion against
the held units and the candidate (:func:`_exact_beam`; the value of the plan's own path is then its exact score), and
the UAV's path in the plan stays in the beam at every step, so that every path branching off it competes with it and
a pass cannot end below the plan it starts from (``--fresh``'s first UAV excepted). Particles on seeds from 300,000,000 (openloop's), held out from 300,100,000.

    python -m uavsearch.experiments.beam --start uavsearch/teams/plans/surveillance-1-4buoys-late.yml --fresh \
        --score detection --particles 10000 --beam 2000 --rounds 3 --helicopter-waits uav --buoy-drop cover \
        --late-buoys 26,28 --out out/beam/det.yml      # then openloop --start out/beam/det.yml (the shipped plan)
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from numba import njit

from uavsearch.experiments import openloop as ol
from uavsearch.game.evasion import move
from uavsearch.game.sensors import cell_of
from uavsearch.scenario import BUOY_DROPS, HELICOPTER_WAITS

SCORES = ("detection", "success")
EVASIONS = ("alpha", "exact")  # how a pass's particles meet the UAV being planned


@njit(cache=True)
def _look_logs(cells, uav_cells, skip, cam_r2, cam_log, mad_r2, mad_log, buoy_pts, n_buoys, buoy_r2, buoy_log):
    """Per particle and step, the log-miss of the held looks: every UAV's but ``skip`` (-2: no UAV's), and the
    buoys' apart; (n, steps) each."""
    n, steps = cells.shape[0], cells.shape[1]
    lu, lb = np.zeros((n, steps)), np.zeros((n, steps))
    for q in range(n):
        for t in range(steps):
            i, j = cells[q, t, 0], cells[q, t, 1]
            for k in range(uav_cells.shape[1]):
                if k == skip or skip == -2:
                    continue
                d2 = (i - uav_cells[t, k, 0]) ** 2 + (j - uav_cells[t, k, 1]) ** 2
                if d2 <= cam_r2:
                    lu[q, t] += cam_log
                if d2 <= mad_r2:
                    lu[q, t] += mad_log
            for b in range(n_buoys[t]):
                if (i - buoy_pts[t, b, 0]) ** 2 + (j - buoy_pts[t, b, 1]) ** 2 <= buoy_r2:
                    lb[q, t] += buoy_log
    return lu, lb


@njit(cache=True)
def _with_own_look(l, i, j, ci, cj, cam_r2, cam_log, mad_r2, mad_log):
    """The log-miss ``l`` of a particle in cell (i, j) with the planned UAV's look from cell (ci, cj) added."""
    d2 = (i - ci) ** 2 + (j - cj) ** 2
    if d2 <= cam_r2:
        l += cam_log
    if d2 <= mad_r2:
        l += mad_log
    return l


@njit(cache=True)
def _step_to(x0, y0, vx, vy, step_km, width, height, avoid_t, d_col):
    """Where a heading takes the UAV from (x0, y0) km in one step (clipped to the sea), and whether that is within
    ``d_col`` of another UAV (``avoid_t`` (units, 2) km: the move is not tried)."""
    x = min(max(x0 + vx * step_km, 0.0), width)
    y = min(max(y0 + vy * step_km, 0.0), height)
    close = False
    for o in range(avoid_t.shape[0]):
        dx, dy = x - avoid_t[o, 0], y - avoid_t[o, 1]
        close = close or dx * dx + dy * dy < d_col * d_col
    return x, y, close


@njit(cache=True)
def _kept(cand_v, cand_x, cand_y, width: int, bin_km, nby, n_squares):
    """The candidates a step keeps: the best path into each ``bin_km`` square, the best squares first, ``width`` at
    most (a value < 0: not tried); (width + 1,) indices and how many, one slot spare for an incumbent."""
    order = np.argsort(-cand_v)
    seen = np.zeros(n_squares, np.bool_)
    keep = np.empty(width + 1, np.int64)
    k = 0
    for c in order:
        if cand_v[c] < 0.0 or k >= width:
            break
        key = int(cand_x[c] / bin_km) * nby + int(cand_y[c] / bin_km)
        if seen[key]:
            continue
        seen[key] = True
        keep[k] = c
        k += 1
    return keep, k


@njit(cache=True)
def _beam(cells, pxy, lu, lb, credit, x0, y0, step_km, vectors, width, height, cell_km, nx, ny, cam_r2, cam_log,
          mad_r2, mad_log, avoid_xy, d_col, beam, bin_km, hear_r, alpha, forced):
    """The beam search of the module's docstring for one UAV from (x0, y0) km; ``forced`` (steps,) a heading per
    step to fly instead (-1: free). Returns the kept paths' headings (k, steps) and their values (k,), the best
    first: one path per square it ends in."""
    n, steps = cells.shape[0], cells.shape[1]
    n_h = vectors.shape[0]
    pos = np.empty((1, 2))
    pos[0, 0], pos[0, 1] = x0, y0
    value = np.zeros(1)
    before = np.ones((1, n))  # each particle's chance of no detection so far, per kept path
    heard = np.zeros((1, n), np.bool_)  # whether it could have heard this UAV by then
    hist = np.zeros((1, steps), np.int64)
    nbx, nby = int(width / bin_km) + 2, int(height / bin_km) + 2
    for t in range(steps):
        nb = pos.shape[0]
        cand_v = np.full(nb * n_h, -1.0)
        cand_x, cand_y = np.empty(nb * n_h), np.empty(nb * n_h)
        w_b, mb_b = np.empty(n), np.empty(n)
        for b in range(nb):
            for q in range(n):  # what does not depend on the heading, once per kept path and not per candidate
                w_b[q] = alpha if heard[b, q] else 1.0
                mb_b[q] = math.exp(w_b[q] * lb[q, t])
            for h in range(n_h):
                c = b * n_h + h
                if forced[t] >= 0 and h != forced[t]:
                    continue
                x, y, close = _step_to(pos[b, 0], pos[b, 1], vectors[h, 0], vectors[h, 1], step_km, width, height,
                                       avoid_xy[t], d_col)
                cand_x[c], cand_y[c] = x, y
                if close:
                    continue
                ci, cj = min(int(x / cell_km), nx - 1), min(int(y / cell_km), ny - 1)
                v = value[b]
                for q in range(n):
                    l = _with_own_look(lu[q, t], cells[q, t, 0], cells[q, t, 1], ci, cj, cam_r2, cam_log, mad_r2,
                                       mad_log)
                    mu, mb = math.exp(w_b[q] * l), mb_b[q]
                    v += before[b, q] * ((1.0 - mb) + mb * (1.0 - mu) * credit[t]) / n
                cand_v[c] = v
        keep, k = _kept(cand_v, cand_x, cand_y, min(beam, nb * n_h), bin_km, nby, nbx * nby)
        keep = keep[:k]
        npos, nval, nbef = np.empty((k, 2)), np.empty(k), np.empty((k, n))
        nhist, nheard = np.empty((k, steps), np.int64), np.empty((k, n), np.bool_)
        for r in range(k):
            c = keep[r]
            b, h = c // n_h, c % n_h
            npos[r, 0], npos[r, 1] = cand_x[c], cand_y[c]
            nval[r] = cand_v[c]
            nhist[r] = hist[b]
            nhist[r, t] = h
            ci, cj = min(int(cand_x[c] / cell_km), nx - 1), min(int(cand_y[c] / cell_km), ny - 1)
            for q in range(n):
                l = _with_own_look(lu[q, t] + lb[q, t], cells[q, t, 0], cells[q, t, 1], ci, cj, cam_r2, cam_log,
                                   mad_r2, mad_log)
                w = alpha if heard[b, q] else 1.0
                nbef[r, q] = before[b, q] * math.exp(w * l)
                ex, ey = pxy[q, t, 0] - cand_x[c], pxy[q, t, 1] - cand_y[c]
                nheard[r, q] = heard[b, q] or (ex * ex + ey * ey <= hear_r * hear_r)
        pos, value, before, hist, heard = npos, nval, nbef, nhist, nheard
    return hist, value  # kept in the order of their values, the best first


@njit(cache=True)
def _exact_beam(starts, routes, n_waypoints, red_xy, uav_cells, buoy_pts, n_buoys, k, uuv_params, credit, x0, y0,
                step_km, vectors, width, height, cell_km, nx, ny, cam_r2, cam_log, mad_r2, mad_log, buoy_r2, buoy_log,
                avoid_xy, d_col, beam, bin_km, forced, incumbent):
    """The beam search with the evasion exact (``--evasion exact``): every kept path carries each particle's UUV
    state, moved each step by the game's own :func:`~uavsearch.game.evasion.move` against the plan's other Red
    units (``red_xy``, unit ``k``'s column replaced by the candidate's position), and the held UAVs' and the buoys'
    looks are taken where the particle then is. ``incumbent`` (steps,) headings (-1: none): that path's prefix is kept
    at every step whatever its value or square, so that every path branching off it competes and the pass cannot
    end below it. Returns the kept paths' headings (k, steps) and values (k,), the best first; the value of the
    plan's own path (``forced``) is openloop's exact score of the plan."""
    n, steps = starts.shape[0], red_xy.shape[0]
    (dt_min, speed, ev_speed, ev_on, hear_r, ev_r, ev_min, sea_w, sea_h) = uuv_params
    n_h, n_units = vectors.shape[0], red_xy.shape[1]
    pos = np.empty((1, 2))
    pos[0, 0], pos[0, 1] = x0, y0
    value = np.zeros(1)
    before = np.ones((1, n))
    state = np.empty((1, n, 8))
    state[0] = starts
    hist = np.zeros((1, steps), np.int64)
    nbx, nby = int(width / bin_km) + 2, int(height / bin_km) + 2
    red = np.empty((n_units, 2))
    inc = 0 if incumbent[0] >= 0 else -1  # the kept path that is the incumbent's prefix
    for t in range(steps):
        nb = pos.shape[0]
        cand_v = np.full(nb * n_h, -1.0)
        cand_x, cand_y = np.empty(nb * n_h), np.empty(nb * n_h)
        for b in range(nb):
            for h in range(n_h):
                c = b * n_h + h
                if forced[t] >= 0 and h != forced[t]:
                    continue
                x, y, close = _step_to(pos[b, 0], pos[b, 1], vectors[h, 0], vectors[h, 1], step_km, width, height,
                                       avoid_xy[t], d_col)
                cand_x[c], cand_y[c] = x, y
                if close:
                    continue
                red[:] = red_xy[t]
                red[k, 0], red[k, 1] = x, y
                ci, cj = min(int(x / cell_km), nx - 1), min(int(y / cell_km), ny - 1)
                v = value[b]
                for q in range(n):
                    s = state[b, q]
                    nxt = move(s[0], s[1], s[2], int(s[3]), s[4], s[5], s[6], int(s[7]), routes[q, :n_waypoints[q]],
                               red, t * dt_min, dt_min, speed, ev_speed, ev_on, hear_r, ev_r, ev_min, sea_w, sea_h)
                    i, j = cell_of(nxt[0], nxt[1], cell_km, nx, ny)
                    lu = _with_own_look(0.0, i, j, ci, cj, cam_r2, cam_log, mad_r2, mad_log)
                    for o in range(uav_cells.shape[1]):
                        if o != k:
                            lu = _with_own_look(lu, i, j, uav_cells[t, o, 0], uav_cells[t, o, 1], cam_r2, cam_log,
                                                mad_r2, mad_log)
                    lb = 0.0
                    for u in range(n_buoys[t]):
                        if (i - buoy_pts[t, u, 0]) ** 2 + (j - buoy_pts[t, u, 1]) ** 2 <= buoy_r2:
                            lb += buoy_log
                    mu, mb = math.exp(lu), math.exp(lb)
                    v += before[b, q] * ((1.0 - mb) + mb * (1.0 - mu) * credit[t]) / n
                cand_v[c] = v
        keep, kk = _kept(cand_v, cand_x, cand_y, min(beam, nb * n_h), bin_km, nby, nbx * nby)
        if inc >= 0:  # the incumbent's continuation, kept where the squares or the width left it out
            c_inc = inc * n_h + incumbent[t]
            inc = -1
            for r in range(kk):
                if keep[r] == c_inc:
                    inc = r
            if inc < 0 and cand_v[c_inc] >= 0.0:
                keep[kk] = c_inc
                inc = kk
                kk += 1
        keep = keep[:kk]
        npos, nval, nbef = np.empty((kk, 2)), np.empty(kk), np.empty((kk, n))
        nstate, nhist = np.empty((kk, n, 8)), np.empty((kk, steps), np.int64)
        for r in range(kk):  # the kept candidates' particles moved again, now to keep their states
            c = keep[r]
            b, h = c // n_h, c % n_h
            x, y = cand_x[c], cand_y[c]
            npos[r, 0], npos[r, 1] = x, y
            nval[r] = cand_v[c]
            nhist[r] = hist[b]
            nhist[r, t] = h
            red[:] = red_xy[t]
            red[k, 0], red[k, 1] = x, y
            ci, cj = min(int(x / cell_km), nx - 1), min(int(y / cell_km), ny - 1)
            for q in range(n):
                s = state[b, q]
                nxt = move(s[0], s[1], s[2], int(s[3]), s[4], s[5], s[6], int(s[7]), routes[q, :n_waypoints[q]],
                           red, t * dt_min, dt_min, speed, ev_speed, ev_on, hear_r, ev_r, ev_min, sea_w, sea_h)
                nstate[r, q, 0], nstate[r, q, 1], nstate[r, q, 2], nstate[r, q, 3] = nxt[0], nxt[1], nxt[2], nxt[3]
                nstate[r, q, 4], nstate[r, q, 5], nstate[r, q, 6], nstate[r, q, 7] = nxt[4], nxt[5], nxt[6], nxt[7]
                i, j = cell_of(nxt[0], nxt[1], cell_km, nx, ny)
                l = _with_own_look(0.0, i, j, ci, cj, cam_r2, cam_log, mad_r2, mad_log)
                for o in range(uav_cells.shape[1]):
                    if o != k:
                        l = _with_own_look(l, i, j, uav_cells[t, o, 0], uav_cells[t, o, 1], cam_r2, cam_log, mad_r2,
                                           mad_log)
                for u in range(n_buoys[t]):
                    if (i - buoy_pts[t, u, 0]) ** 2 + (j - buoy_pts[t, u, 1]) ** 2 <= buoy_r2:
                        l += buoy_log
                nbef[r, q] = before[b, q] * math.exp(l)
        pos, value, before, state, hist = npos, nval, nbef, nstate, nhist
    best = np.argsort(-value)  # the incumbent may stand out of order
    return hist[best], value[best]


def beam_path(env, plan, parts, k: int, beam: int = 2000, bin_km: float = 0.5, alpha: float = 0.5,
              score: str = "detection", alone: bool = False, forced: bool = False, team_kw: dict | None = None,
              evasion: str = "alpha"):
    """UAV ``k``'s best path by the beam search, the plan's other units held (see the module's docstring).
    ``alone``: no other UAV (its looks, its evasion, its separation) is held; ``forced``: score the plan's own path
    of UAV ``k`` instead of searching; ``evasion``: ``alpha`` (the tracks evade the other units, UAV k counted by
    ``alpha``) or ``exact`` (:func:`_exact_beam`). Returns (the plan with that path, the beam's value of it)."""
    return beam_paths(env, plan, parts, k, 1, beam, bin_km, alpha, score, alone, forced, team_kw, evasion)[0]


def beam_paths(env, plan, parts, k: int, n: int, beam: int = 2000, bin_km: float = 0.5, alpha: float = 0.5,
               score: str = "detection", alone: bool = False, forced: bool = False, team_kw: dict | None = None,
               evasion: str = "alpha"):
    """The ``n`` best paths of UAV ``k`` the beam search keeps at its last step (fewer where it keeps fewer), each
    ending in a square of its own, as :func:`beam_path` finds the best: a list of (the plan with that path, the
    beam's value of it), the best value first."""
    from uavsearch.game import world
    from uavsearch.game.motion import heading_vectors
    from uavsearch.teams.plan import PlanTeam, SearchPlan

    m, sc = env.model, env.scenario
    reh = PlanTeam.from_plan(env, plan, **(team_kw or {})).rehearsal
    steps, nu = reh.uav_cells.shape[0], sc.n_uavs
    if evasion == "exact":
        return _found(plan, k, n, *_exact_pass(env, reh, parts, k, beam, bin_km, score, alone, forced, plan))
    red = reh.red_xy[:steps].copy()
    red[:, k] = -1000.0  # the tracks evade the other units; UAV k's effect on them is alpha's
    if alone:
        red[:, :nu] = -1000.0
    cells, pxy, _ = ol.tracks(m, parts, red)
    pts, n_buoys = ol.buoy_points(reh, steps)
    cam_log, mad_log, buoy_log = math.log1p(-m.camera.pd), math.log1p(-m.mad.pd), math.log1p(-m.buoy.pd)
    cells = np.ascontiguousarray(cells)
    lu, lb = _look_logs(cells, np.ascontiguousarray(reh.uav_cells), -2 if alone else k, m.camera.r2_cells, cam_log,
                        m.mad.r2_cells, mad_log, pts, n_buoys, m.buoy.r2_cells, buoy_log)
    others = [o for o in range(nu) if o != k]
    avoid = np.ascontiguousarray(reh.red_xy[:steps][:, others] if others and not alone else np.zeros((steps, 0, 2)))
    credit = np.ones(steps) if score == "detection" else ol.localization_credit(sc, steps)
    x0, y0 = world.formation(sc)[k]
    hs, vs = _beam(cells, np.ascontiguousarray(pxy), lu, lb, credit, float(x0), float(y0),
                 sc.uav.speed_kmh * sc.step_min / 60.0, heading_vectors(sc.n_headings), float(sc.width_km),
                 float(sc.height_km), float(sc.cell_km), m.nx, m.ny, m.camera.r2_cells, cam_log, m.mad.r2_cells,
                 mad_log, avoid, float(sc.d_col_km), int(beam), float(bin_km), float(sc.uuv.detect_radius_km),
                 float(alpha), plan.headings[k].copy() if forced else np.full(steps, -1, np.int64))
    return _found(plan, k, n, hs, vs)


def _found(plan, k: int, n: int, hs, vs) -> list:
    """The plan with each of the ``n`` first of paths ``hs`` (values ``vs``) as UAV ``k``'s: (plan, value) pairs."""
    from uavsearch.teams.plan import SearchPlan

    found = []
    for h, v in zip(hs[:n], vs[:n]):
        heads = plan.headings.copy()
        heads[k] = h
        found.append((SearchPlan(plan.scenario, plan.level, heads, list(plan.buoys), dict(plan.made_by)), float(v)))
    return found


def _exact_pass(env, reh, parts, k: int, beam: int, bin_km: float, score: str, alone: bool, forced: bool, plan):
    """:func:`_exact_beam` on rehearsal ``reh``'s held units: (headings, values) of the kept paths."""
    from uavsearch.game import world
    from uavsearch.game.motion import heading_vectors

    m, sc = env.model, env.scenario
    steps, nu = reh.uav_cells.shape[0], sc.n_uavs
    red = np.ascontiguousarray(reh.red_xy[:steps], dtype=np.float64).copy()
    uav_cells = np.ascontiguousarray(reh.uav_cells, np.int64)
    others = [o for o in range(nu) if o != k]
    if alone:  # no other UAV: not heard, no looks, no separation
        red[:, others] = -1000.0
        uav_cells = np.zeros((steps, 0, 2), np.int64)
    avoid = np.ascontiguousarray(reh.red_xy[:steps][:, others] if others and not alone else np.zeros((steps, 0, 2)))
    pts, n_buoys = ol.buoy_points(reh, steps)
    credit = np.ones(steps) if score == "detection" else ol.localization_credit(sc, steps)
    x0, y0 = world.formation(sc)[k]
    return _exact_beam(np.ascontiguousarray(parts.starts), np.ascontiguousarray(parts.routes),
                       np.ascontiguousarray(parts.n_waypoints), red, uav_cells, pts, n_buoys, k,
                       tuple(float(v) if not isinstance(v, bool) else v for v in m.uuv_params), credit, float(x0),
                       float(y0), sc.uav.speed_kmh * sc.step_min / 60.0, heading_vectors(sc.n_headings),
                       float(sc.width_km), float(sc.height_km), float(sc.cell_km), m.nx, m.ny, m.camera.r2_cells,
                       math.log1p(-m.camera.pd), m.mad.r2_cells, math.log1p(-m.mad.pd), m.buoy.r2_cells,
                       math.log1p(-m.buoy.pd), avoid, float(sc.d_col_km), int(beam), float(bin_km),
                       plan.headings[k].copy() if forced else np.full(steps, -1, np.int64),
                       plan.headings[k].copy() if not alone else np.full(steps, -1, np.int64))


def exact(env, plan, parts, team_kw: dict | None = None) -> tuple[float, float]:
    """(openloop's score, P(detected)) of ``plan``, rehearsed with ``team_kw``, on ``parts`` (evasion exact)."""
    from uavsearch.teams.plan import PlanTeam

    return ol.score(env.model, parts, PlanTeam.from_plan(env, plan, **(team_kw or {})).rehearsal)


def fresh_pairs(env, plan, parts, pairs: int, beam: int = 2000, bin_km: float = 0.5, alpha: float = 0.5,
                score: str = "detection", team_kw: dict | None = None, log=print, evasion: str = "alpha"):
    """``--fresh``'s first round as a choice of the whole team's paths at once: UAV 0's ``pairs`` best paths alone
    (the beam's last step, each ending in a square of its own), the other UAVs then planned in turn given each of
    them, and of these ``pairs`` plans the one with the best exact score. With ``pairs=1`` it is the plain first
    round. Why: the first round fixes UAV 0's path before any other UAV is planned, so a path the beam ranks first
    alone may leave the others poorer ground than one it ranks lower; this picks UAV 0's path by what the team
    does with it. Returns (the plan, its exact (score, P(detected)))."""
    key = 1 if score == "detection" else 0
    best, best_s = None, None
    for i, (trial, _) in enumerate(beam_paths(env, plan, parts, 0, pairs, beam, bin_km, alpha, score, alone=True,
                                              team_kw=team_kw, evasion=evasion)):
        t0 = time.time()
        for k in range(1, env.scenario.n_uavs):
            trial = beam_path(env, trial, parts, k, beam, bin_km, alpha, score, team_kw=team_kw, evasion=evasion)[0]
        s = exact(env, trial, parts, team_kw)
        if best_s is None or s[key] > best_s[key]:  # ties: the beam's order
            best, best_s = trial, s
        log(f"round 0, UAV 0's path #{i + 1}, the others given it: exact score {s[0]:.4f} (P detected {s[1]:.4f}); "
            f"best so far {best_s[0]:.4f} ({best_s[1]:.4f}); {time.time() - t0:.0f} s")
    return best, best_s


def improve(env, plan, parts, rounds: int = 3, beam: int = 2000, bin_km: float = 0.5, alpha: float = 0.5,
            score: str = "detection", fresh: bool = False, team_kw: dict | None = None, on_best=None, log=print,
            rerank: int = 1, evasion: str = "alpha", pairs: int = 1, order: tuple[int, ...] | None = None):
    """The passes of the module's docstring; returns (the plan, its exact (score, P(detected))). ``rerank`` > 1: a
    pass scores the beam's ``rerank`` best whole paths exactly (evasion included) and takes the best of them, not
    the beam's own best; its line gives the pick's place in the beam's order and the rank correlation of the two
    orders (does the beam's model rank whole paths as the exact score does?). ``evasion="exact"``:
    :func:`_exact_beam`, the UAV's path in the plan kept as the incumbent. ``pairs`` > 1 (with ``fresh``): the first
    round is :func:`fresh_pairs`, the team's paths chosen together. ``order``: the UAVs in the order each round plans
    them (default 0, 1, ...; with ``fresh`` the first of them is planned alone), another start for the search."""
    from scipy.stats import spearmanr

    order = tuple(range(env.scenario.n_uavs)) if order is None else check_order(order, env.scenario.n_uavs, pairs)

    key = 1 if score == "detection" else 0
    first = 0
    if fresh and pairs > 1:  # the start's own paths are not kept: its score is not needed
        plan, current = fresh_pairs(env, plan, parts, pairs, beam, bin_km, alpha, score, team_kw, log, evasion)
        if on_best is not None:
            on_best(plan, current)
        first = 1
    else:
        current = exact(env, plan, parts, team_kw)
    for r in range(first, rounds):
        kept_any = False
        for k in order:
            t0 = time.time()
            new_start = fresh and r == 0
            found = beam_paths(env, plan, parts, k, rerank, beam, bin_km, alpha, score, alone=new_start and k == order[0],
                               team_kw=team_kw, evasion=evasion)
            scored = [exact(env, trial, parts, team_kw) for trial, _ in found]
            pick = max(range(len(found)), key=lambda i: (scored[i][key], -i))  # ties: the beam's order
            (trial, value), s = found[pick], scored[pick]
            kept = new_start or s[key] > current[key]
            ranked = ""
            if len(found) > 1:
                rho = spearmanr([v for _, v in found], [x[key] for x in scored]).statistic
                ranked = (f"; best of the beam's {len(found)} exactly: its #{pick + 1} (the beam's #1 "
                          f"{scored[0][key]:.4f}), rank correlation {rho:+.2f}")
            log(f"round {r} UAV {k}: beam {value:.4f}, exact score {s[0]:.4f} (P detected {s[1]:.4f}) against "
                f"{current[0]:.4f} ({current[1]:.4f}): {'kept' if kept else 'not kept'}{ranked}; "
                f"{time.time() - t0:.0f} s")
            if kept:
                plan, current, kept_any = trial, s, True
                if on_best is not None:
                    on_best(plan, current)
        if not kept_any and r + 1 < rounds:  # the search is deterministic: the next round would find the same paths
            log(f"round {r} kept nothing: stop (a next round would search the same plan again)")
            break
    return plan, current


def check_order(order, n_uavs: int, pairs: int = 1, name: str = "order") -> tuple[int, ...]:
    """``order`` as a tuple if it holds each UAV 0..n_uavs-1 once (UAV 0 first with ``pairs`` > 1, whose first round
    starts from UAV 0's paths); ValueError naming ``name`` otherwise."""
    order = tuple(order)
    if sorted(order) != list(range(n_uavs)) or (pairs > 1 and order[0] != 0):
        raise ValueError(f"{name}: {','.join(map(str, order))}; allowed: each UAV 0..{n_uavs - 1} once, "
                         "comma-separated" + (" (UAV 0 first with pairs)" if pairs > 1 else ""))
    return order


def uav_order(text: str) -> tuple[int, ...]:
    """An argparse ``type``: UAV indices, comma-separated (``1,0``); which UAVs is checked against the scenario."""
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of UAV indices; allowed: integers separated by "
                                         "commas, e.g. 1,0") from None


def main(argv: list[str] | None = None) -> int:
    from uavsearch.cli import ArgumentParser, add_scenario_arguments, bounded_float, fail, positive_int
    from uavsearch.config import ConfigError
    from uavsearch.envs.parallel import SearchParallelEnv
    from uavsearch.scenario import load_scenario
    from uavsearch.teams.greedy import check_late_buoys

    p = ArgumentParser(prog="python -m uavsearch.experiments.beam",
                       description="Improve an open-loop plan by a beam search over each UAV's whole path; writes "
                                   "OUT (a plan file for --baselines plan --team-set plan.path=OUT).")
    add_scenario_arguments(p)
    p.add_argument("--start", required=True, help="the plan to start from (.yml; --fresh keeps only its buoys)")
    p.add_argument("--particles", type=positive_int, default=10000, help="UUVs the score averages over")
    p.add_argument("--beam", type=positive_int, default=2000, help="paths kept after each step")
    p.add_argument("--bin-km", type=bounded_float(0.05, 10.0), default=0.5,
                   help="the squares (km) a kept path ends in")
    p.add_argument("--alpha", type=bounded_float(0.0, 1.0), default=0.5,
                   help="what a particle's looks count after it could hear the UAV being planned")
    p.add_argument("--rounds", type=positive_int, default=3, help="passes over the UAVs")
    p.add_argument("--score", choices=SCORES, default="detection",
                   help="what a pass maximizes and keeps: P(detected), or openloop's success score")
    p.add_argument("--fresh", action="store_true", help="the first round plans each UAV given only those before it")
    p.add_argument("--evasion", choices=EVASIONS, default="alpha",
                   help="alpha: the particles' tracks evade the other units and the planned UAV's looks count alpha "
                        "times once it could be heard; exact: each kept path moves its own particles by the game's "
                        "evasion, the UAV's path in the plan kept as the incumbent (slower)")
    p.add_argument("--rerank", type=positive_int, default=1,
                   help="score the beam's N best whole paths exactly (evasion included) and take the best of them")
    p.add_argument("--pairs", type=positive_int, default=1,
                   help="with --fresh: the first round plans the other UAVs given each of UAV 0's N best paths alone "
                        "and keeps the team's best (by the exact score)")
    p.add_argument("--order", type=uav_order, default=None,
                   help="the UAVs in the order each round plans them, comma-separated (default 0,1,...; with --fresh "
                        "the first is planned alone): another start for the search")
    p.add_argument("--helicopter-waits", choices=HELICOPTER_WAITS, default="centre",
                   help="the plan team's helicopter_waits, which the plan is rehearsed with")
    p.add_argument("--buoy-drop", choices=BUOY_DROPS, default="peak", help="the plan team's buoy_drop")
    p.add_argument("--late-buoys", type=ol.minutes_list, default=(), help="the plan team's late_buoys (minutes)")
    p.add_argument("--out", type=ol.plan_file, default="out/beam/plan.yml", help="the plan file to write")
    args = p.parse_args(argv)
    team_kw = {"helicopter_waits": args.helicopter_waits, "buoy_drop": args.buoy_drop, "late_buoys": args.late_buoys}
    try:
        from uavsearch.teams.plan import load_plan

        if args.pairs > 1 and not args.fresh:
            raise ValueError(f"--pairs: {args.pairs}; allowed: 1, or more with --fresh (it chooses the first round's "
                             "paths)")
        sc = load_scenario(args.scenario, args.level)
        if args.order is not None:
            check_order(args.order, sc.n_uavs, args.pairs, "--order")
        if not args.start.endswith((".yml", ".yaml")):
            raise ValueError(f"--start: {args.start!r}; allowed: a plan file (.yml)")
        env = SearchParallelEnv(sc)
        plan = load_plan(args.start, sc)
        check_late_buoys(args.late_buoys, sc, len(plan.buoys), "--late-buoys:")
    except (ConfigError, OSError, ValueError) as err:
        return fail(p.prog, err)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    parts = ol.particles(env.model, args.particles)
    held = ol.particles(env.model, args.particles, ol.HELD_OUT_SEED)
    made = {"tool": "python -m uavsearch.experiments.beam", "start": args.start, "particles": args.particles,
            "beam": args.beam, "bin_km": args.bin_km, "alpha": args.alpha, "rounds": args.rounds,
            "score": args.score, "fresh": args.fresh, **({"rerank": args.rerank} if args.rerank > 1 else {}),
            **({"pairs": args.pairs} if args.pairs > 1 else {}),
            **({"evasion": args.evasion} if args.evasion != "alpha" else {}),
            **({"order": list(args.order)} if args.order is not None else {}),
            **ol.played_with(team_kw, p),
            "particle_seeds": f"{ol.PARTICLE_SEED}..", "held_out_seeds": f"{ol.HELD_OUT_SEED}.."}

    def save(pl, s):
        pl.made_by = dict(made, exact_score=round(s[0], 5), p_detected=round(s[1], 5))
        out.write_text(yaml.safe_dump(pl.to_yaml(), default_flow_style=None, sort_keys=False, width=200))

    first, first_held = exact(env, plan, parts, team_kw), exact(env, plan, held, team_kw)
    print(f"start: score {first[0]:.4f} (P detected {first[1]:.4f}); held out {first_held[0]:.4f} "
          f"({first_held[1]:.4f})", flush=True)
    if not args.fresh:
        save(plan, first)
    best, s = improve(env, plan, parts, args.rounds, args.beam, args.bin_km, args.alpha, args.score, args.fresh,
                      team_kw, save, lambda line: print(line, flush=True), args.rerank, args.evasion, args.pairs,
                      args.order)
    save(best, s)
    h = exact(env, best, held, team_kw)
    print(f"final: score {s[0]:.4f} (P detected {s[1]:.4f}); held out {h[0]:.4f} ({h[1]:.4f}); wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
