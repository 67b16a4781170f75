"""The search-theory greedy team (not in the paper; the hard baseline).

Each UAV heads for the cell of highest expected detection per minute of flight, D(c) / (t(c) + dt), where D(c) is
the belief mass its sensors would cover from c times their detection probability, t(c) the flight time there and dt
one step (so a UAV already over good ground stays on it). UAVs choose in turn; ground within
``claim_radius_km`` of a teammate's chosen cell is left to that teammate. The MAD is on while the ground under the
UAV holds more than ``mad_mass`` of the belief. The helicopter follows :class:`HelicopterRules` and otherwise waits at
the belief's centre of mass, or with ``helicopter_waits="uav"`` over the UAV nearest that centre, so that it is
minutes closer to the contact when that UAV finds the UUV; with ``buoy_drop="cover"`` it drops a localization buoy
where it lands over the most belief (:class:`HelicopterRules`). With ``late_buoys`` (minutes) one more of the buoys
it keeps for a contact becomes a search buoy at each of those minutes: late in the episode a UAV's detection could
no longer be localized in time, so a buoy kept for it is worth less than one that searches. All three are measured
in docs/results.md.

The map work is one compiled kernel (:func:`uav_targets`); its arithmetic is numpy's (the same sums in the same
order, numpy's ``hypot``), so the orders are those of the numpy code it replaced.
"""

from __future__ import annotations

import bisect
import copy

import numpy as np
from numba import njit

from uavsearch.game import belief as bf
from uavsearch.game.motion import heading_towards
from uavsearch.game.sensors import disk_mask
from uavsearch.scenario import BUOY_DROPS, HELICOPTER_WAITS, late_buoys_fit, late_buoys_most
from uavsearch.teams.base import HelicopterRules, Team

# Relative margin on a squared distance within which the exact hypot decides (hypot and a square root differ by a
# few ulps, 1e-16 relative): outside it the cheap bound gives the same answer.
_MARGIN = 1e-9


@njit(cache=True)
def footprint_row(belief, mask, i: int, out_row) -> None:
    """Row ``i`` of :func:`footprint_sum` into ``out_row`` (ny,) float64: each cell adds the mask's cells in row
    order to 0.0."""
    nx, ny = belief.shape
    half = mask.shape[0] // 2
    out_row[:] = 0.0
    for di in range(mask.shape[0]):
        src_i = i + di - half
        if src_i < 0 or src_i >= nx:
            continue
        for dj in range(mask.shape[1]):
            if not mask[di, dj]:
                continue
            j0, j1 = max(0, half - dj), min(ny, ny + half - dj)
            # views from 0: non-negative indices need no wraparound test, so the loop vectorizes
            src, dst = belief[src_i, j0 + dj - half:j1 + dj - half], out_row[j0:j1]
            for j in range(j1 - j0):
                dst[j] += src[j]


@njit(cache=True)
def footprint_sum(belief, mask):
    """Belief mass under the footprint ``mask`` (k x k bool) centred on every cell, shape like ``belief``, float64;
    cells off the map count zero."""
    nx, ny = belief.shape
    out = np.empty((nx, ny))
    for i in range(nx):
        footprint_row(belief, mask, i, out[i])
    return out


@njit(cache=True, fastmath={"nnan", "nsz"})
def _max(a) -> float:
    """The largest item of ``a`` (finite, non-negative values: a maximum has no rounding, so the fast-math flags that
    let it vectorize change nothing)."""
    top = a[0]
    for v in a:
        top = v if v > top else top
    return top


@njit(cache=True)
def _claim(value, i: int, cx, cy, tx: float, ty: float, claim_km: float) -> None:
    """Zero the cells of row ``i`` of ``value`` within ``claim_km`` of (tx, ty) (numpy's hypot decides at the edge)."""
    claim2 = claim_km * claim_km
    dx = cx[i] - tx
    for j in range(value.shape[1]):
        dy = cy[j] - ty
        d2 = dx * dx + dy * dy
        if d2 < claim2 * (1.0 - _MARGIN):
            value[i, j] = 0.0
        elif d2 <= claim2 * (1.0 + _MARGIN) and np.hypot(dx, dy) <= claim_km:
            value[i, j] = 0.0


@njit(cache=True)
def uav_targets(belief, mask, pd: float, cx, cy, red_pos, n_uavs: int, speed_km_min: float, step_min: float,
                claim_km: float, cell_km: float, targets, here) -> tuple:
    """The UAVs' chosen cells and the helicopter's waiting point.

    :param belief: (nx, ny) float32, the team's belief; ``mask`` the camera's footprint; ``pd`` the camera and MAD's
        joint detection probability
    :param cx, cy: (nx,), (ny,) cell-centre coordinates, km; ``red_pos`` (n, 2) km, UAVs first
    :param targets: (n_uavs, 2) float64, filled with each UAV's target cell centre, km
    :param here: (n_uavs,) float64, filled with the belief mass of the 3 x 3 cells under each UAV
    :return: the belief's centre of mass (x, y) km

    The value map pd x footprint mass is computed row by row, only where it is needed: a row's values are at most
    pd times the sum over the mask's rows of their cell counts times the belief's largest cell in that row, and its
    rates at most its largest value over the time to fly its x distance. For each UAV the rows are visited from the
    highest such bound down, until a bound falls below the best rate so far (less a margin); a cheap rate, with a
    square root for the distance, is within a few ulps of the exact one (numpy's hypot), which is taken only on the
    visited cells whose cheap rate comes within the margin of the cheap maximum. The first of equal rates wins, as
    with argmax over the whole map.
    """
    nx, ny = belief.shape
    half = mask.shape[0] // 2
    value, cheap = np.empty((nx, ny)), np.empty((nx, ny))
    row_top, bound = np.empty(nx), np.empty(nx)
    done, visited = np.zeros(nx, dtype=np.bool_), np.zeros(nx, dtype=np.bool_)
    counts = np.zeros(mask.shape[0])
    for di in range(mask.shape[0]):
        for dj in range(mask.shape[1]):
            counts[di] += 1.0 if mask[di, dj] else 0.0
    b_top = np.empty(nx)
    for i in range(nx):
        b_top[i] = _max(belief[i])
    for i in range(nx):  # a bound on each row's values until the row is computed
        ub = 0.0
        for di in range(mask.shape[0]):
            r = i + di - half
            if 0 <= r < nx:
                ub += counts[di] * b_top[r]
        row_top[i] = pd * ub * (1.0 + _MARGIN)
    for k in range(n_uavs):
        x, y = red_pos[k, 0], red_pos[k, 1]
        for i in range(nx):
            bound[i] = row_top[i] / (abs(cx[i] - x) * (1.0 - _MARGIN) / speed_km_min + step_min)
        top = -np.inf
        visited[:] = False
        for _ in range(nx):
            # the next row in descending order of bound, the first of equals first (a stable sort's order), picked
            # from the rows left: only the few rows before the bound falls below the best are ever needed
            i = -1
            for r in range(nx):
                if not visited[r] and (i < 0 or bound[r] > bound[i]):
                    i = r
            if bound[i] < top * (1.0 - _MARGIN):
                break
            visited[i] = True
            if not done[i]:  # its values, less the ground the UAVs before this one have claimed
                row = value[i]
                footprint_row(belief, mask, i, row)
                for j in range(ny):
                    row[j] = pd * row[j]
                for q in range(k):
                    _claim(value, i, cx, cy, targets[q, 0], targets[q, 1], claim_km)
                row_top[i] = _max(row)
                done[i] = True
            dx = cx[i] - x
            row = cheap[i]
            for j in range(ny):
                dy = cy[j] - y
                row[j] = value[i, j] / (np.sqrt(dx * dx + dy * dy) / speed_km_min + step_min)
            for j in range(ny):
                top = row[j] if row[j] > top else top
        floor = top * (1.0 - _MARGIN)
        best, bi, bj = -np.inf, 0, 0
        for i in range(nx):
            if not visited[i]:
                continue
            for j in range(ny):
                if cheap[i, j] >= floor:
                    r = value[i, j] / (np.hypot(cx[i] - x, cy[j] - y) / speed_km_min + step_min)
                    if r > best:
                        best, bi, bj = r, i, j
        tx, ty = cx[bi], cy[bj]
        targets[k, 0], targets[k, 1] = tx, ty
        # ground within the claim radius of the chosen cell is left to this UAV: only the rows of the circle's box
        # (plus a cell) can hold any; rows not computed yet get it when they are
        reach = claim_km + cell_km
        for i in range(max(0, int((tx - reach) / cell_km)), min(nx, int((tx + reach) / cell_km) + 1)):
            if done[i]:
                _claim(value, i, cx, cy, tx, ty, claim_km)
                row_top[i] = _max(value[i])
        ci, cj = min(int(x / cell_km), nx - 1), min(int(y / cell_km), ny - 1)
        i0, j0 = max(0, ci - 1), max(0, cj - 1)
        here[k] = bf.box_sum(belief, i0, j0, min(nx, ci + 2) - i0, min(ny, cj + 2) - j0)
    wx, wy = np.empty(nx * ny), np.empty(nx * ny)  # belief x coordinate in float64, summed pairwise as numpy does
    for i in range(nx):
        b_row, ox, oy = belief[i], wx[i * ny:(i + 1) * ny], wy[i * ny:(i + 1) * ny]
        for j in range(ny):
            ox[j] = np.float64(b_row[j]) * cx[i]
            oy[j] = np.float64(b_row[j]) * cy[j]
    flat = belief.reshape(-1)
    total = np.float64(bf.pairwise_sum(flat, 0, flat.size))
    return bf.pairwise_sum(wx, 0, wx.size) / total, bf.pairwise_sum(wy, 0, wy.size) / total


def check_late_buoys(late_buoys, sc, search_buoys: int, team: str = "greedy") -> tuple[float, ...]:
    """``late_buoys`` (minutes, ascending, in (0, T_max], at most the buoys the search buoys leave) as a tuple, or a
    ValueError naming the field and what is allowed."""
    try:
        minutes = tuple(float(v) for v in late_buoys)
    except (TypeError, ValueError):
        minutes = None
    if minutes is None or not late_buoys_fit(minutes, sc, search_buoys):
        raise ValueError(f"{team} late_buoys must be a list of at most {late_buoys_most(sc, search_buoys)} minutes "
                         f"(the buoys the search buoys leave), ascending, each in (0, {sc.t_max_min:g}]; got {late_buoys!r}")
    return minutes


class GreedyTeam(Team):
    name = "greedy"

    def __init__(self, env, seed=None, claim_radius_km: float | None = None, mad_mass: float = 1e-3,
                 search_buoys: int = 0, helicopter_waits: str = "centre", buoy_drop: str = "peak",
                 late_buoys: tuple[float, ...] = ()):
        sc = env.unwrapped.scenario if hasattr(env, "unwrapped") else env.scenario
        if helicopter_waits not in HELICOPTER_WAITS:
            raise ValueError(f"greedy helicopter_waits must be one of: {', '.join(HELICOPTER_WAITS)}; got "
                             f"{helicopter_waits!r}")
        if buoy_drop not in BUOY_DROPS:
            raise ValueError(f"greedy buoy_drop must be one of: {', '.join(BUOY_DROPS)}; got {buoy_drop!r}")
        self.helicopter_waits, self.buoy_drop = helicopter_waits, buoy_drop
        if int(search_buoys) != search_buoys or not 0 <= search_buoys <= sc.helicopter.sonar_buoys:
            raise ValueError(f"greedy search_buoys must be a whole number in [0, {sc.helicopter.sonar_buoys}] (the "
                             f"helicopter's buoys), got {search_buoys!r}")
        self.search_buoys = int(search_buoys)
        self.late_buoys = check_late_buoys(late_buoys, sc, self.search_buoys)
        self.buoy_mask = disk_mask(sc.helicopter.buoy.radius_km, sc.cell_km)
        self.claim_radius_km = claim_radius_km if claim_radius_km is not None else 4.0 * sc.uav.camera.radius_km
        self.mad_mass = mad_mass
        self.mask = disk_mask(sc.uav.camera.radius_km, sc.cell_km)
        # expected detection uses the camera and the MAD together (the MAD is switched on over good ground)
        self.pd = 1.0 - (1.0 - sc.uav.camera.pd) * (1.0 - sc.uav.mad.pd)
        self.cx = (np.arange(sc.nx) + 0.5) * sc.cell_km
        self.cy = (np.arange(sc.ny) + 0.5) * sc.cell_km
        self._targets, self._here = np.zeros((sc.n_uavs, 2)), np.zeros(sc.n_uavs)
        # uav_targets' scalar arguments after red_pos, and the per-step figures of plan()
        self._target_args = (sc.n_uavs, sc.uav.speed_kmh / 60.0, sc.step_min, self.claim_radius_km, sc.cell_km)
        self._search_until = sc.helicopter.sonar_buoys - self.search_buoys  # buoys left when the search buoys are out
        super().__init__(env, seed)

    def search_until(self, t_min: float) -> int:
        """Buoys left when the search buoys of minute ``t_min`` are out (fewer kept for a contact after each of
        ``late_buoys``)."""
        return self._search_until - bisect.bisect_right(self.late_buoys, t_min)

    def reset(self) -> None:
        self.heli = HelicopterRules(self.env, buoy_drop=self.buoy_drop)
        # a planner's choice of where the helicopter's next search buoy goes: unit -> (x km, y km, buoys left when
        # chosen); it lapses once that buoy is laid (RolloutTeam's helicopter candidates)
        self.next_buoy: dict = {}

    def fork(self) -> GreedyTeam:
        """An independent copy for a planner's simulation: the helicopter's contact memory and the planned search
        buoy move on with the copy, not with this team (the map tables and work arrays are shared: constant, or
        filled anew by every plan)."""
        twin = copy.copy(self)
        twin.heli = copy.copy(self.heli)
        twin.next_buoy = dict(self.next_buoy)
        return twin

    def plan(self, pic):
        sc = self.env.scenario
        nu, n_h = sc.n_uavs, sc.n_headings
        centre = uav_targets(np.ascontiguousarray(pic.belief), self.mask, self.pd, self.cx, self.cy,
                             np.ascontiguousarray(pic.red_pos, float), *self._target_args, self._targets, self._here)
        orders = []
        pos, targets, here = pic.red_pos.tolist(), self._targets.tolist(), self._here.tolist()  # Python floats
        for k in range(nu):
            (x, y), (tx, ty) = pos[k], targets[k]
            orders.append((heading_towards(tx - x, ty - y, n_h), [here[k] > self.mad_mass]))
        for k in range(nu, nu + sc.n_helicopters):
            h = k - nu
            if pic.buoys_left[h] > self.search_until(pic.t_min):
                chosen = self.next_buoy.get(k)
                target = chosen[:2] if chosen is not None and chosen[2] == pic.buoys_left[h] else \
                    self._buoy_target(pic, k)
                orders.append(self.heli.order(pic, k, target, drop_at_loiter=True))
            else:
                wait = (float(centre[0]), float(centre[1]))
                if self.helicopter_waits == "uav":  # by the UAV nearest the centre: the likelier finder
                    near = min(range(nu), key=lambda q: (pos[q][0] - wait[0]) ** 2 + (pos[q][1] - wait[1]) ** 2)
                    wait = (pos[near][0], pos[near][1])
                orders.append(self.heli.order(pic, k, wait))
        return orders

    def _buoy_target(self, pic, unit: int) -> tuple[float, float]:
        """Where a search buoy catches the most belief per minute of the helicopter's flight: the cell of highest
        (belief under the buoy's footprint) / (flight time + dt), as the UAVs choose theirs. Ground a buoy already
        watches holds little belief (its misses took it), so the buoys spread out by themselves."""
        sc = self.env.scenario
        mass = footprint_sum(np.ascontiguousarray(pic.belief, dtype=np.float64), self.buoy_mask)
        x, y = pic.red_pos[unit]
        t = np.hypot(self.cx[:, None] - x, self.cy[None, :] - y) / (sc.helicopter.speed_kmh / 60.0) + sc.step_min
        i, j = divmod(int(np.argmax(mass / t)), mass.shape[1])
        return float(self.cx[i]), float(self.cy[j])
